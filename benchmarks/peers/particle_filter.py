"""A map-constrained particle filter: the peer hallsnap is benchmarked against.

Not library API.  Particles live on the corridors of a :class:`hallsnap.HallwayMap`; each
carries a pose ``(x, y, heading)`` and its own odometry calibration: a scale on the forward
motion ``dm``, a scale on the rotation ``dr`` and a heading drift rate (rad/s), drawn from
priors around "no error" and varied by small random walks.

The filter, per *update* (every ``update_m`` of travel or ``update_rad`` of rotation, or
``max_chunk`` samples, whichever comes first; a standing robot is not re-weighted):

1. **Propagate** every particle through the odometry samples since the last update with its
   own calibration (midpoint rule, as :meth:`hallsnap.Odometry.dead_reckon`), vectorised
   over particles *and* samples: an outer product of the particles' scales with the
   cumulative increments of the chunk.
2. **Diffuse**: Gaussian noise on heading and position growing with the square root of the
   travel and rotation of the chunk, and random walks on the three calibration parameters.
3. **Weight**: a particle farther than ``half_width_m`` from every hallway segment dies
   (weight 0); the others are multiplied by ``exp(-d^2 / 2 sigma^2)`` of their distance
   ``d`` to the nearest hallway (``soft_sigma_m``; ``None`` for the hard cut only).
4. **Recover** if every particle died (the robot is most likely in a room, off the map):
   the update is skipped and the predicted cloud keeps its previous weights.  With
   :attr:`Recovery.CLAMP` (the default) every particle is also moved back onto the edge of
   its nearest corridor (heading and calibration kept), so the cloud waits at the door of
   the room; with :attr:`Recovery.KEEP` the cloud dead-reckons on until it is back on a
   corridor.  Counted in :attr:`FilterResult.n_recoveries`.
5. **Resample** (systematic) when the effective sample size falls below
   ``resample_fraction`` of the particles.

The estimate for every odometry sample is the weighted mean position of the cloud (with
the weights held before the update that ends the sample's chunk).

Deterministic for a given :class:`numpy.random.Generator`.

Examples
--------
>>> import numpy as np
>>> import hallsnap
>>> hmap = hallsnap.HallwayMap.from_records([("A", 0, 0), ("B", 20, 0)], [("A", "B")])
>>> t = np.arange(101.0)
>>> odo = hallsnap.Odometry(t, np.r_[0.0, np.full(100, 0.15)], np.r_[0.0, np.full(100, 1e-3)])
>>> res = run_particle_filter(hmap, odo, (0.0, 0.0, 0.0), rng=np.random.default_rng(0),
...                           config=FilterConfig(n_particles=200))
>>> abs(float(res.y[-1])) < 0.5, 14.0 < float(res.x[-1]) < 16.0
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

import hallsnap

__all__ = [
    "FilterConfig",
    "FilterResult",
    "Recovery",
    "distance_to_hallways",
    "hallway_segments",
    "nearest_on_hallways",
    "run_particle_filter",
    "systematic_resample",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class Recovery(Enum):
    """What the filter does when every particle is off the corridors."""

    KEEP = "keep"
    """Skip the update: the predicted cloud keeps its weights and dead-reckons on."""
    CLAMP = "clamp"
    """Skip the update and move every particle back onto the edge of its nearest corridor
    (heading and calibration kept), so the cloud waits at the door of the room."""


@dataclass(frozen=True, slots=True)
class FilterConfig:
    """Knobs of :func:`run_particle_filter` (metres, radians, seconds).

    Attributes
    ----------
    n_particles : int
    start_sd_m, start_sd_rad : float
        Spread of the initial cloud around the start pose.
    scale_sd, turn_scale_sd, drift_sd_rad_s : float
        Priors of the per-particle calibration: ``dm`` scale ~ N(1, scale_sd), ``dr`` scale
        ~ N(1, turn_scale_sd), heading drift ~ N(0, drift_sd_rad_s) rad/s.
    scale_walk, turn_scale_walk, drift_walk_rad_s : float
        Random-walk standard deviations of those parameters per sqrt(metre) of travel.
    heading_noise_per_sqrt_m, heading_noise_per_sqrt_rad : float
        Heading diffusion per update: sd = a * sqrt(travel) + b * sqrt(|rotation|).
    xy_noise_per_sqrt_m : float
        Position diffusion per update, per sqrt(metre) of travel, isotropic.
    half_width_m : float
        Particles farther than this from every hallway die.
    soft_sigma_m : float or None
        Sigma of the Gaussian weight on the distance to the nearest hallway.
    update_m, update_rad : float
        Travel or rotation between weight updates.
    max_chunk : int
        At most this many odometry samples between updates (bounds memory).
    resample_fraction : float
        Resample when the effective sample size drops below this fraction of particles.
    recovery : Recovery
        What to do when every particle died.
    """

    n_particles: int = 2000
    start_sd_m: float = 0.2
    start_sd_rad: float = 0.03
    scale_sd: float = 0.05
    turn_scale_sd: float = 0.1
    drift_sd_rad_s: float = 0.01
    scale_walk: float = 0.002
    turn_scale_walk: float = 0.003
    drift_walk_rad_s: float = 0.0001
    heading_noise_per_sqrt_m: float = 0.01
    heading_noise_per_sqrt_rad: float = 0.03
    xy_noise_per_sqrt_m: float = 0.03
    half_width_m: float = 1.25
    soft_sigma_m: float | None = 2.0
    update_m: float = 0.25
    update_rad: float = 0.15
    max_chunk: int = 256
    resample_fraction: float = 0.5
    recovery: Recovery = Recovery.CLAMP


@dataclass(frozen=True, slots=True, eq=False)
class FilterResult:
    """The filter's estimate, one row per odometry sample.

    Attributes
    ----------
    t, x, y : ndarray, shape (n,)
        Times (s) and the weighted-mean position (m) of the cloud.
    n_updates : int
        Weight updates done.
    n_recoveries : int
        Updates skipped because every particle was off the corridors.
    n_resamples : int
        Systematic resamplings.
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    n_updates: int
    n_recoveries: int
    n_resamples: int


