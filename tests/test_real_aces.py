"""The real ACES3 robot log snapped onto its hand-marked corridor map (examples/aces/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hallsnap
from hallsnap.io import read_map
from hallsnap.pipeline import route_ids

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def aces() -> tuple[hallsnap.HallwayMap, hallsnap.Odometry, np.ndarray]:
    hmap = read_map(ROOT / "examples" / "aces" / "map.json")
    raw = np.loadtxt(ROOT / "tests" / "data" / "aces" / "odometry.csv", delimiter=",", skiprows=1)
    gt = np.loadtxt(
        ROOT / "tests" / "data" / "aces" / "groundtruth.csv", delimiter=",", skiprows=1
    )
    odo = hallsnap.Odometry.from_poses(*raw[raw[:, 0] >= gt[0, 0]].T)
    return hmap, odo, gt


def errors(gt: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.hypot(np.interp(gt[:, 0], t, x) - gt[:, 1], np.interp(gt[:, 0], t, y) - gt[:, 2])


def test_snapping_beats_dead_reckoning_on_the_real_log(aces) -> None:  # type: ignore[no-untyped-def]
    hmap, odo, gt = aces
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    run = hallsnap.snap_odometry(hmap, odo, starts, open_end=True)
    snapped = errors(gt, run.path.t, run.path.x, run.path.y)
    x, y, _ = odo.dead_reckon(*gt[0, 1:])
    dead = errors(gt, odo.t, x, y)
    # measured: snapped median 0.32 m, 100 % within 2 m (97.5 % with samples kept on their
    # runs, side_trip_m=inf; 88 % when placed by travel, not progress along the chord);
    # dead reckoning 10.3 m, 10 %
    assert np.median(snapped) < 0.5
    assert np.mean(snapped <= 2.0) >= 0.99
    assert np.median(dead) > 5.0
    assert np.mean(dead <= 2.0) < 0.2


def test_the_route_follows_the_ground_truth(aces) -> None:  # type: ignore[no-untyped-def]
    hmap, odo, gt = aces
    run = hallsnap.snap_odometry(
        hmap, odo, hallsnap.start_at_pose(hmap, *gt[0, 1:]), open_end=True
    )
    route = route_ids(run)
    assert route[:9] == ["A2", "A3", "B3", "C3", "C2", "C1", "B1", "A1", "A2"]


def test_side_trips_place_the_keyframes_the_segmentation_merges_away(aces) -> None:  # type: ignore[no-untyped-def]
    # t = 36 s: 2 m into A2-B2 before setting off east; t = 1200-1218 s: 3.7 m into B2-C2
    # and back, both inside one segment; on their runs they are 2-3.7 m off
    hmap, odo, gt = aces
    run = hallsnap.snap_odometry(
        hmap, odo, hallsnap.start_at_pose(hmap, *gt[0, 1:]), open_end=True
    )
    on_runs = hallsnap.place_samples(run.hmap, odo, run.result, open_end=True, side_trip_m=np.inf)
    trips = ((gt[:, 0] > 35) & (gt[:, 0] < 39)) | ((gt[:, 0] > 1200) & (gt[:, 0] < 1218))
    kept = errors(gt[trips], on_runs.t, on_runs.x, on_runs.y)
    moved = errors(gt[trips], run.path.t, run.path.x, run.path.y)
    assert kept.min() > 1.5
    assert moved.max() < 1.0
