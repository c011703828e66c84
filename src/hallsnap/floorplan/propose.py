"""Proposed intersection points from the free space of an occupancy grid.

Beyond the paper, which marks its points by hand (section 4.1): the free space is
cleaned (an opening of radius ``smooth_m`` removes speckle and the fringe of rays
through doors, holes smaller than ``hole_m2`` are filled), thinned to its skeleton with
scikit-image (:func:`skimage.morphology.skeletonize`) and traced as a graph of skeleton
pixels.  Branches that end within ``min_stub_m`` of a junction are pruned (they are
the wobble of a corridor's width, not corridors), and pruning repeats until none is left.
Junctions, dead ends and the corners of each branch (the vertices that
:func:`skimage.measure.approximate_polygon` keeps at ``corner_tol_m``) are proposed,
and so are the crossings of the centre lines of straight corridor runs (long straight
pieces of skeleton chained through doors and slight bends, see
:mod:`hallsnap.floorplan.runs`): the skeleton itself places junctions off the centre
line and cuts the corner of a wide turn (a lobby) with a diagonal, metres from the
corner.  Proposals within ``merge_m`` of each other are merged into one, placed at the
best-supported run crossing among them if there is one.

The points are meant to be looked at, edited by hand and passed to
:func:`hallsnap.floorplan.build_map`.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage  # type: ignore[import-untyped]

from hallsnap.errors import MissingExtraError
from hallsnap.floorplan.errors import FloorPlanError
from hallsnap.floorplan.occupancy import OccupancyGrid
from hallsnap.floorplan.points import MarkedPoint
from hallsnap.floorplan.runs import (
    Run,
    clear_sight,
    merge_collinear,
    run_crossings,
    straight_runs,
)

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
    min_run_m: float = 4.0,
    reach_m: float = 6.0,
    corridor_m: float = 10.0,
    align_m: float = 1.0,
    stub_m: float = 5.0,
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
    min_run_m, reach_m : float, keyword-only
        Straight corridor runs at least ``min_run_m`` long whose centre lines cross at
        most ``reach_m`` beyond both, in sight of both, propose their crossing (see
        :mod:`hallsnap.floorplan.runs`); it takes the place of skeleton points merged
        with it.
    corridor_m, align_m : float, keyword-only
        Proposals within ``align_m`` of the centre line of a straight run at least
        ``corridor_m`` long move onto it (onto the crossing where two such lines meet), so
        that the doors along a corridor keep it straight; ``align_m=0`` leaves them.
    stub_m : float, keyword-only
        Dead ends less than this past a corridor corner (the skeleton's stub into the
        corner) are dropped; with ``align_m=0`` none are.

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
    if 2 * radius + 1 > max(free.shape):  # no disk that wide fits: the opening leaves nothing
        free = np.zeros_like(free)
    elif radius > 0:
        free = ndimage.binary_opening(free, structure=disk(radius))  # type: ignore[no-untyped-call]
    free = _fill_holes(free, round(hole_m2 / res**2))
    if not free.any():
        raise FloorPlanError("occupancy grid: no free space left to propose points in")
    skel = np.asarray(skeletonize(free), dtype=np.bool_)  # type: ignore[no-untyped-call]
    skel = _pruned(skel, round(min_stub_m / res), skeletonize)
    found, runs = _nodes_and_corners(
        skel,
        free,
        tol_px=max(1.0, corner_tol_m / res),
        run_px=min_run_m / res,
        reach_px=reach_m / res,
    )
    merged = _merge(found, merge_m / res, skel, free)
    if align_m > 0:
        long = merge_collinear(
            [r for r in runs if r.length_px >= corridor_m / res], max_off_px=1.5 * align_m / res
        )
        merged, corner = _onto_runs(merged, long, free, near_px=align_m / res)
        merged = merged[~_stubs(merged, corner, long, free, stub_m / res)]
        support = np.zeros((len(merged), 1))
        merged = _merge(np.hstack([merged, support]), merge_m / res, skel, free)
    xy = grid.pixel_to_world(merged[:, 0], merged[:, 1])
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


def _nodes_and_corners(
    skel: BoolArray, free: BoolArray, *, tol_px: float, run_px: float, reach_px: float
) -> tuple[NDArray[np.float64], list[Run]]:
    """Rows ``(row, col, kind rank, support)`` of junctions, dead ends and corners.

    Skeleton nodes and the bends of its branches have ``support`` 0; the crossings of
    straight corridor runs (:func:`~hallsnap.floorplan.runs.run_crossings`) have the
    length of the shorter run (pixels).
    """
    branches, nodes, deg = _branches(skel)
    found: list[tuple[float, float, int, float]] = []
    for label in range(1, int(nodes.max()) + 1):
        cells = np.argwhere(nodes == label)
        if cells.size == 0:
            continue
        kind = "dead end" if (deg[cells[:, 0], cells[:, 1]] <= 1).all() else "junction"
        r, c = cells.mean(axis=0)
        found.append((float(r), float(c), KIND_RANK[kind], 0))
    pieces: list[IntArray] = []
    ends: list[tuple[Hashable, Hashable]] = []
    for k, br in enumerate(branches):
        bends = _bends(br.pixels, tol_px)
        found.extend((float(r), float(c), KIND_RANK["corner"], 0) for r, c in br.pixels[bends])
        idx = [0, *bends, len(br.pixels) - 1]
        sites: list[Hashable] = [("node", br.a), *(("bend", k, j) for j in bends), ("node", br.b)]
        for n in range(len(idx) - 1):
            pieces.append(br.pixels[idx[n] : idx[n + 1] + 1])
            ends.append((sites[n], sites[n + 1]))
    runs = straight_runs(pieces, ends)
    for x in run_crossings(runs, free, min_len_px=run_px, reach_px=reach_px):
        rank = KIND_RANK["junction" if x.inside else "corner"]
        found.append((float(x.point[0]), float(x.point[1]), rank, x.support_px))
    return np.array(found, dtype=np.float64).reshape(-1, 4), runs


def _bends(pixels: IntArray, tol_px: float) -> list[int]:
    """Indices of a branch's bends: the inner vertices of its polygonal approximation."""
    from skimage.measure import approximate_polygon

    simple = approximate_polygon(  # type: ignore[no-untyped-call]
        pixels.astype(np.float64), tolerance=tol_px
    )
    out: list[int] = []
    start = 1
    for r, c in simple[1:-1].tolist():
        hits = np.flatnonzero((pixels[start:-1, 0] == r) & (pixels[start:-1, 1] == c))
        if hits.size:
            out.append(start + int(hits[0]))
            start = out[-1] + 1
    return out


