"""The ``hallsnap`` command line.

``hallsnap snap MAP ODOMETRY --start NODE`` snaps a log and writes its results into a
folder; ``hallsnap demo`` does the same on the bundled office floor and says whether it
found the known walk.  Errors in the input are one line on stderr and exit code 2; a
traceback only with ``--debug``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import sys
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from hallsnap import __version__, background
from hallsnap.errors import HallsnapError
from hallsnap.io.atomic import OutputSet
from hallsnap.io.maps import read_map
from hallsnap.io.odometry_csv import read_odometry_csv
from hallsnap.io.results import path_geojson, summary_dict, write_path_csv
from hallsnap.map import HallwayMap
from hallsnap.pipeline import PathMatch, snap_odometry
from hallsnap.snap import Method, MetricName, Start, start_at_node, start_at_pose

__all__ = ["main"]


def _number(text: str, what: str = "a number") -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected finite {what}, got {text!r}")
    return value


def _degrees(text: str) -> float:
    return _number(text, "degrees")


def _pose(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not np.isfinite(values).all():
        raise argparse.ArgumentTypeError(f"expected X,Y,DEG (three numbers), got {text!r}")
    return values[0], values[1], values[2]


def _positive(text: str) -> float:
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hallsnap", description="Snap odometry onto a map of straight hallways."
    )
    parser.add_argument("--version", action="version", version=f"hallsnap {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    # --debug is also accepted after the subcommand
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show tracebacks and debug logs",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    snap = sub.add_parser("snap", parents=[common], help="snap an odometry log onto a hallway map")
    snap.add_argument("map", type=Path, help="hallway map (hallsnap JSON or GeoJSON)")
    snap.add_argument("odometry", type=Path, help="odometry CSV (t,dm,dr or t,x,y,theta)")
    where = snap.add_mutually_exclusive_group(required=True)
    where.add_argument("--start", metavar="NODE", help="start intersection id")
    where.add_argument(
        "--start-pose",
        metavar="X,Y,DEG",
        type=_pose,
        help="start pose on a hallway (metres, degrees)",
    )
    snap.add_argument(
        "--heading",
        metavar="DEG",
        type=_degrees,
        help="heading at --start (default: try every hallway, keep the best)",
    )
    _add_snap_options(snap)
    snap.add_argument(
        "--out",
        type=Path,
        default=Path("hallsnap-out"),
        metavar="DIR",
        help="output folder (default: hallsnap-out)",
    )
    demo = sub.add_parser(
        "demo", parents=[common], help="run the whole job on the bundled office floor"
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=Path("hallsnap-demo"),
        metavar="DIR",
        help="output folder (default: hallsnap-demo)",
    )
    return parser


def _add_snap_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", choices=[m.value for m in Method], default=Method.GREEDY.value)
    p.add_argument(
        "--metric", choices=[m.value for m in MetricName], default=MetricName.RELATIVE.value
    )
    p.add_argument(
        "--straight-tolerance",
        type=_degrees,
        default=10.0,
        metavar="DEG",
        help="largest bend passed straight through (default 10)",
    )
    p.add_argument(
        "--window",
        type=_positive,
        default=1.5,
        metavar="S",
        help="turn detection window in seconds (default 1.5)",
    )
    p.add_argument(
        "--min-turn",
        type=_positive,
        default=None,
        metavar="DEG",
        help="rotation that counts as a turn (default: half the map's smallest turn, 23-46)",
    )
    p.add_argument(
        "--min-length",
        type=_positive,
        default=None,
        metavar="M",
        help="turns closer than this merge into one (default: 30%% of the shortest hallway)",
    )
    p.add_argument(
        "--open-end", action="store_true", help="the log may stop in the middle of a hallway"
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw report.png")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 demo mismatch, 2 bad input)."""
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="%(levelname)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return _demo(args) if args.command == "demo" else _snap(args)
    except HallsnapError as err:
        if args.debug:
            raise
        print(f"error: {err}", file=sys.stderr)
        return 2
    except Exception as err:
        if args.debug:
            raise
        print(
            f"error: internal error: {type(err).__name__}: {err} "
            "(run with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1


def _starts(hmap: HallwayMap, args: argparse.Namespace) -> tuple[Start, ...]:
    if args.start_pose is not None:
        if args.heading is not None:
            raise HallsnapError("--heading goes with --start; --start-pose carries its own")
        x, y, deg = args.start_pose
        return start_at_pose(hmap, x, y, float(np.radians(deg)))
    heading = None if args.heading is None else float(np.radians(args.heading))
    return start_at_node(hmap, args.start, heading)


def _run(
    hmap: HallwayMap, odometry_path: Path, starts: Sequence[Start], args: argparse.Namespace
) -> PathMatch:
    odometry = read_odometry_csv(odometry_path)
    return snap_odometry(
        hmap,
        odometry,
        starts,
        method=args.method,
        metric=args.metric,
        straight_tolerance_deg=args.straight_tolerance,
        window_s=args.window,
        min_turn_rad=None if args.min_turn is None else float(np.radians(args.min_turn)),
        min_length_m=args.min_length,
        open_end=args.open_end,
    )


def _snap(args: argparse.Namespace) -> int:
    hmap = read_map(args.map)
    match = _run(hmap, args.odometry, _starts(hmap, args), args)
    written = _write_outputs(args.out, hmap, match, plot=not args.no_plot)
    print(_describe(hmap, match, written))
    return 0


def _write_outputs(out: Path, hmap: HallwayMap, match: PathMatch, *, plot: bool) -> list[Path]:
    with OutputSet(out) as files:
        wait = _start_report(files, hmap, match) if plot else None
        summary = summary_dict(hmap, match.result)
        files.path("summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        write_path_csv(files.path("path.csv"), match.path)
        geo = path_geojson(hmap, match.result, match.path)
        files.path("path.geojson").write_text(json.dumps(geo) + "\n")
        if wait is not None:
            wait()
    return files.written


def _start_report(
    files: OutputSet, hmap: HallwayMap, match: PathMatch
) -> Callable[[], None] | None:
    """Start drawing report.png while the rest is written; without matplotlib, warn."""
    if importlib.util.find_spec("matplotlib") is None:
        print(
            "warning: no report.png: it needs matplotlib: pip install 'hallsnap[plot]'",
            file=sys.stderr,
        )
        return None
    from hallsnap import plot

    return background.start(plot.save_report, files.path("report.png"), hmap, match)


def _describe(hmap: HallwayMap, match: PathMatch, written: Sequence[Path]) -> str:
    r = match.result
    ids = [hmap.ids[i] for i in r.intersections]
    route = " > ".join(ids if len(ids) <= 16 else [*ids[:8], "...", *ids[-7:]])
    motion = np.median([abs(s.motion_error) for s in r.segments]) * 100
    rotation = np.degrees(np.median([abs(s.rotation_error_rad) for s in r.segments]))
    folder = written[0].parent if written else Path()
    return "\n".join(
        [
            f"snapped {len(match.odometry)} samples ({match.odometry.duration_s:.0f} s) in "
            f"{len(r.segments)} segments onto {hmap.name or 'the map'} ({r.method}, {r.metric})",
            f"path: {route}",
            f"score {r.score:.3f}; median correction: motion {motion:.1f} %, "
            f"rotation {rotation:.1f} deg",
            f"wrote {', '.join(sorted(p.name for p in written))} in {folder}/",
        ]
    )


def _demo(args: argparse.Namespace) -> int:
    data = resources.files("hallsnap") / "data"
    with resources.as_file(data / "office.json") as map_path:
        hmap = read_map(map_path)
    truth = json.loads((data / "demo_truth.json").read_text())
    starts = start_at_node(hmap, truth["start"], float(np.radians(truth["heading_deg"])))
    ns = argparse.Namespace(
        method="greedy",
        metric="relative",
        straight_tolerance=10.0,
        window=1.5,
        min_turn=None,
        min_length=None,
        open_end=False,
    )
    with resources.as_file(data / "demo_odometry.csv") as odo_path:
        match = _run(hmap, odo_path, starts, ns)
    written = _write_outputs(args.out, hmap, match, plot=True)
    print(_describe(hmap, match, written))
    found = [hmap.ids[i] for i in match.result.intersections]
    if found == truth["intersections"]:
        print(f"the path found is the known walk ({len(found)} intersections)")
        return 0
    print("the path found differs from the known walk", file=sys.stderr)
    return 1
