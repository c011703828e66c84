"""The ``hallsnap map`` subcommands: build, propose, show and check hallway maps.

Wired into :mod:`hallsnap.cli` by :func:`add_map_commands` (parsers) and :func:`run_map`
(dispatch).  Exit codes: 0 done (``check``: no problems), 1 ``check`` found problems,
2 bad input (raised as :class:`~hallsnap.errors.HallsnapError`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hallsnap.errors import HallsnapError
from hallsnap.floorplan import (
    build_map,
    check_map,
    propose_points,
    read_occupancy,
    read_points,
    read_walls,
    write_points_geojson,
)
from hallsnap.io.maps import read_map, write_map_json

__all__ = ["add_map_commands", "run_map"]


class MapCommandError(HallsnapError, ValueError):
    """Bad use of a ``hallsnap map`` subcommand."""


def add_map_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``map build|propose|show|check`` to the subparsers ``sub``."""
    top = sub.add_parser("map", parents=[common], help="make hallway maps from floor plans")
    msub = top.add_subparsers(dest="map_command", required=True)
    build = msub.add_parser(
        "build", parents=[common], help="join marked points by the hallways a floor plan allows"
    )
    plan = build.add_mutually_exclusive_group(required=True)
    plan.add_argument("--grid", type=Path, help="ROS map_server YAML (occupancy grid)")
    plan.add_argument("--walls", type=Path, help="walls as GeoJSON lines and polygons")
    build.add_argument("--points", type=Path, required=True, help="points: CSV id,x,y or GeoJSON")
    build.add_argument("--clearance-m", type=float, default=0.3, help="room kept from walls")
    build.add_argument("-o", "--out", type=Path, required=True, help="map JSON to write")
    propose = msub.add_parser(
        "propose", parents=[common], help="suggest intersection points from a grid"
    )
    propose.add_argument("--grid", type=Path, required=True, help="ROS map_server YAML")
    propose.add_argument("-o", "--out", type=Path, required=True, help="points GeoJSON to write")
    show = msub.add_parser("show", parents=[common], help="draw a map (over its floor plan)")
    show.add_argument("map", type=Path, help="hallway map (hallsnap JSON or GeoJSON)")
    show.add_argument("--grid", type=Path, help="ROS map_server YAML to draw underneath")
    show.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    check = msub.add_parser("check", parents=[common], help="list a map's likely mistakes")
    check.add_argument("map", type=Path, help="hallway map (hallsnap JSON or GeoJSON)")


def run_map(args: argparse.Namespace) -> int:
    """Run the ``map`` subcommand in ``args``; return the exit code."""
    commands = {"build": _build, "propose": _propose, "show": _show, "check": _check}
    return commands[args.map_command](args)


def _build(args: argparse.Namespace) -> int:
    if args.clearance_m < 0:
        raise MapCommandError(
            f"--clearance-m: expected a non-negative number, got {args.clearance_m}"
        )
    obstacle = read_occupancy(args.grid) if args.grid else read_walls(args.walls)
    points = read_points(args.points)
    hmap = build_map(points, obstacle, clearance_m=args.clearance_m, name=args.out.stem)
    write_map_json(args.out, hmap)
    print(f"{len(hmap)} points, {len(hmap.hallways)} hallways: wrote {args.out}", file=sys.stderr)
    return 0


def _propose(args: argparse.Namespace) -> int:
    points = propose_points(read_occupancy(args.grid))
    write_points_geojson(args.out, points)
    print(f"{len(points)} points proposed: wrote {args.out}", file=sys.stderr)
    return 0


def _show(args: argparse.Namespace) -> int:
    from hallsnap.plot import save_map_picture

    hmap = read_map(args.map)
    grid = read_occupancy(args.grid) if args.grid else None
    save_map_picture(args.out, hmap, grid)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _check(args: argparse.Namespace) -> int:
    problems = check_map(read_map(args.map))
    for line in problems:
        print(line)
    print(f"{len(problems)} problem(s)", file=sys.stderr)
    return 1 if problems else 0
