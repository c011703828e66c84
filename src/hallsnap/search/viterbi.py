"""The globally best path: dynamic programming over arrival states (beyond the paper).

The paper's greedy search "cannot recover once a poor decision is made" (section 4.4).
Because a segment's cost depends only on the run it takes and the hallway the device
arrived by, the path with the lowest *total* cost over all walks of the map is found
exactly by dynamic programming (Viterbi) over :class:`~hallsnap.search.states.StateSpace`
states: after each segment, the best score of every state, and which transition got it
there.  Costs are computed for a block of segments at once, one vectorised metric call
per block, over the transitions into every state laid out as a padded (states x
in-degree) matrix, so that a step is a gather, an add and a minimum along rows.

Optional pruning keeps it exact: every cost is non-negative, so a state whose score
already exceeds the score of some complete path (``bound``) cannot lead to the best path,
and is dropped.  (In this dense form pruning saves no arithmetic, so the default search
passes no bound.)

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap, Segment, start_at_node
>>> from hallsnap.search.metrics import relative_similarity
>>> hmap = HallwayMap.from_records(
...     [("A", 0, 0), ("B", 10, 0), ("C", 10, 10), ("D", 10, -10), ("E", 0, 10)],
...     [("A", "B"), ("B", "C"), ("B", "D"), ("C", "E")])
>>> segs = [Segment(0, 10, 0, 0, 1, 0, 1), Segment(1, 10, 0.7, 1, 2, 1, 2),
...         Segment(2, 10, 1.57, 2, 3, 2, 3)]
>>> moves = hmap.moves()
>>> path, score, _ = viterbi(hmap, moves, segs, start_at_node(hmap, "A", 0.0),
...                          relative_similarity, open_end=False)
>>> [hmap.ids[moves.end[m]] for m in path]
['B', 'C', 'E']
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.costs import step_costs, travel_updates
from hallsnap.search.metrics import Metric
from hallsnap.search.start import Start
from hallsnap.search.states import FirstMoves, StateSpace, first_moves
from hallsnap.segment import Segment

__all__ = ["viterbi"]

BLOCK = 256  # segments whose costs are computed in one metric call ...
BLOCK_CELLS = 2_000_000  # ... at most this many (segment, transition) costs at a time


def viterbi(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    starts: Sequence[Start | None],
    metric: Metric,
    *,
    open_end: bool,
    bound: float = np.inf,
    space: StateSpace | None = None,
) -> tuple[list[int], float, int]:
    """The lowest-cost sequence of runs for ``segments``, its score, and its start's index.

    Parameters
    ----------
    starts : sequence of Start or None
        Where the path may begin (``None``: anywhere, heading unknown).
    bound : float, keyword-only
        The score of any complete path (e.g. greedy's): states that exceed it are pruned.
    space : StateSpace, optional
        Reuse a state space built before.
    """
    space = space or StateSpace.of(hmap, moves)
    lengths, turns = travel_updates(segments)
    first = first_moves(moves, starts)
    if first.move.size == 0:
        raise SnapError("starts: no hallway to leave by from the given start")
    score, first_choice = _first_step(
        space, first, metric, lengths[0], turns[0], open_end=open_end and len(segments) == 1
    )
    score[score > bound + 1e-9] = np.inf
    back: list[NDArray[np.int32]] = []
    src = np.append(space.src, space.n_states)[space.into]  # padding: the dummy state
    k = 1
    while k < len(segments):
        block = max(1, min(BLOCK, BLOCK_CELLS // max(1, space.into.size)))
        stop = min(len(segments), k + block)
        costs = _block_costs(
            space,
            metric,
            lengths[k:stop],
            turns[k:stop],
            open_last=open_end and stop == len(segments),
        )
        for row in costs:
            score, choice = _step(space, np.append(score, np.inf), row, src)
            score[score > bound + 1e-9] = np.inf
            back.append(choice)
        k = stop
    return _backtrack(space, first, score, first_choice, back)


def _first_step(
    space: StateSpace,
    first: FirstMoves,
    metric: Metric,
    dm: float,
    dr: float,
    *,
    open_end: bool,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    hr = np.where(np.isnan(first.hr_rad), dr, first.hr_rad)  # unknown heading: free turn
    cost = step_costs(metric, dm, dr, first.hm_m, hr, open_end=open_end)
    dest = space.arrive[first.move]
    order = np.lexsort((cost, dest))
    keep = order[np.r_[True, dest[order][1:] != dest[order][:-1]]]  # cheapest per state
    score = np.full(space.n_states, np.inf)
    choice = np.full(space.n_states, -1, dtype=np.int64)
    score[dest[keep]] = cost[keep]
    choice[dest[keep]] = keep
    return score, choice


def _block_costs(
    space: StateSpace,
    metric: Metric,
    dm: NDArray[np.float64],
    dr: NDArray[np.float64],
    *,
    open_last: bool,
) -> NDArray[np.float64]:
    """Costs of a block of segments, shape (segments, states, in-degree), padding inf."""
    hm = np.append(space.hm_m, 1.0)[space.into]
    hr = np.append(space.hr_rad, 0.0)[space.into]
    costs = np.asarray(
        metric(dm[:, None, None], dr[:, None, None], hm[None], hr[None]), dtype=np.float64
    )
    if open_last:
        costs[-1] = step_costs(metric, float(dm[-1]), float(dr[-1]), hm, hr, open_end=True)
    costs[:, space.into == space.src.size] = np.inf
    return costs


def _step(
    space: StateSpace,
    score: NDArray[np.float64],
    cost: NDArray[np.float64],
    src: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """One segment: every state's best score, and the column of ``into`` that gave it."""
    total = score[src] + cost
    column = np.argmin(total, axis=1)
    best = np.take_along_axis(total, column[:, None], axis=1)[:, 0]
    return best, column.astype(np.int32)


def _backtrack(
    space: StateSpace,
    first: FirstMoves,
    score: NDArray[np.float64],
    first_choice: NDArray[np.int64],
    back: list[NDArray[np.int32]],
) -> tuple[list[int], float, int]:
    state = int(np.argmin(score))
    if not np.isfinite(score[state]):
        raise SnapError("no walk of the map fits these segments from the given start")
    path = []
    for choice in reversed(back):
        t = int(space.into[state, choice[state]])
        path.append(int(space.move[t]))
        state = int(space.src[t])
    c = int(first_choice[state])
    path.append(int(first.move[c]))
    path.reverse()
    return path, float(score.min()), int(first.start[c])
