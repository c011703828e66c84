"""The whole job in one call: segment an odometry log, snap it, place every sample.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, snap_odometry, start_at_node, walk_odometry
>>> hmap = HallwayMap.from_records(
...     [("A", 0, 0), ("B", 20, 0), ("C", 20, 15), ("D", 20, -15)],
...     [("A", "B"), ("B", "C"), ("B", "D")])
>>> odo = walk_odometry(hmap, ["A", "B", "D"], rng=np.random.default_rng(0))
>>> run = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0))
>>> [hmap.ids[i] for i in run.result.intersections], len(run.path) == len(odo)
(['A', 'B', 'D'], True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hallsnap.corridors import merge_length_m, turn_threshold_rad
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, place_samples
from hallsnap.search import Method, Metric, SnapResult, Start, snap
from hallsnap.segment import Segment, segment_turns

__all__ = ["PathMatch", "merge_length_m", "snap_odometry", "turn_threshold_rad"]


@dataclass(frozen=True, slots=True, eq=False)
class PathMatch:
    """Everything one snap produced.

    Attributes
    ----------
    odometry : Odometry
        The log that was snapped.
    segments : tuple of Segment
        Its straight segments.
    result : SnapResult
        The run chosen for each segment.
    path : SnappedPath
        A map pose for every odometry sample.
    """

    odometry: Odometry
    segments: tuple[Segment, ...]
    result: SnapResult
    path: SnappedPath


def snap_odometry(
    hmap: HallwayMap,
    odometry: Odometry,
    starts: Sequence[Start] | None,
    *,
    method: str | Method = Method.GLOBAL,
    metric: str | Metric | None = None,
    straight_tolerance_deg: float = 10.0,
    window_s: float = 1.5,
    min_turn_rad: float | None = None,
    min_length_m: float | None = None,
    settle_m: float = 3.0,
    open_end: bool = False,
    beam_width: int = 5,
) -> PathMatch:
    """Segment ``odometry`` at its turns, snap the segments, and place every sample.

    ``min_turn_rad`` defaults to :func:`turn_threshold_rad` of the map: half its smallest
    turn from one corridor into another, so that wobble on a map of right angles is not
    taken for a turn.  ``min_length_m`` defaults to :func:`merge_length_m`: turns closer
    together than a fraction of the shortest corridor piece between two meetings are one
    turn done in several goes.  Both ignore door stubs, rooms and small bends, so a map
    built from an occupancy grid gets the defaults of the same map drawn by hand.  The other
    keyword arguments go to :func:`hallsnap.segment_turns` (``window_s``, ``min_length_m``,
    ``settle_m``), :func:`hallsnap.snap` (``starts``, which may be ``None`` for an unknown
    start, ``method``, ``metric``, ``straight_tolerance_deg``, ``open_end``,
    ``beam_width``) and :func:`hallsnap.place_samples` (``open_end``).
    """
    segments = segment_turns(
        odometry,
        window_s=window_s,
        min_turn_rad=turn_threshold_rad(hmap) if min_turn_rad is None else min_turn_rad,
        min_length_m=merge_length_m(hmap) if min_length_m is None else min_length_m,
        settle_m=settle_m,
    )
    result = snap(
        hmap,
        segments,
        starts,
        method=method,
        metric=metric,
        straight_tolerance_deg=straight_tolerance_deg,
        open_end=open_end,
        beam_width=beam_width,
    )
    path = place_samples(hmap, odometry, result, open_end=open_end)
    return PathMatch(odometry, segments, result, path)
