"""Benchmark locating 1,000,000 readings against a 2,000,000-sample snapped path.

Target: ``hallsnap.locate_readings`` under 2 s.  The path is the snap of
``bench_snap.py``'s day-long log (generated and cached by it: run that first, or this
script runs its generation); the readings are 1,000,000 seeded random times over the
path's span, 1 % of them outside it.  Also times the whole ``hallsnap locate`` command
(reading both CSV files, writing readings.csv and readings.geojson), for information.

Run from the repository root::

    python benchmarks/bench_locate.py [--readings N] [--repeat R]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from bench_snap import WORK, generate  # the day-long log, cached

from hallsnap import snap_odometry, start_at_node
from hallsnap.cli import main as cli_main
from hallsnap.io import read_map, read_odometry_csv
from hallsnap.io.results import read_path
from hallsnap.locate import locate_readings


def best_and_median(run, repeat: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--readings", type=int, default=1_000_000)
    parser.add_argument("--samples", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    csv_path, meta = generate(args.samples, 20131)
    map_path = Path(__file__).resolve().parents[1] / "src/hallsnap/data/office.json"
    hmap = read_map(map_path)
    odo = read_odometry_csv(csv_path)
    run = snap_odometry(
        hmap, odo, start_at_node(hmap, meta["start"], np.radians(meta["heading_deg"]))
    )
    rng = np.random.default_rng(7)
    span = odo.t[-1] - odo.t[0]
    times = rng.uniform(odo.t[0] - 0.005 * span, odo.t[-1] + 0.005 * span, args.readings)
    best, median = best_and_median(lambda: locate_readings(hmap, run.path, times), args.repeat)
    print(
        f"locate_readings: {args.readings} readings, {len(run.path)} samples: "
        f"best {best:.3f} s, median {median:.3f} s (target under 2 s: "
        f"{'MET' if best < 2 else 'MISSED'})"
    )

    out = WORK / "locate"
    snap_dir = WORK / "locate_snap"
    cli_main(
        [
            "snap",
            str(map_path),
            str(csv_path),
            "--start",
            meta["start"],
            "--heading",
            str(meta["heading_deg"]),
            "--no-plot",
            "--out",
            str(snap_dir),
        ]
    )
    readings = WORK / f"readings_{args.readings}.csv"
    if not readings.exists():
        value = 20 + rng.normal(0, 1, args.readings)
        readings.write_text(
            "t,value,sensor\n"
            + "".join(f"{a:.3f},{b:.2f},s1\n" for a, b in zip(np.sort(times), value, strict=True))
        )
    t0 = time.perf_counter()
    read_path(snap_dir / "path.csv")
    read_s = time.perf_counter() - t0
    best_cli, _ = best_and_median(
        lambda: cli_main(
            [
                "locate",
                str(snap_dir / "path.csv"),
                str(readings),
                "--map",
                str(map_path),
                "--out",
                str(out),
            ]
        ),
        1,
    )
    print(
        f"hallsnap locate (files in and out, in-process): {best_cli:.2f} s, "
        f"of which reading path.csv {read_s:.2f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
