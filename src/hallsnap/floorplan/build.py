"""Hallway maps from marked points and a floor plan (paper, section 4.1).

"Hallways can be identified by connecting all hallway intersection points that do not
violate a map constraint."  :func:`build_map` joins every pair of marked points whose
straight line of sight keeps ``clearance_m`` from walls (or from occupied and unknown
cells of an occupancy grid), then keeps only *adjacent* pairs: a pair is dropped when a
third point lies on the line between them (within ``collinear_tol_m``) and sees both,
because the hallway is then the union of the two shorter, collinear ones.

Near its two ends a line of sight needs less room: within ``clearance_m`` of an end
it must keep only as far from walls as it is from that end, so a dead end marked close
to the end wall of a corridor still connects.

Examples
--------
>>> import numpy as np
>>> from hallsnap.floorplan.points import MarkedPoint
>>> from hallsnap.floorplan.walls import Walls
>>> walls = Walls(np.array([[[0.0, 1.0], [20.0, 1.0]], [[0.0, -1.0], [20.0, -1.0]]]), ())
>>> pts = [MarkedPoint("A", 0, 0), MarkedPoint("B", 10, 0), MarkedPoint("C", 20, 0)]
>>> hmap = build_map(pts, walls)
>>> sorted((hmap.ids[a], hmap.ids[b]) for a, b in hmap.hallways.tolist())
[('A', 'B'), ('B', 'C')]
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

from hallsnap.floorplan.errors import FloorPlanError, PointInWallError
from hallsnap.floorplan.occupancy import OccupancyGrid
from hallsnap.floorplan.points import MarkedPoint
from hallsnap.floorplan.walls import Walls
from hallsnap.map import HallwayMap

__all__ = ["Obstacle", "build_map", "visible_pairs"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Obstacle = OccupancyGrid | Walls
WALL_TOUCH_M = 0.01  # a point this close to a wall line is on the wall


def build_map(
    points: Sequence[MarkedPoint],
    obstacle: Obstacle,
    *,
    clearance_m: float = 0.3,
    hole_m2: float = 1.0,
    collinear_tol_m: float = 0.5,
    name: str = "",
) -> HallwayMap:
    """Join marked points by straight hallways that respect the floor plan.

    Parameters
    ----------
    points : sequence of MarkedPoint
        The intersection points, unique ids.
    obstacle : OccupancyGrid or Walls
        What a hallway may not cross: walls, or occupied and unknown grid cells.
    clearance_m : float, keyword-only
        Room a line of sight keeps from walls on either side.
    hole_m2 : float, keyword-only
        Grids only: islands of occupied or unknown cells of at most this area (m²) inside
        free space are clutter (people, furniture, noise) and do not block sight; see
        :meth:`OccupancyGrid.with_small_holes_filled`.
    collinear_tol_m : float, keyword-only
        A point this close to the line between two others splits it.
    name : str, keyword-only
        The map's name.

    Returns
    -------
    HallwayMap
        Every marked point, joined by the adjacent visible pairs.

    Raises
    ------
    PointInWallError
        A point lies inside a wall or an occupied (or unknown, or off-grid) cell.
    FloorPlanError
        Fewer than two points, a negative clearance, or no two points see each other.

    Examples
    --------
    >>> import numpy as np
    >>> from hallsnap.floorplan.occupancy import OccupancyGrid
    >>> free = np.zeros((5, 30), bool); free[1:4, :] = True
    >>> grid = OccupancyGrid(~free, free, 0.5, (0.0, 0.0, 0.0))
    >>> pts = [MarkedPoint("A", 1.0, 1.25), MarkedPoint("B", 14.0, 1.25)]
    >>> build_map(pts, grid, clearance_m=0.2).hallways.tolist()
    [[0, 1]]
    """
    if len(points) < 2:
        raise FloorPlanError(f"points: expected at least two, got {len(points)}")
    if not clearance_m >= 0:
        raise FloorPlanError(f"clearance_m: expected a non-negative number, got {clearance_m}")
    xy = np.array([(p.x_m, p.y_m) for p in points], dtype=np.float64)
    ids = [p.id for p in points]
    if isinstance(obstacle, OccupancyGrid):
        obstacle = obstacle.with_small_holes_filled(hole_m2)
    sees = visible_pairs(xy, obstacle, clearance_m=clearance_m, ids=ids)
    pairs = _adjacent(xy, sees, collinear_tol_m)
    if not pairs:
        raise FloorPlanError(
            f"no two of the {len(points)} points see each other with {clearance_m} m clearance"
        )
    logger.info(
        "%d points, %d visible pairs, %d hallways", len(points), sees.sum() // 2, len(pairs)
    )
    rows = [(p.id, p.x_m, p.y_m) for p in points]
    return HallwayMap.from_records(rows, [(ids[i], ids[j]) for i, j in pairs], name=name)


def visible_pairs(
    xy_m: FloatArray,
    obstacle: Obstacle,
    *,
    clearance_m: float = 0.3,
    ids: Sequence[str] | None = None,
) -> BoolArray:
    """Which points see each other: a symmetric boolean matrix, shape (n, n).

    Raises
    ------
    PointInWallError
        A point lies inside a wall or a blocked cell (named by ``ids`` if given).
    """
    names = list(ids) if ids is not None else [str(k) for k in range(len(xy_m))]
    if isinstance(obstacle, OccupancyGrid):
        test = _grid_sight(obstacle, xy_m, names, clearance_m)
    else:
        test = _wall_sight(obstacle, xy_m, names, clearance_m)
    n = len(xy_m)
    sees = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(i + 1, n):
            sees[i, j] = sees[j, i] = test(i, j)
    return sees


def _grid_sight(
    grid: OccupancyGrid, xy: FloatArray, ids: list[str], clearance_m: float
) -> Callable[[int, int], bool]:
    res = grid.resolution_m
    # distance from each cell centre to the nearest blocked cell's edge (0 inside one)
    room = ndimage.distance_transform_edt(grid.free) * res - res / 2
    room = np.where(grid.free, room, -1.0)
    rows, cols = grid.world_to_pixel(xy)
    on = grid.contains(rows, cols)
    for k in range(len(xy)):
        if not on[k] or room[rows[k], cols[k]] < 0:
            where = "off the grid" if not on[k] else "inside an occupied or unknown cell"
            raise PointInWallError(
                f"point {ids[k]!r} at ({xy[k, 0]:.2f}, {xy[k, 1]:.2f}) is {where}"
            )

    def sees(i: int, j: int) -> bool:
        length = float(np.hypot(*(xy[j] - xy[i])))
        t = np.linspace(0.0, length, max(2, int(np.ceil(length / (res / 2))) + 1))
        pts = xy[i] + (xy[j] - xy[i]) * (t / max(length, 1e-12))[:, None]
        r, c = grid.world_to_pixel(pts)
        if not grid.contains(r, c).all():
            return False
        need = np.minimum(clearance_m, np.minimum(t, length - t))
        return bool((room[r, c] >= need - 1e-9).all() and (room[r, c] >= 0).all())

    return sees


def _wall_sight(
    walls: Walls, xy: FloatArray, ids: list[str], clearance_m: float
) -> Callable[[int, int], bool]:
    for k in range(len(xy)):
        if walls.inside(xy[k]) or walls.distance_to_segment(xy[k], xy[k]) < WALL_TOUCH_M:
            raise PointInWallError(
                f"point {ids[k]!r} at ({xy[k, 0]:.2f}, {xy[k, 1]:.2f}) is inside a wall"
            )

    def sees(i: int, j: int) -> bool:
        a, b = xy[i], xy[j]
        length = float(np.hypot(*(b - a)))
        if walls.distance_to_segment(a, b) < WALL_TOUCH_M:
            return False
        if length <= 2 * clearance_m:
            return True
        u = (b - a) / length
        inner = walls.distance_to_segment(a + u * clearance_m, b - u * clearance_m)
        return inner >= clearance_m

    return sees


def _adjacent(xy: FloatArray, sees: BoolArray, tol_m: float) -> list[tuple[int, int]]:
    """The visible pairs that are not the union of collinear shorter visible pairs."""
    i, j = np.nonzero(np.triu(sees, k=1))
    return [
        (a, b)
        for a, b in zip(i.tolist(), j.tolist(), strict=True)
        if not _split(xy, sees, a, b, tol_m)
    ]


def _split(xy: FloatArray, sees: BoolArray, i: int, j: int, tol_m: float) -> bool:
    d = xy[j] - xy[i]
    length = float(np.hypot(*d))
    rel = xy - xy[i]
    along = rel @ d / length
    across = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / length
    between = (along > 0) & (along < length) & (across <= tol_m) & sees[i] & sees[j]
    between[[i, j]] = False
    return bool(between.any())
