"""A snap's outputs: ``summary.json``, ``path.csv`` and ``path.geojson``.

- ``summary.json``: the method, the metric, the intersections in order (the start first,
  those passed straight through included), where the path turned back between
  intersections, the excursions off the map (with ``excursions``, and the heading drift
  per metre taken out of the log before, ``curvature_bias_deg_per_m``), with
  ``excursions="auto"`` whether excursions were tried and taken (``excursions_auto``:
  ``tried``, ``taken``, ``off_map_fraction``, ``excursions``, ``reason``; else null), the
  score, and one record per segment with its times, the run it was snapped to and the
  corrections the snap needed (``null`` for an excursion, which was not matched to a
  hallway).
- ``path.csv``: ``t,x,y,theta``, one row per odometry sample (metres, radians).
- :func:`path_geojson`: the path as a LineString (metres in the map frame, with the time
  of each vertex), the intersections passed as Points and the excursions as
  LineStrings, in one FeatureCollection; :mod:`hallsnap.io.layers` writes it as a file
  per kind (``path.geojson``, ``intersections.geojson``, ``excursions.geojson``), which
  :func:`read_path` reads back.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, OdometryError, excerpt
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.gis import Placement
from hallsnap.io.text import MAX_LINE_CHARS, check_not_binary, read_json
from hallsnap.io.textfmt import write_csv
from hallsnap.map import HallwayMap
from hallsnap.noise import noise_of
from hallsnap.path import SnappedPath
from hallsnap.pipeline import PathMatch
from hallsnap.search import SnappedSegment, SnapResult
from hallsnap.turnarounds import route_of, turnarounds

__all__ = [
    "path_columns",
    "path_geojson",
    "read_path",
    "read_path_csv",
    "summary_dict",
    "write_path_csv",
]


def summary_dict(match: PathMatch) -> dict[str, Any]:
    """The ``summary.json`` document for a snap, with its coarse noise and doubtful snaps.

    Ids are those of the map snapped onto (:attr:`PathMatch.hmap`).  ``intersections``
    are the path's :func:`~hallsnap.turnarounds.waypoints`: turnaround points it only passed
    are left out, so are they from each segment's ``via``; ``turnarounds`` lists where it
    turned back between intersections.
    """
    hmap, result = match.hmap, match.result
    ids = hmap.ids
    noise = noise_of(result)
    doubts = {d.segment: d.reason for d in noise.doubtful}
    route = route_of(hmap, result)
    turn = hmap.turnaround.tolist()  # per point, as plain bools: quick to look up
    check = match.excursion_check
    return {
        "method": result.method,
        "metric": result.metric,
        "map": hmap.name,
        "start": {
            "intersection": ids[route[0]],
            "x": float(result.start.xy_m[0]),
            "y": float(result.start.xy_m[1]),
            "heading_deg": float(np.degrees(result.start.heading_rad)),
        },
        "intersections": [ids[i] for i in route],
        "turnarounds": [
            {
                "t": u.t_s,
                "hallway": [ids[u.hallway[0]], ids[u.hallway[1]]],
                "offset_m": round(u.offset_m, 4),
                "xy_m": [round(u.xy_m[0], 4), round(u.xy_m[1], 4)],
            }
            for u in turnarounds(match)
        ],
        "excursions": [_excursion_dict(ids, s) for s in result.segments if s.off_map],
        "curvature_bias_deg_per_m": round(float(np.degrees(match.curvature_bias_rad_per_m)), 4),
        "excursions_auto": None if check is None else check.as_dict(),
        "score": result.score,
        "noise": noise.as_dict(),
        "segments": [
            {
                "index": s.segment.index,
                "t_start": s.segment.t_start,
                "t_end": s.segment.t_end,
                "from": ids[s.nodes[0]],
                "to": _landed(ids, s),
                "via": [ids[i] for i in s.nodes[1:-1] if not turn[i]],
                "off_map": s.off_map,
                "dM": s.segment.length_m,
                "dR": s.segment.turn_rad,
                "hM": s.hm_m,
                "hR": _number(s.hr_rad),
                "reversing": s.segment.length_m < 0,
                "weak_turn": s.segment.weak and k > 0,
                "joined_turns_rad": list(s.segment.joined_turns_rad),
                "motion_error": _number(s.motion_error),
                "rotation_error_rad": _number(s.rotation_error_rad),
                "cost": s.cost,
                "doubtful": k in doubts,
                "doubt": doubts.get(k),
            }
            for k, s in enumerate(result.segments)
        ],
    }


def _excursion_dict(ids: Sequence[str], s: SnappedSegment) -> dict[str, Any]:
    """An excursion off the map: when, where it left and came back, how far it went."""
    return {
        "t_start": s.segment.t_start,
        "t_end": s.segment.t_end,
        "from": ids[s.nodes[0]],
        "to": _landed(ids, s),
        "travel_m": round(s.dm_m, 4),
    }


def _landed(ids: Sequence[str], s: SnappedSegment) -> str | None:
    """Where a segment ends: ``None`` for an excursion that the log ends in."""
    return None if s.off_map and len(s.nodes) == 1 else ids[s.nodes[-1]]


def _number(value: float) -> float | None:
    """``value``, or ``None`` (JSON ``null``) for NaN, which JSON has no word for."""
    return None if np.isnan(value) else value


def path_columns(poses: SnappedPath) -> dict[str, tuple[NDArray[np.float64], int]]:
    """The columns of ``path.csv`` by name, each with the decimals it is written with.

    The viewer (:mod:`hallsnap.viewer`) shows every column here beyond the pose.
    """
    return {"t": (poses.t, 6), "x": (poses.x, 4), "y": (poses.y, 4), "theta": (poses.theta, 6)}


def write_path_csv(path: str | os.PathLike[str], poses: SnappedPath) -> None:
    """Write ``t,x,y,theta`` (microseconds, 0.1 mm, microradians)."""
    columns = path_columns(poses)
    with open_atomic(path) as f:
        write_csv(f, list(columns), list(columns.values()))


def read_path_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], ...]:
    """Read poses ``(t, x, y, theta)`` from a CSV with those columns, found by name.

    Other columns are ignored; empty and ``nan`` positions are NaN (no position).
    """
    p = check_readable(path, "path")
    with p.open("rb") as f:
        check_not_binary(p, f.read(65536), "a text CSV path")
    with p.open("r", encoding="utf-8-sig", errors="replace") as f:
        header = f.readline(MAX_LINE_CHARS)
    names = [h.strip().lower() for h in header.split(",")]
    missing = [c for c in ("t", "x", "y", "theta") if c not in names]
    if missing:
        raise OdometryError(
            f"{p} line 1: expected columns t,x,y,theta, found {excerpt(header.strip())}"
        )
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
    except (ValueError, UnicodeDecodeError) as err:
        raise OdometryError(
            f"{p}: expected numbers in columns t,x,y,theta: {excerpt(str(err), limit=200)}"
        ) from err
    if data.shape[0] == 0:
        raise OdometryError(f"{p}: expected poses after the header, got none")
    if not np.isfinite(data[:, 0]).all():
        row = int(np.argmax(~np.isfinite(data[:, 0])))
        raise OdometryError(f"{p}: row {row + 1}: column t: expected a finite time")
    if np.isinf(data[:, 1:]).any():
        raise OdometryError(f"{p}: expected finite positions (or empty / nan), found inf")
    return tuple(np.ascontiguousarray(c) for c in data.T)


def read_path(path: str | os.PathLike[str]) -> SnappedPath:
    """Read a snapped path back: ``path.csv`` and, beside it, ``path.geojson``.

    ``path.geojson`` gives the polyline's vertices and their times, so that positions
    between samples are interpolated along the hallways even at turns, and
    ``excursions.geojson`` (or, in older runs, ``path.geojson`` itself) the time spans
    of excursions off the map (:attr:`SnappedPath.off_map`).  Without it every
    sample is taken as a vertex, which cuts corners by at most a sample's travel.
    Rows with NaN positions (no position there) are allowed.
    """
    p = check_readable(path, "path")
    t, x, y, theta = read_path_csv(p)
    geo = p.with_name("path.geojson") if p.name == "path.csv" else p.with_suffix(".geojson")
    if not geo.is_file():
        ok = np.isfinite(x) & np.isfinite(y)
        return SnappedPath(t, x, y, theta, np.column_stack([x[ok], y[ok]]), t[ok])
    xy, vt, away = _vertices(geo)
    beside = geo.with_name("excursions.geojson")
    if beside.is_file():
        away += _excursion_spans(beside)
    off = np.zeros(t.size, dtype=bool)
    for start, end in away:
        off |= (t >= start) & (t <= end)
    return SnappedPath(t, x, y, theta, xy, vt, off)


def _vertices(
    geo: pathlib.Path,
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[tuple[float, float]]]:
    """The path's vertices (map frame) and their times, and the time spans of excursions.

    The excursions are those in the file itself, as hallsnap wrote them before they had
    a file of their own.  Coordinates placed in the world are taken back to the map
    frame by the file's ``placement`` (:mod:`hallsnap.io.gis`).
    """
    doc = read_json(geo, "path GeoJSON")
    try:
        lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
        line = next(f for f in lines if f["properties"].get("kind", "path") == "path")
        xy = np.asarray(line["geometry"]["coordinates"], dtype=np.float64).reshape(-1, 2)
        vt = np.asarray(line["properties"]["times"], dtype=np.float64)
        away = _spans(lines)
    except _MALFORMED as err:
        raise InputFileError(
            f"{geo}: expected hallsnap's path.geojson (a LineString with 'times')"
        ) from err
    if "placement" in doc:
        x, y = Placement.from_dict(doc["placement"], str(geo)).to_map(xy[:, 0], xy[:, 1])
        xy = np.column_stack([x, y])
    if vt.shape != (xy.shape[0],):
        raise InputFileError(
            f"{geo}: expected one time per vertex, got {vt.size} for {xy.shape[0]}"
        )
    if not (np.isfinite(xy).all() and np.isfinite(vt).all() and np.all(np.diff(vt) >= 0)):
        raise InputFileError(f"{geo}: expected finite vertices and times that never go back")
    return xy, vt, away


_MALFORMED = (
    ValueError,
    KeyError,
    TypeError,
    AttributeError,
    StopIteration,
    IndexError,
    OverflowError,
)  # what reading fields of a JSON document of the wrong shape raises


def _excursion_spans(geo: pathlib.Path) -> list[tuple[float, float]]:
    """The time spans of the excursions in hallsnap's ``excursions.geojson``."""
    doc = read_json(geo, "excursions GeoJSON")
    try:
        return _spans(doc["features"])
    except _MALFORMED as err:
        raise InputFileError(
            f"{geo}: expected hallsnap's excursions.geojson (with t_start, t_end)"
        ) from err


