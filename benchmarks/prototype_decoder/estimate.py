"""Helpers of the M step: the odometry corrected, piece facings, a robust regression."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.odometry import Odometry
from prototype_decoder.model import OdometryErrors
from prototype_decoder.pieces import Pieces

__all__ = ["corrected", "piece_facings", "robust_ridge"]

FloatArray = NDArray[np.float64]

SCALE_PRIOR_SD = 0.1  # scales: within about 10 % of 1 unless the log says otherwise
DRIFT_PRIOR_SD_RAD_PER_M = np.radians(3.0)  # drift: a few degrees per metre at most
MIN_PIECE_M = 0.5  # shorter pieces say too little about their facing
HUBER = 2.5  # residuals beyond this many spreads count less (robust fit)
HEADING_SIGMA_RANGE = (np.radians(2.0), np.radians(20.0))  # estimates kept within
TURN_SIGMA_RANGE = (0.01, 0.5)
MOTION_VAR_RANGE = (0.005, 0.5)


def corrected(odometry: Odometry, errors: OdometryErrors) -> Odometry:
    """``odometry`` with the turn scales and drift of ``errors`` taken out (not the scale)."""
    dr = odometry.dr
    scale = np.where(dr > 0, errors.turn_scale_left, errors.turn_scale_right)
    return Odometry(odometry.t, odometry.dm, dr / scale - errors.drift_rad_per_m * odometry.dm)


def piece_facings(odometry: Odometry, pieces: Pieces) -> FloatArray:
    """The travel-weighted mean heading of each piece in ``odometry`` (unwrapped)."""
    theta = np.cumsum(odometry.dr) - odometry.dr / 2
    w = np.abs(odometry.dm)
    total = np.r_[0.0, np.cumsum(w)]
    a, b = pieces.i_start, pieces.i_end
    ref = theta[np.minimum((a + b) // 2, theta.size - 1)]
    rel = wrap_angle(theta - np.repeat(ref, b - a))
    sums = np.r_[0.0, np.cumsum(w * rel)]
    travel = total[b] - total[a]
    mean = np.where(travel > 1e-12, (sums[b] - sums[a]) / np.maximum(travel, 1e-12), 0.0)
    return np.asarray(ref + mean, dtype=np.float64)


def robust_ridge(
    x: FloatArray, y: FloatArray, var: FloatArray, prior: FloatArray, prior_sd: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Weighted least squares with a Gaussian prior and Huber reweighting.

    Returns the coefficients and their covariance.
    """
    w = 1.0 / var
    p = np.diag(1.0 / prior_sd**2)
    coef = prior.copy()
    for _ in range(10):
        a = x.T @ (w[:, None] * x) + p
        coef = np.linalg.solve(a, x.T @ (w * y) + p @ prior)
        z = (y - x @ coef) / np.sqrt(var)
        w = np.where(np.abs(z) <= HUBER, 1.0, HUBER / np.maximum(np.abs(z), 1e-12)) / var
    cov = np.linalg.inv(x.T @ (w[:, None] * x) + p)
    return coef, cov


def _robust_sd(r: FloatArray) -> float:
    return float(1.4826 * np.median(np.abs(r - np.median(r))))
