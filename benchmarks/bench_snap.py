"""Benchmark ``hallsnap snap`` on a day-long log against plain ``numpy.loadtxt``.

The target: the whole ``hallsnap snap`` command on a 2,000,000-sample (about 28 hours at
20 Hz) ``t,dm,dr`` log takes under 3x what ``numpy.loadtxt`` needs just to parse it.

What it does:

1. Simulates (seeded, deterministic) a long random walk on the bundled office map and its
   noisy 20 Hz odometry, with the same noise as ``scripts/make_demo.py``.  The walk is cut
   at the last intersection reached before ``--samples`` samples, and the log is padded to
   exactly ``--samples`` with the device standing still there (gyro bias and noise only),
   so the true path ends at an intersection and starts at the walk's start node.  The CSV
   is cached under ``benchmarks/_work/`` keyed by its parameters.
2. Times, side by side and interleaved, ``--repeat`` times each:
   (a) ``numpy.loadtxt(path, delimiter=",", skiprows=1)``;
   (b) ``hallsnap.cli.main(["snap", ...])`` in-process;
   (c) ``python -m hallsnap snap ...`` as a subprocess (unless ``--no-subprocess``).
3. Times the stages of a snap separately, calling the library directly.
4. Checks that the snap found the true walk (summary.json "intersections").

Run from the repository root::

    python benchmarks/bench_snap.py                   # full size
    python benchmarks/bench_snap.py --samples 200000  # quicker
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from hallsnap import OdometryNoise, random_walk, walk_odometry
from hallsnap.cli import main as cli_main
from hallsnap.io.maps import read_map
from hallsnap.io.odometry_csv import read_odometry_csv, write_odometry_csv
from hallsnap.io.results import path_geojson, summary_dict, write_path_csv
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import place_samples
from hallsnap.pipeline import (
    PathMatch,
    merge_length_m,
    turn_threshold_rad,
)
from hallsnap.search import snap, start_at_node
from hallsnap.segment import segment_turns

HERE = Path(__file__).resolve().parent
WORK = HERE / "_work"
TARGET_RATIO = 3.0

# Same sensor and driving as the bundled demo (scripts/make_demo.py records its noise).
NOISE = OdometryNoise(
    **json.loads((resources.files("hallsnap") / "data" / "demo_truth.json").read_text())["noise"]
)
DRIVE = {"rate_hz": 20.0, "speed_mps": 1.1, "speed_variation": 0.2, "stop_probability": 0.15}
START = "R0C0"
GEN_VERSION = 1  # bump when the generation below changes

# The snap of the stage breakdown: the paper's greedy search (the timed CLI runs use the
# CLI's defaults, the global search); the segmentation options come from the map
# (hallsnap.corridors.turn_threshold_rad and merge_length_m).
CLI_SNAP = {
    "method": "greedy",
    "metric": "relative",
    "straight_tolerance_deg": 10.0,
    "open_end": False,
}


# --------------------------------------------------------------------------- generation


def _office_map_path() -> Path:
    return Path(str(resources.files("hallsnap") / "data" / "office.json"))


def _params(samples: int, seed: int) -> dict[str, Any]:
    return {
        "version": GEN_VERSION,
        "samples": samples,
        "seed": seed,
        "start": START,
        "noise": asdict(NOISE),
        "drive": DRIVE,
    }


def _cache_paths(params: dict[str, Any]) -> tuple[Path, Path]:
    key = hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:12]
    stem = f"odo_{params['samples']}_{key}"
    return WORK / f"{stem}.csv", WORK / f"{stem}.json"


def _log_length(hmap: HallwayMap, walk: list[int], seed: int) -> int:
    """Samples in the noise-free log of ``walk`` (the noise adds none)."""
    return len(walk_odometry(hmap, walk, rng=np.random.default_rng(seed), noise=None, **DRIVE))


def generate(samples: int, seed: int) -> tuple[Path, dict[str, Any]]:
    """The cached log CSV and its truth (start, heading, intersections); made if missing."""
    params = _params(samples, seed)
    csv_path, meta_path = _cache_paths(params)
    if csv_path.exists() and meta_path.exists():
        meta = json.loads(meta_path.read_text())
        if meta.get("params") == params:
            print(f"cached log: {csv_path.relative_to(HERE.parent)}")
            return csv_path, meta
    t0 = time.perf_counter()
    WORK.mkdir(parents=True, exist_ok=True)
    hmap = read_map(_office_map_path())
    walk_seed, odo_seed = np.random.SeedSequence(seed).generate_state(2)
    # A walk long enough: grow it until its log passes ``samples``.  random_walk draws
    # hallway after hallway from one generator, so a longer walk starts with a shorter one.
    n_halls = max(8, samples // 150)
    while True:
        walk = random_walk(hmap, n_halls, rng=np.random.default_rng(walk_seed), start=START)
        if _log_length(hmap, walk, odo_seed) > samples:
            break
        n_halls *= 2
    # walk_odometry draws its per-hallway speed and stop before any noise, so the log of a
    # prefix of the walk is a prefix of the log: binary search the longest prefix (in
    # hallways) whose log fits in ``samples``.
    lo, hi = 1, n_halls  # log of walk[:lo + 1] fits, of walk[:hi + 1] does not
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _log_length(hmap, walk[: mid + 1], odo_seed) <= samples:
            lo = mid
        else:
            hi = mid
    walk = walk[: lo + 1]
    rng = np.random.default_rng(odo_seed)
    odo = walk_odometry(hmap, walk, rng=rng, noise=NOISE, **DRIVE)
    odo = _pad_standing(odo, samples, rng)
    assert len(odo) == samples, (len(odo), samples)
    write_odometry_csv(csv_path, odo)
    first = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
    meta = {
        "params": params,
        "start": hmap.ids[walk[0]],
        "heading_deg": float(np.degrees(np.arctan2(first[1], first[0]))),
        "intersections": [hmap.ids[i] for i in walk],
        "hallways": len(walk) - 1,
        "duration_s": odo.duration_s,
        "distance_m": float(odo.dm.sum()),
    }
    meta_path.write_text(json.dumps(meta) + "\n")
    print(f"generated {csv_path.relative_to(HERE.parent)} in {time.perf_counter() - t0:.1f} s")
    return csv_path, meta


def _pad_standing(odo: Odometry, samples: int, rng: np.random.Generator) -> Odometry:
    """Extend the log to ``samples`` with the device standing at the walk's end."""
    extra = samples - len(odo)
    if extra <= 0:
        return odo
    dt = 1.0 / DRIVE["rate_hz"]
    t = np.concatenate([odo.t, odo.t[-1] + dt * np.arange(1, extra + 1)])
    dm = np.concatenate([odo.dm, np.zeros(extra)])
    dr_pad = NOISE.gyro_bias_rad_s * dt + rng.normal(0, NOISE.rotation_noise_rad, extra)
    return Odometry(t, dm, np.concatenate([odo.dr, dr_pad]))


