"""Real robot logs that go into rooms off their corridors: fr079 and intel (examples/)."""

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


def _snap(name: str, **kwargs: bool) -> tuple[hallsnap.PathMatch, np.ndarray]:
    raw, gt = _log(name, ".gz")
    hmap = read_map(ROOT / "examples" / name / "map.json")
    odo = hallsnap.Odometry.from_poses(*raw.T)
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    return hallsnap.snap_odometry(hmap, odo, starts, open_end=True, **kwargs), gt


@pytest.mark.parametrize(
    ("name", "at_least", "gain"),
    [
        # measured on these copies, within 2 m: intel 31 % without excursions, 53 % with
        # (44-53 % when one excursion cost is changed by half); fr079 13 % and 31 %
        # (14-40 %: fr079 is fragile)
        ("intel", 0.45, 0.1),
        ("fr079", 0.2, 0.05),
    ],
)
def test_excursions_bridge_the_rooms(name: str, at_least: float, gain: float) -> None:
    plain, gt = _snap(name)
    rooms, _ = _snap(name, excursions=True)
    assert _within_2m(rooms, gt) >= max(at_least, _within_2m(plain, gt) + gain)
    assert sum(s.off_map for s in rooms.result.segments) >= 5
    assert np.all(np.isfinite(rooms.path.x))
    assert len(rooms.path) == len(plain.path)


def test_excursions_leave_aces_as_good_as_before() -> None:
    raw, gt = _log("aces", "")
    hmap = read_map(ROOT / "examples" / "aces" / "map.json")
    odo = hallsnap.Odometry.from_poses(*raw.T)
    run = hallsnap.snap_odometry(
        hmap, odo, hallsnap.start_at_pose(hmap, *gt[0, 1:]), excursions=True
    )
    # measured: 100 % within 2 m, as without excursions
    assert _within_2m(run, gt) >= 0.99
