"""hallsnap batch at scale: simulated 5-minute logs on the office map, on 1 and 2 workers.

    python benchmarks/batch_scale.py              # 1,000 logs; writes benchmarks/README.md
    python benchmarks/batch_scale.py --logs 100   # a quick check (prints, writes nothing)

Makes N seeded logs (20 Hz, exactly 5 minutes, the robustness study's driving and raw
sensor noise: ``hallsnap.study.odometry_of``), a manifest of them with each log's
true start and heading, and then, in one run:

1. every log alone: ``hallsnap.snap_odometry`` as ``hallsnap snap`` calls it (the solve
   time), and the whole ``hallsnap snap`` command in-process (``cli.main``);
2. ``hallsnap batch`` of them all with ``--workers 1`` (in this process) and
   ``--workers 2`` (a process pool), each twice, alternating;
3. the same batch on a Dask ``LocalCluster`` of two worker processes (``--scheduler``;
   the cluster's start is timed apart);

and checks that every batch's ``path.csv``, ``summary.json`` and table score equal those
of the single ``hallsnap snap`` runs.  All with ``--no-plot --open-end`` (the logs stop
mid-hallway).  Measure on an otherwise idle machine: the load average is recorded.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import resource
import shutil
import sys
import tempfile
import time
from contextlib import redirect_stderr, redirect_stdout
from io import StringIO
from pathlib import Path
from typing import Any

import numpy as np

import hallsnap
from hallsnap import Odometry
from hallsnap.cli import main as cli
from hallsnap.cli.common import _load_map
from hallsnap.io import write_odometry_csv
from hallsnap.io.formats import read_odometry
from hallsnap.simulate import random_walk, walk_headings
from hallsnap.study import RAW_SENSOR, odometry_of

README = Path(__file__).with_name("README.md")
BEGIN = "<!-- batch_scale: written by benchmarks/batch_scale.py -->"
END = "<!-- /batch_scale -->"
RATE_HZ = 20.0
SAMPLES = 6000  # 5 minutes at 20 Hz
OPTIONS = ["--no-plot", "--open-end"]
BUSY = 0.5  # a load average above this share of the cores: the timings say so


def make_logs(folder: Path, n: int) -> Path:
    """``n`` logs in ``folder/NNNN/odometry.csv`` and ``folder/runs.csv`` listing them."""
    hmap = _load_map("office")
    rows = ["odometry,start,heading_deg"]
    for k in range(n):
        rng = np.random.default_rng([2026, k])
        walk = random_walk(hmap, 60, rng=rng)
        sim = odometry_of(hmap, walk, rng, noise=RAW_SENSOR, rate_hz=RATE_HZ)
        if len(sim) < SAMPLES:
            raise SystemExit(f"log {k}: {len(sim)} samples, fewer than {SAMPLES}")
        odo = Odometry(sim.t[:SAMPLES], sim.dm[:SAMPLES], sim.dr[:SAMPLES])
        (folder / f"{k:04d}").mkdir(parents=True)
        write_odometry_csv(folder / f"{k:04d}" / "odometry.csv", odo)
        heading = float(np.degrees(walk_headings(hmap, walk)[0]))
        rows.append(f"{k:04d}/odometry.csv,{hmap.ids[walk[0]]},{heading!r}")
    (folder / "runs.csv").write_text("\n".join(rows) + "\n")
    return folder / "runs.csv"


def manifest_rows(manifest: Path) -> list[dict[str, str]]:
    with manifest.open(newline="") as f:
        return list(csv.DictReader(f))


def quiet(argv: list[str]) -> int:
    with redirect_stdout(StringIO()), redirect_stderr(StringIO()):
        return cli(argv)


def singles(manifest: Path, out: Path) -> tuple[float, float]:
    """Every log alone: the sum of the solve times, and of the whole commands' times."""
    hmap = _load_map("office")
    solve = command = 0.0
    rows = manifest_rows(manifest)
    warm = read_odometry(manifest.parent / rows[0]["odometry"])  # as a batch's worker is
    hallsnap.snap_odometry(hmap, warm, None, excursions="auto", open_end=True)
    for row in rows:
        odo = read_odometry(manifest.parent / row["odometry"])
        starts = hallsnap.start_at_node(hmap, row["start"], np.radians(float(row["heading_deg"])))
        t0 = time.perf_counter()
        hallsnap.snap_odometry(hmap, odo, starts, excursions="auto", open_end=True)
        solve += time.perf_counter() - t0
        argv = ["snap", "office", str(manifest.parent / row["odometry"]), "--start", row["start"]]
        argv += ["--heading", row["heading_deg"], "--out", str(out / row["odometry"][:4])]
        t0 = time.perf_counter()
        assert quiet([*argv, *OPTIONS]) == 0
        command += time.perf_counter() - t0
    return solve, command


