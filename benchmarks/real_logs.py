"""hallsnap against a map-constrained particle filter and dead reckoning on real logs.

Run from the repository root::

    python benchmarks/real_logs.py                       # aces, intel, fr079
    python benchmarks/real_logs.py --logs aces,intel --particles 1000 --seeds 0

Logs (Radish, Kümmerle et al. 2009; see each ``SOURCE.md``) and their hand-marked corridor
maps ``examples/<log>/map.json``: aces from ``tests/data/aces/``, intel and fr079 from
``--data`` (default ``../shared/data/real`` next to the repository), each
``odometry.csv`` (raw ``t,x,y,theta`` poses) and ``groundtruth.csv`` (SLAM-corrected
keyframes, same frame as the map, same clock).

As in ``examples/*/README.md``: the odometry is trimmed to start at the last sample at or
before the first ground-truth time, turned into increments with
:meth:`hallsnap.Odometry.from_poses`, and every method starts from the first ground-truth
pose:

- **hallsnap**: ``snap_odometry(hmap, odo, start_at_pose(...), open_end=True)``, every other
  argument at the library's current default (so the table follows hallsnap's development);
  the time is that call's, the median of ``--repeat`` calls (default 3) after one untimed
  warm-up call (the first call in a process also loads numba's cached search loops when
  numba is installed; its time is printed under the table).  Three rows: the defaults;
  with turnaround points every ``TURNAROUND_SPACING_M``; with ``excursions=True``
  (chord segments, excursions off the map into rooms, turnaround points every metre); and
  with ``excursions="auto"`` (both, the one with excursions kept if it leaves the map for
  2 % of its travel or more: what ``hallsnap snap`` does by default).
- **particle filter**: :mod:`peers.particle_filter` with its default configuration and
  ``--particles``; run once per seed in ``--seeds`` (default 0, 1, 2), the row is the mean
  over seeds of every statistic and of the run time (the range of "within 2 m" over the
  seeds is printed under the table).
- **dead reckoning**: :meth:`hallsnap.Odometry.dead_reckon` from the start pose.

Scores at the ground-truth keyframes (:func:`hallsnap.evaluate.evaluate`): median and p90 position
error, the fraction within 2 m, and the fraction within 2 m among keyframes *on corridors*
(ground truth within 1.5 m of a hallway segment; the robots also visit rooms that are not
on the maps).  A markdown table goes to stdout, progress to stderr.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

import hallsnap
from hallsnap.evaluate import evaluate
from hallsnap.pipeline import TURNAROUND_SPACING_M

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers.particle_filter import (  # the peers live next to this script
    FilterConfig,
    run_particle_filter,
)
from real_data import DATA, LOGS, FloatArray, Log, load_log  # next to this script


@dataclass(frozen=True, slots=True)
class Score:
    median_m: float
    p90_m: float
    within_2m: float
    within_2m_corridor: float
    time_s: float


def score(log: Log, t: FloatArray, x: FloatArray, y: FloatArray, time_s: float) -> Score:
    ev = evaluate(t, x, y, log.gt[:, 0], log.gt[:, 1], log.gt[:, 2])
    close = np.nan_to_num(ev.error_m, nan=np.inf) <= 2.0
    corridor = float(close[log.on_corridor].mean()) if log.on_corridor.any() else np.nan
    return Score(ev.median_m, ev.p90_m, ev.within_2m, corridor, time_s)


def run_hallsnap(
    log: Log,
    repeat: int,
    turnaround_spacing_m: float | None = None,
    excursions: bool | Literal["auto"] = False,
) -> tuple[Score, float]:
    """Score of the snapped path; time: median of ``repeat`` calls after a warm-up call.

    Also returns the warm-up call's time (it includes loading the compiled search loops
    when numba is installed).
    """
    x0, y0, th0 = log.gt[0, 1:4]
    starts = hallsnap.start_at_pose(log.hmap, x0, y0, th0)
    times = []
    for _ in range(repeat + 1):
        tic = time.perf_counter()
        match = hallsnap.snap_odometry(
            log.hmap,
            log.odometry,
            starts,
            open_end=True,
            turnaround_spacing_m=turnaround_spacing_m,
            excursions=excursions,
        )
        times.append(time.perf_counter() - tic)
    p = match.path
    return score(log, p.t, p.x, p.y, float(np.median(times[1:]))), times[0]


def run_filter(log: Log, config: FilterConfig, seed: int) -> Score:
    x0, y0, th0 = log.gt[0, 1:4]
    rng = np.random.default_rng(seed)
    tic = time.perf_counter()
    res = run_particle_filter(log.hmap, log.odometry, (x0, y0, th0), rng=rng, config=config)
    toc = time.perf_counter() - tic
    print(
        f"  {log.name} PF seed {seed}: {res.n_updates} updates, {res.n_recoveries} "
        f"recoveries, {res.n_resamples} resamples, {toc:.2f} s",
        file=sys.stderr,
    )
    return score(log, res.t, res.x, res.y, toc)


def run_dead_reckoning(log: Log) -> Score:
    x0, y0, th0 = log.gt[0, 1:4]
    tic = time.perf_counter()
    x, y, _ = log.odometry.dead_reckon(x0, y0, th0)
    toc = time.perf_counter() - tic
    return score(log, log.odometry.t, x, y, toc)


def mean_score(scores: list[Score]) -> Score:
    fields = ("median_m", "p90_m", "within_2m", "within_2m_corridor", "time_s")
    return Score(*(float(np.mean([getattr(s, f) for s in scores])) for f in fields))


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", default=",".join(LOGS), help="comma-separated, of " + ",".join(LOGS))
    ap.add_argument("--particles", type=int, default=FilterConfig().n_particles)
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated PF seeds")
    ap.add_argument("--repeat", type=int, default=3, help="timed hallsnap calls (median)")
    ap.add_argument("--data", type=Path, default=DATA)
    args = ap.parse_args(argv)
    args.logs = [s for s in args.logs.split(",") if s]
    unknown = sorted(set(args.logs) - set(LOGS))
    if unknown:
        ap.error(f"--logs: unknown {', '.join(unknown)}; expected some of {', '.join(LOGS)}")
    args.seeds = [int(s) for s in args.seeds.split(",") if s]
    if not args.seeds or args.particles < 1 or args.repeat < 1:
        ap.error("expected at least one seed, one particle and one repeat")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    config = FilterConfig(n_particles=args.particles)
    header = (
        "| log | method | median (m) | p90 (m) | within 2 m | within 2 m on corridors "
        "| time (s) | time / hallsnap |"
    )
    lines = [header, "|---|---|---:|---:|---:|---:|---:|---:|"]
    notes = []
    seeds_label = (
        f"seed {args.seeds[0]}" if len(args.seeds) == 1 else f"mean of {len(args.seeds)} seeds"
    )
    for name in args.logs:
        log = load_log(name, args.data)
        print(
            f"{name}: {len(log.odometry)} odometry samples ({log.odometry.duration_s:.0f} s), "
            f"{len(log.gt)} keyframes, {100 * log.on_corridor.mean():.0f} % on corridors",
            file=sys.stderr,
        )
        snap, first_s = run_hallsnap(log, args.repeat)
        turning, _ = run_hallsnap(log, args.repeat, TURNAROUND_SPACING_M)
        rooms, _ = run_hallsnap(log, args.repeat, excursions=True)
        auto, _ = run_hallsnap(log, args.repeat, excursions="auto")
        pf_runs = [run_filter(log, config, seed) for seed in args.seeds]
        pf = mean_score(pf_runs)
        rows = [
            ("hallsnap (defaults, open_end)", snap),
            (f"hallsnap, turnaround points every {TURNAROUND_SPACING_M:g} m", turning),
            ("hallsnap, excursions (`--excursions`)", rooms),
            ('hallsnap, excursions="auto" (the CLI\'s default)', auto),
            (f"particle filter ({args.particles} particles, {seeds_label})", pf),
            ("dead reckoning", run_dead_reckoning(log)),
        ]
        for label, s in rows:
            lines.append(
                f"| {name} | {label} | {s.median_m:.2f} | {s.p90_m:.2f} | "
                f"{100 * s.within_2m:.0f} % | {100 * s.within_2m_corridor:.0f} % | "
                f"{s.time_s:.3g} | {s.time_s / snap.time_s:.3g} |"
            )
        w2 = [100 * s.within_2m for s in pf_runs]
        notes.append(
            f"{name}: {100 * log.on_corridor.mean():.0f} % of {len(log.gt)} keyframes on "
            f"corridors; PF within 2 m over seeds {args.seeds}: {min(w2):.0f}-{max(w2):.0f} %; "
            f"hallsnap's first (warm-up) call {first_s:.3f} s"
        )
    print("\n".join(lines))
    print()
    print("\n".join(f"- {n}" for n in notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
