"""The map-derived segmentation defaults of snap_odometry (hallsnap.corridors)."""

from __future__ import annotations

import numpy as np
import pytest

from hallsnap import HallwayMap
from hallsnap.corridors import merge_length_m, turn_threshold_rad

Point = tuple[str, float, float]
Pair = tuple[str, str]

# a 40 x 30 m loop of corridors with a cross corridor at x = 20
CLEAN: tuple[list[Point], list[Pair]] = (
    [("A", 0, 0), ("B", 20, 0), ("C", 40, 0), ("D", 40, 30), ("E", 20, 30), ("F", 0, 30)],
    [("A", "B"), ("B", "C"), ("C", "D"), ("D", "E"), ("E", "F"), ("F", "A"), ("B", "E")],
)


def with_clutter(points: list[Point], hallways: list[Pair]) -> HallwayMap:
    """The clean loop as an occupancy grid builds it: door stubs, small bends, a room."""
    points = [*points, ("d1", 6, 0), ("d2", 12, 0), ("d3", 30, 0)]
    points += [("s1", 6.4, 2), ("s2", 12, -2.5), ("s3", 30.5, 2.2), ("s4", 40.5, 33)]
    points += [("s5", 20.42, -1.96)]  # 12 degrees off the cross corridor's line
    points += [("k", 20, 15.2), ("r1", 24, 18), ("r2", 27, 13), ("r3", 30, 17)]
    hallways = [h for h in hallways if h not in {("A", "B"), ("B", "C"), ("B", "E")}]
    hallways += [("A", "d1"), ("d1", "d2"), ("d2", "B"), ("B", "d3"), ("d3", "C")]
    hallways += [("d1", "s1"), ("d2", "s2"), ("d3", "s3"), ("D", "s4"), ("B", "s5")]
    hallways += [("B", "k"), ("k", "E"), ("k", "r1"), ("r1", "r2"), ("r2", "r3"), ("r3", "r1")]
    return HallwayMap.from_records(points, hallways)


def test_door_stubs_bends_and_a_room_give_the_thresholds_of_the_clean_map() -> None:
    clean = HallwayMap.from_records(*CLEAN)
    cluttered = with_clutter(*CLEAN)
    assert cluttered.hallway_lengths_m().min() < 3.0
    assert np.degrees(cluttered.smallest_turn_rad()) < 15.0  # stub s5
    assert turn_threshold_rad(cluttered) == pytest.approx(turn_threshold_rad(clean))
    assert merge_length_m(cluttered) == pytest.approx(merge_length_m(clean))
    assert (turn_threshold_rad(clean), merge_length_m(clean)) == (pytest.approx(np.pi / 4), 6.0)


def test_a_map_with_45_degree_hallways_still_gets_the_lowest_threshold() -> None:
    # a loop with one diagonal corridor leaving another at 45 degrees (as on the office map)
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 20, 0), ("C", 40, 0), ("D", 40, 20), ("E", 0, 20)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "E"), ("E", "A"), ("B", "D")],
    )
    assert turn_threshold_rad(hmap) == 0.4


def test_a_short_chamfer_between_corridors_is_a_real_45_degree_turn() -> None:
    # the intel map's north-east corner: a 6 m diagonal between two corridors
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 15, 0), ("C", 19.5, -4.5), ("D", 19.5, -19.5), ("E", 0, -19.5)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "E"), ("E", "A")],
    )
    assert turn_threshold_rad(hmap) == 0.4
    assert merge_length_m(hmap) == pytest.approx(0.3 * np.hypot(4.5, 4.5))


def test_a_long_dead_end_corridor_is_a_corridor_and_a_short_one_a_stub() -> None:
    def comb(tooth_m: float) -> HallwayMap:
        return HallwayMap.from_records(
            [("A", 0, 0), ("B", 20, 0), ("C", 40, 0), ("T", 20 + tooth_m, tooth_m)],
            [("A", "B"), ("B", "C"), ("B", "T")],
        )

    assert turn_threshold_rad(comb(12.0)) == 0.4  # a 17 m corridor off at 45 degrees
    assert turn_threshold_rad(comb(3.0)) == 0.8  # a 4 m door stub: no turn at all


@pytest.mark.parametrize("tolerance_deg", [5.0, 10.0, 20.0])
def test_the_thresholds_equal_the_hallway_rule_on_a_plain_grid(tolerance_deg: float) -> None:
    xy = [(f"{r}{c}", 10.0 * c, 8.0 * r) for r in range(3) for c in range(4)]
    lines = [(f"{r}{c}", f"{r}{c + 1}") for r in range(3) for c in range(3)]
    lines += [(f"{r}{c}", f"{r + 1}{c}") for r in range(2) for c in range(4)]
    hmap = HallwayMap.from_records(xy, lines)
    assert turn_threshold_rad(hmap, straight_tolerance_deg=tolerance_deg) == pytest.approx(
        np.pi / 4
    )
    assert merge_length_m(hmap, straight_tolerance_deg=tolerance_deg) == pytest.approx(2.4)


def test_a_dead_end_corridor_at_45_degrees_lowers_the_turn_threshold() -> None:
    # a 20 m loop with a 15 m dead-end corridor leaving B at 45 degrees: the turn into it
    # is a real turn, though its piece ends in a dead end, not at another meeting
    c = np.sqrt(0.5)
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 20, 0), ("C", 20, 20), ("D", 0, 20), ("E", 20 + 15 * c, -15 * c)],
        [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A"), ("B", "E")],
    )
    assert turn_threshold_rad(hmap) == 0.4
    assert merge_length_m(hmap) == 6.0  # its dead end does not bound the merge length
