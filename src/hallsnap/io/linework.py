"""Hallway maps from lines as a GIS draws them: polylines, multi-lines, junctions unnoded.

A map drawn in QGIS (or any GIS) is *linework*: a corridor is one polyline with a vertex
at every bend, several corridors may be one MultiLineString, a T-junction is a line that
ends on another line or runs through a marked point, and two corridors that cross need
not share a vertex.  :func:`map_from_lines` turns that into a
:class:`~hallsnap.map.HallwayMap`:

1. Each line's ends named by ``from``/``to`` take those points' positions; vertices closer
   than the tolerance to the one before are dropped.
2. **Noding** (with shapely): every line is cut where another line crosses it (or it
   crosses itself), where a vertex of another line or a marked point lies within the
   tolerance of it (a T, or a line drawn through an intersection), so that junctions need
   not be drawn as shared vertices.
3. **Each vertex a node**: every remaining vertex becomes an intersection, joined to the
   next by a straight hallway.  A bend smaller than the straight-through tolerance of
   the search (``--straight-tolerance``, 10 degrees) is passed straight through when
   snapping, so a corridor drawn with small kinks is still one corridor.  Vertices that
   lie within the tolerance of the straight line through their neighbours (digitising
   noise on a straight corridor) are dropped (Douglas-Peucker between the cuts), so
   they add no needless intersections.
4. Points within the tolerance of each other are one node: a marked point keeps its id
   and position; the other nodes get ids ``n1``, ``n2``, ... in the order the lines
   first reach them (ids the map already uses are skipped).

The tolerance (:data:`MATCH_TOLERANCE_M`, 1 cm) is the one at which hallsnap already
matched a hallway's end to a point: far below any corridor's width, far above the
rounding of coordinates a GIS writes.

Examples
--------
A corridor drawn as one polyline with a kink of 0.05 m, and a side corridor ending on it
(a T without a shared vertex):

>>> import numpy as np
>>> lines = [Line("corridor", np.array([[0.0, 0.0], [10.0, 0.05], [20.0, 0.0]])),
...          Line("side", np.array([[5.0, 0.025], [5.0, 8.0]]))]
>>> hmap = map_from_lines([NamedPoint("a", "A", 0.0, 0.0)], lines, name="floor")
>>> hmap.ids
('A', 'n1', 'n2', 'n3', 'n4')
>>> [(hmap.ids[a], hmap.ids[b]) for a, b in hmap.hallways.tolist()]
[('A', 'n1'), ('n1', 'n2'), ('n2', 'n3'), ('n1', 'n4')]
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix  # type: ignore[import-untyped]
from scipy.sparse.csgraph import connected_components  # type: ignore[import-untyped]
from scipy.spatial import cKDTree  # type: ignore[import-untyped]

from hallsnap.errors import MapError
from hallsnap.geometry import nearest_on_segments
from hallsnap.map import HallwayMap

__all__ = ["MATCH_TOLERANCE_M", "Line", "NamedPoint", "map_from_lines"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MATCH_TOLERANCE_M = 0.01
"""Points this close are one point; a vertex this close to a line lies on it (m)."""


@dataclass(frozen=True, slots=True, eq=False)
class NamedPoint:
    """A marked intersection: where it came from (for messages), its id and position (m)."""

    where: str
    id: str
    x: float
    y: float


@dataclass(frozen=True, slots=True, eq=False)
class Line:
    """A drawn line: where it came from (for messages), its vertices (m), shape (k, 2).

    ``start`` and ``end`` name the points it joins (``from``/``to``), or are ``None``.
    """

    where: str
    xy: FloatArray
    start: str | None = None
    end: str | None = None


def map_from_lines(
    points: Sequence[NamedPoint],
    lines: Sequence[Line],
    *,
    name: str = "",
    tolerance_m: float = MATCH_TOLERANCE_M,
) -> HallwayMap:
    """A hallway map from marked points and drawn lines (see the module docstring).

    Parameters
    ----------
    points : sequence of NamedPoint
        Marked intersections (may be empty).
    lines : sequence of Line
        The hallways as drawn; at least one.
    name : str, keyword-only
    tolerance_m : float, keyword-only
        Points closer than this are one; a point closer than this to a line cuts it.

    Raises
    ------
    MapError
        No lines; a ``from``/``to`` naming no point; a line shorter than the tolerance;
        two marked points within it of each other.
    """
    if not lines:
        raise MapError("expected LineString or MultiLineString features (hallways), found none")
    named = np.array([(p.x, p.y) for p in points], dtype=np.float64).reshape(-1, 2)
    index = {p.id: k for k, p in enumerate(points)}
    drawn = [_cleaned(_with_named_ends(line, index, named), tolerance_m) for line in lines]
    cut = _noded(drawn, named, tolerance_m)
    return _graph(points, named, drawn, cut, name=name, tolerance_m=tolerance_m)


def _with_named_ends(line: Line, index: dict[str, int], named: FloatArray) -> Line:
    """The line with the ends it names moved onto those points."""
    xy = np.array(line.xy, dtype=np.float64)
    for k, (key, node) in enumerate((("from", line.start), ("to", line.end))):
        if node is None:
            continue
        if node not in index:
            raise MapError(f"{line.where}.properties.{key}: unknown intersection id {node!r}")
        xy[-k] = named[index[node]]
    return Line(line.where, xy, line.start, line.end)


def _cleaned(line: Line, tolerance_m: float) -> Line:
    """The line without vertices within the tolerance of the one kept before them."""
    xy = line.xy
    keep = [0]
    for k in range(1, xy.shape[0]):
        if np.hypot(*(xy[k] - xy[keep[-1]])) > tolerance_m:
            keep.append(k)
    if len(keep) < 2:
        raise MapError(
            f"{line.where}: a hallway shorter than {tolerance_m * 100:g} cm "
            "(its vertices are all at one point)"
        )
    return Line(line.where, xy[keep], line.start, line.end)


def _noded(lines: list[Line], named: FloatArray, tolerance_m: float) -> list[FloatArray]:
    """Every line's vertices with the points where others meet it inserted, simplified."""
    geoms = np.array([shapely.linestrings(line.xy) for line in lines], dtype=object)
    tree = shapely.STRtree(geoms)
    vertices = [_points(line.xy) for line in lines]
    marks = _points(named)
    return [_cut_line(k, geoms, tree, vertices, marks, tolerance_m) for k in range(len(lines))]


