from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hallsnap import OdometryError
from hallsnap.evaluate import Evaluation, evaluate, interpolate_positions
from hallsnap.io import read_poses

DATA = Path(__file__).parent / "data" / "aces"


def line_path(n: int = 11) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 10.0, n)
    return t, t.copy(), np.zeros(n)


def test_a_path_on_the_truth_has_no_error() -> None:
    t, x, y = line_path()
    gt_t = np.array([0.0, 2.5, 7.25, 10.0])
    ev = evaluate(t, x, y, gt_t, gt_t, np.zeros(4))
    np.testing.assert_allclose(ev.error_m, 0, atol=1e-12)
    assert (ev.coverage, ev.within_2m, ev.within_5m, ev.within_max) == (1.0, 1.0, 1.0, 1.0)
    assert ev.median_m == pytest.approx(0)
    assert ev.p90_m == pytest.approx(0)


def test_errors_and_their_statistics() -> None:
    t, x, y = line_path()
    gt_t = np.arange(10.0) + 0.5
    offsets = np.arange(10.0)  # 0..9 m to the side
    ev = evaluate(t, x, y, gt_t, gt_t, offsets, max_error_m=3.0)
    np.testing.assert_allclose(ev.error_m, offsets, atol=1e-12)
    assert ev.median_m == pytest.approx(4.5)
    assert ev.p90_m == pytest.approx(8.1)
    assert (ev.within_2m, ev.within_5m, ev.within_max) == (0.3, 0.6, 0.4)
    assert ev.as_dict()["covered"] == 10


def test_truth_outside_the_path_counts_against_coverage() -> None:
    t, x, y = line_path()
    gt_t = np.array([-1.0, 5.0, 11.0, 12.0])
    ev = evaluate(t, x, y, gt_t, gt_t, np.zeros(4))
    assert ev.coverage == 0.25
    assert ev.within_2m == 0.25  # fractions are of all the ground truth
    assert ev.median_m == pytest.approx(0)
    assert np.isnan(ev.error_m[[0, 2, 3]]).all()


def test_no_interpolation_across_a_break() -> None:
    t, x, y = line_path()
    x[5] = np.nan  # no position at t = 5
    at = np.array([4.0, 4.5, 5.0, 5.5, 6.0])
    px, _ = interpolate_positions(t, x, y, at)
    assert px[0] == 4.0
    assert px[4] == 6.0
    assert np.isnan(px[1:4]).all()


def test_equal_times_use_the_later_sample() -> None:
    t = np.array([0.0, 1.0, 1.0, 2.0])
    x = np.array([0.0, 1.0, 3.0, 4.0])
    px, _ = interpolate_positions(t, x, np.zeros(4), np.array([1.0, 1.5, 2.0]))
    assert px.tolist() == [3.0, 3.5, 4.0]


def test_a_path_with_no_position_anywhere() -> None:
    t, x, y = line_path()
    ev = evaluate(t, np.full_like(x, np.nan), y, [1.0, 2.0], [1.0, 2.0], [0.0, 0.0])
    assert ev.coverage == 0
    assert np.isnan(ev.median_m)
    assert ev.within_max == 0


def test_inputs_are_not_changed_and_the_result_is_read_only() -> None:
    t, x, y = line_path()
    gt = np.array([1.0, 2.0])
    ev = evaluate(t, x, y, gt, gt, np.zeros(2))
    assert t.flags.writeable
    assert gt.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        ev.error_m[0] = 1.0


@given(st.lists(st.floats(-20, 20), min_size=1, max_size=30), st.floats(0.1, 10))
@settings(max_examples=60, deadline=None)
def test_fractions_are_ordered(offsets: list[float], max_error: float) -> None:
    t, x, y = line_path()
    gt_t = np.linspace(-2, 12, len(offsets))
    ev = evaluate(t, x, y, gt_t, gt_t, np.array(offsets), max_error_m=max_error)
    assert 0 <= ev.within_2m <= ev.within_5m <= ev.coverage <= 1
    assert ev.within_max <= ev.coverage


def test_real_ground_truth_against_itself() -> None:
    gt = read_poses(DATA / "groundtruth.csv")
    ev = evaluate(gt.t, gt.x, gt.y, gt.t, gt.x, gt.y)
    assert isinstance(ev, Evaluation)
    assert len(ev) == 440
    assert ev.within_2m == 1.0
    assert ev.median_m == 0.0


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (
            ([0, 1], [0, 1], [0]),
            {},
            r"path: expected t, x, y of one 1-D shape, got \(2,\), \(2,\), \(1,\)",
        ),
        (([0], [0], [0]), {}, r"path: expected at least 2 samples, got 1"),
        (([0, np.nan], [0, 1], [0, 0]), {}, r"path sample 1: expected a finite time, got nan"),
        (
            ([0, 2, 1], [0, 1, 2], [0, 0, 0]),
            {},
            r"path sample 2: time goes backwards: t = 1 after 2",
        ),
        (([0, 1], [0, 1], [0, 0]), {"max_error_m": 0.0}, r"max_error_m: expected a positive"),
    ],
)
def test_bad_paths_are_refused(args: tuple, kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(OdometryError, match=message):
        evaluate(*args, [0.5], [0.0], [0.0], **kwargs)


def test_bad_ground_truth_is_refused() -> None:
    t, x, y = line_path()
    with pytest.raises(OdometryError, match=r"ground truth: expected at least 1 sample, got none"):
        evaluate(t, x, y, [], [], [])
    with pytest.raises(OdometryError, match=r"ground truth sample 1: expected finite t, x, y"):
        evaluate(t, x, y, [1.0, 2.0], [0.0, np.nan], [0.0, 0.0])
