"""The command line's arguments: one sub-parser per command."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from hallsnap import __version__
from hallsnap.cli.applies import BEAM_WIDTH, WINDOW_S
from hallsnap.cli.common import (
    BUNDLED,
    NOISE_OPTIONS,
    SAVE_AS,
    _bounded,
    _degrees,
    _frames,
    _pose,
    _tolerance,
    _two_numbers,
    _whole,
)
from hallsnap.cli.options import Parser, add_old_spelling
from hallsnap.cli.view import add_view_command
from hallsnap.io.formats import OdometryFormat
from hallsnap.map_cli import add_map_commands
from hallsnap.search import (
    Method,
    MetricName,
)
from hallsnap.study import Level

__all__ = ["BEAM_WIDTH", "WINDOW_S"]

# Upper bounds of the numeric options: beyond each, a run would take hours or all memory,
# or the number means nothing (a bad option is exit 2 with the bound, before any work).
MAX_DISTANCE_M = 1e4  # a distance option: 10 km, longer than any building's corridor
MAX_WALK_LENGTH = 10_000  # hallways in a simulated walk
MAX_SEED = 2**63 - 1
MAX_RATE_HZ = 1000.0  # odometry faster than wheel encoders log it
MAX_ITERATIONS = 100_000  # walks per study cell
MAX_WORKERS = 1024
MAX_TIMEOUT_S = 7 * 86400.0  # batch --timeout: a week, longer than any log takes
MAX_BEAM_WIDTH = 10_000  # partial paths kept; memory grows with it
MAX_ALTERNATIVES = 1000  # listed paths
MAX_WINDOW_S = 600.0  # a turn detection window of ten minutes detects no turn

# the simulator's sensor errors: scales within 10x, a gyro bias up to 1 rad/s, spreads of
# at most a whole (motion) or half a turn (angles), probabilities in [0, 1]
NOISE_BOUNDS = {
    "motion-scale": _bounded(0.0, 10.0, low_open=True),
    "turn-scale-left": _bounded(0.0, 10.0, low_open=True),
    "turn-scale-right": _bounded(0.0, 10.0, low_open=True),
    "gyro-bias": _bounded(-1.0, 1.0),
    "motion-noise": _bounded(0.0, 1.0),
    "rotation-noise": _bounded(0.0, np.pi),
    "wobble": _bounded(0.0, np.pi),
    "stop-probability": _bounded(0.0, 1.0),
}


def _parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hallsnap", description="Snap odometry onto a map of straight hallways.")
    parser.add_argument("--version", action="version", version=f"hallsnap {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    # --debug is also accepted after the subcommand
    common = Parser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show tracebacks and debug logs",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    snap = sub.add_parser("snap", parents=[common], help="snap an odometry log onto a hallway map")
    snap.add_argument(
        "map",
        type=Path,
        help="hallway map (hallsnap JSON, GeoJSON or GeoPackage); with --build-map, "
        "a ROS map_server YAML occupancy grid",
    )
    snap.add_argument(
        "--build-map",
        action="store_true",
        help="MAP is a ROS map_server YAML: make the hallway map from it as map propose "
        "and map build do (default tuning), snap onto it and save it as "
        "built_map.json in --out",
    )
    snap.add_argument(
        "odometry",
        type=Path,
        help="odometry: CSV (t,dm,dr or t,x,y,theta), TUM, CARMEN log, ROS bag",
    )
    _add_log_options(snap, start_required=True)
    snap.add_argument(
        "--at-times",
        type=Path,
        metavar="POSES",
        help="write path.tum's poses at this file's timestamps (a ground truth: TUM, "
        "CSV t,x,y,theta, CARMEN or a ROS bag), interpolated as hallsnap evaluate does, "
        "so that evo matches every one with its default --t_max_diff; with --save-as tum "
        "(default: a pose per odometry sample)",
    )
    _add_snap_options(snap)
    snap.add_argument(
        "--readings",
        type=Path,
        metavar="CSV",
        help="also locate these timestamped readings (see hallsnap locate; default: none)",
    )
    _add_readings_options(snap, time_default=None)
    _add_placement_options(snap)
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
    _add_readings_options(locate, time_default="t")
    _add_placement_options(locate)
    _add_out(locate, "hallsnap-out")
    demo = sub.add_parser(
        "demo", parents=[common], help="run the whole job on the bundled office floor"
    )
    _add_out(demo, "hallsnap-demo")
    _add_batch_command(sub, common)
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
        type=_bounded(0.0, MAX_DISTANCE_M, low_open=True),
        default=2.0,
        metavar="M",
        help="the error that counts as a hit, metres (default 2)",
    )
    ev.add_argument(
        "--odometry",
        type=Path,
        metavar="FILE",
        help="also evaluate plain dead reckoning of this log from the same start (default: not)",
    )
    _add_format_options(ev, "the --odometry file")
    add_old_spelling(
        ev,
        "--odometry-format",
        "--format",
        dest="format",
        choices=[f.value for f in OdometryFormat],
    )
    add_old_spelling(ev, "--odometry-topic", "--topic", dest="topic")
    add_old_spelling(ev, "--odometry-tf-frames", "--tf-frames", dest="tf_frames", type=_frames)
    ev.add_argument(
        "-o",
        "--out",
        type=Path,
        metavar="DIR",
        help="where evaluation.json, errors.csv and evaluation.png go (default: PATH's folder)",
    )
    _add_force(ev)
    noise = sub.add_parser(
        "noise", parents=[common], help="draw the corrections of a finished run (noise.png)"
    )
    noise.add_argument(
        "run", type=Path, help="the output folder of hallsnap snap (or its summary.json)"
    )
    add_view_command(sub, common)
    _add_force(noise)
    return parser


def _add_log_options(p: argparse.ArgumentParser, *, start_required: bool) -> None:
    """How to read a log, where it starts, and what else to write of its path."""
    _add_format_options(p)
    p.add_argument(
        "--save-as",
        action="append",
        choices=list(SAVE_AS),
        default=[],
        help="also write the path as TUM (path.tum, for evo_ape tum ...), every layer as "
        "one GeoPackage (gpkg: path.gpkg: path, intersections, excursions, a point per "
        "sample, the map, the readings; needs the gis extra), or a ROS bag of "
        "nav_msgs/Path and a geometry_msgs/PoseStamped per sample in the map frame (ros1: "
        "path.bag; ros2: path.mcap; needs the ros extra); may be repeated (default: none)",
    )
    where = p.add_mutually_exclusive_group(required=start_required)
    where.add_argument(
        "--start",
        metavar="NODE",
        help="start intersection id, or auto: search every intersection and "
        "heading (global localisation); this or --start-pose",
    )
    where.add_argument(
        "--start-pose",
        metavar="X,Y,DEG",
        type=_pose,
        help="start pose on a hallway: metres, metres, degrees counter-clockwise from +x "
        "(negative numbers are fine: -0.3,-0.1,-90); this or --start",
    )
    p.add_argument(
        "--heading",
        metavar="DEG",
        type=_degrees,
        help="heading at --start, degrees counter-clockwise from +x (default: try every "
        "hallway, keep the best)",
    )


def _add_batch_command(sub: Any, common: argparse.ArgumentParser) -> None:
    batch = sub.add_parser(
        "batch",
        parents=[common],
        help="snap many logs, on every core or a Dask cluster, into one table",
        description="Snap every log as hallsnap snap does, with the same options, each "
        "into DIR/<its name>/, and write one table of them all (DIR/batch.csv, and "
        "batch.parquet with pyarrow).  A log's name is its path without the suffix, "
        "relative to its manifest or to the folder all the logs given share.  A log "
        "that fails is a row with its error.",
    )
    batch.add_argument("map", type=Path, help="hallway map (hallsnap JSON or GeoJSON)")
    batch.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="odometry files, globs ('runs/**/odometry.csv'), or a manifest: a CSV with "
        "a header and a row per log: odometry (a path relative to it), start and "
        "heading_deg, or start_pose as X,Y,DEG, optional map, readings, groundtruth",
    )
    _add_log_options(batch, start_required=False)
    _add_snap_options(batch)
    _add_readings_options(batch, time_default=None)
    _add_placement_options(batch)
    batch.add_argument(
        "--max-error",
        type=_bounded(0.0, MAX_DISTANCE_M, low_open=True),
        default=2.0,
        metavar="M",
        help="with ground truth: the error that counts as a hit, metres (default 2)",
    )
    batch.add_argument(
        "--timeout",
        type=_bounded(0.0, MAX_TIMEOUT_S, low_open=True),
        metavar="S",
        help="stop a log that takes longer than this many seconds and report it "
        "(default: no limit)",
    )
    batch.add_argument(
        "--resume",
        action="store_true",
        help="skip the logs whose outputs a run with the same options finished",
    )
    _add_executor_options(batch, "logs")
    _add_out(batch, "hallsnap-batch")


def _add_executor_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--workers",
        type=_whole(0, MAX_WORKERS),
        default=0,
        metavar="N",
        help="processes on this machine (default: every core); with --dask, its workers",
    )
    cluster = p.add_mutually_exclusive_group()
    cluster.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help=f"run the {what} on the Dask cluster of this scheduler (pip install "
        "'hallsnap[dask]'); its workers need hallsnap and the files at the same paths "
        "(default: on this machine)",
    )
    cluster.add_argument(
        "--dask",
        action="store_true",
        help="run them on a Dask cluster started on this machine (--workers processes)",
    )


def _add_study_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    sim = sub.add_parser(
        "simulate",
        parents=[common],
        help="a random walk on a map and the odometry a device would log",
    )
    sim.add_argument("map", help="hallway map file, or a bundled one: " + ", ".join(BUNDLED))
    sim.add_argument(
        "--walk-length",
        type=_whole(1, MAX_WALK_LENGTH),
        default=20,
        metavar="N",
        help="hallways in the walk (default 20)",
    )
    sim.add_argument(
        "--seed",
        type=_whole(0, MAX_SEED),
        default=0,
        metavar="S",
        help="random seed, 0 or more (default 0)",
    )
    sim.add_argument("--start", metavar="NODE", help="first intersection (default: random)")
    sim.add_argument("--u-turns", action="store_true", help="allow U-turns off dead ends")
    sim.add_argument(
        "--rate",
        type=_bounded(0.0, MAX_RATE_HZ, low_open=True),
        default=20.0,
        metavar="HZ",
        help="odometry samples per second (default 20)",
    )
    sim.add_argument(
        "--alpha",
        type=_bounded(0.0, 1.0, high_open=True),
        default=0.0,
        metavar="A",
        help="the paper's motion noise: each hallway's length x (1 +- A), a fraction (default 0)",
    )
    sim.add_argument(
        "--beta",
        type=_bounded(0.0, np.pi),
        default=0.0,
        metavar="B",
        help="the paper's rotation noise: each turn +- B, radians (default 0)",
    )
    for name, default, text in NOISE_OPTIONS:
        kind = NOISE_BOUNDS[name]
        sim.add_argument(
            f"--{name}",
            type=kind,
            default=default,
            metavar="X",
            help=f"{text} (default {default:g})",
        )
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
        help="motion noise values, fractions (default 0:0.5:0.1)",
    )
    study.add_argument(
        "--beta",
        default="0:1:0.2",
        metavar="START:STOP:STEP",
        help="rotation noise values, radians (default 0:1:0.2)",
    )
    study.add_argument(
        "--iterations",
        type=_whole(1, MAX_ITERATIONS),
        default=100,
        metavar="N",
        help="random walks per noise cell (default 100)",
    )
    study.add_argument(
        "--methods",
        default="greedy,beam,global",
        metavar="M,M,...",
        help="search methods to compare, each optionally with its metric: "
        "greedy,beam,global:gaussian (a method alone uses the paper's "
        "relative metric; global:relative:strong snaps without weak cuts, as the paper "
        "cuts; default greedy,beam,global)",
    )
    study.add_argument(
        "--level",
        choices=[lv.value for lv in Level],
        default=Level.SEGMENTS.value,
        help="segments: the paper's model, one segment per hallway; raw: 20 Hz logs cut by "
        "the segmentation (default segments)",
    )
    study.add_argument(
        "--walk-length",
        type=_whole(1, MAX_WALK_LENGTH),
        default=20,
        metavar="N",
        help="hallways in each walk (default 20)",
    )
    study.add_argument(
        "--seed",
        type=_whole(0, MAX_SEED),
        default=0,
        metavar="S",
        help="random seed, 0 or more (default 0)",
    )
    _add_executor_options(study, "cells")
    _add_out(study, "hallsnap-study")


def _add_format_options(p: argparse.ArgumentParser, file: str = "the odometry file") -> None:
    p.add_argument(
        "--format",
        choices=[f.value for f in OdometryFormat],
        help=f"{file}'s format (default: told by name and content)",
    )
    p.add_argument(
        "--topic",
        metavar="TOPIC",
        help=f"the topic to read if {file} is a ROS bag: nav_msgs/Odometry, /tf "
        "(tf2_msgs/TFMessage) or geometry_msgs/TwistStamped (default: the only Odometry "
        "topic, else /tf, else the only twist topic)",
    )
    p.add_argument(
        "--tf-frames",
        type=_frames,
        metavar="PARENT,CHILD",
        help=f"the transform to read if {file} is a ROS bag with /tf (and /tf_static), "
        "composed along the tf tree (default: odom,base_link)",
    )


def _add_out(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        default=Path(default),
        metavar="DIR",
        help=f"output folder (default: {default})",
    )
    _add_force(p)


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="replace files of an output's name that hallsnap did not write, and inputs "
        "(refused by default)",
    )


def _add_placement_options(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group(
        "placing the GeoJSON and GeoPackage outputs in the world (default: the map file's "
        "own CRS, else a local engineering CRS in metres; needs the gis extra)"
    )
    group.add_argument(
        "--geo-origin",
        type=_two_numbers,
        metavar="LAT,LON",
        help="the map frame's origin at this WGS 84 latitude and longitude, degrees "
        "(negative numbers are fine: -33.9,151.2); outputs in longitude and latitude "
        "(EPSG:4326; default: none); not with --geo-crs",
    )
    group.add_argument(
        "--geo-crs",
        metavar="CRS",
        help="outputs in this projected CRS in metres, e.g. EPSG:25832 (default: none); "
        "not with --geo-origin",
    )
    group.add_argument(
        "--geo-offset",
        type=_two_numbers,
        metavar="X,Y",
        help="where the map frame's origin is in --geo-crs, metres (default 0,0; needs --geo-crs)",
    )
    group.add_argument(
        "--geo-rotation",
        type=_degrees,
        metavar="DEG",
        help="the map's +x axis, degrees counter-clockwise from east (default 0; needs "
        "--geo-origin or --geo-crs)",
    )


def _add_readings_options(p: argparse.ArgumentParser, *, time_default: str | None) -> None:
    """``--time-column``, ``--value``, ``--units``; ``time_default`` None: unset (see applies)."""
    p.add_argument(
        "--time-column",
        default=time_default,
        metavar="NAME",
        help="the readings' time column, seconds on the odometry clock (default t)",
    )
    p.add_argument(
        "--value",
        metavar="COLUMN",
        help="draw this column along the hallways (values.png; default: none) and colour "
        "the readings of report.html by it first",
    )
    p.add_argument(
        "--units", metavar="TEXT", help="units of --value, for the colour bar (default: none)"
    )
    p.add_argument(
        "--allow-unlocated",
        action="store_true",
        help="write the readings even if none falls within the log's time span "
        "(refused by default: another clock?)",
    )


def _add_snap_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--method",
        choices=[m.value for m in Method],
        default=Method.GLOBAL.value,
        help="greedy: the paper's search; beam: keep --beam-width guesses; "
        "global: the best total cost over all walks (default global)",
    )
    p.add_argument(
        "--beam-width",
        type=_whole(1, MAX_BEAM_WIDTH),
        default=None,
        metavar="K",
        help=f"partial paths kept by --method beam, and by the search for --alternatives "
        f"(default {BEAM_WIDTH}; for --alternatives at least 20 and 4 N)",
    )
    p.add_argument(
        "--alternatives",
        type=_whole(0, MAX_ALTERNATIVES),
        default=None,
        metavar="N",
        help="also list the N best distinct paths with a confidence, printed and in "
        "summary.json (default 0: none)",
    )
    p.add_argument(
        "--metric",
        choices=[m.value for m in MetricName],
        default=None,
        help="relative: the paper's similarity; gaussian: squared errors; distance: the "
        "sampled distance (default: relative for greedy, gaussian for beam and global)",
    )
    p.add_argument(
        "--straight-tolerance",
        type=_tolerance,
        default=10.0,
        metavar="DEG",
        help="largest bend passed straight through, degrees (default 10)",
    )
    p.add_argument(
        "--window",
        type=_bounded(0.0, MAX_WINDOW_S, low_open=True),
        default=None,
        metavar="S",
        help=f"turn detection window, seconds (default {WINDOW_S:g})",
    )
    p.add_argument(
        "--min-turn",
        type=_bounded(0.0, 180.0, low_open=True),
        default=None,
        metavar="DEG",
        help="rotation that counts as a turn, degrees (default: half the smallest turn "
        "between corridors, 23-46)",
    )
    p.add_argument(
        "--min-length",
        type=_bounded(0.0, MAX_DISTANCE_M, low_open=True),
        default=None,
        metavar="M",
        help="turns closer than this merge into one, metres (default: 30%% of the shortest "
        "stretch of corridor between two corridor meetings, 1-6)",
    )
    p.add_argument(
        "--turnarounds",
        type=_bounded(0.0, MAX_DISTANCE_M),
        default=None,
        metavar="M",
        help="let the device turn back in the middle of a hallway, at points this far "
        "apart, metres, e.g. 2 (default 0: only at intersections; not with --method "
        "greedy; with --excursions, default 1)",
    )
    rooms = p.add_mutually_exclusive_group()
    rooms.add_argument(
        "--excursions",
        action="store_const",
        const="on",
        default="auto",
        help="the device may leave the map (into rooms) and come back: cut the log into "
        "chords of its track and snap them by global search with excursions, landing "
        "anywhere on the hallways (turnaround points every --turnarounds M, default 1); "
        "with --start auto, from the start the plain snap finds; not with the plain "
        "snap's options (--alternatives, --calibrate, --metric, --min-turn, --min-length, "
        "--window, --beam-width). Given neither this "
        "nor --no-excursions, that snap is tried beside the plain one and kept if it "
        "leaves the map for 2 %% of the travel or more (with --start auto or without "
        "--heading, from the start the plain snap found); not tried with --method greedy "
        "or beam, --alternatives, --calibrate, --metric, --min-turn, --min-length, "
        "--window or --beam-width, on logs of over 200,000 samples or maps of over 5,000 "
        "points with their turnaround points (5 km of hallway at 1 m). Default: neither",
    )
    rooms.add_argument(
        "--no-excursions",
        dest="excursions",
        action="store_const",
        const="off",
        help="snap onto the map only: do not try excursions",
    )
    p.add_argument(
        "--open-end",
        action="store_true",
        help="the log may stop in the middle of a hallway (default: it ends at an "
        "intersection or pays a prior for stopping short)",
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw report.png and report.html")
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="estimate the odometry's motion scale, turn scales and heading drift, "
        "correct them and snap again until they settle (default: off)",
    )