def cpu_s() -> float:
    """CPU seconds of this process and its finished children (a pool's workers)."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def batch(manifest: Path, out: Path, *how: str) -> tuple[float, float]:
    """The batch's wall time and CPU time (this process and its worker processes)."""
    shutil.rmtree(out, ignore_errors=True)
    t0, c0 = time.perf_counter(), cpu_s()
    code = quiet(["batch", "office", str(manifest), "--out", str(out), *OPTIONS, *how])
    took, cpu = time.perf_counter() - t0, cpu_s() - c0
    if code != 0:
        raise SystemExit(f"batch {' '.join(how)} failed: exit {code}; see {out}/batch.csv")
    return took, cpu


def mismatches(manifest: Path, single: Path, out: Path) -> int:
    """Logs whose batch outputs or table score differ from their single snap's."""
    with (out / "batch.csv").open(newline="") as f:
        table = {r["log"]: r for r in csv.DictReader(f)}
    bad = 0
    for row in manifest_rows(manifest):
        name = row["odometry"].removesuffix(".csv")
        one, many = single / name[:4], out / name
        summary = json.loads((one / "summary.json").read_text())
        same = (
            (one / "path.csv").read_bytes() == (many / "path.csv").read_bytes()
            and summary == json.loads((many / "summary.json").read_text())
            and float(table[name]["score"]) == summary["score"]
            and table[name]["status"] == "ok"
        )
        bad += not same
    return bad


def measure(n: int, work: Path) -> dict[str, Any]:
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    manifest = make_logs(work / "logs", n)
    print(f"made {n} logs in {time.perf_counter() - t0:.1f} s", flush=True)
    solve, command = singles(manifest, work / "single")
    print(f"singles: solve {solve:.1f} s, commands {command:.1f} s", flush=True)
    one, two = [], []
    for _ in range(2):
        one.append(batch(manifest, work / "one", "--workers", "1"))
        two.append(batch(manifest, work / "two", "--workers", "2"))
        (a, ca), (b, cb) = one[-1], two[-1]
        print(f"batch: 1 worker {a:.1f} s ({ca:.1f} s CPU), 2 workers {b:.1f} s ({cb:.1f})")
    from distributed import LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        start = time.perf_counter() - t0
        dask, _ = batch(manifest, work / "dask", "--scheduler", cluster.scheduler_address)
    print(f"dask: {dask:.1f} s (cluster start {start:.1f} s)", flush=True)
    bad = sum(mismatches(manifest, work / "single", work / o) for o in ("one", "two", "dask"))
    return {
        "logs": n,
        "load": load,
        "load_after": os.getloadavg()[0],
        "solve": solve,
        "command": command,
        "one": min(t for t, _ in one),
        "two": min(t for t, _ in two),
        "one_all": [t for t, _ in one],
        "two_all": [t for t, _ in two],
        "one_cpu": min(one)[1],
        "two_cpu": min(two)[1],
        "dask": dask,
        "dask_start": start,
        "mismatches": bad,
    }


