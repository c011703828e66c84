"""A snap's results as GIS layers: a GeoJSON file per kind, and one GeoPackage.

``path.geojson`` used to hold the path's LineString and its intersections' Points
together, which GDAL reads as one layer of geometry type "Unknown".  Now each kind is a
file of its own, one geometry type each (:func:`hallsnap.io.gis.geojson_layers`):

- ``path.geojson``: the path, a LineString with the time of each vertex (``times``);
- ``intersections.geojson``: the intersections it passed and where it turned back,
  Points (``kind`` ``intersection`` or ``turnaround``, ``id``, ``order``);
- ``excursions.geojson``: each excursion off the map, a LineString through its samples
  (only when there are any).

Any other kind the snap's GeoJSON carries gets a file of its own the same way.

:func:`write_snap_geopackage` writes the same layers into ``path.gpkg``, with beside them
``samples`` (a Point per odometry sample with its time, heading and every other
per-sample column of the path), ``map_hallways`` and ``map_intersections`` (the map),
and ``readings`` when readings were located.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.io.atomic import OutputSet
from hallsnap.io.geopackage import write_geopackage, write_points_layer
from hallsnap.io.gis import Placement, geojson_layers
from hallsnap.io.maps import map_to_geojson
from hallsnap.io.readings import Readings, readings_geojson_lines
from hallsnap.io.results import path_geojson
from hallsnap.locate import Located
from hallsnap.map import HallwayMap
from hallsnap.path import SnappedPath
from hallsnap.pipeline import PathMatch

__all__ = ["LAYER_FILES", "sample_columns", "write_path_layers", "write_snap_geopackage"]

LAYER_FILES = ("path.geojson", "intersections.geojson", "excursions.geojson")
"""The GeoJSON files :func:`write_path_layers` writes for hallsnap's kinds today."""

NOT_SAMPLE_COLUMNS = ("x", "y", "vertices_xy_m", "vertices_t")


def write_path_layers(files: OutputSet, match: PathMatch, placement: Placement) -> list[str]:
    """Stage ``<layer>.geojson`` for every layer of the snap's path; return the names."""
    layers = geojson_layers(path_geojson(match), placement)
    for name, doc in layers.items():
        files.path(f"{name}.geojson").write_text(json.dumps(doc, allow_nan=False) + "\n")
    return [f"{name}.geojson" for name in layers]


def sample_columns(path: SnappedPath) -> dict[str, NDArray[Any]]:
    """Every per-sample column of a snapped path but its position, by name.

    ``t``, ``theta``, ``off_map`` and whatever else :class:`~hallsnap.path.SnappedPath`
    holds one value per sample of, so that new columns reach the GIS outputs unnamed.
    """
    n = len(path)
    columns = {}
    for f in dataclasses.fields(path):
        value = getattr(path, f.name)
        if f.name in NOT_SAMPLE_COLUMNS or not isinstance(value, np.ndarray):
            continue
        if value.shape == (n,):
            columns[f.name] = value
    return columns


def write_snap_geopackage(
    path: str | os.PathLike[str],
    hmap: HallwayMap,
    match: PathMatch,
    placement: Placement,
    *,
    readings: tuple[Readings, Located] | None = None,
) -> None:
    """Write the snap's layers, its samples, the map and the readings as one GeoPackage.

    ``hmap`` is the map to include (the caller's, without turnaround points).
    """
    layers = geojson_layers(path_geojson(match), placement)
    layers |= {
        f"map_{name}": doc for name, doc in geojson_layers(_map_layers(hmap), placement).items()
    }
    if readings is not None:
        text = "".join(readings_geojson_lines(*readings, placement=placement))
        layers["readings"] = json.loads(text)
    samples = match.path
    xy = np.column_stack([samples.x, samples.y])
    keep = np.isfinite(xy).all(axis=1)
    columns = {k: v[keep] for k, v in sample_columns(samples).items()}
    target = Path(path)
    work = target.with_name(target.name + ".gpkg")  # GDAL wants the extension
    try:
        write_geopackage(work, layers, placement)
        write_points_layer(work, "samples", xy[keep], columns, placement)
        work.replace(target)
    finally:
        work.unlink(missing_ok=True)


def _map_layers(hmap: HallwayMap) -> dict[str, Any]:
    """The map's features, with kinds that name its layers (``hallways``, ``intersections``)."""
    doc = map_to_geojson(hmap)
    for f in doc["features"]:
        kind = "intersection" if f["geometry"]["type"] == "Point" else "hallway"
        f["properties"] = {"kind": kind, **f["properties"]}
    return doc
