"""How far a path is from ground truth: errors at the ground-truth times.

Ground truth of real logs is a set of keyframe poses (SLAM-corrected, on the odometry's
clock), not a pose per odometry sample.  The path is interpolated linearly in time at
each ground-truth time that lies inside the path's time span, and the error is the
distance between the two positions (m).  A path sample without a position (NaN: a break
in a partial result) is not interpolated across: a ground-truth time next to one has no
position.  Ground-truth times outside the path's span or without a position count
against the *coverage* and are never "within" any distance, so a path that gives up
cannot score well by leaving out the hard parts.

Examples
--------
>>> import numpy as np
>>> t = np.array([0.0, 10.0, 20.0])
>>> ev = evaluate(t, np.array([0.0, 10.0, 20.0]), np.zeros(3),
...               np.array([5.0, 15.0, 25.0]), np.array([5.0, 18.0, 25.0]), np.zeros(3))
>>> ev.error_m.tolist(), round(ev.coverage, 3), round(ev.within_2m, 3)
([0.0, 3.0, nan], 0.667, 0.333)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.errors import OdometryError
from hallsnap.geometry import wrap_angle

__all__ = ["Evaluation", "evaluate", "interpolate_poses", "interpolate_positions"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Evaluation:
    """Position errors of a path at the ground-truth times.

    Attributes
    ----------
    t : ndarray, shape (n,)
        The ground-truth times (s), all of them, in the given order.
    x, y : ndarray, shape (n,)
        The path's position (m) at each of those times, interpolated; NaN where it has
        none.
    error_m : ndarray, shape (n,)
        Distance (m) from the path to the ground truth at each time; NaN where the path
        has no position (outside its time span, or next to a sample without one).
    max_error_m : float
        The threshold of :attr:`within_max`.
    median_m, p90_m : float
        Median and 90th percentile of the errors where the path has a position (NaN if
        it has none).
    within_2m, within_5m, within_max : float
        Fraction of *all* ground-truth samples within 2 m, 5 m and ``max_error_m``.
    coverage : float
        Fraction of ground-truth samples where the path has a position.
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    error_m: FloatArray
    max_error_m: float
    median_m: float
    p90_m: float
    within_2m: float
    within_5m: float
    within_max: float
    coverage: float

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "error_m"):
            view = np.asarray(getattr(self, name), dtype=np.float64).view()
            view.setflags(write=False)
            object.__setattr__(self, name, view)

    def __len__(self) -> int:
        return int(self.t.size)

    def as_dict(self) -> dict[str, float | int | None]:
        """The summary numbers, for JSON: samples, covered, and the statistics.

        The median and 90th percentile are ``None`` (JSON ``null``) when nothing is
        covered: JSON has no NaN.
        """
        return {
            "samples": int(self.t.size),
            "covered": int(np.isfinite(self.error_m).sum()),
            "coverage": self.coverage,
            "median_m": None if np.isnan(self.median_m) else self.median_m,
            "p90_m": None if np.isnan(self.p90_m) else self.p90_m,
            "within_2m": self.within_2m,
            "within_5m": self.within_5m,
            "max_error_m": self.max_error_m,
            "within_max": self.within_max,
        }


def evaluate(
    t: ArrayLike,
    x: ArrayLike,
    y: ArrayLike,
    gt_t: ArrayLike,
    gt_x: ArrayLike,
    gt_y: ArrayLike,
    *,
    max_error_m: float = 2.0,
) -> Evaluation:
    """Compare a path with ground truth at the ground-truth times.

    Parameters
    ----------
    t, x, y : array_like, shape (n,)
        The path: times (s, never decreasing) and positions (m; NaN where it has none).
    gt_t, gt_x, gt_y : array_like, shape (k,)
        Ground truth in the same frame and on the same clock.
    max_error_m : float, keyword-only
        The distance of :attr:`Evaluation.within_max`.

    Returns
    -------
    Evaluation

    Raises
    ------
    OdometryError
        Arrays of unequal lengths or not 1-D, fewer than 2 path samples, no ground
        truth, path times not finite or going backwards, non-finite ground truth, or a
        ``max_error_m`` that is not positive.
    """
    pt, px, py = _vectors("path", t, x, y)
    gt, gx, gy = _vectors("ground truth", gt_t, gt_x, gt_y)
    _check(pt, gt, gx, gy, max_error_m)
    ex, ey = interpolate_positions(pt, px, py, gt)
    error = np.hypot(ex - gx, ey - gy)
    covered = error[np.isfinite(error)]
    n = error.size
    median, p90 = (
        (float(np.median(covered)), float(np.percentile(covered, 90)))
        if covered.size
        else (np.nan, np.nan)
    )
    return Evaluation(
        t=gt,
        x=ex,
        y=ey,
        error_m=error,
        max_error_m=float(max_error_m),
        median_m=median,
        p90_m=p90,
        within_2m=float(np.count_nonzero(covered <= 2.0)) / n,
        within_5m=float(np.count_nonzero(covered <= 5.0)) / n,
        within_max=float(np.count_nonzero(covered <= max_error_m)) / n,
        coverage=covered.size / n,
    )


