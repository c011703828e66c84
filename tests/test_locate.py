from __future__ import annotations

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    OdometryError,
    Segment,
    SnappedPath,
    place_samples,
    segment_turns,
    snap,
    start_at_node,
)
from hallsnap.locate import hallway_profile, locate_readings


@pytest.fixture
def l_path() -> SnappedPath:
    """20 m east along A-B at 1 m/s, a turn on the spot at B, 15 m north along B-C."""
    hmap = toy_map("L")
    t = np.arange(0.0, 37.0)
    dm = np.r_[0.0, np.full(20, 1.0), 0.0, np.full(15, 1.0)]
    dr = np.zeros(t.size)
    dr[21] = np.pi / 2
    odo = Odometry(t, dm, dr)
    segments = segment_turns(odo, window_s=0.5, min_length_m=0.1)
    return place_samples(hmap, odo, snap(hmap, segments, start_at_node(hmap, "A", 0.0)))


def test_readings_between_samples_interpolate_exactly_on_a_hallway(l_path: SnappedPath) -> None:
    found = locate_readings(toy_map("L"), l_path, [2.25, 10.5])
    np.testing.assert_allclose(found.x, [2.25, 10.5])
    np.testing.assert_allclose(found.y, [0.0, 0.0])
    np.testing.assert_allclose(found.offset_m, [2.25, 10.5])


def test_readings_at_a_turn_follow_the_hallways_not_the_chord() -> None:
    hmap = toy_map("L")
    # one sample 1 m before B, the next 1 m past it: the reading halfway is at B
    t = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([0.0, 19.0, 20.0, 20.0])
    y = np.array([0.0, 0.0, 1.0, 15.0])
    path = SnappedPath(
        t, x, y, np.zeros(4), np.array([[0.0, 0], [20, 0], [20, 15]]), np.array([0.0, 1.5, 3.0])
    )
    found = locate_readings(hmap, path, [1.5, 1.75])
    np.testing.assert_allclose(found.x, [20.0, 20.0])
    np.testing.assert_allclose(found.y, [0.0, 0.5])
    assert [found.hallway_from[1], found.hallway_to[1]] == ["B", "C"]


def test_the_hallway_and_offset_of_each_reading(l_path: SnappedPath) -> None:
    hmap = toy_map("L")
    found = locate_readings(hmap, l_path, [5.0, 30.0])
    halls = [tuple(hmap.ids[i] for i in hmap.hallways[h]) for h in found.hallway_index]
    assert halls == [("A", "B"), ("B", "C")]
    assert list(zip(found.hallway_from, found.hallway_to, strict=True)) == halls
    np.testing.assert_allclose(found.offset_m, [5.0, 9.0])


def test_readings_outside_the_path_get_no_position(l_path: SnappedPath) -> None:
    found = locate_readings(toy_map("L"), l_path, [-1.0, 0.0, 36.0, 40.0])
    assert found.status.tolist() == ["before_path", "ok", "ok", "after_path"]
    assert np.isnan(found.x[[0, 3]]).all()
    assert found.hallway_index[[0, 3]].tolist() == [-1, -1]
    assert found.hallway_from[[0, 3]].tolist() == found.hallway_to[[0, 3]].tolist() == ["", ""]


def test_readings_where_the_path_has_no_position_are_off_map() -> None:
    hmap = toy_map("corridor")
    t = np.arange(5.0)
    x = np.array([0.0, 1.0, np.nan, 3.0, 4.0])
    path = SnappedPath(
        t, x, np.zeros(5), np.zeros(5), np.array([[0.0, 0], [4, 0]]), np.array([0.0, 4.0])
    )
    found = locate_readings(hmap, path, [0.5, 1.5, 2.0, 3.5])
    assert found.status.tolist() == ["ok", "off_map", "off_map", "ok"]


def test_bad_times_are_refused(l_path: SnappedPath) -> None:
    with pytest.raises(OdometryError, match="expected a 1-D array of finite numbers"):
        locate_readings(toy_map("L"), l_path, [1.0, float("nan")])


def test_the_hallway_profile_averages_every_metre(l_path: SnappedPath) -> None:
    hmap = toy_map("L")
    times = np.array([2.2, 2.6, 2.9, 30.0])
    found = locate_readings(hmap, l_path, times)
    pieces, means = hallway_profile(hmap, found, np.array([1.0, 2.0, 3.0, 10.0]))
    np.testing.assert_allclose(means, [2.0, 10.0])
    np.testing.assert_allclose(pieces[0], [[2.0, 0.0], [3.0, 0.0]])
    np.testing.assert_allclose(pieces[1], [[20.0, 9.0], [20.0, 10.0]])


def test_readings_on_a_side_trip_are_on_the_side_hallway_like_the_path() -> None:
    # 5 m along A-C, 3 m down the side hallway B-D and back, on to C, in one segment
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 5, 0), ("C", 10, 0), ("D", 5, -10)],
        [("A", "B"), ("B", "C"), ("B", "D")],
    )
    q = np.pi / 2
    dm = np.array([0, 5, 0, 3, 0, 3, 0, 5.0])
    dr = np.array([0, 0, -q, 0, 2 * q, 0, -q, 0])
    odo = Odometry(np.arange(8.0), dm, dr)
    result = snap(hmap, [Segment(0, 16.0, 0.0, 0, 8, 0.0, 7.0)], start_at_node(hmap, "A", 0.0))
    path = place_samples(hmap, odo, result)
    at_samples = locate_readings(hmap, path, odo.t)
    np.testing.assert_allclose(at_samples.x, path.x)
    np.testing.assert_allclose(at_samples.y, path.y)
    between = locate_readings(hmap, path, [2.5, 3.5])
    assert between.y.tolist() == pytest.approx([-1.5, -3.0])
    assert [between.hallway_from[1], between.hallway_to[1]] == ["B", "D"]
    assert between.offset_m[1] == pytest.approx(3.0)
