"""Excursions on simulated walks with room visits: the same-door bonus, and without it.

The robustness study's walks never leave the map.  Here a device walks ``--hallways``
hallways of a bundled map and, on ``--visits`` of them, turns off into a room beside the
hallway (2-4 m deep, 2-5 m along it, times ``--room-scale``), drives round it and comes
back out: through the door it went in by with probability ``--same-door``, otherwise
through a second door 2.5-4.5 m further on.  It drives at 0.6 m/s (+-20 % per leg), turns
on the spot at 1.2 rad/s and logs at 10 Hz; the odometry then gets a motion scale of
``1 + 0.02 k``, turn scales ``1 -+ 0.03 k`` (left, right), a gyro bias of ``0.002 k``
rad/s, 2 % motion noise and ``0.002 k`` rad rotation noise per sample and a 0.02 rad
sway, with ``k`` = ``--noise``.

Each walk is snapped with ``snap_odometry(..., excursions=True)`` from its true start
pose, once per same-door bonus in ``--bonuses``
(:func:`hallsnap.search.excursions.snap_excursions`' ``same_door_bonus``; 1 is the
default, 0 lands every excursion where its dead reckoning ends).  The table gives the
mean share of samples (every 5th) within 2 m of the truth, and the share of walks with
at least 90 % of them.  Run from the repository root::

    python benchmarks/room_visits.py [--walks 30] [--maps office,corridors] [--noise 1]
"""

from __future__ import annotations

import argparse
import functools
import sys
from importlib import resources

import numpy as np
from numpy.typing import NDArray

import hallsnap
import hallsnap.pipeline as pipeline
from hallsnap import HallwayMap, Odometry
from hallsnap.evaluate import evaluate
from hallsnap.geometry import wrap_angle
from hallsnap.io import read_map
from hallsnap.search import excursions
from hallsnap.simulate import random_walk

FloatArray = NDArray[np.float64]
RATE_HZ, SPEED_MPS, TURN_RATE_RAD_S = 10.0, 0.6, 1.2


def route(
    hmap: HallwayMap, walk: list[int], rng: np.random.Generator, args: argparse.Namespace
) -> FloatArray:
    """The corners of the device's true path: the walk, with room visits on some hallways."""
    xy = hmap.xy_m
    corners = [xy[walk[0]]]
    chosen = set(rng.choice(len(walk) - 1, size=min(args.visits, len(walk) - 1), replace=False))
    for i in range(len(walk) - 1):
        a, b = xy[walk[i]], xy[walk[i + 1]]
        length = float(np.hypot(*(b - a)))
        if i in chosen and length > 6.0:
            corners += room_visit(a, b, length, rng, args)
        corners.append(b)
    return np.array(corners)


def room_visit(
    a: FloatArray, b: FloatArray, length: float, rng: np.random.Generator, args: argparse.Namespace
) -> list[FloatArray]:
    """Corners of a visit to a room beside hallway ``a -> b``: in at a door, round, out."""
    along = (b - a) / length
    side = np.array([-along[1], along[0]]) * rng.choice([-1.0, 1.0])
    at = rng.uniform(0.15, 0.5) * length
    door = a + along * at
    depth = rng.uniform(2.0, 4.0) * args.room_scale
    across = rng.uniform(2.0, 5.0) * args.room_scale * rng.choice([-1.0, 1.0])
    other = rng.random() > args.same_door and at + 5.0 < length
    out = door + along * (rng.uniform(2.5, 4.5) if other else 0.0)
    inner = depth + rng.uniform(0.5, 2.0)
    return [
        door,
        door + side * depth,
        door + side * depth + along * across,
        door + side * inner + along * across / 2,
        out + side * depth,
        out,
    ]


