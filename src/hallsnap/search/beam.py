"""Beam search: keep the K best distinct partial paths (paper, section 5.1, Fig. 4f).

Instead of one guess, the paper keeps "a set of 5 unique guesses": after each segment,
every partial path in the set is extended by every run that may follow, and the K with
the lowest cumulative cost are kept.  Paths that differ in any run are distinct, so the
set never holds the same intersection sequence twice.  With K = 1 it is the greedy search.

Examples
--------
>>> from hallsnap import HallwayMap, Segment, start_at_node
>>> from hallsnap.search.metrics import relative_similarity
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 10, 10), ("D", 10, -10)],
...                                [("A", "B"), ("B", "C"), ("B", "D")])
>>> moves = hmap.moves()
>>> found = beam(hmap, moves, [Segment(0, 10, 0, 0, 1, 0, 1), Segment(1, 10, 1.5, 1, 2, 1, 2)],
...              start_at_node(hmap, "A", 0.0), relative_similarity, width=3, open_end=False)
>>> [[hmap.ids[moves.end[m]] for m in path] for path, _, _ in found]
[['B', 'C'], ['B', 'A'], ['B', 'D']]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from hallsnap.arrays import concat_ranges
from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.costs import step_costs, travel_updates
from hallsnap.search.metrics import Metric
from hallsnap.search.start import Start
from hallsnap.search.states import StateSpace, end_costs, first_moves
from hallsnap.segment import Segment

__all__ = ["beam"]


def beam(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    starts: Sequence[Start | None],
    metric: Metric,
    *,
    width: int,
    open_end: bool,
    space: StateSpace | None = None,
) -> list[tuple[list[int], float, int]]:
    """The best ``width`` complete paths, best first: ``(runs, score, start index)`` each."""
    if width < 1:
        raise SnapError(f"beam width: expected at least 1, got {width}")
    space = space or StateSpace.of(hmap, moves)
    lengths, turns = travel_updates(segments)
    first = first_moves(moves, starts)
    if first.move.size == 0:
        raise SnapError("starts: no hallway to leave by from the given start")
    hr = np.where(np.isnan(first.hr_rad), turns[0], first.hr_rad)
    cost = step_costs(
        metric,
        float(lengths[0]),
        float(turns[0]),
        first.hm_m,
        hr,
        open_end=open_end and len(segments) == 1,
    )
    if len(segments) == 1:
        cost = cost + end_costs(hmap, moves.end[first.move], open_end=open_end)
    keep = _cheapest_per_move(first.move, cost)
    keep = keep[_best(cost[keep], width)]
    score, state = cost[keep], space.arrive[first.move[keep]]
    history: list[tuple[NDArray[np.int64], NDArray[np.int64]]] = [(keep, first.move[keep])]
    for k in range(1, len(segments)):
        counts = space.src_offsets[state + 1] - space.src_offsets[state]
        t = space.src_order[concat_ranges(space.src_offsets[state], counts)]
        parent = np.repeat(np.arange(state.size), counts)
        step = step_costs(
            metric,
            float(lengths[k]),
            float(turns[k]),
            space.hm_m[t],
            space.hr_rad[t],
            open_end=open_end and k == len(segments) - 1,
        )
        if k == len(segments) - 1:
            step = step + end_costs(hmap, moves.end[space.move[t]], open_end=open_end)
        total = score[parent] + step
        keep = _best(total, width)
        score, state = total[keep], space.dest[t[keep]]
        history.append((parent[keep], space.move[t[keep]]))
    return [_backtrack(history, first.start, i, float(score[i])) for i in range(score.size)]


def _cheapest_per_move(move: NDArray[np.int64], cost: NDArray[np.float64]) -> NDArray[np.int64]:
    """One first move per run: several starts at one intersection share its runs."""
    order = np.lexsort((np.arange(cost.size), cost, move))
    first_of_run = np.r_[True, move[order][1:] != move[order][:-1]]
    return np.sort(order[first_of_run]).astype(np.int64)


def _best(values: NDArray[np.float64], width: int) -> NDArray[np.int64]:
    """Indices of the ``width`` smallest values, smallest first (ties by position)."""
    if values.size > width:
        part = np.argpartition(values, width - 1)[:width]
        return part[np.lexsort((part, values[part]))].astype(np.int64)
    return np.lexsort((np.arange(values.size), values)).astype(np.int64)


def _backtrack(
    history: list[tuple[NDArray[np.int64], NDArray[np.int64]]],
    start_of_first: NDArray[np.int64],
    index: int,
    score: float,
) -> tuple[list[int], float, int]:
    path = []
    for parent, move in reversed(history[1:]):
        path.append(int(move[index]))
        index = int(parent[index])
    first_index, first_move = history[0]
    path.append(int(first_move[index]))
    path.reverse()
    return path, score, int(start_of_first[first_index[index]])
