"""Proposed intersection points from the free space of an occupancy grid.

Beyond the paper, which marks its points by hand (section 4.1): the free space is
cleaned (an opening of radius ``smooth_m`` removes speckle and the fringe of rays
through doors, holes smaller than ``hole_m2`` are filled), thinned to its skeleton with
scikit-image (:func:`skimage.morphology.skeletonize`) and traced as a graph of skeleton
pixels.  Branches that end within ``min_stub_m`` of a junction are pruned (they are
the wobble of a corridor's width, not corridors), and pruning repeats until none is left.
Junctions, dead ends and the corners of each branch (the vertices that
:func:`skimage.measure.approximate_polygon` keeps at ``corner_tol_m``) are proposed,
and proposals within ``merge_m`` of each other are merged into one.

The points are meant to be looked at, edited by hand and passed to
:func:`hallsnap.floorplan.build_map`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

from hallsnap.errors import MissingExtraError
from hallsnap.floorplan.errors import FloorPlanError
from hallsnap.floorplan.occupancy import OccupancyGrid
from hallsnap.floorplan.points import MarkedPoint

__all__ = ["propose_points"]

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]
KIND_RANK = {"junction": 0, "corner": 1, "dead end": 2}
EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, slots=True)
class _Branch:
    a: int  # node labels at its ends
    b: int
    pixels: IntArray  # (k, 2) rows, cols, from a to b


def propose_points(
    grid: OccupancyGrid,
    *,
    smooth_m: float = 0.3,
    hole_m2: float = 2.0,
    min_stub_m: float = 2.5,
    corner_tol_m: float = 1.0,
    merge_m: float = 2.0,
) -> list[MarkedPoint]:
    """Suggest intersection points: skeleton junctions, corners and dead ends.

    Parameters
    ----------
    grid : OccupancyGrid
    smooth_m, hole_m2 : float, keyword-only
        Opening radius (m) and largest hole filled (m²) when cleaning the free space.
    min_stub_m : float, keyword-only
        Dead-end branches shorter than this are pruned.
    corner_tol_m : float, keyword-only
        A branch bending more than this off a straight line gets a corner.
    merge_m : float, keyword-only
        Proposals closer than this become one.

    Returns
    -------
    list of MarkedPoint
        Ids ``P1``, ``P2``, ... from north-west to south-east; ``kind`` says what each is.

    Raises
    ------
    FloorPlanError
        The grid has no free space left after cleaning.
    MissingExtraError
        scikit-image (the ``floorplan`` extra) is not installed.

    Examples
    --------
    >>> free = np.zeros((40, 60), bool); free[18:23, 5:55] = True; free[5:35, 28:33] = True
    >>> grid = OccupancyGrid(~free, free, 0.25, (0.0, 0.0, 0.0))
    >>> sorted(p.kind for p in propose_points(grid, min_stub_m=1.0))
    ['dead end', 'dead end', 'dead end', 'dead end', 'junction']
    """
    try:
        from skimage.morphology import disk, skeletonize
    except ImportError as err:
        raise MissingExtraError(
            "proposing points needs scikit-image: pip install 'hallsnap[floorplan]'"
        ) from err
    res = grid.resolution_m
    free = grid.free.copy()
    radius = round(smooth_m / res)
    if radius > 0:
        free = ndimage.binary_opening(free, structure=disk(radius))  # type: ignore[no-untyped-call]
    free = _fill_holes(free, round(hole_m2 / res**2))
    if not free.any():
        raise FloorPlanError("occupancy grid: no free space left to propose points in")
    skel = np.asarray(skeletonize(free), dtype=np.bool_)  # type: ignore[no-untyped-call]
    skel = _pruned(skel, round(min_stub_m / res), skeletonize)
    found = _nodes_and_corners(skel, max(1.0, corner_tol_m / res))
    merged = _merge(found, merge_m / res, skel)
    xy = grid.pixel_to_world(merged[:, 0].astype(np.int64), merged[:, 1].astype(np.int64))
    kinds = [list(KIND_RANK)[int(k)] for k in merged[:, 2]]
    order = np.lexsort((xy[:, 0], -np.round(xy[:, 1], 1)))
    return [
        MarkedPoint(f"P{n + 1}", round(float(xy[k, 0]), 2), round(float(xy[k, 1]), 2), kinds[k])
        for n, k in enumerate(order.tolist())
    ]


def _fill_holes(free: BoolArray, max_cells: int) -> BoolArray:
    """Fill the blocked islands of at most ``max_cells`` cells inside free space."""
    holes, count = ndimage.label(~free)
    sizes = np.bincount(holes.ravel(), minlength=count + 1)
    small = sizes <= max_cells
    small[0] = False
    edge = np.unique(np.concatenate([holes[0], holes[-1], holes[:, 0], holes[:, -1]]))
    small[edge] = False
    return np.asarray(free | small[holes], dtype=bool)


def _degree(skel: BoolArray) -> IntArray:
    count = ndimage.convolve(skel.astype(np.int64), EIGHT.astype(np.int64), mode="constant")
    return np.where(skel, count - 1, 0)


def _branches(skel: BoolArray) -> tuple[list[_Branch], IntArray, IntArray]:
    """Trace the skeleton: branches between nodes (pixels of degree other than 2)."""
    deg = _degree(skel)
    nodes, _ = ndimage.label(skel & (deg != 2), structure=EIGHT)
    seen = np.zeros(skel.shape, dtype=bool)
    rows, cols = skel.shape
    out: list[_Branch] = []
    for r0, c0 in np.argwhere(nodes > 0).tolist():
        for dr, dc in _around():
            r, c = r0 + dr, c0 + dc
            if not (0 <= r < rows and 0 <= c < cols) or not skel[r, c] or seen[r, c]:
                continue
            if nodes[r, c]:
                continue
            path, end = _walk(skel, nodes, seen, (r0, c0), (r, c))
            if end is not None:
                pixels = np.array([(r0, c0), *path, end], dtype=np.int64)
                out.append(_Branch(int(nodes[r0, c0]), int(nodes[end]), pixels))
    return out, nodes, deg


def _around() -> list[tuple[int, int]]:
    return [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]


def _walk(
    skel: BoolArray,
    nodes: IntArray,
    seen: BoolArray,
    start: tuple[int, int],
    first: tuple[int, int],
) -> tuple[list[tuple[int, int]], tuple[int, int] | None]:
    path = [first]
    seen[first] = True
    prev, here = start, first
    rows, cols = skel.shape
    while True:
        step = None
        for dr, dc in _around():
            r, c = here[0] + dr, here[1] + dc
            if (r, c) == prev or not (0 <= r < rows and 0 <= c < cols) or not skel[r, c]:
                continue
            if nodes[r, c] and (r, c) != start:
                return path, (r, c)
            if not seen[r, c] and not nodes[r, c]:
                step = (r, c)
        if step is None:
            return path, None
        seen[step] = True
        prev, here = here, step
        path.append(step)


def _pruned(skel: BoolArray, min_len: int, skeletonize: object) -> BoolArray:
    """Remove dead-end branches shorter than ``min_len`` pixels until none is left."""
    for _ in range(20):
        branches, nodes, deg = _branches(skel)
        tips = {int(nodes[r, c]) for r, c in np.argwhere(deg == 1).tolist()}
        cut = np.zeros(skel.shape, dtype=bool)
        for br in branches:
            if len(br.pixels) < min_len and (br.a in tips) != (br.b in tips):
                tip_first = br.a in tips
                keep_end = br.pixels[-1] if tip_first else br.pixels[0]
                cut[br.pixels[:, 0], br.pixels[:, 1]] = True
                cut[keep_end[0], keep_end[1]] = False
        if not cut.any():
            return skel
        skel = np.asarray(skeletonize(skel & ~cut), dtype=np.bool_)  # type: ignore[operator]
    return skel


def _nodes_and_corners(skel: BoolArray, tol_px: float) -> NDArray[np.float64]:
    """Rows ``(row, col, kind rank)`` of junctions, dead ends and branch corners."""
    from skimage.measure import approximate_polygon

    branches, nodes, deg = _branches(skel)
    found: list[tuple[float, float, int]] = []
    for label in range(1, int(nodes.max()) + 1):
        cells = np.argwhere(nodes == label)
        if cells.size == 0:
            continue
        kind = "dead end" if (deg[cells[:, 0], cells[:, 1]] <= 1).all() else "junction"
        r, c = cells.mean(axis=0)
        found.append((float(r), float(c), KIND_RANK[kind]))
    for br in branches:
        simple = approximate_polygon(  # type: ignore[no-untyped-call]
            br.pixels.astype(np.float64), tolerance=tol_px
        )
        found.extend((float(r), float(c), KIND_RANK["corner"]) for r, c in simple[1:-1])
    return np.array(found, dtype=np.float64).reshape(-1, 3)


def _merge(found: NDArray[np.float64], merge_px: float, skel: BoolArray) -> NDArray[np.float64]:
    """Merge proposals closer than ``merge_px`` (single linkage), keeping the best kind."""
    n = len(found)
    parent = list(range(n))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    d = np.hypot(*(found[:, None, :2] - found[None, :, :2]).transpose(2, 0, 1))
    for i, j in np.argwhere(np.triu(d < merge_px, k=1)).tolist():
        parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for k in range(n):
        groups.setdefault(root(k), []).append(k)
    on_skel = np.argwhere(skel).astype(np.float64)
    out = []
    for members in groups.values():
        rows = found[members]
        best = rows[rows[:, 2] == rows[:, 2].min()]
        centre = best[:, :2].mean(axis=0)
        nearest = on_skel[np.argmin(np.hypot(*(on_skel - centre).T))]
        out.append((round(nearest[0]), round(nearest[1]), best[0, 2]))
    return np.array(out, dtype=np.float64).reshape(-1, 3)
