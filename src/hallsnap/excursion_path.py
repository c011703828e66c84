"""Placing the samples of a path with excursions off the map (rooms).

:func:`hallsnap.search.excursions.snap_excursions` returns runs and excursions.  A run's
samples go along it by their progress along their chord (so a device that stops, stops);
an excursion's go where its dead reckoning puts them, turned into the map by the heading
the device left with, and bent, in proportion to the samples, so that they end where the
excursion landed (not bent if the log ends off the map).  The path is on the map except
during excursions.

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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, run_polyline
from hallsnap.search.result import SnapResult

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
    share = track.share()
    arc = v_arc[seg_vertex[:-1]][track.piece] + share * np.diff(v_arc[seg_vertex])[track.piece]
    px, py = np.interp(arc, v_arc, vx), np.interp(arc, v_arc, vy)
    heading = _piece_headings(vx, vy, v_arc, seg_vertex, arc, track.piece, result)
    off = track.off[track.piece]
    inside = np.flatnonzero(off)
    if inside.size:
        turn = _turns_into_map(hmap, result, track)
        px[inside], py[inside], heading[inside] = _off_map(
            hmap, result, track, turn, share, inside
        )
    reached = np.searchsorted(np.maximum.accumulate(arc), v_arc - 1e-9, side="left")
    vt = odometry.t[np.minimum(reached, arc.size - 1)]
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


def _piece_headings(
    vx: FloatArray,
    vy: FloatArray,
    v_arc: FloatArray,
    seg_vertex: IntArray,
    arc: FloatArray,
    piece: IntArray,
    result: SnapResult,
) -> FloatArray:
    """The direction of the polyline piece each sample is on, within its own run.

    A path of one vertex (the log is one excursion) has the start heading.
    """
    if vx.size < 2:
        return np.full(arc.size, result.start.heading_rad)
    at = np.clip(
        np.searchsorted(v_arc, arc, side="right") - 1,
        seg_vertex[:-1][piece],
        np.maximum(seg_vertex[1:][piece] - 1, seg_vertex[:-1][piece]),
    )
    at = np.minimum(at, vx.size - 2)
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
    hmap: HallwayMap,
    result: SnapResult,
    track: _Track,
    turn: FloatArray,
    share: FloatArray,
    inside: IntArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses of the samples ``inside`` excursions: dead reckoning, bent to land.

    ``share`` is how far along its excursion each sample is, by travel.
    """
    k = track.piece[inside]
    c, s = np.cos(turn[k]), np.sin(turn[k])
    moved = track.moved()[inside]
    qx, qy = c * moved[:, 0] - s * moved[:, 1], s * moved[:, 0] + c * moved[:, 1]
    last = _last_of_each(track.piece, inside)
    left = np.array([p.nodes[0] for p in result.segments])[k]
    landed = np.array([p.nodes[-1] for p in result.segments])[k]
    miss = hmap.xy_m[landed] - hmap.xy_m[left] - np.column_stack([qx[last], qy[last]])
    came_back = np.array([len(p.nodes) > 1 for p in result.segments])[k]
    miss[~came_back] = 0.0  # the log ends off the map: nowhere to land
    f = share[inside]
    x = hmap.xy_m[left, 0] + qx + f * miss[:, 0]
    y = hmap.xy_m[left, 1] + qy + f * miss[:, 1]
    return x, y, track.theta[inside] + turn[k]


def _last_of_each(piece: IntArray, inside: IntArray) -> IntArray:
    """For each of ``inside``, the position in ``inside`` of its piece's last sample."""
    k = piece[inside]
    ends = np.flatnonzero(np.r_[k[1:] != k[:-1], True])
    return np.asarray(np.repeat(ends, np.diff(np.r_[-1, ends])), dtype=np.int64)
