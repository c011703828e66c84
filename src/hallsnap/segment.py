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
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError
from hallsnap.odometry import Odometry
from hallsnap.turns import (
    Track,
    Turn,
    consolidate,
    detect_turns,
    reversals,
    settled_rotations,
    windowed,
)

__all__ = ["Segment", "segment_turns"]

WEAK_TURN_MAX_RAD = np.radians(170.0)  # a weak turn rotates less: not a spin or U-turn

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
        ``dM``: forward motion over the segment's samples; negative when the device
        backs up (a reversal ends the segment before it).
    turn_rad : float
        ``dR``: the rotation of the turn that starts the segment (0 for a first segment
        that starts straight).
    i_start, i_end : int
        The segment's samples are ``i_start:i_end`` (end exclusive).
    t_start, t_end : float
        Times of its first and last sample.
    weak : bool
        Its turn is a weak one (see :func:`segment_turns`' ``weak_turn_rad``): the
        global search may take it for no turn at all and join the segment to the one
        before.
    joined_turns_rad : tuple of float
        The weak turns inside a segment that the search made of several (in order):
        each is scored as a run going straight on at that point.
    """

    index: int
    length_m: float
    turn_rad: float
    i_start: int
    i_end: int
    t_start: float
    t_end: float
    weak: bool = False
    joined_turns_rad: tuple[float, ...] = ()


def windowed_rotation(odometry: Odometry, window_s: float) -> NDArray[np.float64]:
    """Rotation inside a window of ``window_s`` seconds centred on every sample.

    Examples
    --------
    >>> odo = Odometry(np.arange(5.0), np.zeros(5), np.array([0, 0, 1.0, 0, 0]))
    >>> windowed_rotation(odo, 2.5).tolist()
    [0.0, 1.0, 1.0, 1.0, 0.0]
    """
    return windowed(Track.of(odometry), window_s)[0]


def segment_turns(
    odometry: Odometry,
    *,
    window_s: float = 1.5,
    min_turn_rad: float = 0.4,
    min_length_m: float = 4.0,
    settle_m: float = 3.0,
    slow_window_s: float | None = 6.0,
    weak_turn_rad: float | None = None,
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
    weak_turn_rad : float or None, keyword-only
        Also cut at the turns a segmentation with this lower threshold finds that lie
        at least ``min_length_m`` of travel from every other cut; their segments are
        marked ``weak``.  Their settled rotation may reach ``min_turn_rad``: a turn whose
        windowed rotation stays below the threshold can settle above it, and a turn's
        settled rotation depends on the turns next to it, so one the threshold's
        segmentation drops as just too small can read just above it among the weak
        turns.  Only one that reads as much as a U-turn (``WEAK_TURN_MAX_RAD``, 170
        degrees: a spin or U-turn the threshold's segmentation dropped on purpose) is
        left out.  A real turn
        misread by more than half its size falls below ``min_turn_rad`` (at the paper's
        noise, 0.8 rad, a 90-degree turn can read 44 degrees), and so would be missed;
        a weak cut that is no turn (a swerve, a heading error) is dropped again by the
        global search (:mod:`hallsnap.search.joins`).  ``None`` (default): none.

    Returns
    -------
    tuple of Segment
        At least one; consecutive segments share no samples and cover the whole log.

    Examples
    --------
    On a map of right angles (threshold 0.785 rad), a 90-degree turn read as 40 degrees is
    missed, and found as a weak one:

    >>> t = np.arange(0, 30, 0.05)
    >>> dr = np.where((t >= 10) & (t < 11), np.radians(40) * 0.05, 0.0)
    >>> dm = np.where(dr == 0, 0.05, 0.0)
    >>> len(segment_turns(Odometry(t, dm, dr), min_turn_rad=0.785))
    1
    >>> [(round(s.length_m, 1), s.weak) for s in segment_turns(
    ...     Odometry(t, dm, dr), min_turn_rad=0.785, weak_turn_rad=0.628)]
    [(10.0, False), (19.0, True)]
    """
    _check_knobs(window_s, min_turn_rad, min_length_m)
    if weak_turn_rad is not None and not (np.isfinite(weak_turn_rad) and weak_turn_rad > 0):
        raise OdometryError(
            f"weak_turn_rad: expected a positive number or None, got {weak_turn_rad}"
        )
    track = _track(odometry)
    cut: dict[str, Any] = {
        "window_s": window_s,
        "min_length_m": min_length_m,
        "settle_m": settle_m,
        "windows": {},
    }
    strong = _segments(odometry, track, min_turn_rad, slow_window_s, **cut)
    if weak_turn_rad is None or weak_turn_rad >= min_turn_rad:
        return strong
    weak = _segments(odometry, track, weak_turn_rad, slow_window_s, **cut)
    return _with_weak_cuts(strong, weak, track, min_length_m)


def _segments(
    odometry: Odometry,
    track: Track,
    min_turn_rad: float,
    slow_window_s: float | None,
    *,
    window_s: float,
    min_length_m: float,
    settle_m: float,
    windows: dict[float, Any],
) -> tuple[Segment, ...]:
    """:func:`segment_turns` at one threshold, on the log's track.

    ``windows`` keeps the track's windowed rotations between thresholds.
    """
    turns = detect_turns(
        track,
        window_s=window_s,
        min_turn_rad=min_turn_rad,
        slow_window_s=slow_window_s,
        windows=windows,
    )
    turns, rotations = consolidate(
        track, turns, min_turn_rad=min_turn_rad, min_length_m=min_length_m, settle_m=settle_m
    )
    turns, rotations = _with_reversals(track, turns, rotations, min_length_m, settle_m)
    return _build_segments(odometry, turns, rotations, track, min_length_m)


def _track(odometry: Odometry) -> Track:
    """``Track.of(odometry)``, the same numbers, in fewer passes over the log.

    Every running sum is written straight into its array, and the travel-weighted
    sums start with the running distance (their first weight is 0).  A log that never
    backs up (no ``dm`` with its sign bit set, not even -0.0) has travelled exactly its
    distance: the two share one array.
    """
    n = len(odometry)
    heading, distance, weighted = np.empty(n + 1), np.empty(n + 2), np.empty(n + 2)
    heading[0] = distance[0] = distance[1] = weighted[0] = weighted[1] = 0.0
    np.cumsum(odometry.dr, out=heading[1:])
    weight = np.abs(odometry.dm)
    np.cumsum(weight, out=distance[2:])
    travelled = distance[1:]
    if np.signbit(odometry.dm).any():
        travelled = np.empty(n + 1)
        travelled[0] = 0.0
        np.cumsum(odometry.dm, out=travelled[1:])
    weight *= heading[1:]  # sample i weighs its travel with its heading after it
    np.cumsum(weight, out=weighted[2:])
    return Track(odometry.t, heading, travelled, distance[1:], distance, weighted)


def _with_weak_cuts(
    strong: tuple[Segment, ...],
    weak: tuple[Segment, ...],
    track: Track,
    min_length_m: float,
) -> tuple[Segment, ...]:
    """``strong``'s cuts and the weak turns of ``weak`` far enough from all of them.

    A turn of ``weak`` far from every cut of ``strong`` is one ``strong`` missed (its
    window read below the threshold) or dropped as too small, even where its settled
    rotation here reaches the threshold; but not a spin or U-turn (``WEAK_TURN_MAX_RAD``),
    which ``strong`` drops on purpose.
    """
    at = np.array([s.i_start for s in strong[1:]], dtype=np.int64)
    where = np.array([s.i_start for s in weak[1:]], dtype=np.int64)
    far = _far_from(track.distance, at, where, min_length_m)
    extra = [
        s
        for s, before, ok in zip(weak[1:], weak[:-1], far.tolist(), strict=True)
        if ok
        and abs(s.turn_rad) < WEAK_TURN_MAX_RAD
        and (s.length_m < 0) == (before.length_m < 0)  # not where it backs up
    ]
    if not extra:
        return strong
    cuts = sorted(
        [(s.i_start, s.turn_rad, False) for s in strong[1:]]
        + [(s.i_start, s.turn_rad, True) for s in extra]
    )
    bounds = np.array([0, *(c[0] for c in cuts), strong[-1].i_end], dtype=np.int64)
    lengths = track.travelled[bounds[1:]] - track.travelled[bounds[:-1]]
    t = track.t
    turns = [(strong[0].turn_rad, False), *((c[1], c[2]) for c in cuts)]
    return tuple(
        Segment(k, float(lengths[k]), float(r), int(a), int(b), float(t[a]), float(t[b - 1]), w)
        for k, ((r, w), a, b) in enumerate(
            zip(turns, bounds[:-1].tolist(), bounds[1:].tolist(), strict=True)
        )
    )


def _far_from(
    distance: FloatArray, cuts: IntArray, where: IntArray, min_length_m: float
) -> NDArray[np.bool_]:
    """Which samples ``where`` lie ``min_length_m`` of travel or more from all ``cuts``.

    ``cuts`` are in order, so the nearest of them is found by bisection; a sample on a
    cut is never far from it, not even with ``min_length_m`` 0.
    """
    if cuts.size == 0:
        return np.ones(where.size, dtype=bool)
    at = distance[cuts]
    here = distance[where]
    k = np.searchsorted(at, here)
    before = np.abs(here - at[np.maximum(k - 1, 0)])
    after = np.abs(at[np.minimum(k, at.size - 1)] - here)
    return np.asarray((np.minimum(before, after) >= min_length_m) & ~np.isin(where, cuts))


def _with_reversals(
    track: Track, turns: list[Turn], rotations: FloatArray, min_length_m: float, settle_m: float
) -> tuple[list[Turn], FloatArray]:
    """Add a boundary where the device backs up, unless a turn is already there."""
    backs = reversals(track, min_length_m)
    peaks = np.array([t.peak for t in turns], dtype=np.int64)
    far = [
        r
        for r in backs
        if peaks.size == 0
        or np.abs(track.distance[peaks] - track.distance[r.peak]).min() >= min_length_m
    ]
    if not far:
        return turns, rotations
    extra = settled_rotations(track, far, settle_m, bounded=False)
    order = np.argsort([t.peak for t in turns + far], kind="stable")
    merged = [(turns + far)[i] for i in order]
    return merged, np.concatenate([rotations, extra])[order]


def _check_knobs(window_s: float, min_turn_rad: float, min_length_m: float) -> None:
    for name, value in (("window_s", window_s), ("min_turn_rad", min_turn_rad)):
        if not (np.isfinite(value) and value > 0):
            raise OdometryError(f"{name}: expected a positive number, got {value}")
    if not (np.isfinite(min_length_m) and min_length_m >= 0):
        raise OdometryError(f"min_length_m: expected a number >= 0, got {min_length_m}")


def _build_segments(
    odometry: Odometry,
    turns: list[Turn],
    rotations: FloatArray,
    track: Track,
    min_length_m: float,
) -> tuple[Segment, ...]:
    n = len(odometry)
    distance = track.distance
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
    lengths = track.travelled[bounds[1:]] - track.travelled[bounds[:-1]]
    t = odometry.t
    return tuple(
        Segment(k, *fields)
        for k, fields in enumerate(
            zip(
                lengths.tolist(),
                [float(r) for r in [first_turn, *turn_rad]],
                bounds[:-1].tolist(),
                bounds[1:].tolist(),
                t[bounds[:-1]].tolist(),
                t[bounds[1:] - 1].tolist(),
                strict=True,
            )
        )
    )
