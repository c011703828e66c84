from __future__ import annotations

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    Segment,
    place_samples,
    snap,
    snap_odometry,
    start_at_node,
    walk_odometry,
)
from hallsnap.segment import segment_turns


def test_every_sample_gets_a_pose_on_the_walk(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "02", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=rng, stop_probability=1.0)
    run = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0))
    path = run.path
    assert len(path) == len(odo)
    np.testing.assert_array_equal(path.t, odo.t)
    # the noise-free log dead-reckons onto the walk, so the snapped poses equal it
    x, y, _ = odo.dead_reckon(0.0, 0.0, 0.0)
    np.testing.assert_allclose(path.x, x, atol=1e-6)
    np.testing.assert_allclose(path.y, y, atol=1e-6)


def test_samples_interpolate_in_proportion_to_distance() -> None:
    hmap = toy_map("L")
    # 10 m logged along a 20 m hallway, then 15 m up: positions are stretched by 2
    t = np.arange(8.0)
    dm = np.array([0, 5, 5, 0, 0, 5, 5, 5])
    dr = np.array([0, 0, 0, 0, np.pi / 2, 0, 0, 0])
    odo = Odometry(t, dm, dr)
    segments = segment_turns(odo, window_s=0.5, min_length_m=0.1)
    result = snap(hmap, segments, start_at_node(hmap, "A", 0.0))
    path = place_samples(hmap, odo, result)
    assert path.x.tolist() == pytest.approx([0, 10, 20, 20, 20, 20, 20, 20])
    assert path.y.tolist() == pytest.approx([0, 0, 0, 0, 0, 5, 10, 15])
    # the turning sample sits at the intersection with the new hallway's heading
    assert path.theta.tolist() == pytest.approx([0, 0, 0, 0, np.pi / 2, *[np.pi / 2] * 3])
    assert path.vertices_xy_m.tolist() == [[0, 0], [20, 0], [20, 15]]
    assert path.vertices_t.tolist() == pytest.approx([0, 2, 7])


def test_open_end_places_the_last_samples_by_the_scale_of_the_others() -> None:
    hmap = toy_map("L")
    t = np.arange(7.0)
    dm = np.array([0, 5, 5, 0, 0, 5, 0])  # 10 m logged for 20 m: scale 2; then 5 m -> 10 m
    dr = np.array([0, 0, 0, 0, np.pi / 2, 0, 0])
    odo = Odometry(t, dm, dr)
    segments = segment_turns(odo, window_s=0.5, min_length_m=0.1)
    result = snap(hmap, segments, start_at_node(hmap, "A", 0.0), open_end=True)
    path = place_samples(hmap, odo, result, open_end=True)
    assert path.y[-1] == pytest.approx(10.0)
    closed = place_samples(hmap, odo, result)
    assert closed.y[-1] == pytest.approx(15.0)


def test_manoeuvring_within_a_segment_does_not_stretch_the_rest() -> None:
    # 5 m of zigzag (heading +-40 degrees, 6.5 m of travel), then 5 m straight, along a
    # 10 m hallway: the end of the zigzag is 5 m along, not 6.5 / 11.5 of the way
    hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
    zig = np.radians(40.0)
    leg = 2.5 / 4 / np.cos(zig)  # four zigzags of two legs each make 5 m forward
    dm = [0.0] + [0.0, leg, 0.0, leg, 0.0] * 4 + [1.0] * 5
    dr = [0.0] + [zig, 0.0, -2 * zig, 0.0, zig] * 4 + [0.0] * 5
    odo = Odometry(np.arange(len(dm), dtype=float), np.array(dm), np.array(dr))
    segment = Segment(0, float(np.sum(dm)), 0.0, 0, len(odo), 0.0, float(odo.t[-1]))
    result = snap(hmap, [segment], start_at_node(hmap, "A", 0.0))
    path = place_samples(hmap, odo, result)
    end_of_zigzag = 1 + 5 * 4 - 1
    assert path.x[end_of_zigzag] == pytest.approx(5.0)
    assert path.x[-1] == pytest.approx(10.0)
    assert np.all(np.diff(path.x[end_of_zigzag:]) == pytest.approx(1.0))
