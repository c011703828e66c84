"""Small geometric helpers shared by the core: angle wrapping.

Angles are radians, counter-clockwise positive, heading 0 along +x, wrapped to (-pi, pi].
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["wrap_angle"]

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