def _cut_line(
    k: int,
    geoms: NDArray[np.object_],
    tree: shapely.STRtree,
    vertices: list[NDArray[np.object_]],
    marks: NDArray[np.object_],
    tolerance_m: float,
) -> FloatArray:
    """Line ``k``'s vertices in order, with the cuts other lines and marks make in it."""
    line = geoms[k]
    near = [int(j) for j in tree.query(line, predicate="dwithin", distance=tolerance_m) if j != k]
    cuts = [_self_crossings(line)]
    if near:
        cuts.append(_crossings(line, geoms[near]))
    others = [marks, *(vertices[j] for j in near)]
    candidates = np.concatenate(others) if others else np.zeros(0, dtype=object)
    cuts.append(candidates[shapely.dwithin(line, candidates, tolerance_m)])
    own = shapely.get_coordinates(line)
    along_own = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(own, axis=0).T))])
    along_cut, cut_xy = _on_line(
        own, along_own, shapely.get_coordinates(np.concatenate(cuts)), tolerance_m
    )
    along = np.concatenate([along_own, along_cut])
    xy = np.vstack([own, cut_xy])
    fixed = np.concatenate([np.zeros(own.shape[0], bool), np.ones(along_cut.size, bool)])
    fixed[[0, own.shape[0] - 1]] = True
    order = np.argsort(along, kind="stable")
    return _simplified(xy[order], fixed[order], tolerance_m)


def _on_line(
    own: FloatArray, along_own: FloatArray, points: FloatArray, tolerance_m: float
) -> tuple[FloatArray, FloatArray]:
    """Each point projected onto every piece of the line it lies within the tolerance of.

    A point on two pieces (a line that crosses itself there) is placed on both.

    Returns
    -------
    along : ndarray, shape (k,)
        Distance along the line of each placement.
    xy : ndarray, shape (k, 2)
    """
    a, b = own[:-1], own[1:]
    gap, nearest = nearest_on_segments(points.reshape(-1, 1, 2), a, b)
    p, piece = np.nonzero(gap <= tolerance_m)
    xy = nearest[p, piece]
    along = along_own[piece] + np.hypot(*(xy - a[piece]).T)
    return along, xy.reshape(-1, 2)


