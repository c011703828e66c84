from __future__ import annotations

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import HallwayMap, MapError


def names(hmap: HallwayMap, idx: np.ndarray) -> list[str]:
    return sorted(hmap.ids[i] for i in idx)


def test_integer_ids_become_strings() -> None:
    hmap = HallwayMap.from_records([(1, 0, 0), (2, 3, 4)], [(1, 2)])
    assert hmap.ids == ("1", "2")
    assert hmap.hallway_lengths_m().tolist() == [5.0]
    assert hmap.index_of(2) == 1


def test_arrays_are_read_only() -> None:
    hmap = toy_map("L")
    with pytest.raises(ValueError, match="read-only"):
        hmap.xy_m[0, 0] = 5.0


def test_straight_through_runs_reach_every_collinear_intersection() -> None:
    hmap = toy_map("fig3")
    moves = hmap.moves()
    from_s = moves.starting_at(hmap.index_of("S"))
    assert names(hmap, moves.end[from_s]) == ["M", "T"]
    run = next(m for m in from_s if hmap.ids[moves.end[m]] == "T")
    assert moves.length_m[run] == pytest.approx(10.0)
    assert [hmap.ids[i] for i in moves.nodes[run]] == ["S", "M", "T"]


def test_a_bend_beyond_the_tolerance_is_not_straight() -> None:
    # A -> B -> C bends by atan(1/10) = 5.7 degrees
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 20, 1)], [("A", "B"), ("B", "C")]
    )

    def ends(tol: float) -> list[str]:
        moves = hmap.moves(straight_tolerance_deg=tol)
        return names(hmap, moves.end[moves.starting_at(0)])

    assert ends(10.0) == ["B", "C"]
    assert ends(5.0) == ["B"]


def test_grid_moves_from_a_corner() -> None:
    hmap = toy_map("grid")
    moves = hmap.moves()
    idx = moves.starting_at(hmap.index_of("00"))
    assert names(hmap, moves.end[idx]) == ["01", "02", "10", "20"]


def test_runs_never_revisit_an_intersection_on_a_loop() -> None:
    square = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 10, 10), ("D", 0, 10)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")],
    )
    moves = square.moves(straight_tolerance_deg=89.0)
    assert all(len(set(c)) == len(c) for c in moves.nodes)


def test_locate_pose_orders_the_hallway_along_the_heading() -> None:
    hmap = toy_map("L")
    on = hmap.locate_pose(20.3, 6.0, np.radians(-85))
    assert (hmap.ids[on.behind], hmap.ids[on.ahead]) == ("C", "B")
    assert on.offset_m == pytest.approx(9.0)
    assert on.distance_m == pytest.approx(0.3)


def test_locate_pose_needs_an_aligned_hallway() -> None:
    hmap = toy_map("corridor")
    with pytest.raises(MapError, match="no hallway runs within 45 degrees"):
        hmap.locate_pose(5, 0, np.radians(90))


@pytest.mark.parametrize(
    ("points", "halls", "message"),
    [
        ([], [], "expected at least one intersection"),
        ([("A", 0, 0), ("B", 1, 0)], [], "expected at least one hallway"),
        ([("A", 0, 0), ("A", 1, 0)], [("A", "A")], "duplicate id 'A'"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "C")], "unknown intersection id 'C'"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "A")], "self-loop 'A'-'A'"),
        ([("A", 0, 0), ("B", 0, 0)], [("A", "B")], "expected a length of at least"),
        ([("A", 0, 0), ("B", float("nan"), 0)], [("A", "B")], "intersection 'B': expected finite"),
        ([("A", 0, 0), ("B", 1, 0)], [("A", "B"), ("B", "A")], "duplicate hallway 'A'-'B'"),
    ],
)
def test_bad_maps_are_refused(points: list, halls: list, message: str) -> None:
    with pytest.raises(MapError, match=message):
        HallwayMap.from_records(points, halls)


def test_index_out_of_range_is_refused() -> None:
    with pytest.raises(MapError, match="index out of range"):
        HallwayMap(("A", "B"), np.array([[0.0, 0], [1, 0]]), np.array([[0, 2]]))


def test_unknown_node_lists_known_ones() -> None:
    with pytest.raises(MapError, match=r"unknown intersection 'Z'; the map has: A, B"):
        toy_map("corridor").index_of("Z")


def test_bad_tolerance_is_refused() -> None:
    with pytest.raises(MapError, match=r"expected a value in \[0, 90\)"):
        toy_map("L").moves(straight_tolerance_deg=95)
