"""Fuzz every reader and every command with mutated bundled files; count contract breaks.

    python benchmarks/fuzz_contract.py                 # 6,000 inputs, seed 18
    python benchmarks/fuzz_contract.py --inputs 600    # a quicker look
    python benchmarks/fuzz_contract.py --write         # and update benchmarks/README.md

The inputs are split evenly over the targets of ``tests/fuzz/contract.py`` (19 readers,
10 commands); each target runs in a process of its own (so that its peak memory is its
own), its mutations drawn from a ``random.Random`` seeded by the seed and the target's
name.  An input breaks the contract if it crashes (an exception other than hallsnap's
own, exit code 1, or an error that is not one line), hangs (over the contract's time
budget), leaves a file after a failure, or succeeds with JSON that is not strict or
numbers that are not finite.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import random
import subprocess
import sys
import tempfile
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import contract  # noqa: E402
from readme_table import replace_section  # noqa: E402

KINDS = ("result", "error", "crash", "hang", "left", "bad-output")
TITLE = "Fuzzing: every reader and command keeps the contract (issue 18)"


def worker(target: str, count: int, seed: int) -> dict[str, object]:
    """Run ``count`` inputs of one target here; return the counts and figures."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    rng = random.Random(zlib.crc32(f"{seed}:{target}".encode()))
    scratch = Path(tempfile.mkdtemp(prefix="fuzz-"))
    seeds = contract.Seeds.make(scratch / "seeds")
    counts: collections.Counter[str] = collections.Counter()
    broken, slowest = [], 0.0
    start = time.perf_counter()
    for _ in range(count):
        outcome = contract.run_one(target, seeds, contract.RandomDraw(rng), scratch)
        counts[outcome.kind] += 1
        slowest = max(slowest, outcome.seconds)
        if not outcome.kept and len(broken) < 5:
            broken.append(f"{outcome.kind}: {outcome.detail}")
    return {
        "target": target,
        "counts": dict(counts),
        "seconds": time.perf_counter() - start,
        "slowest_s": slowest,
        "peak_mb": contract.peak_rss_mb(),
        "broken": broken,
    }


def run_target(target: str, count: int, seed: int) -> dict[str, object]:
    done = subprocess.run(
        [
            sys.executable,
            __file__,
            "--worker",
            target,
            "--inputs",
            str(count),
            "--seed",
            str(seed),
        ],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    if done.returncode != 0:
        died = f"worker died ({done.returncode}): {done.stderr[-300:]}"
        return {
            "target": target,
            "counts": {"crash": count},
            "seconds": 0.0,
            "slowest_s": 0.0,
            "peak_mb": 0.0,
            "broken": [died],
        }
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def table(rows: list[dict[str, object]]) -> list[str]:
    head = (
        "| target | inputs | results | clean errors | crashes | hangs | files left | "
        "bad outputs | slowest | peak memory |"
    )
    lines = [head, "|---|" + "---:|" * 9]
    total: collections.Counter[str] = collections.Counter()
    for r in rows:
        c = collections.Counter(r["counts"])  # type: ignore[arg-type]
        total.update(c)
        lines.append(
            f"| {r['target']} | {sum(c.values())} | {c['result']} | {c['error']} | {c['crash']} | "
            f"{c['hang']} | {c['left']} | {c['bad-output']} | {r['slowest_s']:.2f} s | "
            f"{r['peak_mb']:.0f} MB |"
        )
    lines.append(
        f"| **all** | **{sum(total.values())}** | {total['result']} | {total['error']} | "
        f"**{total['crash']}** | **{total['hang']}** | **{total['left']}** | "
        f"**{total['bad-output']}** | | |"
    )
    return lines


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--inputs", type=int, default=6000, help="inputs in all (default 6000)")
    p.add_argument("--seed", type=int, default=18)
    p.add_argument("--jobs", type=int, default=2, help="targets fuzzed at once (default 2)")
    p.add_argument("--targets", nargs="*", help="only these targets")
    p.add_argument("--write", action="store_true", help="update benchmarks/README.md")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.inputs, args.seed)))
        return 0
    names = args.targets or [*contract.READERS, *contract.COMMANDS]
    each = -(-args.inputs // len(names))
    start = time.perf_counter()
    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda t: run_target(t, each, args.seed), names))
    took = time.perf_counter() - start
    lines = table(rows)
    broken = [f"- {r['target']}: {b}" for r in rows for b in r["broken"]]  # type: ignore[attr-defined]
    print("\n".join(lines))
    print("\n".join(broken) or "no input broke the contract")
    print(f"{each * len(names)} inputs in {took:.0f} s")
    if args.write:
        body = [
            "```bash",
            "python benchmarks/fuzz_contract.py --write  # the table below (--inputs N)",
            "pytest -m fuzz                              # 200 inputs a target, hypothesis",
            "```",
            "",
            f"{each * len(names):,} inputs, {each} per target, seed {args.seed}, in "
            f"{took / 60:.0f} min ({args.jobs} targets at a time; Python "
            f"{platform.python_version()}, "
            f"{time.strftime('%Y-%m-%d')}). Each input is one of the bundled files (the office "
            "map, the first 1,200 samples of the demo log as CSV, poses, TUM, CARMEN plain, "
            "gzip and bzip2, ROS 1 and 2 bags, the demo readings, a snap's summary, path.csv "
            "and path.geojson, a small occupancy grid, walls and points) mutated by one to "
            "four byte edits (bit flips, inserted tokens such as `nan`, `1e309`, 400 nines, "
            "NUL, terminal codes, 3,000 `[`; cuts, repeats, truncation, a field replaced, "
            "lines dropped, repeated or frozen in time) or, for JSON, one to three structural "
            "ones (a node replaced by a huge number, a 70 kB string, NaN, a nested list; "
            "dropped or repeated), with random option values (`nan`, `1e308`, 400 nines, ...) "
            "for the commands. A reader is called in-process; a command through "
            f"`hallsnap.cli.main`. Time budget {contract.TIME_BUDGET_S} s an input.",
            "",
            *lines,
            "",
            "Crashes: an exception other than hallsnap's own, exit code 1 (`map check`: 3), or "
            "an error that is not one line. Files left: after exit 2, the folder differs from "
            "before (staging, temporaries, a half result). Bad outputs: after exit 0, JSON "
            "with NaN or Infinity or that does not parse, `inf`/`nan` in `path.csv` or "
            "`odometry.csv`, or staging left. Peak memory is the worker's (Python, numpy, "
            "matplotlib and the seed files included).",
        ]
        if broken:
            body += ["", "Inputs that broke it:", "", *broken]
        replace_section(
            ROOT / "benchmarks" / "README.md",
            "fuzz_contract",
            "\n".join([f"## {TITLE}", "", *body]),
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
