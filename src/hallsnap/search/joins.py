"""Weak cuts: the global search decides whether each one is a turn (beyond the paper).

A turn read by the odometry at less than half its size falls below the segmentation's
threshold and is missed, and the walk then has no segment for one of its hallways.  At
the paper's noise (a turn up to 0.8 rad off) that is one walk in ten on a map of right
angles.  So the segmentation also cuts at the weaker turns (:func:`hallsnap.segment_turns`'
``weak_turn_rad``) and marks their segments :attr:`~hallsnap.Segment.weak`; and since on
real logs a weak turn is as often no turn at all (a swerve, a slow heading error), the
search may join a weak segment to the one before.  A joined run is scored as one segment
(the sum of the lengths, the first one's turn) plus, for every cut it drops, the metric
of going straight on there: ``metric(dM, dR_cut, dM, 0)``, a run of the segment's length
that fits it exactly but for the weak turn.  For the Gaussian cost that is
``0.5 (dR_cut / 0.35)**2``, the negative log-likelihood of reading a straight run that far
round, so the search weighs a weak turn as a turn against the same rotation read as
noise.

:func:`optimum_with_joins` is the global search over both at once: dynamic programming
over arrival states in which the path's step ``k`` may come from step ``k - j`` through a
run that joins segments ``k - j + 1 .. k`` (``j`` up to ``MAX_JOINED``, or a whole chain of
weak cuts, so that the cuts at the threshold alone are always among the choices and the
optimum never scores above greedy's path).  It is pruned as
:func:`~hallsnap.search.viterbi.viterbi` is, by a lower bound on the rest of the walk
that also counts the joined runs, so it stays exact.  :func:`merge` makes the segments of
the path it found, with :attr:`~hallsnap.Segment.joined_turns_rad` set, so that every
search scores them the same way (:func:`~hallsnap.search.costs.join_costs`).

Examples
--------
A 20 m hallway with a weak cut halfway along it (a 0.3 rad swerve): joining is cheaper
than a turn.

>>> import numpy as np
>>> from hallsnap import HallwayMap, Segment, start_at_node
>>> from hallsnap.search.metrics import gaussian_cost
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 10)],
...                                [("A", "B"), ("B", "C")])
>>> segs = [Segment(0, 10.0, 0.0, 0, 10, 0.0, 1.0),
...         Segment(1, 10.0, 0.3, 10, 20, 1.0, 2.0, weak=True),
...         Segment(2, 10.0, 1.4, 20, 30, 2.0, 3.0)]
>>> moves = hmap.moves()
>>> path, score, start, spans = optimum_with_joins(
...     hmap, moves, segs, start_at_node(hmap, "A", 0.0), gaussian_cost, open_end=False)
>>> spans, [hmap.ids[moves.end[m]] for m in path]
([(0, 1), (2, 2)], ['B', 'C'])
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.costs import join_costs, step_costs, travel_updates
from hallsnap.search.kernels import Graph, advance, compiled_available
from hallsnap.search.metrics import Metric
from hallsnap.search.start import Start
from hallsnap.search.states import FirstMoves, StateSpace, final_costs, first_moves
from hallsnap.search.viterbi import GROWTH, KEEP_CELLS, PASSES, ROUNDING, first_step
from hallsnap.segment import Segment

__all__ = [
    "MAX_JOINED",
    "decide",
    "has_weak_cuts",
    "merge",
    "optimum_with_joins",
    "without_weak_cuts",
]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]

MAX_JOINED = 3  # segments one run may join, at most (but for a whole chain of weak cuts)

Span = tuple[int, int]


def has_weak_cuts(segments: Sequence[Segment]) -> bool:
    """Whether any segment but the first starts with a weak turn."""
    return any(s.weak for s in segments[1:])


def without_weak_cuts(segments: Sequence[Segment]) -> tuple[Segment, ...]:
    """``segments`` with every weak cut joined: the cuts at the strong turns only.

    Examples
    --------
    >>> segs = [Segment(0, 4.0, 0.0, 0, 4, 0.0, 3.0),
    ...         Segment(1, 6.0, 0.2, 4, 10, 4.0, 9.0, weak=True),
    ...         Segment(2, 5.0, 1.5, 10, 15, 10.0, 14.0)]
    >>> [(s.length_m, s.joined_turns_rad) for s in without_weak_cuts(segs)]
    [(10.0, (0.2,)), (5.0, ())]
    """
    if not has_weak_cuts(segments):
        return tuple(segments)
    starts = [0, *(k for k in range(1, len(segments)) if not _joinable(segments, k))]
    ends = [*(k - 1 for k in starts[1:]), len(segments) - 1]
    return merge(segments, list(zip(starts, ends, strict=True)))


def _joinable(segments: Sequence[Segment], k: int) -> bool:
    """Whether segment ``k`` may join the one before: a weak turn, the same way."""
    s, before = segments[k], segments[k - 1]
    return s.weak and (s.length_m < 0) == (before.length_m < 0)


def decide(segments: Iterable[Segment]) -> tuple[Segment, ...]:
    """``segments`` with no weak cut left: each weak turn taken as a turn, as a search did.

    Their join costs stay (:attr:`~hallsnap.Segment.joined_turns_rad`), so a path scores
    the same on them as on the segments it was found on.
    """
    return tuple(replace(s, weak=False) for s in segments)


def merge(segments: Sequence[Segment], spans: Sequence[Span]) -> tuple[Segment, ...]:
    """The segments of ``spans`` (first and last segment of each), numbered from 0.

    Examples
    --------
    >>> segs = [Segment(0, 4.0, 0.0, 0, 4, 0.0, 3.0),
    ...         Segment(1, 6.0, 0.2, 4, 10, 4.0, 9.0, weak=True)]
    >>> merge(segs, [(0, 1)])[0]  # doctest: +NORMALIZE_WHITESPACE
    Segment(index=0, length_m=10.0, turn_rad=0.0, i_start=0, i_end=10, t_start=0.0,
            t_end=9.0, weak=False, joined_turns_rad=(0.2,))
    """
    out = []
    for k, (a, b) in enumerate(spans):
        first, last = segments[a], segments[b]
        inner = [*first.joined_turns_rad]
        for s in segments[a + 1 : b + 1]:
            inner += [s.turn_rad, *s.joined_turns_rad]
        out.append(
            replace(
                first,
                index=k,
                length_m=float(sum(s.length_m for s in segments[a : b + 1])),
                i_end=last.i_end,
                t_end=last.t_end,
                joined_turns_rad=tuple(inner),
            )
        )
    return tuple(out)


def optimum_with_joins(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    starts: Sequence[Start | None],
    metric: Metric,
    *,
    open_end: bool,
    space: StateSpace | None = None,
    compiled: bool | None = None,
) -> tuple[list[int], float, int, list[Span]]:
    """The lowest-cost runs, each for a span of segments joined across weak cuts.

    Returns
    -------
    path : list of int
        One move per span.
    score : float
        The path's total, the join costs included.
    start : int
        Index of the start it begins from.
    spans : list of (int, int)
        The first and last segment of each run.
    """
    space = space or StateSpace.of(hmap, moves)
    fast = compiled_available() if compiled is None else compiled
    lengths, turns = travel_updates(segments)
    first = first_moves(moves, starts)
    if first.move.size == 0:
        raise SnapError("starts: no hallway to leave by from the given start")
    problem = _Problem(space, first, metric, segments, lengths, turns, open_end)
    ends = final_costs(hmap, open_end=open_end)
    found = problem.search(ends, fast=fast)
    if found is None:
        raise SnapError("no walk of the map fits these segments from the given start")
    return found


class _Problem:
    """The costs of every allowed span, their lower bounds, and the pruned passes."""

    def __init__(
        self,
        space: StateSpace,
        first: FirstMoves,
        metric: Metric,
        segments: Sequence[Segment],
        lengths: FloatArray,
        turns: FloatArray,
        open_end: bool,
    ) -> None:
        self.space, self.first, self.metric = space, first, metric
        self.n = len(segments)
        self.graph = Graph(space.src_offsets, space.src_order, space.src, space.dest, space.kind)
        spans = _allowed_spans(segments)
        self.ending: list[list[Span]] = [[] for _ in range(self.n)]
        for span in spans:
            self.ending[span[1]].append(span)
        keep = len(spans) * space.kind_hm_m.size <= KEEP_CELLS
        self.rows: dict[Span, FloatArray] = {}  # kept unless too many
        self.low: dict[Span, float] = {}  # each span's cheapest kind
        self.born: dict[Span, tuple[IntArray, FloatArray, IntArray]] = {}
        self.args: dict[Span, tuple[float, float, float, bool]] = {}
        for a, k in spans:
            dm = float(lengths[a : k + 1].sum())
            extra = join_costs(metric, dm, merge(segments, [(a, k)])[0].joined_turns_rad)
            last = open_end and k == self.n - 1
            if a == 0:
                score, choice = first_step(
                    space, first, metric, dm, float(turns[0]), open_end=last
                )
                live = np.flatnonzero(score < np.inf)
                self.born[(a, k)] = (live, score[live] + extra, choice[live])
                continue
            self.args[(a, k)] = (dm, float(turns[a]), extra, last)
            row = self.row((a, k))
            self.low[(a, k)] = float(row.min()) if row.size else np.inf
            if keep:
                self.rows[(a, k)] = row
        self.rest = self._rest(spans)
        born_end = max((k for _, k in self.born), default=-1)
        self.need = self._earliest_needed(spans, born_end)
        # plain steps (only their own segment, not from the start) go in blocks, which
        # end where a longer span starts from the frontier
        self.simple = np.array(
            [
                self.ending[k] == [(k, k)] and k > 0 and (k, k) not in self.born
                for k in range(self.n)
            ],
            dtype=bool,
        )
        self.kept = np.zeros(self.n, dtype=bool)
        for a, k in spans:
            if k > a > 0:
                self.kept[a - 1] = True

    def row(self, span: Span) -> FloatArray:
        """The cost of every kind of run for the segments of ``span`` joined."""
        if span in self.rows:
            return self.rows[span]
        dm, dr, extra, last = self.args[span]
        hm, hr = self.space.kind_hm_m, self.space.kind_hr_rad
        costs = np.asarray(step_costs(self.metric, dm, dr, hm, hr, open_end=last), np.float64)
        return np.asarray(costs + extra, dtype=np.float64)

    def _rest(self, spans: list[Span]) -> FloatArray:
        """``rest[k]``: a lower bound on the cost of the steps after segment ``k``."""
        rest = np.full(self.n, np.inf)
        rest[-1] = 0.0
        starting: list[list[Span]] = [[] for _ in range(self.n)]
        for span in spans:
            if span[0] > 0:
                starting[span[0]].append(span)
        for k in range(self.n - 2, -1, -1):
            for span in starting[k + 1]:
                rest[k] = min(rest[k], self.low[span] + rest[span[1]])
        return rest

    def _earliest_needed(self, spans: list[Span], born_end: int) -> IntArray:
        """``need[k]``: the earliest step whose frontier a step after ``k`` starts from.

        If every frontier from ``need[k]`` to ``k`` is empty (and no span from the start
        ends after ``k``), no later step can be reached.
        """
        at = np.full(self.n + 1, self.n, dtype=np.int64)  # per last step: earliest start
        for a, k in spans:
            if a > 0:
                at[k] = min(at[k], a - 1)
        need = np.minimum.accumulate(at[::-1])[::-1][1:]  # over the steps after each
        need[:born_end] = -1  # reachable from the start
        return need

    def search(
        self, ends: FloatArray, *, fast: bool
    ) -> tuple[list[int], float, int, list[Span]] | None:
        """Passes with a bound just above the lower bound, loosened until a path survives."""
        floors = [
            float(born[1].min()) + self.rest[k]
            for (_, k), born in self.born.items()
            if born[1].size
        ]
        floor = min(floors, default=np.inf)
        if not np.isfinite(floor):
            return None
        slack = max(0.01, ROUNDING * (1.0 + abs(floor)))
        for _ in range(PASSES):
            found = self._pass(floor + slack, ends, fast=fast)
            if found is not None:
                return found
            slack *= GROWTH
        return self._pass(np.inf, ends, fast=fast)

    def _pass(
        self, bound: float, ends: FloatArray, *, fast: bool
    ) -> tuple[list[int], float, int, list[Span]] | None:
        limit = bound + ROUNDING * (1.0 + abs(bound)) - self.rest
        frontier: list[tuple[IntArray, FloatArray]] = []
        records: list[tuple[IntArray, IntArray, IntArray]] = []  # states, span length, back
        alive = np.zeros(self.n, dtype=np.int64)  # live states per step
        k = 0
        while k < self.n:
            if self.simple[k]:  # a block of plain steps, in one kernel call
                e = k
                while e + 1 < self.n and self.simple[e + 1] and not self.kept[e]:
                    e += 1
                live, score = frontier[k - 1]
                rows = np.vstack([self.row((j, j)) for j in range(k, e + 1)])
                live, score, back, counts = advance(
                    self.graph, rows, limit[k : e + 1], live, score, compiled=fast
                )
                records.extend(_block_records(self.graph, back, counts, e - k + 1))
                frontier.extend([_NONE] * (e - k) + [(live, score)])
                alive[k : e + 1] = counts[: e - k + 1] if counts.size else 0
            else:
                e = k
                frontier.append(_merge_parts(self._parts(k, frontier, fast), limit[k], records))
                alive[k] = frontier[-1][0].size
            start = self.need[e]
            if e < self.n - 1 and start >= 0 and not alive[start : e + 1].any():
                return None  # no later step can be reached
            k = e + 1
        return self._best(frontier[-1], records, ends, limit[-1])

    def _parts(
        self, k: int, frontier: list[tuple[IntArray, FloatArray]], fast: bool
    ) -> list[tuple[IntArray, FloatArray, IntArray, int]]:
        """The candidates for step ``k``: from the start, and through each span ending there."""
        parts = []
        for span in self.ending[k]:
            j = k - span[0] + 1
            if span in self.born:
                live, score, choice = self.born[span]
                parts.append((live, score, choice, j))
            elif frontier[span[0] - 1][0].size:
                live, score = frontier[span[0] - 1]
                new, total, back, _ = advance(
                    self.graph,
                    self.row(span)[None, :],
                    np.array([np.inf]),
                    live,
                    score,
                    compiled=fast,
                )
                parts.append((new, total, back.astype(np.int64), j))
        return parts

    def _best(
        self,
        last: tuple[IntArray, FloatArray],
        records: list[tuple[IntArray, IntArray, IntArray]],
        ends: FloatArray,
        limit: float,
    ) -> tuple[list[int], float, int, list[Span]] | None:
        """The best complete path within ``limit``, if any."""
        live, score = last
        score = score + ends[live]
        done = score <= limit
        if not done.any():
            return None
        live, score = live[done], score[done]
        best = float(score.min())
        return self._finish(records, int(live[score == best].min()), best)

    def _finish(
        self, records: list[tuple[IntArray, IntArray, IntArray]], state: int, best: float
    ) -> tuple[list[int], float, int, list[Span]]:
        """Follow the records back from ``state`` after the last segment."""
        path: list[int] = []
        spans: list[Span] = []
        k = self.n - 1
        while True:
            states, span, back = records[k]
            i = int(np.searchsorted(states, state))
            j, b = int(span[i]), int(back[i])
            spans.append((k - j + 1, k))
            if k - j + 1 == 0:
                path.append(int(self.first.move[b]))
                start = int(self.first.start[b])
                break
            path.append(int(self.space.move[b]))
            state = int(self.space.src[b])
            k -= j
        return path[::-1], best, start, spans[::-1]


_NONE = (np.zeros(0, dtype=np.int64), np.zeros(0))  # a frontier no span starts from


def _block_records(
    graph: Graph, back: NDArray[np.int32], counts: IntArray, steps: int
) -> list[tuple[IntArray, IntArray, IntArray]]:
    """The records of a block of plain steps: per step, its states (sorted) and back."""
    out = []
    end = 0
    for i in range(steps):
        size = int(counts[i]) if i < counts.size else 0
        b = back[end : end + size].astype(np.int64)
        end += size
        states = graph.dest[b]
        order = np.argsort(states, kind="stable")
        out.append((states[order], np.ones(size, dtype=np.int64), b[order]))
    return out


def _merge_parts(
    parts: list[tuple[IntArray, FloatArray, IntArray, int]],
    limit: float,
    records: list[tuple[IntArray, IntArray, IntArray]],
) -> tuple[IntArray, FloatArray]:
    """The best of the candidates per state, kept if within ``limit``; recorded."""
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        records.append((empty, empty, empty))
        return empty, np.zeros(0)
    state = np.concatenate([p[0] for p in parts])
    score = np.concatenate([p[1] for p in parts])
    back = np.concatenate([p[2] for p in parts])
    span = np.concatenate([np.full(p[0].size, p[3], dtype=np.int64) for p in parts])
    order = np.lexsort((back, span, score, state))
    state, score, back, span = state[order], score[order], back[order], span[order]
    head = np.r_[True, state[1:] != state[:-1]] if state.size else np.zeros(0, dtype=bool)
    keep = head & (score <= limit) & (score < np.inf)
    records.append((state[keep], span[keep], back[keep]))
    return state[keep], score[keep]


def _allowed_spans(segments: Sequence[Segment]) -> list[Span]:
    """Every ``(a, k)``: segments ``a .. k`` may be one run.

    Within a chain of segments each joinable to the one before (a weak turn, the same
    way), any ``MAX_JOINED`` in a row, and the whole chain: so the cuts at the threshold
    alone (:func:`without_weak_cuts`) are always among the choices.
    """
    heads = [0, *(k for k in range(1, len(segments)) if not _joinable(segments, k))]
    spans = []
    for c0, c1 in zip(heads, [*(h - 1 for h in heads[1:]), len(segments) - 1], strict=True):
        for k in range(c0, c1 + 1):
            spans += [(a, k) for a in range(k, max(c0, k - MAX_JOINED + 1) - 1, -1)]
        if c1 - c0 + 1 > MAX_JOINED:
            spans.append((c0, c1))
    return spans
