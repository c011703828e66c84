"""SIGKILL ``hallsnap snap`` at random moments; after each kill, is the folder's result whole?

    python benchmarks/kill_publish.py                # 200 kills, and 100 in a shared folder
    python benchmarks/kill_publish.py --kills 20     # a quicker look
    python benchmarks/kill_publish.py --write        # and update benchmarks/README.md

A folder holds a complete result of a snap of log A (the old result); the same snap of
log B (the new one: other intersections, other numbers) is started and killed after a
delay: half the delays are drawn over the whole run (0 to 1.1 times its median
duration), half over its end (0.6 to 1.1 times), where the outputs are written and
published; so kills land in start-up, reading, snapping, writing, drawing the report (a
forked worker) and publishing.  Then the folder is classified: **old** or **new** if its
manifest and every file it lists match one of the two results byte for byte (and no other
output of either is there), else **broken**.  The old result is then put back (a copy)
for the next kill.

In an owned folder (nothing but hallsnap's files) the staged result takes the folder's
place in one exchange, so there is no moment at which it is broken.  In a shared folder
(a file of the user's beside the results) the files are renamed one by one after a commit
record; a kill among those renames leaves a mix, which the next run into the folder
finishes before anything else: those are counted as **finished by the next run**.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from readme_table import replace_section  # noqa: E402

from hallsnap.io import read_map, write_odometry_csv  # noqa: E402
from hallsnap.io.atomic import MANIFEST_NAME, STAGE_MARK  # noqa: E402
from hallsnap.simulate import OdometryNoise, random_walk, simulate_walk  # noqa: E402

TITLE = "Publishing: SIGKILL at random moments of a run (issue 18)"
USER_FILE = "notes.txt"  # in the shared folder: the user's own


def make_inputs(folder: Path, samples: int) -> tuple[Path, Path, Path, Path]:
    """The office map, two simulated logs from R0C0 (old, new) and readings along them."""
    hmap_path = ROOT / "src" / "hallsnap" / "data" / "office.json"
    hmap = read_map(hmap_path)
    logs = []
    for seed in (1, 2):
        rng = np.random.default_rng(seed)
        walk = random_walk(hmap, max(3, samples // 300), rng=rng, start="R0C0")
        noise = OdometryNoise(motion_noise=0.02, rotation_noise_rad=0.002)
        odo = simulate_walk(hmap, walk, rng=rng, noise=noise, speed_mps=1.1).odometry
        logs.append(folder / f"log{seed}.csv")
        write_odometry_csv(logs[-1], odo)
    t = np.arange(0.0, 600.0, 2.0)
    readings = folder / "readings.csv"
    readings.write_text(
        "t,temperature_c\n" + "".join(f"{v:.1f},{20 + np.sin(v / 60):.3f}\n" for v in t)
    )
    return hmap_path, logs[0], logs[1], readings


def argv(hmap: Path, log: Path, readings: Path, out: Path) -> list[str]:
    start = ["--start", "R0C0", "--readings", str(readings), "--value", "temperature_c"]
    return [
        sys.executable,
        "-m",
        "hallsnap",
        "snap",
        str(hmap),
        str(log),
        *start,
        "--out",
        str(out),
    ]


def run(cmd: list[str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, env=ENV)
    if done.returncode != 0:
        raise SystemExit(f"the run failed: {done.stderr}")
    return time.perf_counter() - start


ENV = {**os.environ, "MPLBACKEND": "Agg"}


def result_of(out: Path) -> dict[str, str] | None:
    """The outputs in ``out`` and their SHA-256, if the manifest lists them and they match."""
    try:
        listed = json.loads((out / MANIFEST_NAME).read_text())["files"]
        found = {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in listed}
    except (OSError, ValueError, KeyError):
        return None
    if any(found[n] != e["sha256"] for n, e in listed.items()):
        return None
    present = {p.name for p in out.iterdir() if p.is_file() and p.name[0] != "."}
    return found if present - {USER_FILE} == set(found) else None


def classify(out: Path, old: dict[str, str], new: dict[str, str]) -> str:
    found = result_of(out)
    return "old" if found == old else "new" if found == new else "broken"


def staging_left(out: Path) -> int:
    beside = [p for p in out.parent.iterdir() if STAGE_MARK in p.name]
    inside = [p for p in out.iterdir() if STAGE_MARK in p.name] if out.is_dir() else []
    return len(beside) + len(inside)


def kills(n: int, shared: bool, seed: int, work: Path) -> dict[str, object]:
    """``n`` kills; the counts of each outcome, and of what the next run finished."""
    hmap, log_old, log_new, readings = make_inputs(work, 6000)
    out = work / "out"
    if shared:
        out.mkdir()
        (out / USER_FILE).write_text("the user's own file")
    run(argv(hmap, log_new, readings, out))
    new = result_of(out)
    took = float(np.median([run(argv(hmap, log_old, readings, out)) for _ in range(3)]))
    old = result_of(out)
    if not (old and new and old != new):
        raise SystemExit("the two results are not two different complete results")
    pristine = work / "pristine"
    shutil.copytree(out, pristine)
    rng = np.random.default_rng(seed)
    counts = {"old": 0, "new": 0, "broken": 0, "finished by the next run": 0, "user file lost": 0}
    left = 0
    # half over the whole run, half over its end, where the outputs are written and published
    delays = np.concatenate(
        [rng.uniform(0.0, 1.1 * took, n - n // 2), rng.uniform(0.6 * took, 1.1 * took, n // 2)]
    )
    for delay in rng.permutation(delays):
        proc = subprocess.Popen(argv(hmap, log_new, readings, out), env=ENV,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        time.sleep(0.05)  # a worker of the killed run, if it outlived it, would write now
        outcome = classify(out, old, new)
        left += staging_left(out) > 0
        if outcome == "broken" and shared:
            from hallsnap.io.atomic import OutputSet

            with OutputSet(out, owns=()):  # what any next run does first
                pass
            outcome = classify(out, old, new)
            counts["finished by the next run"] += outcome != "broken"
        counts[outcome] += 1
        if shared and not (out / USER_FILE).exists():
            counts["user file lost"] += 1
        shutil.rmtree(out)
        shutil.copytree(pristine, out)
        for p in out.parent.iterdir():
            if STAGE_MARK in p.name:
                shutil.rmtree(p)
    run(argv(hmap, log_new, readings, out))
    return {"counts": counts, "run_s": took, "staging_after_kill": left,
            "staging_after_next_run": staging_left(out)}  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--kills", type=int, default=200)
    p.add_argument("--shared-kills", type=int, default=100)
    p.add_argument("--seed", type=int, default=18)
    p.add_argument("--write", action="store_true", help="update benchmarks/README.md")
    args = p.parse_args()
    rows = []
    for shared, n in ((False, args.kills), (True, args.shared_kills)):
        if n:
            with tempfile.TemporaryDirectory() as work:
                found = kills(n, shared, args.seed, Path(work))
            rows.append((shared, n, found))
            print("shared" if shared else "owned", n, found, flush=True)
    head = (
        "| folder | kills | old result | new result | broken | finished by the next run "
        "| staging left by the kill | left after the next run |"
    )
    lines = [head, "|---|" + "---:|" * 7]
    for shared, n, f in rows:
        c = f["counts"]  # type: ignore[index]
        name = "shared (a user's file beside)" if shared else "owned (hallsnap's files only)"
        lines.append(
            f"| {name} | {n} | {c['old']} | {c['new']} | **{c['broken']}** | "
            f"{c['finished by the next run']} | {f['staging_after_kill']} | "
            f"{f['staging_after_next_run']} |"
        )
    print("\n".join(lines))
    if args.write:
        took = rows[0][2]["run_s"] if rows else 0.0
        body = [
            "```bash",
            "python benchmarks/kill_publish.py --write",
            "```",
            "",
            f"A snap of a simulated 6,000-sample log on the office map, with 300 readings, "
            f"`report.png` and `values.png` (a full run took {took:.1f} s, start-up "
            f"included, the median of 3), killed with SIGKILL after a delay drawn uniformly "
            f"from 0 to 1.1 times that for half the kills and from 0.6 to 1.1 times for the "
            f"other half (the end of a run: writing and publishing); seed {args.seed}, Python "
            f"{platform.python_version()}, "
            f"{time.strftime('%Y-%m-%d')}. Old/new: the folder's manifest and every file it "
            "lists match one of the two complete results byte for byte; broken: anything "
            "else. In the shared folder a kill among the renames is broken until the next "
            "run into the folder finishes it (counted once finished). The user's file "
            + (
                "survived every kill."
                if not any(f["counts"]["user file lost"] for _, _, f in rows)
                else "was LOST in some kills."
            ),
            "",
            *lines,
        ]
        replace_section(
            ROOT / "benchmarks" / "README.md",
            "kill_publish",
            "\n".join([f"## {TITLE}", "", *body]),
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
