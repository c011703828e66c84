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
        # measured on these copies, within 2 m: intel 32 % without excursions, 99 % with
        # (96-100 % when one excursion cost is changed by half; 53 % without taking out
        # the odometry's drift of -3.3 deg/m); fr079 13 % and 45 % (16-45 %: fragile)
        ("intel", 0.9, 0.3),
        ("fr079", 0.3, 0.1),
    ],
)
def test_excursions_bridge_the_rooms(name: str, at_least: float, gain: float) -> None:
    plain, gt = _snap(name)
    rooms, _ = _snap(name, excursions=True)
    assert _within_2m(rooms, gt) >= max(at_least, _within_2m(plain, gt) + gain)
    assert sum(s.off_map for s in rooms.result.segments) >= 5
    assert np.all(np.isfinite(rooms.path.x))
    assert len(rooms.path) == len(plain.path)


def test_the_drift_per_metre_is_found_in_the_real_logs() -> None:
    # fitted to the ground truth (heading error against distance driven): -3.35 deg/m on
    # intel, -1.02 deg/m on fr079
    intel, _ = _snap("intel", excursions=True)
    fr079, _ = _snap("fr079", excursions=True)
    assert np.degrees(intel.curvature_bias_rad_per_m) == pytest.approx(-3.35, abs=0.1)
    assert np.degrees(fr079.curvature_bias_rad_per_m) == pytest.approx(-1.02, abs=0.1)


def test_excursions_leave_aces_as_good_as_before() -> None:
    raw, gt = _log("aces", "")
    hmap = read_map(ROOT / "examples" / "aces" / "map.json")
    odo = hallsnap.Odometry.from_poses(*raw.T)
    run = hallsnap.snap_odometry(
        hmap, odo, hallsnap.start_at_pose(hmap, *gt[0, 1:]), excursions=True
    )
    # measured: 100 % within 2 m, as without excursions
    assert _within_2m(run, gt) >= 0.99
