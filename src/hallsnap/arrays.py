"""Index helpers shared by the core (no hallway or odometry meaning of their own).

Examples
--------
>>> import numpy as np
>>> concat_ranges(np.array([5, 0]), np.array([2, 3])).tolist()
[5, 6, 0, 1, 2]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["concat_ranges"]


def concat_ranges(starts: NDArray[np.int64], counts: NDArray[np.int64]) -> NDArray[np.int64]:
    """``starts[i], ..., starts[i] + counts[i] - 1`` for every ``i``, concatenated.

    The same as ``concatenate([arange(s, s + c) for s, c in zip(starts, counts)])``,
    without the Python loop.
    """
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    shift = np.repeat(np.asarray(starts, dtype=np.int64) - (np.cumsum(counts) - counts), counts)
    return np.asarray(np.arange(total, dtype=np.int64) + shift, dtype=np.int64)
