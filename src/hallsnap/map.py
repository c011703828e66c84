"""Hallway maps: intersections joined by straight hallways (paper, section 4.1).

A :class:`HallwayMap` holds intersection points (metres, in the map frame) and the
straight hallways between them.  Snapping needs, from every intersection, the places a
straight trajectory segment can end: the neighbours, and also every intersection reached
by going *straight through* one or more intersections without turning (the paper's
Fig. 3 weighs hallway (0, 5) against (0, 10) from the same start).  :meth:`HallwayMap.moves`
enumerates those straight runs once, as flat arrays a search can index.

Examples
--------
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records(
...     [("A", 0.0, 0.0), ("B", 0.0, 5.0), ("C", 0.0, 10.0), ("D", 5.0, 5.0)],
...     [("A", "B"), ("B", "C"), ("B", "D")],
... )
>>> moves = hmap.moves()
>>> sorted(hmap.ids[e] for e in moves.end[moves.starting_at(hmap.index_of("A"))])
['B', 'C']
"""

from __future__ import annotations

import operator
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypeVar, overload

import numpy as np
from numpy.typing import NDArray

from hallsnap.arrays import concat_ranges
from hallsnap.errors import MapError
from hallsnap.geometry import wrap_angle

__all__ = ["HallwayMap", "Moves", "PoseOnHallway", "RunNodes"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MIN_HALLWAY_M = 1e-3
NEAR_M = 0.5  # hallways this much farther than the nearest may still hold a start pose
TURNAROUND_STRAIGHT_RAD = 1e-6  # a turnaround point's hallways meet at least pi minus this
MAX_PIECES = 1e9  # turnaround pieces of one hallway: far beyond memory, far below int64


A = TypeVar("A", bound=NDArray[Any])


def _readonly(a: A) -> A:
    a.setflags(write=False)
    return a


class RunNodes(Sequence[tuple[int, ...]]):
    """The intersections of every run, stored flat: ``nodes[k]`` is run ``k``'s, a tuple.

    Examples
    --------
    >>> nodes = RunNodes(np.array([0, 1, 1, 2, 3]), np.array([0, 2, 5]))
    >>> len(nodes), nodes[1], list(nodes)
    (2, (1, 2, 3), [(0, 1), (1, 2, 3)])
    """

    __slots__ = ("_at", "_flat")

    def __init__(self, flat: IntArray, at: IntArray) -> None:
        self._flat, self._at = flat, at

    def __len__(self) -> int:
        return int(self._at.size - 1)

    @overload
    def __getitem__(self, k: int) -> tuple[int, ...]: ...

    @overload
    def __getitem__(self, k: slice) -> list[tuple[int, ...]]: ...

    def __getitem__(self, k: int | slice) -> tuple[int, ...] | list[tuple[int, ...]]:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        i = operator.index(k)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"run {k} of {len(self)}")
        return tuple(self._flat[self._at[i] : self._at[i + 1]].tolist())


@dataclass(frozen=True, slots=True, eq=False)
class Moves:
    """Every straight run from every intersection, as flat arrays.

    A *move* leaves intersection ``start`` along one hallway and ends at ``end``,
    possibly passing straight through intersections on the way (each bend at most the
    map's straight-through tolerance).  Moves are sorted by ``start``; use
    :meth:`starting_at` to get the moves leaving one intersection.

    Attributes
    ----------
    start, end : ndarray of int, shape (k,)
        Intersection indices where the move begins and ends.
    second : ndarray of int, shape (k,)
        The intersection at the far end of the move's first hallway.
    heading_out_rad : ndarray, shape (k,)
        Direction of the first hallway of the move (where the device heads after its turn).
    heading_in_rad : ndarray, shape (k,)
        Direction of the last hallway (the device's heading on arrival).
    length_m : ndarray, shape (k,)
        Length along the hallways.
    nodes : RunNodes
        The intersections of each move in order, ``start`` and ``end`` included:
        ``nodes[k]`` is a tuple of int.
    offsets : ndarray of int, shape (n + 1,)
        ``offsets[i]:offsets[i + 1]`` are the moves leaving intersection ``i``.
    before_end : ndarray of int, shape (k,)
        The intersection before ``end`` (the far end of the move's last hallway).
    """

    start: IntArray
    end: IntArray
    second: IntArray
    heading_out_rad: FloatArray
    heading_in_rad: FloatArray
    length_m: FloatArray
    nodes: RunNodes
    offsets: IntArray
    before_end: IntArray

    def starting_at(self, node: int) -> IntArray:
        """Indices of the moves that leave intersection ``node``."""
        return np.arange(self.offsets[node], self.offsets[node + 1], dtype=np.int64)

    def __len__(self) -> int:
        return int(self.start.size)


