"""Hallway maps as hallsnap JSON or GeoJSON.

hallsnap JSON (``format`` ``"hallsnap.map/1"``; ``format``, ``name`` and ``units`` are
optional)::

    {"format": "hallsnap.map/1", "name": "office", "units": "m",
     "intersections": [{"id": "A", "x": 0.0, "y": 0.0}, ...],
     "hallways": [["A", "B"], ...]}

GeoJSON: a FeatureCollection of *linework* as a GIS draws it: LineString and
MultiLineString features are hallways, polylines with a vertex at every bend; Point
features with an ``id`` property (or a feature ``id``) are named intersections (optional).
A line's ``from``/``to`` properties name the points its ends are at.  Lines are noded
where they cross, meet or pass through a point (within 1 cm); every vertex is an
intersection, and the others get ids ``n1``, ``n2``, ... (:mod:`hallsnap.io.linework`).
Coordinates are metres in the map frame (a local, projected frame; not longitude and
latitude).

:func:`read_map` tells the two apart by content, not by file name.

Examples
--------
>>> import pathlib, tempfile
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")], name="hall")
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_map_geojson(folder / "m.geojson", hmap)
>>> read_map(folder / "m.geojson").ids
('A', 'B')
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, MapError, excerpt
from hallsnap.io.atomic import check_readable, write_atomic
from hallsnap.io.gis import LOCAL_CRS_WKT, Placement, check_map_crs
from hallsnap.io.linework import Line, NamedPoint, map_from_lines
from hallsnap.io.text import MAX_JSON_BYTES, finite_number
from hallsnap.map import HallwayMap

__all__ = [
    "map_to_geojson",
    "map_to_json",
    "read_map",
    "read_map_placement",
    "write_map",
    "write_map_geojson",
    "write_map_json",
]

FORMAT = "hallsnap.map/1"
SQLITE_MAGIC = b"SQLite format 3\0"  # a GeoPackage
IMAGE_MAGIC = (b"\x89PNG", b"P5", b"P2", b"\xff\xd8")
FROM_GRID = (
    "make one from it with hallsnap map propose --grid {grid} -o points.geojson, then "
    "hallsnap map build --grid {grid} --points points.geojson -o map.json (or let "
    "hallsnap snap do both: --build-map)"
)
FROM_FLOOR_PLAN = (
    "give its ROS map_server YAML to hallsnap map propose and map build (--grid), or "
    "mark the hallways as GeoJSON lines"
)
_YAML_KEY = re.compile(rb"^\s*(image|resolution)\s*:", re.MULTILINE)


def read_map(path: str | os.PathLike[str]) -> HallwayMap:
    """Read a hallway map from hallsnap JSON or GeoJSON.

    Raises
    ------
    InputFileError
        Missing file, a directory, or not UTF-8 text.
    MapError
        Not JSON, or a map that is malformed; the message names the file and the field.
        A floor plan given as a map (a ROS ``map_server`` YAML, an image) is refused with
        the commands that make a hallway map from it.
    """
    p = check_readable(path, "map", max_bytes=MAX_JSON_BYTES)
    data = p.read_bytes()
    if data.startswith(SQLITE_MAGIC):
        from hallsnap.io.geopackage import read_map_gpkg

        return read_map_gpkg(p)
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as err:
        if data.startswith(IMAGE_MAGIC):
            raise MapError(f"{p}: an image, not a hallway map; {FROM_FLOOR_PLAN}") from err
        raise InputFileError(f"{p}: expected a UTF-8 JSON map, got binary data") from err
    except json.JSONDecodeError as err:
        if _is_map_server_yaml(data):
            raise MapError(
                f"{p}: a ROS map_server occupancy grid, not a hallway map; {FROM_GRID}".format(
                    grid=p
                )
            ) from err
        raise MapError(f"{p} line {err.lineno}: expected JSON, {err.msg.lower()}") from err
    except ValueError as err:  # an integer of more digits than Python converts
        raise MapError(f"{p}: expected JSON: {excerpt(str(err), limit=120)}") from err
    except RecursionError as err:
        raise MapError(f"{p}: expected JSON, found lists or objects nested too deep") from err
    try:
        if isinstance(doc, dict) and doc.get("type") == "FeatureCollection":
            return _from_geojson(doc, default_name=p.stem)
        return _from_native(doc, default_name=p.stem)
    except MapError as err:
        raise MapError(f"{p}: {err}") from err


def _from_native(doc: Any, *, default_name: str) -> HallwayMap:
    if not isinstance(doc, dict):
        raise MapError(f"expected a JSON object, got {type(doc).__name__}")
    fmt = doc.get("format", FORMAT)
    if fmt != FORMAT:
        raise MapError(f"format: expected {FORMAT!r}, got {excerpt(fmt)}")
    units = doc.get("units", "m")
    if units != "m":
        raise MapError(f"units: expected 'm', got {excerpt(units)}")
    points = _field_list(doc, "intersections")
    halls = _field_list(doc, "hallways")
    rows = [_point(p, k) for k, p in enumerate(points)]
    pairs = [_pair(h, k) for k, h in enumerate(halls)]
    return HallwayMap.from_records(rows, pairs, name=_name(doc.get("name", default_name)))


def _field_list(doc: dict[str, Any], key: str) -> list[Any]:
    if key not in doc:
        raise MapError(f"{key}: missing; expected a list")
    value = doc[key]
    if not isinstance(value, list):
        raise MapError(f"{key}: expected a list, got {type(value).__name__}")
    return value


def _point(p: Any, k: int) -> tuple[str, float, float]:
    where = f"intersections[{k}]"
    if not isinstance(p, dict):
        raise MapError(f"{where}: expected an object with id, x, y, got {excerpt(p)}")
    for key in ("id", "x", "y"):
        if key not in p:
            raise MapError(f"{where}: missing {key!r}")
    x, y = _number(p["x"], f"{where}.x"), _number(p["y"], f"{where}.y")
    return _id(p["id"], f"{where}.id"), x, y


def _pair(h: Any, k: int) -> tuple[str, str]:
    if not (isinstance(h, list) and len(h) == 2):
        raise MapError(f"hallways[{k}]: expected a pair of ids, got {excerpt(h)}")
    return _id(h[0], f"hallways[{k}][0]"), _id(h[1], f"hallways[{k}][1]")


def _id(value: Any, where: str) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise MapError(f"{where}: expected a string or integer id, got {excerpt(value)}")
    return str(value)


def _number(value: Any, where: str) -> float:
    return finite_number(value, where, MapError)


def read_map_placement(path: str | os.PathLike[str]) -> Placement:
    """Where a map file says its frame is: the CRS of a GeoJSON or GeoPackage map.

    A map that declares no CRS (hallsnap JSON, most GeoJSON) is in a local frame.

    Raises
    ------
    MapError, MissingExtraError
        As :func:`hallsnap.io.gis.check_map_crs`.
    """
    p = check_readable(path, "map")
    data = p.read_bytes()
    if data.startswith(SQLITE_MAGIC):
        from hallsnap.io.geopackage import read_placement_gpkg

        return read_placement_gpkg(p)
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError):  # read_map says what is wrong
        return Placement.local()
    return _geojson_placement(doc, str(p))


def _geojson_placement(doc: Any, where: str) -> Placement:
    """The placement of a GeoJSON document's ``crs``; ``where`` (may be empty) names it."""
    crs = doc.get("crs") if isinstance(doc, dict) else None
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if name is None:
        return Placement.local()
    return check_map_crs(str(name), f"{where}: crs" if where else "crs")