def _crossings(line: shapely.LineString, others: NDArray[np.object_]) -> NDArray[np.object_]:
    """The points where ``others`` cross or touch ``line`` (the ends of shared stretches)."""
    meet = shapely.get_parts(shapely.intersection(line, others))
    kinds = shapely.get_type_id(meet)
    points = meet[kinds == shapely.GeometryType.POINT]
    shared = meet[kinds == shapely.GeometryType.LINESTRING]
    ends = _points(shapely.get_coordinates(shapely.boundary(shared)))
    return np.concatenate([points, ends])


def _self_crossings(line: shapely.LineString) -> NDArray[np.object_]:
    """Where a line crosses itself (the ends of the pieces it is noded into)."""
    if shapely.is_simple(line):
        return np.zeros(0, dtype=object)
    pieces = shapely.get_parts(shapely.node(line))
    return _points(shapely.get_coordinates(shapely.boundary(pieces)))


def _points(xy: FloatArray) -> NDArray[np.object_]:
    """Shapely points of the rows of ``xy``, shape (k,) (also for k of 0 or 1)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if not xy.size:
        return np.zeros(0, dtype=object)
    return np.asarray(shapely.points(xy), dtype=object).reshape(-1)


def _simplified(xy: FloatArray, fixed: NDArray[np.bool_], tolerance_m: float) -> FloatArray:
    """Douglas-Peucker between the fixed vertices: drop those within the tolerance of a line."""
    at = np.flatnonzero(fixed)
    pieces = [xy[:1]]
    for a, b in itertools.pairwise(at.tolist()):
        part = xy[a : b + 1]
        if part.shape[0] > 2:
            simple = shapely.simplify(shapely.linestrings(part), tolerance_m)
            part = shapely.get_coordinates(simple)
        pieces.append(part[1:])
    return np.vstack(pieces)


def _graph(
    points: Sequence[NamedPoint],
    named: FloatArray,
    lines: list[Line],
    cut: list[FloatArray],
    *,
    name: str,
    tolerance_m: float,
) -> HallwayMap:
    """Nodes from the points within the tolerance of each other; hallways between them."""
    xy = np.vstack([named, *cut])
    label = _clusters(xy, tolerance_m)
    _check_marks_apart(points, label, tolerance_m)
    first = np.unique(label, return_index=True)[1]
    order = np.argsort(first, kind="stable")  # marked points first, then as lines reach them
    node = np.empty(order.size, dtype=np.int64)
    node[order] = np.arange(order.size)
    at = node[label]
    ids = _node_ids(points, order.size)
    rows = [(ids[n], float(xy[first[c], 0]), float(xy[first[c], 1])) for n, c in enumerate(order)]
    pairs: list[tuple[str, str]] = []
    seen: set[tuple[int, int]] = set()
    start = len(points)
    for line, vertices in zip(lines, cut, strict=True):
        nodes = at[start : start + vertices.shape[0]]
        start += vertices.shape[0]
        if np.all(nodes == nodes[0]):
            raise MapError(f"{line.where}: a hallway shorter than {tolerance_m * 100:g} cm")
        for a, b in zip(nodes[:-1].tolist(), nodes[1:].tolist(), strict=True):
            if a != b and (min(a, b), max(a, b)) not in seen:
                seen.add((min(a, b), max(a, b)))
                pairs.append((ids[a], ids[b]))
    return HallwayMap.from_records(rows, pairs, name=name)


def _clusters(xy: FloatArray, tolerance_m: float) -> IntArray:
    """A cluster label per point: points within the tolerance of each other share one."""
    pairs = cKDTree(xy).query_pairs(tolerance_m, output_type="ndarray")
    n = xy.shape[0]
    graph = coo_matrix((np.ones(pairs.shape[0]), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return np.asarray(connected_components(graph, directed=False)[1], dtype=np.int64)


def _check_marks_apart(points: Sequence[NamedPoint], label: IntArray, tolerance_m: float) -> None:
    marks = label[: len(points)]
    taken: dict[int, int] = {}
    for k, c in enumerate(marks.tolist()):
        if c in taken:
            a, b = points[taken[c]], points[k]
            raise MapError(
                f"{b.where}: point {b.id!r} is within {tolerance_m * 100:g} cm of point "
                f"{a.id!r} ({a.where}): one intersection marked twice"
            )
        taken[c] = k


def _node_ids(points: Sequence[NamedPoint], count: int) -> list[str]:
    """The marked points' ids, then ``n1``, ``n2``, ... skipping ids already used."""
    ids = [p.id for p in points]
    used, k = set(ids), 0
    while len(ids) < count:
        k += 1
        if f"n{k}" not in used:
            ids.append(f"n{k}")
    return ids
