"""A snap's outputs: ``summary.json``, ``path.csv`` and ``path.geojson``.

- ``summary.json``: the method, the metric, the intersections in order (the start first,
  those passed straight through included), the score, and one record per segment with its
  times, the run it was snapped to and the corrections the snap needed.
- ``path.csv``: ``t,x,y,theta``, one row per odometry sample (metres, radians).
- ``path.geojson``: the path as a LineString (metres in the map frame, with the time of
  each vertex) and the intersections passed as Points.
"""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, OdometryError
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.textfmt import write_csv
from hallsnap.map import HallwayMap
from hallsnap.noise import noise_of
from hallsnap.path import SnappedPath
from hallsnap.search.result import SnapResult

__all__ = ["path_geojson", "read_path", "read_path_csv", "summary_dict", "write_path_csv"]


def summary_dict(hmap: HallwayMap, result: SnapResult) -> dict[str, Any]:
    """The ``summary.json`` document for a snap, with its coarse noise and doubtful snaps."""
    ids = hmap.ids
    noise = noise_of(result)
    doubts = {d.segment: d.reason for d in noise.doubtful}
    return {
        "method": result.method,
        "metric": result.metric,
        "map": hmap.name,
        "start": {
            "intersection": ids[result.start.node],
            "x": float(result.start.xy_m[0]),
            "y": float(result.start.xy_m[1]),
            "heading_deg": float(np.degrees(result.start.heading_rad)),
        },
        "intersections": [ids[i] for i in result.intersections],
        "score": result.score,
        "noise": noise.as_dict(),
        "segments": [
            {
                "index": s.segment.index,
                "t_start": s.segment.t_start,
                "t_end": s.segment.t_end,
                "from": ids[s.nodes[0]],
                "to": ids[s.nodes[-1]],
                "via": [ids[i] for i in s.nodes[1:-1]],
                "dM": s.segment.length_m,
                "dR": s.segment.turn_rad,
                "hM": s.hm_m,
                "hR": s.hr_rad,
                "reversing": s.segment.length_m < 0,
                "motion_error": s.motion_error,
                "rotation_error_rad": s.rotation_error_rad,
                "cost": s.cost,
                "doubtful": k in doubts,
                "doubt": doubts.get(k),
            }
            for k, s in enumerate(result.segments)
        ],
    }


def write_path_csv(path: str | os.PathLike[str], poses: SnappedPath) -> None:
    """Write ``t,x,y,theta`` (microseconds, 0.1 mm, microradians)."""
    columns = [(poses.t, 6), (poses.x, 4), (poses.y, 4), (poses.theta, 6)]
    with open_atomic(path) as f:
        write_csv(f, ["t", "x", "y", "theta"], columns)


def read_path_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], ...]:
    """Read poses ``(t, x, y, theta)`` from a CSV with those columns, found by name.

    Other columns are ignored; empty and ``nan`` positions are NaN (no position).
    """
    p = check_readable(path, "path")
    with p.open("r", encoding="utf-8-sig", errors="replace") as f:
        header = f.readline()
    names = [h.strip().lower() for h in header.split(",")]
    missing = [c for c in ("t", "x", "y", "theta") if c not in names]
    if missing:
        raise OdometryError(f"{p} line 1: expected columns t,x,y,theta, found {header.strip()}")
    usecols = [names.index(c) for c in ("t", "x", "y", "theta")]
    try:
        data = np.loadtxt(
            p,
            delimiter=",",
            skiprows=1,
            ndmin=2,
            usecols=usecols,
            converters=lambda s: float(s.strip() or "nan"),
        )
    except ValueError as err:
        raise OdometryError(f"{p}: expected numbers in columns t,x,y,theta: {err}") from err
    return tuple(np.ascontiguousarray(c) for c in data.T)


def read_path(path: str | os.PathLike[str]) -> SnappedPath:
    """Read a snapped path back: ``path.csv`` and, beside it, ``path.geojson``.

    ``path.geojson`` gives the polyline's vertices and their times, so that positions
    between samples are interpolated along the hallways even at turns.  Without it every
    sample is taken as a vertex, which cuts corners by at most a sample's travel.
    Rows with NaN positions (no position there) are allowed.
    """
    p = check_readable(path, "path")
    t, x, y, theta = read_path_csv(p)
    geo = p.with_name("path.geojson") if p.name == "path.csv" else p.with_suffix(".geojson")
    if geo.is_file():
        xy, vt = _vertices(geo)
    else:
        ok = np.isfinite(x) & np.isfinite(y)
        xy, vt = np.column_stack([x[ok], y[ok]]), t[ok]
    return SnappedPath(t, x, y, theta, xy, vt)


def _vertices(geo: pathlib.Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    try:
        doc = json.loads(geo.read_text(encoding="utf-8"))
        line = next(f for f in doc["features"] if f["geometry"]["type"] == "LineString")
        xy = np.asarray(line["geometry"]["coordinates"], dtype=np.float64).reshape(-1, 2)
        vt = np.asarray(line["properties"]["times"], dtype=np.float64)
    except (ValueError, KeyError, TypeError, StopIteration) as err:
        raise InputFileError(
            f"{geo}: expected hallsnap's path.geojson (a LineString with 'times')"
        ) from err
    if vt.shape != (xy.shape[0],):
        raise InputFileError(
            f"{geo}: expected one time per vertex, got {vt.size} for {xy.shape[0]}"
        )
    return xy, vt


def path_geojson(hmap: HallwayMap, result: SnapResult, poses: SnappedPath) -> dict[str, Any]:
    """The path as a GeoJSON FeatureCollection (coordinates in metres, map frame)."""
    line = {
        "type": "Feature",
        "properties": {
            "kind": "path",
            "method": result.method,
            "metric": result.metric,
            "units": "m",
            "times": poses.vertices_t.round(6).tolist(),
        },
        "geometry": {"type": "LineString", "coordinates": poses.vertices_xy_m.round(4).tolist()},
    }
    passed = np.asarray(result.intersections, dtype=np.int64)
    first = np.unique(passed, return_index=True)[1]
    seen = passed[np.sort(first)].tolist()  # in the order first reached
    points = [
        {
            "type": "Feature",
            "properties": {
                "kind": "intersection",
                "id": hmap.ids[i],
                "order": np.flatnonzero(passed == i).tolist(),
            },
            "geometry": {"type": "Point", "coordinates": hmap.xy_m[i].tolist()},
        }
        for i in seen
    ]
    return {"type": "FeatureCollection", "features": [line, *points]}
