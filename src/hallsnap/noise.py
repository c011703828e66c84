"""Coarse odometry noise from the corrections each snap needed, and doubtful snaps (section 4.5).

Every segment is forced onto a hallway run, so what it took to make it fit, the motion
error ``(dM - hM) / hM`` and the rotation error ``dR - hR``, is a coarse measurement of the
odometry's noise (the paper's real run: motion within 20 %, rotation within 0.5 rad).  They
are summarised robustly (median, MAD, 90th percentile and maximum of the absolute value),
and a segment whose correction is an outlier of the run's normal behaviour is flagged as a
doubtful snap: its modified z-score ``0.6745 (x - median) / MAD`` (Iglewicz and Hoaglin)
exceeds 3.5.  So that a nearly noise-free run does not flag every tiny wobble, the MAD is
never taken below a floor (2 % of motion, 0.03 rad of rotation).

Examples
--------
>>> import numpy as np
>>> motion = np.array([0.02, -0.01, 0.03, 0.0, 0.6])
>>> rotation = np.array([0.05, -0.02, 0.01, 0.03, 0.02])
>>> est = estimate_noise(motion, rotation)
>>> round(est.motion.median, 3), [d.segment for d in est.doubtful]
(0.02, [4])
>>> est.doubtful[0].reason
'motion error +60.0 % (modified z-score 19.6; run median +2.0 %)'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.search.result import SnapResult

__all__ = ["Doubt", "NoiseEstimate", "Spread", "estimate_noise", "noise_of"]

Z_THRESHOLD = 3.5
MOTION_MAD_FLOOR = 0.02
ROTATION_MAD_FLOOR_RAD = 0.03


@dataclass(frozen=True, slots=True)
class Spread:
    """A robust summary of one kind of correction.

    Attributes
    ----------
    median : float
        Median of the signed corrections: a bias (a scale error shows here).
    mad : float
        Median absolute deviation from that median: the typical spread.
    p90_abs, max_abs : float
        90th percentile and maximum of the absolute corrections.
    """

    median: float
    mad: float
    p90_abs: float
    max_abs: float

    @classmethod
    def of(cls, values: NDArray[np.float64]) -> Spread:
        """The summary of ``values`` (NaN ignored); all NaN if there are none."""
        v = values[np.isfinite(values)]
        if v.size == 0:
            return cls(np.nan, np.nan, np.nan, np.nan)
        median = float(np.median(v))
        return cls(
            median,
            float(np.median(np.abs(v - median))),
            float(np.percentile(np.abs(v), 90)),
            float(np.max(np.abs(v))),
        )


@dataclass(frozen=True, slots=True)
class Doubt:
    """A segment whose snap is probably wrong, and why."""

    segment: int
    reason: str


@dataclass(frozen=True, slots=True)
class NoiseEstimate:
    """Coarse motion and rotation noise of a run, and its doubtful snaps.

    Attributes
    ----------
    motion : Spread
        Of the motion errors, as fractions.
    rotation : Spread
        Of the rotation errors, radians.
    doubtful : tuple of Doubt
        Segments flagged, in order.
    """

    motion: Spread
    rotation: Spread
    doubtful: tuple[Doubt, ...]

    def as_dict(self) -> dict[str, object]:
        """The ``"noise"`` section of ``summary.json``."""
        return {
            "motion_error": _spread_dict(self.motion),
            "rotation_error_rad": _spread_dict(self.rotation),
            "doubtful_segments": [d.segment for d in self.doubtful],
        }


def _spread_dict(s: Spread) -> dict[str, float | None]:
    return {
        k: (None if not np.isfinite(v) else v)
        for k, v in (
            ("median", s.median),
            ("mad", s.mad),
            ("p90_abs", s.p90_abs),
            ("max_abs", s.max_abs),
        )
    }


def estimate_noise(
    motion_error: ArrayLike,
    rotation_error_rad: ArrayLike,
    *,
    z_threshold: float = Z_THRESHOLD,
    motion_mad_floor: float = MOTION_MAD_FLOOR,
    rotation_mad_floor_rad: float = ROTATION_MAD_FLOOR_RAD,
) -> NoiseEstimate:
    """Summarise per-segment corrections and flag the outliers among them.

    Parameters
    ----------
    motion_error, rotation_error_rad : array_like, shape (k,)
        One per segment; NaN where a segment has none (it is then never flagged for it).
    z_threshold : float, keyword-only
        Modified z-score above which a correction is an outlier.
    motion_mad_floor, rotation_mad_floor_rad : float, keyword-only
        Smallest MAD used for the z-scores.
    """
    motion = np.asarray(motion_error, dtype=np.float64)
    rotation = np.asarray(rotation_error_rad, dtype=np.float64)
    spreads = Spread.of(motion), Spread.of(rotation)
    z_motion = _z(motion, spreads[0], motion_mad_floor)
    z_rotation = _z(rotation, spreads[1], rotation_mad_floor_rad)
    doubts = []
    for k in np.flatnonzero((z_motion > z_threshold) | (z_rotation > z_threshold)).tolist():
        reasons = []
        if z_motion[k] > z_threshold:
            reasons.append(
                f"motion error {100 * motion[k]:+.1f} % (modified z-score "
                f"{z_motion[k]:.1f}; run median {100 * spreads[0].median:+.1f} %)"
            )
        if z_rotation[k] > z_threshold:
            reasons.append(
                f"rotation error {np.degrees(rotation[k]):+.1f} deg (modified "
                f"z-score {z_rotation[k]:.1f}; run median "
                f"{np.degrees(spreads[1].median):+.1f} deg)"
            )
        doubts.append(Doubt(k, "; ".join(reasons)))
    return NoiseEstimate(spreads[0], spreads[1], tuple(doubts))


def _z(values: NDArray[np.float64], spread: Spread, floor: float) -> NDArray[np.float64]:
    if not np.isfinite(spread.median):
        return np.zeros(values.size)
    scale = max(spread.mad, floor)
    z = 0.6745 * np.abs(values - spread.median) / scale
    return np.where(np.isfinite(z), z, 0.0)


def noise_of(result: SnapResult, *, z_threshold: float = Z_THRESHOLD) -> NoiseEstimate:
    """:func:`estimate_noise` of a snap's segments."""
    motion = np.array([s.motion_error for s in result.segments])
    rotation = np.array([s.rotation_error_rad for s in result.segments])
    return estimate_noise(motion, rotation, z_threshold=z_threshold)
