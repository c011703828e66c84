"""The real logs the benchmarks score against: loaded, trimmed, with their maps.

Shared by ``real_logs.py`` and ``real_calibration.py``.  Each log is trimmed to the last
odometry sample at or before its first ground-truth time (as ``examples/<log>/README.md``
says), so that a snap or dead reckoning from the first ground-truth pose starts at the
same instant.  ACES comes from ``tests/data/aces`` (identical to the shared copy), the
others from ``../shared/data/real``.  Only the development logs are here: ``mit-killian``,
``mit-csail`` and ``fr-clinic`` are held out.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import hallsnap
from hallsnap.io import read_map

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data" / "real"
LOGS = ("aces", "intel", "fr079")
ON_CORRIDOR_M = 1.5

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Log:
    """A real log, trimmed to the first ground-truth time, with its map and ground truth.

    Attributes
    ----------
    name : str
    hmap : HallwayMap
        Its hand-marked corridor map, ``examples/<name>/map.json``.
    odometry : Odometry
        Increments of the trimmed log.
    raw : ndarray, shape (n, 4)
        The trimmed logged poses ``t, x, y, theta``.
    gt : ndarray, shape (k, 4)
        Ground-truth keyframes ``t, x, y, theta``.
    on_corridor : ndarray of bool, shape (k,)
        Keyframes within :data:`ON_CORRIDOR_M` of a hallway.
    """

    name: str
    hmap: hallsnap.HallwayMap
    odometry: hallsnap.Odometry
    raw: FloatArray
    gt: FloatArray
    on_corridor: NDArray[np.bool_]


def load_csv(path: Path) -> FloatArray:
    """A ``t,x,y,theta`` CSV with a header line, as an (n, 4) array."""
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def distance_to_map(hmap: hallsnap.HallwayMap, xy: FloatArray) -> FloatArray:
    """Distance (m) from each point ``xy`` (shape (k, 2)) to the nearest hallway."""
    a = hmap.xy_m[hmap.hallways[:, 0]]
    d = hmap.xy_m[hmap.hallways[:, 1]] - a
    p = xy[:, None, :] - a[None]
    s = np.clip(np.sum(p * d, axis=2) / np.maximum(np.sum(d * d, axis=1), 1e-12), 0, 1)
    return np.asarray(np.min(np.hypot(*np.moveaxis(p - s[..., None] * d, 2, 0)), axis=1))


def load_log(name: str, data: Path = DATA) -> Log:
    """Load log ``name`` (one of :data:`LOGS`) from ``data``, trimmed, with its map."""
    folder = ROOT / "tests" / "data" / "aces" if name == "aces" else data / name
    hmap = read_map(ROOT / "examples" / name / "map.json")
    gt, raw = load_csv(folder / "groundtruth.csv"), load_csv(folder / "odometry.csv")
    first = max(int(np.searchsorted(raw[:, 0], gt[0, 0], side="right")) - 1, 0)
    raw = raw[first:]
    near = distance_to_map(hmap, gt[:, 1:3]) <= ON_CORRIDOR_M
    return Log(name, hmap, hallsnap.Odometry.from_poses(*raw.T), raw, gt, near)
