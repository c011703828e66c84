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

__all__ = [
    "Counts",
    "Track",
    "Turn",
    "consolidate",
    "detect_turns",
    "reversals",
    "settled_heading",
]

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


CHUNK = 1 << 16  # samples per pass of the shift check: its temporaries stay in cache


@dataclass(frozen=True, slots=True, eq=False)
class Counts:
    """``count_at_or_before(t, offset_s)``, kept as a shift and its exceptions.

    The count of sample ``i`` is ``i + shift``, except at the sorted indices ``fixed``,
    where it is ``value``: a log at a steady rate needs only a few exceptions (its ends,
    jitter, gaps), so no array of ``n`` counts is made.
    """

    shift: int
    n: int
    fixed: IntArray
    value: IntArray

    @classmethod
    def of(cls, t: FloatArray, offset_s: float) -> Counts:
        """The counts for ``offset_s``: guessed from the median step, checked, corrected.

        Equal to ``searchsorted(t, t + offset_s, "right")``; only the samples where the
        guess fails the check against the times (or that lie within the shift of the
        ends) pay for a binary search.
        """
        n = t.size
        step = float(np.median(np.diff(t[: min(n, 10_001)]))) if n > 1 else 0.0
        if step <= 0:
            fixed = np.arange(n, dtype=np.int64)
            return cls(0, n, fixed, _search(t, fixed, offset_s))
        shift = int(np.floor(offset_s / step + 1e-9)) + 1
        lo, hi = max(0, 1 - shift), min(n, n - 1 - shift)  # both neighbours exist
        fixed = np.concatenate(
            [
                np.arange(min(lo, n), dtype=np.int64),
                _wrong_shift(t, shift, offset_s, lo, hi),
                np.arange(max(hi, lo, 0), n, dtype=np.int64),
            ]
        )
        return cls(shift, n, fixed, _search(t, fixed, offset_s))

    def at(self, index: IntArray) -> IntArray:
        """The counts of the samples ``index``."""
        out = np.asarray(index, dtype=np.int64) + self.shift
        if self.fixed.size:
            pos = np.minimum(np.searchsorted(self.fixed, index), self.fixed.size - 1)
            hit = self.fixed[pos] == index
            out[hit] = self.value[pos[hit]]
        return out

    def dense(self) -> IntArray:
        """The counts of every sample."""
        out = np.arange(self.shift, self.n + self.shift, dtype=np.int64)
        out[self.fixed] = self.value
        return out


def _search(t: FloatArray, index: IntArray, offset_s: float) -> IntArray:
    """``searchsorted(t, t[index] + offset_s, "right")``."""
    return np.searchsorted(t, t[index] + offset_s, side="right").astype(np.int64)


def _wrong_shift(t: FloatArray, shift: int, offset_s: float, lo: int, hi: int) -> IntArray:
    """Samples of ``lo:hi`` whose count is not ``i + shift``: the check, chunk by chunk."""
    wrong = [np.zeros(0, dtype=np.int64)]
    for a in range(lo, hi, CHUNK):
        b = min(a + CHUNK, hi)
        target = t[a:b] + offset_s
        ok = t[a + shift - 1 : b + shift - 1] <= target
        ok &= t[a + shift : b + shift] > target
        wrong.append(np.flatnonzero(~ok) + a)
    return np.concatenate(wrong)


def count_at_or_before(t: FloatArray, offset_s: float) -> IntArray:
    """For every sample ``i``, how many samples have ``t <= t[i] + offset_s``.

    Equal to ``searchsorted(t, t + offset_s, "right")`` (see :class:`Counts`).
    """
    return Counts.of(t, offset_s).dense()


def windowed(track: Track, window_s: float) -> tuple[FloatArray, IntArray, IntArray]:
    """Rotation inside a window of ``window_s`` centred on every sample, and its bounds."""
    rotation, lo, hi = _windowed(track, window_s)
    return rotation, lo.dense(), hi.dense()


def _windowed(track: Track, window_s: float) -> tuple[FloatArray, Counts, Counts]:
    """:func:`windowed`, with the bounds kept as :class:`Counts`."""
    lo = Counts.of(track.t, -window_s / 2)
    hi = Counts.of(track.t, window_s / 2)
    return _window_rotation(track.heading, lo, hi), lo, hi


