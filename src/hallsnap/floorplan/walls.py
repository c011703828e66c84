"""Walls as GeoJSON: LineStrings (thin walls) and Polygons (solid walls, pillars, rooms).

A FeatureCollection of LineString, MultiLineString, Polygon and MultiPolygon features;
coordinates in metres in the map frame.  Lines and polygon rings are kept as straight
wall pieces; a polygon's inside is solid (holes are not).  The geometry is plain numpy:
distances between segments, and an even-odd test for points inside polygons.

Examples
--------
>>> import numpy as np
>>> walls = Walls(np.array([[[0.0, 1.0], [10.0, 1.0]]]), ())
>>> round(walls.distance_to_segment(np.array([2.0, 0.0]), np.array([8.0, 0.0])), 2)
1.0
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import excerpt
from hallsnap.floorplan.errors import FloorPlanError
from hallsnap.geometry import nearest_on_segments
from hallsnap.io.text import MAX_COORDINATE_M, read_json

__all__ = ["Walls", "read_walls"]

FloatArray = NDArray[np.float64]
KINDS = ("LineString", "MultiLineString", "Polygon", "MultiPolygon")


@dataclass(frozen=True, slots=True, eq=False)
class Walls:
    """Straight wall pieces and solid polygons.

    Parameters
    ----------
    segments : ndarray, shape (k, 2, 2)
        Every wall piece, polygon edges included: ``segments[i] = [[x0, y0], [x1, y1]]``.
    polygons : tuple of tuple of ndarray
        Each polygon as its rings (exterior first, then holes), each ring shape (r, 2).
    """

    segments: FloatArray
    polygons: tuple[tuple[FloatArray, ...], ...]

    def __post_init__(self) -> None:
        seg = np.asarray(self.segments, dtype=np.float64).reshape(-1, 2, 2)
        if seg.shape[0] == 0:
            raise FloorPlanError("walls: expected at least one wall, got none")
        if not np.isfinite(seg).all():
            raise FloorPlanError("walls: expected finite coordinates")
        object.__setattr__(self, "segments", seg)

    def distance_to_segment(self, a: FloatArray, b: FloatArray) -> float:
        """Smallest distance from segment ``a``-``b`` to any wall piece (0 if they cross)."""
        return float(_segment_distances(a, b, self.segments).min())

    def inside(self, xy: FloatArray) -> bool:
        """Whether point ``xy`` lies inside a solid polygon."""
        return any(_inside_rings(xy, rings) for rings in self.polygons)


def read_walls(path: str | os.PathLike[str]) -> Walls:
    """Read walls from a GeoJSON FeatureCollection of lines and polygons.

    Raises
    ------
    InputFileError
        Missing file or not UTF-8 text.
    FloorPlanError
        Not GeoJSON, a geometry that is not a line or polygon, bad coordinates; the
        message names the file and the feature.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "w.geojson"
    >>> _ = f.write_text(json.dumps({"type": "FeatureCollection", "features": [
    ...     {"type": "Feature", "properties": {},
    ...      "geometry": {"type": "LineString", "coordinates": [[0, 0], [4, 0], [4, 3]]}}]}))
    >>> read_walls(f).segments.shape
    (2, 2, 2)
    """
    p = Path(path)
    doc = read_json(p, "GeoJSON walls", FloorPlanError)
    try:
        return _from_geojson(doc)
    except FloorPlanError as err:
        raise FloorPlanError(f"{p}: {err}") from err


def _from_geojson(doc: Any) -> Walls:
    features = doc.get("features") if isinstance(doc, dict) else None
    if not isinstance(features, list):
        raise FloorPlanError("features: expected a GeoJSON FeatureCollection")
    lines: list[FloatArray] = []
    polygons: list[tuple[FloatArray, ...]] = []
    for k, f in enumerate(features):
        geom = f.get("geometry") if isinstance(f, dict) else None
        if not isinstance(geom, dict) or geom.get("type") not in KINDS:
            kind = geom.get("type") if isinstance(geom, dict) else None
            raise FloorPlanError(
                f"features[{k}].geometry: expected a LineString or Polygon wall, got "
                f"{excerpt(kind)}"
            )
        kind = geom["type"]
        coords = geom.get("coordinates")
        where = f"features[{k}].geometry.coordinates"
        if kind == "LineString":
            lines.append(_positions(coords, where, 2))
        elif kind == "MultiLineString":
            lines.extend(
                _positions(c, f"{where}[{i}]", 2) for i, c in enumerate(_list(coords, where))
            )
        elif kind == "Polygon":
            polygons.append(_rings(coords, where))
        else:
            polygons.extend(_rings(c, f"{where}[{i}]") for i, c in enumerate(_list(coords, where)))
    pieces = [np.stack([xy[:-1], xy[1:]], axis=1) for xy in lines]
    pieces += [np.stack([r[:-1], r[1:]], axis=1) for rings in polygons for r in rings]
    return Walls(np.concatenate(pieces) if pieces else np.empty((0, 2, 2)), tuple(polygons))


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise FloorPlanError(f"{where}: expected a list, got {excerpt(value)}")
    return value


def _positions(value: Any, where: str, least: int) -> FloatArray:
    try:
        xy = np.array([c[:2] for c in _list(value, where)], dtype=np.float64)
    except (TypeError, ValueError, IndexError, KeyError, OverflowError) as err:
        raise FloorPlanError(f"{where}: expected [x, y] positions") from err
    if xy.ndim != 2 or xy.shape[0] < least or xy.shape[1] != 2 or not np.isfinite(xy).all():
        raise FloorPlanError(f"{where}: expected at least {least} finite [x, y] positions")
    if np.abs(xy).max() > MAX_COORDINATE_M:
        raise FloorPlanError(f"{where}: expected coordinates of at most {MAX_COORDINATE_M:g} m")
    return xy


def _rings(value: Any, where: str) -> tuple[FloatArray, ...]:
    rings = []
    for i, ring in enumerate(_list(value, where)):
        xy = _positions(ring, f"{where}[{i}]", 3)
        rings.append(xy if np.array_equal(xy[0], xy[-1]) else np.vstack([xy, xy[:1]]))
    if not rings:
        raise FloorPlanError(f"{where}: expected at least one ring")
    return tuple(rings)


def _inside_rings(xy: FloatArray, rings: Iterable[FloatArray]) -> bool:
    """Even-odd rule over all rings: inside the exterior and outside every hole."""
    x, y = float(xy[0]), float(xy[1])
    crossings = 0
    for ring in rings:
        a, b = ring[:-1], ring[1:]
        straddle = (a[:, 1] > y) != (b[:, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        crossings += int(np.count_nonzero(straddle & (at > x)))
    return crossings % 2 == 1


def _point_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distances from points ``p`` (k, 2) to segments ``a``-``b`` (k, 2)."""
    return nearest_on_segments(p, a, b)[0]


def _segment_distances(a: FloatArray, b: FloatArray, segs: FloatArray) -> FloatArray:
    """Distance from segment ``a``-``b`` to every segment of ``segs`` (k, 2, 2)."""
    c, d = segs[:, 0], segs[:, 1]
    a_ = np.broadcast_to(a, c.shape)
    b_ = np.broadcast_to(b, c.shape)
    dist = np.minimum.reduce(
        [
            _point_segment(a_, c, d),
            _point_segment(b_, c, d),
            _point_segment(c, a_, b_),
            _point_segment(d, a_, b_),
        ]
    )
    return np.where(_crosses(a_, b_, c, d), 0.0, dist)


def _cross(o: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    return np.asarray(
        (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1])
        - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0]),
        dtype=np.float64,
    )


def _crosses(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> NDArray[np.bool_]:
    """Whether segments ``a``-``b`` and ``c``-``d`` cross at a point inside both."""
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    return np.asarray((d1 * d2 < 0) & (d3 * d4 < 0), dtype=np.bool_)
