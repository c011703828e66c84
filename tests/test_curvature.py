"""Heading drift per metre driven, estimated from the map's hallway directions."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import legs_odometry, toy_map
from hallsnap import HallwayMap, OdometryNoise, SnapError, walk_odometry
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


SQUARE = [("A", 0, 0), ("B", 1, 0), ("C", 1, 1), ("D", 0, 1)]
SQUARE_HALLS = [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")]


@pytest.mark.parametrize(
    ("walk", "hmap"),
    [
        (list("ABAB"), HallwayMap.from_records([("A", 0, 0), ("B", 60, 0)], [("A", "B")])),
        (
            list("ABCDA"),
            HallwayMap.from_records([(k, 30 * x, 30 * y) for k, x, y in SQUARE], SQUARE_HALLS),
        ),
        (
            list("ABCDABCDA"),
            HallwayMap.from_records([(k, 40 * x, 40 * y) for k, x, y in SQUARE], SQUARE_HALLS),
        ),
    ],
    ids=["back and forth", "30 m square", "40 m square twice"],
)
def test_a_regular_noise_free_log_has_no_drift(walk: list[str], hmap: HallwayMap) -> None:
    # chord directions count modulo a half turn: a rate turning every chord by whole half
    # turns fits as well as none, and must not be taken
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(3), start_heading_rad=0.0)
    assert curvature_bias(hmap, odo, 0.0) == 0.0


def test_a_map_of_many_directions_cannot_tell_a_drift() -> None:
    angles = np.radians(np.arange(0.0, 180.0, 5.0))  # 36 directions
    points = [("O", 0.0, 0.0)] + [
        (f"P{k}", 20 * np.cos(a), 20 * np.sin(a)) for k, a in enumerate(angles)
    ]
    hmap = HallwayMap.from_records(points, [("O", f"P{k}") for k in range(angles.size)])
    odo = walk_odometry(hmap, ["O", "P3", "O", "P20"], rng=np.random.default_rng(0))
    assert curvature_bias(hmap, without_curvature(odo, 0.03), 0.0) == 0.0


def test_the_rate_grid_holds_zero_whatever_its_range() -> None:
    straight = legs_odometry((0.0, 20.0))
    assert curvature_bias(toy_map("corridor"), straight, 0.0, max_rate_rad_per_m=0.0123) == 0.0


def test_a_map_traced_a_little_off_axis_still_tells_the_drift() -> None:
    # hand-marked maps are a few tenths of a degree off their axes (aces: 11 directions)
    hmap = toy_map("grid")
    shaken = HallwayMap(
        hmap.ids,
        hmap.xy_m + np.random.default_rng(1).normal(0, 0.15, hmap.xy_m.shape),
        hmap.hallways,
    )
    walk = ["00", "01", "02", "12", "11", "10", "20", "21", "22", "12", "02", "01", "00"]
    odo = walk_odometry(shaken, walk, rng=np.random.default_rng(2), start_heading_rad=0.0)
    heading = float(np.arctan2(*(shaken.xy_m[1] - shaken.xy_m[0])[::-1]))
    found = curvature_bias(shaken, without_curvature(odo, np.radians(-2.0)), heading)
    assert np.degrees(found) == pytest.approx(2.0, abs=0.15)


def test_a_heading_that_is_not_a_number_is_refused() -> None:
    with pytest.raises(SnapError, match="heading_rad: expected a finite heading"):
        curvature_bias(toy_map("grid"), legs_odometry((0.0, 5.0)), float("nan"))


def test_the_rate_grid_reaches_its_end() -> None:
    bent = without_curvature(legs_odometry((0.0, 40.0)), np.radians(-5.0))
    found = curvature_bias(toy_map("corridor"), bent, 0.0, max_rate_rad_per_m=np.radians(5.0))
    assert np.degrees(found) == pytest.approx(5.0, abs=0.02)
