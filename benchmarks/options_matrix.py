"""Every documented ``hallsnap snap`` option on the real logs, on every marking of their maps.

Issue 17's "before" table: the gaps between markings of the same corridors and between
options of the same command.  Run from the repository root::

    python benchmarks/options_matrix.py                       # 3 logs x 4 markings x 7 options
    python benchmarks/options_matrix.py --logs aces --markings original,jittered \\
        --options default,open-end
    python benchmarks/options_matrix.py --readme              # ... and write benchmarks/README.md

For aces, intel and fr079 (``benchmarks/real_data.py``: each log trimmed to the last
odometry sample at or before its first ground-truth time) and each map in ``--markings``
(``original``: ``examples/<log>/map.json``; the others from ``benchmarks/data/remarked/``,
:mod:`remarked`), the command a user runs, ``hallsnap snap MAP ODOMETRY.csv ... --no-plot
--out DIR``, is run in-process through :func:`hallsnap.cli.main` (the trimmed log written
as a ``t,x,y,theta`` CSV), with each option of :data:`OPTIONS`:

- ``default``: ``--start-pose X,Y,DEG``, the first ground-truth pose;
- ``calibrate``, ``open-end``, ``no-excursions``, ``excursions``: the default and
  ``--calibrate``, ``--open-end``, ``--no-excursions`` or ``--excursions``;
- ``start-node``: ``--start NODE --heading DEG``, the map's node nearest the first
  ground-truth position, and the ground truth's heading there;
- ``start-auto``: ``--start auto`` (the start unknown).

Its ``path.csv`` is read back (:func:`hallsnap.io.read_path`) and scored at the
ground-truth keyframes as ``real_logs.py`` scores (its :func:`real_logs.score`): median
error, the share within 2 m of all keyframes and of those on corridors (within 1.5 m of a
hallway of the *original* map, so that every marking is scored on the same keyframes).
The time is the whole command's (wall clock, and this process's CPU time, which a busy
machine inflates less), the median of ``--repeat`` runs, after one untimed warm-up run
(the default command, which runs both searches, on the first log and marking: imports,
numba's cached search loops).
``summary.json`` says what the run did (excursions tried and kept, calibration accepted,
the start found).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hallsnap import HallwayMap
from hallsnap.cli import main as hallsnap_main
from hallsnap.io import read_path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import remarked  # next to this script
from readme_table import measured, replace_section
from real_data import DATA, LOGS, Log, load_log
from real_logs import Score, score

Argv = Callable[[Log, HallwayMap], list[str]]
SECTION = "options-matrix"
README = Path(__file__).resolve().parent / "README.md"


def start_pose(log: Log, _: HallwayMap) -> list[str]:
    """``--start-pose`` at the first ground-truth pose."""
    x, y, theta = log.gt[0, 1:4]
    return [f"--start-pose={x:.17g},{y:.17g},{np.degrees(theta):.17g}"]


def start_node(log: Log, hmap: HallwayMap) -> list[str]:
    """``--start`` at the node nearest the first ground-truth position, with its heading."""
    x, y, theta = log.gt[0, 1:4]
    node = int(np.argmin(np.hypot(hmap.xy_m[:, 0] - x, hmap.xy_m[:, 1] - y)))
    return ["--start", hmap.ids[node], f"--heading={np.degrees(theta):.17g}"]


def with_flag(flag: str) -> Argv:
    return lambda log, hmap: [*start_pose(log, hmap), flag]


OPTIONS: dict[str, Argv] = {
    "default": start_pose,
    "calibrate": with_flag("--calibrate"),
    "open-end": with_flag("--open-end"),
    "start-node": start_node,
    "start-auto": lambda log, hmap: ["--start", "auto"],
    "no-excursions": with_flag("--no-excursions"),
    "excursions": with_flag("--excursions"),
}


@dataclass(frozen=True, slots=True)
class Run:
    """One command on one map: its exit code, score, times and what it did."""

    log: str
    marking: str
    option: str
    argv: tuple[str, ...]
    code: int
    score: Score | None
    wall_s: float
    cpu_s: float
    did: str


def did(summary: dict[str, Any]) -> str:
    """What a run did, from its ``summary.json``: excursions, calibration, the start."""
    out = []
    auto = summary.get("excursions_auto")
    if auto and auto.get("tried"):
        share = 100 * (auto.get("off_map_fraction") or 0.0)
        out.append(f"auto: {share:.1f} % off, {'kept' if auto.get('taken') else 'not kept'}")
    elif auto:
        out.append("auto: not tried")
    elif summary.get("metric") == "excursions":
        out.append(f"{len(summary.get('excursions', []))} excursions")
    cal = summary.get("calibration")
    if cal is not None:
        out.append("calibration " + ("accepted" if cal.get("accepted") else "refused"))
    if "start" in summary and summary["start"].get("intersection") is not None:
        out.append(f"start {summary['start']['intersection']}")
    return "; ".join(out)


def run_one(
    log: Log, marking: str, option: str, odometry_csv: Path, work: Path, repeat: int
) -> Run:
    """``hallsnap snap`` with ``option`` on ``log``'s map as ``marking`` marks it."""
    map_path = remarked.path_of(log.name, marking)
    hmap = remarked.load_remarked(log.name, marking)
    out = work / f"{log.name}-{marking}-{option}"
    argv = ["snap", str(map_path), str(odometry_csv), *OPTIONS[option](log, hmap)]
    argv += ["--no-plot", "--out", str(out)]
    walls, cpus, code, err = [], [], 0, io.StringIO()
    for _ in range(repeat):
        err = io.StringIO()
        wall, cpu = time.perf_counter(), time.process_time()
        with contextlib.redirect_stdout(err), contextlib.redirect_stderr(err):
            code = cli(argv)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    wall_s, cpu_s = float(np.median(walls)), float(np.median(cpus))
    if code != 0:
        last = err.getvalue().strip().splitlines()[-1:] or [""]
        return Run(log.name, marking, option, tuple(argv), code, None, wall_s, cpu_s, last[0])
    path = read_path(out / "path.csv")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    s = score(log, path.t, path.x, path.y, wall_s)
    return Run(log.name, marking, option, tuple(argv), code, s, wall_s, cpu_s, did(summary))


