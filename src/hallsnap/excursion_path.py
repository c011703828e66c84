"""Placing the samples of a path with excursions off the map (rooms).

:func:`hallsnap.search.excursions.snap_excursions` returns runs and excursions.  A run's
samples go along it by their progress along their chord (so a device that stops, stops);
an excursion's go where its dead reckoning puts them, turned into the map by the heading
the device left with, and bent, in proportion to the samples, so that they end where the
excursion landed (not bent if the log ends off the map).  The path is on the map except
during excursions.

The search's points are a turnaround point every metre or so: it lands an excursion on
the nearest, ends a run on one, and goes on from there, so the remainder is dropped every
time, and through a chain of room visits along one corridor that adds up.  So the
placement refines each point a piece ends at, within half a spacing of it and along its
hallway: an excursion's to where its dead reckoning puts it, a run's by the difference
between its chord and the run, each from where the piece before it ended.  Intersections
stay where the map has them.  The search's decisions stay as they are.  On the real
fr079 log, where landings lost 0.3 m each along its one corridor, that takes
``--excursions`` from 45 to 48 % of the keyframes within 2 m (64 to 65 % on corridors);
over nine settings of the search (as is, each excursion cost at half or 1.5 times, at
most 4 or 12 chords; ``benchmarks/excursion_sweep.py``) from 29.5 to 31.4 % on average
(45.1 to 47.2 %), lower in none; aces stays at 100 %, intel goes from 99.5 to 98.9 %
(99.2 to 98.4 % on corridors).

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, Odometry, start_at_node
>>> from hallsnap.chords import segment_chords
>>> from hallsnap.search.excursions import snap_excursions
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0)], [("A", "B")])
>>> fine = hmap.with_turnaround_points(spacing_m=1.0)
>>> q = np.pi / 2
>>> dm = np.r_[np.ones(10), 0, np.ones(4), 0, np.ones(4), 0, np.ones(10)]
>>> dr = np.zeros(dm.size)
>>> dr[[10, 15, 20]] = q, 2 * q, q                # 4 m into a room on the left, and back
>>> odo = Odometry(np.arange(dm.size, dtype=float), dm, dr)
>>> result = snap_excursions(fine, segment_chords(odo), start_at_node(fine, "A", 0.0))
>>> path = place_excursions(fine, odo, result)
>>> [round(float(v), 3) for v in (path.x[13], path.y[13], path.x[-1], path.y[-1])]
[10.0, 3.0, 20.0, 0.0]
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, run_polyline
from hallsnap.search.result import SnapResult
from hallsnap.turnarounds import hallway_ends

__all__ = ["place_excursions"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def place_excursions(hmap: HallwayMap, odometry: Odometry, result: SnapResult) -> SnappedPath:
    """Place every odometry sample on a path of runs and excursions.

    Parameters
    ----------
    hmap : HallwayMap
        The map ``result`` was found on.
    odometry : Odometry
        The log whose chords were snapped.
    result : SnapResult
        From :func:`~hallsnap.search.excursions.snap_excursions`.

    Returns
    -------
    SnappedPath
        With :attr:`~SnappedPath.off_map` set on the excursions' samples, whose
        ``theta`` is the dead-reckoned heading turned into the map (not the direction of
        travel, while backing up).
    """
    track = _Track.of(odometry, result)
    vx, vy, v_arc, seg_vertex = run_polyline(hmap, result)
    turn = _turns_into_map(hmap, result, track)
    vertices = _refined(hmap, result, track, turn, np.column_stack([vx, vy]), v_arc, seg_vertex)
    share = track.share()
    arc = v_arc[seg_vertex[:-1]][track.piece] + share * np.diff(v_arc[seg_vertex])[track.piece]
    at = _legs(v_arc, seg_vertex, arc, track.piece)
    px, py = _along_legs(vertices, v_arc, arc, at)
    heading = _leg_headings(vx, vy, at, result)  # the map's directions: refining keeps them
    vx, vy = vertices[:, 0], vertices[:, 1]
    off = track.off[track.piece]
    inside = np.flatnonzero(off)
    if inside.size:
        px[inside], py[inside], heading[inside] = _off_map(
            vertices, seg_vertex, result, track, turn, share, inside
        )
    reached = np.searchsorted(np.maximum.accumulate(arc), v_arc - 1e-9, side="left")
    vt = odometry.t[np.minimum(reached, arc.size - 1)]
    back = np.flatnonzero(track.off & (np.diff(seg_vertex) > 0))  # excursions that land
    vt[seg_vertex[back + 1]] = odometry.t[track.hi[back] - 1]  # at their last sample
    xy = np.column_stack([vx, vy])
    return SnappedPath(odometry.t, px, py, wrap_angle(heading), xy, vt, off)


@dataclass(frozen=True, slots=True, eq=False)
class _Track:
    """The dead reckoning (from the origin, heading 0) of a log cut into a result's pieces."""

    before: FloatArray  # (n, 2): the position before each sample
    after: FloatArray  # (n, 2): ... and after it
    theta: FloatArray  # the heading after each sample
    travel: FloatArray  # (n,): |dm| summed up to and including each sample
    lo: IntArray  # per piece: its first sample
    hi: IntArray  # ... and one past its last
    piece: IntArray  # per sample: its piece
    off: NDArray[np.bool_]  # per piece: an excursion

    @classmethod
    def of(cls, odometry: Odometry, result: SnapResult) -> _Track:
        x, y, theta = odometry.dead_reckon(0.0, 0.0, 0.0)
        lo = np.array([p.segment.i_start for p in result.segments], dtype=np.int64)
        hi = np.array([p.segment.i_end for p in result.segments], dtype=np.int64)
        return cls(
            np.column_stack([np.r_[0.0, x[:-1]], np.r_[0.0, y[:-1]]]),
            np.column_stack([x, y]),
            theta,
            np.cumsum(np.abs(odometry.dm)),
            lo,
            hi,
            np.repeat(np.arange(lo.size), hi - lo),
            np.array([p.off_map for p in result.segments], dtype=bool),
        )

    def moved(self) -> FloatArray:
        """Every sample's dead-reckoned displacement from the start of its piece."""
        return np.asarray(self.after - self.before[self.lo][self.piece], dtype=np.float64)

    def share(self) -> FloatArray:
        """How far along its piece each sample is, from 0 to 1.

        On a run, its progress along the piece's chord (so that a device that stops,
        stops); on an excursion, the fraction of the excursion's travel done (samples
        if it never moves), by which it is bent to land.
        """
        chord = self.after[self.hi - 1] - self.before[self.lo]
        length = np.hypot(*chord.T)
        u = chord / np.maximum(length, 1e-12)[:, None]
        along = np.einsum("ij,ij->i", self.moved(), u[self.piece])
        share = np.clip(along / np.maximum(length, 1e-12)[self.piece], 0.0, 1.0)
        share = np.where(length[self.piece] > 1e-9, share, 1.0)
        start = np.r_[0.0, self.travel][self.lo]
        total = (self.travel[self.hi - 1] - start)[self.piece]
        done = self.travel - start[self.piece]
        count = (np.arange(self.piece.size) - self.lo[self.piece] + 1) / (self.hi - self.lo)[
            self.piece
        ]
        travelled = np.where(total > 1e-12, done / np.maximum(total, 1e-12), count)
        return np.asarray(np.where(self.off[self.piece], travelled, share), dtype=np.float64)


