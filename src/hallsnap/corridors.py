"""A map's corridors, and the segmentation defaults they give.

A map built from an occupancy grid has door stubs, open areas and small bends between
collinear pieces; a device only turns where one corridor meets another.  So the
defaults of :func:`hallsnap.snap_odometry` come from the corridors: the map's hallways
are chained into maximal straight runs, the corridors picked among them, and cut into
pieces where they meet.  On a map drawn by hand every run is usually a corridor and every
piece one hallway.

Examples
--------
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 15)],
...                                [("A", "B"), ("B", "C")])
>>> round(turn_threshold_rad(hmap), 3), merge_length_m(hmap)
(0.785, 4.5)
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap

__all__ = ["WEAK_TURN_FRACTION", "merge_length_m", "turn_threshold_rad"]

MIN_TURN_RAD, MAX_TURN_RAD = 0.4, 0.8
WEAK_TURN_FRACTION = 0.8  # weak cuts (for the global search) down to this share of it
MERGE_FRACTION, MIN_MERGE_M, MAX_MERGE_M = 0.3, 1.0, 6.0
MAIN_RUN_SHARE = 0.5  # straight runs this share of the longest are corridors outright
STUB_M = 10.0  # a dead-end straight run shorter than this is a door stub, not a corridor

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Run = tuple[int, ...]  # a straight run: the intersections it passes, in order


def turn_threshold_rad(hmap: HallwayMap, *, straight_tolerance_deg: float = 10.0) -> float:
    """The windowed rotation to count as a turn on ``hmap``: half its smallest real turn.

    A real turn is one from a corridor into another (see *Notes*), measured between the
    directions of the two corridors (each that of its longest hallway), so that door
    stubs, rooms and the small bends of a map
    built from an occupancy grid do not count.  Clipped to 0.4-0.8 rad (23-46
    degrees): 0.4 on a map with 45-degree hallways, 0.785 on a map of right angles.

    Notes
    -----
    The map's hallways are first chained into maximal straight runs (through every
    intersection whose bend is at most ``straight_tolerance_deg``; at a fork, the
    straightest way on).  The corridors are the runs at least half as long as the
    longest, then, repeatedly, every run that meets the corridors at two or more
    intersections, and every run at least 10 m long with a dead end that meets them at
    one.  What is left is door stubs (short runs ending in a dead end), open areas (short
    runs meeting one another more than the corridors) and scraps not joined to them.
    On a map drawn by hand every run is usually a corridor and every piece one hallway,
    and the threshold is then half :meth:`HallwayMap.smallest_turn_rad`.  Not so for a
    dead-end branch shorter than 10 m: it is taken for a door stub, and a 45-degree turn
    into one does not lower the threshold; give ``min_turn_rad`` (``--min-turn``) there.

    Examples
    --------
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 9, 0), ("C", 9, 9)],
    ...                                [("A", "B"), ("B", "C")])
    >>> round(turn_threshold_rad(hmap), 3)
    0.785

    A 2 m door stub 12 degrees off the corridor it leaves is not a turn:

    >>> stub = HallwayMap.from_records(
    ...     [("A", 0, 0), ("B", 9, 0), ("C", 9, 9), ("D", 11, 0.42)],
    ...     [("A", "B"), ("B", "C"), ("B", "D")])
    >>> round(float(np.degrees(stub.smallest_turn_rad())), 1), round(turn_threshold_rad(stub), 3)
    (11.9, 0.785)
    """
    tol_rad = float(np.radians(straight_tolerance_deg))
    runs = _corridor_runs(hmap, tol_rad)
    _, pieces = _corridor_pieces(hmap, runs)
    half = _smallest_turn_rad(hmap, runs, pieces, tol_rad) / 2
    return float(np.clip(half, MIN_TURN_RAD, MAX_TURN_RAD))


def merge_length_m(hmap: HallwayMap, *, straight_tolerance_deg: float = 10.0) -> float:
    """Travel below which two turns are one: 30 % of the shortest corridor piece, in 1-6 m.

    A corridor piece is the stretch of a corridor between two intersections where it
    meets another corridor: the least a device can travel between two real turns.
    Corridors are found as in :func:`turn_threshold_rad`; intersections within a corridor
    where only door stubs or rooms branch off do not cut it, and neither does a bend of at
    most ``straight_tolerance_deg``.  The ends of corridors past their last meeting (dead
    ends) do not count, unless no piece lies between two meetings (a single hallway, an L,
    a T), when every piece does.

    Examples
    --------
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
    >>> merge_length_m(hmap)
    3.0

    A 2 m door every 4 m along a corridor does not shorten it:

    >>> doors = HallwayMap.from_records(
    ...     [("A", 0, 0), ("B", 0, 20), ("C", 20, 20), ("D", 20, 0)]
    ...     + [(f"d{k}", 4 * k, 0) for k in range(1, 5)]
    ...     + [(f"e{k}", 4 * k, -2) for k in range(1, 5)],
    ...     [("A", "B"), ("B", "C"), ("C", "D"), ("A", "d1"), ("d1", "d2"), ("d2", "d3"),
    ...      ("d3", "d4"), ("d4", "D")] + [(f"d{k}", f"e{k}") for k in range(1, 5)])
    >>> float(doors.hallway_lengths_m().min()), round(merge_length_m(doors), 3)
    (2.0, 6.0)
    """
    tol_rad = float(np.radians(straight_tolerance_deg))
    between, every = _corridor_pieces(hmap, _corridor_runs(hmap, tol_rad))
    shortest = min(p.length_m for p in between or every)
    return float(np.clip(MERGE_FRACTION * shortest, MIN_MERGE_M, MAX_MERGE_M))


def _corridor_runs(hmap: HallwayMap, tol_rad: float) -> list[Run]:
    """The straight runs of ``hmap`` that are corridors (see :func:`turn_threshold_rad`)."""
    runs = _straight_runs(hmap, tol_rad)
    length = [_length_m(hmap, run) for run in runs]
    degree = np.bincount(hmap.hallways.ravel(), minlength=len(hmap))
    chosen = {k for k, m in enumerate(length) if m >= MAIN_RUN_SHARE * max(length)}
    while True:
        on = {node for k in chosen for node in runs[k]}
        more = {
            k
            for k, run in enumerate(runs)
            if k not in chosen and _joins(run, length[k], on, degree)
        }
        if not more:
            return [runs[k] for k in sorted(chosen)]
        chosen |= more


def _joins(run: Run, length_m: float, on: set[int], degree: IntArray) -> bool:
    """Whether ``run`` is a corridor, given the intersections ``on`` the corridors so far."""
    meets = len(on.intersection(run))
    dead_end = bool(degree[run[0]] == 1 or degree[run[-1]] == 1)
    return meets >= 2 or (meets == 1 and dead_end and length_m >= STUB_M)


def _straight_runs(hmap: HallwayMap, tol_rad: float) -> list[Run]:
    """Every hallway in exactly one maximal straight run, as a chain of intersections."""
    around: list[list[int]] = [[] for _ in range(len(hmap))]
    for i, j in hmap.hallways.tolist():
        around[i].append(j)
        around[j].append(i)
    xy: list[list[float]] = hmap.xy_m.tolist()
    used: set[frozenset[int]] = set()
    runs = []
    for i, j in hmap.hallways.tolist():
        if frozenset((i, j)) not in used:
            used.add(frozenset((i, j)))
            ahead = _straight_on(xy, around, [i, j], used, tol_rad)
            behind = _straight_on(xy, around, [j, i], used, tol_rad)
            runs.append((*behind[::-1], *ahead[2:]))
    return runs


def _straight_on(
    xy: list[list[float]],
    around: list[list[int]],
    chain: list[int],
    used: set[frozenset[int]],
    tol_rad: float,
) -> list[int]:
    """Extend ``chain`` by the straightest unused hallway on while it bends within tolerance."""
    while True:
        i, j = chain[-2], chain[-1]
        arriving = _heading(xy, i, j)
        bends = {
            k: abs(math.remainder(_heading(xy, j, k) - arriving, math.tau))
            for k in around[j]
            if frozenset((j, k)) not in used
        }
        if not bends or min(bends.values()) > tol_rad:
            return chain
        k = min(bends, key=bends.__getitem__)
        used.add(frozenset((j, k)))
        chain.append(k)


class _Piece(NamedTuple):
    """A corridor's stretch from intersection ``a`` to ``b``, with no meeting between."""

    run: int
    a: int
    b: int
    length_m: float


