"""Turning back in the middle of a hallway: reading a match in terms of the building.

With ``turnaround_spacing_m`` (``--turnarounds``), :func:`hallsnap.snap_odometry` snaps
onto a copy of the map with a turnaround point every few metres along every hallway
(:meth:`~hallsnap.HallwayMap.with_turnaround_points`), so that a device may turn back
anywhere.  The functions here move starts made on the caller's map onto that copy
(:func:`anchor_starts`), and read a path on it back as a building has it: its
intersections (:func:`waypoints`), and where it turned back between them
(:func:`turnarounds`).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hallsnap.map import HallwayMap
from hallsnap.search import SnapResult, Start

if TYPE_CHECKING:
    from hallsnap.pipeline import PathMatch

__all__ = [
    "Turnaround",
    "anchor_starts",
    "excursion_jumps",
    "hallway_ends",
    "route_of",
    "turnarounds",
    "waypoints",
]

ON_LINE_M = 1e-6  # how far off a hallway's line its pieces' ends may be (rounding)


@dataclass(frozen=True, slots=True)
class Turnaround:
    """Where a path turned back in the middle of a hallway.

    Attributes
    ----------
    t_s : float
        Time of the first sample at the turnaround point.
    node : int
        The turnaround point (an index into :attr:`PathMatch.hmap`).
    hallway : tuple of int
        The hallway of the building it lies on: its two intersections, the first being
        the end its pieces run from (for :meth:`HallwayMap.with_turnaround_points`, the
        hallway's first end in the caller's map).
    offset_m : float
        Distance from ``hallway[0]``.
    xy_m : tuple of float
        The point, metres in the map frame.
    """

    t_s: float
    node: int
    hallway: tuple[int, int]
    offset_m: float
    xy_m: tuple[float, float]


def anchor_starts(hmap: HallwayMap, starts: Sequence[Start] | None) -> tuple[Start, ...] | None:
    """Starts made on a map, moved onto its copy with turnaround points ``hmap``.

    A start in the middle of a hallway (``node`` behind it, ``first_hop`` ahead) gets the
    points of ``hmap`` around it on that hallway instead, and its offset from the one
    behind.  Starts at an intersection are unchanged (the copy keeps its indices), and
    so is ``None`` (an unknown start), and a start already on a piece of ``hmap``.

    Examples
    --------
    >>> from hallsnap import HallwayMap, start_at_pose
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
    >>> fine = hmap.with_turnaround_points(spacing_m=2.0)
    >>> s, = anchor_starts(fine, start_at_pose(hmap, 5.0, 0.0, 0.0))
    >>> fine.ids[s.node], fine.ids[s.first_hop], round(s.offset_m, 6)
    ('A~B@4', 'A~B@6', 1.0)
    """
    if starts is None:
        return None
    if not hmap.turnaround.any():
        return tuple(starts)
    return tuple(_anchor(hmap, s) for s in starts)


def _anchor(hmap: HallwayMap, start: Start) -> Start:
    """One start of :func:`anchor_starts`: the piece of its hallway it lies on."""
    if start.first_hop is None:
        return start
    a, b = hmap.xy_m[start.node], hmap.xy_m[start.first_hop]
    length = float(np.hypot(*(b - a)))
    u = (b - a) / length
    ends = hmap.xy_m[hmap.hallways] - a  # (m, 2, 2)
    along = ends @ u
    across = ends[..., 1] * u[0] - ends[..., 0] * u[1]
    lo, hi = along.min(axis=1), along.max(axis=1)
    on = (np.abs(across) <= ON_LINE_M).all(axis=1)
    on &= (lo >= -ON_LINE_M) & (hi <= length + ON_LINE_M) & (lo <= start.offset_m + ON_LINE_M)
    if not on.any():
        return start
    k = int(np.flatnonzero(on)[np.argmax(lo[on])])  # the last piece starting before it
    behind, ahead = hmap.hallways[k][np.argsort(along[k])].tolist()
    offset = max(start.offset_m - float(lo[k]), 0.0)
    return Start(behind, start.heading_rad, start.xy_m, ahead, offset)


def waypoints(
    hmap: HallwayMap, nodes: Sequence[int], *, jumps: Collection[int] = ()
) -> tuple[int, ...]:
    """The intersections of a path, as a building has them.

    ``nodes`` are the points of ``hmap`` a path reached or passed, in order (a
    :attr:`SnapResult.intersections` on :attr:`PathMatch.hmap`).  Turnaround points it
    merely passed straight through are left out, and so is one where it stops, so that
    it ends with the last intersection it reached (or turned back at); one where it
    starts is replaced by the intersection behind it on its hallway, as for a start pose.
    A turnaround point where the path turns back stays.  A point repeated (an excursion
    off the map that came back where it left, :mod:`hallsnap.search.excursions`) is
    listed once; ``jumps`` are the places in ``nodes`` reached by an excursion from the
    one before (:func:`excursion_jumps`), and the path does not turn back across one.
    A path that never leaves its first point (a log all off the map from a start between
    intersections) is that point.

    Examples
    --------
    >>> from hallsnap import HallwayMap
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 9, 0)], [("A", "B")])
    >>> fine = hmap.with_turnaround_points(spacing_m=3.0)
    >>> walk = [fine.index_of(k) for k in ["A~B@3", "A~B@6", "A~B@3", "A"]]
    >>> [fine.ids[i] for i in waypoints(fine, walk)]
    ['A', 'A~B@6', 'A']
    """
    flags = hmap.turnaround
    kept = _distinct(nodes)
    nodes = [nodes[k] for k in kept]
    if not flags.any() or len(nodes) == 1:  # one point: where it stayed, whatever it is
        return tuple(nodes)
    back = np.asarray(_reversals(nodes, _kept_jumps(kept, jumps)), dtype=np.bool_)
    out = [n for n, keep in zip(nodes, ~flags[list(nodes)] | back, strict=True) if keep]
    if flags[nodes[0]]:
        out.insert(0, _far_end(hmap, nodes[0], nodes[1]))
    return tuple(out)


def turnarounds(match: PathMatch) -> tuple[Turnaround, ...]:
    """Every place the path turned back at a turnaround point, in order.

    Examples
    --------
    >>> from hallsnap import HallwayMap, Odometry, snap_odometry, start_at_node
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 30, 0)], [("A", "B")])
    >>> dm, dr = np.r_[0, np.full(48, 0.5)], np.zeros(49)
    >>> dr[25] = np.pi
    >>> run = snap_odometry(hmap, Odometry(np.arange(49.0), dm, dr),
    ...                     start_at_node(hmap, "A", 0.0), turnaround_spacing_m=2.0)
    >>> [(run.hmap.ids[a], run.hmap.ids[b], u.offset_m, u.t_s) for u in turnarounds(run)
    ...  for a, b in [u.hallway]]
    [('A', 'B', 12.0, 24.0)]
    """
    hmap, every = match.hmap, match.result.intersections
    kept = _distinct(every)
    nodes = [every[k] for k in kept]
    jumps = _kept_jumps(kept, excursion_jumps(match.result))
    found = np.flatnonzero(np.asarray(_reversals(nodes, jumps), dtype=np.bool_))
    found = found[hmap.turnaround[np.asarray(nodes)[found]]]
    out = []
    for k in found.tolist():
        node = nodes[k]
        first, second = hallway_ends(hmap, node)
        xy = match.path.vertices_xy_m[kept[k]]  # as placed (excursion_path may refine it)
        out.append(
            Turnaround(
                float(match.path.vertices_t[kept[k]]),  # vertices: the intersections
                node,
                (first, second),
                float(np.hypot(*(xy - hmap.xy_m[first]))),
                (float(xy[0]), float(xy[1])),
            )
        )
    return tuple(out)


def _distinct(nodes: Sequence[int]) -> list[int]:
    """Positions in ``nodes`` of the first of every run of equal ones."""
    return [k for k in range(len(nodes)) if k == 0 or nodes[k] != nodes[k - 1]]


def route_of(hmap: HallwayMap, result: SnapResult) -> tuple[int, ...]:
    """The :func:`waypoints` of a result: its intersections, excursions taken into account."""
    return waypoints(hmap, result.intersections, jumps=excursion_jumps(result))


def excursion_jumps(result: SnapResult) -> tuple[int, ...]:
    """The places in ``result.intersections`` that an excursion off the map landed on."""
    at, out = 0, []
    for s in result.segments:
        at += len(s.nodes) - 1
        if s.off_map and len(s.nodes) > 1:
            out.append(at)
    return tuple(out)


def _kept_jumps(kept: Sequence[int], jumps: Collection[int]) -> set[int]:
    """``jumps`` as places among the ``kept`` nodes (a jump to the same point is none)."""
    where = {k: i for i, k in enumerate(kept)}
    return {where[j] for j in jumps if j in where}


def _reversals(nodes: Sequence[int], jumps: Collection[int] = ()) -> list[bool]:
    """Whether the path turns straight back at each of ``nodes`` (never at its ends).

    Not where it arrived, or leaves, by an excursion (a place in ``jumps``).
    """
    inner = [
        a == b and k not in jumps and k + 1 not in jumps
        for k, (a, b) in enumerate(zip(nodes[:-2], nodes[2:], strict=True), start=1)
    ]
    return [False, *inner, False] if len(nodes) > 1 else [False]


def hallway_ends(hmap: HallwayMap, node: int) -> tuple[int, int]:
    """The intersections at the ends of the hallway turnaround point ``node`` lies on.

    The first is the one reached through the piece that ends at ``node`` (with
    :meth:`HallwayMap.with_turnaround_points`, the hallway's first end).
    """
    h = hmap.hallways
    near = _neighbours(hmap, node)  # two: the constructor checks it
    arriving = h[h[:, 1] == node, 0]
    before = int(arriving[0]) if arriving.size else near[0]
    near.remove(before)
    return _walk(hmap, node, before), _walk(hmap, node, near[0])


def _neighbours(hmap: HallwayMap, node: int) -> list[int]:
    h = hmap.hallways
    return [int(v) for v in np.concatenate([h[h[:, 0] == node, 1], h[h[:, 1] == node, 0]])]


def _walk(hmap: HallwayMap, node: int, step: int) -> int:
    """From ``node`` through ``step``, on through turnaround points to an intersection."""
    prev, cur = node, step
    while hmap.turnaround[cur]:
        prev, cur = cur, next(v for v in _neighbours(hmap, cur) if v != prev)
    return cur


def _far_end(hmap: HallwayMap, node: int, other: int) -> int:
    """The end of turnaround point ``node``'s hallway on the far side from ``other``.

    ``other`` is one of ``node``'s two neighbours, on the same hallway.
    """
    first, second = hallway_ends(hmap, node)
    d_other = np.hypot(*(hmap.xy_m[other] - hmap.xy_m[first]))
    d_node = np.hypot(*(hmap.xy_m[node] - hmap.xy_m[first]))
    return first if d_other > d_node else second