def _window_rotation(heading: FloatArray, lo: Counts, hi: Counts) -> FloatArray:
    """``heading[hi] - heading[lo]``: one subtraction of shifted slices, then the exceptions."""
    n = lo.n
    a = min(n, max(0, -lo.shift, -hi.shift))
    b = max(a, min(n, n - lo.shift, n - hi.shift))  # 0 <= i + shift <= n for both
    out = np.empty(n)
    np.subtract(
        heading[a + hi.shift : b + hi.shift], heading[a + lo.shift : b + lo.shift], out=out[a:b]
    )
    mask = np.zeros(n, dtype=bool)  # the exceptions of either, and the edges
    mask[lo.fixed] = True
    mask[hi.fixed] = True
    mask[:a] = True
    mask[b:] = True
    fix = np.flatnonzero(mask)
    out[fix] = heading[hi.at(fix)] - heading[lo.at(fix)]
    return out


def detect_turns(
    track: Track,
    *,
    window_s: float,
    min_turn_rad: float,
    slow_window_s: float | None,
    windows: dict[float, tuple[FloatArray, Counts, Counts]] | None = None,
) -> list[Turn]:
    """Turns found by the narrow window, plus slow ones only the wide window sees.

    ``windows`` keeps the windowed rotations of ``track`` by width, for another call on
    the same track (at another threshold).
    """
    kept = {} if windows is None else windows
    for width in (window_s, max(slow_window_s or window_s, window_s)):
        if width not in kept:
            kept[width] = _windowed(track, width)
    turns = _find_turns(*kept[window_s], min_turn_rad)
    if slow_window_s is not None:
        wide = kept[max(slow_window_s, window_s)]
        turns = _add_disjoint(turns, _find_turns(*wide, min_turn_rad))
    return turns


def _find_turns(rotation: FloatArray, lo: Counts, hi: Counts, min_turn_rad: float) -> list[Turn]:
    """Runs of one sign above the threshold, each with the middle of its peak plateau.

    Only the samples above the threshold are looked at after the first pass.
    """
    above = np.flatnonzero((rotation >= min_turn_rad) | (rotation <= -min_turn_rad))
    if above.size == 0:
        return []
    inside = rotation[above]
    positive = inside > 0
    opens = np.empty(above.size, dtype=bool)  # a run opens: a gap, or the sign flips
    opens[0] = True
    np.not_equal(np.diff(above), 1, out=opens[1:])
    opens[1:] |= positive[1:] != positive[:-1]
    first = np.flatnonzero(opens)  # where each run starts, in ``above``
    last = np.append(first[1:], above.size) - 1
    peaks, strength = _plateau_middles(np.abs(inside), first)
    return [
        Turn(p, a, b, v)
        for p, a, b, v in zip(
            above[peaks].tolist(),
            lo.at(above[first]).tolist(),
            hi.at(above[last]).tolist(),
            strength.tolist(),
            strict=True,
        )
    ]


def _plateau_middles(values: FloatArray, first: IntArray) -> tuple[IntArray, FloatArray]:
    """For the runs of ``values`` starting at ``first``: where each peaks (mid-plateau), its peak.

    A run's plateau: its values within a relative 1e-9 of its peak.
    """
    peak = np.maximum.reduceat(values, first)
    level = peak - 1e-9 * np.maximum(1.0, peak)
    top = np.flatnonzero(values >= np.repeat(level, np.diff(first, append=values.size)))
    counts = np.bincount(np.searchsorted(first, top, side="right") - 1, minlength=first.size)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return top[start + counts // 2].astype(np.int64), peak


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
    if not _backs_up(s, h):
        return []  # never backs up by h: the common case, decided chunk by chunk
    level = s / (h / 2)
    np.floor(level, out=level)  # whole numbers: compared as floats, converted where they move
    moves = np.concatenate([[0], np.flatnonzero(level[1:] != level[:-1]) + 1])
    points = _zigzag(level[moves].astype(np.int64).tolist(), moves.tolist())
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


def _backs_up(s: FloatArray, h: float) -> bool:
    """Whether ``s`` ever falls ``h`` below its running maximum or rises ``h`` above its minimum.

    In chunks that stay in cache, the running extremes carried from chunk to chunk.
    """
    top, bottom = -np.inf, np.inf
    for a in range(0, s.size, CHUNK):
        chunk = s[a : a + CHUNK]
        high = np.maximum.accumulate(chunk)
        np.maximum(high, top, out=high)
        low = np.minimum.accumulate(chunk)
        np.minimum(low, bottom, out=low)
        if (high - chunk).max() >= h or (chunk - low).max() >= h:
            return True
        top, bottom = float(high[-1]), float(low[-1])
    return False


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
