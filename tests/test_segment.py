from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import Odometry, OdometryError, OdometryNoise, segment_turns, walk_odometry
from hallsnap.segment import windowed_rotation

WOBBLY = OdometryNoise(
    rotation_noise_rad=0.003, wobble_rad=0.08, wobble_period_s=3.0, motion_noise=0.05
)


@pytest.mark.parametrize("rate_hz", [5.0, 20.0])
def test_grid_walk_segments_at_its_turns_despite_wobble_and_stops(
    rate_hz: float, rng: np.random.Generator
) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "02", "12", "11", "21", "22"]  # 0 > 0 > L > L > R > R
    odo = walk_odometry(
        hmap,
        walk,
        rng=rng,
        noise=WOBBLY,
        rate_hz=rate_hz,
        stop_probability=1.0,
        stop_s=4.0,
        speed_variation=0.3,
    )
    segs = segment_turns(odo)
    assert [round(np.degrees(s.turn_rad) / 90) for s in segs] == [0, 1, 1, -1, -1]
    assert [round(s.length_m) for s in segs] == [20, 10, 10, 10, 10]


def test_segments_cover_the_log_without_overlap(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, ["00", "10", "11", "01", "02"], rng=rng, noise=WOBBLY)
    segs = segment_turns(odo)
    assert segs[0].i_start == 0
    assert segs[-1].i_end == len(odo)
    assert all(a.i_end == b.i_start for a, b in itertools.pairwise(segs))
    assert [s.index for s in segs] == list(range(len(segs)))
    assert sum(s.length_m for s in segs) == pytest.approx(odo.dm.sum())


def test_a_slow_turn_keeps_its_whole_rotation() -> None:
    t = np.arange(0, 40, 0.05)
    turning = (t >= 10) & (t < 16)  # 90 degrees over 6 s, four times the window
    dr = np.where(turning, np.pi / 2 / 120, 0.0)
    dm = np.full(t.size, 0.05)
    segs = segment_turns(Odometry(t, dm, dr))
    assert len(segs) == 2
    assert segs[1].turn_rad == pytest.approx(np.pi / 2, abs=0.02)


def test_a_jog_left_then_right_is_no_turn() -> None:
    t = np.arange(0, 20, 0.05)
    dr = np.zeros(t.size)
    dr[(t >= 8) & (t < 8.5)] = 0.6 / 10
    dr[(t >= 8.6) & (t < 9.1)] = -0.6 / 10
    dm = np.where(dr == 0, 0.05, 0.0)
    segs = segment_turns(Odometry(t, dm, dr))
    assert len(segs) == 1


def test_turning_on_the_spot_before_setting_off_is_the_first_turn() -> None:
    t = np.arange(0, 20, 0.05)
    dr = np.where(t < 1, np.pi / 2 / 20, 0.0)
    dm = np.where(t >= 1, 0.05, 0.0)
    segs = segment_turns(Odometry(t, dm, dr))
    assert len(segs) == 1
    assert segs[0].turn_rad == pytest.approx(np.pi / 2)


def test_a_u_turn_in_two_goes_merges() -> None:
    t = np.arange(0, 30, 0.05)
    dr = np.zeros(t.size)
    dr[(t >= 10) & (t < 11)] = np.pi / 2 / 20
    dr[(t >= 13) & (t < 14)] = np.pi / 2 / 20  # a pause of 2 s between the halves
    dm = np.where((t < 10) | (t >= 14), 0.05, 0.0)
    segs = segment_turns(Odometry(t, dm, dr))
    assert len(segs) == 2
    assert segs[1].turn_rad == pytest.approx(np.pi, abs=1e-6)


def test_a_45_degree_turn_is_found() -> None:
    t = np.arange(0, 20, 0.05)
    dr = np.where((t >= 10) & (t < 10.5), np.pi / 4 / 10, 0.0)
    dm = np.where(dr == 0, 0.05, 0.0)
    segs = segment_turns(Odometry(t, dm, dr))
    assert [round(np.degrees(s.turn_rad)) for s in segs] == [0, 45]


def test_windowed_rotation_counts_samples_inside_the_window() -> None:
    odo = Odometry(np.arange(6.0), np.zeros(6), np.array([0, 1.0, 0, 0, 0, 2.0]))
    np.testing.assert_allclose(windowed_rotation(odo, 2.5), [1, 1, 1, 0, 2, 2])


