"""The ``hallsnap`` command line.

``hallsnap snap MAP ODOMETRY --start NODE`` snaps a log and writes its results into a
folder; ``hallsnap demo`` does the same on the bundled office floor and says whether it
found the known walk.  Errors in the input are one line on stderr and exit code 2; a
traceback only with ``--debug``.
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
import json
import logging
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap import __version__
from hallsnap.calibrate import Calibrated, Estimate, calibrate
from hallsnap.errors import HallsnapError
from hallsnap.evaluate import evaluate
from hallsnap.io.atomic import OutputSet, check_readable
from hallsnap.io.formats import OdometryFormat, read_odometry, read_poses
from hallsnap.io.maps import read_map
from hallsnap.io.odometry_csv import write_odometry_csv
from hallsnap.io.poses import Poses
from hallsnap.io.readings import Readings, column_values, located_count, read_readings_csv
from hallsnap.io.results import read_path
from hallsnap.io.tum import write_path_tum
from hallsnap.locate import hallway_profile
from hallsnap.map import HallwayMap
from hallsnap.map_cli import add_map_commands, run_map
from hallsnap.noise import NoiseEstimate, estimate_noise, noise_of
from hallsnap.outputs import (
    LOCATE_FILES,
    SNAP_FILES,
    Corrections,
    LocatedReadings,
    write_located,
    write_noise,
    write_snap,
)
from hallsnap.pipeline import PathMatch, snap_odometry
from hallsnap.search import (
    Method,
    MetricName,
    Start,
    alternatives,
    start_at_node,
    start_at_pose,
)
from hallsnap.simulate import OdometryNoise, random_walk, simulate_walk, walk_headings
from hallsnap.study import CellSummary, Level, method_names, run_study, summarise, value_range

__all__ = ["main"]

DEMO_MISMATCH = 3
BUNDLED = ("office", "grid8", "corridors")
NOISE_OPTIONS = (
    ("motion-scale", 1.0, "logged motion per true metre"),
    ("turn-scale-left", 1.0, "logged rotation per true radian, left turns"),
    ("turn-scale-right", 1.0, "logged rotation per true radian, right turns"),
    ("gyro-bias", 0.0, "rotation added every second, rad/s"),
    ("motion-noise", 0.0, "per-sample motion noise, a fraction"),
    ("rotation-noise", 0.0, "per-sample rotation noise, rad"),
    ("wobble", 0.0, "amplitude of a slow heading sway, rad"),
    ("stop-probability", 0.0, "chance of a 5 s stop halfway along each hallway"),
)
AUTO = "auto"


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


def _tolerance(text: str) -> float:
    value = _degrees(text)
    if not 0 <= value < 90:
        raise argparse.ArgumentTypeError(f"expected degrees in [0, 90), got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _at_least_one(text: str) -> int:
    value = _count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {text!r}")
    return value


def _fraction(text: str) -> float:
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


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
    snap.add_argument(
        "odometry",
        type=Path,
        help="odometry: CSV (t,dm,dr or t,x,y,theta), TUM, CARMEN log, ROS bag",
    )
    _add_format_options(snap)
    snap.add_argument(
        "--save-as",
        action="append",
        choices=["tum"],
        default=[],
        help="also write the path as TUM (path.tum, for evo_ape tum ...)",
    )
    where = snap.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--start",
        metavar="NODE",
        help="start intersection id, or auto: search every intersection and "
        "heading (global localisation)",
    )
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
        "--readings",
        type=Path,
        metavar="CSV",
        help="also locate these timestamped readings (see hallsnap locate)",
    )
    _add_readings_options(snap)
    _add_out(snap, "hallsnap-out")
    locate = sub.add_parser(
        "locate", parents=[common], help="put timestamped readings on a snapped path"
    )
    locate.add_argument(
        "path", type=Path, help="path.csv of a snap (path.geojson beside it helps)"
    )
    locate.add_argument("readings", type=Path, help="readings CSV with a time column")
    locate.add_argument(
        "--map",
        type=Path,
        metavar="MAP",
        help="the hallway map (default: the one in summary.json beside PATH)",
    )
    _add_readings_options(locate)
    _add_out(locate, "hallsnap-out")
    demo = sub.add_parser(
        "demo", parents=[common], help="run the whole job on the bundled office floor"
    )
    _add_out(demo, "hallsnap-demo")
    _add_study_commands(sub, common)
    add_map_commands(sub, common)
    ev = sub.add_parser(
        "evaluate", parents=[common], help="compare a snapped path with ground truth"
    )
    ev.add_argument("path", type=Path, help="the snapped path (path.csv, or TUM)")
    ev.add_argument(
        "groundtruth",
        type=Path,
        help="ground truth poses (CSV t,x,y,theta, TUM, CARMEN or a ROS bag)",
    )
    ev.add_argument(
        "--max-error",
        type=_positive,
        default=2.0,
        metavar="M",
        help="the error that counts as a hit (default 2 m)",
    )
    ev.add_argument(
        "--odometry",
        type=Path,
        metavar="FILE",
        help="also evaluate plain dead reckoning of this log from the same start",
    )
    _add_format_options(ev, "odometry-")
    ev.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="where evaluation.json and evaluation.png go (default: PATH's folder)",
    )
    noise = sub.add_parser(
        "noise", parents=[common], help="draw the corrections of a finished run (noise.png)"
    )
    noise.add_argument(
        "run", type=Path, help="the output folder of hallsnap snap (or its summary.json)"
    )
    return parser


def _add_study_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    sim = sub.add_parser(
        "simulate",
        parents=[common],
        help="a random walk on a map and the odometry a device would log",
    )
    sim.add_argument("map", help="hallway map file, or a bundled one: " + ", ".join(BUNDLED))
    sim.add_argument(
        "--walk-length",
        type=_at_least_one,
        default=20,
        metavar="N",
        help="hallways in the walk (default 20)",
    )
    sim.add_argument("--seed", type=_count, default=0, metavar="S")
    sim.add_argument("--start", metavar="NODE", help="first intersection (default: random)")
    sim.add_argument("--u-turns", action="store_true", help="allow U-turns off dead ends")
    sim.add_argument("--rate", type=_positive, default=20.0, metavar="HZ")
    sim.add_argument(
        "--alpha",
        type=_fraction,
        default=0.0,
        metavar="A",
        help="the paper's motion noise: each hallway's length x (1 +- A)",
    )
    sim.add_argument(
        "--beta",
        type=_fraction,
        default=0.0,
        metavar="B",
        help="the paper's rotation noise: each turn +- B rad",
    )
    for name, default, text in NOISE_OPTIONS:
        # scales > 0; a bias either way; spreads and probabilities >= 0
        kind = _positive if "scale" in name else _number if "bias" in name else _fraction
        sim.add_argument(f"--{name}", type=kind, default=default, metavar="X", help=text)
    _add_out(sim, "hallsnap-sim")
    study = sub.add_parser(
        "study",
        parents=[common],
        help="success rates of the searches under noise (the paper's Fig. 4)",
    )
    study.add_argument("map", help="hallway map file, or a bundled one: " + ", ".join(BUNDLED))
    study.add_argument(
        "--alpha",
        default="0:0.5:0.1",
        metavar="START:STOP:STEP",
        help="motion noise values (default 0:0.5:0.1)",
    )
    study.add_argument(
        "--beta",
        default="0:1:0.2",
        metavar="START:STOP:STEP",
        help="rotation noise values, rad (default 0:1:0.2)",
    )
    study.add_argument("--iterations", type=_at_least_one, default=100, metavar="N")
    study.add_argument(
        "--methods",
        default="greedy,beam,global",
        metavar="M,M,...",
        help="search methods to compare, each optionally with its metric: "
        "greedy,beam,global:gaussian (a method alone uses the paper's "
        "relative metric)",
    )
    study.add_argument("--level", choices=[lv.value for lv in Level], default=Level.SEGMENTS.value)
    study.add_argument("--walk-length", type=_at_least_one, default=20, metavar="N")
    study.add_argument("--seed", type=_count, default=0, metavar="S")
    study.add_argument(
        "--workers", type=_count, default=0, metavar="N", help="processes (default: every core)"
    )
    _add_out(study, "hallsnap-study")


def _add_format_options(p: argparse.ArgumentParser, prefix: str = "") -> None:
    p.add_argument(
        f"--{prefix}format",
        choices=[f.value for f in OdometryFormat],
        help="the odometry file's format (default: told by name and content)",
    )
    p.add_argument(
        f"--{prefix}topic",
        metavar="TOPIC",
        help="the nav_msgs/Odometry topic of a ROS bag (default: its only one)",
    )


def _add_out(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--out",
        type=Path,
        default=Path(default),
        metavar="DIR",
        help=f"output folder (default: {default})",
    )


def _add_readings_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--time-column",
        default="t",
        metavar="NAME",
        help="the readings' time column, seconds on the odometry clock (default t)",
    )
    p.add_argument(
        "--value", metavar="COLUMN", help="draw this column along the hallways (values.png)"
    )
    p.add_argument("--units", metavar="TEXT", help="units of --value, for the colour bar")


def _add_snap_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--method",
        choices=[m.value for m in Method],
        default=Method.GLOBAL.value,
        help="greedy: the paper's search; beam: keep --beam-width guesses; "
        "global: the best total cost over all walks (default)",
    )
    p.add_argument(
        "--beam-width",
        type=_at_least_one,
        default=5,
        metavar="K",
        help="partial paths kept by --method beam (default 5)",
    )
    p.add_argument(
        "--alternatives",
        type=_count,
        default=0,
        metavar="N",
        help="also list the N best distinct paths with a confidence in summary.json",
    )
    p.add_argument(
        "--metric",
        choices=[m.value for m in MetricName],
        default=None,
        help="relative: the paper's similarity (default for greedy); gaussian: "
        "squared errors, the default for beam and global; distance",
    )
    p.add_argument(
        "--straight-tolerance",
        type=_tolerance,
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
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="estimate the odometry's motion scale, turn scales and heading drift, "
        "correct them and snap again until they settle",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    0: done; 1: an internal error (a bug: please report it); 2: bad input or usage;
    3: the demo did not find its known walk.
    """
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="%(levelname)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        commands = {
            "snap": _snap,
            "locate": _locate,
            "demo": _demo,
            "noise": _noise,
            "evaluate": _evaluate,
            "simulate": _simulate,
            "study": _study,
            "map": run_map,
        }
        return commands[args.command](args)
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


