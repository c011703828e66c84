"""Does ``hallsnap snap`` finish on every real log?  A smoke run over the six public logs.

Run from the repository root::

    python benchmarks/real_smoke.py [--map examples/aces/map.json]

Issue 5 asks that ``hallsnap snap`` finish with a result on each of the six real logs in
``../shared/data/real/`` (``mit-killian``, ``mit-csail`` and ``fr-clinic`` are held out:
no maps are marked for them and nothing is tuned on them, so they are snapped here onto
one of our own maps, which says nothing about accuracy; it only shows that the command
copes with their rates, clocks and formats).  Every log is run twice when it has a raw
CARMEN file, from the converted ``odometry.csv`` and from the raw log, each as
``hallsnap snap MAP LOG --start auto --no-plot`` in-process, and again from the map's first
intersection (``--start NODE``, every heading); both try excursions (from the start the
plain snap finds); the table gives the exit code, the time, the first line the command
printed and what it says of excursions.  A log whose raw format hallsnap does not read
(MRPT ``.rawlog``) must fail with exit code 2 and a one-line error.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

from hallsnap.cli import main as hallsnap_main
from hallsnap.io import read_map

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data" / "real"
LOGS = ("aces", "intel", "fr079", "mit-killian", "mit-csail", "fr-clinic")
RAW_PATTERNS = ("*.clf.bz2", "*.rawlog")


def inputs(name: str) -> list[Path]:
    """The converted CSV of a log and its raw files."""
    folder = DATA / name
    raw = sorted(p for pattern in RAW_PATTERNS for p in folder.glob(pattern))
    return [folder / "odometry.csv", *raw]


def run_once(map_path: Path, log: Path, out: Path, start: str) -> tuple[int, float, str]:
    """Exit code, seconds and the first printed line (or the error) of one in-process snap."""
    printed = io.StringIO()
    tic = time.perf_counter()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
        code = hallsnap_main(
            ["snap", str(map_path), str(log), "--start", start, "--no-plot", "--out", str(out)]
        )
    lines = printed.getvalue().strip().splitlines()
    auto = [ln for ln in lines if ln.startswith("excursions (auto)")]
    first = lines[0] if lines else ""
    return code, time.perf_counter() - tic, " ".join([first, *auto])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", type=Path, default=ROOT / "examples" / "aces" / "map.json")
    args = parser.parse_args(argv)
    first_node = read_map(args.map).ids[0]
    print("| log | input | start | exit | time | first line |\n|---|---|---|---:|---:|---|")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in LOGS:
            for k, log in enumerate(inputs(name)):
                for start in ("auto", first_node):  # unknown start; a node, every heading
                    out = Path(tmp) / f"{name}-{k}-{start}"
                    code, seconds, line = run_once(args.map, log, out, start)
                    expected = 2 if log.suffix == ".rawlog" else 0
                    bad += code != expected or "Traceback" in line
                    shown = line.replace("|", "/")[:160]
                    print(
                        f"| {name} | {log.name} | {start} | {code} | {seconds:.2f} s | {shown} |"
                    )
    print(f"\n{bad} unexpected result(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