def _spans(features: list[dict[str, Any]]) -> list[tuple[float, float]]:
    return [
        (float(f["properties"]["t_start"]), float(f["properties"]["t_end"]))
        for f in features
        if f["properties"].get("kind") == "excursion"
    ]


def path_geojson(match: PathMatch) -> dict[str, Any]:
    """The path as a GeoJSON FeatureCollection (coordinates in metres, map frame).

    The path's LineString (``kind`` ``"path"``) leaves out the turnaround points passed
    straight through (each in the middle of a straight piece), but not where an excursion
    leaves or lands, and jumps across an excursion off the map; each excursion is a
    LineString of its own (``kind`` ``"excursion"``, with the ``t_start``, ``t_end``,
    ``from``, ``to`` and ``travel_m`` of ``summary.json``'s ``excursions``), through its
    samples.  Its Points are the path's
    :func:`~hallsnap.turnarounds.waypoints`, in the order first reached, with their
    places in the order (``order``): each intersection once (``kind`` ``"intersection"``,
    where the map has it), and each turn back between intersections (``"turnaround"``,
    where the path turned, as :func:`~hallsnap.turnarounds.turnarounds` has it).  A path
    that never leaves its first point, a turnaround point (a log all off the map from a
    start between intersections), has no Point.
    """
    hmap, result, poses = match.hmap, match.result, match.path
    keep = _corners(hmap, result)  # a vertex per intersection reached
    line = {
        "type": "Feature",
        "properties": {
            "kind": "path",
            "method": result.method,
            "metric": result.metric,
            "units": "m",
            "times": poses.vertices_t[keep].round(6).tolist(),
        },
        "geometry": {
            "type": "LineString",
            "coordinates": poses.vertices_xy_m[keep].round(4).tolist(),
        },
    }
    passed = np.asarray(route_of(hmap, result), dtype=np.int64)
    return {
        "type": "FeatureCollection",
        "features": [line, *_waypoints(match, passed), *_excursions(match)],
    }