def _starts(hmap: HallwayMap, args: argparse.Namespace) -> tuple[Start, ...] | None:
    """The starts to try; ``None`` for ``--start auto`` (unless a node is called auto)."""
    if args.start == AUTO and AUTO not in hmap.ids:
        if args.heading is not None:
            raise HallsnapError("--heading needs a known --start, not auto")
        return None
    if args.start_pose is not None:
        if args.heading is not None:
            raise HallsnapError("--heading goes with --start; --start-pose carries its own")
        x, y, deg = args.start_pose
        return start_at_pose(hmap, x, y, float(np.radians(deg)))
    heading = None if args.heading is None else float(np.radians(args.heading))
    return start_at_node(hmap, args.start, heading)


def _run(
    hmap: HallwayMap,
    odometry_path: Path,
    starts: Sequence[Start] | None,
    args: argparse.Namespace,
) -> tuple[PathMatch, Calibrated | None]:
    """Snap the log, and with ``--calibrate`` correct its systematic errors and snap again."""
    odometry = read_odometry(
        odometry_path, format=getattr(args, "format", None), topic=getattr(args, "topic", None)
    )
    if not np.any(odometry.dm):
        raise HallsnapError(f"{odometry_path}: no forward motion in the log; nothing to snap")
    snapper = functools.partial(
        snap_odometry,
        hmap,
        starts=starts,
        method=args.method,
        metric=args.metric,
        straight_tolerance_deg=args.straight_tolerance,
        window_s=args.window,
        min_turn_rad=None if args.min_turn is None else float(np.radians(args.min_turn)),
        min_length_m=args.min_length,
        open_end=args.open_end,
        beam_width=max(1, args.beam_width),
    )
    if not getattr(args, "calibrate", False):
        return snapper(odometry), None
    calibrated = calibrate(odometry, snapper)
    return calibrated.match, calibrated


