"""Short trips off a segment's run, into a hallway at one of its intersections and back.

The segmentation merges turns closer together than a few metres, so a drive 3 m into a
side hallway and back is part of a straight segment, and placing its samples along the
run (:mod:`hallsnap.path`) leaves them at the intersection.  The shape of the segment's
dead reckoning still shows it: turned and scaled onto the run
(:mod:`hallsnap.segment_frame`), the samples go out sideways and come back.

A trip counts when

- its samples are off the run after the slow sideways drift of the dead reckoning is
  removed: the offset at the samples that face along the run and whose last 2 m of
  travel went along it (both within 30 degrees) is drift, and is interpolated between
  them;
- it goes at least ``side_trip_m`` out and comes back to within its own depth of where
  it left (not a diagonal across the run from a wrong heading);
- its samples are nearer a hallway at one of the run's intersections than to the run.

Those samples are placed on that hallway, at the point nearest to where the dead
reckoning puts them.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import nearest_on_segments, wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.segment_frame import SegmentFrame

__all__ = ["side_trip_poses"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

ALONG_RAD = np.radians(30.0)  # motion this close to a run's direction goes along it
DRIFT_WINDOW_M = 2.0  # travel over which a sample's direction of motion is taken


def side_trip_poses(
    hmap: HallwayMap, frame: SegmentFrame, runs: list[tuple[int, ...]], *, side_trip_m: float
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
    """The samples on side trips and their poses on the side hallways.

    Parameters
    ----------
    hmap : HallwayMap
    frame : SegmentFrame
    runs : list of tuple of int
        The intersections of each segment's run.
    side_trip_m : float, keyword-only
        How far off its run (m) a trip must go to count.

    Returns
    -------
    index : ndarray of int
        The samples on side trips.
    x, y, theta : ndarray
        Their positions and headings (the side hallway's direction, the way they face).
    """
    run_m = np.hypot(*(frame.run_end_xy_m - frame.run_start_xy_m).T)
    along, seg = frame.along_m, frame.segment
    beyond = np.maximum(0.0, np.maximum(-along, along - run_m[seg]))
    # the drift is interpolated from offsets, so a segment whose samples all stay within
    # half a trip of its run (and its ends) cannot hold one: only the others are looked at
    keep = _could_leave(seg, np.maximum(2 * np.abs(frame.left_m), beyond), side_trip_m)
    sub = _subset(frame, keep)
    left = sub.left_m - _drift_left_m(sub)
    off_run = np.hypot(left, beyond[keep])
    trip = _out_and_back(sub.segment, sub.along_m, off_run, side_trip_m=side_trip_m)
    if not trip.size:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0)
    out, seg_out = keep[trip], sub.segment[trip]
    start, end = frame.run_start_xy_m[seg_out], frame.run_end_xy_m[seg_out]
    u = (end - start) / np.maximum(run_m[seg_out], 1e-12)[:, None]
    q = start + along[out, None] * u + left[trip, None] * np.c_[-u[:, 1], u[:, 0]]
    off_run = off_run[trip]
    incident = _incident_hallways(hmap)
    picked: list[tuple[IntArray, FloatArray, FloatArray]] = []
    groups = np.flatnonzero(np.diff(seg_out)) + 1
    for rows in np.split(np.arange(out.size), groups):
        ends = _side_hallways(hmap, incident, runs[seg_out[rows[0]]])
        if ends.size:
            a, b = hmap.xy_m[ends[:, 0]], hmap.xy_m[ends[:, 1]]
            dist, near = nearest_on_segments(q[rows, None, :], a, b)
            best = np.argmin(dist, axis=1)
            k = np.arange(rows.size)
            moved = dist[k, best] < off_run[rows]
            along = np.arctan2(*(b - a)[best[moved]].T[::-1])
            picked.append((out[rows[moved]], near[k[moved], best[moved]], along))
    if not picked:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0)
    index = np.concatenate([p[0] for p in picked])
    xy = np.concatenate([p[1] for p in picked]).reshape(-1, 2)
    along = np.concatenate([p[2] for p in picked])
    facing = np.abs(wrap_angle(frame.heading_rad[index] - along)) > np.pi / 2
    return index, xy[:, 0], xy[:, 1], wrap_angle(along + np.pi * facing)


def _could_leave(seg: IntArray, reach_m: FloatArray, side_trip_m: float) -> IntArray:
    """The samples of the segments some of whose ``reach_m`` is at least ``side_trip_m``."""
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    counts = np.diff(np.r_[starts, seg.size])
    far = np.maximum.reduceat(reach_m, starts) >= side_trip_m
    return np.flatnonzero(np.repeat(far, counts))


def _subset(frame: SegmentFrame, keep: IntArray) -> SegmentFrame:
    """``frame`` for the samples ``keep`` only (whole segments, in order)."""
    return dataclasses.replace(
        frame,
        segment=frame.segment[keep],
        along_m=frame.along_m[keep],
        left_m=frame.left_m[keep],
        heading_rad=frame.heading_rad[keep],
        travel_m=frame.travel_m[keep],
    )


def _out_and_back(
    seg: IntArray, along_m: FloatArray, off_m: FloatArray, *, side_trip_m: float
) -> IntArray:
    """Samples of the trips off the run that go at least ``side_trip_m`` out and come back.

    A trip is a stretch of consecutive samples of one segment more than half
    ``side_trip_m`` off the run.  It counts when it reaches ``side_trip_m`` and comes
    back to within its own depth of where it left; its samples at least ``side_trip_m``
    off are returned.
    """
    out = off_m >= side_trip_m / 2
    edge = np.diff(np.r_[False, out, False].astype(np.int8))
    split = np.flatnonzero(np.diff(seg) != 0) + 1  # a trip never spans two segments
    split = split[out[split] & out[split - 1]]
    begin = np.union1d(np.flatnonzero(edge == 1), split)
    stop = np.union1d(np.flatnonzero(edge == -1), split)
    if not begin.size:
        return np.zeros(0, dtype=np.int64)
    depth = np.maximum.reduceat(off_m, begin)
    width = np.abs(along_m[stop - 1] - along_m[begin])
    trip = np.repeat((depth >= side_trip_m) & (width <= depth), stop - begin)
    inside = np.flatnonzero(out)  # the stretches, in order
    return np.asarray(inside[trip & (off_m[inside] >= side_trip_m)], dtype=np.int64)


def _drift_left_m(frame: SegmentFrame) -> FloatArray:
    """How far left of its run the dead reckoning has drifted, at every sample.

    Read off the samples that face along the run and whose last ``DRIFT_WINDOW_M`` of
    travel went along it, and interpolated between them, within each segment.
    """
    seg, travel = frame.segment, frame.travel_m
    first, last = _segment_bounds(seg)
    back = np.searchsorted(travel, travel - DRIFT_WINDOW_M, side="right") - 1
    back = np.maximum(back, first)
    d_along = frame.along_m - frame.along_m[back]
    d_left = frame.left_m - frame.left_m[back]
    went_along = travel - travel[back] >= DRIFT_WINDOW_M / 2
    went_along &= np.abs(d_left) <= np.tan(ALONG_RAD) * np.abs(d_along)
    facing = np.abs(wrap_angle(frame.heading_rad - _run_heading_rad(frame)[seg]))
    along = went_along & ((facing <= ALONG_RAD) | (facing >= np.pi - ALONG_RAD))
    return _interpolate_within(along, frame.left_m, first, last)


def _segment_bounds(seg: IntArray) -> tuple[IntArray, IntArray]:
    """The first and last sample of each sample's segment (``seg`` sorted)."""
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    counts = np.diff(np.r_[starts, seg.size])
    return np.repeat(starts, counts), np.repeat(starts + counts - 1, counts)


def _interpolate_within(
    known: NDArray[np.bool_], value: FloatArray, first: IntArray, last: IntArray
) -> FloatArray:
    """``value`` at the ``known`` samples, interpolated by index between them.

    Within each segment (samples ``first`` to ``last`` of each sample's own): held beyond
    its first and last known sample, 0 in a segment with none.
    """
    idx = np.arange(known.size)
    before = np.maximum.accumulate(np.where(known, idx, -1))
    after = np.minimum.accumulate(np.where(known, idx, known.size)[::-1])[::-1]
    has_before, has_after = before >= first, after <= last
    lo = np.where(has_before, before, np.where(has_after, after, idx))
    hi = np.where(has_after, after, lo)
    span = np.maximum(hi - lo, 1)
    w = np.clip((idx - lo) / span, 0.0, 1.0)
    out = (1 - w) * value[lo] + w * value[hi]
    return np.asarray(np.where(has_before | has_after, out, 0.0), dtype=np.float64)


def _run_heading_rad(frame: SegmentFrame) -> FloatArray:
    d = frame.run_end_xy_m - frame.run_start_xy_m
    return np.asarray(np.arctan2(d[:, 1], d[:, 0]), dtype=np.float64)


def _incident_hallways(hmap: HallwayMap) -> tuple[IntArray, IntArray]:
    """The hallways at every intersection: ``order[offsets[i]:offsets[i + 1]]``."""
    ends = hmap.hallways.ravel()
    order = np.argsort(ends, kind="stable") // 2
    offsets = np.searchsorted(np.sort(ends), np.arange(len(hmap) + 1))
    return order.astype(np.int64), offsets.astype(np.int64)


def _side_hallways(
    hmap: HallwayMap, incident: tuple[IntArray, IntArray], run: tuple[int, ...]
) -> IntArray:
    """Hallways (pairs of intersections) at the run's intersections, other than its own."""
    order, offsets = incident
    h = hmap.hallways
    own = {frozenset(p) for p in itertools.pairwise(run)}
    touching = np.unique(np.concatenate([order[offsets[n] : offsets[n + 1]] for n in run]))
    keep = [k for k in touching.tolist() if frozenset(h[k].tolist()) not in own]
    return np.asarray(h[keep], dtype=np.int64).reshape(-1, 2)