@dataclass(frozen=True, slots=True, eq=False)
class PoseOnHallway:
    """Where a pose lies on the map: on hallway ``behind``→``ahead``, ``offset_m`` from ``behind``.

    Attributes
    ----------
    behind, ahead : int
        Intersection indices of the hallway's ends, ordered along the pose's heading.
    offset_m : float
        Distance from ``behind`` to the projection of the pose on the hallway.
    distance_m : float
        Distance from the pose to the hallway.
    xy_m : ndarray, shape (2,)
        The projected position.
    """

    behind: int
    ahead: int
    offset_m: float
    distance_m: float
    xy_m: FloatArray


@dataclass(frozen=True, slots=True, eq=False)
class HallwayMap:
    """Intersections (id, x, y in metres) joined by straight hallways.

    Build one with :meth:`from_records` or a loader in :mod:`hallsnap.io`; the
    constructor validates its arrays and makes them read-only.

    Parameters
    ----------
    ids : tuple of str
        Intersection ids, unique.
    xy_m : ndarray, shape (n, 2)
        Intersection positions in metres.
    hallways : ndarray of int, shape (m, 2)
        Pairs of intersection indices, one row per hallway, undirected.
    name : str, optional
        A label for plots and reports.
    turnaround : ndarray of bool, shape (n,), optional
        Which points are *turnaround points*: not intersections of the building but points
        in the middle of a hallway where the device may turn back (see
        :meth:`with_turnaround_points`).  Each joins exactly two hallways in a straight
        line.  Default: none (an empty array is taken as all False).

    Raises
    ------
    MapError
        No intersections or hallways, duplicate ids, non-finite coordinates, an index out
        of range, a self-loop, a zero-length or duplicate hallway, a ``turnaround`` of the
        wrong shape or one that does not join two hallways in a straight line.
    """

    ids: tuple[str, ...]
    xy_m: FloatArray
    hallways: IntArray
    name: str = ""
    turnaround: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=np.bool_))
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        xy = np.array(self.xy_m, dtype=np.float64, copy=True)
        edges = np.array(self.hallways, dtype=np.int64, copy=True).reshape(-1, 2)
        _check_points(self.ids, xy)
        _check_hallways(self.ids, xy, edges)
        turn = _check_turnaround(self.ids, xy, edges, self.turnaround)
        object.__setattr__(self, "xy_m", _readonly(xy))
        object.__setattr__(self, "hallways", _readonly(edges))
        object.__setattr__(self, "turnaround", _readonly(turn))
        object.__setattr__(self, "_index", {k: i for i, k in enumerate(self.ids)})

    @classmethod
    def from_records(
        cls,
        intersections: Iterable[tuple[str | int, float, float]],
        hallways: Iterable[tuple[str | int, str | int]],
        *,
        name: str = "",
    ) -> HallwayMap:
        """Build a map from ``(id, x, y)`` rows and ``(id, id)`` hallway pairs.

        Integer ids are turned into strings.

        Examples
        --------
        >>> hmap = HallwayMap.from_records([(1, 0, 0), (2, 10, 0)], [(1, 2)], name="corridor")
        >>> hmap.ids, hmap.hallway_lengths_m().tolist()
        (('1', '2'), [10.0])
        """
        rows = [(str(i), float(x), float(y)) for i, x, y in intersections]
        ids = tuple(r[0] for r in rows)
        xy = np.array([(r[1], r[2]) for r in rows], dtype=np.float64).reshape(-1, 2)
        _check_points(ids, xy)
        index = {k: i for i, k in enumerate(ids)}
        pairs = []
        for n, (a, b) in enumerate(hallways):
            for end in (a, b):
                if str(end) not in index:
                    raise MapError(f"hallway {n}: unknown intersection id {str(end)!r}")
            pairs.append((index[str(a)], index[str(b)]))
        return cls(ids, xy, np.array(pairs, dtype=np.int64).reshape(-1, 2), name=name)

    def __len__(self) -> int:
        return len(self.ids)

    def index_of(self, node_id: str | int) -> int:
        """Index of intersection ``node_id``.

        Raises
        ------
        MapError
            If the map has no such intersection.
        """
        try:
            return self._index[str(node_id)]
        except KeyError:
            shown = ", ".join(self.ids[:8]) + (", ..." if len(self.ids) > 8 else "")
            raise MapError(
                f"unknown intersection {str(node_id)!r}; the map has: {shown}"
            ) from None

    def hallway_lengths_m(self) -> FloatArray:
        """Length of every hallway, shape (m,)."""
        d = self.xy_m[self.hallways[:, 1]] - self.xy_m[self.hallways[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])

    def headings_from(self, node: int) -> FloatArray:
        """Directions (rad) of the hallways leaving intersection ``node``."""
        a, b = self.hallways[:, 0], self.hallways[:, 1]
        other = np.concatenate([b[a == node], a[b == node]])
        d = self.xy_m[other] - self.xy_m[node]
        return np.asarray(np.arctan2(d[:, 1], d[:, 0]), dtype=np.float64)

    def moves(
        self, *, straight_tolerance_deg: float = 10.0, max_length_m: float = np.inf
    ) -> Moves:
        """Enumerate every straight run from every intersection.

        A run follows one hallway, then keeps going through an intersection into a
        hallway whose direction differs by at most ``straight_tolerance_deg`` from the one
        it arrived on, and so on; every intersection it reaches is a candidate end.

        Parameters
        ----------
        straight_tolerance_deg : float, keyword-only
            Largest bend, in degrees, still counted as going straight through.
        max_length_m : float, keyword-only
            Runs through intersections stop growing beyond this length (every single
            hallway is a run whatever its length).  A long corridor with many doors has
            a number of runs that grows with the square of its intersections; a search
            whose longest segment is far shorter needs none of the long ones.

        Returns
        -------
        Moves
        """
        if not 0.0 <= straight_tolerance_deg < 90.0:
            raise MapError(
                "straight_tolerance_deg: expected a value in [0, 90), "
                f"got {straight_tolerance_deg}"
            )
        return _enumerate_moves(self, np.radians(straight_tolerance_deg), max_length_m)

    def smallest_turn_rad(self, *, straight_tolerance_deg: float = 10.0) -> float:
        """The smallest turn a device can make from one hallway into another.

        Passing straight through (a bend within ``straight_tolerance_deg``) and turning
        back into the same hallway do not count.  On a grid this is 90 degrees; a
        45-degree hallway makes it 45.  ``pi`` when the map has no turns at all.

        Examples
        --------
        >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 20, 0),
        ...                                 ("D", 20, 10)], [("A", "B"), ("B", "C"), ("B", "D")])
        >>> round(float(np.degrees(hmap.smallest_turn_rad())), 1)
        45.0
        """
        src, dst = _directed_hallways(self)
        d = self.xy_m[dst] - self.xy_m[src]
        heading = np.arctan2(d[:, 1], d[:, 0])
        came, leave = _fan_out(src, src, len(self))
        turn = np.abs(wrap_angle(heading[leave] - (heading[came] + np.pi)))
        # neither back into the same hallway nor straight through
        turn = turn[(came != leave) & (turn > np.radians(straight_tolerance_deg))]
        return min(np.pi, float(turn.min(initial=np.inf)))

    def count_with_turnaround_points(self, *, spacing_m: float) -> int:
        """How many points :meth:`with_turnaround_points` would give, without building it.

        Raises
        ------
        MapError
            If ``spacing_m`` is not a positive finite number.

        Examples
        --------
        >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 15, 0), ("C", 15, 3)],
        ...                                [("A", "B"), ("B", "C")])
        >>> hmap.count_with_turnaround_points(spacing_m=5.0)
        5
        """
        pieces = _pieces(self.hallway_lengths_m(), spacing_m)
        return len(self) + int(np.sum(pieces - 1))

    def with_turnaround_points(self, *, spacing_m: float) -> HallwayMap:
        """A copy of the map with turnaround points every ``spacing_m`` along its hallways.

        A device that turns back in the middle of a hallway cannot be snapped onto a map
        whose runs all end at intersections.  A turnaround point joins two pieces of one
        hallway in a straight line, so a search can only pass straight through it or turn
        back there.  Each hallway of length ``L`` is cut into ``round(L / spacing_m)``
        equal pieces (so 0.83 to 1.25 ``spacing_m`` long); hallways shorter than
        ``2 * spacing_m`` are not cut, since a point on them would be less than a spacing
        from an intersection where the device can already turn back.

        The result keeps the map's points (with their indices, ids and flags) first, then
        the new points hallway by hallway, each hallway's from its first end (as
        :attr:`hallways` lists it) to its second.  Their ids name the hallway's ends and the
        distance from the first, ``"A~B@7.5"`` (to 0.1 m, finer for spacings under 0.2 m).
        The pieces of a hallway take its place in :attr:`hallways`, in order, each from the
        end nearer the hallway's first end; uncut hallways are kept as they are.

        Parameters
        ----------
        spacing_m : float, keyword-only
            The distance wanted between turnaround points, metres.

        Raises
        ------
        MapError
            If ``spacing_m`` is not a positive finite number.  (A new id that the map
            already has, e.g. from ids with ``~`` and ``@``, gets a ``'`` added.)

        Examples
        --------
        >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 15, 0), ("C", 15, 3)],
        ...                                [("A", "B"), ("B", "C")], name="L")
        >>> fine = hmap.with_turnaround_points(spacing_m=5.0)
        >>> fine.ids, fine.turnaround.tolist()
        (('A', 'B', 'C', 'A~B@5', 'A~B@10'), [False, False, False, True, True])
        >>> [(fine.ids[i], fine.ids[j]) for i, j in fine.hallways.tolist()]
        [('A', 'A~B@5'), ('A~B@5', 'A~B@10'), ('A~B@10', 'B'), ('B', 'C')]
        """
        length = self.hallway_lengths_m()
        pieces = _pieces(length, spacing_m)
        new = pieces - 1  # points inside each hallway
        hall = np.repeat(np.arange(length.size, dtype=np.int64), new)
        k = concat_ranges(np.ones(length.size, dtype=np.int64), new)  # 1 .. pieces - 1
        fraction = k / pieces[hall]
        a, b = self.xy_m[self.hallways[hall, 0]], self.xy_m[self.hallways[hall, 1]]
        xy = np.vstack([self.xy_m, a + (b - a) * fraction[:, None]])
        ids = (*self.ids, *_turnaround_ids(self, hall, fraction * length[hall], spacing_m))
        chain = _hallway_chains(self.hallways, pieces, len(self))
        turn = np.concatenate([self.turnaround, np.ones(hall.size, dtype=np.bool_)])
        return HallwayMap(ids, xy, chain, name=self.name, turnaround=turn)

    def locate_pose(self, x_m: float, y_m: float, heading_rad: float) -> PoseOnHallway:
        """Project a pose onto the hallway it most plausibly lies on.

        Hallways more than 45 degrees off the heading are not considered.  Among the
        rest, those within 0.5 m of the nearest are close enough to be the one (near an
        intersection, several are), and the best aligned of them wins.  The hallway's
        ends are ordered along the heading.

        Raises
        ------
        MapError
            If no hallway runs within 45 degrees of the heading.

        Examples
        --------
        >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
        >>> p = hmap.locate_pose(3.0, 0.4, 3.1)
        >>> hmap.ids[p.behind], hmap.ids[p.ahead], round(p.offset_m, 2), round(p.distance_m, 2)
        ('B', 'A', 7.0, 0.4)
        """
        a = self.xy_m[self.hallways[:, 0]]
        b = self.xy_m[self.hallways[:, 1]]
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        u = np.clip(((x_m - a[:, 0]) * d[:, 0] + (y_m - a[:, 1]) * d[:, 1]) / length**2, 0, 1)
        proj = a + u[:, None] * d
        dist = np.hypot(proj[:, 0] - x_m, proj[:, 1] - y_m)
        off = np.abs(wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - heading_rad))
        aligned = (off <= np.pi / 4) | (off >= 3 * np.pi / 4)
        if not aligned.any():
            raise MapError(
                f"no hallway runs within 45 degrees of heading {np.degrees(heading_rad):.1f}"
            )
        dist = np.where(aligned, dist, np.inf)
        misalignment = np.minimum(off, np.pi - off)
        near = dist <= dist.min() + NEAR_M
        k = int(np.argmin(np.where(near, misalignment, np.inf)))
        forward = off[k] <= np.pi / 4
        i, j = (int(self.hallways[k, 0]), int(self.hallways[k, 1]))
        behind, ahead = (i, j) if forward else (j, i)
        offset = float(u[k] * length[k]) if forward else float((1 - u[k]) * length[k])
        return PoseOnHallway(behind, ahead, offset, float(dist[k]), _readonly(proj[k].copy()))


