"""The inner loops of the global search: one pass over the live states per segment.

:func:`advance` moves a sparse frontier of live states (each with its best score) through a
block of segments.  For every live state it walks the transitions leaving it, adds the
transition's cost, keeps per arrival state the lowest total (ties: the lowest transition
index, as a dense ``argmin`` over the state's incoming transitions would), and drops the
states whose new score exceeds the step's limit.  :func:`trace` follows the kept back
pointers from the last state to the first.

Both come in two versions with identical results: a compiled one (numba, the
``hallsnap[fast]`` extra), used whenever numba can be imported, and a numpy one, a few
vectorised calls per segment.  The compiled loops are cached on disk, so only the very
first call in an environment pays for compiling them.

Examples
--------
Two states, each with one transition into the other, and one live state:

>>> import numpy as np
>>> graph = Graph(src_offsets=np.array([0, 1, 2]), src_order=np.array([1, 0]),
...               src=np.array([1, 0]), dest=np.array([0, 1]), kind=np.array([0, 0]))
>>> costs = np.array([[0.5], [0.25]])
>>> live, score, back, counts = advance(
...     graph, costs, np.full(2, np.inf), np.array([0]), np.array([1.0]), compiled=False)
>>> live.tolist(), score.tolist(), back.tolist(), counts.tolist()
([0], [1.75], [1, 0], [1, 1])
"""

from __future__ import annotations

import functools
import importlib.util
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.arrays import concat_ranges

__all__ = ["Graph", "advance", "compiled_available", "trace"]

logger = logging.getLogger(__name__)

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Graph:
    """The transitions as the kernels need them (see :class:`~.states.StateSpace`).

    Attributes
    ----------
    src_offsets, src_order : ndarray of int
        ``src_order[src_offsets[s]:src_offsets[s + 1]]`` are the transitions leaving ``s``.
    src, dest : ndarray of int, shape (t,)
        Each transition's state before and after.
    kind : ndarray of int, shape (t,)
        Each transition's column in the cost matrix.
    """

    src_offsets: IntArray
    src_order: IntArray
    src: IntArray
    dest: IntArray
    kind: IntArray


def compiled_available() -> bool:
    """Whether the compiled kernels can be used (numba is installed and imports)."""
    return _compiled() is not None


def advance(
    graph: Graph,
    costs: FloatArray,
    limit: FloatArray,
    live: IntArray,
    score: FloatArray,
    *,
    compiled: bool,
) -> tuple[IntArray, FloatArray, NDArray[np.int32], IntArray]:
    """Move the live states through the segments of a block.

    Parameters
    ----------
    graph : Graph
    costs : ndarray, shape (segments, kinds)
        Each segment's cost of every kind of transition.
    limit : ndarray, shape (segments,)
        After segment ``k``, a state whose score exceeds ``limit[k]`` is dropped.
    live, score : ndarray, shape (n,)
        The live states and their scores.
    compiled : bool, keyword-only
        Use the compiled loop (numba must be importable).

    Returns
    -------
    live, score : ndarray
        The live states after the block (empty if none is left) and their scores.
    back : ndarray of int32
        For each segment in turn, for each state kept after it, the transition that got
        there (its arrival state is ``graph.dest[t]``).
    counts : ndarray of int, shape (segments,)
        How many states were kept after each segment (zeros after the frontier dies).
    """
    costs = np.ascontiguousarray(costs, dtype=np.float64)
    limit = np.ascontiguousarray(limit, dtype=np.float64)
    if compiled:
        kernels = _compiled()
        if kernels is None:
            raise ImportError("the compiled search needs numba: pip install 'hallsnap[fast]'")
        result: tuple[IntArray, FloatArray, NDArray[np.int32], IntArray] = kernels[0](
            graph.src_offsets, graph.src_order, graph.dest, graph.kind, costs, limit, live, score
        )
        return result
    return _advance_numpy(graph, costs, limit, live, score)


def trace(
    graph: Graph, back: NDArray[np.int32], counts: IntArray, state: int, *, compiled: bool
) -> tuple[IntArray, int]:
    """The transitions of the path that ends in ``state``, first to last, and its first state."""
    kernels = _compiled() if compiled else None
    if kernels is not None:
        result: tuple[IntArray, int] = kernels[1](graph.src, graph.dest, back, counts, state)
        return result
    ends = np.cumsum(counts)
    path = np.empty(counts.size, dtype=np.int64)
    for k in range(counts.size - 1, -1, -1):
        kept = back[ends[k] - counts[k] : ends[k]]
        t = int(kept[np.flatnonzero(graph.dest[kept] == state)[0]])
        path[k], state = t, int(graph.src[t])
    return path, state