def interpolate_positions(
    t: FloatArray, x: FloatArray, y: FloatArray, at: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Positions of a path at times ``at``, linear in time; NaN where it has none.

    ``t`` must not decrease.  A time outside ``[t[0], t[-1]]``, or between two samples
    of which one has no position, gets NaN; a time equal to a sample's gets that
    sample's position.  Between samples of equal time, the later one is used.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> interpolate_positions(t, np.array([0.0, 1.0, np.nan]), np.zeros(3),
    ...                       np.array([0.5, 1.0, 1.5, 3.0]))[0].tolist()
    [0.5, 1.0, nan, nan]
    """
    lo = np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 2)
    hi = lo + 1
    dt = t[hi] - t[lo]
    frac = np.clip(np.divide(at - t[lo], dt, out=np.ones_like(at), where=dt > 0), 0.0, 1.0)
    ok = np.isfinite(x) & np.isfinite(y)
    valid = (at >= t[0]) & (at <= t[-1])
    valid &= (ok[lo] & ok[hi]) | (ok[lo] & (frac == 0)) | (ok[hi] & (frac == 1))
    out = []
    for v in (x, y):
        a, b = np.where(ok[lo], v[lo], 0.0), np.where(ok[hi], v[hi], 0.0)
        out.append(np.where(valid, a + frac * (b - a), np.nan))
    return out[0], out[1]


def interpolate_poses(
    t: FloatArray, x: FloatArray, y: FloatArray, theta: FloatArray, at: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses of a path at times ``at``: positions as :func:`interpolate_positions`.

    The heading is interpolated along the shorter way round and wrapped to (-pi, pi];
    NaN where the position is.

    Examples
    --------
    >>> t = np.array([0.0, 1.0])
    >>> _, _, heading = interpolate_poses(t, np.zeros(2), np.zeros(2),
    ...                                   np.array([3.0, -3.0]), np.array([0.5]))
    >>> heading.round(4).tolist()  # through pi, not through 0
    [3.1416]
    """
    ex, ey = interpolate_positions(t, x, y, at)
    ok = np.isfinite(theta)
    turned = np.full(t.size, np.nan)
    turned[ok] = np.unwrap(theta[ok])
    heading = np.interp(at, t[ok], turned[ok]) if ok.any() else np.full(at.size, np.nan)
    heading = np.where(np.isfinite(ex), wrap_angle(heading), np.nan)
    return ex, ey, np.asarray(heading, dtype=np.float64)


def _vectors(what: str, *arrays: ArrayLike) -> tuple[FloatArray, ...]:
    vs = tuple(np.asarray(a, dtype=np.float64) for a in arrays)
    if any(v.ndim != 1 for v in vs) or len({v.size for v in vs}) != 1:
        shapes = ", ".join(str(v.shape) for v in vs)
        raise OdometryError(f"{what}: expected t, x, y of one 1-D shape, got {shapes}")
    return vs


def _check(
    pt: FloatArray, gt: FloatArray, gx: FloatArray, gy: FloatArray, max_error_m: float
) -> None:
    if pt.size < 2:
        raise OdometryError(f"path: expected at least 2 samples, got {pt.size}")
    if gt.size == 0:
        raise OdometryError("ground truth: expected at least 1 sample, got none")
    if not np.isfinite(pt).all():
        i = int(np.argmax(~np.isfinite(pt)))
        raise OdometryError(f"path sample {i}: expected a finite time, got {pt[i]}")
    back = np.flatnonzero(np.diff(pt) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise OdometryError(
            f"path sample {i}: time goes backwards: t = {pt[i]:.6g} after {pt[i - 1]:.6g}"
        )
    bad = ~(np.isfinite(gt) & np.isfinite(gx) & np.isfinite(gy))
    if bad.any():
        i = int(np.argmax(bad))
        raise OdometryError(
            f"ground truth sample {i}: expected finite t, x, y, got {gt[i]}, {gx[i]}, {gy[i]}"
        )
    if not max_error_m > 0:
        raise OdometryError(f"max_error_m: expected a positive distance, got {max_error_m}")
