"""Costs of snapping a trajectory segment onto a candidate straight run (paper, section 4.4).

A metric compares a segment ``{dM, dR}`` with a candidate run of length ``hM`` that needs
a rotation ``hR`` from the device's current heading.  It is a plain function
``metric(dM, dR, hM, hR) -> cost`` over broadcasting numpy arrays (smaller is better), so
that every search shares it and new ones can be handed in.

- :func:`relative_similarity`: the paper's Algorithm 2,
  ``sqrt(((dM - hM) / hM)**2 + (dR - hR)**2)``: motion as a fraction, rotation in radians,
  measured separately and then combined.
- :func:`sampled_distance`: what a GPS curve-to-curve matcher would use (Fig. 3): the sum
  of the distances from points sampled every metre along the candidate to the trajectory
  update.  It favours short candidates, which is why the paper argues against it.

Examples
--------
The paper's Fig. 3: from (0, 0) heading up, a segment of 10 m with 0.3 rad of rotation
error.  The relative metric picks the 10 m hallway, the distance metric the 5 m one.

>>> import numpy as np
>>> hm = np.array([5.0, 10.0])
>>> relative_similarity(10.0, 0.3, hm, 0.0).round(3).tolist()
[1.044, 0.3]
>>> sampled_distance(10.0, 0.3, hm, 0.0).round(2).tolist()
[4.43, 16.25]
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle

__all__ = [
    "METRICS",
    "Metric",
    "MetricName",
    "gaussian_cost",
    "relative_similarity",
    "resolve_metric",
    "sampled_distance",
]

Metric = Callable[[ArrayLike, ArrayLike, ArrayLike, ArrayLike], NDArray[np.float64]]


def relative_similarity(
    dm_m: ArrayLike, dr_rad: ArrayLike, hm_m: ArrayLike, hr_rad: ArrayLike
) -> NDArray[np.float64]:
    """The paper's relative similarity (Algorithm 2); 0 is a perfect match."""
    dm, dr, hm, hr = (np.asarray(v, dtype=np.float64) for v in (dm_m, dr_rad, hm_m, hr_rad))
    return np.asarray(np.hypot((dm - hm) / hm, wrap_angle(dr - hr)), dtype=np.float64)


def sampled_distance(
    dm_m: ArrayLike,
    dr_rad: ArrayLike,
    hm_m: ArrayLike,
    hr_rad: ArrayLike,
    *,
    spacing_m: float = 1.0,
) -> NDArray[np.float64]:
    """Sum of distances (m) from points every ``spacing_m`` along the candidate to the segment.

    Both start at the current intersection; the candidate runs along +x in its own frame
    and the trajectory update leaves at the angle ``dR - hR`` with length ``dM``.
    """
    dm, dr, hm, hr = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (dm_m, dr_rad, hm_m, hr_rad))
    )
    count = int(np.ceil(np.max(hm) / spacing_m)) if hm.size else 0
    steps = spacing_m * np.arange(1, count + 1)
    s = np.minimum(steps, hm[..., None])  # the last sample sits on the candidate's end
    used = steps < hm[..., None] + spacing_m
    angle = wrap_angle(dr - hr)[..., None]
    ex, ey = np.cos(angle) * dm[..., None], np.sin(angle) * dm[..., None]
    length_sq = np.maximum(ex**2 + ey**2, 1e-12)
    u = np.clip(s * ex / length_sq, 0.0, 1.0)
    dist = np.hypot(s - u * ex, u * ey)
    return np.asarray(np.where(used, dist, 0.0).sum(axis=-1), dtype=np.float64)


MOTION_SIGMA = 0.15
ROTATION_SIGMA_RAD = 0.35
U_TURN_COST = 2.0  # -log of the prior odds of a U-turn against another turn
U_TURN_MIN_RAD = np.radians(170.0)  # a run this far round from the one arrived on turns back
MIN_LENGTH_M = 0.1  # segments shorter than this are taken as this long in the normaliser


