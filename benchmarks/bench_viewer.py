"""The interactive viewer on a day-long log: its time, its size, what it draws.

The log is ``bench_snap.py``'s 2,000,000-sample day on the office map (generated and
cached by it), snapped with ``hallsnap.snap_odometry``; then ``report.html`` is made from
the snap as ``hallsnap snap`` makes it (``run_view_of`` + ``write_report_html``), 3
times.  Printed: the best and median time, the file's size and how much of it is
Plotly's own script, and the points each line of the page is drawn with.  Also the
confidence of the start ``--start auto`` finds on the demo log and the real ACES log
(``../shared/data/real/aces``), over 5 and over 20 paths
(``hallsnap.cli.ranking.START_PATHS``).

Run from the repository root::

    python benchmarks/bench_viewer.py [--samples N] [--repeat R]
"""

from __future__ import annotations

import argparse
import base64
import io
import statistics
import time
from contextlib import redirect_stdout
from importlib import resources
from pathlib import Path

import numpy as np
from bench_snap import WORK, generate  # the day-long log, cached

from hallsnap import snap_odometry, start_at_node
from hallsnap.cli import main as cli_main
from hallsnap.io import read_map, read_odometry_csv
from hallsnap.io.results import summary_dict
from hallsnap.view_run import run_view_of
from hallsnap.viewer import report_figure, write_report_html


def _office() -> Path:
    with resources.as_file(resources.files("hallsnap") / "data" / "office.json") as p:
        return Path(p)


def viewer_figures(samples: int, repeat: int) -> None:
    csv_path, meta = generate(samples, 0)
    hmap = read_map(_office())
    odo = read_odometry_csv(csv_path)
    start = start_at_node(hmap, meta["start"], float(np.radians(meta["heading_deg"])))
    match = snap_odometry(hmap, odo, start)
    summary = summary_dict(match)
    out = WORK / "report.html"
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        write_report_html(out, run_view_of(hmap, match, summary))
        times.append(time.perf_counter() - t0)
    import plotly.offline

    script = len(plotly.offline.get_plotlyjs())
    size = out.stat().st_size
    fig = report_figure(run_view_of(hmap, match, summary))
    drawn = {t["name"]: _points(t["x"]) for t in fig["data"] if _points(t.get("x", [])) > 100}
    print(f"{len(odo):,} samples, {len(summary['segments']):,} segments")
    print(f"report.html: best {min(times):.2f} s, median {statistics.median(times):.2f} s")
    print(f"size {size / 1e6:.2f} MB, of which Plotly's script {script / 1e6:.2f} MB")
    for name, n in drawn.items():
        print(f"  {name}: {n:,} points")


def _points(values: object) -> int:
    """How many values a trace's array holds (Plotly writes numpy arrays as base64)."""
    if isinstance(values, dict):
        return len(base64.b64decode(values["bdata"])) // np.dtype(values["dtype"]).itemsize
    return len(values)  # type: ignore[arg-type]


ROOT = Path(__file__).resolve().parent.parent
ACES = (ROOT / "examples/aces/map.json", ROOT.parent / "shared/data/real/aces/aces.clf.bz2")


def start_confidence(map_file: Path, log: Path, paths: int) -> str:
    argv = ["snap", str(map_file), str(log), "--start", "auto", "--alternatives", str(paths)]
    buffer = io.StringIO()
    with redirect_stdout(buffer):
        cli_main([*argv, "--no-plot", "--out", str(WORK / f"auto{paths}")])
    return next(line for line in buffer.getvalue().splitlines() if line.startswith("start"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    viewer_figures(args.samples, args.repeat)
    data = resources.files("hallsnap") / "data"
    with resources.as_file(data) as folder:
        logs = {"demo": (folder / "office.json", folder / "demo_odometry.csv"), "aces": ACES}
        for name, (map_file, log) in logs.items():
            for paths in (5, 20):
                line = start_confidence(Path(map_file), Path(log), paths)
                print(f"{name}, --start auto over {paths} paths: {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
