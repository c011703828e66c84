from __future__ import annotations

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import Odometry, snap_odometry, start_at_node, walk_odometry
from hallsnap.noise import estimate_noise, noise_of
from hallsnap.pipeline import route_ids


def test_robust_summary_ignores_one_outlier() -> None:
    motion = np.r_[np.full(20, 0.03), 0.8]
    rotation = np.r_[np.full(20, -0.02), 0.01]
    est = estimate_noise(motion, rotation)
    assert est.motion.median == pytest.approx(0.03)
    assert est.motion.max_abs == pytest.approx(0.8)
    assert est.rotation.median == pytest.approx(-0.02)
    assert [d.segment for d in est.doubtful] == [20]
    assert "motion error +80.0 %" in est.doubtful[0].reason


def test_a_rotation_outlier_says_so() -> None:
    est = estimate_noise(np.zeros(10), np.r_[np.zeros(9), 0.9])
    assert [d.segment for d in est.doubtful] == [9]
    assert est.doubtful[0].reason.startswith("rotation error +51.6 deg")


def test_the_mad_floor_spares_a_quiet_run() -> None:
    rng = np.random.default_rng(0)
    est = estimate_noise(rng.normal(0, 0.001, 50), rng.normal(0, 0.001, 50))
    assert est.doubtful == ()


def test_nan_corrections_are_ignored() -> None:
    est = estimate_noise([np.nan, 0.01, 0.02], [0.0, np.nan, 0.0])
    assert est.motion.median == pytest.approx(0.015)
    assert est.doubtful == ()


def test_a_wrong_snap_forced_by_a_corrupted_segment_is_flagged(
    rng: np.random.Generator,
) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=rng)
    # the first hallway (00 -> 01, 10 m) reads 60 % long: the straight run on to 02 (20 m)
    # fits it better, so the snap goes wrong there
    x, y, _ = odo.dead_reckon(0.0, 0.0, 0.0)
    on = (np.abs(y) < 1e-6) & (x > 0.5) & (x < 9.5) & (odo.dm > 0)
    dm = np.where(on, odo.dm * 1.6, odo.dm)
    # the paper's greedy search on the paper's map: with turnaround points it would end
    # the long segment exactly 16 m along, mid-hallway, and go wrong differently
    run = snap_odometry(
        hmap,
        Odometry(odo.t, dm, odo.dr),
        start_at_node(hmap, "00", 0.0),
        method="greedy",
        turnaround_spacing_m=None,
    )
    assert route_ids(run)[:3] == ["00", "01", "02"]
    noise = noise_of(run.result)
    corrupted = next(
        k for k, s in enumerate(run.segments) if s.i_start <= np.flatnonzero(on)[0] < s.i_end
    )
    assert corrupted in [d.segment for d in noise.doubtful]
