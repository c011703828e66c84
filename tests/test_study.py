from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import HallwayMap, Segment, SnapError
from hallsnap.io import read_map
from hallsnap.study import (
    Level,
    consistent_walks,
    method_names,
    run_cell,
    run_study,
    summarise,
    value_range,
)


def seg(k: int, length: float, turn: float) -> Segment:
    return Segment(k, length, turn, k, k + 1, float(k), float(k + 1))


def test_the_ceiling_is_one_where_every_walk_is_unique() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 10, 25)], [("A", "B"), ("B", "C")]
    )
    count = consistent_walks(hmap, [seg(0, 10, 0), seg(1, 25, 1.57)], 0, 0.0, 0.2, 0.5)
    assert count == 1


def test_the_count_matches_a_hand_count_on_a_symmetric_cross() -> None:
    hmap = toy_map("cross")  # O with arms E 12, N 18, W 8, S 14
    # from W heading east, 8 m: only W -> O fits (straight on to E is 20 m, 60 % off).
    # Then 15 m and a left turn: within 90 degrees of left lie N (18 m, 17 % off) and E
    # (12 m, 25 % off, straight on); back to W (8 m) is 88 % off and S is a right turn
    segs = [seg(0, 8, 0), seg(1, 15, 1.57)]
    assert consistent_walks(hmap, segs, hmap.index_of("W"), 0.0, 0.5, 1.58) == 2
    # with the lengths within 20 % only N is left
    assert consistent_walks(hmap, segs, hmap.index_of("W"), 0.0, 0.2, 1.58) == 1


@pytest.mark.parametrize("level", [Level.SEGMENTS, Level.RAW])
def test_noise_free_trajectories_succeed_for_every_method(level: Level) -> None:
    hmap = toy_map("grid")
    trials = list(
        run_cell(
            hmap,
            0.0,
            0.0,
            10,
            ["greedy", "beam", "global"],
            np.random.SeedSequence(3),
            level=level,
            walk_length=8,
        )
    )
    assert all(t.success for t in trials)
    assert all(t.consistent >= 1 for t in trials)


def test_a_fixed_seed_reproduces_the_table_whatever_the_workers() -> None:
    hmap = toy_map("grid")
    args = (hmap, [0.0, 0.3], [0.0, 0.8], 6, ["greedy", "global"])
    one = run_study(*args, level=Level.SEGMENTS, seed=11, walk_length=8, workers=1)
    two = run_study(*args, level=Level.SEGMENTS, seed=11, walk_length=8, workers=2)
    key = [(t.alpha, t.beta, t.iteration, t.method, t.success, t.consistent) for t in one]
    assert key == [(t.alpha, t.beta, t.iteration, t.method, t.success, t.consistent) for t in two]
    rates = {(c.alpha, c.beta, c.method): c.success_rate for c in summarise(one)}
    assert rates[0.0, 0.0, "global"] == 1.0


def test_value_ranges_and_methods_are_checked() -> None:
    assert value_range("0.2", "alpha").tolist() == [0.2]
    assert value_range("0:1:0.5", "beta").tolist() == [0.0, 0.5, 1.0]
    with pytest.raises(SnapError, match="alpha: expected START:STOP:STEP"):
        value_range("1:0:0.1", "alpha")
    with pytest.raises(SnapError, match="methods: expected some of beam, global, greedy"):
        method_names("greedy,best")


def test_a_method_without_weak_cuts_snaps_the_cuts_at_the_threshold() -> None:
    assert method_names("global:relative:strong,global") == ["global:relative:strong", "global"]
    with pytest.raises(SnapError, match="expected nothing or 'strong'"):
        method_names("global:gaussian:weak")
    with resources.as_file(resources.files("hallsnap") / "data" / "grid8.json") as path:
        hmap = read_map(path)
    seed = np.random.SeedSequence(4)
    labels = ["global:gaussian", "global:gaussian:strong"]
    trials = list(run_cell(hmap, 0.25, 0.8, 40, labels, seed, level=Level.RAW, walk_length=12))
    rate = {m: np.mean([t.success for t in trials if t.method == m]) for m in labels}
    assert rate["global:gaussian"] > rate["global:gaussian:strong"]  # weak cuts find turns
