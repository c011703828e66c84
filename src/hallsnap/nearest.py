"""The map point nearest any position, looked up in a raster of the map's area.

For the landings of :mod:`hallsnap.search.excursions`: tens of thousands of positions per
segment, against a map of hundreds to thousands of points.  A raster of the map's area
(0.25 m cells, coarser for a large map) holds the point nearest each cell, found by a
Euclidean distance transform (:func:`scipy.ndimage.distance_transform_edt`), so that a
lookup is an index.

Examples
--------
>>> import numpy as np
>>> near = NearestPoint.of(np.array([[0.0, 0.0], [10.0, 0.0]]))
>>> point, distance = near(np.array([[3.0, 4.0], [9.0, 0.0]]))
>>> point.tolist(), distance.round(3).tolist()
([0, 1], [5.0, 1.0])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

__all__ = ["NearestPoint"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

RASTER_CELL_M = 0.25  # the raster's resolution ...
RASTER_CELLS = 4_000_000  # ... coarsened so that it has at most this many cells
RASTER_MARGIN_M = 10.0  # ... around the map's points


@dataclass(frozen=True, slots=True, eq=False)
class NearestPoint:
    """The map point nearest any position, looked up in a raster of the map's area."""

    low: FloatArray
    cell_m: float
    point: IntArray  # (nx, ny): the point nearest each cell
    xy_m: FloatArray

    @classmethod
    def of(cls, xy_m: FloatArray) -> NearestPoint:
        """The raster of the points ``xy_m`` (shape (n, 2)), 10 m beyond them all round."""
        low = xy_m.min(axis=0) - RASTER_MARGIN_M
        size = xy_m.max(axis=0) + RASTER_MARGIN_M - low
        cell = max(RASTER_CELL_M, float(np.sqrt(np.prod(size) / RASTER_CELLS)))
        shape = np.maximum(np.ceil(size / cell).astype(np.int64), 1)
        ij = np.minimum(((xy_m - low) / cell).astype(np.int64), shape - 1)
        seed = np.full(tuple(shape), -1, dtype=np.int64)
        off_centre = np.hypot(*(xy_m - low - (ij + 0.5) * cell).T)
        last_wins = np.argsort(-off_centre, kind="stable")  # in a shared cell, the nearest
        seed[ij[last_wins, 0], ij[last_wins, 1]] = last_wins
        near = ndimage.distance_transform_edt(
            seed < 0, return_distances=False, return_indices=True
        )
        return cls(low, cell, seed[near[0], near[1]], xy_m)

    def __call__(self, xy: FloatArray) -> tuple[IntArray, FloatArray]:
        """The point nearest each of ``xy``, and its distance.

        Looked up by the raster cell ``xy`` is in, so it may be farther than the nearest
        point by up to two cell diagonals (0.7 m with 0.25 m cells; 0.5 m seen on the
        fr079 map); of points sharing a cell, the one nearest its centre.
        """
        shape = np.array(self.point.shape)
        ij = np.clip(np.floor((xy - self.low) / self.cell_m).astype(np.int64), 0, shape - 1)
        point = self.point[ij[:, 0], ij[:, 1]]
        return point, np.hypot(*(self.xy_m[point] - xy).T)