def _legs(v_arc: FloatArray, seg_vertex: IntArray, arc: FloatArray, piece: IntArray) -> IntArray:
    """The leg (first vertex) of the polyline each sample is on, within its own piece.

    Within its piece, so that a piece of no length (an excursion back to where it left)
    takes no sample of its neighbours.
    """
    at = np.clip(
        np.searchsorted(v_arc, arc, side="right") - 1,
        seg_vertex[:-1][piece],
        np.maximum(seg_vertex[1:][piece] - 1, seg_vertex[:-1][piece]),
    )
    return np.asarray(np.clip(at, 0, max(v_arc.size - 2, 0)), dtype=np.int64)


def _along_legs(
    vertices: FloatArray, v_arc: FloatArray, arc: FloatArray, at: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Positions at ``arc`` on legs ``at`` of the polyline through ``vertices``."""
    if vertices.shape[0] < 2:
        return np.full(arc.size, vertices[0, 0]), np.full(arc.size, vertices[0, 1])
    span = v_arc[at + 1] - v_arc[at]
    f = np.clip((arc - v_arc[at]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    f = np.where(span > 0, f, 1.0)
    a, b = vertices[at], vertices[at + 1]
    return a[:, 0] + f * (b[:, 0] - a[:, 0]), a[:, 1] + f * (b[:, 1] - a[:, 1])


def _leg_headings(vx: FloatArray, vy: FloatArray, at: IntArray, result: SnapResult) -> FloatArray:
    """The direction of each sample's leg of the polyline.

    A path of one vertex (the log is one excursion) has the start heading.
    """
    if vx.size < 2:
        return np.full(at.size, result.start.heading_rad)
    return np.asarray(np.arctan2(np.diff(vy), np.diff(vx))[at], dtype=np.float64)


def _turns_into_map(hmap: HallwayMap, result: SnapResult, track: _Track) -> FloatArray:
    """Per excursion: the rotation from the dead reckoning's frame into the map's.

    The map heading the device left by minus the dead reckoning's course then: of the
    run before it, carried over from the excursion before it, or at the start, the
    start heading (the dead reckoning starts at heading 0).  0 for runs.
    """
    turn = np.zeros(len(result.segments))
    current = result.start.heading_rad
    for k, p in enumerate(result.segments):
        if p.off_map:
            turn[k] = current
            continue
        a, b = hmap.xy_m[p.nodes[-2]], hmap.xy_m[p.nodes[-1]]
        chord = track.after[track.hi[k] - 1] - track.before[track.lo[k]]
        current = float(np.arctan2(b[1] - a[1], b[0] - a[0]) - np.arctan2(chord[1], chord[0]))
    return turn


def _off_map(
    vertices: FloatArray,
    seg_vertex: IntArray,
    result: SnapResult,
    track: _Track,
    turn: FloatArray,
    share: FloatArray,
    inside: IntArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses of the samples ``inside`` excursions: dead reckoning, bent to land.

    An excursion leaves from its piece's first vertex and lands on its last (as placed);
    ``share`` is how far along its excursion each sample is, by travel.
    """
    k = track.piece[inside]
    c, s = np.cos(turn[k]), np.sin(turn[k])
    moved = track.moved()[inside]
    qx, qy = c * moved[:, 0] - s * moved[:, 1], s * moved[:, 0] + c * moved[:, 1]
    last = _last_of_each(track.piece, inside)
    left, landed = vertices[seg_vertex[k]], vertices[seg_vertex[k + 1]]
    miss = landed - left - np.column_stack([qx[last], qy[last]])
    came_back = np.array([len(p.nodes) > 1 for p in result.segments])[k]
    miss[~came_back] = 0.0  # the log ends off the map: nowhere to land
    f = share[inside]
    x = left[:, 0] + qx + f * miss[:, 0]
    y = left[:, 1] + qy + f * miss[:, 1]
    return x, y, track.theta[inside] + turn[k]


def _refined(
    hmap: HallwayMap,
    result: SnapResult,
    track: _Track,
    turn: FloatArray,
    vertices: FloatArray,
    v_arc: FloatArray,
    seg_vertex: IntArray,
) -> FloatArray:
    """The path's vertices, with the turnaround points pieces end at refined (module notes).

    Each piece's end moves along its hallway, within half a spacing: an excursion's to
    where its dead reckoning from the piece's (refined) start meets the hallway, or with
    its start where it came back where it left (through the same door); a run's
    by its start's shift along it plus its chord less the run.  A run's other vertices
    move in proportion to arc length between its ends and the intersections it passes,
    which stay put; so each moves along its own hallway.
    """
    shift = np.zeros_like(vertices)
    chord = track.after[track.hi - 1] - track.before[track.lo]
    for k, p in enumerate(result.segments):
        i0, i1 = int(seg_vertex[k]), int(seg_vertex[k + 1])
        if i1 == i0:
            break  # the log ends off the map
        end = p.nodes[-1]
        if p.off_map and end == p.nodes[0]:  # back through the door it left by
            shift[i1] = vertices[i0] + shift[i0] - vertices[i1]  # (i0 may be a start pose)
            continue
        if p.off_map:
            c, s = np.cos(turn[k]), np.sin(turn[k])
            d = chord[k]
            reach = vertices[i0] + shift[i0] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
            shift[i1] = _onto(hmap, end, reach) if hmap.turnaround[end] else 0.0
            continue
        if hmap.turnaround[end]:
            first = _unit(vertices[i0 + 1] - vertices[i0])
            along = float(shift[i0] @ first) + float(np.hypot(*chord[k])) - (v_arc[i1] - v_arc[i0])
            reach = vertices[i1] + along * _unit(vertices[i1] - vertices[i1 - 1])
            shift[i1] = _onto(hmap, end, reach)
        fixed = [
            i0,
            *(i0 + j for j, n in enumerate(p.nodes[1:-1], 1) if not hmap.turnaround[n]),
            i1,
        ]
        for a, b in itertools.pairwise(fixed):
            sa = shift[a] if a == i0 else np.zeros(2)
            sb = shift[b] if b == i1 else np.zeros(2)
            span = v_arc[b] - v_arc[a]
            f = (v_arc[a : b + 1] - v_arc[a]) / span if span > 0 else np.ones(b - a + 1)
            shift[a : b + 1] = (1 - f)[:, None] * sa + f[:, None] * sb
    return np.asarray(vertices + shift, dtype=np.float64)


def _onto(hmap: HallwayMap, node: int, reach: FloatArray) -> FloatArray:
    """How far turnaround point ``node`` moves towards ``reach``.

    Along its hallway, at most half the spacing to its neighbours, and not past the
    hallway's ends.
    """
    a, b = hallway_ends(hmap, node)
    origin = hmap.xy_m[a]
    length = float(np.hypot(*(hmap.xy_m[b] - origin)))
    u = (hmap.xy_m[b] - origin) / length
    at = float((hmap.xy_m[node] - origin) @ u)
    h = hmap.hallways
    near = np.r_[h[h[:, 0] == node, 1], h[h[:, 1] == node, 0]]
    half = 0.5 * float(np.hypot(*(hmap.xy_m[near] - hmap.xy_m[node]).T).min())
    along = float(np.clip((reach - origin) @ u - at, max(-half, -at), min(half, length - at)))
    return np.asarray(u * along, dtype=np.float64)


def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / max(float(np.hypot(*v)), 1e-12), dtype=np.float64)


def _last_of_each(piece: IntArray, inside: IntArray) -> IntArray:
    """For each of ``inside``, the position in ``inside`` of its piece's last sample."""
    k = piece[inside]
    ends = np.flatnonzero(np.r_[k[1:] != k[:-1], True])
    return np.asarray(np.repeat(ends, np.diff(np.r_[-1, ends])), dtype=np.int64)