def _corridor_pieces(hmap: HallwayMap, runs: list[Run]) -> tuple[list[_Piece], list[_Piece]]:
    """The corridors cut where they meet: the pieces between two meetings, and all."""
    count = Counter(node for run in runs for node in run)
    between, every = [], []
    for k, run in enumerate(runs):
        along = np.r_[0.0, np.cumsum(_steps_m(hmap, run))]
        meets = [at for at, node in enumerate(run) if count[node] > 1]
        cuts = sorted({0, len(run) - 1, *meets})
        for p, q in itertools.pairwise(cuts):
            piece = _Piece(k, run[p], run[q], float(along[q] - along[p]))
            every.append(piece)
            if p in meets and q in meets:
                between.append(piece)
    return between, every


def _smallest_turn_rad(
    hmap: HallwayMap, runs: list[Run], pieces: list[_Piece], tol_rad: float
) -> float:
    """Smallest turn from one corridor's piece into another's where they meet; ``pi`` if none.

    A piece's direction is its corridor's (pieces run in its order): that of the
    corridor's longest hallway, so that neither the small bends a corridor is allowed
    nor a short bent end count as turns.
    """
    xy: list[list[float]] = hmap.xy_m.tolist()
    along = []
    for run in runs:
        k = int(np.argmax(_steps_m(hmap, run)))
        along.append(_heading(xy, run[k], run[k + 1]))
    leaving: dict[int, list[tuple[int, float]]] = {}
    for p in pieces:
        leaving.setdefault(p.a, []).append((p.run, along[p.run]))
        leaving.setdefault(p.b, []).append((p.run, along[p.run] + math.pi))
    smallest = np.pi
    for out in leaving.values():
        run_of = np.array([k for k, _ in out])
        heading = np.array([h for _, h in out])
        turn = np.abs(wrap_angle(heading[None, :] - (heading[:, None] + np.pi)))
        turn[(run_of[:, None] == run_of[None, :]) | (turn <= tol_rad)] = np.inf
        smallest = min(smallest, float(turn.min()))
    return smallest


def _steps_m(hmap: HallwayMap, run: Run) -> FloatArray:
    d = np.diff(hmap.xy_m[list(run)], axis=0)
    return np.asarray(np.hypot(d[:, 0], d[:, 1]), dtype=np.float64)


def _length_m(hmap: HallwayMap, run: Run) -> float:
    return float(_steps_m(hmap, run).sum())


def _heading(xy: list[list[float]], i: int, j: int) -> float:
    return math.atan2(xy[j][1] - xy[i][1], xy[j][0] - xy[i][0])