def hallway_segments(hmap: hallsnap.HallwayMap) -> tuple[FloatArray, FloatArray]:
    """Start points ``a`` (h, 2) and direction vectors ``d = b - a`` (h, 2) of the hallways."""
    a = hmap.xy_m[hmap.hallways[:, 0]]
    return a, hmap.xy_m[hmap.hallways[:, 1]] - a


def nearest_on_hallways(
    x: FloatArray, y: FloatArray, a: FloatArray, d: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Distance (m) from each point to the nearest segment ``a + s d``, and that nearest point.

    Vectorised as a (points x hallways) array.  Returns ``(distance, qx, qy)``, each of
    shape (p,).
    """
    px = x[:, None] - a[None, :, 0]
    py = y[:, None] - a[None, :, 1]
    s = np.clip((px * d[:, 0] + py * d[:, 1]) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    ex, ey = px - s * d[:, 0], py - s * d[:, 1]
    d2 = ex * ex + ey * ey
    best = np.argmin(d2, axis=1)
    rows = np.arange(x.size)
    return np.sqrt(d2[rows, best]), x - ex[rows, best], y - ey[rows, best]


def distance_to_hallways(x: FloatArray, y: FloatArray, a: FloatArray, d: FloatArray) -> FloatArray:
    """Distance (m) from each point ``(x[i], y[i])`` to the nearest segment ``a + s d``.

    Examples
    --------
    >>> a, d = np.array([[0.0, 0.0]]), np.array([[10.0, 0.0]])
    >>> distance_to_hallways(np.array([5.0, -3.0]), np.array([2.0, 4.0]), a, d).tolist()
    [2.0, 5.0]
    """
    return nearest_on_hallways(x, y, a, d)[0]


def systematic_resample(weights: FloatArray, rng: np.random.Generator) -> IntArray:
    """Indices of a systematic resampling of normalised ``weights``.

    Examples
    --------
    >>> systematic_resample(np.array([0.0, 1.0, 0.0]), np.random.default_rng(0)).tolist()
    [1, 1, 1]
    """
    n = weights.size
    positions = (rng.random() + np.arange(n)) / n
    cum = np.cumsum(weights)
    cum[-1] = 1.0
    return np.searchsorted(cum, positions, side="right").astype(np.int64)


def chunk_ends(odometry: hallsnap.Odometry, config: FilterConfig) -> IntArray:
    """Exclusive end index of every chunk of samples between two weight updates."""
    progress = (
        np.cumsum(np.abs(odometry.dm)) / config.update_m
        + np.cumsum(np.abs(odometry.dr)) / config.update_rad
    )
    ends = np.flatnonzero(np.diff(np.floor(progress)) > 0) + 2  # after the sample that crossed
    ends = np.unique(np.r_[ends[ends < len(odometry)], len(odometry)])
    # split chunks longer than max_chunk
    starts = np.r_[0, ends[:-1]]
    step = config.max_chunk
    pieces = [np.arange(s + step, e, step) for s, e in zip(starts, ends, strict=True)]
    return np.unique(np.concatenate([ends, *pieces])).astype(np.int64)


class _Cloud:
    """The particles: pose, calibration and weight arrays, each of shape (p,)."""

    def __init__(
        self, start: tuple[float, float, float], config: FilterConfig, rng: np.random.Generator
    ) -> None:
        p = config.n_particles
        self.x = start[0] + rng.normal(0.0, config.start_sd_m, p)
        self.y = start[1] + rng.normal(0.0, config.start_sd_m, p)
        self.th = start[2] + rng.normal(0.0, config.start_sd_rad, p)
        self.scale = rng.normal(1.0, config.scale_sd, p)
        self.turn = rng.normal(1.0, config.turn_scale_sd, p)
        self.drift = rng.normal(0.0, config.drift_sd_rad_s, p)
        self.w = np.full(p, 1.0 / p)

    def propagate(
        self, dm: FloatArray, dr: FloatArray, dt: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Move every particle through a chunk; positions after each sample, (p, k)."""
        rot = self.turn[:, None] * np.cumsum(dr) + self.drift[:, None] * np.cumsum(dt)
        step_rot = np.diff(rot, axis=1, prepend=0.0)
        mid = self.th[:, None] + rot - step_rot / 2
        step = self.scale[:, None] * dm
        xs = self.x[:, None] + np.cumsum(step * np.cos(mid), axis=1)
        ys = self.y[:, None] + np.cumsum(step * np.sin(mid), axis=1)
        self.x, self.y, self.th = xs[:, -1], ys[:, -1], self.th + rot[:, -1]
        return xs, ys

    def diffuse(
        self, travel_m: float, turn_rad: float, config: FilterConfig, rng: np.random.Generator
    ) -> None:
        """Process noise and calibration random walks for a chunk of the given size."""
        p, root = self.x.size, np.sqrt(travel_m)
        sd_th = config.heading_noise_per_sqrt_m * root
        sd_th += config.heading_noise_per_sqrt_rad * np.sqrt(turn_rad)
        self.th = self.th + rng.normal(0.0, sd_th, p)
        self.x = self.x + rng.normal(0.0, config.xy_noise_per_sqrt_m * root, p)
        self.y = self.y + rng.normal(0.0, config.xy_noise_per_sqrt_m * root, p)
        self.scale = self.scale + rng.normal(0.0, config.scale_walk * root, p)
        self.turn = self.turn + rng.normal(0.0, config.turn_scale_walk * root, p)
        self.drift = self.drift + rng.normal(0.0, config.drift_walk_rad_s * root, p)

    def take(self, index: IntArray) -> None:
        """Keep the particles at ``index`` (with repeats), with equal weights."""
        for name in ("x", "y", "th", "scale", "turn", "drift"):
            setattr(self, name, getattr(self, name)[index])
        self.w = np.full(index.size, 1.0 / index.size)


def run_particle_filter(
    hmap: hallsnap.HallwayMap,
    odometry: hallsnap.Odometry,
    start: tuple[float, float, float],
    *,
    rng: np.random.Generator,
    config: FilterConfig | None = None,
) -> FilterResult:
    """Track ``odometry`` on the corridors of ``hmap`` from ``start = (x, y, heading)``.

    Returns the weighted-mean position of the cloud after every odometry sample (the first
    sample's increments are applied too; :meth:`Odometry.from_poses` makes them zero).
    """
    cfg = FilterConfig() if config is None else config
    a, d = hallway_segments(hmap)
    cloud = _Cloud(start, cfg, rng)
    n = len(odometry)
    ex, ey = np.empty(n), np.empty(n)
    ex[0], ey[0] = start[0], start[1]
    dt_all = np.diff(odometry.t, prepend=odometry.t[0])
    recoveries = resamples = 0
    begin = 0
    ends = chunk_ends(odometry, cfg)
    for end in ends:
        sl = slice(begin, int(end))
        dm, dr = odometry.dm[sl], odometry.dr[sl]
        xs, ys = cloud.propagate(dm, dr, dt_all[sl])
        ex[sl], ey[sl] = cloud.w @ xs, cloud.w @ ys
        cloud.diffuse(float(np.abs(dm).sum()), float(np.abs(dr).sum()), cfg, rng)
        if _reweight(cloud, a, d, cfg):
            if 1.0 / float(np.dot(cloud.w, cloud.w)) < cfg.resample_fraction * cloud.w.size:
                cloud.take(systematic_resample(cloud.w, rng))
                resamples += 1
        else:
            recoveries += 1
        begin = int(end)
    return FilterResult(odometry.t.copy(), ex, ey, int(ends.size), recoveries, resamples)


def _reweight(cloud: _Cloud, a: FloatArray, d: FloatArray, config: FilterConfig) -> bool:
    """Apply the corridor likelihood; ``False`` if every particle died (then recover)."""
    dist, qx, qy = nearest_on_hallways(cloud.x, cloud.y, a, d)
    like = (dist <= config.half_width_m).astype(np.float64)
    if config.soft_sigma_m is not None:
        like *= np.exp(-0.5 * (dist / config.soft_sigma_m) ** 2)
    w = cloud.w * like
    total = float(w.sum())
    if total > 0.0:
        cloud.w = w / total
        return True
    if config.recovery is Recovery.CLAMP:
        # pull each particle back to the edge of the corridor, on the side it left it
        pull = np.maximum(dist - config.half_width_m, 0.0) / np.maximum(dist, 1e-12)
        cloud.x = cloud.x + pull * (qx - cloud.x)
        cloud.y = cloud.y + pull * (qy - cloud.y)
    return False
