"""Hallway maps as hallsnap JSON or GeoJSON.

hallsnap JSON (``format`` ``"hallsnap.map/1"``; ``format``, ``name`` and ``units`` are
optional)::

    {"format": "hallsnap.map/1", "name": "office", "units": "m",
     "intersections": [{"id": "A", "x": 0.0, "y": 0.0}, ...],
     "hallways": [["A", "B"], ...]}

GeoJSON: a FeatureCollection whose Point features with an ``id`` property (or a feature
``id``) are intersections and whose LineString features are hallways.  A hallway's ends
are matched to intersections by its ``from``/``to`` properties, or else by coordinates
within 1 cm.  Coordinates are metres in the map frame (a local, projected frame; not
longitude and latitude).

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
from typing import Any

import numpy as np

from hallsnap.errors import InputFileError, MapError
from hallsnap.io.atomic import check_readable, write_atomic
from hallsnap.map import HallwayMap

__all__ = ["map_to_geojson", "map_to_json", "read_map", "write_map_geojson", "write_map_json"]

FORMAT = "hallsnap.map/1"
MATCH_TOLERANCE_M = 0.01


def read_map(path: str | os.PathLike[str]) -> HallwayMap:
    """Read a hallway map from hallsnap JSON or GeoJSON.

    Raises
    ------
    InputFileError
        Missing file, a directory, or not UTF-8 text.
    MapError
        Not JSON, or a map that is malformed; the message names the file and the field.
    """
    p = check_readable(path, "map")
    try:
        doc = json.loads(p.read_bytes().decode("utf-8-sig"))
    except UnicodeDecodeError as err:
        raise InputFileError(f"{p}: expected a UTF-8 JSON map, got binary data") from err
    except json.JSONDecodeError as err:
        raise MapError(f"{p} line {err.lineno}: expected JSON, {err.msg.lower()}") from err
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
        raise MapError(f"format: expected {FORMAT!r}, got {fmt!r}")
    units = doc.get("units", "m")
    if units != "m":
        raise MapError(f"units: expected 'm', got {units!r}")
    points = _field_list(doc, "intersections")
    halls = _field_list(doc, "hallways")
    rows = [_point(p, k) for k, p in enumerate(points)]
    pairs = [_pair(h, k) for k, h in enumerate(halls)]
    return HallwayMap.from_records(rows, pairs, name=str(doc.get("name", default_name)))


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
        raise MapError(f"{where}: expected an object with id, x, y, got {p!r}")
    for key in ("id", "x", "y"):
        if key not in p:
            raise MapError(f"{where}: missing {key!r}")
    x, y = _number(p["x"], f"{where}.x"), _number(p["y"], f"{where}.y")
    return _id(p["id"], f"{where}.id"), x, y


def _pair(h: Any, k: int) -> tuple[str, str]:
    if not (isinstance(h, list) and len(h) == 2):
        raise MapError(f"hallways[{k}]: expected a pair of ids, got {h!r}")
    return _id(h[0], f"hallways[{k}][0]"), _id(h[1], f"hallways[{k}][1]")


def _id(value: Any, where: str) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise MapError(f"{where}: expected a string or integer id, got {value!r}")
    return str(value)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MapError(f"{where}: expected a number, got {value!r}")
    if not np.isfinite(value):
        raise MapError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _from_geojson(doc: dict[str, Any], *, default_name: str) -> HallwayMap:
    features = _field_list(doc, "features")
    rows: list[tuple[str, float, float]] = []
    lines: list[tuple[int, dict[str, Any]]] = []
    for k, f in enumerate(features):
        kind = _geometry_type(f, k)
        if kind == "Point":
            rows.append(_geo_point(f, k))
        else:
            lines.append((k, f))
    if not rows:
        raise MapError("features: expected Point features for intersections, found none")
    pairs = [_geo_line(f, k, rows) for k, f in lines]
    name = (doc.get("properties") or {}).get("name", doc.get("name", default_name))
    return HallwayMap.from_records(rows, pairs, name=str(name))


def _geometry_type(f: Any, k: int) -> str:
    where = f"features[{k}]"
    if not isinstance(f, dict):
        raise MapError(f"{where}: expected a Feature object, got {type(f).__name__}")
    props = f.get("properties")
    if props is not None and not isinstance(props, dict):
        raise MapError(f"{where}.properties: expected an object, got {type(props).__name__}")
    geom = f.get("geometry")
    kind = geom.get("type") if isinstance(geom, dict) else None
    if kind not in ("Point", "LineString"):
        raise MapError(
            f"{where}.geometry: expected a Point (intersection) or a LineString "
            f"(hallway), got {kind!r}"
        )
    return str(kind)


def _geo_point(f: dict[str, Any], k: int) -> tuple[str, float, float]:
    where = f"features[{k}]"
    props = f.get("properties") or {}
    node_id = props.get("id", f.get("id"))
    if node_id is None:
        raise MapError(f"{where}: a Point needs an 'id' property")
    coords = f["geometry"].get("coordinates")
    if not (isinstance(coords, list) and len(coords) >= 2):
        raise MapError(f"{where}.geometry.coordinates: expected [x, y], got {coords!r}")
    return (
        _id(node_id, f"{where}.properties.id"),
        _number(coords[0], f"{where}.geometry.coordinates[0]"),
        _number(coords[1], f"{where}.geometry.coordinates[1]"),
    )


def _geo_line(f: dict[str, Any], k: int, rows: list[tuple[str, float, float]]) -> tuple[str, str]:
    where = f"features[{k}]"
    props = f.get("properties") or {}
    coords = f["geometry"].get("coordinates")
    if not (isinstance(coords, list) and len(coords) >= 2):
        raise MapError(f"{where}.geometry.coordinates: expected at least two positions")
    _check_straight(coords, where)
    if "from" in props and "to" in props:
        known = {r[0] for r in rows}
        ends = [_id(props[e], f"{where}.properties.{e}") for e in ("from", "to")]
        for e, node in zip(("from", "to"), ends, strict=True):
            if node not in known:
                raise MapError(f"{where}.properties.{e}: unknown intersection id {node!r}")
        return ends[0], ends[1]
    return _nearest_id(coords[0], rows, f"{where} start"), _nearest_id(
        coords[-1], rows, f"{where} end"
    )


def _check_straight(coords: list[Any], where: str) -> None:
    """A hallway is straight: every interior vertex within 1 cm of the line between its ends."""
    if len(coords) < 3:
        return
    try:
        xy = np.array([c[:2] for c in coords], dtype=np.float64)
    except (TypeError, ValueError, IndexError) as err:
        raise MapError(f"{where}.geometry.coordinates: expected [x, y] positions") from err
    a, b = xy[0], xy[-1]
    d = b - a
    length = float(np.hypot(*d))
    inner = xy[1:-1] - a
    off = np.abs(inner[:, 0] * d[1] - inner[:, 1] * d[0]) / max(length, 1e-12)
    if off.max() > MATCH_TOLERANCE_M:
        k = int(np.argmax(off)) + 1
        raise MapError(
            f"{where}: a hallway must be straight; vertex {k} is {off.max():.2f} m "
            "off the line between its ends (split it at an intersection)"
        )


def _nearest_id(pos: Any, rows: list[tuple[str, float, float]], where: str) -> str:
    if not (isinstance(pos, list) and len(pos) >= 2):
        raise MapError(f"{where}: expected a position [x, y], got {pos!r}")
    x, y = _number(pos[0], where), _number(pos[1], where)
    xy = np.array([(r[1], r[2]) for r in rows])
    d = np.hypot(xy[:, 0] - x, xy[:, 1] - y)
    k = int(np.argmin(d))
    if d[k] > MATCH_TOLERANCE_M:
        raise MapError(
            f"{where} ({x:g}, {y:g}): no intersection within "
            f"{MATCH_TOLERANCE_M * 100:g} cm (nearest {rows[k][0]!r}, {d[k]:.3g} m)"
        )
    return rows[k][0]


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
    """The map as a GeoJSON FeatureCollection (a dict), coordinates in metres."""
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
        "properties": {"name": hmap.name, "units": "m"},
        "features": points + lines,
    }


def write_map_json(path: str | os.PathLike[str], hmap: HallwayMap) -> None:
    """Write ``hmap`` as hallsnap JSON."""
    write_atomic(path, (json.dumps(map_to_json(hmap), indent=1) + "\n").encode())


def write_map_geojson(path: str | os.PathLike[str], hmap: HallwayMap) -> None:
    """Write ``hmap`` as GeoJSON."""
    write_atomic(path, (json.dumps(map_to_geojson(hmap)) + "\n").encode())
