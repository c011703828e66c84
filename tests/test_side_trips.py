from __future__ import annotations

import numpy as np
import pytest

from hallsnap import HallwayMap, Odometry, Segment, SnapError, place_samples, snap, start_at_node

# a 20 m corridor A-C with a side hallway at B, 10 m along, going 10 m south
T_MAP = HallwayMap.from_records(
    [("A", 0, 0), ("B", 10, 0), ("C", 20, 0), ("D", 10, -10)],
    [("A", "B"), ("B", "C"), ("B", "D")],
)


def log(legs: list[tuple[float, float]], step_m: float = 0.1) -> Odometry:
    """Turn by each leg's angle (rad, in place), then drive its length (m) in steps."""
    dm: list[float] = [0.0]
    dr: list[float] = [0.0]
    for turn, length in legs:
        dm.append(0.0)
        dr.append(turn)
        n = round(length / step_m)
        dm.extend([length / n] * n)
        dr.extend([0.0] * n)
    return Odometry(np.arange(len(dm), dtype=float) / 10, np.array(dm), np.array(dr))


def placed(odo: Odometry, **kwargs: float) -> tuple[np.ndarray, np.ndarray]:
    whole = Segment(0, float(odo.dm.sum()), 0.0, 0, len(odo), 0.0, float(odo.t[-1]))
    result = snap(T_MAP, [whole], start_at_node(T_MAP, "A", 0.0))
    path = place_samples(T_MAP, odo, result, **kwargs)
    return path.x, path.y


def test_a_drive_into_a_side_hallway_and_back_is_placed_on_it() -> None:
    q = np.pi / 2
    odo = log([(0.0, 10.0), (-q, 3.0), (np.pi, 3.0), (-q, 10.0)])
    x, y = placed(odo)
    assert y.min() == pytest.approx(-3.0)
    assert np.all(x[y < -1e-9] == pytest.approx(10.0))  # on B-D, not beside the corridor
    assert np.all(placed(odo, side_trip_m=np.inf)[1] == 0.0)


def test_a_trip_shallower_than_side_trip_m_stays_on_the_run() -> None:
    q = np.pi / 2
    odo = log([(0.0, 10.0), (-q, 0.8), (np.pi, 0.8), (-q, 10.0)])
    assert np.all(placed(odo)[1] == 0.0)
    assert placed(odo, side_trip_m=0.5)[1].min() == pytest.approx(-0.8)


def test_a_slow_sideways_bow_of_the_dead_reckoning_is_drift_not_a_trip() -> None:
    # the heading drifts from +25 to -25 degrees along the corridor: the dead reckoning
    # bows 2 m to the side at B, but the device kept moving along the run
    n = 200
    dr = np.r_[np.radians(25.0), np.full(n, -np.radians(50.0) / n)]
    odo = Odometry(np.arange(n + 1) / 10, np.r_[0.0, np.full(n, 0.1)], dr)
    assert np.all(placed(odo)[1] == 0.0)


def test_a_trip_is_measured_from_where_the_dead_reckoning_drifted_to() -> None:
    # 30 degrees off for 3 m puts the dead reckoning 1.5 m left of the corridor until the
    # mirror leg at the end; the 3 m trip south at B reads 1.5 m off it, 3 m from the drift
    q, a = np.pi / 2, np.radians(30.0)
    legs = [(a, 3.0), (-a, 10 - 3 * np.cos(a)), (-q, 3.0), (np.pi, 3.0), (-q, 10 - 3 * np.cos(a))]
    odo = log([*legs, (-a, 3.0)])
    x, y = placed(odo)
    assert y.min() == pytest.approx(-3.0, abs=0.05)
    assert np.all(x[y < -1e-9] == pytest.approx(10.0))


def test_a_trip_nearer_its_run_than_any_side_hallway_stays_on_the_run() -> None:
    # 3 m north and back, 2 m before B (a room door, say): B-D is 3.6 m away, the run 3 m
    q = np.pi / 2
    odo = log([(0.0, 8.0), (q, 3.0), (np.pi, 3.0), (q, 12.0)])
    x, y = placed(odo)
    assert np.all(y == 0.0)
    assert np.count_nonzero(np.isclose(x, 8.0)) >= 60  # the trip's samples, out and back


def test_a_diagonal_across_the_run_is_not_a_trip() -> None:
    # 40 degrees off for half the corridor, then back: 4 m deep, but 20 m wide
    a = np.radians(40.0)
    odo = log([(-a, 10 / np.cos(a)), (2 * a, 10 / np.cos(a))])
    assert np.all(placed(odo)[1] == 0.0)


def test_side_trip_m_must_be_positive() -> None:
    with pytest.raises(SnapError, match="side_trip_m"):
        placed(log([(0.0, 20.0)]), side_trip_m=0.0)