def cli(argv: list[str]) -> int:
    """``hallsnap.cli.main``'s exit code, also where argparse exits (usage errors)."""
    try:
        return hallsnap_main(argv)
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else 2


def write_odometry(log: Log, folder: Path) -> Path:
    """The trimmed log as the ``t,x,y,theta`` CSV the command reads."""
    path = folder / f"{log.name}-odometry.csv"
    np.savetxt(path, log.raw, fmt="%.17g", delimiter=",", header="t,x,y,theta", comments="")
    return path


def cell(r: Run | None) -> str:
    if r is None:
        return ""
    if r.score is None:
        return f"exit {r.code}"
    return f"{100 * r.score.within_2m:.1f} / {100 * r.score.within_2m_corridor:.1f}"


def spread(runs: list[Run]) -> str:
    """Largest minus smallest share within 2 m (all keyframes) over the runs, in points."""
    v = [100 * r.score.within_2m for r in runs if r.score is not None]
    return f"{max(v) - min(v):.1f}" if len(v) > 1 else ""


def pivot(runs: list[Run], markings: list[str]) -> list[str]:
    """Per log and option: within 2 m on each marking, its spread, and the option's cost."""
    rows = [
        "| log | option | "
        + " | ".join(markings)
        + " | markings: max - min | option - default, worst marking |",
        "|---|---|" + "---:|" * (len(markings) + 2),
    ]
    at = {(r.log, r.marking, r.option): r for r in runs}
    for log in dict.fromkeys(r.log for r in runs):
        for option in dict.fromkeys(r.option for r in runs if r.log == log):
            line = [at.get((log, m, option)) for m in markings]
            cost = []
            for m in markings:
                a, b = at.get((log, m, option)), at.get((log, m, "default"))
                if a and b and a.score and b.score and option != "default":
                    cost.append(100 * (a.score.within_2m - b.score.within_2m))
            rows.append(
                f"| {log} | `{option}` | "
                + " | ".join(cell(r) for r in line)
                + f" | {spread([r for r in line if r])} | "
                + (f"{min(cost):+.1f}" if cost else "")
                + " |"
            )
    return rows


def details(runs: list[Run]) -> list[str]:
    rows = [
        "| log | marking | option | median | within 2 m | on corridors | wall | CPU "
        "| what it did |",
        "|---|---|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in runs:
        if r.score is None:
            rows.append(
                f"| {r.log} | {r.marking} | `{r.option}` | exit {r.code} | | | | | {r.did} |"
            )
            continue
        s = r.score
        rows.append(
            f"| {r.log} | {r.marking} | `{r.option}` | {s.median_m:.2f} m | "
            f"{100 * s.within_2m:.1f} % | {100 * s.within_2m_corridor:.1f} % | "
            f"{r.wall_s:.2f} s | {r.cpu_s:.2f} s | {r.did} |"
        )
    return rows


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", default=",".join(LOGS), help="comma-separated, of " + ",".join(LOGS))
    ap.add_argument("--markings", default=",".join(remarked.MARKINGS))
    ap.add_argument("--options", default=",".join(OPTIONS))
    ap.add_argument("--repeat", type=int, default=1, help="runs per cell (median time)")
    ap.add_argument("--data", type=Path, default=DATA, help="the real logs (intel, fr079)")
    ap.add_argument("--readme", action="store_true", help="write the tables into README.md")
    args = ap.parse_args(argv)
    for name, known in (
        ("logs", LOGS),
        ("markings", remarked.MARKINGS),
        ("options", tuple(OPTIONS)),
    ):
        chosen = [s for s in getattr(args, name).split(",") if s]
        if not chosen or set(chosen) - set(known):
            ap.error(f"--{name}: expected some of {', '.join(known)}, got {getattr(args, name)}")
        setattr(args, name, chosen)
    if args.repeat < 1:
        ap.error("--repeat: expected at least 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    runs = []
    with tempfile.TemporaryDirectory(prefix="hallsnap-matrix-") as tmp:
        work = Path(tmp)
        for name in args.logs:
            log = load_log(name, args.data)
            odometry = write_odometry(log, work)
            if name == args.logs[0]:  # warm-up, untimed: imports, numba's cached loops
                run_one(log, args.markings[0], "default", odometry, work, 1)
            for marking in args.markings:
                for option in args.options:
                    r = run_one(log, marking, option, odometry, work, args.repeat)
                    print(f"{name} {marking} {option}: {cell(r)} ({r.did})", file=sys.stderr)
                    runs.append(r)
    table = "\n".join([measured(), "", *pivot(runs, args.markings), "", *details(runs)])
    print(table)
    if args.readme:
        replace_section(README, SECTION, table)
    return 0 if all(r.code == 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
