"""The decoder's state space: where on the hallway graph the device is, and which way it faces.

Every hallway is cut into equal cells no longer than ``cell_m``; the cut points and the
intersections are the lattice's *positions*.  A *state* is a position and a *facing*: along
its hallway either way at a point inside a hallway, and at an intersection every direction
a device can arrive from or leave by (an arrival and a departure within the straight
tolerance of each other are one facing).  So a state says where the device is and which way
its odometry's forward axis points, and everything the device does is a move between states:

- *forward* (:attr:`Lattice.fwd`) and *backward* (:attr:`Lattice.bwd`) moves go one cell along
  the facing, the facing kept; through an intersection only straight on (within the
  tolerance);
- *turns* change the facing at an intersection (:attr:`Lattice.turn_src` ...), *U-turns*
  reverse it anywhere (:attr:`Lattice.uturn`).

The lattice does not depend on how the hallways were marked: a corridor cut into collinear
pieces at its doorways has the positions of the whole corridor, up to where the cells fall.

Examples
--------
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 2, 0), ("C", 2, 1)],
...                                [("A", "B"), ("B", "C")])
>>> lat = Lattice.build(hmap, cell_m=1.0)
>>> lat.position_xy_m.tolist()
[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.0]]
>>> [round(float(np.degrees(a))) for a in lat.facing_rad[lat.position == 1]]
[180, -90, 0, 90]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap

__all__ = ["CELL_M", "STRAIGHT_TOLERANCE_RAD", "Lattice"]

CELL_M = 0.5  # the longest cell: positions are at most this far apart along a hallway
STRAIGHT_TOLERANCE_RAD = np.radians(10.0)  # bends up to this are going straight on

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, slots=True, eq=False)
class Lattice:
    """Positions along the hallways and the states (position, facing) of the decoder.

    Attributes
    ----------
    hmap : HallwayMap
        The map it was built from; its intersections are the first ``len(hmap)``
        positions.
    cell_m : float
        The longest cell.
    position_xy_m : ndarray, shape (p, 2)
        Every position: the intersections, then the cut points, hallway by hallway.
    position_hallway : ndarray of int, shape (p,)
        The hallway (row of ``hmap.hallways``) a cut point lies on; -1 for intersections.
    position_offset_m : ndarray, shape (p,)
        A cut point's distance from its hallway's first end (0 for intersections).
    position : ndarray of int, shape (s,)
        The position of every state.
    facing_rad : ndarray, shape (s,)
        The direction every state faces, in the map frame.
    fwd, bwd : ndarray of int, shape (s,)
        The state one cell ahead along the facing, or behind it (-1 where there is
        none: a dead end, or an intersection with no hallway straight on); the facing
        is kept (up to a bend within the tolerance).
    fwd_m, bwd_m : ndarray, shape (s,)
        The length of those moves.
    uturn : ndarray of int, shape (s,)
        The same position facing the other way (-1 if there is no such facing).
    turn_src, turn_dst : ndarray of int, shape (t,)
        Every turn at an intersection: from one facing to another of the same
        position, U-turns included.
    turn_rad : ndarray, shape (t,)
        How far each turns (counter-clockwise positive, wrapped).
    """

    hmap: HallwayMap
    cell_m: float
    position_xy_m: FloatArray
    position_hallway: IntArray
    position_offset_m: FloatArray
    position: IntArray
    facing_rad: FloatArray
    fwd: IntArray
    bwd: IntArray
    fwd_m: FloatArray
    bwd_m: FloatArray
    uturn: IntArray
    turn_src: IntArray
    turn_dst: IntArray
    turn_rad: FloatArray

    def __len__(self) -> int:
        return int(self.position.size)

    @property
    def n_positions(self) -> int:
        """How many positions the lattice has."""
        return int(self.position_xy_m.shape[0])

    @classmethod
    def build(
        cls,
        hmap: HallwayMap,
        *,
        cell_m: float = CELL_M,
        straight_tolerance_rad: float = STRAIGHT_TOLERANCE_RAD,
    ) -> Lattice:
        """The lattice of ``hmap`` with cells of at most ``cell_m``.

        Raises
        ------
        SnapError
            If ``cell_m`` or ``straight_tolerance_rad`` is not positive and finite.
        """
        for name, value in (
            ("cell_m", cell_m),
            ("straight_tolerance_rad", straight_tolerance_rad),
        ):
            if not (np.isfinite(value) and value > 0):
                raise SnapError(f"{name}: expected a positive finite value, got {value}")
        xy, hallway, offset, edges = _positions(hmap, cell_m)
        position, facing = _facings(xy, edges, straight_tolerance_rad)
        fwd, bwd = _moves(xy, edges, position, facing, straight_tolerance_rad)
        src, dst = _turns(position)
        uturn = _uturns(position, facing)
        pos_xy = xy[position]
        fwd_m = np.where(fwd >= 0, np.hypot(*(xy[position[fwd]] - pos_xy).T), np.inf)
        bwd_m = np.where(bwd >= 0, np.hypot(*(xy[position[bwd]] - pos_xy).T), np.inf)
        return cls(
            hmap=hmap,
            cell_m=float(cell_m),
            position_xy_m=xy,
            position_hallway=hallway,
            position_offset_m=offset,
            position=position,
            facing_rad=facing,
            fwd=fwd,
            bwd=bwd,
            fwd_m=fwd_m,
            bwd_m=bwd_m,
            uturn=uturn,
            turn_src=src,
            turn_dst=dst,
            turn_rad=wrap_angle(facing[dst] - facing[src]),
        )

    def states_near(self, x_m: float, y_m: float, radius_m: float) -> IntArray:
        """The states whose position lies within ``radius_m`` of ``(x_m, y_m)``."""
        d = np.hypot(self.position_xy_m[:, 0] - x_m, self.position_xy_m[:, 1] - y_m)
        return np.flatnonzero(d[self.position] <= radius_m)

    def states_at_node(self, node: int) -> IntArray:
        """The states at intersection ``node`` (its index in the map)."""
        return np.flatnonzero(self.position == node)


def _positions(
    hmap: HallwayMap, cell_m: float
) -> tuple[FloatArray, IntArray, FloatArray, IntArray]:
    """Positions (intersections, then cut points), their hallway and offset, lattice edges."""
    a, b = hmap.hallways[:, 0], hmap.hallways[:, 1]
    d = hmap.xy_m[b] - hmap.xy_m[a]
    length = np.hypot(d[:, 0], d[:, 1])
    pieces = np.maximum(1, np.ceil(length / cell_m - 1e-9)).astype(np.int64)
    inner = pieces - 1
    which = np.repeat(np.arange(len(a)), inner)
    first = np.cumsum(inner) - inner  # where each hallway's cut points start
    k = np.arange(which.size) - first[which] + 1  # 1 .. pieces-1
    frac = k / pieces[which]
    n = len(hmap)
    xy = np.vstack([hmap.xy_m, hmap.xy_m[a[which]] + frac[:, None] * d[which]])
    hallway = np.r_[np.full(n, -1, dtype=np.int64), which]
    offset = np.r_[np.zeros(n), frac * length[which]]
    ids = n + np.arange(which.size)
    # each hallway's chain of positions, a, its cut points in order, b, as lattice edges
    edges = []
    for h in range(len(a)):
        chain = np.r_[a[h], ids[first[h] : first[h] + inner[h]], b[h]]
        edges.append(np.column_stack([chain[:-1], chain[1:]]))
    return xy, hallway, offset, np.vstack(edges).astype(np.int64)


def _facings(xy: FloatArray, edges: IntArray, tol: float) -> tuple[IntArray, FloatArray]:
    """The states: every arrival direction at every position, and departures not near one."""
    u, v = np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]]
    out = np.arctan2(xy[v, 1] - xy[u, 1], xy[v, 0] - xy[u, 0])  # leaving u towards v
    arrive = wrap_angle(out + np.pi)  # at u, having come from v
    position = [u]
    facing = [arrive]
    order = np.argsort(u, kind="stable")
    su, sdep = u[order], out[order]
    # a departure becomes a facing of its own only if no arrival at its position is near it
    near = np.zeros(su.size, dtype=np.bool_)
    bounds = np.searchsorted(u[order], np.arange(xy.shape[0] + 1))
    arr_sorted = arrive[order]
    for p in np.flatnonzero(np.diff(bounds) > 2):  # positions with three or more edges ...
        lo, hi = bounds[p], bounds[p + 1]
        gap = np.abs(wrap_angle(sdep[lo:hi, None] - arr_sorted[None, lo:hi]))
        near[lo:hi] = gap.min(axis=1) <= tol
    small = np.flatnonzero(np.diff(bounds) <= 2)  # ... and the rest, at once
    in_small = np.isin(su, small)
    if in_small.any():
        idx = np.flatnonzero(in_small)
        grp = su[idx]
        lo = bounds[grp]
        cnt = np.diff(bounds)[grp]
        best = np.full(idx.size, np.inf)
        for j in range(2):
            ok = j < cnt
            other = np.where(ok, lo + j, lo)
            gap = np.abs(wrap_angle(sdep[idx] - arr_sorted[other]))
            best = np.where(ok, np.minimum(best, gap), best)
        near[idx] = best <= tol
    position.append(su[~near])
    facing.append(sdep[~near])
    pos = np.concatenate(position).astype(np.int64)
    fac = np.concatenate(facing)
    order = np.lexsort((fac, pos))
    return pos[order], fac[order]


def _moves(
    xy: FloatArray, edges: IntArray, position: IntArray, facing: FloatArray, tol: float
) -> tuple[IntArray, IntArray]:
    """One cell forward and backward along the facing, for every state (-1: none)."""
    n_states = position.size
    u, v = np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]]
    out = np.arctan2(xy[v, 1] - xy[u, 1], xy[v, 0] - xy[u, 0])
    fwd = _along(u, v, out, position, facing, tol)
    bwd = _along(u, v, wrap_angle(out + np.pi), position, facing, tol)
    # the state arrived at: at v, facing the direction of travel (forward) or kept (backward)
    fwd_state = _state_at(position, facing, v, out)
    bwd_state = _state_at(position, facing, v, wrap_angle(out + np.pi))
    f = np.where(fwd >= 0, fwd_state[np.maximum(fwd, 0)], -1)
    b = np.where(bwd >= 0, bwd_state[np.maximum(bwd, 0)], -1)
    return _injective(f, facing, n_states), _injective(b, facing, n_states)


def _along(
    u: IntArray,
    v: IntArray,
    direction: FloatArray,
    position: IntArray,
    facing: FloatArray,
    tol: float,
) -> IntArray:
    """For every state, the directed edge leaving its position closest to its facing."""
    del v
    order = np.argsort(u, kind="stable")
    bounds = np.searchsorted(u[order], np.arange(int(max(u.max(), position.max())) + 2))
    lo, hi = bounds[position], bounds[position + 1]
    best = np.full(position.size, -1, dtype=np.int64)
    gap_best = np.full(position.size, np.inf)
    for j in range(int((hi - lo).max())):
        ok = lo + j < hi
        e = order[np.minimum(lo + j, order.size - 1)]
        gap = np.abs(wrap_angle(direction[e] - facing))
        better = ok & (gap < gap_best)
        best = np.where(better, e, best)
        gap_best = np.where(better, gap, gap_best)
    return np.where(gap_best <= tol, best, -1)


def _state_at(
    position: IntArray, facing: FloatArray, at: IntArray, direction: FloatArray
) -> IntArray:
    """For every directed edge, the state at ``at`` whose facing is closest to ``direction``."""
    bounds = np.searchsorted(position, np.arange(int(position.max()) + 2))
    lo, hi = bounds[at], bounds[at + 1]
    best = np.full(at.size, -1, dtype=np.int64)
    gap_best = np.full(at.size, np.inf)
    for j in range(int((hi - lo).max())):
        ok = lo + j < hi
        s = np.minimum(lo + j, position.size - 1)
        gap = np.abs(wrap_angle(facing[s] - direction))
        better = ok & (gap < gap_best)
        best = np.where(better, s, best)
        gap_best = np.where(better, gap, gap_best)
    return best


def _injective(target: IntArray, facing: FloatArray, n: int) -> IntArray:
    """``target`` with collisions resolved: of states moving onto one, the best aligned wins."""
    ok = target >= 0
    if not ok.any():
        return target
    src = np.flatnonzero(ok)
    dst = target[src]
    gap = np.abs(wrap_angle(facing[src] - facing[dst]))
    order = np.lexsort((gap, dst))
    first = np.r_[True, dst[order][1:] != dst[order][:-1]]
    keep = np.zeros(n, dtype=np.bool_)
    keep[src[order][first]] = True
    return np.where(keep, target, -1)


def _turns(position: IntArray) -> tuple[IntArray, IntArray]:
    """Every ordered pair of distinct facings at a position with more than two of them."""
    bounds = np.searchsorted(position, np.arange(int(position.max()) + 2))
    count = np.diff(bounds)
    src, dst = [], []
    for p in np.flatnonzero(count > 2):
        s = np.arange(bounds[p], bounds[p + 1])
        a, b = np.meshgrid(s, s, indexing="ij")
        keep = a != b
        src.append(a[keep])
        dst.append(b[keep])
    if not src:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(src).astype(np.int64), np.concatenate(dst).astype(np.int64)


def _uturns(position: IntArray, facing: FloatArray) -> IntArray:
    """At positions with exactly two facings, each one's opposite (-1 elsewhere)."""
    bounds = np.searchsorted(position, np.arange(int(position.max()) + 2))
    count = np.diff(bounds)
    out = np.full(position.size, -1, dtype=np.int64)
    two = np.flatnonzero(count == 2)
    lo = bounds[two]
    opposite = np.abs(wrap_angle(facing[lo] - facing[lo + 1])) > np.pi / 2
    lo = lo[opposite]
    out[lo] = lo + 1
    out[lo + 1] = lo
    return out