def _snap(args: argparse.Namespace) -> int:
    done = _snap_and_write(args)
    _print_snap(done, args.units)
    return 0


@dataclass(frozen=True, slots=True, eq=False)
class _SnapRun:
    hmap: HallwayMap
    match: PathMatch
    calibrated: Calibrated | None
    found: LocatedReadings | None
    files: OutputSet


def _snap_and_write(args: argparse.Namespace) -> _SnapRun:
    """Read every input (so that bad input writes nothing), snap, write the outputs."""
    hmap = _load_map(args.map)
    starts = _starts(hmap, args)
    readings = _read_readings(args) if args.readings is not None else None
    match, calibrated = _run(hmap, args.odometry, starts, args)
    ranked = []
    if args.alternatives:
        ranked = alternatives(
            hmap,
            match.segments,
            starts,
            args.alternatives,
            metric=match.result.metric,  # ranked by the cost the path itself was found by
            straight_tolerance_deg=args.straight_tolerance,
            open_end=args.open_end,
            beam_width=max(20, 4 * args.alternatives, args.beam_width),
        )
    with OutputSet(args.out, owns=SNAP_FILES + LOCATE_FILES) as files:
        write_snap(
            files,
            hmap,
            match,
            args.map,
            plot=not args.no_plot,
            calibrated=calibrated,
            ranked=ranked,
        )
        if "tum" in args.save_as:
            write_path_tum(files.path("path.tum"), match.path)
        found = None
        if readings is not None:
            found = write_located(
                files, hmap, match.path, readings, value=args.value, units=args.units
            )
    return _SnapRun(hmap, match, calibrated, found, files)