def table(m: dict[str, Any]) -> str:
    n = m["logs"]
    rows = [
        ("each log alone: `snap_odometry` (solve)", m["solve"], 1, ""),
        ("each log alone: `hallsnap snap` in-process", m["command"], 1, ""),
        ("`hallsnap batch --workers 1`", m["one"], 1, ""),
        ("`hallsnap batch --workers 2` (process pool)", m["two"], 2, ""),
        ("`hallsnap batch --scheduler` (LocalCluster, 2 worker processes)", m["dask"], 2, ""),
    ]
    lines = [
        "| run | time | logs/s | logs/s per worker |",
        "|---|---:|---:|---:|",
        *(f"| {what} | {t:.1f} s | {n / t:.2f} | {n / t / w:.2f} |" for what, t, w, _ in rows),
    ]
    one_all = ", ".join(f"{t:.1f}" for t in m["one_all"])
    two_all = ", ".join(f"{t:.1f}" for t in m["two_all"])
    return "\n".join(
        [
            *lines,
            "",
            f"- speed-up 1 → 2 workers: **{m['one'] / m['two']:.2f}x** (best of two runs "
            f"each, alternating: {one_all} s and {two_all} s)",
            f"- CPU time of those best runs (the batch's process and its workers): 1 worker "
            f"{m['one_cpu']:.1f} s, 2 workers {m['two_cpu']:.1f} s "
            f"({1000 * m['one_cpu'] / n:.0f} and {1000 * m['two_cpu'] / n:.0f} ms per log)",
            f"- LocalCluster against the process pool: **{m['dask'] / m['two']:.2f}x** the "
            f"time (the cluster's own start, {m['dask_start']:.1f} s, not counted)",
            f"- per-log overhead: batch time on 1 worker ÷ sum of the solve times = "
            f"**{m['one'] / m['solve']:.2f}** (÷ the single commands' times: "
            f"{m['one'] / m['command']:.2f}); per log {1000 * (m['one'] - m['solve']) / n:.0f} ms "
            "of reading, writing summary.json, path.csv and path.geojson, and the table",
            f"- batch tables, paths and summaries against the single `hallsnap snap` runs: "
            f"**{int(m['mismatches'])} of {3 * n}** differ (3 batches of {n} logs)",
            f"- load average (1 min) before: {m['load']:.2f}, after: {m['load_after']:.2f}"
            + (
                ""
                if max(m["load"], m["load_after"]) < BUSY * (os.cpu_count() or 1)
                else "; **the machine was busy**: the times and ratios above are not a "
                "measure of hallsnap, only the comparison of paths and scores is"
            ),
        ]
    )


def section(m: dict[str, Any]) -> str:
    return "\n".join(
        [
            BEGIN,
            "## Scale: `hallsnap batch` on 1 and 2 workers, and on Dask (issue 21)",
            "",
            "```bash",
            "python benchmarks/batch_scale.py             # 1,000 logs; --logs 100 for a check",
            "```",
            "",
            f"{int(m['logs']):,} simulated logs of 5 minutes at 20 Hz (6,000 samples each) on "
            "the office map, with the robustness study's driving and raw sensor noise, each "
            "with its true start node and heading, snapped with "
            "the defaults and `--no-plot --open-end`. Measured on "
            f"{time.strftime('%Y-%m-%d')}, Python {platform.python_version()}, numpy "
            f"{np.__version__}, {os.cpu_count()} cores.",
            "",
            table(m),
            END,
        ]
    )


def write_readme(text: str) -> None:
    old = README.read_text()
    if BEGIN in old:
        head, rest = old.split(BEGIN, 1)
        new = head + text + rest.split(END, 1)[1]
    else:
        new = old.rstrip("\n") + "\n\n" + text + "\n"
    tmp = README.with_suffix(".md.tmp")
    tmp.write_text(new)
    tmp.replace(README)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--logs", type=int, default=1000)
    ap.add_argument("--work", type=Path, help="where the logs and outputs go (default: temp)")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="batch-scale-"))
    try:
        m = measure(args.logs, work)
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)
    text = section(m)
    print(text)
    if args.logs == 1000:
        write_readme(text)
        print(f"wrote {README}")
    return 0 if m["mismatches"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