def drive(corners: FloatArray, rng: np.random.Generator) -> tuple[FloatArray, ...]:
    """Timed poses along ``corners``: turn on the spot, then drive straight, at 10 Hz."""
    dt = 1.0 / RATE_HZ
    legs = np.diff(corners, axis=0)
    legs = legs[np.hypot(legs[:, 0], legs[:, 1]) > 1e-6]
    heading = np.arctan2(legs[:, 1], legs[:, 0])
    turns = wrap_angle(np.diff(np.r_[heading[0], heading]))
    xs, ys, ths = [corners[:1, 0]], [corners[:1, 1]], [heading[:1]]
    here = corners[0].copy()
    for leg, h, turn in zip(legs, heading, turns, strict=True):
        spin = max(1, int(np.ceil(abs(turn) / (TURN_RATE_RAD_S * dt))))
        ths.append(h - turn + turn * np.arange(1, spin + 1) / spin)
        xs.append(np.full(spin, here[0]))
        ys.append(np.full(spin, here[1]))
        speed = SPEED_MPS * (1 + 0.2 * rng.uniform(-1, 1))
        steps = max(1, int(np.ceil(np.hypot(*leg) / (speed * dt))))
        f = np.arange(1, steps + 1) / steps
        xs.append(here[0] + leg[0] * f)
        ys.append(here[1] + leg[1] * f)
        ths.append(np.full(steps, h))
        here = here + leg
    x, y, th = (np.concatenate(v).astype(np.float64) for v in (xs, ys, ths))
    return np.arange(x.size, dtype=np.float64) * dt, x, y, th


def logged(t: FloatArray, true: Odometry, k: float, rng: np.random.Generator) -> Odometry:
    """What the odometry logs of the true increments."""
    dt = 1.0 / RATE_HZ
    dr = true.dr * np.where(true.dr > 0, 1 - 0.03 * k, 1 + 0.03 * k) + 0.002 * k * dt
    dr = dr + rng.normal(0.0, 0.002 * k, dr.size)
    moving = np.cumsum(true.dm > 0) * dt
    sway = 0.02 * np.sin(2 * np.pi * moving / 4.0 + rng.uniform(0, 2 * np.pi))
    dr = dr + np.diff(sway, prepend=sway[0])
    dm = true.dm * (1 + 0.02 * k) * (1 + rng.normal(0.0, 0.02, true.dm.size))
    dm[0] = dr[0] = 0.0
    return Odometry(t, dm, dr)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", type=int, default=30)
    ap.add_argument("--maps", default="office,corridors")
    ap.add_argument("--hallways", type=int, default=12)
    ap.add_argument("--visits", type=int, default=6)
    ap.add_argument("--room-scale", type=float, default=1.5)
    ap.add_argument("--same-door", type=float, default=0.75)
    ap.add_argument("--noise", type=float, default=1.0)
    ap.add_argument("--bonuses", default="0,1")
    args = ap.parse_args(argv)
    bonuses = [float(b) for b in args.bonuses.split(",")]
    search = excursions.snap_excursions
    print("| map | same-door bonus | within 2 m (mean) | walks with >= 90 % within 2 m |")
    print("|---|---:|---:|---:|")
    for name in args.maps.split(","):
        with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
            hmap = read_map(p)
        within = np.zeros((len(bonuses), args.walks))
        for w in range(args.walks):
            rng = np.random.default_rng(w)
            t, x, y, th = drive(
                route(hmap, random_walk(hmap, args.hallways, rng=rng), rng, args), rng
            )
            odo = logged(t, Odometry.from_poses(t, x, y, th), args.noise, rng)
            starts = hallsnap.start_at_pose(hmap, x[0], y[0], th[0])
            for b, bonus in enumerate(bonuses):
                knob = functools.partial(search, same_door_bonus=bonus)
                setattr(pipeline, "snap_excursions", knob)  # noqa: B010
                path = hallsnap.snap_odometry(hmap, odo, starts, excursions=True).path
                ev = evaluate(path.t, path.x, path.y, t[::5], x[::5], y[::5])
                within[b, w] = ev.within_2m
        setattr(pipeline, "snap_excursions", search)  # noqa: B010
        for b, bonus in enumerate(bonuses):
            print(
                f"| {name} | {bonus:g} | {100 * within[b].mean():.1f} % "
                f"| {100 * np.mean(within[b] >= 0.9):.0f} % |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
