"""Ground-truth walks on a map and the odometry a device would log along them.

:func:`random_walk` draws a walk (a list of intersections, consecutive ones joined by a
hallway) with an explicit random generator.  :func:`walk_odometry` turns a walk into a raw
odometry log at a chosen rate: the device turns in place at each intersection where the
walk changes direction and drives straight along each hallway, at a speed that varies from
hallway to hallway, sometimes stopping.  :class:`OdometryNoise` sets what a real sensor
adds: a motion scale error, turn scale errors that differ left and right, gyro bias,
per-sample noise and wobble.  With the default (no) noise, dead reckoning the log from the
walk's start pose retraces the walk exactly.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 10, 10)],
...                                [("A", "B"), ("B", "C")])
>>> odo = walk_odometry(hmap, ["A", "B", "C"], rng=np.random.default_rng(0))
>>> x, y, _ = odo.dead_reckon(0.0, 0.0, 0.0)
>>> round(float(x[-1]), 6), round(float(y[-1]), 6)
(10.0, 10.0)
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry

__all__ = [
    "OdometryNoise",
    "SimulatedWalk",
    "random_walk",
    "simulate_walk",
    "walk_headings",
    "walk_odometry",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """What a real odometry sensor adds to the true motion (all off by default).

    Attributes
    ----------
    motion_scale : float
        Logged forward motion per true metre.
    turn_scale_left, turn_scale_right : float
        Logged rotation per true radian, for left (counter-clockwise) and right turns.
    gyro_bias_rad_s : float
        Constant rotation rate added to every sample.
    motion_noise : float
        Standard deviation of per-sample motion noise, as a fraction of the motion.
    rotation_noise_rad : float
        Standard deviation of per-sample rotation noise.
    wobble_rad : float
        Amplitude of a slow sinusoidal sway of the heading while moving.
    wobble_period_s : float
        Period of that sway.
    """

    motion_scale: float = 1.0
    turn_scale_left: float = 1.0
    turn_scale_right: float = 1.0
    gyro_bias_rad_s: float = 0.0
    motion_noise: float = 0.0
    rotation_noise_rad: float = 0.0
    wobble_rad: float = 0.0
    wobble_period_s: float = 4.0


@dataclass(frozen=True, slots=True, eq=False)
class SimulatedWalk:
    """A simulated log and what really happened.

    Attributes
    ----------
    odometry : Odometry
        What the sensor logged (with noise).
    truth : Odometry
        The true motion, sample for sample; :meth:`true_poses` integrates it.
    x0_m, y0_m, heading0_rad : float
        The start pose.
    """

    odometry: Odometry
    truth: Odometry
    x0_m: float
    y0_m: float
    heading0_rad: float

    def true_poses(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The true ``x, y, theta`` after every sample."""
        return self.truth.dead_reckon(self.x0_m, self.y0_m, self.heading0_rad)


def random_walk(
    hmap: HallwayMap,
    n_hallways: int,
    *,
    rng: np.random.Generator,
    start: str | int | None = None,
    allow_u_turns: bool = False,
) -> list[int]:
    """A random walk of ``n_hallways`` hallways, as intersection indices.

    U-turns happen only at dead ends unless ``allow_u_turns``.

    Examples
    --------
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 1, 0)], [("A", "B")])
    >>> random_walk(hmap, 3, rng=np.random.default_rng(1), start="A")
    [0, 1, 0, 1]
    """
    neighbours: list[list[int]] = [[] for _ in range(len(hmap))]
    for a, b in hmap.hallways.tolist():
        neighbours[a].append(b)
        neighbours[b].append(a)
    node = hmap.index_of(start) if start is not None else int(rng.integers(len(hmap)))
    walk = [node]
    for _ in range(n_hallways):
        options = neighbours[walk[-1]]
        if not allow_u_turns and len(walk) > 1 and len(options) > 1:
            options = [n for n in options if n != walk[-2]]
        walk.append(int(options[rng.integers(len(options))]))
    return walk


def walk_headings(hmap: HallwayMap, walk: Sequence[int]) -> FloatArray:
    """Direction (rad) of each hallway of a walk, shape (len(walk) - 1,)."""
    xy = hmap.xy_m[np.asarray(walk)]
    d = np.diff(xy, axis=0)
    return np.asarray(np.arctan2(d[:, 1], d[:, 0]), dtype=np.float64)