# --------------------------------------------------------------------------- timing


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def _fmt(times: list[float]) -> str:
    return f"best {min(times):8.3f} s   median {statistics.median(times):8.3f} s"


def _snap_argv(map_path: Path, csv_path: Path, meta: dict[str, Any], out: Path) -> list[str]:
    return [
        "snap",
        str(map_path),
        str(csv_path),
        "--start",
        meta["start"],
        "--heading",
        repr(meta["heading_deg"]),
        "--out",
        str(out),
    ]


def run_cli(argv: list[str]) -> tuple[float, str]:
    buf_out, buf_err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf_out), contextlib.redirect_stderr(buf_err):
        code = cli_main(argv)
    elapsed = time.perf_counter() - t0
    if code != 0:
        raise SystemExit(f"hallsnap snap exited {code}: {buf_err.getvalue().strip()}")
    return elapsed, buf_out.getvalue()


def run_subprocess(argv: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "hallsnap", *argv], capture_output=True, text=True, check=False
    )
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"python -m hallsnap exited {proc.returncode}: {proc.stderr.strip()}")
    return elapsed


STAGES = [
    "read_map + start_at_node",
    "read_odometry_csv",
    "segment_turns",
    "snap",
    "place_samples",
    "write_path_csv",
    "summary.json + path.geojson",
    "plot.save_report",
]


