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

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, _polyline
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
    """
    x, y, theta = odometry.dead_reckon(0.0, 0.0, 0.0)
    before = np.column_stack([np.r_[0.0, x[:-1]], np.r_[0.0, y[:-1]]])  # before each sample
    after = np.column_stack([x, y])
    pieces = result.segments
    lo = np.array([p.segment.i_start for p in pieces], dtype=np.int64)
    hi = np.array([p.segment.i_end for p in pieces], dtype=np.int64)
    piece = np.repeat(np.arange(len(pieces)), hi - lo)
    off = np.array([p.off_map for p in pieces], dtype=bool)
    vx, vy, v_arc, seg_vertex = _polyline(hmap, result)
    chord = after[hi - 1] - before[lo]
    length = np.hypot(*chord.T)
    u = chord / np.maximum(length, 1e-12)[:, None]
    progress = np.einsum("ij,ij->i", after - before[lo][piece], u[piece])
    share = np.clip(progress / np.maximum(length, 1e-12)[piece], 0.0, 1.0)
    share = np.where(length[piece] > 1e-9, share, 1.0)
    sample = np.arange(piece.size)
    share = np.where(off[piece], (sample - lo[piece] + 1) / (hi - lo)[piece], share)
    arc = v_arc[seg_vertex[:-1]][piece] + share * np.diff(v_arc[seg_vertex])[piece]
    px, py = np.interp(arc, v_arc, vx), np.interp(arc, v_arc, vy)
    at = np.clip(
        np.searchsorted(v_arc, arc, side="right") - 1,
        seg_vertex[:-1][piece],
        seg_vertex[1:][piece] - 1,
    )
    heading = np.arctan2(np.diff(vy), np.diff(vx))[at]
    turn = _turns_into_map(hmap, result, before, after, lo, hi)
    inside = np.flatnonzero(off[piece])
    if inside.size:
        px[inside], py[inside], heading[inside] = _off_map(
            hmap, result, after - before[lo][piece], theta, turn, piece, share, inside
        )
    reached = np.searchsorted(np.maximum.accumulate(arc), v_arc - 1e-9, side="left")
    vt = odometry.t[np.minimum(reached, arc.size - 1)]
    return SnappedPath(odometry.t, px, py, wrap_angle(heading), np.column_stack([vx, vy]), vt)


def _turns_into_map(
    hmap: HallwayMap,
    result: SnapResult,
    before: FloatArray,
    after: FloatArray,
    lo: IntArray,
    hi: IntArray,
) -> FloatArray:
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
        chord = after[hi[k] - 1] - before[lo[k]]
        current = float(np.arctan2(b[1] - a[1], b[0] - a[0]) - np.arctan2(chord[1], chord[0]))
    return turn


def _off_map(
    hmap: HallwayMap,
    result: SnapResult,
    moved: FloatArray,
    theta: FloatArray,
    turn: FloatArray,
    piece: IntArray,
    share: FloatArray,
    inside: IntArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses of the samples ``inside`` excursions: dead reckoning, bent to land.

    ``moved`` is every sample's dead-reckoned displacement from the start of its piece,
    ``share`` the fraction of its piece's samples up to it.
    """
    k = piece[inside]
    c, s = np.cos(turn[k]), np.sin(turn[k])
    dx, dy = moved[inside, 0], moved[inside, 1]
    qx, qy = c * dx - s * dy, s * dx + c * dy
    last = _last_of_each(piece, inside)
    left = np.array([p.nodes[0] for p in result.segments])[k]
    landed = np.array([p.nodes[-1] for p in result.segments])[k]
    miss = hmap.xy_m[landed] - hmap.xy_m[left] - np.column_stack([qx[last], qy[last]])
    came_back = np.array([len(p.nodes) > 1 for p in result.segments])[k]
    miss[~came_back] = 0.0  # the log ends off the map: nowhere to land
    f = share[inside]
    x = hmap.xy_m[left, 0] + qx + f * miss[:, 0]
    y = hmap.xy_m[left, 1] + qy + f * miss[:, 1]
    return x, y, theta[inside] + turn[k]


def _last_of_each(piece: IntArray, inside: IntArray) -> IntArray:
    """For each of ``inside``, the position in ``inside`` of its piece's last sample."""
    k = piece[inside]
    ends = np.flatnonzero(np.r_[k[1:] != k[:-1], True])
    return np.asarray(np.repeat(ends, np.diff(np.r_[-1, ends])), dtype=np.int64)
