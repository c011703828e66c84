"""Likely mistakes in a hallway map, each as one line.

:func:`check_map` looks for parts of the map that no hallway joins, hallways that cross
without an intersection where they meet, hallways too short to tell from a turn on the
spot, and points so close together that they are probably one intersection marked twice.

Examples
--------
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 10, 0.2)],
...                                [("A", "B"), ("B", "C")])
>>> for line in check_map(hmap):
...     print(line)
hallway 'B'-'C' is 0.20 m long (shorter than 1 m)
points 'B' and 'C' are 0.20 m apart (closer than 0.5 m): one intersection marked twice?
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix  # type: ignore[import-untyped]
from scipy.sparse.csgraph import connected_components  # type: ignore[import-untyped]
from scipy.spatial import cKDTree  # type: ignore[import-untyped]

from hallsnap.floorplan.walls import _crosses
from hallsnap.map import HallwayMap

__all__ = ["check_map", "crossing_pairs", "map_parts"]


def check_map(hmap: HallwayMap, *, short_m: float = 1.0, duplicate_m: float = 0.5) -> list[str]:
    """The map's likely problems, one message each; empty if it looks clean.

    Parameters
    ----------
    hmap : HallwayMap
    short_m : float, keyword-only
        Hallways shorter than this are reported.
    duplicate_m : float, keyword-only
        Points closer than this are reported as near-duplicates.
    """
    return [
        *_disconnected(hmap),
        *_crossings(hmap),
        *_short(hmap, short_m),
        *_duplicates(hmap, duplicate_m),
    ]


def map_parts(hmap: HallwayMap) -> NDArray[np.int64]:
    """The part of the map each point is in: parts are joined by no hallway, shape (n,).

    Examples
    --------
    >>> from hallsnap import HallwayMap
    >>> two = HallwayMap.from_records([("A", 0, 0), ("B", 1, 0), ("C", 5, 0), ("D", 6, 0)],
    ...                               [("A", "B"), ("C", "D")])
    >>> map_parts(two).tolist()
    [0, 0, 1, 1]
    """
    n = len(hmap)
    a, b = hmap.hallways[:, 0], hmap.hallways[:, 1]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return np.asarray(label, dtype=np.int64)


def _disconnected(hmap: HallwayMap) -> list[str]:
    label = map_parts(hmap)
    count = int(label.max()) + 1
    if count == 1:
        return []
    sizes = np.bincount(label)
    main = int(np.argmax(sizes))
    out = []
    for part in range(count):
        if part == main:
            continue
        members = [hmap.ids[k] for k in np.flatnonzero(label == part)]
        shown = ", ".join(members[:5]) + (", ..." if len(members) > 5 else "")
        out.append(
            f"disconnected: {len(members)} point(s) ({shown}) are not joined to the other "
            f"{sizes[main]} (map has {count} parts)"
        )
    return out


def _crossings(hmap: HallwayMap) -> list[str]:
    xy, h = hmap.xy_m, hmap.hallways
    out = []
    for k, m in zip(*crossing_pairs(hmap), strict=True):
        x, y = _meet(xy[h[k, 0]], xy[h[k, 1]], xy[h[m, 0]], xy[h[m, 1]])
        out.append(
            f"hallways {_name(hmap, k)} and {_name(hmap, m)} cross at "
            f"({x:.2f}, {y:.2f}) without an intersection"
        )
    return out


def crossing_pairs(hmap: HallwayMap) -> tuple[list[int], list[int]]:
    """Pairs of hallways ``(k, m)``, ``k < m``, that cross at a point inside both.

    Hallways that share an end, or where one ends on the other, do not cross.  Candidate
    pairs come from a spatial index (shapely's STRtree), so a map of ``m`` hallways takes
    about ``m log m``, not ``m**2``.

    Examples
    --------
    >>> from hallsnap import HallwayMap
    >>> plus = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 5, -5), ("D", 5, 5)],
    ...                                [("A", "B"), ("C", "D")])
    >>> crossing_pairs(plus)
    ([0], [1])
    """
    import shapely

    xy, h = hmap.xy_m, hmap.hallways
    lines = np.asarray(shapely.linestrings(np.stack([xy[h[:, 0]], xy[h[:, 1]]], axis=1)))
    k, m = shapely.STRtree(lines).query(lines, predicate="intersects")
    shares_an_end = (h[k][:, :, None] == h[m][:, None, :]).any(axis=(1, 2))
    keep = (k < m) & ~shares_an_end
    k, m = k[keep], m[keep]
    hit = _crosses(xy[h[k, 0]], xy[h[k, 1]], xy[h[m, 0]], xy[h[m, 1]])
    order = np.lexsort((m[hit], k[hit]))
    return k[hit][order].tolist(), m[hit][order].tolist()


def _meet(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    r, s = b - a, d - c
    t = ((c[0] - a[0]) * s[1] - (c[1] - a[1]) * s[0]) / (r[0] * s[1] - r[1] * s[0])
    p = a + t * r
    return float(p[0]), float(p[1])


def _short(hmap: HallwayMap, short_m: float) -> list[str]:
    lengths = hmap.hallway_lengths_m()
    return [
        f"hallway {_name(hmap, k)} is {lengths[k]:.2f} m long (shorter than {short_m:g} m)"
        for k in np.flatnonzero(lengths < short_m).tolist()
    ]


def _duplicates(hmap: HallwayMap, duplicate_m: float) -> list[str]:
    xy = hmap.xy_m
    pairs = np.array(sorted(cKDTree(xy).query_pairs(duplicate_m)), dtype=np.int64).reshape(-1, 2)
    d = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
    return [
        f"points {hmap.ids[a]!r} and {hmap.ids[b]!r} are {dist:.2f} m apart "
        f"(closer than {duplicate_m:g} m): one intersection marked twice?"
        for (a, b), dist in zip(pairs.tolist(), d.tolist(), strict=True)
        if dist < duplicate_m
    ]


def _name(hmap: HallwayMap, k: int) -> str:
    a, b = hmap.hallways[k]
    return f"{hmap.ids[a]!r}-{hmap.ids[b]!r}"