def _print_snap(done: _SnapRun, units: str | None) -> None:
    print(_describe(done.hmap, done.match))
    print(_describe_noise(noise_of(done.match.result)))
    if done.calibrated is not None:
        print(_describe_calibration(done.hmap, done.calibrated))
    if done.found is not None:
        print(_describe_located(done.hmap, done.found, units))
    print(_wrote(done.files))


def _evaluate(args: argparse.Namespace) -> int:
    truth = read_poses(args.groundtruth)
    path = read_poses(args.path)
    found = {
        "snapped": evaluate(
            path.t, path.x, path.y, truth.t, truth.x, truth.y, max_error_m=args.max_error
        )
    }
    if args.odometry is not None:
        odometry = read_odometry(
            args.odometry, format=args.odometry_format, topic=args.odometry_topic
        )
        x0, y0, heading = _start_pose(args.path, path)
        x, y, _ = odometry.dead_reckon(x0, y0, heading)
        found["dead reckoning"] = evaluate(
            odometry.t, x, y, truth.t, truth.x, truth.y, max_error_m=args.max_error
        )
    out = args.out if args.out is not None else args.path.parent
    with OutputSet(out) as files:
        document = {k: v.as_dict() for k, v in found.items()}
        files.path("evaluation.json").write_text(json.dumps(document, indent=1) + "\n")
        if _plots_available():
            from hallsnap import plot_eval

            plot_eval.save_evaluation(files.path("evaluation.png"), found)
    for name, e in found.items():
        print(
            f"{name}: median {e.median_m:.2f} m, 90 % within {e.p90_m:.2f} m; within 2 m "
            f"{100 * e.within_2m:.0f} %, within 5 m {100 * e.within_5m:.0f} %, within "
            f"{e.max_error_m:g} m {100 * e.within_max:.0f} %; coverage {100 * e.coverage:.0f} %"
        )
    print(_wrote(files))
    return 0


def _plots_available() -> bool:
    if importlib.util.find_spec("matplotlib") is not None:
        return True
    print(
        "warning: no evaluation.png: it needs matplotlib: pip install 'hallsnap[plot]'",
        file=sys.stderr,
    )
    return False


def _start_pose(path_file: Path, path: Poses) -> tuple[float, float, float]:
    """The start a snap used (its summary.json), else the path's first pose."""
    summary = path_file.with_name("summary.json")
    if summary.is_file():
        try:
            start = json.loads(summary.read_text(encoding="utf-8"))["start"]
            return float(start["x"]), float(start["y"]), float(np.radians(start["heading_deg"]))
        except (ValueError, KeyError, TypeError):
            pass
    return float(path.x[0]), float(path.y[0]), float(path.theta[0])


def _load_map(text: str | Path) -> HallwayMap:
    """A map file, or one of the bundled maps by name."""
    name = str(text)
    if name in BUNDLED and not Path(name).exists():
        with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
            return read_map(p)
    return read_map(Path(name))


