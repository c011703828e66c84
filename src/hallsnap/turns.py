"""Turn detection and consolidation, the machinery behind :func:`hallsnap.segment_turns`.

Detection (paper, section 4.2): the rotation inside a window of ``window_s`` seconds
centred on every sample; runs above the threshold are turns, placed where they peak.
Consolidation: wobble trips the detector too, so each turn is measured again between the
*settled* headings on either side of it (the travel-weighted mean heading over a few
metres), turns with little travel between them merge, and turns that then rotate less than
the threshold are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.odometry import Odometry

__all__ = ["Track", "Turn", "consolidate", "detect_turns", "reversals", "settled_heading"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Turn:
    """A turn: where it peaks and the samples its detection window spans."""

    peak: int  # sample index where the windowed rotation peaks
    lo: int  # the turn rotates from the heading after ``lo`` samples ...
    hi: int  # ... to the heading after ``hi`` samples
    strength: float  # the windowed rotation at the peak, absolute


@dataclass(frozen=True, slots=True, eq=False)
class Track:
    """Running sums over a log that every step of turn finding reads.

    Index ``k`` of each array describes the log after its first ``k`` samples.
    """

    t: FloatArray
    heading: FloatArray  # cumulative rotation
    travelled: FloatArray  # cumulative forward motion (back is negative)
    distance: FloatArray  # cumulative travel, either way
    weight_sum: FloatArray  # travel-weighted sums for mean headings (one longer)
    weighted_heading_sum: FloatArray

    @classmethod
    def of(cls, odometry: Odometry) -> Track:
        """The running sums of ``odometry``."""
        heading = np.concatenate([[0.0], np.cumsum(odometry.dr)])
        travelled = np.concatenate([[0.0], np.cumsum(odometry.dm)])
        distance = np.concatenate([[0.0], np.cumsum(np.abs(odometry.dm))])
        # sample i weighs its travel, with its heading after its update (heading[i + 1])
        weight = np.concatenate([[0.0], np.abs(odometry.dm)])
        weight_sum = np.concatenate([[0.0], np.cumsum(weight)])
        weighted = np.concatenate([[0.0], np.cumsum(weight * heading)])
        return cls(odometry.t, heading, travelled, distance, weight_sum, weighted)


def count_at_or_before(t: FloatArray, offset_s: float) -> IntArray:
    """For every sample ``i``, how many samples have ``t <= t[i] + offset_s``.

    Equal to ``searchsorted(t, t + offset_s, "right")``.  A log at a steady rate is
    answered by shifting indices, checked against the times; only samples where the
    check fails (jitter, gaps) pay for a binary search.
    """
    n = t.size
    step = float(np.median(np.diff(t[: min(n, 10_001)]))) if n > 1 else 0.0
    if step <= 0:
        return np.searchsorted(t, t + offset_s, side="right").astype(np.int64)
    count = np.clip(np.arange(n) + int(np.floor(offset_s / step + 1e-9)) + 1, 0, n)
    target = t + offset_s
    below = np.ones(n, dtype=bool)
    has_prev = count > 0
    below[has_prev] = t[count[has_prev] - 1] <= target[has_prev]
    above = np.ones(n, dtype=bool)
    has_next = count < n
    above[has_next] = t[count[has_next]] > target[has_next]
    wrong = np.flatnonzero(~(below & above))
    count[wrong] = np.searchsorted(t, target[wrong], side="right")
    return count.astype(np.int64)


def windowed(track: Track, window_s: float) -> tuple[FloatArray, IntArray, IntArray]:
    """Rotation inside a window of ``window_s`` centred on every sample, and its bounds."""
    lo = count_at_or_before(track.t, -window_s / 2)
    hi = count_at_or_before(track.t, window_s / 2)
    return track.heading[hi] - track.heading[lo], lo, hi


def detect_turns(
    track: Track, *, window_s: float, min_turn_rad: float, slow_window_s: float | None
) -> list[Turn]:
    """Turns found by the narrow window, plus slow ones only the wide window sees."""
    rotation, lo, hi = windowed(track, window_s)
    turns = _find_turns(rotation, lo, hi, min_turn_rad)
    if slow_window_s is not None:
        rotation, lo, hi = windowed(track, max(slow_window_s, window_s))
        turns = _add_disjoint(turns, _find_turns(rotation, lo, hi, min_turn_rad))
    return turns


def _find_turns(
    rotation: FloatArray, lo: IntArray, hi: IntArray, min_turn_rad: float
) -> list[Turn]:
    """Runs of one sign above the threshold, each with the middle of its peak plateau."""
    level = np.where(np.abs(rotation) >= min_turn_rad, np.sign(rotation), 0.0)
    change = np.flatnonzero(np.diff(level) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [rotation.size]])
    keep = level[starts] != 0
    starts, ends = starts[keep], ends[keep]
    if starts.size == 0:
        return []
    peaks, strength = _plateau_middles(np.abs(rotation), starts, ends)
    return [
        Turn(p, a, b, v)
        for p, a, b, v in zip(
            peaks.tolist(),
            lo[starts].tolist(),
            hi[ends - 1].tolist(),
            strength.tolist(),
            strict=True,
        )
    ]


def _plateau_middles(
    values: FloatArray, starts: IntArray, ends: IntArray
) -> tuple[IntArray, FloatArray]:
    """For each run ``starts[k]:ends[k]``: where it peaks (mid-plateau) and the peak value."""
    bounds = np.stack([starts, ends], axis=1).ravel()
    padded = np.append(values, 0.0)  # reduceat needs every index < size
    peak = np.maximum.reduceat(padded, bounds)[::2]
    run = np.zeros(values.size + 1, dtype=np.int64)
    run[starts] += 1  # starts are unique, and so are ends
    run[ends] -= 1
    inside = np.cumsum(run)[:-1] > 0
    opened = np.zeros(values.size, dtype=np.int64)
    opened[starts] = 1
    which = np.cumsum(opened) - 1
    level = peak[which] - 1e-9 * np.maximum(1.0, peak[which])
    top = np.flatnonzero(inside & (values >= level))
    counts = np.bincount(which[top], minlength=starts.size)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return top[first + counts // 2].astype(np.int64), peak


def _add_disjoint(turns: list[Turn], extra: list[Turn]) -> list[Turn]:
    """``turns`` plus those of ``extra`` that overlap none of them, in order."""
    if not turns or not extra:
        return sorted(turns + extra, key=lambda t: t.peak)
    starts = np.array([t.lo for t in turns], dtype=np.int64)
    order = np.argsort(starts, kind="stable")
    starts = starts[order]
    reach = np.maximum.accumulate(np.array([t.hi for t in turns], dtype=np.int64)[order])
    e_lo = np.array([e.lo for e in extra], dtype=np.int64)
    e_hi = np.array([e.hi for e in extra], dtype=np.int64)
    before = np.searchsorted(starts, e_hi, side="left")  # turns starting before e ends
    overlaps = (before > 0) & (reach[np.maximum(before - 1, 0)] > e_lo)
    new = [e for e, o in zip(extra, overlaps.tolist(), strict=True) if not o]
    return sorted(turns + new, key=lambda t: t.peak)


def _merge_close(turns: list[Turn], distance: FloatArray, min_length_m: float) -> list[Turn]:
    """Merge turns less than ``min_length_m`` of travel (either way) apart, peak to peak.

    A turn done in several goes, or a spin with some creeping in between, becomes one; the
    merged turn sits where its strongest part peaked.
    """
    out: list[Turn] = []
    for turn in turns:
        prev = out[-1] if out else None
        if prev is None or distance[turn.peak] - distance[prev.peak] >= min_length_m:
            out.append(turn)
            continue
        strongest = turn if turn.strength > prev.strength else prev
        out[-1] = Turn(strongest.peak, prev.lo, max(prev.hi, turn.hi), strongest.strength)
    return out


def settled_rotations(
    track: Track, turns: list[Turn], settle_m: float, *, bounded: bool
) -> FloatArray:
    """Each turn's rotation: from the heading settled before it to the one settled after.

    The settled heading is the travel-weighted mean heading over up to ``settle_m`` of
    travel next to the turn, so wobble averages out, rotation on the spot carries no
    weight, and slow rotation just outside the detection window still counts.  With
    ``bounded`` the windows stop at the neighbouring turns.  With no travel there, the
    heading where the still stretch begins (or ends) is used.
    """
    lo = np.array([t.lo for t in turns], dtype=np.int64)
    hi = np.array([t.hi for t in turns], dtype=np.int64)
    last = track.heading.size - 1
    left = np.concatenate([[0], hi[:-1]]) if bounded else np.zeros_like(lo)
    right = np.concatenate([lo[1:], [last]]) if bounded else np.full_like(hi, last)
    before = settled_heading(track, left, lo, settle_m, end=True)[0]
    after = settled_heading(track, hi, right, settle_m, end=False)[0]
    return after - before


def settled_heading(
    track: Track, lows: IntArray, highs: IntArray, settle_m: float | FloatArray, *, end: bool
) -> tuple[FloatArray, FloatArray]:
    """Travel-weighted mean heading over ``settle_m`` at the end (or start) of each stretch.

    Stretch ``k`` runs from the heading after ``lows[k]`` samples to the one after
    ``highs[k]``.  Also returns the time in the middle of each window.
    """
    distance, heading = track.distance, track.heading
    if end:
        a = np.maximum(lows, np.searchsorted(distance, distance[highs] - settle_m, "left"))
        b = highs
    else:
        a = lows
        b = np.minimum(highs, np.searchsorted(distance, distance[lows] + settle_m, "right"))
    b = np.maximum(a, b)
    w = track.weight_sum[b + 1] - track.weight_sum[a + 1]
    fallback = heading[a] if end else heading[b]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (track.weighted_heading_sum[b + 1] - track.weighted_heading_sum[a + 1]) / w
    last = track.t.size - 1
    middle = (track.t[np.clip(a - 1, 0, last)] + track.t[np.clip(b - 1, 0, last)]) / 2
    return np.where(w > 1e-9, mean, fallback), middle


def consolidate(
    track: Track, turns: list[Turn], *, min_turn_rad: float, min_length_m: float, settle_m: float
) -> tuple[list[Turn], FloatArray]:
    """Drop wobble, merge close turns, then keep those that rotate enough.

    Wobble trips the detector too, but the settled headings on either side of it agree,
    so it goes first; what is left and close together is one turn done in several goes.
    Dropping a turn joins its two stretches, which changes its neighbours' settled
    headings, so the last step repeats until every remaining turn is large enough.
    A full spin on the spot is no turn: rotations are compared wrapped.
    """
    if turns:
        rotations = settled_rotations(track, turns, settle_m, bounded=False)
        turns = _large(turns, rotations, min_turn_rad)
    turns = _merge_close(turns, track.distance, min_length_m)
    while turns:
        rotations = settled_rotations(track, turns, settle_m, bounded=True)
        kept = _large(turns, rotations, min_turn_rad)
        if len(kept) == len(turns):
            return turns, rotations
        turns = kept
    return turns, np.zeros(0)


def _large(turns: list[Turn], rotations: FloatArray, min_turn_rad: float) -> list[Turn]:
    keep = np.abs(wrap_angle(rotations)) >= min_turn_rad
    return [t for t, k in zip(turns, keep.tolist(), strict=True) if k]


def reversals(track: Track, min_length_m: float) -> list[Turn]:
    """Where the device backs up a hallway: turning points of its forward travel.

    A turning point counts when at least ``min_length_m`` (1 m at least) is travelled on
    either side of it, so jitter while standing still is none.  Each is returned as a
    zero-width turn at the sample where the travel peaks (or bottoms out).
    """
    s = track.travelled
    h = max(min_length_m, 1.0)
    if (np.maximum.accumulate(s) - s).max() < h and (s - np.minimum.accumulate(s)).max() < h:
        return []  # never backs up by h: the common case, decided in two passes
    level = np.floor(s / (h / 2)).astype(np.int64)
    moves = np.concatenate([[0], np.flatnonzero(np.diff(level)) + 1])
    points = _zigzag(level[moves].tolist(), moves.tolist())
    # each extremum exactly: the highest (lowest) travel between its neighbours
    bounds = [0, *points, s.size - 1]
    out = []
    for k in range(1, len(bounds) - 1):
        a, b = bounds[k - 1], bounds[k + 1]
        up = s[bounds[k]] >= s[a]
        i = a + int(np.argmax(s[a : b + 1]) if up else np.argmin(s[a : b + 1]))
        peak = max(0, i - 1)  # travel after i samples peaks: sample i - 1 is the last forward
        out.append(Turn(peak, peak, peak, float(np.pi)))
    return out


def _zigzag(levels: list[int], where: list[int]) -> list[int]:
    """Indices of the extremes of a walk over levels, keeping swings of two levels or more."""
    points: list[int] = []
    best_level, best_at, direction = levels[0], where[0], 0
    for level, at in zip(levels, where, strict=True):
        if (direction >= 0 and level > best_level) or (direction <= 0 and level < best_level):
            best_level, best_at = level, at
            if direction == 0 and abs(level - levels[0]) >= 2:
                direction = 1 if level > levels[0] else -1
        elif abs(level - best_level) >= 2:
            if direction != 0:
                points.append(best_at)
            direction = 1 if level > best_level else -1
            best_level, best_at = level, at
    return points
