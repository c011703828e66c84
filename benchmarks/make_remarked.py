"""Write the re-marked development maps to ``benchmarks/data/remarked/`` and check them.

Run from the repository root::

    python benchmarks/make_remarked.py              # write the maps, check them, write the table
    python benchmarks/make_remarked.py --check      # only check the committed maps

For each of aces, intel and fr079 (``benchmarks/real_data.py``; the held-out logs are not
used) and each re-marking of :mod:`remarked` but the original: the map made from
``examples/<log>/map.json`` and the log's ground truth, written as hallsnap JSON, read back
with :func:`hallsnap.io.read_map`, and checked with ``hallsnap map check`` (in-process),
which must report no more problems of any kind than it does for the original map.  With
``--check`` the maps are made again and compared with the committed files (they must be
the same, node for node), and nothing is written.  The summary table goes to stdout and,
unless ``--check``, into ``benchmarks/data/remarked/README.md`` between its markers; its
last two columns are the segmentation thresholds ``snap_odometry`` derives from each map
(:func:`hallsnap.pipeline.turn_threshold_rad` and :func:`~hallsnap.pipeline.merge_length_m`).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from hallsnap import HallwayMap
from hallsnap.cli import main as hallsnap_main
from hallsnap.io import read_map, write_map_json
from hallsnap.pipeline import merge_length_m, turn_threshold_rad

sys.path.insert(0, str(Path(__file__).resolve().parent))
import remarked  # next to this script
from readme_table import replace_section
from real_data import DATA, LOGS, load_csv

SECTION = "remarked"


def map_check(path: Path) -> list[str]:
    """What ``hallsnap map check PATH`` prints: one line per problem."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = hallsnap_main(["map", "check", str(path)])
    if code not in (0, 1):
        raise RuntimeError(f"hallsnap map check {path}: exit {code}: {err.getvalue().strip()}")
    return out.getvalue().splitlines()


def kinds(problems: list[str]) -> Counter[str]:
    """Problems counted by kind: the message with its names and numbers left out."""
    kind = {"disconnected": "disconnected", "cross": "crossing", "long": "short", "apart": "close"}
    return Counter(next((v for k, v in kind.items() if k in p), p) for p in problems)


def worse(problems: list[str], original: list[str]) -> list[str]:
    """The kinds of problem ``problems`` has more of than ``original``."""
    have, had = kinds(problems), kinds(original)
    return sorted(k for k in have if have[k] > had[k])


def same_map(a: HallwayMap, b: HallwayMap) -> bool:
    """Same ids, positions (to 1e-9 m) and hallways."""
    return (
        a.ids == b.ids
        and np.allclose(a.xy_m, b.xy_m, rtol=0, atol=1e-9)
        and np.array_equal(a.hallways, b.hallways)
    )


def ground_truth(log: str, data: Path) -> np.ndarray:
    """The log's ground truth ``t, x, y, theta`` (ACES from ``tests/data``, as real_data)."""
    folder = remarked.HERE.parent / "tests" / "data" / "aces" if log == "aces" else data / log
    return load_csv(folder / "groundtruth.csv")


def make(log: str, marking: str, data: Path) -> HallwayMap:
    """One re-marking of ``log``'s example map."""
    hmap = read_map(remarked.path_of(log, "original"))
    return remarked.remark(hmap, ground_truth(log, data), marking, index=LOGS.index(log))


def summary_row(log: str, marking: str, hmap: HallwayMap, original: HallwayMap) -> str:
    bends = remarked.bends_deg(hmap, original)
    moved = np.hypot(*(hmap.xy_m[: len(original)] - original.xy_m).T).max()
    lengths = hmap.hallway_lengths_m()
    return (
        f"| {log} | {marking} | {len(hmap)} | {len(hmap.hallways)} | "
        f"{lengths.min():.2f} m | {bends.max() if bends.size else 0.0:.1f}° | {moved:.2f} m | "
        f"{np.degrees(turn_threshold_rad(hmap)):.1f}° | {merge_length_m(hmap):.2f} m |"
    )


def run(logs: list[str], data: Path, folder: Path, *, check_only: bool) -> tuple[list[str], int]:
    """Make (and unless ``check_only`` write) every re-marking; the table and an exit code."""
    rows = [
        "| log | marking | nodes | hallways | shortest hallway | largest bend at a new node "
        "| original nodes moved | turn threshold | merge length |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    failed = 0
    for log in logs:
        original_path = remarked.path_of(log, "original")
        original = read_map(original_path)
        before = map_check(original_path)
        rows.append(summary_row(log, "original", original, original))
        for marking in remarked.MARKINGS[1:]:
            hmap = make(log, marking, data)
            path = remarked.path_of(log, marking, folder)
            if not check_only:
                path.parent.mkdir(parents=True, exist_ok=True)
                write_map_json(path, hmap)
            problems = []
            if not path.is_file():
                problems.append("missing")
            elif not same_map(read_map(path), hmap):
                problems.append("differs from the map made now")
            else:
                problems += [f"map check: more {k}" for k in worse(map_check(path), before)]
            for p in problems:
                print(f"{path.name}: {p}", file=sys.stderr)
            failed += bool(problems)
            rows.append(summary_row(log, marking, hmap, original))
    return rows, failed


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", default=",".join(LOGS), help="comma-separated, of " + ",".join(LOGS))
    ap.add_argument("--data", type=Path, default=DATA, help="the real logs (intel, fr079)")
    ap.add_argument("--out", type=Path, default=remarked.FOLDER, help="where the maps go")
    ap.add_argument("--check", action="store_true", help="only check the committed maps")
    args = ap.parse_args(argv)
    args.logs = [s for s in args.logs.split(",") if s]
    if unknown := sorted(set(args.logs) - set(LOGS)):
        ap.error(f"--logs: unknown {', '.join(unknown)}; expected some of {', '.join(LOGS)}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    rows, failed = run(args.logs, args.data, args.out, check_only=args.check)
    table = "\n".join(rows)
    print(table)
    if not args.check and not failed and args.out == remarked.FOLDER:
        replace_section(remarked.FOLDER / "README.md", SECTION, table)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