@pytest.mark.parametrize(
    ("knob", "value"), [("window_s", 0.0), ("min_turn_rad", -1.0), ("min_length_m", float("nan"))]
)
def test_bad_knobs_are_refused(knob: str, value: float) -> None:
    odo = Odometry([0, 1], [0, 1], [0, 0])
    with pytest.raises(OdometryError, match=knob):
        segment_turns(odo, **{knob: value})


def test_a_u_turn_at_the_end_of_a_short_dead_end_is_its_own_turn(
    rng: np.random.Generator,
) -> None:
    from hallsnap import HallwayMap

    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("D", 10, 6), ("C", 20, 0)],
        [("A", "B"), ("B", "D"), ("B", "C")],
    )
    odo = walk_odometry(hmap, ["A", "B", "D", "B", "C"], rng=rng, noise=WOBBLY, speed_mps=1.1)
    segs = segment_turns(odo, min_length_m=1.8)
    assert [round(np.degrees(s.turn_rad) / 90) for s in segs] == [0, 1, 2, 1]


def test_the_running_sums_are_those_of_track_of() -> None:
    from hallsnap.segment import _track
    from hallsnap.turns import Track

    rng = np.random.default_rng(3)
    odo = Odometry(np.arange(500) * 0.05, rng.normal(0.05, 0.1, 500), rng.normal(0, 0.05, 500))
    fast, plain = _track(odo), Track.of(odo)
    for name in ("t", "heading", "travelled", "distance", "weight_sum", "weighted_heading_sum"):
        assert np.array_equal(getattr(fast, name), getattr(plain, name)), name


def test_the_running_sums_are_those_of_track_of_when_the_log_never_backs_up() -> None:
    from hallsnap.segment import _track
    from hallsnap.turns import Track

    rng = np.random.default_rng(4)
    dm = np.abs(rng.normal(0.05, 0.02, 300))
    for forward in (dm, np.where(dm < 0.04, -0.0, dm)):  # -0.0 counts as backing up
        odo = Odometry(np.arange(300) * 0.05, forward, rng.normal(0, 0.05, 300))
        fast, plain = _track(odo), Track.of(odo)
        for name in ("heading", "travelled", "distance", "weight_sum", "weighted_heading_sum"):
            assert np.array_equal(getattr(fast, name), getattr(plain, name)), name
        assert np.array_equal(np.signbit(fast.travelled), np.signbit(plain.travelled))


@pytest.mark.parametrize("offset_s", [-3.0, -0.75, -0.025, 0.0, 0.05, 0.75, 3.0, 1e6])
def test_counts_are_those_of_searchsorted_on_any_times(offset_s: float) -> None:
    from hallsnap.turns import Counts, count_at_or_before

    rng = np.random.default_rng(5)
    steady = np.arange(400) * 0.05
    logs = [
        steady,
        np.round(steady + rng.normal(0, 0.004, 400), 3),  # jitter, with ties
        np.concatenate([steady[:200], 100 + steady[200:]]),  # a gap
        np.cumsum(rng.exponential(0.05, 400)),  # no steady rate
        np.zeros(5),  # no step at all
        steady[:2],
    ]
    for t in logs:
        t = np.sort(t)
        expected = np.searchsorted(t, t + offset_s, side="right")
        assert np.array_equal(count_at_or_before(t, offset_s), expected)
        assert np.array_equal(Counts.of(t, offset_s).at(np.arange(t.size)), expected)


def test_turns_found_are_those_of_windowed_rotation_runs() -> None:
    from hallsnap.turns import Track, _find_turns, _windowed, windowed

    rng = np.random.default_rng(6)
    t = np.arange(3000) * 0.05
    dr = np.repeat(rng.choice([-0.12, 0.0, 0.0, 0.12], 300), 10) + rng.normal(0, 0.01, 3000)
    track = Track.of(Odometry(t, np.full(3000, 0.05), dr))
    rotation, lo, hi = windowed(track, 1.5)
    turns = _find_turns(*_windowed(track, 1.5), 0.4)
    level = np.where(np.abs(rotation) >= 0.4, np.sign(rotation), 0.0)
    change = np.flatnonzero(np.diff(level)) + 1
    runs = [(a, b) for a, b in zip([0, *change], [*change, t.size], strict=True) if level[a] != 0]
    assert len(turns) == len(runs) > 5
    for turn, (a, b) in zip(turns, runs, strict=True):
        magnitude = np.abs(rotation[a:b])
        top = a + np.flatnonzero(magnitude >= magnitude.max() * (1 - 1e-9))
        assert (turn.lo, turn.hi, turn.strength) == (lo[a], hi[b - 1], magnitude.max())
        assert turn.peak == top[top.size // 2]
