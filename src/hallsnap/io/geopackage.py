"""GeoPackage: a snap's layers in one file, and hallway maps drawn in one (``gis`` extra).

A GeoPackage is the one file GIS users pass around: several layers, each of one
geometry type, each with its CRS.  Written and read with pyogrio (GDAL), so QGIS, GDAL
and geopandas open it as they would their own.

:func:`write_geopackage` writes layers given as GeoJSON documents (the layers of
:func:`hallsnap.io.gis.geojson_layers`, and any other FeatureCollection), with fields
typed from their properties: booleans, integers, numbers, text; a list (a path's
per-vertex ``times``) is stored as JSON text, as GDAL stores lists in a GeoPackage.
:func:`write_points_layer` writes a layer straight from arrays (a point per odometry
sample: millions of rows without building a dict per row).

:func:`read_map_gpkg` reads a hallway map from the Point and LineString (or
MultiLineString) layers of a GeoPackage, as :mod:`hallsnap.io.linework` describes: points
with an ``id`` field name intersections, lines are hallways (``from``/``to`` fields may
name their ends).  Its CRS must be in metres (:func:`hallsnap.io.gis.check_map_crs`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, MapError, MissingExtraError
from hallsnap.io.gis import Placement, check_map_crs
from hallsnap.io.linework import Line, NamedPoint, map_from_lines
from hallsnap.map import HallwayMap

__all__ = ["read_map_gpkg", "read_placement_gpkg", "write_geopackage", "write_points_layer"]

MISSING = "GeoPackage files need pyogrio: pip install 'hallsnap[gis]'"
POINT_TYPES = (int(shapely.GeometryType.POINT),)
LINE_TYPES = (int(shapely.GeometryType.LINESTRING), int(shapely.GeometryType.MULTILINESTRING))


def _pyogrio() -> Any:
    try:
        import pyogrio.raw
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    return pyogrio


def write_geopackage(
    path: str | os.PathLike[str], layers: Mapping[str, dict[str, Any]], placement: Placement
) -> None:
    """Add each FeatureCollection of ``layers`` to the GeoPackage at ``path`` as a layer.

    ``path`` is created if missing (write to a new temporary file and rename it, as
    :class:`~hallsnap.io.atomic.OutputSet` does, for an all-or-nothing result).  The
    features' coordinates must be placed already; ``placement`` gives the CRS.  Empty
    layers are left out.
    """
    raw = _pyogrio().raw
    for name, doc in layers.items():
        features = doc["features"]
        if not features:
            continue
        kinds = {f["geometry"]["type"] for f in features}
        if len(kinds) != 1:
            raise ValueError(f"layer {name}: expected one geometry type, got {sorted(kinds)}")
        geometry = shapely.to_wkb(
            np.array([shapely.geometry.shape(f["geometry"]) for f in features], dtype=object)
        )
        fields = _fields([f.get("properties") or {} for f in features])
        raw.write(
            os.fspath(path),
            geometry,
            field_data=list(fields.values()),
            fields=list(fields),
            layer=name,
            driver="GPKG",
            geometry_type=kinds.pop(),
            crs=placement.gdal_crs,
        )


def write_points_layer(
    path: str | os.PathLike[str],
    name: str,
    xy: NDArray[np.float64],
    fields: Mapping[str, NDArray[Any]],
    placement: Placement,
) -> None:
    """Add a Point layer with a point per row of ``xy`` (map frame, m) and these fields."""
    x, y = placement.to_world(xy[:, 0], xy[:, 1])
    geometry = shapely.to_wkb(shapely.points(np.column_stack([x, y])))
    _pyogrio().raw.write(
        os.fspath(path),
        geometry,
        field_data=[np.ascontiguousarray(v) for v in fields.values()],
        fields=list(fields),
        layer=name,
        driver="GPKG",
        geometry_type="Point",
        crs=placement.gdal_crs,
    )


def _fields(rows: list[dict[str, Any]]) -> dict[str, NDArray[Any]]:
    """One typed array per property key, in the order keys first appear."""
    keys: dict[str, None] = {}
    for row in rows:
        keys.update(dict.fromkeys(row))
    return {key: _column([row.get(key) for row in rows]) for key in keys}


def _column(values: list[Any]) -> NDArray[Any]:
    """Booleans or integers (none missing), numbers (missing: NaN), else text (JSON)."""
    present = [v for v in values if v is not None]
    full = bool(present) and len(present) == len(values)
    if full and all(isinstance(v, bool) for v in present):
        return np.array(values, dtype=bool)
    numbers = [isinstance(v, int | float) and not isinstance(v, bool) for v in present]
    if full and all(numbers) and all(isinstance(v, int) for v in present):
        return np.array(values, dtype=np.int64)
    if present and all(numbers):
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    text = [v if v is None or isinstance(v, str) else json.dumps(v) for v in values]
    return np.array(text, dtype=object)


def read_map_gpkg(path: str | os.PathLike[str]) -> HallwayMap:
    """Read a hallway map from the Point and line layers of a GeoPackage.

    Raises
    ------
    MissingExtraError
        pyogrio is not installed.
    InputFileError
        GDAL cannot open the file.
    MapError
        No layer with geometries (an SQLite file that is no GeoPackage map), a feature
        without a geometry or of another geometry type, a Point layer without ``id``,
        layers in different CRSs, a CRS not in metres, or linework that makes no map.

    Tables without geometries (QGIS keeps its ``layer_styles`` in the file) are passed
    over.
    """
    p = Path(path)
    points: list[NamedPoint] = []
    lines: list[Line] = []
    for name in _spatial_layers(p):
        geometry, fields = _read_layer(p, name)
        where = f"{p} layer {name}"
        kind = shapely.get_type_id(geometry)
        _check_types(where, geometry, kind)
        if np.isin(kind, POINT_TYPES).any():
            points += _points(where, geometry, fields, np.isin(kind, POINT_TYPES))
        lines += _lines(where, geometry, fields, np.isin(kind, LINE_TYPES))
    read_placement_gpkg(p)
    try:
        return map_from_lines(points, lines, name=p.stem)
    except MapError as err:
        raise MapError(f"{p}: {err}") from err


def _check_types(where: str, geometry: NDArray[Any], kind: NDArray[np.integer[Any]]) -> None:
    """Every feature a Point or a line: none without a geometry, none of another type."""
    bad = np.flatnonzero(~np.isin(kind, POINT_TYPES + LINE_TYPES))
    if not bad.size:
        return
    k = int(bad[0])
    found = "no geometry" if geometry[k] is None else f"got a {geometry[k].geom_type}"
    raise MapError(
        f"{where} feature {k}: {found}; expected a Point (intersection), a LineString or "
        "a MultiLineString (hallways)"
    )


def read_placement_gpkg(path: str | os.PathLike[str]) -> Placement:
    """The placement the map layers' CRS declares (local if they declare none).

    Raises
    ------
    MapError
        Layers in different CRSs, or a CRS not in metres.
    """
    p = Path(path)
    pyogrio = _pyogrio()
    crs = {pyogrio.read_info(os.fspath(p), layer=name)["crs"] for name in _spatial_layers(p)}
    crs.discard(None)
    if len(crs) > 1:
        raise MapError(f"{p}: expected one CRS for every layer, got {len(crs)}")
    return check_map_crs(crs.pop(), f"{p}") if crs else Placement.local()


def _spatial_layers(p: Path) -> list[str]:
    """The names of the layers with geometries; an error if there are none."""
    pyogrio = _pyogrio()
    try:
        listed = pyogrio.list_layers(os.fspath(p)).tolist()
    except pyogrio.errors.DataSourceError as err:
        raise InputFileError(f"{p}: cannot read as a GeoPackage: {err}") from err
    names = [str(name) for name, kind in listed if kind is not None]
    if not names:
        tables = ", ".join(str(name) for name, _ in listed) or "none"
        raise MapError(
            f"{p}: expected a GeoPackage of hallway lines, got no layer with geometries "
            f"(tables: {tables})"
        )
    return names


def _read_layer(p: Path, name: str) -> tuple[NDArray[Any], dict[str, Any]]:
    meta, _, geometry, values = _pyogrio().raw.read(os.fspath(p), layer=name)
    fields = dict(zip((str(f).lower() for f in meta["fields"]), values, strict=True))
    return np.asarray(shapely.from_wkb(geometry), dtype=object), fields


def _points(
    where: str, geometry: NDArray[Any], fields: dict[str, Any], take: NDArray[np.bool_]
) -> list[NamedPoint]:
    if "id" not in fields:
        raise MapError(f"{where}: Points need an 'id' field naming the intersections")
    out = []
    for k in np.flatnonzero(take).tolist():
        x, y = shapely.get_coordinates(geometry[k])[0]
        name = f"{where} feature {k}"
        out.append(NamedPoint(name, _text(fields["id"][k], name), float(x), float(y)))
    return out


def _lines(
    where: str, geometry: NDArray[Any], fields: dict[str, Any], take: NDArray[np.bool_]
) -> list[Line]:
    ends = [fields.get(e) for e in ("from", "to")]
    out = []
    for k in np.flatnonzero(take).tolist():
        geom = geometry[k]
        name = f"{where} feature {k}"
        start, end = (None if e is None or _blank(e[k]) else _text(e[k], name) for e in ends)
        parts = shapely.get_parts(geom)
        if len(parts) > 1 and (start or end):
            raise MapError(f"{name}: from/to name the ends of one line, not of a multi-line")
        for p, part in enumerate(parts.tolist()):
            label = name if len(parts) == 1 else f"{name} part {p}"
            out.append(Line(label, shapely.get_coordinates(part), start, end))
    return out


def _blank(value: Any) -> bool:
    """A field left empty: NULL, which GDAL reads as NaN in a column of numbers."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def _text(value: Any, where: str) -> str:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, str | int | np.integer) or value == "":
        raise MapError(f"{where}: expected a string or integer id, got {value!r}")
    return str(value)
