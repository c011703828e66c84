"""Snapping trajectory segments onto hallways (paper, sections 4.3 and 4.4).

Every search shares one scoring function (a :mod:`~hallsnap.search.metrics` metric) and the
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
from hallsnap.search.joins import decide, has_weak_cuts, without_weak_cuts
from hallsnap.search.metrics import (
    METRICS,
    Metric,
    MetricName,
    relative_similarity,
    resolve_metric,
    sampled_distance,
)
from hallsnap.search.problem import Ranked, SnapProblem, every_start, rank
from hallsnap.search.result import SnappedSegment, SnapResult
from hallsnap.search.start import Start, start_at_node, start_at_pose
from hallsnap.segment import Segment

__all__ = [
    "METRICS",
    "Method",
    "Metric",
    "MetricName",
    "Ranked",
    "SnapResult",
    "SnappedSegment",
    "Start",
    "alternatives",
    "default_metric",
    "every_start",
    "relative_similarity",
    "sampled_distance",
    "snap",
    "start_at_node",
    "start_at_pose",
]


class Method(str, Enum):
    """The search methods, by the names the CLI uses."""

    GREEDY = "greedy"
    BEAM = "beam"
    GLOBAL = "global"


def snap(
    hmap: HallwayMap,
    segments: Sequence[Segment],
    starts: Sequence[Start] | None,
    *,
    method: str | Method = Method.GLOBAL,
    metric: str | Metric | None = None,
    straight_tolerance_deg: float = 10.0,
    open_end: bool = False,
    beam_width: int = 5,
) -> SnapResult:
    """Snap trajectory segments onto the map.

    Parameters
    ----------
    hmap : HallwayMap
    segments : sequence of Segment
        From :func:`hallsnap.segment_turns`, or made by hand.
    starts : sequence of Start, or None
        From :func:`start_at_node` or :func:`start_at_pose`: the best of them is kept.
        ``None``: the start is unknown (global localisation): anywhere, any heading, the
        first rotation free.
    method : str or Method, keyword-only
        ``"greedy"``: the paper's Algorithm 1; ``"beam"``: keep ``beam_width`` distinct
        partial paths (the paper's "set of unique guesses"; greedy's own path is always
        among them, so it never scores worse); ``"global"``: the path of lowest total cost
        over all walks of the map, exactly (dynamic programming).
    metric : str or callable, keyword-only
        ``"relative"`` (the paper's similarity), ``"gaussian"`` (squared errors: the
        negative log-likelihood), ``"distance"``, or a function
        ``metric(dM, dR, hM, hR) -> cost``.  By default the paper's for greedy, so that it
        reproduces the paper, and gaussian for beam and global, where it is the more
        accurate (see ``benchmarks/README.md``).
    straight_tolerance_deg : float, keyword-only
        Largest bend still passed straight through (see :meth:`HallwayMap.moves`).
    open_end : bool, keyword-only
        The log may stop in the middle of a hallway: the last segment is not penalised
        for falling short of its run.
    beam_width : int, keyword-only
        Partial paths kept by ``"beam"``.

    Returns
    -------
    SnapResult
    """
    if not segments:
        raise SnapError("segments: expected at least one segment, got none")
    if starts is not None and not starts:
        raise SnapError("starts: expected at least one start, got none")
    method_name = _method_name(method)
    metric_name, metric_fn = resolve_metric(default_metric(method_name, metric))
    moves = hmap.moves(
        straight_tolerance_deg=straight_tolerance_deg,
        max_length_m=longest_run_m(without_weak_cuts(segments)) + _behind(starts),
    )
    search = SnapProblem(hmap, moves, segments, metric_fn, open_end)
    if method_name == Method.GREEDY.value:
        best = search.greedy(starts if starts is not None else every_start(hmap))
    elif method_name == Method.BEAM.value:
        best = search.beam(starts, beam_width)
    else:
        best = search.optimum(starts)
    return SnapResult(method_name, metric_name, *best)


def alternatives(
    hmap: HallwayMap,
    segments: Sequence[Segment],
    starts: Sequence[Start] | None,
    n: int,
    *,
    metric: str | Metric | None = None,
    straight_tolerance_deg: float = 10.0,
    open_end: bool = False,
    beam_width: int | None = None,
) -> list[Ranked]:
    """The ``n`` best distinct paths with their confidence (see :func:`rank`).

    The candidates are the global optimum and the complete paths of a beam search
    ``beam_width`` wide (default ``max(20, 4 n)``), so the first is always the optimum.
    Where the segments have weak cuts, the beam search runs on the optimum's segments
    (its joins and its weak turns taken as given).
    """
    if n < 1:
        raise SnapError(f"alternatives: expected at least 1, got {n}")
    if not segments:
        raise SnapError("segments: expected at least one segment, got none")
    metric_name, metric_fn = resolve_metric(default_metric(Method.GLOBAL.value, metric))
    moves = hmap.moves(
        straight_tolerance_deg=straight_tolerance_deg,
        max_length_m=longest_run_m(without_weak_cuts(segments)) + _behind(starts),
    )
    problem = SnapProblem(hmap, moves, segments, metric_fn, open_end)
    width = beam_width or max(20, 4 * n)
    best = problem.optimum(starts)
    if has_weak_cuts(segments):  # the others on the optimum's cuts, its weak turns taken
        decided = decide(s.segment for s in best[1])
        problem = SnapProblem(hmap, moves, decided, metric_fn, open_end)
    found = [problem.result(starts, *p) for p in problem.paths(starts, width)]
    return rank(
        [best, *found],
        n,
        log_likelihood=metric_name == MetricName.GAUSSIAN.value,
    )


RUN_CAP = 3.0


def default_metric(method: str, metric: str | Metric | None) -> str | Metric:
    """The metric to use: the one given, else the paper's for greedy, gaussian otherwise."""
    if metric is not None:
        return metric
    greedy = method == Method.GREEDY.value
    return MetricName.RELATIVE.value if greedy else MetricName.GAUSSIAN.value


def longest_run_m(segments: Sequence[Segment]) -> float:
    """The longest straight run worth a candidate: three times the longest segment.

    (:func:`snap` takes it over the segments with their weak cuts joined, the longest
    a joined run can be.)

    A run that long fits any segment with a motion error of at least two thirds, worse
    than every hallway a real snap takes.
    """
    return RUN_CAP * max(abs(s.length_m) for s in segments)


def _behind(starts: Sequence[Start] | None) -> float:
    """How much of its first hallway a start has behind it: runs may be that much longer."""
    return max((s.offset_m for s in starts), default=0.0) if starts else 0.0


def _method_name(method: str | Method) -> str:
    name = str(method.value if isinstance(method, Enum) else method)
    if name not in {m.value for m in Method}:
        raise SnapError(
            f"method: expected one of {', '.join(m.value for m in Method)}, got {name!r}"
        )
    return name