def _from_geojson(doc: dict[str, Any], *, default_name: str) -> HallwayMap:
    _geojson_placement(doc, "")
    features = _field_list(doc, "features")
    points: list[NamedPoint] = []
    lines: list[Line] = []
    for k, f in enumerate(features):
        kind = _geometry_type(f, k)
        if kind == "Point":
            points.append(_geo_point(f, k))
        else:
            lines += _geo_lines(f, k, kind)
    props = doc.get("properties") or {}
    if not isinstance(props, dict):
        raise MapError(f"properties: expected an object, got {type(props).__name__}")
    name = props.get("name", doc.get("name", default_name))
    return map_from_lines(points, lines, name=_name(name))


def _name(value: Any) -> str:
    """A map's name: a string (anything else, such as a number, as its JSON text)."""
    if isinstance(value, str):
        return value
    if isinstance(value, int | float) and not isinstance(value, bool):
        return str(value)
    raise MapError(f"name: expected a string, got {excerpt(value)}")


def _geometry_type(f: Any, k: int) -> str:
    where = f"features[{k}]"
    if not isinstance(f, dict):
        raise MapError(f"{where}: expected a Feature object, got {type(f).__name__}")
    props = f.get("properties")
    if props is not None and not isinstance(props, dict):
        raise MapError(f"{where}.properties: expected an object, got {type(props).__name__}")
    geom = f.get("geometry")
    kind = geom.get("type") if isinstance(geom, dict) else None
    if kind not in ("Point", "LineString", "MultiLineString"):
        raise MapError(
            f"{where}.geometry: expected a Point (intersection), a LineString or a "
            f"MultiLineString (hallways), got {kind!r}"
        )
    return str(kind)


def _geo_point(f: dict[str, Any], k: int) -> NamedPoint:
    where = f"features[{k}]"
    props = f.get("properties") or {}
    node_id = props.get("id", f.get("id"))
    if node_id is None:
        raise MapError(f"{where}: a Point needs an 'id' property")
    coords = f["geometry"].get("coordinates")
    if not (isinstance(coords, list) and len(coords) >= 2):
        raise MapError(f"{where}.geometry.coordinates: expected [x, y], got {excerpt(coords)}")
    return NamedPoint(
        where,
        _id(node_id, f"{where}.properties.id"),
        _number(coords[0], f"{where}.geometry.coordinates[0]"),
        _number(coords[1], f"{where}.geometry.coordinates[1]"),
    )


