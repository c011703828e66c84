"""The whole job in one call: segment an odometry log, snap it, place every sample.

A device may turn back in the middle of a hallway.  With ``turnaround_spacing_m``,
:func:`snap_odometry` snaps onto a copy of the map with a turnaround point every few
metres along every hallway (:meth:`HallwayMap.with_turnaround_points`); the match keeps
the map it snapped onto (:attr:`PathMatch.hmap`), since its result's indices refer to it.
:mod:`hallsnap.turnarounds` reads a match back in terms of the building: its
intersections, and where it turned back between them.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, snap_odometry, start_at_node, walk_odometry
>>> hmap = HallwayMap.from_records(
...     [("A", 0, 0), ("B", 20, 0), ("C", 20, 15), ("D", 20, -15)],
...     [("A", "B"), ("B", "C"), ("B", "D")])
>>> odo = walk_odometry(hmap, ["A", "B", "D"], rng=np.random.default_rng(0))
>>> run = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0))
>>> [run.hmap.ids[i] for i in waypoints(run.hmap, run.result.intersections)]
['A', 'B', 'D']
>>> len(run.path) == len(odo)
True
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from hallsnap.chords import segment_chords
from hallsnap.corridors import WEAK_TURN_FRACTION, merge_length_m, turn_threshold_rad
from hallsnap.curvature import curvature_bias, without_curvature
from hallsnap.errors import SnapError
from hallsnap.excursion_path import place_excursions
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath, place_samples
from hallsnap.search import Method, Metric, Ranked, SnapResult, Start, alternatives, snap
from hallsnap.search.excursions import snap_excursions
from hallsnap.search.joins import decide
from hallsnap.segment import Segment, segment_turns
from hallsnap.turnarounds import anchor_starts, route_of, waypoints

__all__ = [
    "AUTO_MAX_POINTS",
    "AUTO_MAX_SAMPLES",
    "AUTO_OFF_MAP_FRACTION",
    "EXCURSION_SPACING_M",
    "TURNAROUND_SPACING_M",
    "WEAK_TURN_FRACTION",
    "ExcursionCheck",
    "PathMatch",
    "merge_length_m",
    "route_alternatives",
    "route_ids",
    "snap_odometry",
    "turn_threshold_rad",
]

TURNAROUND_SPACING_M = 2.0  # the spacing suggested for turnaround points (off by default)
EXCURSION_SPACING_M = 1.0  # turnaround points when snapping with excursions
AUTO_OFF_MAP_FRACTION = 0.02  # excursions="auto" takes excursions off the map for this much
AUTO_MAX_SAMPLES = 200_000  # ... and tries them on logs of up to this many samples ...
AUTO_MAX_POINTS = 5_000  # ... on maps of up to this many points with turnaround points


@dataclass(frozen=True, slots=True)
class ExcursionCheck:
    """What ``excursions="auto"`` found: whether it tried excursions, and took them.

    Attributes
    ----------
    tried : bool
        Whether the log was snapped with excursions too.
    taken : bool
        Whether that snap is the one kept: it left the map for at least
        ``AUTO_OFF_MAP_FRACTION`` of its travel.
    off_map_fraction : float
        The share of its travel that snap spent off the map (NaN if not tried).
    excursions : int
        How many excursions it took (0 if not tried).
    reason : str
        Why, in words.

    Examples
    --------
    >>> check = ExcursionCheck.not_tried("not tried: method 'greedy'")
    >>> check.as_dict()["tried"], check.as_dict()["off_map_fraction"], check.reason
    (False, None, "not tried: method 'greedy'")
    """

    tried: bool
    taken: bool
    off_map_fraction: float
    excursions: int
    reason: str

    @classmethod
    def not_tried(cls, reason: str) -> ExcursionCheck:
        """Excursions ruled out before any search, for ``reason``."""
        return cls(
            tried=False, taken=False, off_map_fraction=float("nan"), excursions=0, reason=reason
        )

    def as_dict(self) -> dict[str, Any]:
        """The ``"excursions_auto"`` section of ``summary.json``."""
        share = self.off_map_fraction
        return {
            "tried": self.tried,
            "taken": self.taken,
            "off_map_fraction": None if not np.isfinite(share) else share,
            "excursions": self.excursions,
            "reason": self.reason,
        }


@dataclass(frozen=True, slots=True, eq=False)
class PathMatch:
    """Everything one snap produced.

    Attributes
    ----------
    odometry : Odometry
        The log that was snapped.
    segments : tuple of Segment
        Its straight segments, as snapped: where the global search joined segments
        across weak turns, the joined ones.
    result : SnapResult
        The run chosen for each segment.
    path : SnappedPath
        A map pose for every odometry sample.
    hmap : HallwayMap
        The map ``result``'s indices refer to: the map snapped onto, with its turnaround
        points if any (the caller's map's points keep their indices in it).
    curvature_bias_rad_per_m : float
        With ``excursions``: the heading drift per metre driven found in the log and taken
        out before snapping (:func:`hallsnap.curvature.curvature_bias`); else 0.
    excursion_check : ExcursionCheck or None
        With ``excursions="auto"``: whether excursions were tried and taken.
    """

    odometry: Odometry
    segments: tuple[Segment, ...]
    result: SnapResult
    path: SnappedPath
    hmap: HallwayMap
    curvature_bias_rad_per_m: float = 0.0
    excursion_check: ExcursionCheck | None = None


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
    turnaround_spacing_m: float | None = None,
    excursions: bool | Literal["auto"] = False,
) -> PathMatch:
    """Segment ``odometry`` at its turns, snap the segments, and place every sample.

    ``min_turn_rad`` defaults to :func:`turn_threshold_rad` of the map: half its smallest
    turn from one corridor into another, so that wobble on a map of right angles is not
    taken for a turn.  ``min_length_m`` defaults to :func:`merge_length_m`: turns closer
    together than a fraction of the shortest corridor piece between two meetings are one
    turn done in several goes.  Both ignore door stubs, rooms and small bends, so a map
    built from an occupancy grid gets the defaults of the same map drawn by hand.

    The global search (the default) also gets the weak turns, down to
    ``WEAK_TURN_FRACTION`` (0.8) of ``min_turn_rad`` (``segment_turns``'
    ``weak_turn_rad``), and decides for each whether it is a turn
    (:mod:`hallsnap.search.joins`): a real turn misread by more than half its size is
    then not lost.  At the paper's noise, raw level of the robustness study (seed 1, 300
    walks), that takes the global search from 86.0 to 87.7 % on the office map, 81.0 to
    88.7 % on an 8 x 8 grid and 79.3 to 89.0 % on the corridors map; on the real logs
    nothing changes
    (aces 100 %, intel 32 %, fr079 13 % within 2 m).  Greedy and beam search get the
    turns at ``min_turn_rad`` only.

    With ``turnaround_spacing_m`` (metres, e.g. ``TURNAROUND_SPACING_M``, 2; default
    ``None``: off), the log is snapped onto
    ``hmap.with_turnaround_points(spacing_m=turnaround_spacing_m)``, so that the device may
    turn back in the middle of a hallway; the defaults above still come from
    ``hmap``, and ``starts`` (made on ``hmap``) are moved onto that map by
    :func:`~hallsnap.turnarounds.anchor_starts`.  The match's :attr:`~PathMatch.hmap` is
    the map snapped onto.  Greedy search (the paper's) does without: it would stop at the
    first turnaround point whose distance fits, and cannot recover from stopping short.
    It is off by default because it costs: the runs a search weighs grow with the square
    of the points per hallway (a 30 x 30 grid of 10 m hallways: 25 times as many, 0.1 s
    -> 8 s for a 200-hallway walk; a 100 x 100 grid runs out of memory), turning back at
    an intersection competes with turning back a few metres before it (grid walks with
    U-turns: 150 of 150 right without, 135 with), and a reversal wherever the distance
    fits hides motion-scale error from ``--calibrate``.  On the real intel and fr079 logs,
    which turn back in corridors, it helps (within 2 m: 32 -> 36 %, 13 -> 14 %).

    With ``excursions``, the device may leave the map (into rooms) and come back
    (:mod:`hallsnap.search.excursions`): the log is cut into chords of its dead-reckoned
    track (:func:`hallsnap.segment_chords`, instead of at its turns), and snapped by
    global search onto the map with a turnaround point every ``turnaround_spacing_m``
    (default ``EXCURSION_SPACING_M``, 1 m), where an excursion can land and the device
    can turn back.  Before that, the odometry's heading drift per metre driven is read off
    the map's hallway directions and taken out (:mod:`hallsnap.curvature`), since an
    excursion carries the dead reckoning's heading through a room: for each start
    heading (each costs a search; the best snap is kept, and its rate is
    :attr:`PathMatch.curvature_bias_rad_per_m`).  The segments' ``dR``, and the
    corrections, are those of the log so straightened.  Its samples are placed by
    :func:`hallsnap.place_excursions`.  It is what real robot logs need
    (``benchmarks/README.md``: on the intel and fr079 logs, within 2 m 32 -> 99 % and
    13 -> 48 %); with ``starts=None`` it starts where the plain snap (run first) finds
    the start.  It is off by default because it has only global search, keeps a table
    of segments times states (:data:`hallsnap.search.excursions.MAX_CELLS`), and does
    worse on simulated walks, which have no rooms (a turnaround point every metre lets a
    segment stop anywhere).

    With ``excursions="auto"`` (what ``hallsnap snap`` does by default), the log is
    snapped without excursions, and with them too (from the start the plain snap found
    if ``starts`` is ``None`` or holds several) unless ``method`` is not global,
    ``metric`` is given, the log has more than ``AUTO_MAX_SAMPLES`` (200,000) samples or
    the map more than ``AUTO_MAX_POINTS`` (5,000) points with turnaround points; the snap
    with excursions is kept if it leaves the map for at least ``AUTO_OFF_MAP_FRACTION``
    (2 %) of its travel (the real logs: aces 4.6 %, intel 34 %, fr079 69 %; 180 simulated
    walks without rooms: at most 0.7 %), and the plain one if not, or if the search with
    excursions fails.
    :attr:`PathMatch.excursion_check` says which, and why.
    ``window_s``, ``min_turn_rad``, ``min_length_m``, ``settle_m`` and ``metric`` do not
    apply; ``open_end`` lifts the prior against ending at a turnaround point.

    The other keyword arguments go to :func:`hallsnap.segment_turns` (``window_s``,
    ``min_length_m``, ``settle_m``), :func:`hallsnap.snap` (``starts``, which may be
    ``None`` for an unknown start, ``method``, ``metric``, ``straight_tolerance_deg``,
    ``open_end``, ``beam_width``) and :func:`hallsnap.place_samples` (``open_end``).

    Raises
    ------
    SnapError
        If ``turnaround_spacing_m`` is neither ``None`` nor a positive finite number, or
        ``excursions`` not ``True``, ``False`` or ``"auto"``; with ``excursions=True``,
        if ``method`` is not global (and as
        :func:`hallsnap.snap` and :func:`~hallsnap.search.excursions.snap_excursions` do).

    Examples
    --------
    A device drives 12 m into a 30 m hallway, turns back and returns:

    >>> from hallsnap import HallwayMap, Odometry, start_at_node
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 30, 0)], [("A", "B")])
    >>> t = np.arange(49.0)
    >>> dm = np.r_[0, np.full(24, 0.5), np.full(24, 0.5)]
    >>> dr = np.zeros(49)
    >>> dr[25] = np.pi
    >>> run = snap_odometry(hmap, Odometry(t, dm, dr), start_at_node(hmap, "A", 0.0),
    ...                     turnaround_spacing_m=2.0)
    >>> [run.hmap.ids[i] for i in waypoints(run.hmap, run.result.intersections)]
    ['A', 'A~B@12', 'A']
    >>> float(run.path.x.max())
    12.0
    """
    if turnaround_spacing_m is not None and not (
        np.isfinite(turnaround_spacing_m) and turnaround_spacing_m > 0
    ):
        raise SnapError(
            "turnaround_spacing_m: expected a positive finite distance or None, "
            f"got {turnaround_spacing_m}"
        )
    mode = _excursion_mode(excursions)
    spacing = turnaround_spacing_m or EXCURSION_SPACING_M  # of the points excursions land on
    away = functools.partial(
        _snap_with_excursions,
        hmap,
        odometry,
        method=method,
        spacing_m=spacing,
        straight_tolerance_deg=straight_tolerance_deg,
        open_end=open_end,
    )
    if mode is True and (starts is not None or _method_value(method) != Method.GLOBAL.value):
        return away(starts)
    threshold = turn_threshold_rad(hmap) if min_turn_rad is None else min_turn_rad
    segments = segment_turns(
        odometry,
        window_s=window_s,
        min_turn_rad=threshold,
        min_length_m=merge_length_m(hmap) if min_length_m is None else min_length_m,
        settle_m=settle_m,
        weak_turn_rad=WEAK_TURN_FRACTION * threshold
        if _method_value(method) == Method.GLOBAL.value
        else None,
    )
    on = hmap
    if turnaround_spacing_m is not None and _method_value(method) != Method.GREEDY.value:
        on = hmap.with_turnaround_points(spacing_m=turnaround_spacing_m)
    result = snap(
        on,
        segments,
        anchor_starts(on, starts),
        method=method,
        metric=metric,
        straight_tolerance_deg=straight_tolerance_deg,
        open_end=open_end,
        beam_width=beam_width,
    )
    path = place_samples(_with_whole_hallways(on, hmap), odometry, result, open_end=open_end)
    plain = PathMatch(odometry, tuple(s.segment for s in result.segments), result, path, on)
    if mode is False:
        return plain
    if mode is True:  # with an unknown start: from the one the plain snap found
        return away((plain.result.start,))
    n_points = hmap.count_with_turnaround_points(spacing_m=spacing)
    why_not = _why_not_away(method, metric, len(odometry), n_points, spacing)
    return _auto(plain, starts, away, why_not)


def _excursion_mode(excursions: object) -> bool | Literal["auto"]:
    if excursions is True or excursions is False or excursions == "auto":
        return excursions
    raise SnapError(f"excursions: expected True, False or 'auto', got {excursions!r}")


def _why_not_away(
    method: str | Method, metric: object, n_samples: int, n_points: int, spacing_m: float
) -> str:
    """Why ``excursions="auto"`` does not try excursions ('' if it does)."""
    if _method_value(method) != Method.GLOBAL.value:
        return f"not tried: method {_method_value(method)!r} (excursions need global search)"
    if metric is not None:
        return "not tried: a metric was chosen (excursions have their own cost)"
    if n_samples > AUTO_MAX_SAMPLES:
        return f"not tried: {n_samples:,} samples, more than {AUTO_MAX_SAMPLES:,}"
    if n_points > AUTO_MAX_POINTS:
        return (
            f"not tried: the map with turnaround points every {spacing_m:g} m has "
            f"{n_points:,} points, more than {AUTO_MAX_POINTS:,}"
        )
    return ""


def _auto(
    plain: PathMatch,
    starts: Sequence[Start] | None,
    away: Callable[[Sequence[Start]], PathMatch],
    why_not: str,
) -> PathMatch:
    """``excursions="auto"``: the snap with excursions if it leaves the map enough.

    With an unknown start, or several (a node without a heading), from the start the
    plain snap found (its pose and heading): one search, not one per heading.
    """
    if why_not:
        return dataclasses.replace(plain, excursion_check=ExcursionCheck.not_tried(why_not))
    where = ""
    if starts is None or len(starts) > 1:  # its node is one of the excursion map's too
        starts = (plain.result.start,)
        where = f" (from the start the plain snap found, {plain.hmap.ids[starts[0].node]})"
    try:
        found = away(starts)
    except SnapError as err:
        failed = f"tried, and failed: {err}"
        check = ExcursionCheck(
            tried=True, taken=False, off_map_fraction=float("nan"), excursions=0, reason=failed
        )
        return dataclasses.replace(plain, excursion_check=check)
    pieces = found.result.segments
    travel = sum(abs(s.segment.length_m) for s in pieces)
    off = sum(abs(s.segment.length_m) for s in pieces if s.off_map)
    share = off / travel if travel > 0 else 0.0
    taken = share >= AUTO_OFF_MAP_FRACTION
    n = sum(s.off_map for s in pieces)
    pct = f"{100 * share:.1f}"
    if not taken and float(pct) >= 100 * AUTO_OFF_MAP_FRACTION:  # not "2.0 % (under 2 %)"
        pct = f"{np.floor(10_000 * share) / 100:.2f}"
    reason = (
        "no excursion off the map: not needed"
        if n == 0
        else f"{n} excursion{'s' * (n != 1)} off the map, {pct} % of the travel"
        + ("" if taken else f" (under {100 * AUTO_OFF_MAP_FRACTION:g} %): not taken")
        + (": taken" if taken else "")
    )
    check = ExcursionCheck(
        tried=True, taken=taken, off_map_fraction=share, excursions=n, reason=reason + where
    )
    return dataclasses.replace(found if taken else plain, excursion_check=check)


def _snap_with_excursions(
    hmap: HallwayMap,
    odometry: Odometry,
    starts: Sequence[Start] | None,
    *,
    method: str | Method,
    spacing_m: float,
    straight_tolerance_deg: float,
    open_end: bool,
) -> PathMatch:
    """:func:`snap_odometry` with ``excursions``: chords, global search, excursions."""
    name = _method_value(method)
    if name != Method.GLOBAL.value:
        raise SnapError(f"excursions: expected method 'global' (the only one), got {name!r}")
    if starts is None:
        raise SnapError("excursions: expected a known start (a node or a pose), got none")
    on = hmap.with_turnaround_points(spacing_m=spacing_m)
    anchored = anchor_starts(on, starts) or ()
    best: tuple[SnapResult, Odometry, float] | None = None
    ways = [round(float(wrap_angle(s.heading_rad)), 9) for s in anchored]
    for way in dict.fromkeys(ways):  # each heading once, in order
        rate = curvature_bias(hmap, odometry, way)
        straight = without_curvature(odometry, rate)
        result = snap_excursions(
            on,
            segment_chords(straight),
            [s for s, w in zip(anchored, ways, strict=True) if w == way],
            straight_tolerance_deg=straight_tolerance_deg,
            open_end=open_end,
        )
        if best is None or result.score < best[0].score:
            best = result, straight, rate
    if best is None:
        raise SnapError("starts: expected at least one start, got none")
    result, straight, rate = best
    path = place_excursions(on, straight, result)
    pieces = tuple(s.segment for s in result.segments)
    return PathMatch(odometry, pieces, result, path, on, rate)


def _method_value(method: str | Method) -> str:
    """The name of ``method``, unchecked (:func:`hallsnap.snap` checks it)."""
    return method.value if isinstance(method, Method) else str(method)


def _with_whole_hallways(on: HallwayMap, hmap: HallwayMap) -> HallwayMap:
    """``on`` (``hmap`` with turnaround points) with ``hmap``'s cut hallways added whole.

    For placing samples only: a side trip into a hallway at one of a run's intersections
    is placed on the hallway (:mod:`hallsnap.side_trips`), and on ``on`` alone that would
    be its first piece, so that a trip deeper than a spacing would stop short.
    """
    if on is hmap:
        return on
    n = len(on)
    key = np.sort(hmap.hallways, axis=1) @ np.array([n, 1])
    kept = np.isin(key, np.sort(on.hallways, axis=1) @ np.array([n, 1]))
    if kept.all():
        return on
    every = np.vstack([on.hallways, hmap.hallways[~kept]])
    return HallwayMap(on.ids, on.xy_m, every, name=on.name, turnaround=on.turnaround)


def route_alternatives(
    match: PathMatch,
    starts: Sequence[Start] | None,
    n: int,
    *,
    straight_tolerance_deg: float = 10.0,
    open_end: bool = False,
    beam_width: int | None = None,
) -> list[Ranked]:
    """The ``n`` best distinct routes of a match's log, with their confidence.

    :func:`hallsnap.search.alternatives` on the map snapped onto (``match.hmap``, with
    ``starts`` moved onto it by :func:`~hallsnap.turnarounds.anchor_starts`), ranked by the
    cost ``match`` was found by.  Paths with the same
    :func:`~hallsnap.turnarounds.waypoints` (on a map with turnaround points, those that
    differ only in where before their first intersection they start, or where after their
    last one they stop) are one route: it gets the best one's path and score and the sum
    of their confidences.  Every path ``beam_width`` wide (default ``max(20, 4 n)``) is a
    candidate; the confidences are renormalised over the ``n`` routes listed.

    Examples
    --------
    >>> from hallsnap import HallwayMap, start_at_node, walk_odometry
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 10),
    ...                                 ("D", 20, -10)], [("A", "B"), ("B", "C"), ("B", "D")])
    >>> odo = walk_odometry(hmap, ["A", "B", "C"], rng=np.random.default_rng(0))
    >>> starts = start_at_node(hmap, "A", 0.0)
    >>> run = snap_odometry(hmap, odo, starts, turnaround_spacing_m=2.0)
    >>> found = route_alternatives(run, starts, 2)
    >>> [([run.hmap.ids[s.nodes[-1]] for s in r.segments], round(r.confidence, 2))
    ...  for r in found]
    [(['B', 'C'], 0.92), (['B', 'B~C@8'], 0.08)]
    """
    width = beam_width or max(20, 4 * n)
    ranked = alternatives(
        match.hmap,
        decide(match.segments),  # as snapped: weak turns decided
        anchor_starts(match.hmap, starts),
        width,
        metric=match.result.metric,
        straight_tolerance_deg=straight_tolerance_deg,
        open_end=open_end,
        beam_width=width,
    )
    routes: dict[tuple[int, ...], list[Ranked]] = {}
    for r in ranked:  # best first
        nodes = [r.start.node, *(k for s in r.segments for k in s.nodes[1:])]
        routes.setdefault(waypoints(match.hmap, nodes), []).append(r)
    best = list(routes.values())[:n]
    total = sum(r.confidence for group in best for r in group)
    return [
        Ranked(g[0].start, g[0].segments, g[0].score, sum(r.confidence for r in g) / total)
        for g in best
    ]


def route_ids(match: PathMatch) -> list[str]:
    """The ids of a match's :func:`waypoints`: its path through the building.

    Examples
    --------
    >>> from hallsnap import HallwayMap, start_at_pose, walk_odometry
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 10)],
    ...                                [("A", "B"), ("B", "C")])
    >>> odo = walk_odometry(hmap, ["A", "B", "C"], rng=np.random.default_rng(0))
    >>> route_ids(snap_odometry(hmap, odo, start_at_pose(hmap, 0.5, 0.0, 0.0)))
    ['A', 'B', 'C']
    """
    return [match.hmap.ids[i] for i in route_of(match.hmap, match.result)]