def _pieces(length: FloatArray, spacing_m: float) -> IntArray:
    """Into how many pieces :meth:`HallwayMap.with_turnaround_points` cuts each hallway."""
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise MapError(f"spacing_m: expected a positive finite distance, got {spacing_m}")
    pieces = np.where(length >= 2 * spacing_m, np.round(length / spacing_m), 1)
    if not np.all(pieces <= MAX_PIECES):  # also NaN; beyond, int64 would wrap
        raise MapError(
            f"spacing_m: {spacing_m:g} m cuts a hallway of {float(np.max(length)):.3g} m into "
            f"more than {MAX_PIECES:.0e} pieces"
        )
    return np.asarray(pieces, dtype=np.int64)


def _check_points(ids: Sequence[str], xy: FloatArray) -> None:
    if len(ids) == 0:
        raise MapError("intersections: expected at least one intersection, got none")
    if xy.shape != (len(ids), 2):
        raise MapError(f"intersections: expected {len(ids)} (x, y) pairs, got shape {xy.shape}")
    seen: dict[str, int] = {}
    for i, k in enumerate(ids):
        if not isinstance(k, str) or not k:
            raise MapError(f"intersection {i}: expected a non-empty string id, got {k!r}")
        if k in seen:
            raise MapError(
                f"intersection {i}: duplicate id {k!r} (first used by intersection {seen[k]})"
            )
        seen[k] = i
    bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
    if bad.size:
        raise MapError(
            f"intersection {ids[bad[0]]!r}: expected finite x and y, got {xy[bad[0]].tolist()}"
        )


