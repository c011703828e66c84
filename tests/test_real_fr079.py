"""The real fr079 robot log, which goes into rooms off its one corridor (examples/fr079/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hallsnap
from hallsnap.io import read_map

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"


def _log(name: str, suffix: str) -> tuple[np.ndarray, np.ndarray]:
    odo = np.loadtxt(DATA / name / f"odometry.csv{suffix}", delimiter=",", skiprows=1)
    gt = np.loadtxt(DATA / name / f"groundtruth.csv{suffix}", delimiter=",", skiprows=1)
    return odo[odo[:, 0] >= odo[odo[:, 0] <= gt[0, 0], 0].max()], gt


def _within_2m(run: hallsnap.PathMatch, gt: np.ndarray) -> float:
    p = run.path
    err = np.hypot(
        np.interp(gt[:, 0], p.t, p.x) - gt[:, 1], np.interp(gt[:, 0], p.t, p.y) - gt[:, 2]
    )
    return float(np.mean(err <= 2.0))


@pytest.fixture(scope="module")
def fr079() -> tuple[hallsnap.HallwayMap, hallsnap.Odometry, np.ndarray]:
    raw, gt = _log("fr079", ".gz")
    return (
        read_map(ROOT / "examples" / "fr079" / "map.json"),
        hallsnap.Odometry.from_poses(*raw.T),
        gt,
    )


def test_excursions_keep_fr079_on_its_corridor_and_in_its_rooms(fr079) -> None:  # type: ignore[no-untyped-def]
    hmap, odo, gt = fr079
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    plain = hallsnap.snap_odometry(hmap, odo, starts, open_end=True)
    rooms = hallsnap.snap_odometry(hmap, odo, starts, excursions=True)
    # measured on this copy: 13 % within 2 m without excursions, 31 % with, 18 rooms
    assert _within_2m(rooms, gt) >= max(0.25, _within_2m(plain, gt) + 0.1)
    assert sum(s.off_map for s in rooms.result.segments) >= 10
    assert np.all(np.isfinite(rooms.path.x))
    assert len(rooms.path) == len(odo)


def test_excursions_leave_aces_as_good_as_before() -> None:
    raw, gt = _log("aces", "")
    hmap = read_map(ROOT / "examples" / "aces" / "map.json")
    odo = hallsnap.Odometry.from_poses(*raw.T)
    run = hallsnap.snap_odometry(
        hmap, odo, hallsnap.start_at_pose(hmap, *gt[0, 1:]), excursions=True
    )
    # measured: 100 % within 2 m, as without excursions
    assert _within_2m(run, gt) >= 0.99