def _simulate(args: argparse.Namespace) -> int:
    hmap = _load_map(args.map)
    rng = np.random.default_rng(args.seed)
    walk = random_walk(
        hmap, max(1, args.walk_length), rng=rng, start=args.start, allow_u_turns=args.u_turns
    )
    n = len(walk) - 1
    noise = OdometryNoise(
        motion_scale=args.motion_scale,
        turn_scale_left=args.turn_scale_left,
        turn_scale_right=args.turn_scale_right,
        gyro_bias_rad_s=args.gyro_bias,
        motion_noise=args.motion_noise,
        rotation_noise_rad=args.rotation_noise,
        wobble_rad=args.wobble,
    )
    simulated = simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        rate_hz=args.rate,
        speed_mps=1.1,
        speed_variation=0.2,
        stop_probability=args.stop_probability,
        motion_errors=rng.uniform(-args.alpha, args.alpha, n),
        turn_errors_rad=rng.uniform(-args.beta, args.beta, n),
    )
    heading = float(np.degrees(walk_headings(hmap, walk)[0]))
    truth = {
        "map": hmap.name,
        "intersections": [hmap.ids[i] for i in walk],
        "start": hmap.ids[walk[0]],
        "heading_deg": heading,
        "seed": args.seed,
        "rate_hz": args.rate,
        "alpha": args.alpha,
        "beta": args.beta,
        "noise": {k: getattr(noise, k) for k in noise.__dataclass_fields__},
    }
    with OutputSet(args.out) as files:
        write_odometry_csv(files.path("odometry.csv"), simulated.odometry)
        files.path("truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    print(
        f"simulated {n} hallways from {hmap.ids[walk[0]]} (heading {heading:.0f} deg): "
        f"{len(simulated.odometry)} samples, {simulated.odometry.duration_s:.0f} s"
    )
    print(
        f"snap it with: hallsnap snap {args.map} {args.out / 'odometry.csv'} --start "
        f"{hmap.ids[walk[0]]} --heading {heading:.6g}"
    )
    print(_wrote(files))
    return 0


def _study(args: argparse.Namespace) -> int:
    hmap = _load_map(args.map)
    alphas = value_range(args.alpha, "--alpha")
    betas = value_range(args.beta, "--beta")
    methods = method_names(args.methods)
    cells = alphas.size * betas.size
    bar = _progress(cells, f"study of {hmap.name or args.map}")
    trials = run_study(
        hmap,
        alphas.tolist(),
        betas.tolist(),
        max(1, args.iterations),
        methods,
        level=Level(args.level),
        seed=args.seed,
        walk_length=max(1, args.walk_length),
        workers=args.workers or None,
        progress=bar,
    )
    summary = summarise(trials)
    tables = {m: _table(summary, alphas, betas, m, "success_rate") for m in methods}
    ceiling = _table(summary, alphas, betas, methods[0], "ceiling")
    with OutputSet(args.out) as files:
        _write_rows(
            files.path("results.csv"),
            ["alpha", "beta", "iteration", "method", "success", "time_s", "consistent_walks"],
            [
                [t.alpha, t.beta, t.iteration, t.method, int(t.success), t.time_s, t.consistent]
                for t in trials
            ],
        )
        _write_rows(
            files.path("summary.csv"),
            ["alpha", "beta", "method", "success_rate", "mean_time_s", "ceiling", "trials"],
            [
                [c.alpha, c.beta, c.method, c.success_rate, c.mean_time_s, c.ceiling, c.trials]
                for c in summary
            ],
        )
        if _plots_available():
            from hallsnap import plot

            plot.save_study(
                files.path("study.png"),
                alphas,
                betas,
                tables,
                ceiling,
                title=f"{hmap.name}: {args.level} level, "
                f"{args.iterations} walks of {args.walk_length} per cell",
            )
    for name, table in [*tables.items(), ("ceiling", ceiling)]:
        print(_markdown(name, alphas, betas, table))
    print(_wrote(files))
    return 0