def _check_turnaround(
    ids: Sequence[str], xy: FloatArray, edges: IntArray, turnaround: NDArray[Any]
) -> NDArray[np.bool_]:
    """The turnaround flags as a fresh boolean array, checked (see :class:`HallwayMap`)."""
    flags = np.array(turnaround, copy=True).reshape(-1)
    if flags.size == 0:
        return np.zeros(len(ids), dtype=np.bool_)
    if flags.shape != (len(ids),) or flags.dtype.kind not in "bi":
        raise MapError(
            f"turnaround: expected {len(ids)} booleans (one per point), got "
            f"{flags.size} of type {flags.dtype}"
        )
    flags = flags.astype(np.bool_)
    degree = np.bincount(edges.ravel(), minlength=len(ids))
    bad = np.flatnonzero(flags & (degree != 2))
    if bad.size:
        raise MapError(
            f"turnaround point {ids[bad[0]]!r}: expected exactly two hallways, got "
            f"{degree[bad[0]]}"
        )
    src = np.concatenate([edges[:, 0], edges[:, 1]])
    dst = np.concatenate([edges[:, 1], edges[:, 0]])
    mine = flags[src]
    order = np.argsort(src[mine], kind="stable")
    node, other = src[mine][order].reshape(-1, 2), dst[mine][order].reshape(-1, 2)
    d1, d2 = xy[other[:, 0]] - xy[node[:, 0]], xy[other[:, 1]] - xy[node[:, 0]]
    bend = np.abs(wrap_angle(np.arctan2(d1[:, 1], d1[:, 0]) - np.arctan2(d2[:, 1], d2[:, 0])))
    crooked = np.flatnonzero(bend < np.pi - TURNAROUND_STRAIGHT_RAD)
    if crooked.size:
        k = crooked[0]
        raise MapError(
            f"turnaround point {ids[node[k, 0]]!r}: expected its two hallways in a straight "
            f"line, they meet at {np.degrees(bend[k]):.1f} degrees"
        )
    return flags


