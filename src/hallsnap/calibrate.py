"""Systematic odometry errors from a snapped run, and snapping again with them corrected.

Once a log is snapped, every segment has a known hallway: the odometry's *systematic*
errors can be estimated against the map, as the paper's iterative snapping suggests:

- **motion scale** ``s``: logged forward motion per true metre, ``sum(|dM|) / sum(hM)``;
- **heading drift** ``b`` (rad/s): on a straight hallway the true heading is constant, so
  the heading change between a segment's first and last few metres is drift,
  ``b = sum(c * tau) / sum(tau**2)`` over segments (change ``c`` over time ``tau``);
- **turn scales** ``kL``, ``kR``: each turn's logged rotation, less the drift during it,
  against the true rotation between the two hallways, fitted separately for left and
  right turns (wheel odometry turns one way more than the other).

Each comes with a standard error from its residuals.  Segments flagged as doubtful, the
first one's turn (relative to a start heading that may be off), an open end and turns
next to a reversal are left out.  :func:`calibrate` then corrects the log, snaps it again,
re-estimates on the corrected log and repeats until the estimates settle.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, OdometryNoise, simulate
>>> from hallsnap import snap_odometry, start_at_node
>>> hmap = HallwayMap.from_records(
...     [(f"{r}{c}", 10.0 * c, 10.0 * r) for r in range(3) for c in range(3)],
...     [(f"{r}{c}", f"{r}{c + 1}") for r in range(3) for c in range(2)]
...     + [(f"{r}{c}", f"{r + 1}{c}") for r in range(2) for c in range(3)])
>>> rng = np.random.default_rng(3)
>>> walk = simulate.random_walk(hmap, 60, rng=rng, start="00")
>>> noise = OdometryNoise(motion_scale=1.04, turn_scale_left=0.95, turn_scale_right=1.06)
>>> d = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
>>> odo = simulate.walk_odometry(hmap, walk, rng=rng, noise=noise)
>>> starts = start_at_node(hmap, "00", float(np.arctan2(d[1], d[0])))
>>> cal = estimate_systematic(snap_odometry(hmap, odo, starts))
>>> round(cal.motion_scale.value, 3), round(cal.turn_scale_left.value, 3)
(1.04, 0.95)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hallsnap.noise import noise_of
from hallsnap.odometry import Odometry
from hallsnap.pipeline import PathMatch
from hallsnap.turns import Track, settled_heading, windowed

__all__ = ["Calibrated", "Calibration", "Estimate", "calibrate", "correct", "estimate_systematic"]

FloatArray = NDArray[np.float64]
SETTLE_M = 6.0
STRAIGHT_RAD = 0.1  # a true rotation smaller than this is going straight on
TURN_WINDOW_S, TURN_DEAD_RAD, TURN_BLEND_RAD = 1.5, 0.15, 0.2


@dataclass(frozen=True, slots=True)
class Estimate:
    """A value with its standard error and how many segments or turns it rests on."""

    value: float
    stderr: float
    count: int

    def as_dict(self) -> dict[str, float | int | None]:
        """JSON-ready, with ``None`` for what could not be estimated."""
        return {"value": _finite(self.value), "stderr": _finite(self.stderr), "count": self.count}


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


@dataclass(frozen=True, slots=True)
class Calibration:
    """Systematic errors of an odometry log (1, 1, 1, 0 is a perfect sensor).

    Attributes
    ----------
    motion_scale : Estimate
        Logged motion per true metre.
    turn_scale_left, turn_scale_right : Estimate
        Logged rotation per true radian, counter-clockwise and clockwise turns.
    drift_rad_s : Estimate
        Heading drift, radians per second (counter-clockwise positive).
    """

    motion_scale: Estimate = field(default_factory=lambda: Estimate(1.0, 0.0, 0))
    turn_scale_left: Estimate = field(default_factory=lambda: Estimate(1.0, 0.0, 0))
    turn_scale_right: Estimate = field(default_factory=lambda: Estimate(1.0, 0.0, 0))
    drift_rad_s: Estimate = field(default_factory=lambda: Estimate(0.0, 0.0, 0))

    def as_dict(self) -> dict[str, object]:
        """The ``"calibration"`` estimates of ``summary.json``."""
        return {
            "motion_scale": self.motion_scale.as_dict(),
            "turn_scale_left": self.turn_scale_left.as_dict(),
            "turn_scale_right": self.turn_scale_right.as_dict(),
            "heading_drift_deg_per_min": {
                **self.drift_rad_s.as_dict(),
                "value": _finite(float(np.degrees(self.drift_rad_s.value)) * 60),
                "stderr": _finite(float(np.degrees(self.drift_rad_s.stderr)) * 60),
            },
        }

    def then(self, more: Calibration) -> Calibration:
        """The correction ``self`` followed by ``more``, estimated on the corrected log."""
        return Calibration(
            _times(self.motion_scale, more.motion_scale),
            _times(self.turn_scale_left, more.turn_scale_left),
            _times(self.turn_scale_right, more.turn_scale_right),
            Estimate(
                _drift(self.drift_rad_s.value)
                + _drift(more.drift_rad_s.value) * _mean_turn_scale(self),
                more.drift_rad_s.stderr,
                more.drift_rad_s.count,
            ),
        )


def _times(a: Estimate, b: Estimate) -> Estimate:
    value = b.value if not np.isfinite(b.value) else a.value * b.value
    return Estimate(value if np.isfinite(value) else a.value, a.value * b.stderr, b.count)


def _mean_turn_scale(c: Calibration) -> float:
    """The scale :func:`correct` divides a straight's rotation by.

    The mean of the two turn scales, an unknown one counting as 1.
    """
    return (_scale(c.turn_scale_left.value) + _scale(c.turn_scale_right.value)) / 2


def correct(odometry: Odometry, calibration: Calibration) -> Odometry:
    """The log with the systematic errors taken out.

    Motion is divided by its scale; the drift is subtracted from every sample's rotation
    and the rest divided by the turn scale of the way the device is turning.  Which way is
    judged over a 1.5 s window, not per sample: on a straight, sensor noise flips the
    sign of every other sample and wobble sways both ways, and scaling those by two
    different factors would itself make a drift; so the mean of the two scales is used
    up to 0.15 rad of windowed rotation, blending into the left or right one by 0.35 rad.
    Estimates that could not be
    made (NaN) leave that part alone.
    """
    c = calibration
    dt = np.diff(odometry.t, prepend=odometry.t[0])
    dr = odometry.dr - _drift(c.drift_rad_s.value) * dt
    unbiased = Odometry(odometry.t, odometry.dm, dr)
    rotation = windowed(Track.of(unbiased), TURN_WINDOW_S)[0]
    way = np.sign(rotation) * np.clip((np.abs(rotation) - TURN_DEAD_RAD) / TURN_BLEND_RAD, 0, 1)
    left, right = _scale(c.turn_scale_left.value), _scale(c.turn_scale_right.value)
    turn = (left * (1 + way) + right * (1 - way)) / 2
    return Odometry(odometry.t, odometry.dm / _scale(c.motion_scale.value), dr / turn)


def _scale(value: float) -> float:
    return value if np.isfinite(value) and value > 0 else 1.0


def _drift(value: float) -> float:
    return value if np.isfinite(value) else 0.0


def estimate_systematic(match: PathMatch) -> Calibration:
    """Estimate the motion scale, turn scales and heading drift of a snapped log."""
    usable = _usable(match)
    segs = match.result.segments
    dm = np.array([s.dm_m for s in segs])
    hm = np.array([s.hm_m for s in segs])
    motion = _ratio(dm[usable], hm[usable])
    first, last, t_first, t_last = _settled_ends(match)
    drift = _through_origin((last - first)[usable], (t_last - t_first)[usable])
    # each turn from the previous segment's last metres to this one's first, less drift
    rotated = first - np.concatenate([[first[0]], last[:-1]])
    gap = t_first - np.concatenate([[t_first[0]], t_last[:-1]])
    logged = rotated - _drift(drift.value) * gap
    true = _true_rotations(np.array([s.hr_rad for s in segs]), logged)
    turning = usable & _turn_usable(match) & (np.abs(true) > STRAIGHT_RAD)
    left = turning & (true > 0)
    right = turning & (true < 0)
    return Calibration(
        motion,
        _through_origin(logged[left], true[left]),
        _through_origin(logged[right], true[right]),
        drift,
    )


def _usable(match: PathMatch) -> NDArray[np.bool_]:
    """Segments fit to estimate from: not doubtful, not an open end, not off the map."""
    segs = match.result.segments
    ok = np.array([not (s.open_end or s.off_map) for s in segs])
    for d in noise_of(match.result).doubtful:
        ok[d.segment] = False
    return ok


def _turn_usable(match: PathMatch) -> NDArray[np.bool_]:
    """Turns fit for the turn scales: not the first, none next to a reversal."""
    back = np.array([s.segment.length_m < 0 for s in match.result.segments])
    ok: NDArray[np.bool_] = ~(back | np.concatenate([[False], back[:-1]]))
    ok[0] = False
    return ok


def _ratio(num: FloatArray, den: FloatArray) -> Estimate:
    if den.size == 0 or den.sum() <= 0:
        return Estimate(np.nan, np.nan, 0)
    value = num.sum() / den.sum()
    if den.size < 2:
        return Estimate(float(value), np.nan, int(den.size))
    w = den / den.sum()  # longer segments weigh more
    var = np.sum(w * (num / den - value) ** 2) / (1 - np.sum(w**2))
    return Estimate(float(value), float(np.sqrt(var * np.sum(w**2))), int(den.size))


def _through_origin(y: FloatArray, x: FloatArray) -> Estimate:
    """Least squares ``y = k x``, with the standard error of ``k``."""
    sxx = float(np.sum(x * x))
    if x.size == 0 or sxx <= 0:
        return Estimate(np.nan, np.nan, 0)
    k = float(np.sum(x * y)) / sxx
    if x.size < 2:
        return Estimate(k, np.nan, int(x.size))
    residual = float(np.sum((y - k * x) ** 2)) / (x.size - 1)
    return Estimate(k, float(np.sqrt(residual / sxx)), int(x.size))


def _settled_ends(match: PathMatch) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per segment: the settled heading of its first and last metres, and their times.

    The windows are up to ``SETTLE_M`` long (a third of a shorter segment), longer than
    the segmentation's, so that wobble averages out better.
    """
    track = Track.of(match.odometry)
    lo = np.array([s.segment.i_start for s in match.result.segments], dtype=np.int64)
    hi = np.array([s.segment.i_end for s in match.result.segments], dtype=np.int64)
    length = track.distance[hi] - track.distance[lo]
    settle = np.minimum(SETTLE_M, length / 3)
    first, t_first = settled_heading(track, lo, hi, settle, end=False)
    last, t_last = settled_heading(track, lo, hi, settle, end=True)
    return first, last, t_first, t_last


