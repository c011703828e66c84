"""A snap problem searched greedily, by beam or globally, and its N best paths."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.beam import beam
from hallsnap.search.costs import assemble, travel_updates
from hallsnap.search.greedy import greedy_snap
from hallsnap.search.joins import has_weak_cuts, merge, optimum_with_joins, without_weak_cuts
from hallsnap.search.metrics import Metric
from hallsnap.search.result import SnappedSegment
from hallsnap.search.start import Start, start_at_node
from hallsnap.search.states import StateSpace
from hallsnap.search.viterbi import viterbi
from hallsnap.segment import Segment

__all__ = ["Ranked", "SnapProblem", "every_start"]

Found = tuple[Start, tuple[SnappedSegment, ...], float]


class SnapProblem:
    """One snap problem (map, segments, metric), searched in different ways.

    Only the global search weighs weak cuts (:mod:`~hallsnap.search.joins`); greedy and
    beam search snap the segments with every weak cut joined, at its join cost.

    Every search's result goes through :func:`~hallsnap.search.costs.assemble`, so all
    are scored the same way and their scores compare exactly.
    """

    def __init__(
        self,
        hmap: HallwayMap,
        moves: Moves,
        segments: Sequence[Segment],
        metric: Metric,
        open_end: bool,
    ) -> None:
        self.hmap, self.moves, self.segments = hmap, moves, segments
        self.plain = without_weak_cuts(segments)  # what greedy and beam search snap
        self.metric, self.open_end = metric, open_end
        self.space = StateSpace.of(hmap, moves)

    def greedy(self, starts: Sequence[Start]) -> Found:
        """The paper's greedy search from each start; the best."""
        results = []
        for start in starts:
            snapped = greedy_snap(
                self.hmap, self.moves, self.plain, start, self.metric, open_end=self.open_end
            )
            results.append((start, snapped, float(sum(s.cost for s in snapped))))
        return min(results, key=lambda r: r[2])

    def beam(self, starts: Sequence[Start] | None, width: int) -> Found:
        """Beam search ``width`` wide; never worse than greedy from known starts."""
        found = self.paths(starts, width)
        best = self.result(starts, *found[0])
        if starts is not None:
            best = min(best, self.greedy(starts), key=lambda r: r[2])
        return best

    def paths(
        self, starts: Sequence[Start] | None, width: int
    ) -> list[tuple[list[int], float, int]]:
        """The complete paths of a beam search: ``(runs, score, start index)``."""
        return beam(
            self.hmap,
            self.moves,
            self.plain,
            _or_anywhere(starts),
            self.metric,
            width=width,
            open_end=self.open_end,
            space=self.space,
        )

    def optimum(self, starts: Sequence[Start] | None) -> Found:
        """The global optimum (dynamic programming over every state, exact).

        Where segments start with a weak turn it may join them to the one before
        (:mod:`~hallsnap.search.joins`): the result's segments are then fewer.
        """
        args = (self.hmap, self.moves, self.segments, _or_anywhere(starts), self.metric)
        if has_weak_cuts(self.segments):
            path, _, k, spans = optimum_with_joins(*args, open_end=self.open_end, space=self.space)
            return self.result(starts, path, 0.0, k, merge(self.segments, spans))
        path, _, k = viterbi(*args, open_end=self.open_end, space=self.space)
        return self.result(starts, path, 0.0, k)

    def result(
        self,
        starts: Sequence[Start] | None,
        path: list[int],
        _score: float,
        k: int,
        segments: Sequence[Segment] | None = None,
    ) -> Found:
        """Score ``path`` as every search does; an unknown start is where it begins.

        ``segments`` (default: the problem's, without weak cuts) are those ``path`` has
        a run for.
        """
        start = starts[k] if starts is not None else self._start_of(path[0])
        snapped = assemble(
            self.hmap,
            self.moves,
            self.plain if segments is None else segments,
            start,
            path,
            self.metric,
            open_end=self.open_end,
            free_first_turn=starts is None,
        )
        return start, snapped, float(sum(s.cost for s in snapped))

    def _start_of(self, first: int) -> Start:
        """For an unknown start: the start of the first run, heading so that its turn fits."""
        turn = float(travel_updates(self.segments)[1][0])
        node = int(self.moves.start[first])
        heading = float(wrap_angle(self.moves.heading_out_rad[first] - turn))
        return Start(node, heading, self.hmap.xy_m[node])


def _or_anywhere(starts: Sequence[Start] | None) -> Sequence[Start | None]:
    return [None] if starts is None else list(starts)


def every_start(hmap: HallwayMap) -> tuple[Start, ...]:
    """Every intersection with every heading along one of its hallways."""
    return tuple(
        s
        for node in range(len(hmap))
        if hmap.headings_from(node).size
        for s in start_at_node(hmap, hmap.ids[node])
    )


@dataclass(frozen=True, slots=True, eq=False)
class Ranked:
    """One of the N best paths, with the probability that it is the right one."""

    start: Start
    segments: tuple[SnappedSegment, ...]
    score: float
    confidence: float


def rank(found: list[Found], n: int, *, log_likelihood: bool) -> list[Ranked]:
    """The ``n`` best distinct paths of ``found``, each with a confidence.

    With ``log_likelihood`` (a cost that is a negative log-likelihood, as ``"gaussian"``
    is, with its U-turn prior: a log-posterior), path ``i``'s weight is
    ``exp(-score_i)``.  Otherwise each segment's cost is taken as a Gaussian deviation
    whose variance is the best path's mean squared cost (at least ``0.05**2``):
    ``exp(-sum(c_i**2) / (2 s**2))``.  Either way the weights are normalised over the
    listed paths, so the confidence is the probability of each among them; paths not
    listed get none, which makes it optimistic when ``n`` is small and the map is
    ambiguous.
    """
    unique: dict[tuple[int, ...], Found] = {}
    for f in sorted(found, key=lambda f: f[2]):
        key = tuple(x for s in f[1] for x in s.nodes[1:])
        unique.setdefault((f[0].node, *key), f)
    best = list(unique.values())[:n]
    if log_likelihood:
        energy = np.array([f[2] for f in best]) - best[0][2]
    else:
        squares = np.array([sum(s.cost**2 for s in f[1]) for f in best])
        variance = max(squares[0] / len(best[0][1]), MIN_SPREAD**2)
        energy = (squares - squares[0]) / (2 * variance)
    weight = np.exp(-energy)
    return [
        Ranked(f[0], f[1], f[2], float(w / weight.sum()))
        for f, w in zip(best, weight, strict=True)
    ]


MIN_SPREAD = 0.05