def _turnaround_ids(
    hmap: HallwayMap, hall: IntArray, offset_m: FloatArray, spacing_m: float
) -> list[str]:
    """``"A~B@7.5"`` for each new point: its hallway's ends and its distance from the first."""
    digits = max(1, int(np.ceil(-np.log10(spacing_m / 2))))
    ends = np.asarray(hmap.ids, dtype=object)[hmap.hallways[hall]]
    text = np.char.mod(f"%.{digits}f", offset_m)
    text = np.char.rstrip(np.char.rstrip(text, "0"), ".")  # 7.50 -> 7.5, 8.0 -> 8
    names = ends[:, 0] + "~" + ends[:, 1] + "@" + text.astype(object)
    return _unique([str(n) for n in names], set(hmap.ids))


def _unique(names: list[str], taken: set[str]) -> list[str]:
    """``names`` with a ``'`` added to any already ``taken`` (or repeated), until unique."""
    out = []
    for name in names:
        while name in taken:
            name += "'"
        taken.add(name)
        out.append(name)
    return out


def _hallway_chains(hallways: IntArray, pieces: IntArray, n: int) -> IntArray:
    """The pieces of every hallway cut into ``pieces`` (see ``with_turnaround_points``).

    Hallway ``(i, j)`` becomes ``(i, p1), (p1, p2), ..., (pk, j)``, where the new points
    are numbered from ``n`` on, hallway by hallway.
    """
    size = pieces + 1  # points along each hallway, ends included
    first = np.cumsum(size) - size
    chain = np.empty(int(size.sum()), dtype=np.int64)
    inside = np.ones(chain.size, dtype=np.bool_)
    inside[first] = inside[first + pieces] = False
    chain[first], chain[first + pieces] = hallways[:, 0], hallways[:, 1]
    chain[inside] = n + np.arange(int(inside.sum()), dtype=np.int64)
    last = np.zeros(chain.size, dtype=np.bool_)
    last[first + pieces] = True
    return np.column_stack([chain[:-1], chain[1:]])[~last[:-1]]