@dataclass(frozen=True, slots=True, eq=False)
class MoveTable:
    """Where a state is reached from by ``k`` cells of motion, and how far that is.

    ``source[k, t]`` is the state that ``k`` moves (forward moves for a table of
    :attr:`Lattice.fwd`, backward ones for :attr:`Lattice.bwd`) take to state ``t``,
    or ``len(lattice)`` (a sink) where no state does; ``distance_m[k, t]`` is the
    length of those ``k`` moves (inf where there is none).
    """

    source: IntArray
    distance_m: FloatArray

    @classmethod
    def build(cls, step: IntArray, step_m: FloatArray, k_max: int) -> MoveTable:
        """The table of ``step`` (a move per state, -1 for none) up to ``k_max`` moves."""
        n = step.size
        back = np.full(n + 1, n, dtype=np.int64)  # back[t]: the state one move before t
        ok = step >= 0
        back[step[ok]] = np.flatnonzero(ok)
        length = np.r_[np.where(ok, step_m, np.inf), np.inf]
        source = np.empty((k_max + 1, n), dtype=np.int64)
        distance = np.empty((k_max + 1, n))
        source[0] = np.arange(n)
        distance[0] = 0.0
        for k in range(1, k_max + 1):
            source[k] = back[source[k - 1]]
            distance[k] = distance[k - 1] + length[source[k]]
        return cls(source, distance)