def _progress(total: int, label: str) -> Callable[[int], None]:
    """A progress bar on stderr (tqdm); the study calls it with the cells done."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="cell", file=sys.stderr, leave=False)

    def update(done: int) -> None:
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _table(
    summary: Sequence[CellSummary],
    alphas: NDArray[np.float64],
    betas: NDArray[np.float64],
    method: str,
    field: str,
) -> NDArray[np.float64]:
    out = np.full((alphas.size, betas.size), np.nan)
    index_a = {round(float(a), 9): i for i, a in enumerate(alphas)}
    index_b = {round(float(b), 9): j for j, b in enumerate(betas)}
    for c in summary:
        if c.method == method:
            out[index_a[round(c.alpha, 9)], index_b[round(c.beta, 9)]] = getattr(c, field)
    return out


def _markdown(
    name: str, alphas: NDArray[np.float64], betas: NDArray[np.float64], table: NDArray[np.float64]
) -> str:
    head = f"{name} (success %) | " + " | ".join(f"beta {b:.2g}" for b in betas)
    rule = "|".join(["---"] + ["---:"] * betas.size)
    rows = [
        f"alpha {a:.2g} | " + " | ".join(f"{100 * v:.0f}" for v in row)
        for a, row in zip(alphas, table, strict=True)
    ]
    return "\n".join([head, rule, *rows, ""])


def _write_rows(path: Path, header: list[str], rows: list[list[object]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _noise(args: argparse.Namespace) -> int:
    summary_path = args.run / "summary.json" if args.run.is_dir() else args.run
    check_readable(summary_path, "summary")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise HallsnapError(f"{summary_path}: expected hallsnap's summary.json: {err}") from err
    corrections = Corrections.from_summary(summary, str(summary_path))
    noise = estimate_noise(corrections.motion_error, corrections.rotation_error_rad)
    print(_describe_noise(noise))
    with OutputSet(summary_path.parent) as files:
        write_noise(
            files, corrections, title=f"corrections each snap needed: {summary.get('map', '')}"
        )
    print(_wrote(files))
    return 0


def _describe_noise(noise: NoiseEstimate) -> str:
    m, r = noise.motion, noise.rotation
    text = (
        f"noise: motion median {100 * m.median:+.1f} % (MAD {100 * m.mad:.1f} %, 90 % "
        f"within {100 * m.p90_abs:.1f} %, max {100 * m.max_abs:.1f} %); rotation median "
        f"{np.degrees(r.median):+.1f} deg (MAD {np.degrees(r.mad):.1f}, 90 % within "
        f"{np.degrees(r.p90_abs):.1f}, max {np.degrees(r.max_abs):.1f} deg)"
    )
    if not noise.doubtful:
        return text + "; no doubtful snaps"
    lines = [text + f"; {len(noise.doubtful)} doubtful snap(s):"]
    lines += [f"  segment {d.segment}: {d.reason}" for d in noise.doubtful[:10]]
    if len(noise.doubtful) > 10:
        lines.append(f"  ... and {len(noise.doubtful) - 10} more in summary.json")
    return "\n".join(lines)


def _describe_calibration(hmap: HallwayMap, calibrated: Calibrated) -> str:
    c = calibrated.calibration

    def show(e: Estimate, scale: float = 1.0, digits: int = 3) -> str:
        return f"{e.value * scale:.{digits}f} +- {e.stderr * scale:.{digits}f}"

    before, after = calibrated.first.result, calibrated.match.result
    changed = "changed" if before.intersections != after.intersections else "unchanged"
    return (
        f"calibration ({len(calibrated.history) - 1} rounds): motion scale "
        f"{show(c.motion_scale)}, turn scale left {show(c.turn_scale_left)} right "
        f"{show(c.turn_scale_right)}, heading drift "
        f"{show(c.drift_rad_s, float(np.degrees(60.0)), 2)} deg/min; score "
        f"{before.score:.3f} -> {after.score:.3f}, path {changed}"
    )


def _locate(args: argparse.Namespace) -> int:
    path = read_path(args.path)
    hmap = read_map(args.map if args.map is not None else _map_of(args.path))
    readings = _read_readings(args)
    with OutputSet(args.out, owns=LOCATE_FILES) as files:
        found = write_located(files, hmap, path, readings, value=args.value, units=args.units)
    print(_describe_located(hmap, found, args.units))
    print(_wrote(files))
    return 0


def _read_readings(args: argparse.Namespace) -> Readings:
    """Read (and check) the readings before anything is written."""
    readings = read_readings_csv(args.readings, time_column=args.time_column)
    if args.value is not None:
        column_values(readings, args.value)
    return readings


def _map_of(path_csv: Path) -> Path:
    """The map a snap used, from the summary.json beside its path.csv."""
    summary = Path(path_csv).with_name("summary.json")
    try:
        return Path(json.loads(summary.read_text(encoding="utf-8"))["map_file"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise HallsnapError(
            f"{summary}: cannot tell which map {path_csv} was snapped onto; give --map MAP"
        ) from err


def _wrote(files: OutputSet) -> str:
    return f"wrote {', '.join(sorted(p.name for p in files.written))} in {files.folder}/"


def _describe(hmap: HallwayMap, match: PathMatch) -> str:
    r = match.result
    ids = [hmap.ids[i] for i in r.intersections]
    route = " > ".join(ids if len(ids) <= 16 else [*ids[:8], "...", *ids[-7:]])
    motion = np.median([abs(s.motion_error) for s in r.segments]) * 100
    rotation = np.degrees(np.median([abs(s.rotation_error_rad) for s in r.segments]))
    return "\n".join(
        [
            f"snapped {len(match.odometry)} samples ({match.odometry.duration_s:.0f} s) in "
            f"{len(r.segments)} segment{'s' if len(r.segments) != 1 else ''} onto "
            f"{hmap.name or 'the map'} ({r.method}, {r.metric})",
            f"path: {route}",
            f"score {r.score:.3f}; median correction: motion {motion:.1f} %, "
            f"rotation {rotation:.1f} deg",
        ]
    )


def _describe_located(hmap: HallwayMap, found: LocatedReadings, units: str | None) -> str:
    located = found.located
    counts = {k: v for k, v in located_count(located).items() if v and k != "ok"}
    text = f"located {int(located.ok.sum())} of {len(located)} readings" + "".join(
        f"; {v} {k.replace('_', ' ')}" for k, v in counts.items()
    )
    if found.values is None:
        return text
    use = located.ok & np.isfinite(found.values)
    if not use.any():
        return text + f"\n{found.value}: no located values"
    k = int(np.flatnonzero(use)[np.argmin(found.values[use])])
    a, b = hmap.hallways[located.hallway[k]]
    unit = f" {units}" if units else ""
    return text + (
        f"\n{found.value}: {found.values[use].min():.4g} to {found.values[use].max():.4g}"
        f"{unit}; lowest at ({located.x[k]:.1f}, {located.y[k]:.1f}) m on hallway "
        f"{hmap.ids[a]}-{hmap.ids[b]}"
    )


def _demo(args: argparse.Namespace) -> int:
    data = resources.files("hallsnap") / "data"
    truth = json.loads((data / "demo_truth.json").read_text())
    with resources.as_file(data) as folder:
        argv = [
            "snap",
            str(folder / truth["map"]),
            str(folder / truth["odometry"]),
            "--start",
            truth["start"],
            "--heading",
            str(truth["heading_deg"]),
            "--readings",
            str(folder / truth["readings"]),
            "--value",
            "temperature_c",
            "--units",
            "degC",
            "--out",
            str(args.out),
        ]
        snap_args = _parser().parse_args(argv)
        done = _snap_and_write(snap_args)
    _print_snap(done, "degC")
    hmap, match, found = done.hmap, done.match, done.found
    if found is not None and found.values is not None:
        pieces, means = hallway_profile(hmap, found.located, found.values)
        cold = pieces[np.argmin(means)].mean(axis=0)
        spot = np.array([truth["cold_spot"]["x"], truth["cold_spot"]["y"]])
        print(
            f"the coldest metre of hallway is {np.hypot(*(cold - spot)):.1f} m from the "
            f"draughty window at ({spot[0]:g}, {spot[1]:g}): see values.png"
        )
    ids = [hmap.ids[i] for i in match.result.intersections]
    if ids == truth["intersections"]:
        print(f"the path found is the known walk ({len(ids)} intersections)")
        return 0
    print("the path found differs from the known walk", file=sys.stderr)
    return DEMO_MISMATCH
