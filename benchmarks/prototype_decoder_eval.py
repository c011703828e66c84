"""The prototype one-model decoder (benchmarks/prototype_decoder) on the real and simulated logs.

Run from the repository root::

    python benchmarks/prototype_decoder_eval.py            # writes its table into README.md
    python benchmarks/prototype_decoder_eval.py --walks 4  # quicker, prints only

Real logs (aces, intel, fr079; benchmarks/real_data.py), from the first ground-truth pose:
five rounds of hard EM; within 2 m of every keyframe after round 1 and round 5, the share
of pieces off the map, the time of the five rounds.  Then the search guided by the ground
truth (a cost per m^2 off it) with the last round's errors: the within-2 m of that walk and
how much worse the model scores it than the walk it chose (positive: the model, not the
search, prefers the wrong walk).  Simulated walks (hallsnap.simulate, 20 Hz, the study's
raw sensor) on office and grid8 at two noise levels: mean share of samples within 2 m,
share of walks with every sample within 2 m, share of walks that left the map.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from prototype_decoder.em import decode  # noqa: E402
from prototype_decoder.lattice import Lattice  # noqa: E402
from prototype_decoder.model import Model  # noqa: E402
from prototype_decoder.place import place  # noqa: E402
from prototype_decoder.viterbi import Start, viterbi  # noqa: E402
from readme_table import replace_section  # noqa: E402
from real_data import load_log  # noqa: E402

import hallsnap  # noqa: E402
from hallsnap.evaluate import evaluate  # noqa: E402
from hallsnap.io import read_map  # noqa: E402
from hallsnap.simulate import random_walk, simulate_walk  # noqa: E402
from hallsnap.study import RAW_SENSOR  # noqa: E402

ROOT = HERE.parent
SECTION = "prototype-decoder"


def within(log, fit) -> float:  # type: ignore[no-untyped-def]
    lat = Lattice.build(log.hmap)
    x, y, _ = place(lat, fit.odometry, fit.pieces, fit.walk, fit.errors.motion_scale)
    ev = evaluate(log.odometry.t, x, y, log.gt[:, 0], log.gt[:, 1], log.gt[:, 2])
    return float(ev.within_2m)


def real_rows() -> list[str]:
    rows = []
    for name in ("aces", "intel", "fr079"):
        log = load_log(name)
        lat = Lattice.build(log.hmap)
        x0, y0, th0 = log.gt[0, 1:4]
        start = Start(xy_m=(x0, y0), heading_rad=th0)
        tic = time.perf_counter()
        fits = decode(lat, log.odometry, Model(), start)
        took = time.perf_counter() - tic
        last = fits[-1]
        t = log.odometry.t
        tend = t[np.minimum(last.pieces.i_end - 1, t.size - 1)]
        guide = np.column_stack([np.interp(tend, log.gt[:, 0], log.gt[:, i]) for i in (1, 2)])
        model = Model().with_errors(last.errors)
        free = viterbi(lat, last.pieces, model, start, parameter_cov=last.covariance)
        led = viterbi(lat, last.pieces, model, start, guide, parameter_cov=last.covariance)
        off_guide = np.minimum(np.hypot(*(led.xy_to_m - guide).T), 3.0)
        gap = led.score - 0.5 * float(np.sum(off_guide**2)) - free.score
        guided = type(last)(led, last.pieces, last.odometry, last.errors, last.covariance)
        rows.append(
            f"| {name} | {100 * within(log, fits[0]):.1f} % | {100 * within(log, last):.1f} % "
            f"| {100 * (~last.walk.on_map).mean():.0f} % | {took:.1f} s "
            f"| {100 * within(log, guided):.1f} % | {gap:+.0f} |"
        )
        print(rows[-1], file=sys.stderr)
    return rows


def sim_rows(walks: int) -> list[str]:
    rows = []
    for map_name in ("office", "grid8"):
        hmap = read_map(ROOT / "src" / "hallsnap" / "data" / f"{map_name}.json")
        lat = Lattice.build(hmap)
        for alpha, beta in ((0.1, 0.3), (0.25, 0.8)):
            rng = np.random.default_rng(1)
            share, whole, left = [], [], []
            for _ in range(walks):
                walk = random_walk(hmap, 20, rng=rng)
                k = len(walk) - 1
                sim = simulate_walk(
                    hmap,
                    walk,
                    rng=rng,
                    noise=RAW_SENSOR,
                    rate_hz=20.0,
                    speed_mps=1.1,
                    speed_variation=0.2,
                    stop_probability=0.1,
                    motion_errors=rng.uniform(-alpha, alpha, k),
                    turn_errors_rad=rng.uniform(-beta, beta, k),
                )
                tx, ty, _ = sim.true_poses()
                start = Start(xy_m=(sim.x0_m, sim.y0_m), heading_rad=sim.heading0_rad)
                fit = decode(lat, sim.odometry, Model(), start, rounds=4)[-1]
                x, y, _ = place(lat, fit.odometry, fit.pieces, fit.walk, fit.errors.motion_scale)
                e = np.hypot(x - tx, y - ty) <= 2.0
                share.append(e.mean())
                whole.append(e.all())
                left.append((~fit.walk.on_map).any())
            rows.append(
                f"| {map_name} | +-{100 * alpha:g} % / +-{beta:g} rad | "
                f"{100 * np.mean(share):.1f} % | {100 * np.mean(whole):.0f} % "
                f"| {100 * np.mean(left):.0f} % |"
            )
            print(rows[-1], file=sys.stderr)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", type=int, default=10, help="simulated walks per cell")
    ap.add_argument("--no-write", action="store_true", help="print, do not write README.md")
    args = ap.parse_args(argv)
    real = real_rows()
    sims = sim_rows(args.walks)
    table = "\n".join(
        [
            f"Measured {time.strftime('%Y-%m-%d')} (hallsnap {hallsnap.__version__}).",
            "",
            "| log | within 2 m, round 1 | round 5 | pieces off the map | 5 rounds "
            "| within 2 m, guided by the truth | guided walk's cost - chosen walk's (nats) |",
            "|---|---:|---:|---:|---:|---:|---:|",
            *real,
            "",
            f"| map | noise (eta / eps per hallway) | samples within 2 m | walks all within 2 m "
            f"| walks that left the map |  ({args.walks} walks of 20 hallways each)",
            "|---|---|---:|---:|---:|",
            *sims,
        ]
    )
    print(table)
    if args.no_write or args.walks < 10:
        return 0
    replace_section(ROOT / "benchmarks" / "README.md", SECTION, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
