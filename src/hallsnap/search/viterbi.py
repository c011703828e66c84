"""The globally best path: dynamic programming over arrival states (beyond the paper).

The paper's greedy search "cannot recover once a poor decision is made" (section 4.4).
Because a segment's cost depends only on the run it takes and the hallway the device
arrived by, the path with the lowest *total* cost over all walks of the map is found
exactly by dynamic programming (Viterbi) over :class:`~hallsnap.search.states.StateSpace`
states: after each segment, the best score of every state, and which transition got it
there.

Three things make it fast and keep it exact:

- *Costs by kind.*  A transition's cost depends only on its run's length and rotation, and
  a map has far fewer distinct (length, rotation) pairs than transitions (a grid has a
  dozen), so the metric is called once per block of segments over the distinct pairs,
  and a transition looks its cost up.
- *Pruning by a bound.*  Every segment costs at least the cheapest of its kinds, so a
  state whose score plus the cheapest possible rest of the walk exceeds a bound ``B`` on
  the optimum cannot be on the best path and is dropped (a branch-and-bound on the
  Viterbi lattice; it needs no sign on the costs).  ``B`` starts just above that lower
  bound and is loosened until a complete path survives: a survivor scores at most ``B``,
  so the optimum does, and none of its states was dropped.  Ties between predecessors
  are broken as in a dense pass (the lowest transition index), so the path is the one the
  dense pass finds.  Where the walk fits the map well only the states near it stay live,
  so a step costs what its few live states cost, not what the map does.
- *A compiled step.*  The walk over the live states' transitions is a loop that numba
  compiles (the ``hallsnap[fast]`` extra, see :mod:`~hallsnap.search.kernels`); without
  numba the same step is a few numpy calls per segment, with identical results.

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

from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.costs import step_costs, travel_updates
from hallsnap.search.kernels import Graph, advance, compiled_available, trace
from hallsnap.search.metrics import Metric
from hallsnap.search.start import Start
from hallsnap.search.states import FirstMoves, StateSpace, final_costs, first_moves
from hallsnap.segment import Segment

__all__ = ["first_step", "viterbi"]

BLOCK_CELLS = 250_000  # (segment, kind) costs computed in one metric call, at most
KEEP_CELLS = 8_000_000  # costs kept for the whole walk (so that it can be pruned), at most
ROUNDING = 1e-9  # relative slack on every bound, far above the rounding of a sum of costs
GROWTH = 4.0  # a pass whose frontier dies loosens the bound at least this much ...
MAX_GROWTH = 64.0  # ... and at most this much
PASSES = 8  # bounded passes before one with only the caller's bound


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
    compiled: bool | None = None,
) -> tuple[list[int], float, int]:
    """The lowest-cost sequence of runs for ``segments``, its score, and its start's index.

    Parameters
    ----------
    starts : sequence of Start or None
        Where the path may begin (``None``: anywhere, heading unknown).
    bound : float, keyword-only
        The score of any complete path (e.g. greedy's): states that cannot finish below
        it are pruned.
    space : StateSpace, optional
        Reuse a state space built before.
    compiled : bool, optional
        Use the compiled step (numba); by default whenever numba can be imported.
    """
    space = space or StateSpace.of(hmap, moves)
    fast = compiled_available() if compiled is None else compiled
    lengths, turns = travel_updates(segments)
    first = first_moves(moves, starts)
    if first.move.size == 0:
        raise SnapError("starts: no hallway to leave by from the given start")
    score, first_choice = first_step(
        space, first, metric, lengths[0], turns[0], open_end=open_end and len(segments) == 1
    )
    ends = final_costs(hmap, open_end=open_end)
    rows = (len(segments) - 1) * space.kind_hm_m.size
    if rows > KEEP_CELLS:  # too many costs to keep: one pass, unpruned but for ``bound``
        blocks = _cost_blocks(space, metric, lengths[1:], turns[1:], open_end=open_end)
        one = _pass(space, score, blocks, np.zeros(len(segments)), bound, ends, fast=fast)
        found = one if isinstance(one, tuple) else None
    else:
        costs = np.concatenate(
            [c for _, c in _cost_blocks(space, metric, lengths[1:], turns[1:], open_end=open_end)]
            or [np.zeros((0, space.kind_hm_m.size))]
        )
        found = _pruned(space, score, costs, bound, ends, fast=fast)
    if found is None:
        raise SnapError("no walk of the map fits these segments from the given start")
    path, total, first_state = found
    c = int(first_choice[first_state])
    return [int(first.move[c]), *space.move[path].tolist()], total, int(first.start[c])


Found = tuple[NDArray[np.int64], float, int]


def _pruned(
    space: StateSpace,
    score: NDArray[np.float64],
    costs: NDArray[np.float64],
    bound: float,
    ends: NDArray[np.float64],
    *,
    fast: bool,
) -> Found | None:
    """Passes with a bound just above the lower bound, loosened until a path survives."""
    if costs.shape[1] == 0 and costs.shape[0] > 0:
        return None  # no transitions at all: no second segment fits
    rest = np.r_[np.cumsum(costs.min(axis=1)[::-1])[::-1], 0.0]  # cheapest rest, per step
    floor = float(score.min() + rest[0])
    if not np.isfinite(floor):
        return None
    spread = np.median(costs, axis=1) - costs.min(axis=1) if costs.size else np.zeros(1)
    slack = max(float(np.mean(spread)) * 0.001, ROUNDING * (1.0 + abs(floor)))
    for _ in range(PASSES):
        limit = floor + slack
        if limit >= bound:
            break
        found = _pass(space, score, [(0, costs)], rest, limit, ends, fast=fast)
        if isinstance(found, tuple):
            return found
        slack *= min(MAX_GROWTH, max(GROWTH, 1.5 * rest.size / max(found, 1)))
    found = _pass(space, score, [(0, costs)], rest, bound, ends, fast=fast)
    return found if isinstance(found, tuple) else None


def _pass(
    space: StateSpace,
    first_score: NDArray[np.float64],
    blocks: Iterator[tuple[int, NDArray[np.float64]]] | list[tuple[int, NDArray[np.float64]]],
    rest: NDArray[np.float64],
    bound: float,
    ends: NDArray[np.float64],
    *,
    fast: bool,
) -> Found | int:
    """One pass with bound ``bound``: the best path, or the step where every state died.

    ``rest[k]`` is a lower bound on the cost of the segments after step ``k`` (step 0 is
    the first segment); ending in state ``s`` costs ``ends[s]`` more.
    """
    limit = bound + ROUNDING * (1.0 + abs(bound)) - rest
    graph = Graph(space.src_offsets, space.src_order, space.src, space.dest, space.kind)
    live = np.flatnonzero((first_score <= limit[0]) & (first_score < np.inf))
    score = first_score[live]
    backs, counts = [], []
    for k, block in blocks:
        if live.size == 0:
            break
        live, score, back, count = advance(
            graph, block, limit[k + 1 : k + 1 + len(block)], live, score, compiled=fast
        )
        backs.append(back)
        counts.append(count)
    score = score + ends[live]
    done = score <= limit[-1]  # so that no path pruned before could have been better
    live, score = live[done], score[done]
    if live.size == 0:
        return 1 + int(sum(int(np.count_nonzero(c)) for c in counts))
    best = score.min()
    state = int(live[score == best].min())
    path, first_state = trace(
        graph,
        np.concatenate(backs) if backs else np.zeros(0, dtype=np.int32),
        np.concatenate(counts) if counts else np.zeros(0, dtype=np.int64),
        state,
        compiled=fast,
    )
    return path, float(best), first_state


def first_step(
    space: StateSpace,
    first: FirstMoves,
    metric: Metric,
    dm: float,
    dr: float,
    *,
    open_end: bool,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Every state's cost after the first segment, and the first move that got it there."""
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


def _cost_blocks(
    space: StateSpace,
    metric: Metric,
    dm: NDArray[np.float64],
    dr: NDArray[np.float64],
    *,
    open_end: bool,
) -> Iterator[tuple[int, NDArray[np.float64]]]:
    """Costs of every kind for blocks of segments: ``(first row, costs)``, (rows, kinds)."""
    hm, hr = space.kind_hm_m, space.kind_hr_rad
    block = max(1, BLOCK_CELLS // max(1, hm.size))
    for k in range(0, dm.size, block):
        stop = min(dm.size, k + block)
        costs = np.asarray(
            metric(dm[k:stop, None], dr[k:stop, None], hm[None], hr[None]), dtype=np.float64
        )
        if open_end and stop == dm.size:
            costs[-1] = step_costs(metric, float(dm[-1]), float(dr[-1]), hm, hr, open_end=True)
        yield k, costs