def _geo_lines(f: dict[str, Any], k: int, kind: str) -> list[Line]:
    """The lines of a LineString or MultiLineString feature; ``from``/``to`` name its ends."""
    where = f"features[{k}]"
    props = f.get("properties") or {}
    coords = f["geometry"].get("coordinates")
    parts = coords if kind == "MultiLineString" else [coords]
    if not isinstance(parts, list):
        raise MapError(f"{where}.geometry.coordinates: expected a list of lines")
    ends = [
        _id(props[e], f"{where}.properties.{e}") if props.get(e) is not None else None
        for e in ("from", "to")
    ]
    if kind == "MultiLineString" and len(parts) > 1 and any(ends):
        raise MapError(f"{where}: from/to name the ends of one line, not of a MultiLineString")
    names = [where] if len(parts) == 1 else [f"{where} part {p}" for p in range(len(parts))]
    return [Line(n, _positions(c, n), *ends) for n, c in zip(names, parts, strict=True)]


def _positions(coords: Any, where: str) -> NDArray[np.float64]:
    if not (isinstance(coords, list) and len(coords) >= 2):
        raise MapError(f"{where}.geometry.coordinates: expected at least two positions")
    out = np.empty((len(coords), 2))
    for k, c in enumerate(coords):
        if not (isinstance(c, list) and len(c) >= 2):
            raise MapError(f"{where}.geometry.coordinates[{k}]: expected [x, y], got {excerpt(c)}")
        out[k] = (
            _number(c[0], f"{where}.geometry.coordinates[{k}][0]"),
            _number(c[1], f"{where}.geometry.coordinates[{k}][1]"),
        )
    return out


def map_to_json(hmap: HallwayMap) -> dict[str, Any]:
    """The map as a hallsnap JSON document (a dict)."""
    return {
        "format": FORMAT,
        "name": hmap.name,
        "units": "m",
        "intersections": [
            {"id": i, "x": float(x), "y": float(y)}
            for i, (x, y) in zip(hmap.ids, hmap.xy_m.tolist(), strict=True)
        ],
        "hallways": [[hmap.ids[a], hmap.ids[b]] for a, b in hmap.hallways.tolist()],
    }


def map_to_geojson(hmap: HallwayMap) -> dict[str, Any]:
    """The map as a GeoJSON FeatureCollection (a dict), in metres in the local map frame.

    Its ``crs`` member is :data:`~hallsnap.io.gis.LOCAL_CRS_WKT`, so that GDAL reads
    the coordinates as metres, not degrees.
    """
    points = [
        {
            "type": "Feature",
            "properties": {"id": i},
            "geometry": {"type": "Point", "coordinates": [float(x), float(y)]},
        }
        for i, (x, y) in zip(hmap.ids, hmap.xy_m.tolist(), strict=True)
    ]
    lines = [
        {
            "type": "Feature",
            "properties": {"from": hmap.ids[a], "to": hmap.ids[b]},
            "geometry": {
                "type": "LineString",
                "coordinates": [hmap.xy_m[a].tolist(), hmap.xy_m[b].tolist()],
            },
        }
        for a, b in hmap.hallways.tolist()
    ]
    return {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": LOCAL_CRS_WKT}},
        "properties": {"name": hmap.name, "units": "m"},
        "features": points + lines,
    }


def write_map_json(path: str | os.PathLike[str], hmap: HallwayMap) -> None:
    """Write ``hmap`` as hallsnap JSON."""
    write_atomic(path, (json.dumps(map_to_json(hmap), indent=1, allow_nan=False) + "\n").encode())


def write_map_geojson(path: str | os.PathLike[str], hmap: HallwayMap) -> None:
    """Write ``hmap`` as GeoJSON."""
    write_atomic(path, (json.dumps(map_to_geojson(hmap), allow_nan=False) + "\n").encode())


def write_map(path: str | os.PathLike[str], hmap: HallwayMap) -> None:
    """Write ``hmap`` in the format its name says: ``.geojson`` GeoJSON, else hallsnap JSON.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m.geojson"
    >>> write_map(p, hmap)
    >>> json.loads(p.read_text())["type"]
    'FeatureCollection'
    """
    if Path(path).suffix.lower() == ".geojson":
        write_map_geojson(path, hmap)
    else:
        write_map_json(path, hmap)


def _is_map_server_yaml(data: bytes) -> bool:
    """Whether the text has the ``image:`` and ``resolution:`` keys of a map_server YAML."""
    return {m.group(1) for m in _YAML_KEY.finditer(data[:65536])} == {b"image", b"resolution"}