def gaussian_cost(
    dm_m: ArrayLike, dr_rad: ArrayLike, hm_m: ArrayLike, hr_rad: ArrayLike
) -> NDArray[np.float64]:
    """Half the squared motion and rotation errors in their spreads, plus a U-turn cost.

    The spreads are 15 % of ``hM`` and 0.35 rad; ``U_TURN_COST`` is 2.  The negative
    log-likelihood of Gaussian corrections, so that a path's total is its negative
    log-likelihood and the global optimum is the most likely walk.  Since the motion's
    spread grows with the run's length, that includes ``log(hM / dM)`` for a run longer
    than the segment (its normaliser, less the same for every candidate of the segment;
    both at least ``MIN_LENGTH_M``): without it a longer run fits a segment more cheaply
    than it should.  For a shorter run the term is left out, so that no cost is below 0,
    a perfect match costs 0, and an open end (which compares a longer run as stopping
    where the device did) does not lose to a run that stops a little short.  At the
    paper's noise, 300 walks of the robustness study (seed 1), that term takes the global
    search at raw level from 77.3 % to 81.0 % on an 8 x 8 grid, 85.7 % to 86.0 % on the
    office map and 78.3 % to 79.3 % on the corridors map (segment level: 92.7 % on the
    grid either way, office and corridors 98.3 % to 98.7 %).
    Unlike the paper's similarity, which grows linearly, one large correction costs more
    than several small ones: a wrong turn that fits its own segment a little better but
    forces large corrections later loses.

    The U-turn cost is a prior: people and robots turn back into the hallway they came by
    (a run at least 170 degrees round from it) less often than they turn off it, about
    ``exp(-2)`` as often.  A 90-degree turn read 45 degrees too far is then taken for the
    turn, not for a U-turn, the most common wrong snap.  On the study's walks at the
    paper's noise (``benchmarks/search_accuracy.py``) it raises the global search from
    85.7 % to 90.7 % on an 8 x 8 grid and from 97.7 % to 98.7 % on the office map (99.0 %
    with the normaliser); the most
    probable walk under the study's exact noise model scores 91.3 %
    (``benchmarks/bayes_ceiling.py``).

    Examples
    --------
    >>> round(float(gaussian_cost(10.0, np.pi / 2 + 0.35, 10.0, np.pi / 2)), 3)
    0.5
    >>> round(float(gaussian_cost(10.0, np.pi - 0.35, 10.0, np.pi)), 3)
    2.5
    >>> round(float(gaussian_cost(10.0, 0.0, 12.0, 0.0)), 2)  # 1.11 spreads, a longer run
    0.8
    """
    dm, dr, hm, hr = (np.asarray(v, dtype=np.float64) for v in (dm_m, dr_rad, hm_m, hr_rad))
    motion = (dm - hm) / (hm * MOTION_SIGMA)
    rotation = wrap_angle(dr - hr) / ROTATION_SIGMA_RAD
    u_turn = np.abs(wrap_angle(hr)) >= U_TURN_MIN_RAD
    wider = np.log(np.maximum(hm, MIN_LENGTH_M) / np.maximum(np.abs(dm), MIN_LENGTH_M))
    cost = 0.5 * (motion**2 + rotation**2) + np.maximum(wider, 0.0) + U_TURN_COST * u_turn
    return np.asarray(cost, dtype=np.float64)


class MetricName(str, Enum):
    """The built-in metrics, by the names the CLI uses."""

    RELATIVE = "relative"
    DISTANCE = "distance"
    GAUSSIAN = "gaussian"


METRICS: dict[str, Metric] = {
    MetricName.RELATIVE.value: relative_similarity,
    MetricName.DISTANCE.value: sampled_distance,
    MetricName.GAUSSIAN.value: gaussian_cost,
}


def resolve_metric(metric: str | Metric) -> tuple[str, Metric]:
    """Return ``(name, function)`` for a metric name or a metric function."""
    if callable(metric):
        return getattr(metric, "__name__", "custom"), metric
    name = str(metric.value if isinstance(metric, Enum) else metric)
    if name not in METRICS:
        raise SnapError(f"metric: expected one of {', '.join(METRICS)}, got {name!r}")
    return name, METRICS[name]
