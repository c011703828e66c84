"""Give timestamped readings a place on the map (paper, section 1: mapping what a device senses).

A :class:`~hallsnap.path.SnappedPath` says where the device was at each odometry sample.
A reading taken at time ``t`` lies on the path between the two samples around ``t``; it is
placed by interpolating the distance travelled *along the path* (not x and y, which would
cut corners at turns), then finding the hallway that stretch of path lies on and the
offset along it from the hallway's first end (as the map lists it).

Readings outside the path's time span get no position (status ``before_path`` or
``after_path``), nor do readings between two samples of which one has no position (status
``off_map``, for a path that leaves the map); nothing is extrapolated.  A reading next to
a sample on an excursion off the map (:attr:`SnappedPath.off_map`, a room) is placed on
the straight line between the samples around it, on no hallway (status ``excursion``).

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, snap_odometry, start_at_node, walk_odometry
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 10)],
...                                [("A", "B"), ("B", "C")])
>>> odo = walk_odometry(hmap, ["A", "B", "C"], rng=np.random.default_rng(0))
>>> path = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0)).path
>>> found = locate_readings(hmap, path, [5.0, 25.0, 99.0])
>>> found.x.round(2).tolist(), found.status.tolist()
([5.0, 20.0, nan], ['ok', 'ok', 'after_path'])
>>> found.hallway_from.tolist(), found.hallway_to.tolist(), found.offset_m.round(2).tolist()
(['A', 'B', ''], ['B', 'C', ''], [5.0, 3.95, nan])

The same columns, by the same names, as ``readings.csv`` has them (a table for pandas:
``pandas.DataFrame(found.columns())``):

>>> list(found.columns())
['x', 'y', 'hallway_from', 'hallway_to', 'offset_m', 'status']
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.errors import OdometryError
from hallsnap.geometry import nearest_on_segments
from hallsnap.map import HallwayMap
from hallsnap.path import SnappedPath

__all__ = ["COLUMNS", "Located", "ReadingStatus", "hallway_profile", "locate_readings"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
COLUMNS = ("x", "y", "hallway_from", "hallway_to", "offset_m", "status")
"""The located columns, as :class:`Located` and ``readings.csv`` name them."""
OFF_POLYLINE_M = 1e-3  # a sample this far off its piece of the polyline left it (path.csv
# is written to 0.1 mm, so a path read back is off by that much on a rotated map)


class ReadingStatus(str, Enum):
    """Why a reading has, or has not, a position."""

    OK = "ok"
    BEFORE_PATH = "before_path"
    AFTER_PATH = "after_path"
    OFF_MAP = "off_map"
    EXCURSION = "excursion"


@dataclass(frozen=True, slots=True, eq=False)
class Located:
    """Where each reading was taken.

    Attributes
    ----------
    x, y : ndarray, shape (k,)
        Position in the map frame (m); NaN where the reading has none.
    hallway_from, hallway_to : ndarray of str, shape (k,)
        Ids of the two intersections of the hallway the reading lies on, in the order
        the map lists them; empty where it is on none.
    offset_m : ndarray, shape (k,)
        Distance along that hallway from ``hallway_from``; NaN where on none.
    status : ndarray of str, shape (k,)
        A :class:`ReadingStatus` value per reading.
    hallway_index : ndarray of int, shape (k,)
        The same hallway as a row of ``hmap.hallways`` (to index the map's arrays); -1
        where on none.  Not a column of ``readings.csv``: a row number means nothing
        outside this map object.
    """

    x: FloatArray
    y: FloatArray
    hallway_from: NDArray[np.str_]
    hallway_to: NDArray[np.str_]
    offset_m: FloatArray
    status: NDArray[np.str_]
    hallway_index: IntArray

    def __len__(self) -> int:
        return int(self.x.size)

    def columns(self) -> dict[str, NDArray[Any]]:
        """The located columns of ``readings.csv``, by name, in its order."""
        return {name: getattr(self, name) for name in COLUMNS}

    @property
    def ok(self) -> NDArray[np.bool_]:
        """Which readings have a position on a hallway."""
        return np.asarray(self.status == ReadingStatus.OK.value)

    @property
    def placed(self) -> NDArray[np.bool_]:
        """Which readings have a position: on a hallway, or on an excursion off the map."""
        return np.asarray(np.isfinite(self.x))


def locate_readings(hmap: HallwayMap, path: SnappedPath, t: ArrayLike) -> Located:
    """Place readings taken at times ``t`` on a snapped path.

    Parameters
    ----------
    hmap : HallwayMap
        The map whose hallways the readings are put on: the one the path was snapped
        onto, or the caller's map without its turnaround points (each stretch of path is
        matched to the nearest hallway, so both place readings alike; the caller's map
        names the building's hallways, as ``hallsnap snap`` does).
    path : SnappedPath
        From :func:`hallsnap.place_samples` or :func:`hallsnap.io.read_path`.
    t : array_like, shape (k,)
        Reading times, seconds, on the odometry's clock; any order.

    Returns
    -------
    Located
    """
    times = np.asarray(t, dtype=np.float64)
    if times.ndim != 1 or not np.isfinite(times).all():
        raise OdometryError("reading times: expected a 1-D array of finite numbers")
    arc = _sample_arc(path)
    status = _status(path, times)
    ok = status == ReadingStatus.OK.value
    at = np.interp(times[ok], path.t, arc)
    vx, vy, v_arc = path.vertices_xy_m[:, 0], path.vertices_xy_m[:, 1], _vertex_arc(path)
    piece = np.clip(np.searchsorted(v_arc, at, side="right") - 1, 0, max(v_arc.size - 2, 0))
    x = np.full(times.size, np.nan)
    y = np.full(times.size, np.nan)
    x[ok], y[ok] = np.interp(at, v_arc, vx), np.interp(at, v_arc, vy)
    hallway = np.full(times.size, -1, dtype=np.int64)
    hallway[ok] = _piece_hallways(hmap, path)[piece]
    _off_the_polyline(hmap, path, times, ok, (x, y, hallway))
    start = hmap.xy_m[hmap.hallways[np.maximum(hallway, 0), 0]]
    offset = np.where(ok, np.hypot(x - start[:, 0], y - start[:, 1]), np.nan)
    away = status == ReadingStatus.EXCURSION.value
    x[away], y[away] = (
        np.interp(times[away], path.t, path.x),
        np.interp(times[away], path.t, path.y),
    )
    ends = _end_ids(hmap, hallway)
    return Located(x, y, ends[0], ends[1], offset, status, hallway)


def _end_ids(hmap: HallwayMap, hallway: IntArray) -> tuple[NDArray[np.str_], NDArray[np.str_]]:
    """The ids of each hallway's two ends; empty strings for -1 (on no hallway)."""
    ids = np.array([*hmap.ids, ""])
    rows = np.vstack([hmap.hallways, [[-1, -1]]])  # row -1: no hallway, id -1: ""
    ends = rows[hallway]
    return ids[ends[:, 0]], ids[ends[:, 1]]


def _off_the_polyline(
    hmap: HallwayMap,
    path: SnappedPath,
    times: FloatArray,
    ok: NDArray[np.bool_],
    placed: tuple[FloatArray, FloatArray, IntArray],
) -> None:
    """Readings next to a sample off the path's polyline (a side trip): between the samples.

    Such a sample lies on a hallway the polyline does not follow, so the reading is put
    on the straight line between the samples around it, and on the hallway nearest to
    that point; ``placed`` (x, y and hallway of every reading) is updated in place.
    """
    off = _off_polyline_samples(path)
    if not off.any():
        return
    after = np.clip(np.searchsorted(path.t, times, side="left"), 0, path.t.size - 1)
    before = np.clip(np.searchsorted(path.t, times, side="right") - 1, 0, path.t.size - 1)
    near = np.flatnonzero(ok & (off[before] | off[after]))
    if not near.size:
        return
    b, a = before[near], after[near]
    span = path.t[a] - path.t[b]
    w = np.where(span > 0, (times[near] - path.t[b]) / np.where(span > 0, span, 1.0), 0.0)
    x, y, hallway = placed
    x[near] = path.x[b] + w * (path.x[a] - path.x[b])
    y[near] = path.y[b] + w * (path.y[a] - path.y[b])
    ends = hmap.xy_m[hmap.hallways]
    points = np.c_[x[near], y[near]]
    for lo in range(0, near.size, 4096):  # bounded memory on large maps
        chunk = points[lo : lo + 4096, None, :]
        gap, _ = nearest_on_segments(chunk, ends[:, 0], ends[:, 1])
        hallway[near[lo : lo + 4096]] = np.argmin(gap, axis=1)


def _off_polyline_samples(path: SnappedPath) -> NDArray[np.bool_]:
    """Which samples lie off the piece of the path's polyline they are timed on."""
    v = path.vertices_xy_m
    if v.shape[0] < 2:
        return np.zeros(path.t.size, dtype=np.bool_)
    piece = np.clip(np.searchsorted(path.vertices_t, path.t, side="right") - 1, 0, v.shape[0] - 2)
    gap, _ = nearest_on_segments(np.c_[path.x, path.y], v[piece], v[piece + 1])
    return np.asarray(gap > OFF_POLYLINE_M, dtype=np.bool_)


def _status(path: SnappedPath, times: FloatArray) -> NDArray[np.str_]:
    status = np.full(times.size, ReadingStatus.OK.value, dtype="<U11")
    status[times < path.t[0]] = ReadingStatus.BEFORE_PATH.value
    status[times > path.t[-1]] = ReadingStatus.AFTER_PATH.value
    if path.off_map.any():
        inside = (times >= path.t[0]) & (times <= path.t[-1])
        after = np.clip(np.searchsorted(path.t, times, side="left"), 0, path.t.size - 1)
        before = np.clip(np.searchsorted(path.t, times, side="right") - 1, 0, path.t.size - 1)
        away = inside & (path.off_map[after] | path.off_map[before])
        status[away] = ReadingStatus.EXCURSION.value
    missing = ~np.isfinite(path.x) | ~np.isfinite(path.y)
    if missing.any():
        inside = (times >= path.t[0]) & (times <= path.t[-1])
        after = np.clip(np.searchsorted(path.t, times, side="left"), 0, path.t.size - 1)
        before = np.clip(np.searchsorted(path.t, times, side="right") - 1, 0, path.t.size - 1)
        status[inside & (missing[after] | missing[before])] = ReadingStatus.OFF_MAP.value
    return status


def _vertex_arc(path: SnappedPath) -> FloatArray:
    step = np.hypot(*np.diff(path.vertices_xy_m, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(step)])


def _sample_arc(path: SnappedPath) -> FloatArray:
    """Distance along the path's polyline of every sample.

    Between the times of vertex ``k`` and ``k + 1`` a sample is on piece ``k``, so its arc
    is that piece's start plus its distance from vertex ``k``: exact at turns, where the
    straight line between two samples would cut the corner.
    """
    v = path.vertices_xy_m
    v_arc = _vertex_arc(path)
    if v.shape[0] < 2:
        return np.zeros(path.t.size)
    piece = np.clip(np.searchsorted(path.vertices_t, path.t, side="right") - 1, 0, v.shape[0] - 2)
    along = np.hypot(path.x - v[piece, 0], path.y - v[piece, 1])
    length = np.diff(v_arc)[piece]
    return np.asarray(v_arc[piece] + np.minimum(along, length), dtype=np.float64)


def _piece_hallways(hmap: HallwayMap, path: SnappedPath) -> IntArray:
    """The hallway each piece of the path's polyline lies on: the nearest to its middle."""
    v = path.vertices_xy_m
    if v.shape[0] < 2:
        v = np.vstack([v, v])
    middle = (v[:-1] + v[1:]) / 2
    a, b = hmap.xy_m[hmap.hallways[:, 0]], hmap.xy_m[hmap.hallways[:, 1]]
    out = np.empty(middle.shape[0], dtype=np.int64)
    for lo in range(0, middle.shape[0], 4096):  # bounded memory on large maps
        gap, _ = nearest_on_segments(middle[lo : lo + 4096, None, :], a, b)
        out[lo : lo + 4096] = np.argmin(gap, axis=1)
    return out


def hallway_profile(
    hmap: HallwayMap, located: Located, values: NDArray[np.float64], *, bin_m: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean value per ``bin_m`` of every hallway, as line pieces and their values.

    Returns
    -------
    pieces : ndarray, shape (k, 2, 2)
        Start and end of each occupied bin, along its hallway.
    means : ndarray, shape (k,)
        The mean of the readings in it.
    """
    use = located.ok & np.isfinite(values)
    hall = located.hallway_index[use]
    length = hmap.hallway_lengths_m()
    bins = np.minimum(np.floor(located.offset_m[use] / bin_m), np.floor(length[hall] / bin_m))
    key, which = np.unique(np.column_stack([hall, bins]), axis=0, return_inverse=True)
    means = np.bincount(which.ravel(), weights=values[use]) / np.bincount(which.ravel())
    h, b = key[:, 0].astype(np.int64), key[:, 1]
    a = hmap.xy_m[hmap.hallways[h, 0]]
    unit = (hmap.xy_m[hmap.hallways[h, 1]] - a) / length[h, None]
    lo = np.minimum(b * bin_m, length[h])[:, None]
    hi = np.minimum((b + 1) * bin_m, length[h])[:, None]
    return np.stack([a + lo * unit, a + hi * unit], axis=1), means
