"""Heading drift per metre driven, estimated from the map's hallway directions."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import legs_odometry, toy_map
from hallsnap import OdometryNoise, SnapError, walk_odometry
from hallsnap.curvature import curvature_bias, without_curvature


@pytest.mark.parametrize("deg_per_m", [-3.3, -1.0, 0.0, 0.7, 2.5])
def test_a_drift_per_metre_is_found_on_a_noisy_grid_walk(
    deg_per_m: float, rng: np.random.Generator
) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "02", "12", "11", "10", "20", "21", "22", "12", "02", "01", "00"]
    noise = OdometryNoise(motion_scale=1.05, motion_noise=0.02, rotation_noise_rad=0.003)
    odo = walk_odometry(hmap, walk, rng=rng, noise=noise, start_heading_rad=0.0)
    drifting = without_curvature(odo, -np.radians(deg_per_m))  # adds the drift
    found = np.degrees(curvature_bias(hmap, drifting, 0.0))
    assert found == pytest.approx(deg_per_m, abs=0.15)


def test_taking_the_drift_out_straightens_the_track() -> None:
    straight = legs_odometry((0.0, 20.0))
    bent = without_curvature(straight, np.radians(-2.0))
    x, y, _ = without_curvature(bent, curvature_bias(toy_map("corridor"), bent, 0.0)).dead_reckon(
        0.0, 0.0, 0.0
    )
    assert np.abs(y).max() < 0.05
    assert x[-1] == pytest.approx(20.0, abs=0.01)


def test_a_log_without_long_chords_has_no_drift() -> None:
    wobble = legs_odometry((0.0, 0.5), (2.0, 0.5), (-2.0, 0.5))
    assert curvature_bias(toy_map("grid"), wobble, 0.0) == 0.0


@pytest.mark.parametrize("name", ["max_rate_rad_per_m", "kernel_rad", "min_chord_m"])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_bad_tuning_is_refused(name: str, bad: float) -> None:
    with pytest.raises(SnapError, match=f"{name}: expected a positive finite value"):
        curvature_bias(toy_map("grid"), legs_odometry((0.0, 5.0)), 0.0, **{name: bad})