def _true_rotations(hr: FloatArray, logged: FloatArray) -> FloatArray:
    """The hallways' rotation, unwrapped to the full turn the device made.

    A spin and a quarter turn is 450 degrees, not 90: the candidate nearest the logged
    rotation is taken.
    """
    return hr + 2 * np.pi * np.round((logged - hr) / (2 * np.pi))


@dataclass(frozen=True, slots=True, eq=False)
class Calibrated:
    """The result of :func:`calibrate`.

    Attributes
    ----------
    match : PathMatch
        The snap of the corrected log (of the original, if the corrections were refused).
    calibration : Calibration
        The corrections that produced ``match`` from the original log.
    history : tuple of Calibration
        The estimate after each round, the first from the uncorrected snap.
    first : PathMatch
        The snap of the original log, to compare with.
    corrected : PathMatch
        The snap of the corrected log, kept or not.
    accepted : bool
        Whether the corrections were kept.  They are not when the corrected log fits the
        map worse than the original (a higher score) or a scale is implausible (outside
        0.5-2): then ``match`` is ``first``.  Long stretches off the map (rooms) snapped
        onto corridors are the usual cause: they are fitted too.
    """

    match: PathMatch
    calibration: Calibration
    history: tuple[Calibration, ...]
    first: PathMatch
    corrected: PathMatch
    accepted: bool = True


