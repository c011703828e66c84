"""Straight skeleton runs and their crossings; corners proposed where corridors meet."""

from __future__ import annotations

import numpy as np
import pytest

from hallsnap.floorplan import OccupancyGrid, build_map, propose_points
from hallsnap.floorplan.points import MarkedPoint
from hallsnap.floorplan.runs import fit_line, run_crossings, straight_runs


def test_pieces_going_straight_on_are_one_run() -> None:
    west = np.array([[10, c] for c in range(0, 20)])
    east = np.array([[10, c] for c in range(19, 40)])
    north = np.array([[r, 19] for r in range(10, -1, -1)])
    runs = straight_runs([west, east, north], [("w", "x"), ("x", "e"), ("x", "n")])
    assert sorted(round(r.length_px) for r in runs) == [10, 39]


def test_fit_line_leaves_the_bent_ends_out() -> None:
    piece = np.array([[0, c] for c in range(20)] + [[1, 20], [2, 21]])
    line = fit_line([piece])
    assert abs(line.direction[0]) < 1e-9  # the bend at the end does not tilt the line


@pytest.mark.parametrize(("reach", "expected"), [(6.0, 1), (3.0, 0)])
def test_runs_cross_only_within_reach(reach: float, expected: int) -> None:
    across = np.array([[5, c] for c in range(0, 15)])  # ends 5 px short of the crossing
    down = np.array([[r, 20] for r in range(10, 30)])  # ends 5 px short too
    runs = straight_runs([across, down], [("a", "b"), ("c", "d")])
    found = run_crossings(runs, np.ones((31, 31), bool), min_len_px=10, reach_px=reach)
    assert len(found) == expected
    if found:
        assert found[0].point.tolist() == pytest.approx([5.0, 20.0])
        assert not found[0].inside  # beyond the ends of both: a corner


def test_a_wall_between_runs_hides_their_crossing() -> None:
    across = np.array([[5, c] for c in range(0, 15)])
    down = np.array([[r, 20] for r in range(10, 30)])
    free = np.ones((31, 31), bool)
    free[:, 17] = False
    runs = straight_runs([across, down], [("a", "b"), ("c", "d")])
    assert run_crossings(runs, free, min_len_px=10, reach_px=8) == []


def lobby_corner() -> OccupancyGrid:
    """Two 2 m corridors meeting at a 6 m square lobby, 0.1 m cells."""
    free = np.zeros((300, 300), bool)
    free[240:260, 10:250] = True  # east-west corridor, centre row 249.5
    free[10:260, 230:250] = True  # north-south corridor, centre col 239.5
    free[200:260, 190:250] = True  # the lobby in the corner
    return OccupancyGrid(~free, free, 0.1, (0.0, 0.0, 0.0))


def test_a_corner_across_a_lobby_is_where_the_centre_lines_cross() -> None:
    grid = lobby_corner()
    corner = grid.pixel_to_world(np.array([249.5]), np.array([239.5]))[0]
    pts = propose_points(grid)
    dist = [float(np.hypot(p.x_m - corner[0], p.y_m - corner[1])) for p in pts]
    assert min(dist) < 0.3
    hmap = build_map(pts, grid)
    near = hmap.ids[int(np.argmin(np.hypot(*(hmap.xy_m - corner).T)))]
    assert sum(near in (hmap.ids[a], hmap.ids[b]) for a, b in hmap.hallways.tolist()) >= 2


def test_small_clutter_does_not_block_sight_but_a_wall_does() -> None:
    free = np.zeros((5, 40), bool)
    free[1:4, :] = True
    free[2, 20] = False  # a person in the corridor, one cell
    grid = OccupancyGrid(~free, free, 0.5, (0.0, 0.0, 0.0))
    pts = [MarkedPoint("A", 1.0, 1.25), MarkedPoint("B", 19.0, 1.25)]
    assert build_map(pts, grid, clearance_m=0.2).hallways.tolist() == [[0, 1]]
    with pytest.raises(ValueError, match="no two of the 2 points see each other"):
        build_map(pts, grid, clearance_m=0.2, hole_m2=0.0)


def test_filling_holes_keeps_islands_touching_the_border() -> None:
    free = np.ones((6, 6), bool)
    free[0, 2] = free[3, 3] = False
    grid = OccupancyGrid(~free, free, 1.0, (0.0, 0.0, 0.0)).with_small_holes_filled(4.0)
    assert not grid.free[0, 2]
    assert grid.free[3, 3]
    assert not grid.occupied[3, 3]