def breakdown_once(
    map_path: Path, csv_path: Path, meta: dict[str, Any], out: Path
) -> dict[str, float]:
    """One snap, stage by stage, through the library (what ``hallsnap snap`` does)."""
    out.mkdir(parents=True, exist_ok=True)
    times: dict[str, float] = {}

    def stage(name: str, fn: Callable[[], Any]) -> Any:
        times[name], value = _timed(fn)
        return value

    hmap, starts = stage(
        "read_map + start_at_node",
        lambda: (
            (h := read_map(map_path)),
            start_at_node(h, meta["start"], float(np.radians(meta["heading_deg"]))),
        ),
    )
    odo = stage("read_odometry_csv", lambda: read_odometry_csv(csv_path))
    knobs = {"min_turn_rad": turn_threshold_rad(hmap), "min_length_m": merge_length_m(hmap)}
    segments = stage("segment_turns", lambda: segment_turns(odo, **knobs))
    result = stage("snap", lambda: snap(hmap, segments, starts, **CLI_SNAP))
    path = stage("place_samples", lambda: place_samples(hmap, odo, result, open_end=False))
    stage("write_path_csv", lambda: write_path_csv(out / "path.csv", path))
    match = PathMatch(odo, tuple(segments), result, path, hmap)

    def small_files() -> None:
        summary = summary_dict(match)
        (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        geo = path_geojson(match)
        (out / "path.geojson").write_text(json.dumps(geo) + "\n")

    stage("summary.json + path.geojson", small_files)

    def report() -> None:
        from hallsnap import plot
        from hallsnap.errors import MissingExtraError

        try:
            plot.save_report(out / "report.png", hmap, match)
        except MissingExtraError as err:
            print(f"  (no report: {err})")

    stage("plot.save_report", report)
    return times


def page_fault_probe(mb: int = 128, trials: int = 3) -> tuple[float, float]:
    """Median ms per MB to fill a fresh numpy allocation, and to fill it again."""
    n = mb * (1 << 20) // 8
    fresh, warm = [], []
    for _ in range(trials):
        t0 = time.perf_counter()
        a = np.empty(n)
        a.fill(1.0)
        fresh.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        a.fill(2.0)
        warm.append(time.perf_counter() - t0)
        del a
    return statistics.median(fresh) * 1e3 / mb, statistics.median(warm) * 1e3 / mb


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--samples",
        type=int,
        default=2_000_000,
        help="log length in samples (default 2000000, ~28 h at 20 Hz)",
    )
    parser.add_argument("--repeat", type=int, default=3, help="runs of each timing (default 3)")
    parser.add_argument("--seed", type=int, default=20131, help="walk and noise seed")
    parser.add_argument(
        "--no-subprocess",
        action="store_true",
        help="skip timing python -m hallsnap as a subprocess",
    )
    args = parser.parse_args(argv)
    if args.samples < 1000 or args.repeat < 1:
        parser.error("--samples must be at least 1000 and --repeat at least 1")

    csv_path, meta = generate(args.samples, args.seed)
    map_path = _office_map_path()
    size_mb = csv_path.stat().st_size / 1e6
    print(
        f"log: {args.samples} samples, {meta['duration_s'] / 3600:.1f} h, "
        f"{meta['distance_m'] / 1000:.1f} km, {meta['hallways']} hallways, "
        f"{size_mb:.1f} MB; start {meta['start']} heading {meta['heading_deg']:.0f} deg"
    )
    fresh, warm = page_fault_probe()
    print(
        f"memory: fresh numpy allocation {fresh:.2f} ms/MB, rewrite {warm:.2f} ms/MB "
        f"(2 x {args.samples} float64 = {2 * 8 * args.samples / 2**20:.0f} MB)"
    )
    print(
        f"python {sys.version.split()[0]}, numpy {np.__version__}, "
        f"{os.cpu_count()} cpus; repeat {args.repeat}\n"
    )

    out_cli, out_sub, out_stages = WORK / "out_cli", WORK / "out_sub", WORK / "out_stages"
    cli_argv = _snap_argv(map_path, csv_path, meta, out_cli)
    sub_argv = _snap_argv(map_path, csv_path, meta, out_sub)
    t_load: list[float] = []
    t_cli: list[float] = []
    t_sub: list[float] = []
    stage_times: dict[str, list[float]] = {name: [] for name in STAGES}
    cli_text = ""
    for _ in range(args.repeat):  # interleaved, so drift in the machine hits all alike
        t, _data = _timed(lambda: np.loadtxt(csv_path, delimiter=",", skiprows=1))
        t_load.append(t)
        del _data
        t, cli_text = run_cli(cli_argv)
        t_cli.append(t)
        if not args.no_subprocess:
            t_sub.append(run_subprocess(sub_argv))
        for name, value in breakdown_once(map_path, csv_path, meta, out_stages).items():
            stage_times[name].append(value)

    print("hallsnap snap said:\n  " + cli_text.strip().replace("\n", "\n  ") + "\n")
    print(f"(a) numpy.loadtxt                {_fmt(t_load)}")
    print(f"(b) hallsnap.cli.main snap       {_fmt(t_cli)}")
    # later runs find matplotlib imported (by the stage breakdown's save_report), so their
    # report worker, forked from this process, does not import it again
    print(f"    its first run (cold: the report worker imports matplotlib): {t_cli[0]:.3f} s")
    if t_sub:
        print(f"(c) python -m hallsnap snap      {_fmt(t_sub)}")
    ratio_best = min(t_cli) / min(t_load)
    ratio_med = statistics.median(t_cli) / statistics.median(t_load)
    verdict = "MEETS" if ratio_best < TARGET_RATIO else "MISSES"
    print(
        f"\nratio (b)/(a): {ratio_best:.2f}x best/best, {ratio_med:.2f}x median/median; "
        f"target under {TARGET_RATIO:.0f}x loadtxt: {verdict}"
    )
    if t_sub:
        print(f"ratio (c)/(a): {min(t_sub) / min(t_load):.2f}x best/best")

    print("\nstage breakdown (library calls, in-process):")
    total_best = sum(min(v) for v in stage_times.values())
    print(f"  {'stage':30s} {'best s':>8s} {'median s':>9s} {'share':>6s} {'x loadtxt':>9s}")
    for name in STAGES:
        v = stage_times[name]
        print(
            f"  {name:30s} {min(v):8.3f} {statistics.median(v):9.3f} "
            f"{100 * min(v) / total_best:5.1f}% {min(v) / min(t_load):9.2f}"
        )
    total_med = sum(statistics.median(v) for v in stage_times.values())
    print(
        f"  {'total':30s} {total_best:8.3f} {total_med:9.3f} {100.0:5.1f}% "
        f"{total_best / min(t_load):9.2f}"
    )
    top = max(STAGES, key=lambda s: min(stage_times[s]))
    print(f"  dominant stage: {top} ({100 * min(stage_times[top]) / total_best:.0f}% of total)")

    summary = json.loads((out_cli / "summary.json").read_text())
    found, truth = summary["intersections"], meta["intersections"]
    if found == truth:
        print(f"\nwalk check: the snap found the true walk ({len(truth)} intersections)")
        return 0
    k = next(
        (i for i, (a, b) in enumerate(zip(found, truth, strict=False)) if a != b),
        min(len(found), len(truth)),
    )
    print(
        f"\nwalk check: MISMATCH: found {len(found)} intersections, true walk {len(truth)}; "
        f"first difference at position {k} (found {found[k : k + 3]}, true {truth[k : k + 3]})"
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
