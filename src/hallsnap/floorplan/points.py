"""Marked intersection points: CSV (``id,x,y``) or GeoJSON Point features.

CSV files have a header row naming the columns ``id``, ``x`` and ``y`` (in any order; other
columns are ignored).  GeoJSON is a FeatureCollection of Point features whose ``id``
property (or feature ``id``) names them; other geometries are ignored.  Coordinates are
metres in the map frame.

Examples
--------
>>> import pathlib, tempfile
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "p.csv").write_text("id,x,y" + chr(10) + "A,0,0" + chr(10) + "B,5,0" + chr(10))
>>> [(p.id, p.x_m) for p in read_points(folder / "p.csv")]
[('A', 0.0), ('B', 5.0)]
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hallsnap.errors import InputFileError, excerpt
from hallsnap.floorplan.errors import FloorPlanError
from hallsnap.io.atomic import check_readable, write_atomic
from hallsnap.io.text import MAX_COORDINATE_M, MAX_JSON_BYTES

__all__ = ["MarkedPoint", "points_to_geojson", "read_points", "write_points_geojson"]


@dataclass(frozen=True, slots=True)
class MarkedPoint:
    """An intersection point to be joined by hallways.

    Attributes
    ----------
    id : str
        Its name, unique among the points.
    x_m, y_m : float
        Position in the map frame, metres.
    kind : str
        How it was found (``junction``, ``corner``, ``dead end``), or ``""`` if marked by hand.
    """

    id: str
    x_m: float
    y_m: float
    kind: str = ""


def read_points(path: str | os.PathLike[str]) -> list[MarkedPoint]:
    """Read marked points from CSV (``id,x,y``) or GeoJSON, told apart by content.

    Raises
    ------
    InputFileError
        Missing file or not UTF-8 text.
    FloorPlanError
        A missing column, a bad number, a duplicate id, no points; the message names the
        file and the line or feature.
    """
    p = check_readable(path, "points", max_bytes=MAX_JSON_BYTES)
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputFileError(
            f"{p}: expected UTF-8 CSV or GeoJSON points, got binary data"
        ) from err
    try:
        points = _from_geojson(text) if text.lstrip().startswith("{") else _from_csv(text)
    except FloorPlanError as err:
        raise FloorPlanError(f"{p}: {err}") from err
    except csv.Error as err:
        raise FloorPlanError(f"{p}: expected CSV id,x,y: {err}") from err
    if not points:
        raise FloorPlanError(f"{p}: expected at least two points, got none")
    _check_unique(points, p)
    return points


def _from_csv(text: str) -> list[MarkedPoint]:
    rows = csv.DictReader(io.StringIO(text))
    missing = [c for c in ("id", "x", "y") if c not in (rows.fieldnames or [])]
    if missing:
        raise FloorPlanError(
            f"line 1: expected a header with id, x, y; missing {', '.join(missing)}"
        )
    out = []
    for n, row in enumerate(rows, start=2):
        where = f"line {n}"
        out.append(MarkedPoint(_text_id(row["id"], where), *_xy(row["x"], row["y"], where)))
    return out


def _from_geojson(text: str) -> list[MarkedPoint]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise FloorPlanError(f"line {err.lineno}: expected JSON, {err.msg.lower()}") from err
    except ValueError as err:  # an integer of more digits than Python converts
        raise FloorPlanError(f"expected JSON: {excerpt(str(err), limit=120)}") from err
    except RecursionError as err:
        raise FloorPlanError("expected JSON, found lists or objects nested too deep") from err
    features = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(features, list):
        raise FloorPlanError("features: expected a GeoJSON FeatureCollection")
    out = []
    for k, f in enumerate(features):
        geom = f.get("geometry") if isinstance(f, dict) else None
        if not (isinstance(geom, dict) and geom.get("type") == "Point"):
            continue
        where = f"features[{k}]"
        props = f.get("properties") or {}
        if not isinstance(props, dict):
            raise FloorPlanError(f"{where}.properties: expected an object")
        node_id = props.get("id", f.get("id"))
        coords = geom.get("coordinates")
        if not (isinstance(coords, list) and len(coords) >= 2):
            raise FloorPlanError(
                f"{where}.geometry.coordinates: expected [x, y], got {excerpt(coords)}"
            )
        kind = str(props.get("kind", ""))
        out.append(MarkedPoint(_text_id(node_id, where), *_xy(coords[0], coords[1], where), kind))
    return out


def _text_id(value: Any, where: str) -> str:
    if not isinstance(value, str | int) or isinstance(value, bool) or str(value).strip() == "":
        raise FloorPlanError(f"{where}: expected a non-empty id, got {excerpt(value)}")
    return str(value).strip()


def _xy(x: Any, y: Any, where: str) -> tuple[float, float]:
    out = []
    for name, value in (("x", x), ("y", y)):
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):
            v = math.nan
        if isinstance(value, bool) or not math.isfinite(v) or abs(v) > MAX_COORDINATE_M:
            raise FloorPlanError(
                f"{where}: {name}: expected a finite number of at most {MAX_COORDINATE_M:g} m, "
                f"got {excerpt(value)}"
            )
        out.append(v)
    return out[0], out[1]


def _check_unique(points: Sequence[MarkedPoint], p: Path) -> None:
    seen: set[str] = set()
    for pt in points:
        if pt.id in seen:
            raise FloorPlanError(f"{p}: duplicate point id {pt.id!r}")
        seen.add(pt.id)


def points_to_geojson(points: Sequence[MarkedPoint]) -> dict[str, Any]:
    """The points as a GeoJSON FeatureCollection (a dict), with ``id`` and ``kind``."""
    return {
        "type": "FeatureCollection",
        "properties": {"units": "m"},
        "features": [
            {
                "type": "Feature",
                "properties": {"id": p.id, "kind": p.kind},
                "geometry": {"type": "Point", "coordinates": [p.x_m, p.y_m]},
            }
            for p in points
        ],
    }


def write_points_geojson(path: str | os.PathLike[str], points: Sequence[MarkedPoint]) -> None:
    """Write the points as GeoJSON (readable by :func:`read_points`)."""
    text = json.dumps(points_to_geojson(points), indent=1, allow_nan=False)
    write_atomic(path, (text + "\n").encode())
