from __future__ import annotations

import functools
from importlib import resources

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    OdometryNoise,
    snap_odometry,
    start_at_node,
    walk_odometry,
)
from hallsnap.calibrate import Calibration, Estimate, calibrate, correct, estimate_systematic
from hallsnap.io import read_map
from hallsnap.pipeline import route_ids
from hallsnap.simulate import random_walk, simulate_walk

SENSOR = OdometryNoise(
    motion_scale=1.04,
    turn_scale_left=0.95,
    turn_scale_right=1.06,
    gyro_bias_rad_s=0.002,
    motion_noise=0.03,
    rotation_noise_rad=0.0015,
    wobble_rad=0.03,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_known_scales_come_back_within_one_percent(seed: int) -> None:
    with resources.as_file(resources.files("hallsnap") / "data" / "office.json") as p:
        hmap = read_map(p)
    rng = np.random.default_rng(seed)
    walk = random_walk(hmap, 100, rng=rng, start="R0C0")
    d = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
    starts = start_at_node(hmap, "R0C0", float(np.arctan2(d[1], d[0])))
    odo = walk_odometry(
        hmap, walk, rng=rng, noise=SENSOR, speed_mps=1.1, speed_variation=0.2, stop_probability=0.2
    )
    done = calibrate(odo, lambda o: snap_odometry(hmap, o, starts))
    c = done.calibration
    assert c.motion_scale.value == pytest.approx(1.04, rel=0.01)
    assert c.turn_scale_left.value == pytest.approx(0.95, rel=0.01)
    assert c.turn_scale_right.value == pytest.approx(1.06, rel=0.01)
    assert c.drift_rad_s.value == pytest.approx(0.002, abs=0.001)
    assert 0 < c.turn_scale_left.stderr < 0.02
    assert route_ids(done.match) == [hmap.ids[i] for i in walk]


def test_a_perfect_sensor_needs_no_correction(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = random_walk(hmap, 40, rng=rng, start="00")
    d = hmap.xy_m[walk[1]] - hmap.xy_m[walk[0]]
    starts = start_at_node(hmap, "00", float(np.arctan2(d[1], d[0])))
    odo = walk_odometry(hmap, walk, rng=rng)
    c = estimate_systematic(snap_odometry(hmap, odo, starts))
    assert c.motion_scale.value == pytest.approx(1.0, abs=1e-6)
    assert c.turn_scale_left.value == pytest.approx(1.0, abs=1e-6)
    assert c.drift_rad_s.value == pytest.approx(0.0, abs=1e-9)


def test_correcting_undoes_the_systematic_errors(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "10", "20"]
    true = walk_odometry(hmap, walk, rng=rng)
    bent = walk_odometry(hmap, walk, rng=rng, noise=OdometryNoise(motion_scale=1.1))
    fix = Calibration(motion_scale=Estimate(1.1, 0.0, 1))
    np.testing.assert_allclose(correct(bent, fix).dm, true.dm)


def test_without_turns_the_turn_scales_are_unknown(rng: np.random.Generator) -> None:
    hmap = toy_map("corridor")
    odo = walk_odometry(hmap, ["A", "B"], rng=rng)
    c = estimate_systematic(snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0)))
    assert np.isnan(c.turn_scale_left.value)
    assert c.as_dict()["turn_scale_left"] == {"value": None, "stderr": None, "count": 0}
    assert np.allclose(correct(odo, c).dr, odo.dr)  # unknown scales change nothing


def test_drift_survives_rounds_without_turns(rng: np.random.Generator) -> None:
    hmap = toy_map("corridor")
    odo = walk_odometry(hmap, ["A", "B"], rng=rng, noise=OdometryNoise(gyro_bias_rad_s=0.003))
    done = calibrate(odo, lambda o: snap_odometry(hmap, o, start_at_node(hmap, "A", 0.0)))
    assert done.calibration.drift_rad_s.value == pytest.approx(0.003, rel=0.1)


def test_corrections_that_fit_worse_are_refused(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "12", "02"]
    odo = walk_odometry(hmap, walk, rng=rng, noise=OdometryNoise(motion_scale=1.05))
    calls: list[int] = []

    def snapper(o):  # type: ignore[no-untyped-def]
        # the first snap is right; every corrected one is sent off from a wrong heading
        calls.append(1)
        heading = 0.0 if len(calls) == 1 else np.pi / 2
        return snap_odometry(hmap, o, start_at_node(hmap, "00", heading), method="greedy")

    done = calibrate(odo, snapper)
    assert done.corrected.result.score > done.first.result.score
    assert not done.accepted
    assert done.match is done.first


def test_a_swerve_joined_across_is_no_reason_to_correct() -> None:
    """A swerve mid-hallway, joined across by the search, biases the estimate; refused.

    A correction that reads the swerve as smaller lowers what joining across it costs,
    not how well the path fits the map.
    """
    n = 5
    points = [(f"{r}_{c}", 10.0 * c, 10.0 * r) for r in range(n) for c in range(n)]
    halls = [(f"{r}_{c}", f"{r}_{c + 1}") for r in range(n) for c in range(n - 1)]
    halls += [(f"{r}_{c}", f"{r + 1}_{c}") for r in range(n - 1) for c in range(n)]
    hmap = HallwayMap.from_records(points, halls)
    walk = ["0_0", "0_1", "0_2", "0_3", "0_4", "1_4", "2_4", "2_3", "2_2", "2_1", "3_1"]
    odo = simulate_walk(hmap, walk, rng=np.random.default_rng(1)).odometry
    dr = odo.dr.copy()
    travelled = np.cumsum(np.abs(odo.dm))
    for at_m, turn in ((64.0, 0.7), (68.5, -0.7)):  # on the spot, 4.5 m apart
        i = int(np.searchsorted(travelled, at_m))
        dr[i : i + 20] += turn / 20
    starts = start_at_node(hmap, "0_0", 0.0)
    done = calibrate(
        Odometry(odo.t, odo.dm, dr), functools.partial(snap_odometry, hmap, starts=starts)
    )
    assert any(s.joined_turns_rad for s in done.first.segments)
    assert not done.accepted
    assert done.match is done.first
    assert route_ids(done.match) == walk
