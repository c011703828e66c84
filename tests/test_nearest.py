"""The nearest map point by raster (hallsnap.nearest)."""

from __future__ import annotations

import numpy as np

from hallsnap.nearest import NearestPoint


def test_the_raster_finds_the_nearest_point_to_within_two_cell_diagonals() -> None:
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 50, (300, 2))
    near = NearestPoint.of(points)
    queries = rng.uniform(-20, 70, (2000, 2))  # beyond the raster too
    found, distance = near(queries)
    exact = np.hypot(*(queries[:, None, :] - points[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    assert np.allclose(distance, np.hypot(*(points[found] - queries).T))
    inside = np.all((queries > -10) & (queries < 60), axis=1)
    assert np.all(distance[inside] <= exact[inside] + 2 * np.sqrt(2) * near.cell_m + 1e-9)


def test_of_points_sharing_a_cell_the_nearest_its_centre_is_kept() -> None:
    # the raster starts 10 m below the points: (0, 0) is a cell corner, (0.125, 0.125) its centre
    for order in ([0, 1, 2], [1, 0, 2]):
        points = np.array([[0.12, 0.12], [0.01, 0.01], [10.0, 0.0]])[order]
        point, _ = NearestPoint.of(points)(np.array([[0.05, 0.05]]))
        assert points[point[0]].tolist() == [0.12, 0.12]
