"""The built-in metrics (hallsnap.search.metrics)."""

from __future__ import annotations

import numpy as np
import pytest

from hallsnap import HallwayMap, Segment, snap, start_at_node
from hallsnap.search.metrics import U_TURN_COST, gaussian_cost, relative_similarity


def test_the_gaussian_cost_charges_a_prior_cost_for_turning_back() -> None:
    # the same rotation error (0.1 rad) into a right turn and into a U-turn
    turn = gaussian_cost(10.0, -np.pi / 2 + 0.1, 10.0, -np.pi / 2)
    back = gaussian_cost(10.0, np.pi - 0.1, 10.0, np.pi)
    assert float(back - turn) == pytest.approx(U_TURN_COST)
    assert float(gaussian_cost(10.0, -np.pi + 0.1, 10.0, -np.pi)) == pytest.approx(float(back))


def test_the_papers_metric_has_no_prior_on_u_turns() -> None:
    turn = relative_similarity(10.0, -np.pi / 2 + 0.1, 10.0, -np.pi / 2)
    back = relative_similarity(10.0, np.pi - 0.1, 10.0, np.pi)
    assert float(back) == pytest.approx(float(turn))


# a corridor A-B-C with a side hallway B-D; the device goes A > B > D and reads the turn
# into B-D as 138 degrees: 48 degrees from the right turn it made, 42 from turning back
T_MAP = HallwayMap.from_records(
    [("A", 0, 0), ("B", 10, 0), ("C", 20, 0), ("D", 10, -10)],
    [("A", "B"), ("B", "C"), ("B", "D")],
)


def test_a_turn_read_halfway_to_a_u_turn_is_taken_as_the_turn() -> None:
    segs = [Segment(0, 10.0, 0.0, 0, 1, 0, 1), Segment(1, 10.0, -3 * np.pi / 4 - 0.05, 1, 2, 1, 2)]
    start = start_at_node(T_MAP, "A", 0.0)
    found = snap(T_MAP, segs, start, method="global", metric="gaussian")
    assert [T_MAP.ids[i] for i in found.intersections] == ["A", "B", "D"]
    paper = snap(T_MAP, segs, start, method="global", metric="relative")
    assert [T_MAP.ids[i] for i in paper.intersections] == ["A", "B", "A"]


def test_a_clear_u_turn_is_still_a_u_turn() -> None:
    segs = [Segment(0, 10.0, 0.0, 0, 1, 0, 1), Segment(1, 10.0, np.radians(172.0), 1, 2, 1, 2)]
    found = snap(T_MAP, segs, start_at_node(T_MAP, "A", 0.0), method="global", metric="gaussian")
    assert [T_MAP.ids[i] for i in found.intersections] == ["A", "B", "A"]


def test_the_gaussian_cost_charges_a_longer_run_its_wider_spread() -> None:
    # 15 % of hM: a run 20 % too long is 1.11 of its spreads off, and log(12 / 10) wider
    assert gaussian_cost(10.0, 0.0, 12.0, 0.0) == pytest.approx(0.5 * (2 / 1.8) ** 2 + np.log(1.2))
    # a shorter run is not credited with its narrower spread: no cost is below 0
    assert gaussian_cost(10.0, 0.0, 9.8, 0.0) == pytest.approx(0.5 * (0.2 / 1.47) ** 2)
    lengths = np.linspace(0.05, 40.0, 400)
    assert gaussian_cost(10.0, 0.3, lengths, 0.3).min() >= 0.0
    assert gaussian_cost(0.01, 0.0, 0.01, 0.0) == 0.0


def test_an_open_end_does_not_stop_short_at_a_node() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 2.9, 0), ("C", 8, 0)], [("A", "B"), ("B", "C")]
    )
    found = snap(
        hmap, [Segment(0, 3.0, 0.0, 0, 10, 0.0, 1.0)], start_at_node(hmap, "A", 0.0), open_end=True
    )
    assert [hmap.ids[i] for i in found.intersections] == ["A", "B", "C"]
