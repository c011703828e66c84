"""Hard EM: decode, estimate the odometry's errors from the walk, correct, decode again.

The M step fits the heading offset along the walk with its causes (drift per metre, left
and right turn-scale excess) by the Kalman smoother of :mod:`prototype_decoder.heading`,
the noise variances from its expected squared steps, the facing spread from its
residuals, and the motion scale and spreads from how far the walk moved on the map per
metre of odometry.  Each systematic estimate comes with its covariance, which the next
decode carries as the prior of its per-hypothesis heading state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.odometry import Odometry
from prototype_decoder.estimate import corrected, piece_facings, robust_ridge
from prototype_decoder.heading import smooth_heading
from prototype_decoder.lattice import Lattice
from prototype_decoder.model import Model, OdometryErrors
from prototype_decoder.pieces import Pieces, cut_pieces
from prototype_decoder.viterbi import Decoded, Start, viterbi

__all__ = ["Fit", "decode", "m_step"]

FloatArray = NDArray[np.float64]

SPREADS = 1  # 0: the M step keeps the spreads at the model's values
COV = 1  # 0: each decode starts its heading states from the priors, not the last estimate's
PRIOR_SD = (np.radians(3.0), 0.1, 0.1)  # drift (rad/m), left and right excess
SCALE_PRIOR_SD = 0.1
HEADING_PRIOR_RAD = np.radians(5.0)  # the facing spread is shrunk towards this ...
HEADING_PRIOR_WEIGHT = 20.0  # ... as if by this many pieces


@dataclass(frozen=True, slots=True)
class Fit:
    """One round's result: the walk, its pieces, the errors and their covariance."""

    walk: Decoded
    pieces: Pieces
    odometry: Odometry  # the log corrected by ``errors``
    errors: OdometryErrors
    covariance: FloatArray | None


def decode(
    lat: Lattice,
    raw: Odometry,
    model: Model,
    start: Start,
    *,
    rounds: int = 5,
    max_piece_m: float = 4.0,
    guide: FloatArray | None = None,
) -> list[Fit]:
    """``rounds`` of decode and M step from ``model.errors``; every round's fit."""
    errors, cov = model.errors, None
    fits = []
    for _ in range(rounds):
        odo = corrected(raw, errors)
        pieces = cut_pieces(odo, max_length_m=max_piece_m)
        walk = viterbi(lat, pieces, model.with_errors(errors), start, guide, parameter_cov=cov)
        fits.append(Fit(walk, pieces, odo, errors, cov))
        errors, cov = m_step(lat, raw, pieces, walk, errors, start.heading_rad)
        if not COV:
            cov = None
    return fits


def m_step(
    lat: Lattice,
    raw: Odometry,
    pieces: Pieces,
    walk: Decoded,
    errors: OdometryErrors,
    start_heading_rad: float | None,
) -> tuple[OdometryErrors, FloatArray]:
    """New errors of the raw log from the walk, and the covariance of (drift, eL, eR)."""
    psi = piece_facings(raw, pieces)
    phi = np.where(walk.on_map, lat.facing_rad[np.maximum(walk.state_from, 0)], np.nan)
    hs = errors.heading_sigma_rad
    obs_var = hs**2 + pieces.spread_rad**2
    run, left, right = _between(raw, pieces)
    fit = smooth_heading(
        psi,
        phi,
        obs_var,
        run,
        left,
        right,
        walk_var_per_m=errors.heading_walk_rad2_per_m,
        turn_var_per_rad2=errors.turn_sigma**2,
        start_offset=None if start_heading_rad is None else -start_heading_rad,
        start_var=np.radians(5.0) ** 2,
        prior_sd=PRIOR_SD,
    )
    qw, ts = _walk_variances(fit.step_sq, run, left - right, errors)
    ok = np.isfinite(fit.residual_rad)
    z = fit.residual_rad[ok] ** 2 - pieces.spread_rad[ok] ** 2
    h2 = (
        z.size * max(float(np.median(z)) if z.size else 0.0, 0.0)
        + HEADING_PRIOR_WEIGHT * HEADING_PRIOR_RAD**2
    ) / (z.size + HEADING_PRIOR_WEIGHT)
    scale, q, qrel = _motion(lat, pieces, walk, errors)
    new = dataclasses.replace(
        errors,
        motion_scale=scale,
        turn_scale_left=1.0 / (1.0 - fit.left_excess),
        turn_scale_right=1.0 / (1.0 - fit.right_excess),
        drift_rad_per_m=fit.drift_rad_per_m,
    )
    if SPREADS:
        new = dataclasses.replace(
            new,
            heading_sigma_rad=float(np.clip(np.sqrt(h2), np.radians(2.0), np.radians(10.0))),
            heading_walk_rad2_per_m=qw,
            turn_sigma=ts,
            motion_var_m=q,
            motion_rel_var=qrel,
        )
    return new, fit.covariance


