"""What ``hallsnap snap`` and ``locate`` hand to other tools: GIS placement, TUM, bags.

:func:`read_extras` checks the options that shape the outputs for other tools before
anything is snapped (the placement of the GIS outputs, ``--at-times``, the packages
``--save-as`` needs); :func:`write_extras` stages those outputs (``path.tum``,
``path.bag``, ``path.mcap``, ``path.gpkg``) beside the others.  ``--build-map``
(:func:`map_from_grid`) makes the hallway map from a ROS map_server grid.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hallsnap.cli.common import BUILT_MAP, SAVE_AS
from hallsnap.errors import HallsnapError, MissingExtraError
from hallsnap.evaluate import interpolate_poses
from hallsnap.io.atomic import OutputSet
from hallsnap.io.formats import read_poses
from hallsnap.io.gis import Placement, PlacementKind
from hallsnap.io.layers import write_snap_geopackage
from hallsnap.io.maps import read_map_placement, write_map_json
from hallsnap.io.ros_write import write_path_bag
from hallsnap.io.tum import write_path_tum, write_poses_tum
from hallsnap.map import HallwayMap
from hallsnap.outputs import LocatedReadings
from hallsnap.path import SnappedPath
from hallsnap.pipeline import PathMatch

__all__ = [
    "Extras",
    "locate_placement",
    "map_from_grid",
    "read_extras",
    "write_built_map",
    "write_extras",
]

NEEDS = {"gpkg": ("pyogrio", "gis"), "ros1": ("rosbags", "ros"), "ros2": ("rosbags", "ros")}
"""The package (and the extra that brings it) each ``--save-as`` kind needs."""


@dataclass(frozen=True, slots=True, eq=False)
class Extras:
    """The checked options of the outputs for other tools."""

    placement: Placement
    save_as: tuple[str, ...]
    at_times: NDArray[np.float64] | None


def read_extras(args: argparse.Namespace, map_file: Path | None) -> Extras:
    """Check the placement, ``--at-times`` and ``--save-as`` before the snap.

    ``map_file`` is the map given (``None`` for a map built here): its own CRS is the
    default placement.
    """
    _check_packages(args.save_as)
    return Extras(_placement(args, map_file), tuple(args.save_as), _at_times(args))


def write_extras(
    files: OutputSet,
    hmap: HallwayMap,
    match: PathMatch,
    found: LocatedReadings | None,
    extras: Extras,
) -> None:
    """Stage ``path.tum``, the ROS bags and ``path.gpkg`` as ``--save-as`` asks."""
    if "tum" in extras.save_as:
        _write_tum(files.path(SAVE_AS["tum"]), match.path, extras.at_times)
    for ros in (1, 2):
        if f"ros{ros}" in extras.save_as:
            write_path_bag(files.path(SAVE_AS[f"ros{ros}"]), match.path, ros=ros)
    if "gpkg" in extras.save_as:
        located = None if found is None else (found.readings, found.located)
        target = files.path(SAVE_AS["gpkg"])
        write_snap_geopackage(target, hmap, match, extras.placement, readings=located)


def locate_placement(args: argparse.Namespace, map_file: Path) -> Placement:
    """``locate``'s placement: the ``--geo-*`` options, else the snap's, else the map's."""
    given = _placement(args, map_file)
    if args.geo_origin is not None or args.geo_crs is not None:
        return given
    return _snap_placement(args.path) or given


def map_from_grid(grid_yaml: Path) -> HallwayMap:
    """``--build-map``: the hallway map ``map build`` makes with the points ``map propose`` finds.

    Both with their default tuning; the result is saved beside the outputs
    (:func:`write_built_map`), to check with ``hallsnap map show`` and to edit.
    """
    from hallsnap.floorplan import build_map, propose_points, read_occupancy

    grid = read_occupancy(grid_yaml)
    return build_map(propose_points(grid), grid, name=Path(grid_yaml).stem)


def write_built_map(files: OutputSet, hmap: HallwayMap) -> Path:
    """Stage the map ``--build-map`` made; return the path it will have."""
    write_map_json(files.path(BUILT_MAP), hmap)
    return files.folder / BUILT_MAP


def _check_packages(save_as: Sequence[str]) -> None:
    """Refuse, before the snap, an output whose package is not installed."""
    for kind in save_as:
        if kind in NEEDS and importlib.util.find_spec(NEEDS[kind][0]) is None:
            package, extra = NEEDS[kind]
            raise MissingExtraError(
                f"--save-as {kind} needs {package}: pip install 'hallsnap[{extra}]'"
            )


def _at_times(args: argparse.Namespace) -> NDArray[np.float64] | None:
    """The times ``--at-times`` names, read before anything is snapped or written."""
    if args.at_times is None:
        return None  # given without --save-as tum, it was refused (cli/applies.py)
    return read_poses(args.at_times).t


def _write_tum(target: Path, path: SnappedPath, at: NDArray[np.float64] | None) -> None:
    """``path.tum``: a pose per sample, or the path interpolated at the times ``at``."""
    if at is None:
        write_path_tum(target, path)
        return
    x, y, theta = interpolate_poses(path.t, path.x, path.y, path.theta, at)
    write_poses_tum(target, at, x, y, theta)


def _placement(args: argparse.Namespace, map_file: Path | None) -> Placement:
    """Where the GIS outputs go: the ``--geo-*`` options, else the map file's own CRS.

    ``--geo-offset`` without ``--geo-crs`` and ``--geo-rotation`` alone were refused
    before (:mod:`hallsnap.cli.applies`).
    """
    names = {"origin": args.geo_origin, "crs": args.geo_crs}
    names |= {"offset": args.geo_offset, "rotation": args.geo_rotation}
    given = [f"--geo-{k}" for k, v in names.items() if v is not None]
    if args.geo_origin is not None and args.geo_crs is not None:
        raise HallsnapError("--geo-origin and --geo-crs: give one (a place, or a CRS)")
    own = _map_placement(map_file)
    if given and own.kind is not PlacementKind.LOCAL:
        raise HallsnapError(
            f"{given[0]}: the map is in {own.gdal_crs} already; --geo-* place a map "
            "drawn in a local frame"
        )
    rotation = args.geo_rotation or 0.0
    if args.geo_origin is not None:
        lat, lon = args.geo_origin
        return Placement.geographic(lat, lon, rotation_deg=rotation)
    if args.geo_crs is not None:
        x, y = args.geo_offset or (0.0, 0.0)
        return Placement.projected(args.geo_crs, x, y, rotation_deg=rotation)
    return own


def _map_placement(map_file: Path | None) -> Placement:
    """A map file's own CRS (a bundled map, or none given, is local)."""
    if map_file is None or not Path(map_file).is_file():
        return Placement.local()
    return read_map_placement(map_file)


def _snap_placement(path_csv: Path) -> Placement | None:
    """The placement the snap recorded in the summary.json beside its path.csv, if any."""
    summary = Path(path_csv).with_name("summary.json")
    try:
        doc = json.loads(summary.read_text(encoding="utf-8"))["placement"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None
    return Placement.from_dict(doc, f"{summary}")
