"""The ``hallsnap map`` subcommands: build, propose, show and check hallway maps.

Wired into :mod:`hallsnap.cli` by :func:`add_map_commands` (parsers) and :func:`run_map`
(dispatch).  Exit codes: 0 done (``check``: no problems), 1 ``check`` found problems,
2 bad input (raised as :class:`~hallsnap.errors.HallsnapError`, or a bad option value
rejected by argparse), 3 ``check`` failed on an internal error (other commands: 1).

Every tuning keyword of :func:`~hallsnap.floorplan.propose_points` and
:func:`~hallsnap.floorplan.build_map` is an option of ``map propose`` / ``map build``
named after it (``merge_m`` is ``--merge-m``), its default read from the function's
signature.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hallsnap.floorplan import (
    build_map,
    check_map,
    propose_points,
    read_occupancy,
    read_points,
    read_walls,
    write_points_geojson,
)
from hallsnap.io.atomic import check_not_input, open_atomic
from hallsnap.io.maps import read_map, write_map

__all__ = ["add_map_commands", "run_map"]

_Option = tuple[bool, str, str]
MAX_TUNING = 1e4  # every tuning distance (m) or area (m²): far beyond any building's

# keyword -> (whether 0 is allowed, metavar, help).  Zero is allowed only where the
# function treats it as "off"; every other distance or area must be positive.
_PROPOSE: dict[str, _Option] = {
    "smooth_m": (True, "M", "opening radius cleaning the free space, m (0: none)"),
    "hole_m2": (False, "M2", "largest hole in the free space filled, m²"),
    "min_stub_m": (False, "M", "dead-end skeleton branches shorter than this are pruned, m"),
    "corner_tol_m": (False, "M", "a branch bending more than this off straight gets a corner, m"),
    "merge_m": (False, "M", "proposals closer than this become one, m"),
    "min_run_m": (False, "M", "straight corridor runs this long propose their crossings, m"),
    "reach_m": (False, "M", "such a crossing may lie at most this far beyond both runs, m"),
    "corridor_m": (False, "M", "runs at least this long are corridors to align to, m"),
    "align_m": (
        True,
        "M",
        "points this close to a corridor's centre line move onto it, m (0: off)",
    ),
    "stub_m": (False, "M", "dead ends less than this past a corridor corner are dropped, m"),
}
_BUILD: dict[str, _Option] = {
    "clearance_m": (True, "M", "room a line of sight keeps from walls on either side, m"),
    "hole_m2": (False, "M2", "grids only: blocked islands this small do not block sight, m²"),
    "collinear_tol_m": (False, "M", "a point this close to the line between two splits it, m"),
}


def add_map_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``map build|propose|show|check`` to the subparsers ``sub``."""
    top = sub.add_parser("map", parents=[common], help="make hallway maps from floor plans")
    msub = top.add_subparsers(dest="map_command", required=True)
    build = msub.add_parser(
        "build", parents=[common], help="join marked points by the hallways a floor plan allows"
    )
    plan = build.add_mutually_exclusive_group(required=True)
    plan.add_argument(
        "--grid", type=Path, help="ROS map_server YAML (occupancy grid); this or --walls"
    )
    plan.add_argument(
        "--walls", type=Path, help="walls as GeoJSON lines and polygons; this or --grid"
    )
    build.add_argument("--points", type=Path, required=True, help="points: CSV id,x,y or GeoJSON")
    build.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        help="map to write: hallsnap JSON, or GeoJSON if it ends in .geojson",
    )
    _add_force(build)
    _add_tuning(build, build_map, _BUILD)
    propose = msub.add_parser(
        "propose", parents=[common], help="suggest intersection points from a grid"
    )
    propose.add_argument("--grid", type=Path, required=True, help="ROS map_server YAML")
    propose.add_argument("-o", "--out", type=Path, required=True, help="points GeoJSON to write")
    _add_force(propose)
    _add_tuning(propose, propose_points, _PROPOSE)
    show = msub.add_parser("show", parents=[common], help="draw a map (over its floor plan)")
    show.add_argument("map", type=Path, help="hallway map (hallsnap JSON, GeoJSON or GeoPackage)")
    show.add_argument(
        "--grid", type=Path, help="ROS map_server YAML to draw underneath (default: none)"
    )
    show.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    _add_force(show)
    check = msub.add_parser("check", parents=[common], help="list a map's likely mistakes")
    check.add_argument("map", type=Path, help="hallway map (hallsnap JSON, GeoJSON or GeoPackage)")


def _add_force(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force", action="store_true", help="write the output even over one of the inputs"
    )


def _inputs_of(args: argparse.Namespace) -> list[Path]:
    """The files a map command reads (the image a grid's YAML names aside)."""
    return [p for p in (getattr(args, k, None) for k in ("grid", "walls", "points", "map")) if p]


def _add_tuning(
    parser: argparse.ArgumentParser, func: Callable[..., object], options: dict[str, _Option]
) -> None:
    """One ``--kebab-name`` option per keyword of ``func``, defaulting as ``func`` does."""
    from hallsnap.cli.common import _bounded  # hallsnap.cli imports this module

    group = parser.add_argument_group(f"tuning (keywords of {func.__name__})")
    params = inspect.signature(func).parameters
    for keyword, (zero_allowed, metavar, text) in options.items():
        group.add_argument(
            f"--{keyword.replace('_', '-')}",
            dest=keyword,
            type=_bounded(0.0, MAX_TUNING, low_open=not zero_allowed),
            default=params[keyword].default,
            metavar=metavar,
            help=f"{text}; default %(default)s",
        )


def _tuning(args: argparse.Namespace, options: dict[str, _Option]) -> dict[str, float]:
    return {keyword: getattr(args, keyword) for keyword in options}


def run_map(args: argparse.Namespace) -> int:
    """Run the ``map`` subcommand in ``args``; return the exit code."""
    commands = {"build": _build, "propose": _propose, "show": _show, "check": _check}
    return commands[args.map_command](args)


def _build(args: argparse.Namespace) -> int:
    check_not_input(args.out, _inputs_of(args), force=args.force)
    obstacle = read_occupancy(args.grid) if args.grid else read_walls(args.walls)
    points = read_points(args.points)
    hmap = build_map(points, obstacle, **_tuning(args, _BUILD), name=args.out.stem)
    write_map(args.out, hmap)
    print(f"{len(hmap)} points, {len(hmap.hallways)} hallways: wrote {args.out}", file=sys.stderr)
    return 0


def _propose(args: argparse.Namespace) -> int:
    check_not_input(args.out, _inputs_of(args), force=args.force)
    points = propose_points(read_occupancy(args.grid), **_tuning(args, _PROPOSE))
    write_points_geojson(args.out, points)
    print(f"{len(points)} points proposed: wrote {args.out}", file=sys.stderr)
    return 0


def _show(args: argparse.Namespace) -> int:
    from hallsnap.plot import save_map_picture

    check_not_input(args.out, _inputs_of(args), force=args.force)
    hmap = read_map(args.map)
    grid = read_occupancy(args.grid) if args.grid else None
    with open_atomic(args.out) as f:
        save_map_picture(f, hmap, grid)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _check(args: argparse.Namespace) -> int:
    problems = check_map(read_map(args.map))
    for line in problems:
        print(line)
    print(f"{len(problems)} problem(s)", file=sys.stderr)
    return 1 if problems else 0