def _between(raw: Odometry, pieces: Pieces) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed travel and raw left and right rotation between consecutive piece middles."""
    driven = np.r_[0.0, np.cumsum(np.abs(raw.dm))]
    a, b = pieces.i_start, pieces.i_end
    mid = np.clip(np.searchsorted(driven, 0.5 * (driven[a] + driven[b])), 0, raw.dm.size)
    prev = np.r_[0, mid[:-1]]
    moved = np.r_[0.0, np.cumsum(raw.dm)]
    lt = np.r_[0.0, np.cumsum(np.maximum(raw.dr, 0.0))]
    rt = np.r_[0.0, np.cumsum(np.minimum(raw.dr, 0.0))]
    return moved[mid] - moved[prev], lt[mid] - lt[prev], rt[mid] - rt[prev]


def _walk_variances(
    step_sq: FloatArray, run: FloatArray, rot: FloatArray, errors: OdometryErrors
) -> tuple[float, float]:
    """The heading noise per metre and per squared radian, from the expected steps."""
    x = np.column_stack([np.abs(run), rot**2])[1:]
    pred = x @ np.array([errors.heading_walk_rad2_per_m, errors.turn_sigma**2])
    w = 1.0 / np.maximum(pred, 1e-6) ** 2
    try:
        qw, qt = np.linalg.solve(x.T @ (w[:, None] * x), x.T @ (w * step_sq[1:]))
    except np.linalg.LinAlgError:
        return errors.heading_walk_rad2_per_m, errors.turn_sigma
    return float(np.clip(qw, 1e-5, 0.01)), float(np.sqrt(np.clip(qt, 0.01**2, 0.5**2)))


def _motion(
    lat: Lattice, pieces: Pieces, walk: Decoded, errors: OdometryErrors
) -> tuple[float, float, float]:
    """Motion scale and the two motion variances (per metre, relative)."""
    j = np.flatnonzero(walk.on_map & (pieces.travel_m >= 0.5))
    if j.size < 4:
        return errors.motion_scale, errors.motion_var_m, errors.motion_rel_var
    d = np.hypot(*(walk.xy_to_m[j] - walk.xy_from_m[j]).T)
    ell = np.abs(pieces.length_m[j])
    var = errors.motion_var_m * ell + errors.motion_rel_var * ell**2 + lat.cell_m**2 / 12
    coef, _ = robust_ridge(ell[:, None], d, var, np.array([1.0]), np.array([SCALE_PRIOR_SD]))
    scale = float(coef[0])
    r2 = np.maximum((d - scale * ell) ** 2 - lat.cell_m**2 / 12, 0.0)
    x = np.column_stack([ell, ell**2])
    w = 1.0 / np.maximum(var, 1e-4) ** 2
    try:
        qa, qb = np.linalg.solve(x.T @ (w[:, None] * x), x.T @ (w * r2))
    except np.linalg.LinAlgError:
        qa, qb = errors.motion_var_m, errors.motion_rel_var
    return scale, float(np.clip(qa, 0.002, 0.5)), float(np.clip(qb, 1e-4, 0.05))
