"""``propose`` then ``build`` on the ACES occupancy grid, against the hand-marked map.

The grid (``examples/aces/aces_map.yaml``) is rasterised from the laser scans of the
corrected ACES3 log by ``examples/aces/make_grid.py``; the hand-marked map
(``examples/aces/map.json``) is 9 intersections and 12 hallways fitted to the
ground-truth trajectory.  ``benchmarks/real_floorplan.py`` prints the same figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hallsnap
from hallsnap import HallwayMap
from hallsnap.floorplan import build_map, propose_points, read_occupancy
from hallsnap.io import read_map

ACES = Path(__file__).resolve().parents[2] / "examples" / "aces"
DATA = Path(__file__).resolve().parents[1] / "data" / "aces"


@pytest.fixture(scope="module")
def maps() -> tuple[HallwayMap, HallwayMap]:
    grid = read_occupancy(ACES / "aces_map.yaml")
    return read_map(ACES / "map.json"), build_map(propose_points(grid), grid)


def distance_to_built(hand: HallwayMap, i: int, j: int, built: HallwayMap) -> float:
    """Largest distance from a point of hand-marked hallway ``i``-``j`` to the built map."""
    pts = hand.xy_m[i] + np.linspace(0.0, 1.0, 201)[:, None] * (hand.xy_m[j] - hand.xy_m[i])
    a, b = built.xy_m[built.hallways[:, 0]], built.xy_m[built.hallways[:, 1]]
    d = b - a
    t = ((pts[:, None, :] - a[None]) * d[None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-12)
    near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * d[None]
    return float(np.hypot(*(pts[:, None, :] - near).transpose(2, 0, 1)).min(axis=1).max())


def test_every_hand_marked_hallway_is_within_1_m_of_a_built_one(
    maps: tuple[HallwayMap, HallwayMap],
) -> None:
    """A hand-marked hallway is within 1 m of the built map when every point of it is.

    Precisely: the directed Hausdorff distance from the hand-marked segment to the union
    of all built hallway segments, max over points p of the segment of min over built
    segments s of dist(p, s), is at most 1 m (measured at 201 points evenly along it).
    So the built map must follow the whole hallway, within 1 m, not only near its ends;
    it may split it into several hallways and may have others besides.
    """
    hand, built = maps
    far = {
        f"{hand.ids[i]}-{hand.ids[j]}": round(distance_to_built(hand, i, j, built), 2)
        for i, j in hand.hallways.tolist()
    }
    # measured: at most 0.83 m (C2-C3 and B3-C3, at the south-east lobby corner)
    assert all(d <= 1.0 for d in far.values()), far


def within_2m(hmap: HallwayMap) -> float:
    gt = np.loadtxt(DATA / "groundtruth.csv", delimiter=",", skiprows=1)
    raw = np.loadtxt(DATA / "odometry.csv", delimiter=",", skiprows=1)
    odo = hallsnap.Odometry.from_poses(*raw[raw[:, 0] >= gt[0, 0]].T)
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    p = hallsnap.snap_odometry(hmap, odo, starts, open_end=True).path
    err = np.hypot(
        np.interp(gt[:, 0], p.t, p.x) - gt[:, 1], np.interp(gt[:, 0], p.t, p.y) - gt[:, 2]
    )
    return float(np.mean(err <= 2.0))


def test_snapping_on_the_built_map_scores_within_5_points_of_the_hand_marked(
    maps: tuple[HallwayMap, HallwayMap],
) -> None:
    # snap_odometry's defaults come from the corridors, not from the built map's door
    # stubs, lobby and small bends (issue 7): 44-degree turns merged within 5.5 m on both
    hand, built = maps
    assert within_2m(built) >= within_2m(hand) - 0.05


def test_the_east_corridor_is_one_straight_run_on_the_built_map(
    maps: tuple[HallwayMap, HallwayMap],
) -> None:
    # door junctions along a corridor sit on its centre line, so the built map offers a
    # straight run (bends within the 10-degree tolerance) from the NE to the SE corner
    hand, built = maps
    a3, c3 = hand.xy_m[hand.index_of("A3")], hand.xy_m[hand.index_of("C3")]
    moves = built.moves()
    start = np.hypot(*(built.xy_m[moves.start] - a3).T)
    end = np.hypot(*(built.xy_m[moves.end] - c3).T)
    assert np.any((start < 1.5) & (end < 1.5))
