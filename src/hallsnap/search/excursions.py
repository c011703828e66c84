"""Global search that lets the device leave the map: excursions into rooms (beyond the paper).

A robot in an office building drives into rooms that are not on a hallway map.  Matched
to hallways, a room's segments derail the rest of the path.  :func:`snap_excursions`
adds a second kind of transition to the dynamic programme over arrival states of
:mod:`~hallsnap.search.viterbi`: an *excursion* skips one to ``max_segments`` segments,
moves the device by their dead reckoning (turned into the map by the heading it had when
it left) and lands it on the nearest point of the map, or back on the point it left from.
It costs

    cost + cost_per_m * travel + 0.5 * (miss / (landing_sigma_m + landing_sigma_per_m * travel))**2

where ``travel`` is the length of the skipped chords and ``miss`` the distance from where
the dead reckoning ends to the point it lands on; less ``same_door_bonus`` (1) for landing
back where it left.  A room mostly has one door, so a visit to it comes back where it
left the hallway, however far the dead reckoning has drifted in the room: in the ground
truth of the real intel and fr079 logs, 21 of 24 and 11 of 14 room visits come back
within 1 m of where they left.  The device then leaves that point in
the direction its dead reckoning says, so the next segment's turn is measured from the
heading it came out of the room with.  A straight run costs the gaussian
:func:`chord_cost` of its length and turn.  As in the global search of
:mod:`~hallsnap.search.viterbi`, a path that ends at a turnaround point (rather than at an
intersection, or off the map) pays ``STOP_COST`` (1) more unless ``open_end``.  Without
that prior and the U-turn prior, 50 simulated walks with the paper's noise came out right
half as often (office 38 % against 62 %, grid 28 % against 60 %).

The search is a dense Viterbi pass per start, in numpy, over every arrival state, with
two shortcuts: a map point keeps only the heading of its cheapest landing, and runs from
map points and excursions start only from states within ``PRUNE_MARGIN`` (30, a
likelihood ratio of e**30) of the best of their row.  Its memory grows with segments times
states, so it suits a log of hours on a building's map, not a day on a campus
(:data:`MAX_CELLS`).  It is meant for chord segments
(:func:`hallsnap.segment_chords`) on a map with a turnaround point every metre or so
(:meth:`hallsnap.HallwayMap.with_turnaround_points`), where a device can turn back, and
land, anywhere along a hallway; :func:`hallsnap.snap_odometry` with ``excursions=True``
sets that up.

Examples
--------
A device drives 10 m east along a corridor, goes 4 m into a room on its left and back
(through a door the map does not have), then drives 10 m on:

>>> import numpy as np
>>> from hallsnap import HallwayMap, Segment, start_at_node
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0)], [("A", "B")])
>>> fine = hmap.with_turnaround_points(spacing_m=1.0)
>>> q = np.pi / 2
>>> segs = [Segment(0, 10, 0, 0, 1, 0, 1), Segment(1, 4, q, 1, 2, 1, 2),
...         Segment(2, 4, 2 * q, 2, 3, 2, 3), Segment(3, 10, q, 3, 4, 3, 4)]
>>> result = snap_excursions(fine, segs, start_at_node(fine, "A", 0.0))
>>> [(s.off_map, fine.ids[s.nodes[-1]]) for s in result.segments]
[(False, 'A~B@10'), (True, 'A~B@10'), (False, 'B')]
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.arrays import concat_ranges
from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap, Moves
from hallsnap.nearest import NearestPoint
from hallsnap.search.metrics import U_TURN_COST, U_TURN_MIN_RAD
from hallsnap.search.result import SnappedSegment, SnapResult
from hallsnap.search.start import Start
from hallsnap.search.states import StateSpace, end_costs, state_headings, state_nodes
from hallsnap.segment import Segment

__all__ = [
    "EXCURSION_COST",
    "EXCURSION_COST_PER_M",
    "LANDING_SIGMA_M",
    "LANDING_SIGMA_PER_M",
    "MAX_CELLS",
    "MAX_EXCURSION_SEGMENTS",
    "SAME_DOOR_BONUS",
    "chord_cost",
    "snap_excursions",
]

EXCURSION_COST = 2.0  # -log prior of leaving the map at all
EXCURSION_COST_PER_M = 0.6  # ... and per metre travelled off it
LANDING_SIGMA_M = 0.75  # spread of where an excursion's dead reckoning ends (m) ...
LANDING_SIGMA_PER_M = 0.05  # ... growing with its travel
SAME_DOOR_BONUS = 1.0  # log-odds for landing back where it left (a room's one door)
MAX_EXCURSION_SEGMENTS = 8  # segments one excursion may skip
LENGTH_SIGMA_M = 1.0  # a run's length error: at least this spread (m) ...
LENGTH_SIGMA = 0.15  # ... or this fraction of the segment
TURN_SIGMA_RAD = 0.35  # a run's turn error spread
PRUNE_MARGIN = 30.0  # runs from points, and excursions, only from states this near the best
MAX_CELLS = 15_000_000  # chords x (states + points) the search keeps (17-25 bytes each)

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def chord_cost(
    dm: float | FloatArray, dr: float | FloatArray, hm: FloatArray, hr: FloatArray
) -> FloatArray:
    """Negative log-likelihood of a chord ``{dM, dR}`` on a run ``{hM, hR}``.

    Gaussian errors: the length's spread is ``LENGTH_SIGMA`` of the chord but at least
    ``LENGTH_SIGMA_M`` (short chords are dominated by where the simplification put their
    ends), the turn's ``TURN_SIGMA_RAD``; and, as in
    :func:`~hallsnap.search.metrics.gaussian_cost`, a prior of ``U_TURN_COST`` (2) for a
    run at least 170 degrees round from the heading before.

    Examples
    --------
    >>> chord_cost(10.0, 0.0, np.array([11.5, 10.0, 10.0]), np.array([0.0, 0.35, np.pi]))
    array([ 0.5      ,  0.5      , 42.2840996])
    """
    return _chord_cost(dm, dr, hm, hr, _u_turn_prior(hr))


def _u_turn_prior(hr: FloatArray) -> FloatArray:
    return np.asarray(U_TURN_COST * (np.abs(wrap_angle(hr)) >= U_TURN_MIN_RAD), dtype=np.float64)


def _chord_cost(
    dm: float | FloatArray,
    dr: float | FloatArray,
    hm: FloatArray,
    hr: FloatArray,
    prior: FloatArray,
) -> FloatArray:
    """:func:`chord_cost` with its U-turn prior given (fixed per run kind)."""
    sigma = np.maximum(LENGTH_SIGMA_M, LENGTH_SIGMA * np.abs(dm))
    turn = wrap_angle(dr - hr) / TURN_SIGMA_RAD
    return np.asarray(0.5 * (((dm - hm) / sigma) ** 2 + turn**2) + prior, dtype=np.float64)


@dataclass(frozen=True, slots=True)
class _Tuning:
    cost: float
    cost_per_m: float
    sigma_m: float
    sigma_per_m: float
    span: int
    door_bonus: float


def snap_excursions(
    hmap: HallwayMap,
    segments: Sequence[Segment],
    starts: Sequence[Start],
    *,
    straight_tolerance_deg: float = 10.0,
    cost: float = EXCURSION_COST,
    cost_per_m: float = EXCURSION_COST_PER_M,
    landing_sigma_m: float = LANDING_SIGMA_M,
    landing_sigma_per_m: float = LANDING_SIGMA_PER_M,
    max_segments: int = MAX_EXCURSION_SEGMENTS,
    same_door_bonus: float = SAME_DOOR_BONUS,
    open_end: bool = False,
) -> SnapResult:
    """The best path of runs and excursions for ``segments``, over every start given.

    Parameters
    ----------
    hmap : HallwayMap
        Best with turnaround points about every metre.
    segments : sequence of Segment
        Chords (:func:`hallsnap.segment_chords`).
    starts : sequence of Start
        Known starts (with a heading); the device starts at the map point nearest each.
    straight_tolerance_deg : float, keyword-only
        Largest bend still passed straight through (see :meth:`HallwayMap.moves`).
    cost, cost_per_m, landing_sigma_m, landing_sigma_per_m : float, keyword-only
        An excursion's cost (see the module docstring).
    max_segments : int, keyword-only
        Most segments one excursion may skip.
    same_door_bonus : float, keyword-only
        Taken off the cost of an excursion that lands back on the point it left from
        (at most ``cost``, so that such an excursion still costs at least its travel);
        0 lands it where its dead reckoning says, as closely as any other point.
    open_end : bool, keyword-only
        The log may stop anywhere: no prior against ending at a turnaround point.

    Returns
    -------
    SnapResult
        Method ``"global"``, metric ``"excursions"``.  An excursion is one
        :class:`SnappedSegment` with ``off_map`` set, for the skipped segments merged
        into one; its ``nodes`` are where it left and where it landed, or only where it
        left if the log ends off the map.  The segments are numbered afresh, in order.

    Raises
    ------
    SnapError
        If there are no segments or starts, a tuning value is out of range, or the log
        is too long for the map (more than ``MAX_CELLS`` segments times states).
    """
    if not segments:
        raise SnapError("segments: expected at least one segment, got none")
    if not starts:
        raise SnapError("starts: snapping with excursions needs a known start, got none")
    tuning = _tuning(
        cost, cost_per_m, landing_sigma_m, landing_sigma_per_m, max_segments, same_door_bonus
    )
    longest = max(abs(s.length_m) for s in segments)
    moves = hmap.moves(
        straight_tolerance_deg=straight_tolerance_deg, max_length_m=1.5 * longest + 5.0
    )
    lattice = _Lattice.of(hmap, moves, segments)
    best: SnapResult | None = None
    for start in starts:
        found = lattice.solve(start, tuning, open_end=open_end)
        if best is None or found.score < best.score:
            best = found
    assert best is not None
    return best


def _tuning(
    cost: float, per_m: float, sigma: float, sigma_per_m: float, span: int, door: float
) -> _Tuning:
    named = (
        ("cost", cost),
        ("cost_per_m", per_m),
        ("landing_sigma_per_m", sigma_per_m),
        ("same_door_bonus", door),
    )
    for name, value in named:
        if not (np.isfinite(value) and value >= 0):
            raise SnapError(f"{name}: expected a finite value >= 0, got {value}")
    if door > cost:
        raise SnapError(
            f"same_door_bonus: expected at most the excursion's cost ({cost}), got {door}"
        )
    if not (np.isfinite(sigma) and sigma > 0):
        raise SnapError(f"landing_sigma_m: expected a positive distance, got {sigma}")
    if int(span) != span or span < 1:
        raise SnapError(f"max_segments: expected a whole number >= 1, got {span}")
    return _Tuning(
        float(cost), float(per_m), float(sigma), float(sigma_per_m), int(span), float(door)
    )


@dataclass(frozen=True, slots=True, eq=False)
class _Lattice:
    """The fixed parts of the search: map, runs, states, the chords' dead reckoning."""

    hmap: HallwayMap
    moves: Moves
    space: StateSpace
    segments: tuple[Segment, ...]
    state_node: IntArray  # the point each arrival state is at
    state_heading: FloatArray  # ... and its heading
    course: FloatArray  # the direction of every chord, from heading 0
    vertex: FloatArray  # (K + 1, 2): where every chord starts, and the last one ends
    travel: FloatArray  # (K + 1,): the chords' lengths, summed
    nearest: NearestPoint
    kind_prior: FloatArray  # the U-turn prior of every kind of run

    @classmethod
    def of(cls, hmap: HallwayMap, moves: Moves, segments: Sequence[Segment]) -> _Lattice:
        space = StateSpace.of(hmap, moves)
        cells = (len(segments) + 1) * (space.n_states + len(hmap))
        if cells > MAX_CELLS:
            raise SnapError(
                f"excursions: {len(segments)} chords on a map of {space.n_states} "
                f"arrival states and {len(hmap)} points need {cells:,} search cells, "
                f"more than {MAX_CELLS:,}; split the log"
            )
        length = np.array([abs(s.length_m) for s in segments], dtype=np.float64)
        course = np.cumsum([s.turn_rad for s in segments], dtype=np.float64)
        step = length[:, None] * np.column_stack([np.cos(course), np.sin(course)])
        return cls(
            hmap,
            moves,
            space,
            tuple(segments),
            state_nodes(hmap),
            state_headings(hmap),
            course,
            np.vstack([np.zeros((1, 2)), np.cumsum(step, axis=0)]),
            np.r_[0.0, np.cumsum(length)],
            NearestPoint.of(hmap.xy_m),
            _u_turn_prior(space.kind_hr_rad),
        )

    def solve(self, start: Start, tuning: _Tuning, *, open_end: bool) -> SnapResult:
        """The best path from ``start``: its intersection, or the map point nearest its pose."""
        rows = _Rows.empty(len(self.segments), self.space.n_states, len(self.hmap))
        origin = (
            start.node if start.first_hop is None else int(self.nearest(start.xy_m[None])[0][0])
        )
        rows.cost[0, self.space.n_states + origin] = 0.0
        rows.heading[0, origin] = start.heading_rad
        for k in range(len(self.segments)):
            self._runs(rows, k)
            self._excursions(rows, k, tuning)
        n_seg = len(self.segments)
        at_point = np.r_[self.state_node, np.arange(len(self.hmap))]
        final = rows.cost[-1] + end_costs(self.hmap, at_point, open_end=open_end)
        code = int(np.argmin(final))
        score = float(final[code])
        tail = self._tail(rows, tuning)
        if not np.isfinite(min(score, tail[0])):
            raise SnapError("no walk of the map fits these segments from the given start")
        if tail[0] < score:  # the log ends off the map
            score, j, left = tail
            spent = score - float(rows.cost[j, left])
            last = self._excursion(j, n_seg, self._node_of(left), None, spent)
            pieces = [*self._trace(rows, j, left), last]
        else:
            pieces = self._trace(rows, n_seg, code)
            stop = score - float(rows.cost[-1, code])  # ending at a turnaround point
            pieces[-1] = dataclasses.replace(pieces[-1], cost=pieces[-1].cost + stop)
        where = self.hmap.xy_m[origin] if start.first_hop is None else start.xy_m  # the pose
        begin = Start(origin, start.heading_rad, where)
        return SnapResult(
            "global",
            "excursions",
            begin,
            tuple(_renumbered(p, i) for i, p in enumerate(pieces)),
            score,
        )

    def _tail(self, rows: _Rows, tuning: _Tuning) -> tuple[float, int, int]:
        """The best way to end the log off the map: its cost, the row and state it left.

        An excursion over the last segments that does not come back pays for leaving and
        for its travel, not for a landing.
        """
        n_seg, best = len(self.segments), (np.inf, 0, 0)
        for j in range(max(0, n_seg - tuning.span), n_seg):
            prev = rows.cost[j]
            left = int(np.argmin(prev))
            travel = self.travel[n_seg] - self.travel[j]
            value = float(prev[left]) + tuning.cost + tuning.cost_per_m * travel
            if value < best[0]:
                best = (value, j, left)
        return best

    def _runs(self, rows: _Rows, k: int) -> None:
        """Row ``k + 1``'s arrival states: segment ``k`` as a run, from any state."""
        dest, value, first = self._from_states(rows, k)
        node, move, from_point = self._from_points(rows, k)
        dest = np.r_[dest, self.space.arrive[move]]
        value = np.r_[value, from_point]
        kind = np.r_[np.zeros(first.size, np.int8), np.ones(move.size, np.int8)]
        a, b = np.r_[first, node], np.r_[np.full(first.size, -1), move]
        pick = _first_per(dest, value, self.space.n_states)
        rows.keep(k + 1, dest[pick], value[pick], kind[pick], a[pick], b[pick])

    def _from_states(self, rows: _Rows, k: int) -> tuple[IntArray, FloatArray, IntArray]:
        """Per arrival state: its cheapest run from an arrival state, and that transition.

        The transitions are sorted by the state they arrive in, so this is one reduction
        per state; of equal costs, the first transition.  Only states reached.
        """
        sp, seg = self.space, self.segments[k]
        if not sp.src.size:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64)
        step = _chord_cost(
            abs(seg.length_m), seg.turn_rad, sp.kind_hm_m, sp.kind_hr_rad, self.kind_prior
        )
        total = rows.cost[k][sp.src] + step[sp.kind]
        best = np.minimum.reduceat(total, sp.dest_starts)
        sizes = np.diff(np.r_[sp.dest_starts, total.size])
        where = np.where(total == np.repeat(best, sizes), np.arange(total.size), total.size)
        first = np.minimum.reduceat(where, sp.dest_starts)
        reached = np.isfinite(best)
        return sp.dest_of_group[reached], best[reached], first[reached]

    def _from_points(self, rows: _Rows, k: int) -> tuple[IntArray, IntArray, FloatArray]:
        """Every run from a map point reached (after an excursion): point, move, cost."""
        mv, seg, ns = self.moves, self.segments[k], self.space.n_states
        at = np.flatnonzero(rows.cost[k][ns:] <= rows.cost[k].min() + PRUNE_MARGIN)
        counts = mv.offsets[at + 1] - mv.offsets[at]
        move = concat_ranges(mv.offsets[at], counts)
        node = np.repeat(at, counts)
        hr = wrap_angle(mv.heading_out_rad[move] - rows.heading[k, node])
        step = chord_cost(abs(seg.length_m), seg.turn_rad, mv.length_m[move], hr)
        return node, move, rows.cost[k][ns + node] + step

    def _excursions(self, rows: _Rows, k: int, tuning: _Tuning) -> None:
        """Row ``k + 1``'s points: an excursion over segments ``j..k``, from any state."""
        first_row = max(0, k + 1 - tuning.span)
        parts = [self._leaving(rows, j, k, tuning) for j in range(first_row, k + 1)]
        land, value, j, code, heading = (np.concatenate(p) for p in zip(*parts, strict=True))
        first = _first_per(land, value, len(self.hmap))
        at = self.space.n_states + land[first]
        better = value[first] < rows.cost[k + 1, at]
        first, at = first[better], at[better]
        rows.keep(k + 1, at, value[first], np.full(first.size, 2, np.int8), j[first], code[first])
        rows.heading[k + 1, land[first]] = heading[first]

    def _leaving(
        self, rows: _Rows, j: int, k: int, tuning: _Tuning
    ) -> tuple[IntArray, FloatArray, IntArray, IntArray, FloatArray]:
        """Excursions over segments ``j..k`` from every live state of row ``j``.

        Where each lands, at what total cost, ``j``, the state it left, and the heading it
        lands with: first those to the point nearest where the dead reckoning ends, then
        those back to the point they left from.
        """
        ns, prev = self.space.n_states, rows.cost[j]
        code = np.flatnonzero(prev <= prev.min() + PRUNE_MARGIN)
        on_point = code >= ns
        state = np.minimum(code, ns - 1)
        node = np.where(on_point, code - ns, self.state_node[state])
        heading = np.where(
            on_point, rows.heading[j, np.maximum(code - ns, 0)], self.state_heading[state]
        )
        turn = heading - (self.course[j - 1] if j > 0 else 0.0)
        dx, dy = self.vertex[k + 1] - self.vertex[j]
        c, s = np.cos(turn), np.sin(turn)
        end = self.hmap.xy_m[node] + np.column_stack([c * dx - s * dy, s * dx + c * dy])
        land, miss = self.nearest(end)
        back = np.hypot(*(end - self.hmap.xy_m[node]).T)
        travel = self.travel[k + 1] - self.travel[j]
        sigma = tuning.sigma_m + tuning.sigma_per_m * travel
        value = prev[code] + tuning.cost + tuning.cost_per_m * travel
        near = value + 0.5 * (miss / sigma) ** 2
        door = value + 0.5 * (back / sigma) ** 2 - tuning.door_bonus
        twice = np.r_[code, code]
        heading = np.tile(turn + self.course[k], 2)
        return np.r_[land, node], np.r_[near, door], np.full(twice.size, j), twice, heading

    def _trace(self, rows: _Rows, k: int, code: int) -> list[SnappedSegment]:
        """The pieces of the path that ends in state ``code`` of row ``k``, in order."""
        ns, pieces = self.space.n_states, []
        while k > 0:
            kind, a, b = (int(x[k, code]) for x in (rows.back_kind, rows.back_a, rows.back_b))
            if kind == 2:
                spent = float(rows.cost[k, code] - rows.cost[a, b])
                pieces.append(self._excursion(a, k, self._node_of(b), code - ns, spent))
                code, k = b, a
                continue
            if kind == 0:
                move, hr = int(self.space.move[a]), float(self.space.hr_rad[a])
                before = int(self.space.src[a])
            else:
                move, before = b, ns + a
                hr = float(wrap_angle(self.moves.heading_out_rad[b] - rows.heading[k - 1, a]))
            spent = float(rows.cost[k, code] - rows.cost[k - 1, before])
            pieces.append(self._run(self.segments[k - 1], move, hr, spent))
            code, k = before, k - 1
        return pieces[::-1]

    def _node_of(self, code: int) -> int:
        ns = self.space.n_states
        return code - ns if code >= ns else int(self.state_node[code])

    def _run(self, seg: Segment, move: int, hr: float, spent: float) -> SnappedSegment:
        mv = self.moves
        return SnappedSegment(
            seg,
            move,
            mv.nodes[move],
            self.hmap.xy_m[mv.start[move]],
            float(mv.length_m[move]),
            hr,
            spent,
            abs(seg.length_m),
            seg.turn_rad,
        )

    def _excursion(
        self, j: int, k: int, left: int, landed: int | None, spent: float
    ) -> SnappedSegment:
        """Segments ``j..k-1`` off the map, from point ``left`` to ``landed`` (or to the end)."""
        first, last = self.segments[j], self.segments[k - 1]
        travel = float(self.travel[k] - self.travel[j])
        seg = Segment(
            j, travel, first.turn_rad, first.i_start, last.i_end, first.t_start, last.t_end
        )
        xy = self.hmap.xy_m
        nodes = (left,) if landed is None else (left, landed)
        return SnappedSegment(
            seg,
            -1,
            nodes,
            xy[left],
            float(np.hypot(*(xy[nodes[-1]] - xy[left]))),
            float("nan"),
            spent,
            travel,
            first.turn_rad,
            off_map=True,
        )


