"""The odometry's heading error along a decoded walk: a Kalman smoother with its causes.

The heading offset ``delta`` (the raw dead reckoning's heading minus the map's) is a random
walk driven by three systematic causes and noise:

    delta[j] = delta[j-1] + b * m[j] + eL * left[j] + eR * right[j] + w[j]

between the middles of consecutive pieces, where ``m`` is the signed distance driven,
``left`` and ``right`` the rotation the odometry measured each way (so ``b`` is the drift
per metre and ``1 / (1 - eL)`` the left turn scale), and ``w`` noise whose variance grows
with the distance and the rotation.  Every piece the walk puts on the map observes
``delta`` through its facing; pieces off the map observe nothing, so there the smoother
interpolates between where the device left the map and where it came back.  The
causes are part of the state (constant), so one forward and one backward pass estimate
them with their covariance, and ``delta`` for every piece.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle

__all__ = ["HeadingFit", "smooth_heading"]

FloatArray = NDArray[np.float64]

GATE = 3.0  # an observation this many spreads off its prediction counts as an outlier


@dataclass(frozen=True, slots=True, eq=False)
class HeadingFit:
    """The heading offset along a walk, and its causes.

    Attributes
    ----------
    offset_rad, offset_var : ndarray, shape (k,)
        Smoothed heading offset of every piece and its variance.
    drift_rad_per_m : float
    left_excess, right_excess : float
        ``eL`` and ``eR``: the share of a measured rotation that is error (turn scale
        ``1 / (1 - e)``).
    covariance : ndarray, shape (3, 3)
        Of ``(drift, eL, eR)``.
    residual_rad : ndarray, shape (k,)
        Observed minus smoothed offset (NaN off the map).
    step_sq : ndarray, shape (k,)
        The expected square of each step's noise ``w`` given everything (for the
        variances' M step).
    """

    offset_rad: FloatArray
    offset_var: FloatArray
    drift_rad_per_m: float
    left_excess: float
    right_excess: float
    covariance: FloatArray
    residual_rad: FloatArray
    step_sq: FloatArray


def smooth_heading(
    facing_raw: FloatArray,
    map_facing: FloatArray,
    obs_var: FloatArray,
    run_m: FloatArray,
    left_rad: FloatArray,
    right_rad: FloatArray,
    *,
    walk_var_per_m: float,
    turn_var_per_rad2: float,
    start_offset: float | None,
    start_var: float,
    prior_sd: tuple[float, float, float],
) -> HeadingFit:
    """Smooth the heading offset of ``k`` pieces (see the module docstring).

    Parameters
    ----------
    facing_raw : ndarray, shape (k,)
        Each piece's facing in the raw dead reckoning (unwrapped).
    map_facing : ndarray, shape (k,)
        The map facing the walk gave it; NaN for pieces off the map.
    obs_var : ndarray, shape (k,)
        How well each facing is known.
    run_m, left_rad, right_rad : ndarray, shape (k,)
        Between the middle of piece ``j - 1`` and that of ``j``: the signed distance
        driven, and the rotation measured to the left (>= 0) and right (<= 0); entry 0 is
        from the start.
    walk_var_per_m, turn_var_per_rad2 : float
        Noise variance per metre driven and per squared radian turned.
    start_offset, start_var : float
        The offset at the start (None: unknown) and its variance.
    prior_sd : tuple of float
        Prior spreads of the drift (rad/m) and of ``eL``, ``eR``.
    """
    k = facing_raw.size
    n = 4
    x = np.zeros(n)
    p = np.diag([1e4, prior_sd[0] ** 2, prior_sd[1] ** 2, prior_sd[2] ** 2])
    if start_offset is not None:
        x[0] = start_offset
        p[0, 0] = start_var
    xs_f = np.zeros((k, n))
    ps_f = np.zeros((k, n, n))
    xs_p = np.zeros((k, n))
    ps_p = np.zeros((k, n, n))
    trans = np.zeros((k, n, n))
    seen = np.isfinite(map_facing)
    resid = np.full(k, np.nan)
    for j in range(k):
        f = np.eye(n)
        f[0, 1], f[0, 2], f[0, 3] = run_m[j], left_rad[j], right_rad[j]
        q = walk_var_per_m * abs(run_m[j]) + turn_var_per_rad2 * (left_rad[j] - right_rad[j]) ** 2
        x = f @ x
        p = f @ p @ f.T
        p[0, 0] += q
        trans[j] = f
        xs_p[j], ps_p[j] = x, p
        if seen[j]:
            y = wrap_angle(facing_raw[j] - map_facing[j] - x[0])
            s = p[0, 0] + obs_var[j]
            z = abs(y) / np.sqrt(s)
            r = obs_var[j] * (1.0 if z <= GATE else (z / GATE) ** 2)  # down-weight outliers
            s = p[0, 0] + r
            gain = p[:, 0] / s
            x = x + gain * y
            p = p - np.outer(gain, p[0, :])
        xs_f[j], ps_f[j] = x, p
    xs, ps = xs_f.copy(), ps_f.copy()
    lag = np.zeros((k, n, n))  # cov(x[j], x[j - 1] | all)
    for j in range(k - 2, -1, -1):
        f = trans[j + 1]
        c = ps_f[j] @ f.T @ np.linalg.inv(ps_p[j + 1])
        xs[j] = xs_f[j] + c @ (xs[j + 1] - xs_p[j + 1])
        ps[j] = ps_f[j] + c @ (ps[j + 1] - ps_p[j + 1]) @ c.T
        lag[j + 1] = ps[j + 1] @ c.T
    # the noise of step j: w = x[j, 0] - (F x[j-1])[0], its expected square
    step_sq = np.zeros(k)
    for j in range(1, k):
        g = trans[j][0]
        mean_w = xs[j, 0] - g @ xs[j - 1]
        var_w = ps[j, 0, 0] + g @ ps[j - 1] @ g - 2.0 * (lag[j][0] @ g)
        step_sq[j] = mean_w**2 + max(var_w, 0.0)
    obs = seen.nonzero()[0]
    resid[obs] = wrap_angle(facing_raw[obs] - map_facing[obs] - xs[obs, 0])
    last = xs[-1] if k else x
    cov = ps[-1][1:, 1:] if k else p[1:, 1:]
    return HeadingFit(
        offset_rad=xs[:, 0].copy(),
        offset_var=ps[:, 0, 0].copy(),
        drift_rad_per_m=float(last[1]),
        left_excess=float(last[2]),
        right_excess=float(last[3]),
        covariance=np.asarray(cov, dtype=np.float64),
        residual_rad=resid,
        step_sq=step_sq,
    )
