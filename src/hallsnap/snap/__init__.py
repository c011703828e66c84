"""Snapping trajectory segments onto hallways (paper, sections 4.3 and 4.4).

Every search shares one scoring function (a :mod:`~hallsnap.snap.metrics` metric) and the
map's straight runs (:meth:`hallsnap.HallwayMap.moves`).  :func:`snap` is the entry point:
it resolves the method and metric by name, tries every start it is given and keeps the
best-scoring result.

Examples
--------
>>> from hallsnap import HallwayMap, Segment, snap, start_at_node
>>> hmap = HallwayMap.from_records(
...     [("A", 0, 0), ("B", 10, 0), ("C", 10, 10), ("D", 10, -10)],
...     [("A", "B"), ("B", "C"), ("B", "D")],
... )
>>> segs = [Segment(0, 9.5, 0.0, 0, 10, 0.0, 1.0), Segment(1, 10.4, 1.45, 10, 20, 1.0, 2.0)]
>>> result = snap(hmap, segs, start_at_node(hmap, "A", 0.0))
>>> [hmap.ids[i] for i in result.intersections]
['A', 'B', 'C']
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum

from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap
from hallsnap.segment import Segment
from hallsnap.snap.greedy import greedy_snap
from hallsnap.snap.metrics import (
    METRICS,
    Metric,
    MetricName,
    relative_similarity,
    resolve_metric,
    sampled_distance,
)
from hallsnap.snap.result import SnappedSegment, SnapResult
from hallsnap.snap.start import Start, start_at_node, start_at_pose

__all__ = [
    "METRICS",
    "Method",
    "Metric",
    "MetricName",
    "SnapResult",
    "SnappedSegment",
    "Start",
    "relative_similarity",
    "sampled_distance",
    "snap",
    "start_at_node",
    "start_at_pose",
]


class Method(str, Enum):
    """The search methods, by the names the CLI uses."""

    GREEDY = "greedy"


def snap(
    hmap: HallwayMap,
    segments: Sequence[Segment],
    starts: Sequence[Start],
    *,
    method: str | Method = Method.GREEDY,
    metric: str | Metric = MetricName.RELATIVE,
    straight_tolerance_deg: float = 10.0,
    open_end: bool = False,
) -> SnapResult:
    """Snap trajectory segments onto the map from the best of the given starts.

    Parameters
    ----------
    hmap : HallwayMap
    segments : sequence of Segment
        From :func:`hallsnap.segment_turns`, or made by hand.
    starts : sequence of Start
        From :func:`start_at_node` or :func:`start_at_pose`; each is tried and the result
        with the lowest score is kept.
    method : str or Method, keyword-only
        ``"greedy"``: the paper's Algorithm 1.
    metric : str or callable, keyword-only
        ``"relative"`` (the paper's similarity), ``"distance"``, or a function
        ``metric(dM, dR, hM, hR) -> cost``.
    straight_tolerance_deg : float, keyword-only
        Largest bend still passed straight through (see :meth:`HallwayMap.moves`).
    open_end : bool, keyword-only
        The log may stop in the middle of a hallway: the last segment is not penalised
        for falling short of its run.

    Returns
    -------
    SnapResult
    """
    if not segments:
        raise SnapError("segments: expected at least one segment, got none")
    if not starts:
        raise SnapError("starts: expected at least one start, got none")
    method_name = _method_name(method)
    metric_name, metric_fn = resolve_metric(metric)
    moves = hmap.moves(straight_tolerance_deg=straight_tolerance_deg)
    results = []
    for start in starts:
        snapped = greedy_snap(hmap, moves, segments, start, metric_fn, open_end=open_end)
        score = float(sum(s.cost for s in snapped))
        results.append(SnapResult(method_name, metric_name, start, snapped, score))
    return min(results, key=lambda r: r.score)


def _method_name(method: str | Method) -> str:
    name = str(method.value if isinstance(method, Enum) else method)
    if name not in {m.value for m in Method}:
        raise SnapError(
            f"method: expected one of {', '.join(m.value for m in Method)}, got {name!r}"
        )
    return name
