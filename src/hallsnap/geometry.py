"""Small geometric helpers shared by the core: angle wrapping, points onto segments.

Angles are radians, counter-clockwise positive, heading 0 along +x, wrapped to (-pi, pi].
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["nearest_on_segments", "wrap_angle"]

T = TypeVar("T", float, NDArray[np.float64])


def wrap_angle(angle_rad: T) -> T:
    """Wrap angles to (-pi, pi].

    Examples
    --------
    >>> import numpy as np
    >>> wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi / 2])).round(4).tolist()
    [3.1416, 3.1416, -1.5708]
    """
    return np.pi - np.mod(np.pi - angle_rad, 2 * np.pi)  # type: ignore[no-any-return]


def nearest_on_segments(
    points_xy_m: NDArray[np.float64], a_xy_m: NDArray[np.float64], b_xy_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The nearest point of segment ``a``-``b`` to each point, and its distance.

    The arrays broadcast against each other over all but their last axis (of size 2):
    points of shape (n, 1, 2) against segments of shape (m, 2) give (n, m) distances.

    Returns
    -------
    distance_m : ndarray, the broadcast shape without its last axis
    nearest_xy_m : ndarray, the broadcast shape

    Examples
    --------
    >>> import numpy as np
    >>> d, p = nearest_on_segments(np.array([[5.0, 3.0], [-4.0, 3.0]]),
    ...                            np.array([0.0, 0.0]), np.array([10.0, 0.0]))
    >>> d.tolist(), p.tolist()
    ([3.0, 5.0], [[5.0, 0.0], [0.0, 0.0]])
    """
    d = b_xy_m - a_xy_m
    t = ((points_xy_m - a_xy_m) * d).sum(axis=-1) / np.maximum((d * d).sum(axis=-1), 1e-300)
    nearest = a_xy_m + np.clip(t, 0.0, 1.0)[..., None] * d
    gap = points_xy_m - nearest
    return np.hypot(gap[..., 0], gap[..., 1]), nearest