def _check_hallways(ids: Sequence[str], xy: FloatArray, edges: IntArray) -> None:
    if edges.shape[0] == 0:
        raise MapError("hallways: expected at least one hallway, got none")
    out = np.flatnonzero(((edges < 0) | (edges >= len(ids))).any(axis=1))
    if out.size:
        raise MapError(f"hallway {out[0]}: intersection index out of range: {edges[out[0]]}")
    loops = np.flatnonzero(edges[:, 0] == edges[:, 1])
    if loops.size:
        node = ids[edges[loops[0], 0]]
        raise MapError(f"hallway {loops[0]}: self-loop {node!r}-{node!r}")
    d = xy[edges[:, 1]] - xy[edges[:, 0]]
    short = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) < MIN_HALLWAY_M)
    if short.size:
        i, j = edges[short[0]]
        raise MapError(
            f"hallway {short[0]} ({ids[i]!r}-{ids[j]!r}): expected a length of at least "
            f"{MIN_HALLWAY_M} m, got {np.hypot(*d[short[0]]):.3g} m"
        )
    key = np.sort(edges, axis=1)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = key[first[np.argmax(counts > 1)]]
        raise MapError(f"hallways: duplicate hallway {ids[dup[0]]!r}-{ids[dup[1]]!r}")


class _Level(NamedTuple):
    """The runs of one length in hallways, grown together (see :func:`_grow_runs`).

    ``chain`` (k, depth + 1) holds each run's intersections, ``edge`` its last directed
    hallway, ``length_m`` its length and ``parent`` the run of the level before that it
    extends (for the first level, the run itself).
    """

    chain: IntArray
    edge: IntArray
    length_m: FloatArray
    parent: IntArray