@dataclass(frozen=True, slots=True, eq=False)
class PositionIndex:
    """The lattice's positions by square bins, to find those near a point quickly.

    Each non-empty bin lists the positions within ``reach_m`` of any point in it.
    """

    bin_m: float
    reach_m: float
    keys: IntArray  # sorted keys of the bins that have a list
    lists: IntArray  # shape (bins, width): position indices, -1 padded

    @classmethod
    def build(cls, xy: FloatArray, *, bin_m: float, reach_m: float) -> PositionIndex:
        """Index positions ``xy`` (shape (p, 2)) for queries within ``reach_m``."""
        span = int(np.ceil(reach_m / bin_m)) + 1
        cell = np.floor(xy / bin_m).astype(np.int64)
        offsets = np.arange(-span, span + 1)
        ox, oy = np.meshgrid(offsets, offsets, indexing="ij")
        bx = (cell[:, 0, None] + ox.ravel()[None, :]).ravel()
        by = (cell[:, 1, None] + oy.ravel()[None, :]).ravel()
        pos = np.repeat(np.arange(xy.shape[0]), ox.size)
        # keep a (bin, position) pair if the position lies within reach of some point of it
        gx = np.clip(xy[pos, 0], bx * bin_m, (bx + 1) * bin_m) - xy[pos, 0]
        gy = np.clip(xy[pos, 1], by * bin_m, (by + 1) * bin_m) - xy[pos, 1]
        near = np.hypot(gx, gy) <= reach_m
        key = _bin_key(bx[near], by[near])
        pos = pos[near]
        order = np.lexsort((pos, key))
        key, pos = key[order], pos[order]
        keys, first, count = np.unique(key, return_index=True, return_counts=True)
        lists = np.full((keys.size, int(count.max())), -1, dtype=np.int64)
        col = np.arange(key.size) - np.repeat(first, count)
        lists[np.repeat(np.arange(keys.size), count), col] = pos
        return cls(float(bin_m), float(reach_m), keys, lists)

    def candidates(self, xy: FloatArray) -> IntArray:
        """Shape (q, width): positions within ``reach_m`` of each query point (-1 padded)."""
        cell = np.floor(xy / self.bin_m).astype(np.int64)
        key = _bin_key(cell[:, 0], cell[:, 1])
        at = np.clip(np.searchsorted(self.keys, key), 0, self.keys.size - 1)
        hit = self.keys[at] == key
        out = self.lists[at]
        out[~hit] = -1
        return out


def _bin_key(bx: IntArray, by: IntArray) -> IntArray:
    """One integer per bin (bins within +-2**30 of the origin)."""
    return (bx + (1 << 30)) * (1 << 31) + (by + (1 << 30))
