"""Weak cuts: the global search with joins is exact, and it recovers misread turns."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from importlib import resources

import numpy as np
import pytest

from conftest import TOY_MAPS, legs_odometry, toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    OdometryError,
    Segment,
    SnapError,
    snap,
    snap_odometry,
    start_at_node,
)
from hallsnap.corridors import WEAK_TURN_FRACTION, turn_threshold_rad
from hallsnap.geometry import wrap_angle
from hallsnap.io import read_map
from hallsnap.pipeline import route_alternatives
from hallsnap.search import joins, longest_run_m
from hallsnap.search.costs import assemble, join_costs
from hallsnap.search.joins import (
    MAX_JOINED,
    has_weak_cuts,
    merge,
    optimum_with_joins,
    without_weak_cuts,
)
from hallsnap.search.metrics import METRICS, Metric, gaussian_cost
from hallsnap.search.start import Start
from hallsnap.search.viterbi import viterbi
from hallsnap.segment import WEAK_TURN_MAX_RAD, segment_turns
from hallsnap.simulate import random_walk, simulate_walk, walk_headings
from hallsnap.study import Level, trajectory
from test_viterbi import BACKENDS, grid, noisy_segments

Span = tuple[int, int]


def with_weak_cuts(
    segments: list[Segment], rng: np.random.Generator, n_weak: int
) -> list[Segment]:
    """Mark some cuts weak, and split some segments in two at a made-up weak cut."""
    out: list[Segment] = []
    for s in segments:
        if rng.random() < 0.3 and abs(s.length_m) > 2:
            part = float(rng.uniform(0.3, 0.7))
            swerve = float(rng.uniform(-0.6, 0.6))
            out.append(Segment(0, s.length_m * part, s.turn_rad, 0, 1, 0.0, 1.0))
            out.append(Segment(0, s.length_m * (1 - part), swerve, 1, 2, 1.0, 2.0, weak=True))
        else:
            weak = bool(out) and len([x for x in out if x.weak]) < n_weak and rng.random() < 0.3
            out.append(Segment(0, s.length_m, s.turn_rad, 0, 1, 0.0, 1.0, weak=weak))
    return [
        Segment(k, s.length_m, s.turn_rad, k, k + 1, float(k), float(k + 1), s.weak)
        for k, s in enumerate(out)
    ]


def span_choices(segments: Sequence[Segment]) -> list[list[Span]]:
    """Every way to join segments across their weak cuts: MAX_JOINED at most per run, or
    a whole chain of weak cuts."""
    weak = [k for k in range(1, len(segments)) if segments[k].weak]
    choices = []
    for drop in itertools.product([False, True], repeat=len(weak)):
        dropped = {k for k, d in zip(weak, drop, strict=True) if d}
        starts = [0, *(k for k in range(1, len(segments)) if k not in dropped)]
        ends = [*(k - 1 for k in starts[1:]), len(segments) - 1]
        spans = list(zip(starts, ends, strict=True))
        whole = {(s.i_start, s.i_end) for s in without_weak_cuts(segments)}
        if all(
            b - a < MAX_JOINED or (segments[a].i_start, segments[b].i_end) in whole
            for a, b in spans
        ):
            choices.append(spans)
    return choices


def brute_force(
    hmap: HallwayMap,
    segments: list[Segment],
    starts: Sequence[Start | None],
    metric: Metric,
    *,
    open_end: bool,
) -> float:
    """The best total over every choice of joins, each searched by the plain Viterbi."""
    best = np.inf
    for spans in span_choices(segments):
        merged = merge(segments, spans)
        moves = hmap.moves(max_length_m=longest_run_m(without_weak_cuts(segments)))
        try:
            _, score, _ = viterbi(hmap, moves, merged, starts, metric, open_end=open_end)
        except SnapError:
            continue
        extra = sum(join_costs(metric, abs(s.length_m), s.joined_turns_rad) for s in merged)
        best = min(best, score + extra)
    return best


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("metric", ["gaussian", "relative"])
@pytest.mark.parametrize("name", ["T", "cross", "grid"])
@pytest.mark.parametrize("open_end", [False, True])
def test_the_optimum_over_every_choice_of_joins(
    compiled: bool, metric: str, name: str, open_end: bool
) -> None:
    hmap = toy_map(name)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        walk = random_walk(hmap, 2 + seed, rng=rng, allow_u_turns=True)
        segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.2, 0.5), rng, 4)
        starts = list(start_at_node(hmap, hmap.ids[walk[0]]))
        moves = hmap.moves(max_length_m=longest_run_m(without_weak_cuts(segs)))
        want = brute_force(hmap, segs, starts, METRICS[metric], open_end=open_end)
        _path, score, _k, spans = optimum_with_joins(
            hmap, moves, segs, starts, METRICS[metric], open_end=open_end, compiled=compiled
        )
        assert score == pytest.approx(want, rel=1e-9, abs=1e-9)
        assert spans[0][0] == 0
        assert spans[-1][1] == len(segs) - 1
        assert all(b + 1 == a for (_, b), (a, _) in itertools.pairwise(spans))
        # snap() scores the path it returns the same way
        result = snap(hmap, segs, starts, metric=metric, open_end=open_end)
        assert result.score == pytest.approx(want, rel=1e-9, abs=1e-9)
        assert len(result.segments) == len(spans)


def test_a_long_chain_of_weak_cuts_is_one_run() -> None:
    """Four swerves in a 60 m hallway: the global search may join all of it, as greedy."""
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 60, 0), ("C", 60, 20), ("D", 60, -20)],
        [("A", "B"), ("B", "C"), ("B", "D")],
    )
    swerves = [0.0, 0.5, -0.5, 0.5, -0.5]
    segs = [
        Segment(k, 12.0, r, k, k + 1, float(k), float(k + 1), weak=k > 0)
        for k, r in enumerate(swerves)
    ] + [Segment(5, 20.0, np.pi / 2, 5, 6, 5.0, 6.0)]
    starts = start_at_node(hmap, "A", 0.0)
    best = snap(hmap, segs, starts)
    assert [hmap.ids[i] for i in best.intersections] == ["A", "B", "C"]
    assert len(best.segments) == 2
    for method in ("greedy", "beam"):
        other = snap(hmap, segs, starts, method=method, metric="gaussian")
        assert best.score <= other.score + 1e-9


def test_a_turn_read_too_small_is_found() -> None:
    """On a grid, a 90-degree turn read as 40 degrees: missed by the turn threshold."""
    hmap = grid(4)
    walk = [hmap.index_of(i) for i in ["0_0", "0_1", "0_2", "1_2", "2_2", "2_3"]]
    errors = np.zeros(len(walk) - 1)
    errors[2] = np.radians(-50)  # the left turn at 0_2 reads 40 degrees
    sim = simulate_walk(hmap, walk, rng=np.random.default_rng(0), turn_errors_rad=errors)
    starts = start_at_node(hmap, "0_0", 0.0)
    threshold = turn_threshold_rad(hmap)
    plain = segment_turns(sim.odometry, min_turn_rad=threshold, min_length_m=3.0)
    assert len(plain) == 2  # the turn is lost
    assert list(snap(hmap, plain, starts).intersections) != walk
    run = snap_odometry(hmap, sim.odometry, starts)
    assert list(run.result.intersections) == walk
    assert [s.weak for s in run.segments] == [False, True, False]


def test_a_swerve_in_a_hallway_is_joined() -> None:
    """40 degrees of heading error in a 30 m hallway is cut weak, and joined again.

    The turn at B then reads 50 degrees, but from the heading before the error it is 90.
    """
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 30, 0), ("C", 30, 20), ("D", 30, -20)],
        [("A", "B"), ("B", "C"), ("B", "D")],
    )
    odo = legs_odometry((0.0, 15.0), (np.radians(40), 15.0), (np.radians(50), 20.0))
    starts = start_at_node(hmap, "A", 0.0)
    run = snap_odometry(hmap, odo, starts)
    assert [hmap.ids[i] for i in run.result.intersections] == ["A", "B", "C"]
    assert len(run.segments) == 2
    assert run.segments[0].joined_turns_rad
    assert run.segments[0].joined_turns_rad[0] == pytest.approx(np.radians(40), abs=0.05)


def test_greedy_and_beam_snap_without_the_weak_cuts() -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(3)
    walk = random_walk(hmap, 6, rng=rng)
    segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.1, 0.2), rng, 3)
    assert has_weak_cuts(segs)
    starts = start_at_node(hmap, hmap.ids[walk[0]], float(walk_headings(hmap, walk)[0]))
    for method in ("greedy", "beam"):
        got = snap(hmap, segs, starts, method=method)
        want = snap(hmap, without_weak_cuts(segs), starts, method=method)
        assert got.intersections == want.intersections
        assert got.score == pytest.approx(want.score)
        assert len(got.segments) == len(without_weak_cuts(segs))


def test_without_weak_cuts_is_the_segmentation_at_the_threshold() -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(5)
    for _ in range(10):
        walk = random_walk(hmap, 8, rng=rng)
        n = len(walk) - 1
        sim = simulate_walk(
            hmap, walk, rng=rng, turn_errors_rad=rng.uniform(-0.8, 0.8, n), speed_variation=0.2
        )
        threshold = turn_threshold_rad(hmap)
        plain = segment_turns(sim.odometry, min_turn_rad=threshold, min_length_m=3.0)
        both = segment_turns(
            sim.odometry,
            min_turn_rad=threshold,
            min_length_m=3.0,
            weak_turn_rad=WEAK_TURN_FRACTION * threshold,
        )
        joined = without_weak_cuts(both)
        assert [(s.i_start, s.i_end, s.turn_rad) for s in joined] == [
            (s.i_start, s.i_end, s.turn_rad) for s in plain
        ]
        assert np.allclose([s.length_m for s in joined], [s.length_m for s in plain])
        strong = np.array([s.t_start for s in plain[1:]])
        for s in both[1:]:
            if s.weak:  # a cut the threshold's segmentation has nowhere near
                assert abs(s.turn_rad) < WEAK_TURN_MAX_RAD
                assert strong.size == 0 or np.abs(strong - s.t_start).min() > 1.0


def test_a_turn_the_window_reads_below_the_threshold_is_not_lost() -> None:
    # at 0.2 m/s: a 0.77 rad turn, and 2 m (10 s) on another 0.06 rad; no window sees
    # 0.785 rad, but the turn's settled rotation (over 3 m either side) is 0.79 rad
    dt, v = 0.05, 0.2
    legs = [(10.0, 0.0), (0.0, 0.77), (2.0, 0.0), (0.0, 0.06), (10.0, 0.0)]
    dm, dr = [], []
    for metres, rad in legs:
        n = round(metres / (v * dt)) if metres else 10
        dm.append(np.full(n, metres / n))
        dr.append(np.full(n, rad / n))
    odo = Odometry(np.arange(sum(map(len, dm))) * dt, np.concatenate(dm), np.concatenate(dr))
    assert len(segment_turns(odo, min_turn_rad=0.785)) == 1
    segs = segment_turns(odo, min_turn_rad=0.785, weak_turn_rad=0.628)
    assert [(round(s.length_m, 1), s.weak) for s in segs] == [(10.0, False), (12.0, True)]
    assert segs[1].turn_rad == pytest.approx(0.79, abs=0.01)


def test_a_turn_the_threshold_drops_as_just_too_small_is_kept() -> None:
    # the study's grid8 walk 49 (seed 1, raw level): a 90-degree turn read 45 degrees, which
    # the threshold's segmentation detects and drops as settling just below it, and which
    # settles just above it among the weak turns: it was lost to both
    with resources.as_file(resources.files("hallsnap") / "data" / "grid8.json") as path:
        hmap = read_map(path)
    child = np.random.SeedSequence(1).spawn(1)[0].spawn(50)[49]
    rng = np.random.default_rng(child)
    walk = random_walk(hmap, 20, rng=rng)
    segs = trajectory(hmap, walk, 0.25, 0.8, rng, level=Level.RAW)
    turns = np.abs(wrap_angle(np.diff(walk_headings(hmap, walk)))) > 1e-6
    assert len(segs) == 1 + int(np.sum(turns))  # one per turn
    assert any(s.weak and abs(s.turn_rad) >= turn_threshold_rad(hmap) for s in segs)


def test_a_weak_cut_is_never_on_a_cut() -> None:
    odo = legs_odometry((0.0, 10.0), (0.82, 10.0))
    segs = segment_turns(odo, min_turn_rad=0.785, min_length_m=0.0, weak_turn_rad=0.6)
    assert [s.weak for s in segs] == [False, False]
    assert all(s.i_end > s.i_start for s in segs)


def test_no_weak_cuts_at_or_above_the_threshold() -> None:
    rng = np.random.default_rng(0)
    hmap = toy_map("grid")
    sim = simulate_walk(hmap, random_walk(hmap, 6, rng=rng), rng=rng)
    plain = segment_turns(sim.odometry, min_turn_rad=0.7)
    assert segment_turns(sim.odometry, min_turn_rad=0.7, weak_turn_rad=0.7) == plain
    assert segment_turns(sim.odometry, min_turn_rad=0.7, weak_turn_rad=2.0) == plain


def test_a_bad_weak_threshold_is_an_error() -> None:
    rng = np.random.default_rng(0)
    hmap = toy_map("L")
    sim = simulate_walk(hmap, [0, 1, 2], rng=rng)
    with pytest.raises(OdometryError, match="weak_turn_rad"):
        segment_turns(sim.odometry, min_turn_rad=0.7, weak_turn_rad=-0.1)


def test_join_costs_of_no_turns_is_zero() -> None:
    assert join_costs(gaussian_cost, 5.0, []) == 0.0
    assert join_costs(gaussian_cost, 5.0, [0.0]) == 0.0


def test_unknown_start_with_weak_cuts() -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(8)
    walk = random_walk(hmap, 5, rng=rng)
    segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.05, 0.1), rng, 2)
    result = snap(hmap, segs, None)
    assert result.score == pytest.approx(
        brute_force(hmap, segs, [None], gaussian_cost, open_end=False)
    )


assert set(TOY_MAPS)  # the toy maps are shared with test_viterbi


def test_a_joined_run_may_be_longer_than_three_of_its_pieces() -> None:
    """Three 13 m pieces of a 44 m corridor: the joined run is a candidate (not capped)."""
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("E", 20, 0), ("F", 20, 10), ("B", 44, 0), ("C", 44, 10), ("D", 44, -10)],
        [("A", "E"), ("E", "B"), ("E", "F"), ("B", "C"), ("B", "D")],
    )
    odo = legs_odometry((0.0, 13.0), (0.7, 13.0), (-0.7, 13.0), (np.pi / 2, 10.0))
    run = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0))
    assert [hmap.ids[i] for i in run.result.intersections] == ["A", "E", "B", "C"]
    assert [len(s.joined_turns_rad) for s in run.segments] == [2, 0]
    assert run.segments[0].length_m == pytest.approx(39.0)


def test_alternatives_keep_the_weak_turns_the_optimum_took() -> None:
    hmap = grid(4)
    walk = [hmap.index_of(i) for i in ["0_0", "0_1", "0_2", "1_2", "2_2", "2_3"]]
    errors = np.zeros(len(walk) - 1)
    errors[2] = np.radians(-50)
    sim = simulate_walk(hmap, walk, rng=np.random.default_rng(0), turn_errors_rad=errors)
    starts = start_at_node(hmap, "0_0", 0.0)
    run = snap_odometry(hmap, sim.odometry, starts)
    found = route_alternatives(run, starts, 3)
    nodes = [found[0].start.node, *(k for s in found[0].segments for k in s.nodes[1:])]
    assert nodes == walk
    assert all(len(r.segments) == 3 for r in found)  # none drops the weak turn
    assert found[1].confidence > 0.01  # a close runner-up, not a walk missing a hallway
    assert found[0].score == pytest.approx(run.result.score)


def test_greedy_scores_joined_segments_as_every_search_does() -> None:
    hmap = toy_map("grid")
    for seed in range(10):
        rng = np.random.default_rng(seed)
        walk = random_walk(hmap, 5, rng=rng)
        segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.2, 0.4), rng, 3)
        starts = start_at_node(hmap, hmap.ids[walk[0]], float(walk_headings(hmap, walk)[0]))
        for metric in ("gaussian", "relative"):
            got = snap(hmap, segs, starts, method="greedy", metric=metric)
            plain = without_weak_cuts(segs)
            moves = hmap.moves(max_length_m=longest_run_m(plain))
            again = assemble(
                hmap,
                moves,
                plain,
                got.start,
                [s.move for s in got.segments],
                METRICS[metric],
                open_end=False,
            )
            assert got.score == pytest.approx(sum(s.cost for s in again))


def test_a_bad_method_name_is_a_snap_error() -> None:
    hmap = toy_map("L")
    odo = legs_odometry((0.0, 20.0), (np.pi / 2, 15.0))
    with pytest.raises(SnapError, match="method: expected one of"):
        snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0), method="Global")


@pytest.mark.parametrize("compiled", BACKENDS)
def test_the_optimum_over_long_chains_of_weak_cuts(compiled: bool) -> None:
    hmap = grid(4)
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        walk = random_walk(hmap, 3, rng=rng)
        base = noisy_segments(hmap, walk, rng, 0.2, 0.4)
        pieces: list[Segment] = []
        for s in base:  # each hallway run in 1-3 pieces with swerves between
            n = int(rng.integers(1, 4))
            for i in range(n):
                turn = s.turn_rad if i == 0 else float(rng.uniform(-0.6, 0.6))
                weak = i > 0 or (bool(pieces) and rng.random() < 0.3)
                k = len(pieces)
                pieces.append(Segment(k, s.length_m / n, turn, k, k + 1, k, k + 1, weak))
        starts = list(start_at_node(hmap, hmap.ids[walk[0]]))
        moves = hmap.moves(max_length_m=longest_run_m(without_weak_cuts(pieces)))
        for open_end in (False, True):
            want = brute_force(hmap, pieces, starts, gaussian_cost, open_end=open_end)
            _, score, _, _ = optimum_with_joins(
                hmap, moves, pieces, starts, gaussian_cost, open_end=open_end, compiled=compiled
            )
            assert score == pytest.approx(want, rel=1e-9, abs=1e-9)


def test_each_segment_reports_what_its_joins_cost() -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(21)
    walk = random_walk(hmap, 6, rng=rng)
    segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.05, 0.1), rng, 4)
    starts = start_at_node(hmap, hmap.ids[walk[0]], float(walk_headings(hmap, walk)[0]))
    for method in ("global", "beam", "greedy"):
        result = snap(hmap, segs, starts, method=method, metric="gaussian")
        for s in result.segments:
            want = join_costs(gaussian_cost, abs(s.segment.length_m), s.segment.joined_turns_rad)
            assert s.join_cost == pytest.approx(want)
            assert s.cost >= s.join_cost
        assert any(s.join_cost > 0 for s in result.segments)


def test_the_same_optimum_without_keeping_the_costs(monkeypatch: pytest.MonkeyPatch) -> None:
    hmap = grid(4)
    cases = []
    for seed in range(6):
        rng = np.random.default_rng(300 + seed)
        walk = random_walk(hmap, 5, rng=rng)
        segs = with_weak_cuts(noisy_segments(hmap, walk, rng, 0.2, 0.4), rng, 4)
        starts = list(start_at_node(hmap, hmap.ids[walk[0]]))
        moves = hmap.moves(max_length_m=longest_run_m(without_weak_cuts(segs)))
        cases.append((segs, starts, moves))
    kept = [optimum_with_joins(hmap, m, s, st, gaussian_cost, open_end=True) for s, st, m in cases]
    monkeypatch.setattr(joins, "KEEP_CELLS", 0)
    again = [
        optimum_with_joins(hmap, m, s, st, gaussian_cost, open_end=True) for s, st, m in cases
    ]
    assert again == kept
