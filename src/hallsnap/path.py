"""A time-stamped pose on the map for every odometry sample.

A snapped segment says which straight run the device followed, not where it was at each
instant.  Each sample is placed along its segment's run in proportion to its progress
within the segment: its dead-reckoned displacement from where the segment begins,
projected onto the segment's chord (the straight line from its first to its last
dead-reckoned position), clipped to the run.  So samples taken while turning sit at the
intersection, a stop stays in place, and manoeuvring or wobble in one part of a segment
(travel that gets the device nowhere along the hallway) does not stretch the rest.  The
heading is the direction of the hallway the sample lies on.

All segments' runs are joined into one polyline with a running arc length, so the
placement is a single vectorised interpolation over the whole log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.search.result import SnapResult

__all__ = ["SnappedPath", "place_samples"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class SnappedPath:
    """Poses in the map frame, one per odometry sample.

    Attributes
    ----------
    t, x, y, theta : ndarray, shape (n,)
        Time (s), position (m) and heading (rad, wrapped to (-pi, pi]).
    vertices_xy_m : ndarray, shape (k, 2)
        The polyline the path follows (start, every intersection passed, end).
    vertices_t : ndarray, shape (k,)
        Time of the first sample at each vertex.
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    vertices_xy_m: FloatArray
    vertices_t: FloatArray

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "theta", "vertices_xy_m", "vertices_t"):
            view = np.asarray(getattr(self, name), dtype=np.float64).view()
            view.setflags(write=False)  # read-only here; the caller's array is untouched
            object.__setattr__(self, name, view)

    def __len__(self) -> int:
        return int(self.t.size)


def place_samples(
    hmap: HallwayMap, odometry: Odometry, result: SnapResult, *, open_end: bool = False
) -> SnappedPath:
    """Place every odometry sample on the snapped path.

    Parameters
    ----------
    hmap : HallwayMap
    odometry : Odometry
        The log the segments of ``result`` were cut from.
    result : SnapResult
    open_end : bool, keyword-only
        The last segment may stop short of its run: its samples are placed by their
        progress, scaled by the median ratio of run length to chord of the other
        segments, instead of being stretched over the whole run.

    Returns
    -------
    SnappedPath
    """
    vx, vy, v_arc, seg_vertex = _polyline(hmap, result)
    seg_arc = v_arc[seg_vertex]
    fraction = _fractions(odometry, result, open_end=open_end)
    seg_of_sample = np.repeat(
        np.arange(len(result.segments)),
        [s.segment.i_end - s.segment.i_start for s in result.segments],
    )
    lengths = np.diff(seg_arc)
    arc = seg_arc[seg_of_sample] + fraction * lengths[seg_of_sample]
    x, y = np.interp(arc, v_arc, vx), np.interp(arc, v_arc, vy)
    # the hallway a sample is on, within its own segment's run (a sample at a vertex
    # belongs to the run it is finishing or starting, not to its neighbour's)
    piece = np.clip(
        np.searchsorted(v_arc, arc, side="right") - 1,
        seg_vertex[:-1][seg_of_sample],
        seg_vertex[1:][seg_of_sample] - 1,
    )
    piece_heading = np.arctan2(np.diff(vy), np.diff(vx))
    # the first sample at each vertex
    reached = np.searchsorted(np.maximum.accumulate(arc), v_arc - 1e-9, side="left")
    vt = odometry.t[np.minimum(reached, arc.size - 1)]
    return SnappedPath(odometry.t, x, y, piece_heading[piece], np.column_stack([vx, vy]), vt)


def _polyline(
    hmap: HallwayMap, result: SnapResult
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
    """Vertices of all runs joined, their arc lengths, and where each segment's run starts.

    The last entry of the returned vertex indices is the final vertex.
    """
    points = [result.start.xy_m]
    seg_vertex = [0]
    for s in result.segments:
        points.extend(hmap.xy_m[n] for n in s.nodes[1:])
        seg_vertex.append(len(points) - 1)
    xy = np.array(points, dtype=np.float64)
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    return xy[:, 0], xy[:, 1], arc, np.array(seg_vertex, dtype=np.int64)


def _fractions(odometry: Odometry, result: SnapResult, *, open_end: bool) -> FloatArray:
    """How far along its run each sample is, in [0, 1]: progress over the chord."""
    first = np.array([s.segment.i_start for s in result.segments])
    counts = np.diff(np.append(first, len(odometry)))
    progress, chord = _progress(odometry, first, counts)
    denom = np.repeat(np.where(chord > 1e-9, chord, np.inf), counts)
    fraction = np.clip(progress / denom, 0.0, 1.0)
    if open_end and len(result.segments) > 1:
        last = result.segments[-1]
        ratios = [
            s.hm_m / c for s, c in zip(result.segments[:-1], chord[:-1], strict=True) if c > 1e-9
        ]
        scale = float(np.median(ratios)) if ratios else 1.0
        sl = slice(last.segment.i_start, last.segment.i_end)
        fraction[sl] = np.clip(progress[sl] * scale / last.hm_m, 0.0, 1.0)
    return np.asarray(fraction, dtype=np.float64)


def _progress(
    odometry: Odometry, first: NDArray[np.int64], counts: NDArray[np.int64]
) -> tuple[FloatArray, FloatArray]:
    """Each sample's dead-reckoned progress along its segment's chord, and the chords."""
    x, y, _ = odometry.dead_reckon(0.0, 0.0, 0.0)
    bx, by = np.r_[0.0, x][first], np.r_[0.0, y][first]  # where each segment begins
    last = np.append(first[1:], len(odometry)) - 1
    cx, cy = x[last] - bx, y[last] - by
    chord = np.hypot(cx, cy)
    ux, uy = cx / np.maximum(chord, 1e-12), cy / np.maximum(chord, 1e-12)
    rep = np.repeat(np.arange(first.size), counts)
    progress = (x - bx[rep]) * ux[rep] + (y - by[rep]) * uy[rep]
    return progress, chord