def _enumerate_moves(hmap: HallwayMap, tol_rad: float, max_length_m: float) -> Moves:
    """Every straight run, in the order of a depth-first walk from each intersection.

    The runs are grown breadth first, as arrays, one hallway more per level; their
    depth-first (pre-order) positions are then computed from the sizes of the subtrees.
    """
    src, dst = _directed_hallways(hmap)
    d = hmap.xy_m[dst] - hmap.xy_m[src]
    step_m = np.hypot(d[:, 0], d[:, 1])
    follow = _straight_continuations(src, dst, np.arctan2(d[:, 1], d[:, 0]), tol_rad, len(hmap))
    levels = _grow_runs(src, dst, step_m, follow, max_length_m)
    return _moves_from_levels(levels, _preorder(levels), hmap.xy_m, len(hmap))


def _directed_hallways(hmap: HallwayMap) -> tuple[IntArray, IntArray]:
    """Both directions of every hallway, grouped by where they leave from.

    Within one intersection the hallways keep the order of ``hmap.hallways``.
    """
    pairs = np.stack([hmap.hallways, hmap.hallways[:, ::-1]], axis=1).reshape(-1, 2)
    order = np.argsort(pairs[:, 0], kind="stable")
    return pairs[order, 0], pairs[order, 1]


def _fan_out(src: IntArray, at: IntArray, n: int) -> tuple[IntArray, IntArray]:
    """Every directed hallway leaving ``at[k]``, for every ``k``, as pairs ``(k, e)``.

    ``src`` (grouped, see :func:`_directed_hallways`) gives where each hallway leaves
    from and ``n`` bounds the intersection indices.  The pairs are ordered by ``k``, then
    by ``e``.
    """
    leaving = np.searchsorted(src, np.arange(n + 1))
    first = leaving[at]
    counts = leaving[at + 1] - first
    k = np.repeat(np.arange(at.size, dtype=np.int64), counts)
    return k, concat_ranges(first, counts)


def _straight_continuations(
    src: IntArray, dst: IntArray, heading_rad: FloatArray, tol_rad: float, n: int
) -> tuple[IntArray, IntArray]:
    """For every directed hallway ``e``, the directed hallways leaving its end straight on.

    Parameters
    ----------
    src, dst : ndarray of int, shape (m,)
        Directed hallways, grouped by ``src`` (see :func:`_directed_hallways`).
    heading_rad : ndarray, shape (m,)
        Their directions.
    tol_rad : float
        Largest bend still straight on.
    n : int
        The number of intersections.

    Returns
    -------
    offsets : ndarray of int, shape (m + 1,)
    follow : ndarray of int
        ``follow[offsets[e]:offsets[e + 1]]`` continue ``e``, in the order of ``src``.
    """
    arriving, out = _fan_out(src, dst, n)
    bend = np.abs(wrap_angle(heading_rad[out] - heading_rad[arriving]))
    keep = (dst[out] != src[arriving]) & (bend <= tol_rad)
    offsets = np.r_[0, np.cumsum(np.bincount(arriving[keep], minlength=src.size))]
    return offsets.astype(np.int64), out[keep]


