"""The pruned, compiled global search finds exactly what a dense Viterbi pass finds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from conftest import TOY_MAPS, toy_map
from hallsnap import HallwayMap, Segment, SnapError, snap, start_at_node
from hallsnap.map import Moves
from hallsnap.search import kernels, longest_run_m
from hallsnap.search import viterbi as viterbi_module
from hallsnap.search.costs import step_costs, travel_updates
from hallsnap.search.metrics import METRICS, Metric
from hallsnap.search.start import Start
from hallsnap.search.states import StateSpace, first_moves
from hallsnap.search.viterbi import viterbi
from hallsnap.simulate import random_walk, walk_headings

HAVE_NUMBA = kernels.compiled_available()
BACKENDS = [
    pytest.param(True, id="numba", marks=pytest.mark.skipif(not HAVE_NUMBA, reason="no numba")),
    pytest.param(False, id="numpy"),
]


def dense_viterbi(
    moves: Moves,
    segments: Sequence[Segment],
    starts: Sequence[Start | None],
    metric: Metric,
    space: StateSpace,
    *,
    open_end: bool,
) -> tuple[list[int], float, int]:
    """The reference: every state, every segment, costs per transition, no pruning."""
    lengths, turns = travel_updates(segments)
    first = first_moves(moves, starts)
    hr = np.where(np.isnan(first.hr_rad), turns[0], first.hr_rad)
    cost = step_costs(
        metric, lengths[0], turns[0], first.hm_m, hr, open_end=open_end and len(segments) == 1
    )
    dest = space.arrive[first.move]
    order = np.lexsort((cost, dest))
    keep = order[np.r_[True, dest[order][1:] != dest[order][:-1]]]
    score = np.full(space.n_states, np.inf)
    first_choice = np.full(space.n_states, -1)
    score[dest[keep]], first_choice[dest[keep]] = cost[keep], keep
    src = np.append(space.src, space.n_states)[space.into]
    hm = np.append(space.hm_m, 1.0)[space.into]
    hrs = np.append(space.hr_rad, 0.0)[space.into]
    back: list[NDArray[np.int64]] = []
    for k in range(1, len(segments)):
        last = open_end and k == len(segments) - 1
        row = step_costs(metric, lengths[k], turns[k], hm, hrs, open_end=last)
        row[space.into == space.src.size] = np.inf
        total = np.append(score, np.inf)[src] + row
        back.append(np.argmin(total, axis=1))
        score = total[np.arange(space.n_states), back[-1]]
    state = int(np.argmin(score))
    best = float(score[state])
    path = []
    for choice in reversed(back):
        t = int(space.into[state, choice[state]])
        path.append(int(space.move[t]))
        state = int(space.src[t])
    c = int(first_choice[state])
    return [int(first.move[c]), *reversed(path)], best, int(first.start[c])


def noisy_segments(
    hmap: HallwayMap, walk: list[int], rng: np.random.Generator, motion: float, rotation: float
) -> list[Segment]:
    lengths = np.hypot(*np.diff(hmap.xy_m[walk], axis=0).T)
    turns = np.r_[0.0, np.angle(np.exp(1j * np.diff(walk_headings(hmap, walk))))]
    dm = lengths * (1 + rng.uniform(-motion, motion, lengths.size))
    dr = turns + rng.uniform(-rotation, rotation, lengths.size)
    return [
        Segment(k, float(m), float(r), k, k + 1, float(k), float(k + 1))
        for k, (m, r) in enumerate(zip(dm, dr, strict=True))
    ]


def grid(n: int) -> HallwayMap:
    points = [(f"{r}_{c}", 10.0 * c, 10.0 * r) for r in range(n) for c in range(n)]
    halls = [(f"{r}_{c}", f"{r}_{c + 1}") for r in range(n) for c in range(n - 1)]
    halls += [(f"{r}_{c}", f"{r + 1}_{c}") for r in range(n - 1) for c in range(n)]
    return HallwayMap.from_records(points, halls)


def case(
    hmap: HallwayMap, seed: int, steps: int, motion: float, rotation: float
) -> tuple[list[Segment], Moves, StateSpace, list[int]]:
    rng = np.random.default_rng(seed)
    walk = random_walk(hmap, steps, rng=rng, allow_u_turns=True)
    segs = noisy_segments(hmap, walk, rng, motion, rotation)
    moves = hmap.moves(max_length_m=longest_run_m(segs))
    return segs, moves, StateSpace.of(hmap, moves), walk


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("metric", sorted(METRICS))
@pytest.mark.parametrize("name", sorted(TOY_MAPS))
@pytest.mark.parametrize("open_end", [False, True])
def test_same_path_and_score_as_a_dense_pass(
    compiled: bool, metric: str, name: str, open_end: bool
) -> None:
    hmap = toy_map(name)
    for seed in range(4):
        segs, moves, space, walk = case(hmap, seed, 1 + 3 * seed, 0.25, 0.8)
        for starts in ([None], list(start_at_node(hmap, hmap.ids[walk[0]]))):
            want = dense_viterbi(moves, segs, starts, METRICS[metric], space, open_end=open_end)
            got = viterbi(
                hmap,
                moves,
                segs,
                starts,
                METRICS[metric],
                open_end=open_end,
                space=space,
                compiled=compiled,
            )
            assert got == want


@pytest.mark.parametrize("compiled", BACKENDS)
@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.integers(1, 60),
    st.floats(0.0, 0.4),
    st.floats(0.0, 1.2),
    st.sampled_from(sorted(METRICS)),
    st.booleans(),
)
def test_same_as_dense_on_grids(
    compiled: bool,
    seed: int,
    steps: int,
    motion: float,
    rotation: float,
    metric: str,
    unknown_start: bool,
) -> None:
    hmap = grid(3 + seed % 5)
    segs, moves, space, walk = case(hmap, seed, steps, motion, rotation)
    starts = [None] if unknown_start else list(start_at_node(hmap, hmap.ids[walk[0]]))
    want = dense_viterbi(moves, segs, starts, METRICS[metric], space, open_end=False)
    got = viterbi(
        hmap, moves, segs, starts, METRICS[metric], open_end=False, space=space, compiled=compiled
    )
    assert got == want


def rounded(dm: object, dr: object, hm: object, hr: object) -> NDArray[np.float64]:
    """A metric with many exact ties: whole multiples of a quarter."""
    return np.round(4 * METRICS["gaussian"](dm, dr, hm, hr)) / 4  # type: ignore[arg-type]


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("seed", range(12))
def test_ties_are_broken_as_a_dense_pass_breaks_them(compiled: bool, seed: int) -> None:
    hmap = grid(4)
    segs, moves, space, walk = case(hmap, seed, 25, 0.3, 1.0)
    for starts in ([None], list(start_at_node(hmap, hmap.ids[walk[0]]))):
        want = dense_viterbi(moves, segs, starts, rounded, space, open_end=seed % 2 == 1)
        got = viterbi(
            hmap,
            moves,
            segs,
            starts,
            rounded,
            open_end=seed % 2 == 1,
            space=space,
            compiled=compiled,
        )
        assert got == want


@pytest.mark.skipif(not HAVE_NUMBA, reason="no numba")
@pytest.mark.parametrize("seed", range(6))
def test_compiled_and_numpy_kernels_agree_step_by_step(seed: int) -> None:
    rng = np.random.default_rng(seed)
    hmap = grid(5)
    space = StateSpace.of(hmap, hmap.moves(max_length_m=30.0))
    graph = kernels.Graph(space.src_offsets, space.src_order, space.src, space.dest, space.kind)
    costs = rng.integers(0, 4, (40, space.kind_hm_m.size)).astype(np.float64)  # many ties
    limit = np.cumsum(costs.min(axis=1)) + rng.uniform(2, 30)
    live = np.sort(rng.choice(space.n_states, 5, replace=False))
    score = rng.integers(0, 3, live.size).astype(np.float64)
    a = kernels.advance(graph, costs, limit, live, score, compiled=True)
    b = kernels.advance(graph, costs, limit, live, score, compiled=False)
    assert np.array_equal(a[3], b[3])
    steps = np.cumsum(a[3])[:-1]
    for back_a, back_b in zip(np.split(a[2], steps), np.split(b[2], steps), strict=True):
        assert np.array_equal(np.sort(back_a), np.sort(back_b))  # kept in any order
    order_a, order_b = np.argsort(a[0]), np.argsort(b[0])
    assert np.array_equal(a[0][order_a], b[0][order_b])
    assert np.array_equal(a[1][order_a], b[1][order_b])
    if a[0].size:
        end = int(a[0][order_a][0])
        path_a = kernels.trace(graph, a[2], a[3], end, compiled=True)
        path_b = kernels.trace(graph, b[2], b[3], end, compiled=False)
        assert np.array_equal(path_a[0], path_b[0])
        assert path_a[1] == path_b[1]


@pytest.mark.parametrize("compiled", BACKENDS)
def test_a_bound_at_the_optimum_keeps_it_and_one_below_finds_nothing(compiled: bool) -> None:
    hmap = grid(4)
    segs, moves, space, walk = case(hmap, 3, 12, 0.2, 0.6)
    starts = list(start_at_node(hmap, hmap.ids[walk[0]]))
    metric = METRICS["relative"]
    path, score, k = viterbi(
        hmap, moves, segs, starts, metric, open_end=False, space=space, compiled=compiled
    )
    at = viterbi(
        hmap,
        moves,
        segs,
        starts,
        metric,
        open_end=False,
        space=space,
        bound=score,
        compiled=compiled,
    )
    assert at == (path, score, k)
    with pytest.raises(SnapError, match="no walk of the map fits these segments"):
        viterbi(
            hmap,
            moves,
            segs,
            starts,
            metric,
            open_end=False,
            space=space,
            bound=score - 0.01,
            compiled=compiled,
        )


def test_unpruned_when_the_costs_are_too_many_to_keep(monkeypatch: pytest.MonkeyPatch) -> None:
    hmap = grid(5)
    segs, moves, space, walk = case(hmap, 7, 30, 0.25, 0.8)
    starts = list(start_at_node(hmap, hmap.ids[walk[0]]))
    metric = METRICS["gaussian"]
    want = dense_viterbi(moves, segs, starts, metric, space, open_end=True)
    monkeypatch.setattr(viterbi_module, "KEEP_CELLS", 10)
    monkeypatch.setattr(viterbi_module, "BLOCK_CELLS", 50)
    for compiled in [False, *([True] if HAVE_NUMBA else [])]:
        got = viterbi(
            hmap, moves, segs, starts, metric, open_end=True, space=space, compiled=compiled
        )
        assert got == want


def test_snap_uses_the_compiled_step_when_numba_is_there(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    used: list[bool] = []

    def spy(*args: object, compiled: bool) -> object:
        used.append(compiled)
        return kernels.advance(*args, compiled=compiled)  # type: ignore[arg-type]

    monkeypatch.setattr(viterbi_module, "advance", spy)
    hmap = grid(4)
    segs, _, _, walk = case(hmap, 1, 10, 0.1, 0.3)
    snap(hmap, segs, start_at_node(hmap, hmap.ids[walk[0]]), method="global")
    assert used
    assert set(used) == {HAVE_NUMBA}


def test_asking_for_the_compiled_step_without_numba_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(kernels, "_compiled", lambda: None)
    hmap = grid(3)
    segs, moves, space, walk = case(hmap, 2, 5, 0.1, 0.3)
    with pytest.raises(ImportError, match=r"needs numba: pip install 'hallsnap\[fast\]'"):
        viterbi(
            hmap,
            moves,
            segs,
            list(start_at_node(hmap, hmap.ids[walk[0]])),
            METRICS["gaussian"],
            open_end=False,
            space=space,
            compiled=True,
        )
