"""Turn segmentation: cut an odometry log into straight segments (paper, section 4.2).

A sliding window over the rotation finds significant turns: for each sample, the rotation
inside a window of ``window_s`` seconds centred on it.  Where that windowed rotation stays
above ``min_turn_rad`` (with one sign) the device is turning; the sample where it peaks is
the turn's position, and the log is cut there.  Each :class:`Segment` is then one large
update ``{dM, dR}``: ``dR`` is the heading change across the turn that starts it (the
windowed peak rotation when the turn fits in the window, and the whole turn when it is
slower), ``dM`` the forward motion from its turn to the next.

The paper uses 30 frames at 20 Hz, so the default window is 1.5 s, which works at any rate.
Wobble inside a hallway stays below the threshold, and stops (no motion, no rotation) do
not split anything.  A second, wider window (6 s) catches slow curving turns that never
rotate ``min_turn_rad`` within the narrow one.  Two turns with less than ``min_length_m``
of travel between them (a turn done in two goes, a U-turn in a corridor) merge into one;
if what is left rotates less than the threshold, it is no turn at all.

Examples
--------
>>> import numpy as np
>>> from hallsnap import Odometry, segment_turns
>>> t = np.arange(0, 30, 0.05)
>>> dr = np.where((t >= 10) & (t < 11), np.pi / 2 * 0.05, 0.0)   # a 90-degree left turn
>>> dm = np.where(dr == 0, 0.05, 0.0)                            # 1 m/s when not turning
>>> segs = segment_turns(Odometry(t, dm, dr))
>>> [(round(s.length_m, 1), round(s.turn_rad, 3)) for s in segs]
[(10.0, 0.0), (19.0, 1.571)]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError
from hallsnap.geometry import wrap_angle
from hallsnap.odometry import Odometry

__all__ = ["Segment", "segment_turns"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Segment:
    """One straight trajectory segment ``{dM, dR}``.

    Attributes
    ----------
    index : int
        Position in the trajectory, from 0.
    length_m : float
        ``dM``: forward motion over the segment's samples.
    turn_rad : float
        ``dR``: the rotation of the turn that starts the segment (0 for a first segment
        that starts straight).
    i_start, i_end : int
        The segment's samples are ``i_start:i_end`` (end exclusive).
    t_start, t_end : float
        Times of its first and last sample.
    """

    index: int
    length_m: float
    turn_rad: float
    i_start: int
    i_end: int
    t_start: float
    t_end: float


@dataclass(slots=True)
class _Turn:
    peak: int  # sample index where the windowed rotation peaks
    lo: int  # the turn rotates from the heading after ``lo`` samples ...
    hi: int  # ... to the heading after ``hi`` samples
    strength: float  # the windowed rotation at the peak, absolute


def windowed_rotation(odometry: Odometry, window_s: float) -> NDArray[np.float64]:
    """Rotation inside a window of ``window_s`` seconds centred on every sample.

    Examples
    --------
    >>> odo = Odometry(np.arange(5.0), np.zeros(5), np.array([0, 0, 1.0, 0, 0]))
    >>> windowed_rotation(odo, 2.5).tolist()
    [0.0, 1.0, 1.0, 1.0, 0.0]
    """
    heading, lo, hi = _window_bounds(odometry, window_s)
    return heading[hi] - heading[lo]


def _window_bounds(
    odometry: Odometry, window_s: float
) -> tuple[NDArray[np.float64], IntArray, IntArray]:
    heading = np.concatenate([[0.0], np.cumsum(odometry.dr)])  # after k samples
    t = odometry.t
    lo = np.searchsorted(t, t - window_s / 2, side="right").astype(np.int64)
    hi = np.searchsorted(t, t + window_s / 2, side="right").astype(np.int64)
    return heading, lo, hi


def segment_turns(
    odometry: Odometry,
    *,
    window_s: float = 1.5,
    min_turn_rad: float = 0.4,
    min_length_m: float = 4.0,
    settle_m: float = 3.0,
    slow_window_s: float | None = 6.0,
) -> tuple[Segment, ...]:
    """Cut an odometry log at its significant turns.

    Parameters
    ----------
    odometry : Odometry
    window_s : float, keyword-only
        Width of the sliding window (the paper: 30 frames at 20 Hz = 1.5 s).
    min_turn_rad : float, keyword-only
        Windowed rotation that counts as a turn.  Hallways at 45 degrees need it well
        below 0.785.
    min_length_m : float, keyword-only
        Turns with less travel (either way) than this between them merge into one.
    settle_m : float, keyword-only
        A turn's rotation ``dR`` is measured between the mean headings over this much
        travel before and after it.
    slow_window_s : float or None, keyword-only
        A second, wider window that catches slow curving turns, which rotate less than
        ``min_turn_rad`` within ``window_s``; ``None`` turns it off.

    Returns
    -------
    tuple of Segment
        At least one; consecutive segments share no samples and cover the whole log.
    """
    _check_knobs(window_s, min_turn_rad, min_length_m)
    heading, lo, hi = _window_bounds(odometry, window_s)
    turns = _find_turns(heading[hi] - heading[lo], lo, hi, min_turn_rad)
    if slow_window_s is not None:
        _, lo, hi = _window_bounds(odometry, max(slow_window_s, window_s))
        slow = _find_turns(heading[hi] - heading[lo], lo, hi, min_turn_rad)
        turns = _add_disjoint(turns, slow)
    distance = np.concatenate([[0.0], np.cumsum(np.abs(odometry.dm))])
    turns, rotations = _consolidate(
        turns,
        heading,
        distance,
        min_turn_rad=min_turn_rad,
        min_length_m=min_length_m,
        settle_m=settle_m,
    )
    return _build_segments(odometry, turns, rotations, distance, min_length_m)


def _check_knobs(window_s: float, min_turn_rad: float, min_length_m: float) -> None:
    for name, value in (("window_s", window_s), ("min_turn_rad", min_turn_rad)):
        if not (np.isfinite(value) and value > 0):
            raise OdometryError(f"{name}: expected a positive number, got {value}")
    if not (np.isfinite(min_length_m) and min_length_m >= 0):
        raise OdometryError(f"min_length_m: expected a number >= 0, got {min_length_m}")


def _find_turns(
    rotation: NDArray[np.float64], lo: IntArray, hi: IntArray, min_turn_rad: float
) -> list[_Turn]:
    """Runs of one sign above the threshold; overlapping runs of the same sign merge."""
    level = np.where(np.abs(rotation) >= min_turn_rad, np.sign(rotation), 0.0)
    change = np.flatnonzero(np.diff(level) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [rotation.size]])
    keep = level[starts] != 0
    turns: list[_Turn] = []
    for a, b in zip(starts[keep].tolist(), ends[keep].tolist(), strict=True):
        peak = a + _plateau_middle(np.abs(rotation[a:b]))
        turns.append(_Turn(peak, int(lo[a]), int(hi[b - 1]), float(abs(rotation[peak]))))
    return turns


def _add_disjoint(turns: list[_Turn], extra: list[_Turn]) -> list[_Turn]:
    """``turns`` plus those of ``extra`` that overlap none of them, in order."""
    starts = np.array([t.lo for t in turns], dtype=np.int64)
    ends = np.array([t.hi for t in turns], dtype=np.int64)
    new = [e for e in extra if not np.any((starts < e.hi) & (ends > e.lo))]
    return sorted(turns + new, key=lambda t: t.peak)


def _plateau_middle(values: NDArray[np.float64]) -> int:
    """Index of the maximum; the middle one when the maximum is a plateau."""
    top = np.flatnonzero(values >= values.max() - 1e-9 * max(1.0, values.max()))
    return int(top[top.size // 2])


def _merge_close(turns: list[_Turn], distance: FloatArray, min_length_m: float) -> list[_Turn]:
    """Merge turns with less than ``min_length_m`` of travel (either way) between them.

    A turn done in several goes, or a spin with some creeping in between, becomes one; the
    merged turn sits where its strongest part peaked.
    """
    out: list[_Turn] = []
    for turn in turns:
        prev = out[-1] if out else None
        if prev is None or distance[turn.lo] - distance[prev.hi] >= min_length_m:
            out.append(_Turn(turn.peak, turn.lo, turn.hi, turn.strength))
            continue
        if turn.strength > prev.strength:
            prev.peak, prev.strength = turn.peak, turn.strength
        prev.hi = max(prev.hi, turn.hi)
    return out


def _settled_rotations(
    turns: list[_Turn],
    heading: FloatArray,
    distance: FloatArray,
    settle_m: float,
    *,
    bounded: bool,
) -> FloatArray:
    """Each turn's rotation: from the heading settled before it to the one settled after.

    The settled heading is the travel-weighted mean heading over up to ``settle_m`` of
    travel next to the turn, so wobble averages out, rotation on the spot carries no
    weight, and slow rotation just outside the detection window still counts.  With
    ``bounded`` the windows stop at the neighbouring turns.  With no travel there, the
    heading at the turn's edge is used.
    """
    lo = np.array([t.lo for t in turns], dtype=np.int64)
    hi = np.array([t.hi for t in turns], dtype=np.int64)
    last = heading.size - 1
    left = np.concatenate([[0], hi[:-1]]) if bounded else np.zeros_like(lo)
    right = np.concatenate([lo[1:], [last]]) if bounded else np.full_like(hi, last)
    # sample i weighs its travel, with its heading after its update (heading[i + 1])
    weight = np.concatenate([[0.0], np.diff(distance)])
    cw = np.concatenate([[0.0], np.cumsum(weight)])
    cwh = np.concatenate([[0.0], np.cumsum(weight * heading)])
    before = _window_mean(cw, cwh, heading, distance, left, lo, settle_m, end=True)
    after = _window_mean(cw, cwh, heading, distance, hi, right, settle_m, end=False)
    return after - before


def _window_mean(
    cw: FloatArray,
    cwh: FloatArray,
    heading: FloatArray,
    distance: FloatArray,
    lows: IntArray,
    highs: IntArray,
    settle_m: float,
    *,
    end: bool,
) -> FloatArray:
    """Travel-weighted mean heading over ``settle_m`` at the end (or start) of each stretch."""
    if end:
        a = np.maximum(lows, np.searchsorted(distance, distance[highs] - settle_m, "left"))
        b = highs
    else:
        a = lows
        b = np.minimum(highs, np.searchsorted(distance, distance[lows] + settle_m, "right"))
    b = np.maximum(a, b)
    w = cw[b + 1] - cw[a + 1]
    # no travel at all next to the turn: the heading where the still stretch begins (ends)
    fallback = heading[a] if end else heading[b]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (cwh[b + 1] - cwh[a + 1]) / w
    return np.where(w > 1e-9, mean, fallback)


def _consolidate(
    turns: list[_Turn],
    heading: FloatArray,
    distance: FloatArray,
    *,
    min_turn_rad: float,
    min_length_m: float,
    settle_m: float,
) -> tuple[list[_Turn], FloatArray]:
    """Drop wobble, merge close turns, then keep those that rotate enough.

    Wobble trips the detector too, but the settled headings on either side of it agree,
    so it goes first; what is left and close together is one turn done in several goes.
    Dropping a turn joins its two stretches, which changes its neighbours' settled
    headings, so the last step repeats until every remaining turn is large enough.
    """
    if not turns:
        return turns, np.zeros(0)
    turns = _keep_large(turns, heading, distance, settle_m, min_turn_rad, bounded=False)
    turns = _merge_close(turns, distance, min_length_m)
    while turns:
        rotations = _settled_rotations(turns, heading, distance, settle_m, bounded=True)
        keep = np.abs(wrap_angle(rotations)) >= min_turn_rad  # a full spin is no turn
        if keep.all():
            return turns, rotations
        turns = [t for t, k in zip(turns, keep.tolist(), strict=True) if k]
    return turns, np.zeros(0)


def _keep_large(
    turns: list[_Turn],
    heading: FloatArray,
    distance: FloatArray,
    settle_m: float,
    min_turn_rad: float,
    *,
    bounded: bool,
) -> list[_Turn]:
    if not turns:
        return turns
    rotations = _settled_rotations(turns, heading, distance, settle_m, bounded=bounded)
    keep = np.abs(wrap_angle(rotations)) >= min_turn_rad
    return [t for t, k in zip(turns, keep.tolist(), strict=True) if k]


def _build_segments(
    odometry: Odometry,
    turns: list[_Turn],
    rotations: FloatArray,
    distance: FloatArray,
    min_length_m: float,
) -> tuple[Segment, ...]:
    n = len(odometry)
    peaks = [t.peak for t in turns]
    turn_rad = rotations.tolist()
    first_turn = 0.0
    if peaks and (peaks[0] == 0 or distance[turns[0].lo] < min_length_m):
        first_turn = turn_rad.pop(0)  # turning on the spot before setting off
        peaks.pop(0)
    if peaks and distance[n] - distance[turns[-1].hi] < min_length_m:
        peaks.pop()  # a last turn with no travel after it changes nothing
        turn_rad.pop()
    bounds = np.array([0, *peaks, n], dtype=np.int64)
    travelled = np.concatenate([[0.0], np.cumsum(odometry.dm)])
    lengths = travelled[bounds[1:]] - travelled[bounds[:-1]]
    t = odometry.t
    return tuple(
        Segment(
            k,
            float(lengths[k]),
            float(r),
            int(bounds[k]),
            int(bounds[k + 1]),
            float(t[bounds[k]]),
            float(t[bounds[k + 1] - 1]),
        )
        for k, r in enumerate([first_turn, *turn_rad])
    )
