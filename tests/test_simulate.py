from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import OdometryNoise, SnapError, random_walk, walk_odometry


def test_noise_free_log_dead_reckons_onto_the_walk(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = random_walk(hmap, 12, rng=rng, start="11")
    odo = walk_odometry(
        hmap, walk, rng=rng, rate_hz=10.0, stop_probability=0.5, speed_variation=0.3
    )
    d = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
    x, y, _ = odo.dead_reckon(*hmap.xy_m[walk[0]], float(np.arctan2(d[1], d[0])))
    visited = np.column_stack([x, y])
    for node in walk:  # every intersection of the walk is passed through exactly
        assert np.min(np.hypot(*(visited - hmap.xy_m[node]).T)) < 1e-6
    assert np.allclose(visited[-1], hmap.xy_m[walk[-1]])


def test_random_walks_follow_hallways_and_avoid_u_turns(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = random_walk(hmap, 50, rng=rng)
    edges = {frozenset(e) for e in hmap.hallways.tolist()}
    assert all(frozenset(p) in edges for p in itertools.pairwise(walk))
    assert all(a != c for a, c in zip(walk[:-2], walk[2:], strict=True))


def test_the_same_seed_gives_the_same_log() -> None:
    hmap = toy_map("grid")
    noise = OdometryNoise(motion_noise=0.05, rotation_noise_rad=0.01, wobble_rad=0.1)
    logs = [
        walk_odometry(
            hmap,
            random_walk(hmap, 8, rng=np.random.default_rng(7)),
            rng=np.random.default_rng(7),
            noise=noise,
        )
        for _ in range(2)
    ]
    np.testing.assert_array_equal(logs[0].dr, logs[1].dr)


def test_turn_scales_differ_left_and_right(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    noise = OdometryNoise(turn_scale_left=0.9, turn_scale_right=1.1)
    left = walk_odometry(hmap, ["00", "01", "11"], rng=rng, noise=noise)
    right = walk_odometry(hmap, ["10", "11", "01"], rng=rng, noise=noise)
    assert left.dr.sum() == pytest.approx(0.9 * np.pi / 2)
    assert right.dr.sum() == pytest.approx(-1.1 * np.pi / 2)


def test_a_walk_must_follow_hallways() -> None:
    with pytest.raises(SnapError, match="no hallway joins '00' and '11'"):
        walk_odometry(toy_map("grid"), ["00", "11"], rng=np.random.default_rng(0))