def calibrate(
    odometry: Odometry,
    snapper: Callable[[Odometry], PathMatch],
    *,
    rounds: int = 5,
    tolerance: float = 0.002,
) -> Calibrated:
    """Snap, estimate the systematic errors, correct, snap again, until they settle.

    Parameters
    ----------
    odometry : Odometry
    snapper : callable
        Snaps a log: ``snapper(odometry) -> PathMatch`` (the caller's map, start and
        options, e.g. a ``functools.partial`` of :func:`hallsnap.snap_odometry`).
    rounds : int, keyword-only
        At most this many corrections.
    tolerance : float, keyword-only
        Settled when no scale moves by more than this fraction (and the drift by
        ``tolerance`` rad/min) in a round.
    """
    first = snapper(odometry)
    applied = estimate_systematic(first)
    history = [applied]
    match = first
    for _ in range(rounds):
        match = snapper(correct(odometry, applied))
        more = estimate_systematic(match)
        history.append(applied.then(more))
        if _settled(more, tolerance):
            break
        applied = history[-1]
    accepted = _fit(match) <= _fit(first) and _plausible(applied)
    return Calibrated(
        match if accepted else first, applied, tuple(history), first, match, accepted
    )


def _fit(match: PathMatch) -> float:
    """How well a snap fits, without what its joined weak turns cost.

    A correction that reads a swerve inside a segment as smaller lowers the cost of
    joining across it, without fitting the map any better.
    """
    return match.result.score - sum(s.join_cost for s in match.result.segments)


def _plausible(c: Calibration) -> bool:
    scales = [c.motion_scale.value, c.turn_scale_left.value, c.turn_scale_right.value]
    return all(0.5 <= v <= 2.0 for v in scales if np.isfinite(v))


def _settled(more: Calibration, tolerance: float) -> bool:
    scales = [more.motion_scale.value, more.turn_scale_left.value, more.turn_scale_right.value]
    moved = [abs(v - 1) for v in scales if np.isfinite(v)]
    drift = more.drift_rad_s.value
    return max(moved, default=0.0) <= tolerance and (
        not np.isfinite(drift) or abs(drift) * 60 <= tolerance
    )
