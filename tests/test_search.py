"""Invariants every search method shares (beam and global beyond the paper's greedy)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import TOY_WALKS, toy_map
from hallsnap import HallwayMap, Segment, snap, snap_odometry, start_at_node, walk_odometry
from hallsnap.pipeline import route_ids
from hallsnap.search.beam import beam
from hallsnap.search.metrics import relative_similarity
from hallsnap.simulate import random_walk, walk_headings

METHODS = ["greedy", "beam", "global"]


def segments_of_walk(
    hmap: HallwayMap, walk: list[int], rng: np.random.Generator, motion: float, rotation: float
) -> list[Segment]:
    """The paper's simulation: one segment per hallway, dM * (1 + eta), dR + epsilon."""
    lengths = np.hypot(*np.diff(hmap.xy_m[walk], axis=0).T)
    headings = walk_headings(hmap, walk)
    turns = np.r_[0.0, np.angle(np.exp(1j * np.diff(headings)))]
    eta = rng.uniform(-motion, motion, lengths.size)
    eps = rng.uniform(-rotation, rotation, lengths.size)
    return [
        Segment(k, float(m), float(r), k, k + 1, float(k), float(k + 1))
        for k, (m, r) in enumerate(zip(lengths * (1 + eta), turns + eps, strict=True))
    ]


def is_walk(hmap: HallwayMap, nodes: tuple[int, ...]) -> bool:
    edges = {frozenset(e) for e in hmap.hallways.tolist()}
    return all(frozenset(p) in edges for p in itertools.pairwise(nodes))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", sorted(TOY_WALKS))
def test_noise_free_odometry_recovers_the_walk(
    method: str, name: str, rng: np.random.Generator
) -> None:
    hmap = toy_map(name)
    walk, heading = TOY_WALKS[name]
    odo = walk_odometry(hmap, walk, rng=rng, start_heading_rad=np.radians(heading))
    run = snap_odometry(
        hmap, odo, start_at_node(hmap, walk[0], np.radians(heading)), method=method
    )
    assert route_ids(run) == walk
    assert run.result.method == method


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.9),
    st.sampled_from(["relative", "gaussian"]),
)
def test_scores_are_ordered_global_beam_greedy(
    seed: int, motion: float, rotation: float, metric: str
) -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(seed)
    walk = random_walk(hmap, 8, rng=rng, start="00", allow_u_turns=True)
    segs = segments_of_walk(hmap, walk, rng, motion, rotation)
    first = float(walk_headings(hmap, walk)[0])
    starts = start_at_node(hmap, "00", first)
    results = {m: snap(hmap, segs, starts, method=m, metric=metric) for m in METHODS}
    assert results["global"].score <= results["beam"].score + 1e-9
    assert results["beam"].score <= results["greedy"].score + 1e-9
    for r in results.values():
        assert is_walk(hmap, r.intersections)
        assert r.score == pytest.approx(sum(s.cost for s in r.segments))


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.floats(0.0, 0.3),
    st.floats(0.0, 0.9),
    st.booleans(),
    st.sampled_from([2.0, 3.5]),
)
def test_scores_are_ordered_on_a_map_with_turnaround_points(
    seed: int, motion: float, rotation: float, open_end: bool, spacing_m: float
) -> None:
    # the end costs (stopping at a turnaround point) keep the global search exact
    hmap = toy_map("grid")
    fine = hmap.with_turnaround_points(spacing_m=spacing_m)
    rng = np.random.default_rng(seed)
    walk = random_walk(hmap, 6, rng=rng, start="00", allow_u_turns=True)
    segs = segments_of_walk(hmap, walk, rng, motion, rotation)
    starts = start_at_node(fine, "00", float(walk_headings(hmap, walk)[0]))
    results = {
        m: snap(fine, segs, starts, method=m, metric="gaussian", open_end=open_end)
        for m in METHODS
    }
    wide = snap(fine, segs, starts, method="beam", beam_width=200, open_end=open_end)
    assert results["global"].score <= wide.score + 1e-9
    assert results["global"].score <= results["beam"].score + 1e-9
    assert results["beam"].score <= results["greedy"].score + 1e-9
    for r in results.values():
        assert is_walk(fine, r.intersections)
        assert r.score == pytest.approx(sum(s.cost for s in r.segments))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.4), st.floats(0.0, 1.0))
def test_beam_of_width_one_is_greedy(seed: int, motion: float, rotation: float) -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(seed)
    walk = random_walk(hmap, 10, rng=rng, start="11", allow_u_turns=True)
    segs = segments_of_walk(hmap, walk, rng, motion, rotation)
    starts = start_at_node(hmap, "11", float(walk_headings(hmap, walk)[0]))
    greedy = snap(hmap, segs, starts, method="greedy")
    one = snap(hmap, segs, starts, method="beam", beam_width=1, metric="relative")
    assert one.intersections == greedy.intersections
    assert one.score == pytest.approx(greedy.score)


def test_global_recovers_where_greedy_goes_wrong() -> None:
    # T map: 20 m to B, then the segment reads 16 m at a rotation halfway between left and
    # straight; greedy takes the cheaper-looking first step and pays for it later
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 20, 0), ("C", 40, 0), ("D", 20, 20), ("E", 40, 20)],
        [("A", "B"), ("B", "C"), ("B", "D"), ("D", "E"), ("C", "E")],
    )
    segs = [
        Segment(0, 20, 0, 0, 1, 0, 1),
        Segment(1, 20, 0.72, 1, 2, 1, 2),
        Segment(2, 20, -1.57, 2, 3, 2, 3),
    ]
    starts = start_at_node(hmap, "A", 0.0)
    greedy = snap(hmap, segs, starts, method="greedy")
    best = snap(hmap, segs, starts, method="global", metric="relative")
    assert best.score <= greedy.score
    assert [hmap.ids[i] for i in best.intersections] == ["A", "B", "D", "E"]


@pytest.mark.parametrize("seed", range(5))
def test_an_unknown_start_is_found_when_the_shape_is_unique(seed: int) -> None:
    from importlib import resources

    from hallsnap.io import read_map

    with resources.as_file(resources.files("hallsnap") / "data" / "office.json") as p:
        office = read_map(p)
    rng = np.random.default_rng(seed)
    walk = random_walk(office, 20, rng=rng)
    segs = segments_of_walk(office, walk, rng, 0.1, 0.3)
    found = snap(office, segs, None, method="global")
    assert list(found.intersections) == walk
    assert found.start.node == walk[0]


def test_beam_paths_are_distinct_when_starts_share_an_intersection() -> None:
    # no start heading: one start per hallway at A, and every one of them may take every
    # run leaving A; the beam still holds each intersection sequence once
    hmap = toy_map("grid")
    segs = [Segment(0, 10, 0, 0, 1, 0, 1), Segment(1, 10, 1.5, 1, 2, 1, 2)]
    starts = start_at_node(hmap, "11")
    assert len(starts) > 1
    moves = hmap.moves()
    found = beam(hmap, moves, segs, starts, relative_similarity, width=40, open_end=False)
    paths = [tuple(p) for p, _, _ in found]
    assert len(paths) == len(set(paths))
