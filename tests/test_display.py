from __future__ import annotations

import numpy as np
import pytest

from hallsnap.display import MAX_LINE_POINTS, thin_line


def _wander(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    theta = np.cumsum(rng.normal(0.0, 0.02, n))
    return np.cumsum(0.05 * np.cos(theta)), np.cumsum(0.05 * np.sin(theta))


def _distance_to_polyline(px: np.ndarray, py: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Farthest distance of the points (px, py) from the polyline through (x, y)."""
    ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
    dx, dy = bx - ax, by - ay
    length2 = np.maximum(dx * dx + dy * dy, 1e-18)
    along = np.clip(((px[:, None] - ax) * dx + (py[:, None] - ay) * dy) / length2, 0, 1)
    d = np.hypot(px[:, None] - ax - along * dx, py[:, None] - ay - along * dy)
    return float(d.min(axis=1).max())


def test_a_straight_corridor_keeps_its_ends_and_the_even_samples() -> None:
    x = np.linspace(0.0, 100.0, 50_001)
    keep = thin_line(x, np.zeros_like(x), even_points=11)
    assert keep.tolist() == list(range(0, 50_001, 5000))


def test_the_kept_samples_stay_within_the_shape_tolerance() -> None:
    x, y = _wander(20_000, 3)
    keep = thin_line(x, y, even_points=0)
    extent = max(np.ptp(x), np.ptp(y))
    assert keep.size < x.size / 5
    assert _distance_to_polyline(x[::7], y[::7], x[keep], y[keep]) <= extent / 5000 + 1e-9


def test_two_million_samples_become_at_most_the_budget() -> None:
    x, y = _wander(2_000_000, 4)
    keep = thin_line(x, y)
    assert keep.size <= MAX_LINE_POINTS + 4_000
    assert keep[0] == 0
    assert keep[-1] == x.size - 1
    assert np.all(np.diff(keep) > 0)


def test_breaks_and_the_ends_of_stretches_without_a_position_are_kept() -> None:
    x = np.linspace(0.0, 10.0, 1001)
    y = np.zeros_like(x)
    x[400:500] = np.nan
    keep = thin_line(x, y, breaks=np.array([250]), even_points=0)
    assert keep.tolist() == [0, 250, 399, 400, 500, 1000]  # 400: the line breaks there


@pytest.mark.parametrize("even_points", [0, 4, 4_000])
def test_a_line_drawn_through_the_samples_kept_breaks_where_there_is_no_position(
    even_points: int,
) -> None:
    x, y = _wander(20_000, 5)
    for a, b in ((3_000, 3_040), (9_000, 12_000), (15_000, 15_001)):
        x[a:b] = np.nan
    keep = thin_line(x, y, even_points=even_points)
    for a, b in ((3_000, 3_040), (9_000, 12_000), (15_000, 15_001)):
        assert np.any((keep >= a) & (keep < b)), (a, b)  # a NaN kept: the line breaks


@pytest.mark.parametrize("n", [0, 1, 2])
def test_tiny_lines(n: int) -> None:
    x = np.arange(float(n))
    assert thin_line(x, x).tolist() == list(range(n))
