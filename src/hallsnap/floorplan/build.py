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

import itertools
import logging
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

from hallsnap.arrays import concat_ranges
from hallsnap.floorplan.errors import FloorPlanError, PointInWallError
from hallsnap.floorplan.occupancy import OccupancyGrid
from hallsnap.floorplan.points import MarkedPoint
from hallsnap.floorplan.walls import Walls
from hallsnap.map import HallwayMap

__all__ = ["Obstacle", "build_map", "visible_pairs"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
Obstacle = OccupancyGrid | Walls
WALL_TOUCH_M = 0.01  # a point this close to a wall line is on the wall
MAX_POINTS = 300
"""Most points :func:`build_map` takes: it tests every pair's line of sight, ``n**2 / 2``
lines, and on a grid each line cell by cell.  A building's hand-marked or proposed
intersections are far fewer (the ACES floor: 70 proposed); 300 points on one corridor of
a 0.1 m grid, the worst case, take seconds."""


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
        Fewer than two points or more than :data:`MAX_POINTS`, a negative clearance, or no
        two points see each other.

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
    if len(points) > MAX_POINTS:
        raise FloorPlanError(
            f"points: expected at most {MAX_POINTS} (every pair's line of sight is tested), "
            f"got {len(points)}; build the map in parts"
        )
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

    Every pair is tested, in batches (vectorised; shapely's STRtree for walls).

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
    i, j = np.triu_indices(n, k=1)
    sees = np.zeros((n, n), dtype=bool)
    sees[i, j] = sees[j, i] = test(i.astype(np.int64), j.astype(np.int64))
    return sees


PairTest = Callable[[IntArray, IntArray], BoolArray]
SAMPLES_PER_BATCH = 4_000_000  # grid cells looked up at once: about 100 MB of temporaries


def _grid_sight(
    grid: OccupancyGrid, xy: FloatArray, ids: list[str], clearance_m: float
) -> PairTest:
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

    def sees(i: IntArray, j: IntArray) -> BoolArray:
        """Samples every half cell along each line, as ``np.linspace`` places them."""
        length = np.hypot(*(xy[j] - xy[i]).T)
        count = np.maximum(2, np.ceil(length / (res / 2)).astype(np.int64) + 1)
        out = np.empty(i.size, dtype=bool)
        for part in _batches(count, SAMPLES_PER_BATCH):
            out[part] = _sight_along(grid, room, xy, i[part], j[part], count[part], clearance_m)
        return out

    return sees


def _sight_along(
    grid: OccupancyGrid,
    room: FloatArray,
    xy: FloatArray,
    i: IntArray,
    j: IntArray,
    count: IntArray,
    clearance_m: float,
) -> BoolArray:
    """Whether each line ``i``-``j`` keeps its clearance at all of its ``count`` samples."""
    pair = np.repeat(np.arange(i.size), count)
    k = concat_ranges(np.zeros(i.size, dtype=np.int64), count)
    length = np.hypot(*(xy[j] - xy[i]).T)
    step = length / (count - 1)
    t = k * step[pair]
    last = np.cumsum(count) - 1
    t[last] = length
    d = xy[j] - xy[i]
    pts = xy[i][pair] + d[pair] * (t / np.maximum(length, 1e-12)[pair])[:, None]
    r, c = grid.world_to_pixel(pts)
    inside = grid.contains(r, c)
    here = room[np.clip(r, 0, grid.shape[0] - 1), np.clip(c, 0, grid.shape[1] - 1)]
    need = np.minimum(clearance_m, np.minimum(t, length[pair] - t))
    ok = inside & (here >= need - 1e-9) & (here >= 0)
    starts = np.cumsum(count) - count
    return np.asarray(np.logical_and.reduceat(ok, starts), dtype=bool)


def _batches(cost: IntArray, budget: int) -> list[slice]:
    """Consecutive slices of ``cost`` whose sums stay within ``budget`` (at least one each)."""
    edges = [0]
    total = np.cumsum(cost)
    while edges[-1] < cost.size:
        base = total[edges[-1] - 1] if edges[-1] else 0
        end = int(np.searchsorted(total, base + budget, side="right"))
        edges.append(max(end, edges[-1] + 1))
    return [slice(a, b) for a, b in itertools.pairwise(edges)]


def _wall_sight(walls: Walls, xy: FloatArray, ids: list[str], clearance_m: float) -> PairTest:
    for k in range(len(xy)):
        if walls.inside(xy[k]) or walls.distance_to_segment(xy[k], xy[k]) < WALL_TOUCH_M:
            raise PointInWallError(
                f"point {ids[k]!r} at ({xy[k, 0]:.2f}, {xy[k, 1]:.2f}) is inside a wall"
            )
    import shapely

    pieces = np.asarray(shapely.linestrings(walls.segments))
    tree = shapely.STRtree(pieces)

    def near_a_wall(a: FloatArray, b: FloatArray, distance_m: float) -> BoolArray:
        """Whether each segment ``a``-``b`` comes strictly closer than ``distance_m`` to a wall."""
        lines = np.asarray(shapely.linestrings(np.stack([a, b], axis=1)))
        line, wall = tree.query(lines, predicate="dwithin", distance=distance_m)
        close = shapely.distance(lines[line], pieces[wall]) < distance_m
        out = np.zeros(a.shape[0], dtype=bool)
        out[line[close]] = True
        return out

    def sees(i: IntArray, j: IntArray) -> BoolArray:
        a, b = xy[i], xy[j]
        length = np.hypot(*(b - a).T)
        ok = ~near_a_wall(a, b, WALL_TOUCH_M)
        far = ok & (length > 2 * clearance_m)
        u = (b[far] - a[far]) / length[far, None]
        ok[far] = ~near_a_wall(a[far] + u * clearance_m, b[far] - u * clearance_m, clearance_m)
        return ok

    return sees


PAIRS_BY_POINTS_PER_BATCH = 4_000_000  # pair-point tests at once in the split test


def _adjacent(xy: FloatArray, sees: BoolArray, tol_m: float) -> list[tuple[int, int]]:
    """The visible pairs that are not the union of collinear shorter visible pairs.

    A pair is dropped when a third point lies between its ends, within ``tol_m`` of the
    line joining them, and sees both ends.
    """
    i, j = np.nonzero(np.triu(sees, k=1))
    keep = np.ones(i.size, dtype=bool)
    per = max(1, PAIRS_BY_POINTS_PER_BATCH // max(1, len(xy)))
    for a in range(0, i.size, per):
        keep[a : a + per] = ~_split(xy, sees, i[a : a + per], j[a : a + per], tol_m)
    return list(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


def _split(xy: FloatArray, sees: BoolArray, i: IntArray, j: IntArray, tol_m: float) -> BoolArray:
    """For each pair ``i``-``j``: whether a third point between them sees both."""
    d = xy[j] - xy[i]
    length = np.hypot(d[:, 0], d[:, 1])[:, None]
    rel = xy[None, :, :] - xy[i][:, None, :]
    along = (rel[..., 0] * d[:, None, 0] + rel[..., 1] * d[:, None, 1]) / length
    across = np.abs(rel[..., 0] * d[:, None, 1] - rel[..., 1] * d[:, None, 0]) / length
    between = (along > 0) & (along < length) & (across <= tol_m) & sees[i] & sees[j]
    rows = np.arange(i.size)
    between[rows, i] = between[rows, j] = False
    return np.asarray(between.any(axis=1), dtype=bool)