def _advance_numpy(
    graph: Graph, costs: FloatArray, limit: FloatArray, live: IntArray, score: FloatArray
) -> tuple[IntArray, FloatArray, NDArray[np.int32], IntArray]:
    counts = np.zeros(costs.shape[0], dtype=np.int64)
    back = []
    for k, row in enumerate(costs):
        t, total = _candidates(graph, row, live, score)
        dest = graph.dest[t]
        starts = np.flatnonzero(np.r_[True, dest[1:] != dest[:-1]]) if t.size else t
        best = np.minimum.reduceat(total, starts) if t.size else total
        keep = (best <= limit[k]) & (best < np.inf)
        hit = np.flatnonzero(total == np.repeat(best, np.diff(np.r_[starts, t.size])))
        first = hit[np.searchsorted(hit, starts[keep])]  # per dest, the lowest t of its best
        live, score = dest[first], best[keep]
        back.append(t[first].astype(np.int32))
        counts[k] = live.size
        if live.size == 0:
            break
    return live, score, _concat(back), counts


def _candidates(
    graph: Graph, row: FloatArray, live: IntArray, score: FloatArray
) -> tuple[IntArray, FloatArray]:
    """Every transition out of a live state, sorted (so by arrival state), and its total."""
    fan = graph.src_offsets[live + 1] - graph.src_offsets[live]
    t = graph.src_order[concat_ranges(graph.src_offsets[live], fan)]
    total = np.repeat(score, fan) + row[graph.kind[t]]
    order = np.argsort(t)
    return t[order], total[order]


def _concat(parts: list[NDArray[np.int32]]) -> NDArray[np.int32]:
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int32)


def _advance_loop(
    src_offsets: IntArray,
    src_order: IntArray,
    dest: IntArray,
    kind: IntArray,
    costs: FloatArray,
    limit: FloatArray,
    live: IntArray,
    score: FloatArray,
) -> tuple[IntArray, FloatArray, NDArray[np.int32], IntArray]:  # pragma: no cover (compiled)
    """:func:`advance` as plain loops, for numba to compile."""
    n_states = src_offsets.size - 1
    best = np.full(n_states, np.inf)
    arg = np.full(n_states, -1, dtype=np.int64)
    touched = np.empty(n_states, dtype=np.int64)
    cur = np.empty(n_states, dtype=np.int64)
    cur_score = np.empty(n_states, dtype=np.float64)
    n_live = live.size
    cur[:n_live] = live
    cur_score[:n_live] = score
    counts = np.zeros(costs.shape[0], dtype=np.int64)
    back = np.empty(max(64, 4 * n_live), dtype=np.int32)
    n_back = 0
    for k in range(costs.shape[0]):
        n_touched = 0
        for i in range(n_live):
            s = cur[i]
            base = cur_score[i]
            for p in range(src_offsets[s], src_offsets[s + 1]):
                t = src_order[p]
                d = dest[t]
                total = base + costs[k, kind[t]]
                if arg[d] < 0:
                    touched[n_touched] = d
                    n_touched += 1
                    best[d] = total
                    arg[d] = t
                elif total < best[d] or (total == best[d] and t < arg[d]):
                    best[d] = total
                    arg[d] = t
        if n_back + n_touched > back.size:
            grown = np.empty(2 * back.size + n_touched, dtype=np.int32)
            grown[:n_back] = back[:n_back]
            back = grown
        n_live = 0
        for i in range(n_touched):
            d = touched[i]
            if best[d] <= limit[k] and best[d] < np.inf:
                cur[n_live] = d
                cur_score[n_live] = best[d]
                back[n_back] = arg[d]
                n_live += 1
                n_back += 1
            best[d] = np.inf
            arg[d] = -1
        counts[k] = n_live
        if n_live == 0:
            break
    return cur[:n_live].copy(), cur_score[:n_live].copy(), back[:n_back].copy(), counts


def _trace_loop(
    src: IntArray, dest: IntArray, back: NDArray[np.int32], counts: IntArray, state: int
) -> tuple[IntArray, int]:  # pragma: no cover (compiled)
    """:func:`trace` as plain loops, for numba to compile."""
    path = np.empty(counts.size, dtype=np.int64)
    end = counts.sum()
    for k in range(counts.size - 1, -1, -1):
        begin = end - counts[k]
        for i in range(begin, end):
            if dest[back[i]] == state:
                path[k] = back[i]
                state = src[back[i]]
                break
        end = begin
    return path, state


@functools.cache
def _compiled() -> tuple[Callable[..., Any], Callable[..., Any]] | None:
    """The two loops compiled by numba (cached on disk), or None without numba."""
    if importlib.util.find_spec("numba") is None:
        return None
    try:
        import numba  # optional, and slow to import: only when first needed
    except ImportError as err:  # pragma: no cover (a broken install)
        logger.debug("numba does not import, the search runs on numpy: %s", err)
        return None
    jit = numba.njit(cache=True, nogil=True)
    return jit(_advance_loop), jit(_trace_loop)