def simulate_walk(
    hmap: HallwayMap,
    walk: Sequence[str | int],
    *,
    rng: np.random.Generator,
    noise: OdometryNoise | None = None,
    rate_hz: float = 20.0,
    speed_mps: float = 1.0,
    speed_variation: float = 0.0,
    turn_rate_rad_s: float = 1.5,
    stop_probability: float = 0.0,
    stop_s: float = 5.0,
    start_heading_rad: float | None = None,
    motion_errors: NDArray[np.float64] | None = None,
    turn_errors_rad: NDArray[np.float64] | None = None,
) -> SimulatedWalk:
    """A device following ``walk``: the odometry it logs, and the truth.

    Parameters
    ----------
    hmap : HallwayMap
    walk : sequence of ids or indices
        Intersections in order; consecutive ones must share a hallway.
    rng : numpy.random.Generator, keyword-only
        Source of every random choice.
    noise : OdometryNoise, optional
        Sensor errors; none by default.
    rate_hz, speed_mps, turn_rate_rad_s : float, keyword-only
        Sample rate, mean forward speed and rotation speed when turning in place.
    speed_variation : float, keyword-only
        Each hallway's speed is drawn from ``speed_mps * (1 +- speed_variation)``.
    stop_probability, stop_s : float, keyword-only
        Chance of stopping for ``stop_s`` seconds halfway along each hallway.
    start_heading_rad : float, optional
        Heading before the first hallway (default: along it, so no first turn).
    motion_errors, turn_errors_rad : ndarray, shape (hallways,), optional
        The paper's per-segment errors on top of the sensor's (section 5.1): hallway
        ``k`` is logged ``1 + motion_errors[k]`` times its length, and the turn into it
        (where there is one) ``turn_errors_rad[k]`` off.

    Returns
    -------
    SimulatedWalk
        Its logs start with one sample of no motion at t = 0.
    """
    nodes = _walk_indices(hmap, walk)
    headings = walk_headings(hmap, nodes)
    lengths = np.hypot(*np.diff(hmap.xy_m[nodes], axis=0).T)
    previous = headings[0] if start_heading_rad is None else start_heading_rad
    turns = wrap_angle(headings - np.concatenate([[previous], headings[:-1]]))
    eta = np.zeros(lengths.size) if motion_errors is None else np.asarray(motion_errors)
    eps = np.zeros(lengths.size) if turn_errors_rad is None else np.asarray(turn_errors_rad)
    dt = 1.0 / rate_hz
    pieces: list[tuple[FloatArray, FloatArray, float, float]] = [
        (np.zeros(1), np.zeros(1), 1.0, 0.0)
    ]
    for k, (turn, length) in enumerate(zip(turns.tolist(), lengths.tolist(), strict=True)):
        if abs(turn) > 1e-9:
            steps = max(1, int(np.ceil(abs(turn) / (turn_rate_rad_s * dt))))
            pieces.append((np.zeros(steps), np.full(steps, turn / steps), 1.0, eps[k] / steps))
        speed = speed_mps * (1 + speed_variation * rng.uniform(-1, 1))
        legs = _straight(
            length, speed * dt, rng.random() < stop_probability, round(stop_s * rate_hz)
        )
        pieces.extend((m, r, 1.0 + eta[k], 0.0) for m, r in legs)
    dm = np.concatenate([p[0] for p in pieces])
    dr = np.concatenate([p[1] for p in pieces])
    t = np.arange(dm.size, dtype=np.float64) * dt
    truth = Odometry(t, dm, dr)
    start = hmap.xy_m[nodes[0]]
    # what the paper's per-segment errors make of it, before the sensor adds its own
    dm_seen = np.concatenate([p[0] * p[2] for p in pieces])
    dr_seen = np.concatenate([p[1] + np.where(p[1] != 0, p[3], 0.0) for p in pieces])
    logged = _add_noise(t, dm_seen, dr_seen, noise or OdometryNoise(), rng)
    return SimulatedWalk(logged, truth, float(start[0]), float(start[1]), float(previous))


def walk_odometry(
    hmap: HallwayMap,
    walk: Sequence[str | int],
    *,
    rng: np.random.Generator,
    noise: OdometryNoise | None = None,
    rate_hz: float = 20.0,
    speed_mps: float = 1.0,
    speed_variation: float = 0.0,
    turn_rate_rad_s: float = 1.5,
    stop_probability: float = 0.0,
    stop_s: float = 5.0,
    start_heading_rad: float | None = None,
) -> Odometry:
    """The odometry log of a device following ``walk``: :func:`simulate_walk`'s log."""
    return simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        rate_hz=rate_hz,
        speed_mps=speed_mps,
        speed_variation=speed_variation,
        turn_rate_rad_s=turn_rate_rad_s,
        stop_probability=stop_probability,
        stop_s=stop_s,
        start_heading_rad=start_heading_rad,
    ).odometry


def _walk_indices(hmap: HallwayMap, walk: Sequence[str | int]) -> list[int]:
    nodes = [
        w if isinstance(w, int) and not isinstance(w, bool) else hmap.index_of(w) for w in walk
    ]
    if len(nodes) < 2:
        raise SnapError(f"walk: expected at least 2 intersections, got {len(nodes)}")
    edges = {frozenset(e) for e in hmap.hallways.tolist()}
    for a, b in itertools.pairwise(nodes):
        if frozenset((a, b)) not in edges:
            raise SnapError(f"walk: no hallway joins {hmap.ids[a]!r} and {hmap.ids[b]!r}")
    return nodes


def _straight(
    length_m: float, step_m: float, stop: bool, stop_samples: int
) -> list[tuple[FloatArray, FloatArray]]:
    steps = max(1, round(length_m / step_m))
    motion = np.full(steps, length_m / steps)
    if not stop:
        return [(motion, np.zeros(steps))]
    half = steps // 2
    return [
        (motion[:half], np.zeros(half)),
        (np.zeros(stop_samples), np.zeros(stop_samples)),
        (motion[half:], np.zeros(steps - half)),
    ]


def _add_noise(
    t: FloatArray, dm: FloatArray, dr: FloatArray, noise: OdometryNoise, rng: np.random.Generator
) -> Odometry:
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    scale = np.where(dr > 0, noise.turn_scale_left, noise.turn_scale_right)
    dr_out = dr * scale + noise.gyro_bias_rad_s * dt
    dm_out = dm * noise.motion_scale
    if noise.motion_noise:
        dm_out = dm_out * (1 + rng.normal(0, noise.motion_noise, dm.size))
    if noise.rotation_noise_rad:
        dr_out = dr_out + rng.normal(0, noise.rotation_noise_rad, dr.size)
    if noise.wobble_rad:
        phase = rng.uniform(0, 2 * np.pi)
        moving = np.cumsum(dm > 0) * dt  # sway only advances while moving
        sway = noise.wobble_rad * np.sin(2 * np.pi * moving / noise.wobble_period_s + phase)
        dr_out = dr_out + np.diff(sway, prepend=sway[0])
    dr_out[0], dm_out[0] = 0.0, 0.0
    return Odometry(t, dm_out, dr_out)
