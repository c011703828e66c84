from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hallsnap import Odometry, OdometryError


def test_dead_reckoning_turns_then_moves() -> None:
    odo = Odometry([0, 1, 2, 3], [0, 2, 0, 3], [0, 0, np.pi / 2, 0])
    x, y, theta = odo.dead_reckon(1.0, 1.0, 0.0)
    np.testing.assert_allclose(x, [1, 3, 3, 3], atol=1e-12)
    np.testing.assert_allclose(y, [1, 1, 1, 4], atol=1e-12)
    assert theta[-1] == pytest.approx(np.pi / 2)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.3, 0.3)), min_size=2, max_size=60))
def test_poses_to_increments_and_back(steps: list[tuple[float, float]]) -> None:
    # poses that move along their mean heading (no sideways slip) round-trip exactly
    dm = np.array([0.0] + [s[0] for s in steps[1:]])
    dr = np.array([0.0] + [s[1] for s in steps[1:]])
    t = np.arange(dm.size, dtype=float)
    x, y, theta = Odometry(t, dm, dr).dead_reckon(2.0, -1.0, 0.3)
    back = Odometry.from_poses(t, x, y, theta)
    np.testing.assert_allclose(back.dm, dm, atol=1e-9)
    np.testing.assert_allclose(back.dr, dr, atol=1e-9)


def test_reversing_gives_negative_motion() -> None:
    odo = Odometry.from_poses([0, 1, 2], [0, 1, 0.5], [0, 0, 0], [0, 0, 0])
    assert odo.dm.tolist() == [0.0, 1.0, -0.5]


def test_heading_change_is_wrapped() -> None:
    odo = Odometry.from_poses([0, 1], [0, 0], [0, 0], [3.1, -3.1])
    assert odo.dr[1] == pytest.approx(2 * np.pi - 6.2)


@pytest.mark.parametrize(
    ("t", "dm", "dr", "message"),
    [
        ([0], [0], [0], "at least 2 odometry samples"),
        ([0, 1], [0], [0, 0], "equal length"),
        ([0, 1, 0.5], [0, 0, 0], [0, 0, 0], r"sample 2: time goes backwards"),
        ([0, 1], [0, np.nan], [0, 0], "sample 1: dm is nan"),
        ([0, 1], [0, 0], [np.inf, 0], "sample 0: dr is inf"),
        ([[0, 1]], [0, 0], [0, 0], "expected a 1-D array"),
    ],
)
def test_bad_odometry_is_refused(t: list, dm: list, dr: list, message: str) -> None:
    with pytest.raises(OdometryError, match=message):
        Odometry(t, dm, dr)


def test_arrays_are_copied_and_read_only() -> None:
    dm = np.array([0.0, 1.0])
    odo = Odometry([0, 1], dm, [0, 0])
    dm[1] = 5.0
    assert odo.dm[1] == 1.0
    assert not odo.dm.flags.writeable


def test_dead_reckoning_is_the_midpoint_rule_to_the_last_bit() -> None:
    rng = np.random.default_rng(5)
    dm, dr = rng.normal(0.05, 0.02, 1000), rng.normal(0, 0.03, 1000)
    x, y, theta = Odometry(np.arange(1000.0), dm, dr).dead_reckon(2.0, -1.0, 0.3)
    want = 0.3 + np.cumsum(dr)
    mid = want - dr / 2
    assert np.array_equal(theta, want)
    assert np.array_equal(x, 2.0 + np.cumsum(dm * np.cos(mid)))
    assert np.array_equal(y, -1.0 + np.cumsum(dm * np.sin(mid)))