def _grow_runs(
    src: IntArray,
    dst: IntArray,
    step_m: FloatArray,
    follow: tuple[IntArray, IntArray],
    max_length_m: float,
) -> list[_Level]:
    """All straight runs, level by level: every hallway, then one hallway longer, and so on.

    A run is extended by every straight-on hallway that keeps it within ``max_length_m``
    and does not come back to one of its intersections.  Within a level, the runs are
    grouped by the run they extend, in the order of ``follow``.
    """
    every = np.arange(src.size, dtype=np.int64)
    level = _Level(np.stack([src, dst], axis=1), every, step_m, every)
    levels = [level]
    while True:
        level = _extend(level, dst, step_m, follow, max_length_m)
        if not level.edge.size:
            return levels
        levels.append(level)


def _extend(
    level: _Level,
    dst: IntArray,
    step_m: FloatArray,
    follow: tuple[IntArray, IntArray],
    max_length_m: float,
) -> _Level:
    """The runs one hallway longer than those of ``level`` (see :func:`_grow_runs`)."""
    offsets, onward = follow
    counts = offsets[level.edge + 1] - offsets[level.edge]
    parent = np.repeat(np.arange(level.edge.size, dtype=np.int64), counts)
    edge = onward[concat_ranges(offsets[level.edge], counts)]
    length = level.length_m[parent] + step_m[edge]
    short = length <= max_length_m
    parent, edge, length = parent[short], edge[short], length[short]
    before = level.chain[parent]
    fresh = ~(before == dst[edge][:, None]).any(axis=1)
    chain = np.concatenate([before[fresh], dst[edge[fresh], None]], axis=1)
    return _Level(chain, edge[fresh], length[fresh], parent[fresh])


def _preorder(levels: list[_Level]) -> list[IntArray]:
    """Where each run of each level comes in a depth-first walk of all of them.

    Each run is followed by the runs that extend it (its subtree), those of its first
    extension first; so a run's place is its parent's, plus one, plus the sizes of the
    subtrees of its earlier siblings.
    """
    sizes = [np.ones(levels[-1].edge.size, dtype=np.int64)]
    for upper, lower in zip(levels[-2::-1], levels[:0:-1], strict=True):
        below = np.bincount(lower.parent, weights=sizes[0], minlength=upper.edge.size)
        sizes.insert(0, 1 + below.astype(np.int64))
    places = [np.cumsum(sizes[0]) - sizes[0]]
    for level, size in zip(levels[1:], sizes[1:], strict=True):
        before = np.cumsum(size) - size
        siblings = before - before[np.searchsorted(level.parent, level.parent)]
        places.append(places[-1][level.parent] + 1 + siblings)
    return places


def _moves_from_levels(
    levels: list[_Level], places: list[IntArray], xy: FloatArray, n: int
) -> Moves:
    """Put the runs of every level in their depth-first ``places`` and describe them."""
    order = np.empty(sum(p.size for p in places), dtype=np.int64)
    order[np.concatenate(places)] = np.arange(order.size)

    def gather(column: int) -> IntArray:
        return np.concatenate([lv.chain[:, column] for lv in levels])[order]

    start, second, end, before_end = gather(0), gather(1), gather(-1), gather(-2)
    length = np.concatenate([lv.length_m for lv in levels])[order]
    width = np.concatenate([np.full(lv.edge.size, lv.chain.shape[1]) for lv in levels])
    at = np.r_[0, np.cumsum(width[order])].astype(np.int64)
    flat = np.empty(int(at[-1]), dtype=np.int64)
    for lv, place in zip(levels, places, strict=True):
        flat[at[place][:, None] + np.arange(lv.chain.shape[1])] = lv.chain
    d_out = xy[second] - xy[start]
    d_in = xy[end] - xy[before_end]
    offsets = np.searchsorted(start, np.arange(n + 1)).astype(np.int64)
    return Moves(
        start=_readonly(start),
        end=_readonly(end),
        second=_readonly(second),
        heading_out_rad=_readonly(np.arctan2(d_out[:, 1], d_out[:, 0])),
        heading_in_rad=_readonly(np.arctan2(d_in[:, 1], d_in[:, 0])),
        length_m=_readonly(length),
        nodes=RunNodes(_readonly(flat), _readonly(at)),
        offsets=_readonly(offsets),
        before_end=_readonly(before_end),
    )
