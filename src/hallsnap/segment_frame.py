"""Every odometry sample in the frame of its segment's run.

A segment's dead-reckoned chord (from its first to its last position) is turned onto the
run it was snapped to and scaled to the run's length: a similarity transform that keeps
the shape of what the device did within the segment.  Placement reads the progress along
the run from it (:mod:`hallsnap.path`), side trips the offsets beside it
(:mod:`hallsnap.side_trips`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.search.result import SnapResult

__all__ = ["SegmentFrame", "segment_frame"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class SegmentFrame:
    """Every sample's dead-reckoned pose relative to its segment's start, on its run.

    Attributes
    ----------
    segment : ndarray of int, shape (n,)
        The segment each sample belongs to.
    along_m, left_m : ndarray, shape (n,)
        Offset (m, map scale) along the run's direction and to its left; ``along_m`` is
        the run's length at the segment's last sample (except for an open end, scaled
        by the other segments).
    heading_rad : ndarray, shape (n,)
        The dead-reckoned heading turned as the chord is turned onto the run, wrapped to
        (-pi, pi].
    travel_m : ndarray, shape (n,)
        Distance travelled (sum of ``|dm|``, as logged) since the log began.
    run_start_xy_m, run_end_xy_m : ndarray, shape (k, 2)
        Where each segment's run starts and ends.
    """

    segment: NDArray[np.int64]
    along_m: FloatArray
    left_m: FloatArray
    heading_rad: FloatArray
    travel_m: FloatArray
    run_start_xy_m: FloatArray
    run_end_xy_m: FloatArray


def segment_frame(
    hmap: HallwayMap, odometry: Odometry, result: SnapResult, *, open_end: bool = False
) -> SegmentFrame:
    """Turn and scale each segment's dead reckoning onto its run.

    With ``open_end`` the last segment, which may stop short of its run, is scaled by the
    median scale of the others instead of its own (by 1, as logged, if it is the only
    one).  A segment that ends where it began (no chord) is scaled by 0: all its samples
    sit at the start of its run.

    Examples
    --------
    >>> import numpy as np
    >>> from hallsnap import Segment, snap, start_at_node
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 0, 20)], [("A", "B")])
    >>> odo = Odometry(np.arange(3.0), np.array([0, 5, 5.0]), np.zeros(3))
    >>> result = snap(hmap, [Segment(0, 10.0, 0.0, 0, 3, 0.0, 2.0)], start_at_node(hmap, "A", 0))
    >>> frame = segment_frame(hmap, odo, result)
    >>> frame.along_m.tolist(), frame.left_m.tolist()
    ([0.0, 10.0, 20.0], [0.0, 0.0, 0.0])
    """
    first = np.array([s.segment.i_start for s in result.segments], dtype=np.int64)
    _check_cover(first, [s.segment.i_end for s in result.segments], len(odometry))
    counts = np.diff(np.append(first, len(odometry)))
    seg = np.repeat(np.arange(first.size), counts)
    x, y, theta = odometry.dead_reckon(0.0, 0.0, 0.0)
    bx, by = _before(x, first), _before(y, first)  # where each segment begins
    last = np.append(first[1:], len(odometry)) - 1
    cx, cy = x[last] - bx, y[last] - by
    chord = np.hypot(cx, cy)
    scale = _scales(np.array([s.hm_m for s in result.segments]), chord, open_end=open_end)
    ux, uy = cx / np.maximum(chord, 1e-12), cy / np.maximum(chord, 1e-12)
    start = np.array([s.start_xy_m for s in result.segments], dtype=np.float64)
    end = hmap.xy_m[[s.nodes[-1] for s in result.segments]]
    turn = np.arctan2(end[:, 1] - start[:, 1], end[:, 0] - start[:, 0]) - np.arctan2(cy, cx)
    x -= np.repeat(bx, counts)  # x, y: from where the segment begins
    y -= np.repeat(by, counts)
    ux, uy, k = np.repeat(ux, counts), np.repeat(uy, counts), np.repeat(scale, counts)
    theta += np.repeat(turn, counts)
    return SegmentFrame(
        segment=seg,
        along_m=_times(x * ux + y * uy, k),
        left_m=_times(y * ux - x * uy, k),
        heading_rad=wrap_angle(theta),
        travel_m=np.cumsum(np.abs(odometry.dm)),
        run_start_xy_m=start,
        run_end_xy_m=np.asarray(end, dtype=np.float64),
    )


def _before(values: FloatArray, first: NDArray[np.int64]) -> FloatArray:
    """``values`` after ``first - 1`` samples: 0 before the first sample."""
    out = values[np.maximum(first - 1, 0)]
    out[first == 0] = 0.0
    return out


def _times(values: FloatArray, factor: FloatArray) -> FloatArray:
    """``values * factor``, in place."""
    values *= factor
    return values


def _check_cover(first: NDArray[np.int64], ends: list[int], n: int) -> None:
    """The segments must cover the log's samples in order, from the first to the last."""
    stops = np.array(ends, dtype=np.int64)
    ok = first.size and first[0] == 0 and stops[-1] == n and np.all(first[1:] == stops[:-1])
    if not ok:
        raise SnapError(
            f"segments: expected consecutive sample ranges covering all {n} samples of the "
            f"log, got {list(zip(first.tolist(), stops.tolist(), strict=True))[:4]}..."
        )


def _scales(run_m: FloatArray, chord_m: FloatArray, *, open_end: bool) -> FloatArray:
    """Metres of run per metre of chord, for each segment."""
    scale = np.where(chord_m > 1e-9, run_m / np.maximum(chord_m, 1e-9), 0.0)
    if open_end:  # the last segment's own scale is unknown; with no other, 1
        usable = chord_m[:-1] > 1e-9
        scale[-1] = float(np.median(scale[:-1][usable])) if usable.any() else 1.0
    return np.asarray(scale, dtype=np.float64)
