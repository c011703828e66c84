"""Named toy maps shared by the tests, and helpers to simulate walks on them."""

from __future__ import annotations

import numpy as np
import pytest

from hallsnap import HallwayMap, Odometry, walk_odometry

TOY_MAPS = {
    "corridor": ([("A", 0, 0), ("B", 20, 0)], [("A", "B")]),
    "L": ([("A", 0, 0), ("B", 20, 0), ("C", 20, 15)], [("A", "B"), ("B", "C")]),
    "T": (
        [("A", 0, 0), ("B", 20, 0), ("C", 20, 15), ("D", 20, -10)],
        [("A", "B"), ("B", "C"), ("B", "D")],
    ),
    "cross": (
        [("O", 0, 0), ("E", 12, 0), ("N", 0, 18), ("W", -8, 0), ("S", 0, -14)],
        [("O", "E"), ("O", "N"), ("O", "W"), ("O", "S")],
    ),
    "grid": (
        [(f"{r}{c}", 10.0 * c, 10.0 * r) for r in range(3) for c in range(3)],
        [(f"{r}{c}", f"{r}{c + 1}") for r in range(3) for c in range(2)]
        + [(f"{r}{c}", f"{r + 1}{c}") for r in range(2) for c in range(3)],
    ),
    # the paper's Fig. 3: from (0, 0), hallway (0, 5) against the straight run to (0, 10)
    "fig3": (
        [("S", 0, 0), ("M", 0, 5), ("T", 0, 10), ("R", 6, 5)],
        [("S", "M"), ("M", "T"), ("M", "R")],
    ),
}

# a walk on each toy map, with the heading (deg) at its start
TOY_WALKS = {
    "corridor": (["A", "B"], 0.0),
    "L": (["A", "B", "C"], 0.0),
    "T": (["C", "B", "D", "B", "A"], -90.0),
    "cross": (["W", "O", "N", "O", "E", "O", "S"], 0.0),
    "grid": (["00", "01", "02", "12", "11", "21", "22", "12", "02"], 0.0),
}


def toy_map(name: str) -> HallwayMap:
    points, halls = TOY_MAPS[name]
    return HallwayMap.from_records(points, halls, name=name)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def grid_map() -> HallwayMap:
    return toy_map("grid")


def legs_odometry(*legs: tuple[float, float], rate_hz: float = 10.0) -> Odometry:
    """Noise-free odometry of straight legs ``(turn before it, length)`` at 1 m/s.

    Each turn is one sample on the spot, before the leg's samples.
    """
    dm, dr = [np.zeros(1)], [np.zeros(1)]
    for turn, length in legs:
        n = round(length * rate_hz)
        dm += [np.zeros(1), np.full(n, length / n)]
        dr += [np.array([turn]), np.zeros(n)]
    m, r = np.concatenate(dm), np.concatenate(dr)
    return Odometry(np.arange(m.size) / rate_hz, m, r)


def stretched_grid_walk() -> tuple[HallwayMap, Odometry]:
    """A walk on the grid map whose motion on the first hallway reads 60 % long.

    Snapped from ``00`` heading east, that segment's correction is a doubtful snap.
    """
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(0))
    x, y, _ = odo.dead_reckon(0.0, 0.0, 0.0)
    on = (np.abs(y) < 1e-6) & (x > 0.5) & (x < 9.5) & (odo.dm > 0)
    return hmap, Odometry(odo.t, np.where(on, odo.dm * 1.6, odo.dm), odo.dr)