def _waypoints(match: PathMatch, passed: NDArray[np.int64]) -> list[dict[str, Any]]:
    """A Point per intersection, in the order first reached, and per turn back, as placed."""
    hmap = match.hmap
    first = np.unique(passed, return_index=True)[1]
    seen = passed[np.sort(first)].tolist()  # in the order first reached
    points = [
        _point("intersection", hmap.ids[i], np.flatnonzero(passed == i).tolist(), hmap.xy_m[i])
        for i in seen
        if not hmap.turnaround[i]
    ]
    backs = np.flatnonzero(hmap.turnaround[passed]).tolist() if passed.size > 1 else []
    for k, u in zip(backs, turnarounds(match), strict=True):  # a lone point is no turn back
        points.append(_point("turnaround", hmap.ids[u.node], [k], u.xy_m))
    return sorted(points, key=lambda f: f["properties"]["order"][0])


def _point(kind: str, name: str, order: list[int], xy_m: Any) -> dict[str, Any]:
    props = {"kind": kind, "id": name, "order": order}
    geometry = {"type": "Point", "coordinates": [round(float(v), 4) for v in xy_m]}
    return {"type": "Feature", "properties": props, "geometry": geometry}


def _excursions(match: PathMatch) -> list[dict[str, Any]]:
    """A LineString per excursion off the map: where it left, then its samples' positions."""
    ids, path, out = match.hmap.ids, match.path, []
    vertex = 0  # the path's vertex each piece starts at (see SnappedPath)
    for s in match.result.segments:
        start, vertex = vertex, vertex + len(s.nodes) - 1
        if not s.off_map:
            continue
        i, j = s.segment.i_start, s.segment.i_end
        left = path.vertices_xy_m[start]  # where it left, as placed
        xy = np.vstack([left, np.column_stack([path.x[i:j], path.y[i:j]])])
        props = {"kind": "excursion", **_excursion_dict(ids, s)}
        geometry = {"type": "LineString", "coordinates": xy.round(4).tolist()}
        out.append({"type": "Feature", "properties": props, "geometry": geometry})
    return out


def _corners(hmap: HallwayMap, result: SnapResult) -> NDArray[np.bool_]:
    """Which vertices of a path to keep: not the turnaround points it went straight through.

    The path's vertices are its start and every segment's ``nodes[1:]`` (see
    :class:`SnappedPath`).  Where an excursion leaves and lands stay, since the line
    jumps between them.
    """
    at = np.asarray(result.intersections, dtype=np.int64)
    keep: NDArray[np.bool_] = ~hmap.turnaround[at]
    keep[1:-1] |= at[:-2] == at[2:]  # turned back there
    vertex = 0
    for s in result.segments:
        if s.off_map:
            keep[vertex : vertex + len(s.nodes)] = True
        vertex += len(s.nodes) - 1
    keep[[0, -1]] = True
    return keep