def _renumbered(piece: SnappedSegment, index: int) -> SnappedSegment:
    return dataclasses.replace(piece, segment=dataclasses.replace(piece.segment, index=index))


def _first_per(group: IntArray, value: FloatArray, size: int) -> IntArray:
    """For each value of ``group`` (below ``size``), the entry of least ``value``.

    Of equal values, the first entry; in order of ``group``.  ``group`` must be in
    ``[0, size)`` and ``value`` free of NaN (the search's are: costs are sums of finite
    terms and infinity).
    """
    best = np.full(size, np.inf)
    np.minimum.at(best, group, value)
    hit = np.flatnonzero(value == best[group])
    first = np.full(size, group.size, dtype=np.int64)
    np.minimum.at(first, group[hit], hit)
    return np.asarray(first[first < group.size], dtype=np.int64)


@dataclass(frozen=True, slots=True, eq=False)
class _Rows:
    """The search's table: the best cost of every state after each segment, and how.

    Columns ``0..states-1`` are arrival states, the rest map points (the device there
    after an excursion, or at the start, with ``heading``).  ``back_kind`` is 0 for a
    run from an arrival state (``back_a``: the transition), 1 for a run from a point
    (``back_a``: the point, ``back_b``: the move), 2 for an excursion (``back_a``: the
    row it left from, ``back_b``: the column).
    """

    cost: FloatArray
    heading: FloatArray
    back_kind: NDArray[np.int8]
    back_a: NDArray[np.int32]
    back_b: NDArray[np.int32]

    @classmethod
    def empty(cls, n_segments: int, n_states: int, n_points: int) -> _Rows:
        shape = (n_segments + 1, n_states + n_points)
        return cls(
            np.full(shape, np.inf),
            np.full((n_segments + 1, n_points), np.nan),
            np.full(shape, -1, dtype=np.int8),
            np.full(shape, -1, dtype=np.int32),
            np.full(shape, -1, dtype=np.int32),
        )

    def keep(
        self,
        row: int,
        at: IntArray,
        value: FloatArray,
        kind: NDArray[np.int8],
        a: IntArray,
        b: IntArray,
    ) -> None:
        self.cost[row, at] = value
        self.back_kind[row, at] = kind
        self.back_a[row, at] = a
        self.back_b[row, at] = b
