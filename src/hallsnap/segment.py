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
from hallsnap.odometry import Odometry

__all__ = ["Segment", "segment_turns"]

IntArray = NDArray[np.int64]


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
    sign: float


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
    min_length_m: float = 0.5,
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
        Turns with less travel than this between them merge into one.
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
    travelled = np.concatenate([[0.0], np.cumsum(odometry.dm)])
    turns = _merge_close(turns, heading, travelled, min_turn_rad, min_length_m)
    return _build_segments(odometry, turns, heading, travelled, min_length_m)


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
        turn = _Turn(peak, int(lo[a]), int(hi[b - 1]), float(level[a]))
        prev = turns[-1] if turns else None
        if prev is not None and prev.sign == turn.sign and turn.lo <= prev.hi:
            if abs(rotation[peak]) > abs(rotation[prev.peak]):
                prev.peak = peak
            prev.hi = turn.hi
        else:
            turns.append(turn)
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


def _merge_close(
    turns: list[_Turn],
    heading: NDArray[np.float64],
    travelled: NDArray[np.float64],
    min_turn_rad: float,
    min_length_m: float,
) -> list[_Turn]:
    """Merge turns with less than ``min_length_m`` of travel between them.

    The merged turn keeps the first one's position; one that then rotates less than the
    threshold (a jog, left then right) is dropped.
    """
    out: list[_Turn] = []
    for turn in turns:
        prev = out[-1] if out else None
        if prev is None or travelled[turn.peak] - travelled[prev.peak] >= min_length_m:
            out.append(_Turn(turn.peak, max(turn.lo, prev.hi if prev else 0), turn.hi, turn.sign))
            continue
        prev.hi = turn.hi
        if abs(heading[prev.hi] - heading[prev.lo]) < min_turn_rad:
            out.pop()
    return out


def _build_segments(
    odometry: Odometry,
    turns: list[_Turn],
    heading: NDArray[np.float64],
    travelled: NDArray[np.float64],
    min_length_m: float,
) -> tuple[Segment, ...]:
    n = len(odometry)
    peaks = [t.peak for t in turns]
    rotations = [float(heading[t.hi] - heading[t.lo]) for t in turns]
    first_turn = 0.0
    if peaks and (peaks[0] == 0 or travelled[peaks[0]] < min_length_m):
        first_turn = rotations.pop(0)  # turning on the spot before setting off
        peaks.pop(0)
    if peaks and travelled[n] - travelled[peaks[-1]] < min_length_m:
        peaks.pop()  # a last turn with no travel after it changes nothing
        rotations.pop()
    bounds = np.array([0, *peaks, n], dtype=np.int64)
    lengths = travelled[bounds[1:]] - travelled[bounds[:-1]]
    t = odometry.t
    return tuple(
        Segment(
            k,
            float(lengths[k]),
            r,
            int(bounds[k]),
            int(bounds[k + 1]),
            float(t[bounds[k]]),
            float(t[bounds[k + 1] - 1]),
        )
        for k, r in enumerate([first_turn, *rotations])
    )
