"""A time-stamped pose on the map for every odometry sample.

A snapped segment says which straight run the device followed, not where it was at each
instant.  Each sample is placed along its segment's run in proportion to its progress
within the segment: its dead-reckoned displacement from where the segment begins,
projected onto the segment's chord (the straight line from its first to its last
dead-reckoned position), clipped to the run.  So samples taken while turning sit at the
intersection, a stop stays in place, and manoeuvring or wobble in one part of a segment
(travel that gets the device nowhere along the hallway) does not stretch the rest.  The
heading is the direction of the hallway the sample lies on.

All segments' runs are joined into one polyline with a running arc length, so the
placement is a single vectorised interpolation over the whole log.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.search.result import SnapResult
from hallsnap.segment_frame import segment_frame
from hallsnap.side_trips import side_trip_poses

__all__ = ["SnappedPath", "place_samples", "run_polyline"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class SnappedPath:
    """Poses in the map frame, one per odometry sample.

    Attributes
    ----------
    t, x, y, theta : ndarray, shape (n,)
        Time (s), position (m) and heading (rad, wrapped to (-pi, pi]).
    vertices_xy_m : ndarray, shape (k, 2)
        The polyline the path follows (start, every intersection passed, end).
    vertices_t : ndarray, shape (k,)
        Time of the first sample at each vertex.
    off_map : ndarray of bool, shape (n,)
        The samples on an excursion off the map (:mod:`hallsnap.search.excursions`): on
        no hallway, and not on the polyline.  All false by default (or if empty).
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    vertices_xy_m: FloatArray
    vertices_t: FloatArray
    off_map: NDArray[np.bool_] = dataclasses.field(default_factory=lambda: np.zeros(0, bool))

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "theta", "vertices_xy_m", "vertices_t"):
            view = np.asarray(getattr(self, name), dtype=np.float64).view()
            view.setflags(write=False)  # read-only here; the caller's array is untouched
            object.__setattr__(self, name, view)
        off = np.array(self.off_map, dtype=bool).reshape(-1)
        if off.size == 0:
            off = np.zeros(self.t.size, dtype=bool)
        if off.shape != self.t.shape:
            raise ValueError(f"off_map: expected {self.t.size} flags, got {off.size}")
        off.setflags(write=False)
        object.__setattr__(self, "off_map", off)

    def __len__(self) -> int:
        return int(self.t.size)


def place_samples(
    hmap: HallwayMap,
    odometry: Odometry,
    result: SnapResult,
    *,
    open_end: bool = False,
    side_trip_m: float = 1.0,
) -> SnappedPath:
    """Place every odometry sample on the snapped path.

    Parameters
    ----------
    hmap : HallwayMap
    odometry : Odometry
        The log the segments of ``result`` were cut from.
    result : SnapResult
    open_end : bool, keyword-only
        The last segment may stop short of its run: its samples are placed by their
        progress, scaled by the median ratio of run length to chord of the other
        segments (1 if there is no other), instead of being stretched over the whole run.
    side_trip_m : float, keyword-only
        A sample whose segment-aligned dead-reckoned position is at least this far (m)
        from its run, and nearer another hallway at one of the run's intersections, is
        placed on that hallway (a short trip into it and back, too short to be a
        segment of its own).  ``inf`` keeps every sample on its run.

    Returns
    -------
    SnappedPath

    Examples
    --------
    A 10 m corridor with a side hallway at 5 m; the device drives 3 m into it and back,
    turns too close together to cut the log there:

    >>> import numpy as np
    >>> from hallsnap import Segment, snap, start_at_node
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 5, 0), ("C", 10, 0),
    ...                                 ("D", 5, -10)], [("A", "B"), ("B", "C"), ("B", "D")])
    >>> q = np.pi / 2
    >>> dm = np.array([0, 5, 0, 3, 0, 3, 0, 5.0])
    >>> dr = np.array([0, 0, -q, 0, 2 * q, 0, -q, 0])
    >>> odo = Odometry(np.arange(8.0), dm, dr)
    >>> whole = Segment(0, 16.0, 0.0, 0, 8, 0.0, 7.0)
    >>> result = snap(hmap, [whole], start_at_node(hmap, "A", 0.0))
    >>> path = place_samples(hmap, odo, result)
    >>> path.x.tolist(), path.y.tolist()
    ([0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 10.0], [0.0, 0.0, 0.0, -3.0, -3.0, 0.0, 0.0, 0.0])
    """
    if not side_trip_m > 0:
        raise SnapError(f"side_trip_m: expected a positive distance, got {side_trip_m}")
    vx, vy, v_arc, seg_vertex = run_polyline(hmap, result)
    seg_arc = v_arc[seg_vertex]
    frame = segment_frame(hmap, odometry, result, open_end=open_end)
    counts = np.bincount(frame.segment, minlength=len(result.segments))
    run_m = np.array([s.hm_m for s in result.segments], dtype=np.float64)
    arc = np.clip(frame.along_m / np.repeat(run_m, counts), 0.0, 1.0)
    arc *= np.repeat(np.diff(seg_arc), counts)
    arc += np.repeat(seg_arc[:-1], counts)
    x, y = np.interp(arc, v_arc, vx), np.interp(arc, v_arc, vy)
    # the hallway a sample is on, within its own segment's run (a sample at a vertex
    # belongs to the run it is finishing or starting, not to its neighbour's)
    piece = np.searchsorted(v_arc, arc, side="right") - 1
    np.clip(
        piece,
        np.repeat(seg_vertex[:-1], counts),
        np.repeat(seg_vertex[1:] - 1, counts),
        out=piece,
    )
    theta = np.arctan2(np.diff(vy), np.diff(vx))[piece]
    if np.isfinite(side_trip_m):
        runs = [s.nodes for s in result.segments]
        off, off_x, off_y, off_theta = side_trip_poses(hmap, frame, runs, side_trip_m=side_trip_m)
        x[off], y[off], theta[off] = off_x, off_y, off_theta
    # the first sample at each vertex
    reached = np.searchsorted(np.maximum.accumulate(arc), v_arc - 1e-9, side="left")
    vt = odometry.t[np.minimum(reached, arc.size - 1)]
    return SnappedPath(odometry.t, x, y, theta, np.column_stack([vx, vy]), vt)


def run_polyline(
    hmap: HallwayMap, result: SnapResult
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
    """Vertices of all runs joined, their arc lengths, and where each segment's run starts.

    The last entry of the returned vertex indices is the final vertex.
    """
    points = [result.start.xy_m]
    seg_vertex = [0]
    for s in result.segments:
        points.extend(hmap.xy_m[n] for n in s.nodes[1:])
        seg_vertex.append(len(points) - 1)
    xy = np.array(points, dtype=np.float64)
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    return xy[:, 0], xy[:, 1], arc, np.array(seg_vertex, dtype=np.int64)