def _merge(
    found: NDArray[np.float64], merge_px: float, skel: BoolArray, free: BoolArray
) -> NDArray[np.float64]:
    """Merge proposals closer than ``merge_px`` (single linkage), keeping the best kind.

    A merged point is placed at its best-supported run crossing if it has one, else at
    the mean of its best-kind members (the skeleton pixel nearest to that mean if the
    mean is not free).
    """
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
        kind = rows[:, 2].min()
        best = rows[rows[:, 2] == kind]
        centre = best[:, :2].mean(axis=0)
        if rows[:, 3].any():
            centre = rows[np.argmax(rows[:, 3]), :2]
        if not free[round(centre[0]), round(centre[1])]:
            centre = on_skel[np.argmin(np.hypot(*(on_skel - centre).T))]
        out.append((float(centre[0]), float(centre[1]), kind))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def _onto_runs(
    points: NDArray[np.float64],
    runs: list[Run],
    free: BoolArray,
    *,
    near_px: float,
    min_sin: float = 0.5,
) -> tuple[NDArray[np.float64], BoolArray]:
    """Move points lying along a long corridor run onto its centre line.

    A point within ``near_px`` of the line of a run at least ``min_len_px`` long, and
    no further than ``near_px`` beyond its ends, is projected onto the nearest such
    line; if it is also near the line of a second, far from parallel, run it goes to
    where the two lines cross.  A point stays where it is if its new place is not free
    or cannot be seen from the old one.
    """
    out = points.copy()
    corner = np.zeros(len(points), dtype=bool)
    for k in range(len(points)):
        p = points[k, :2]
        near: list[tuple[float, Run]] = []
        for run in runs:
            d = run.line.direction
            rel = p - run.line.centre
            along = float(rel @ d)
            across = abs(float(rel[0] * d[1] - rel[1] * d[0]))
            if across <= near_px and run.lo_px - near_px <= along <= run.hi_px + near_px:
                near.append((across, run))
        if not near:
            continue
        near.sort(key=lambda item: item[0])
        first = near[0][1]
        d = first.line.direction
        target = first.line.centre + float((p - first.line.centre) @ d) * d
        crossing = False
        for _, other in near[1:]:
            e = other.line.direction
            det = float(d[0] * e[1] - d[1] * e[0])
            if abs(det) >= min_sin:
                c = other.line.centre - first.line.centre
                s = float(c[0] * e[1] - c[1] * e[0]) / det
                target = first.line.centre + s * d
                crossing = True
                break
        row, col = round(float(target[0])), round(float(target[1]))
        inside = 0 <= row < free.shape[0] and 0 <= col < free.shape[1]
        if inside and free[row, col] and clear_sight(p, target, free):
            out[k, :2] = target
            corner[k] = crossing
    return out, corner


def _stubs(
    points: NDArray[np.float64],
    corner: BoolArray,
    runs: list[Run],
    free: BoolArray,
    stub_px: float,
) -> BoolArray:
    """Dead ends less than ``stub_px`` past a corner of two corridor runs.

    Only those on the line of one of the runs and in sight of the corner.
    """

    def on_line(xy: NDArray[np.float64], run: Run) -> bool:
        d, rel = run.line.direction, xy - run.line.centre
        return abs(float(rel[0] * d[1] - rel[1] * d[0])) < 1.0

    dead = points[:, 2] == KIND_RANK["dead end"]
    out = np.zeros(len(points), dtype=bool)
    for k in np.flatnonzero(dead & ~corner).tolist():
        for q in np.flatnonzero(corner).tolist():
            a, b = points[k, :2], points[q, :2]
            near = float(np.hypot(*(a - b))) < stub_px
            shared = any(on_line(a, r) and on_line(b, r) for r in runs)
            if near and shared and clear_sight(a, b, free):
                out[k] = True
                break
    return out
