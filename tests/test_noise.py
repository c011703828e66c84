from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import legs_odometry, toy_map
from hallsnap import (
    HallsnapError,
    HallwayMap,
    Odometry,
    snap_odometry,
    start_at_node,
    walk_odometry,
)
from hallsnap.cli import main
from hallsnap.io import write_map_json, write_odometry_csv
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


def test_joined_weak_turns_count_as_rotation_corrections() -> None:
    quiet = np.full(8, 0.01)
    est = estimate_noise(np.zeros(8), quiet, joined_turns_rad=[(), (0.6, 0.02), *[()] * 6])
    assert est.rotation.max_abs == pytest.approx(0.6)
    assert [d.segment for d in est.doubtful] == [1]
    assert est.doubtful[0].reason.startswith("weak turn +34.4 deg taken for none")
    assert estimate_noise(np.zeros(8), quiet).doubtful == ()


def test_joined_turns_need_one_entry_per_segment() -> None:
    with pytest.raises(HallsnapError, match=r"expected one entry per segment \(3\), got 2"):
        estimate_noise(np.zeros(3), np.zeros(3), joined_turns_rad=[(), ()])


def test_a_swerve_taken_for_none_is_doubtful() -> None:
    """A 40 degree swerve in the first hallway of a loop: joined, and flagged as doubtful."""
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 30, 0), ("C", 30, 20), ("D", 0, 20)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")],
    )
    q = np.pi / 2
    legs = [(0.0, 15.0), (np.radians(40), 15.0), (np.radians(50), 20.0)]
    legs += [(q, 30.0), (q, 20.0), (q, 30.0), (q, 20.0), (q, 30.0), (q, 20.0)]
    run = snap_odometry(hmap, legs_odometry(*legs), start_at_node(hmap, "A", 0.0))
    assert run.result.segments[0].segment.joined_turns_rad
    noise = noise_of(run.result)
    assert noise.rotation.max_abs == pytest.approx(np.radians(40), abs=0.02)
    reasons = {d.segment: d.reason for d in noise.doubtful}
    assert reasons[0].startswith("weak turn +40.0 deg taken for none")
    assert reasons[1].startswith("rotation error -40.0 deg")  # the turn after it reads 50


def test_the_noise_command_counts_the_joined_turns_as_the_snap_did(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 30, 0), ("C", 30, 20), ("D", 0, 20)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")],
    )
    q = np.pi / 2
    legs = [(0.0, 15.0), (np.radians(40), 15.0), (np.radians(50), 20.0)]
    legs += [(q, 30.0), (q, 20.0), (q, 30.0), (q, 20.0)]
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", legs_odometry(*legs))
    out = tmp_path / "out"
    argv = ["snap", str(tmp_path / "map.json"), str(tmp_path / "odo.csv"), "--start", "A"]
    assert main([*argv, "--heading", "0", "--no-plot", "--out", str(out)]) == 0
    (snapped,) = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("noise:")]
    assert "max 40.0 deg" in snapped
    assert main(["noise", str(out)]) == 0
    (read_back,) = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("noise:")]
    assert read_back == snapped
