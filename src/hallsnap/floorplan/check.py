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
from scipy.sparse import coo_matrix  # type: ignore[import-untyped]
from scipy.sparse.csgraph import connected_components  # type: ignore[import-untyped]

from hallsnap.floorplan.walls import _crosses
from hallsnap.map import HallwayMap

__all__ = ["check_map"]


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


def _disconnected(hmap: HallwayMap) -> list[str]:
    n = len(hmap)
    a, b = hmap.hallways[:, 0], hmap.hallways[:, 1]
    graph = coo_matrix((np.ones(a.size), (a, b)), shape=(n, n))
    count, label = connected_components(graph, directed=False)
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
    for k in range(len(h)):
        rest = np.arange(k + 1, len(h))
        shares = np.isin(h[rest], h[k]).any(axis=1)
        rest = rest[~shares]
        if rest.size == 0:
            continue
        a = np.broadcast_to(xy[h[k, 0]], (rest.size, 2))
        b = np.broadcast_to(xy[h[k, 1]], (rest.size, 2))
        hit = rest[_crosses(a, b, xy[h[rest, 0]], xy[h[rest, 1]])]
        for m in hit.tolist():
            x, y = _meet(xy[h[k, 0]], xy[h[k, 1]], xy[h[m, 0]], xy[h[m, 1]])
            out.append(
                f"hallways {_name(hmap, k)} and {_name(hmap, m)} cross at "
                f"({x:.2f}, {y:.2f}) without an intersection"
            )
    return out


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
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    i, j = np.nonzero(np.triu(d < duplicate_m, k=1))
    return [
        f"points {hmap.ids[a]!r} and {hmap.ids[b]!r} are {d[a, b]:.2f} m apart "
        f"(closer than {duplicate_m:g} m): one intersection marked twice?"
        for a, b in zip(i.tolist(), j.tolist(), strict=True)
    ]


def _name(hmap: HallwayMap, k: int) -> str:
    a, b = hmap.hallways[k]
    return f"{hmap.ids[a]!r}-{hmap.ids[b]!r}"
