"""Straight corridor runs of a free-space skeleton, and the points where their lines cross.

A skeleton (medial axis) follows a corridor's centre line well along the corridor but
not where corridors meet: a junction pixel is pulled towards the wider side, a door
splits a corridor into short branches, and where two corridors meet in an open area (a
lobby, a wide corner) the skeleton cuts the corner with a diagonal, so its bends lie
metres from the corner a person walks round.  The centre lines themselves do cross at
the corner.

:func:`straight_runs` chains the straight pieces of the skeleton that continue one
another through a node or a slight bend into *runs* (one per corridor, doors and all)
and fits a line to each.  :func:`run_crossings` proposes the crossing of every two long
runs that are far from parallel, when the crossing is free, each run reaches it within
``reach_px`` and it can be seen from the nearest pixel of each run: the corner of an L,
the centre of a T or a cross.

All coordinates here are pixels ``(row, col)``.

Examples
--------
>>> across = np.array([[5, c] for c in range(0, 30)])
>>> down = np.array([[r, 20] for r in range(8, 30)])
>>> runs = straight_runs([across, down], [("w", "e"), ("n", "s")])
>>> free = np.ones((31, 31), bool)
>>> [c.point.tolist() for c in run_crossings(runs, free, min_len_px=10, reach_px=5)]
[[5.0, 20.0]]
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Crossing",
    "Line",
    "Run",
    "clear_sight",
    "fit_line",
    "merge_collinear",
    "run_crossings",
    "straight_runs",
]

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
TRIM = 0.25  # share of a piece's pixels left out at each end when a line is fitted


@dataclass(frozen=True, slots=True)
class Line:
    """A straight line through ``centre`` along the unit vector ``direction``."""

    centre: FloatArray
    direction: FloatArray


@dataclass(frozen=True, slots=True)
class Crossing:
    """Where the lines of two runs cross.

    Attributes
    ----------
    point : ndarray of float, shape (2,)
        ``(row, col)``.
    inside : bool
        Whether it lies inside one of the two runs (a T or a cross: a junction) rather
        than beyond the ends of both (a corner).
    support_px : float
        The length of the shorter run: how well the crossing is fixed.
    """

    point: FloatArray
    inside: bool
    support_px: float


@dataclass(frozen=True, slots=True)
class Run:
    """Straight skeleton pieces that continue one another, and their fitted line.

    Attributes
    ----------
    line : Line
    pixels : ndarray of int, shape (k, 2)
        Every pixel of the run.
    lo_px, hi_px : float
        The run's extent along ``line``, from its centre.
    """

    line: Line
    pixels: IntArray
    lo_px: float
    hi_px: float

    @property
    def length_px(self) -> float:
        """Length along the line."""
        return self.hi_px - self.lo_px


def fit_line(pieces: Sequence[IntArray]) -> Line:
    """The total-least-squares line through pieces of skeleton, their bent ends left out.

    Examples
    --------
    >>> line = fit_line([np.array([[0, k] for k in range(10)])])
    >>> line.centre.tolist(), np.abs(line.direction).round(6).tolist()
    ([0.0, 4.5], [0.0, 1.0])
    """
    middles = [_middle(np.asarray(p, dtype=np.float64)) for p in pieces]
    pts = np.concatenate(middles)
    centre = pts.mean(axis=0)
    if len(pts) < 2:
        return Line(centre, np.array([1.0, 0.0]))
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    return Line(centre, vt[0])


def _middle(pts: FloatArray) -> FloatArray:
    cut = int(TRIM * len(pts)) if len(pts) >= 8 else 0
    return pts[cut : len(pts) - cut]


def straight_runs(
    pieces: Sequence[IntArray],
    ends: Sequence[tuple[Hashable, Hashable]],
    *,
    straight_rad: float = math.radians(20.0),
) -> list[Run]:
    """Chain pieces that go straight on through the place where they meet.

    Parameters
    ----------
    pieces : sequence of ndarray of int, shape (k, 2)
        Straight pieces of skeleton, each from one end to the other.
    ends : sequence of (hashable, hashable)
        Where each piece starts and ends (a node or a bend); pieces with an equal key
        meet there.
    straight_rad : float, keyword-only
        Pieces meeting within this of straight on are one run (at most two per place).

    Returns
    -------
    list of Run
    """
    lines = [fit_line([p]) for p in pieces]
    parent = list(range(len(pieces)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for i, j in _straight_pairs(pieces, ends, lines, math.cos(straight_rad)):
        parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for k in range(len(pieces)):
        groups.setdefault(root(k), []).append(k)
    return [_run([pieces[k] for k in members]) for members in groups.values()]


def _straight_pairs(
    pieces: Sequence[IntArray],
    ends: Sequence[tuple[Hashable, Hashable]],
    lines: Sequence[Line],
    min_cos: float,
) -> list[tuple[int, int]]:
    """Pairs of pieces that go straight on where they meet, most nearly straight first."""
    at: dict[Hashable, list[tuple[int, FloatArray]]] = {}
    for k, (piece, line) in enumerate(zip(pieces, lines, strict=True)):
        out = line.direction * np.sign(line.direction @ (piece[-1] - piece[0]) or 1.0)
        at.setdefault(ends[k][0], []).append((k, out))
        at.setdefault(ends[k][1], []).append((k, -out))
    pairs: list[tuple[int, int]] = []
    for meeting in at.values():
        options = sorted(
            (float(da @ db), a, b)
            for n, (a, da) in enumerate(meeting)
            for b, db in meeting[n + 1 :]
            if a != b and da @ db <= -min_cos
        )
        used: set[int] = set()
        for _, a, b in options:
            if a not in used and b not in used:
                pairs.append((a, b))
                used |= {a, b}
    return pairs


def _run(pieces: list[IntArray]) -> Run:
    line = fit_line(pieces)
    pixels = np.concatenate(pieces)
    along = (pixels - line.centre) @ line.direction
    return Run(line, pixels, float(along.min()), float(along.max()))


def run_crossings(
    runs: Sequence[Run],
    free: BoolArray,
    *,
    min_len_px: float,
    reach_px: float,
    min_angle_rad: float = math.radians(30.0),
) -> list[Crossing]:
    """Where the lines of two long runs cross, near both and in sight of both.

    Parameters
    ----------
    runs : sequence of Run
    free : ndarray of bool, shape (rows, cols)
        The free space the skeleton was made from.
    min_len_px : float, keyword-only
        Shorter runs are not corridors and are left out.
    reach_px : float, keyword-only
        A crossing is kept if it is at most this far from the nearest pixel of each run
        and the straight line to that pixel is free.
    min_angle_rad : float, keyword-only
        Runs closer than this to parallel do not cross.

    Returns
    -------
    list of Crossing
    """
    long = [r for r in runs if r.length_px >= min_len_px]
    out: list[Crossing] = []
    for n, a in enumerate(long):
        for b in long[n + 1 :]:
            found = _crossing(a, b, free, reach_px, math.sin(min_angle_rad))
            if found is not None:
                out.append(found)
    return out


def _crossing(a: Run, b: Run, free: BoolArray, reach_px: float, min_sin: float) -> Crossing | None:
    da, db = a.line.direction, b.line.direction
    det = _cross(da, db)
    if abs(det) < min_sin:
        return None
    # centre_a + s da = centre_b + t db
    s = _cross(b.line.centre - a.line.centre, db) / det
    point = a.line.centre + s * da
    inside = False
    for run in (a, b):
        dist = np.hypot(*(run.pixels - point).T)
        k = int(np.argmin(dist))
        if dist[k] > reach_px or not clear_sight(point, run.pixels[k].astype(float), free):
            return None
        along = float((point - run.line.centre) @ run.line.direction)
        margin = min(reach_px, run.length_px / 4)
        inside |= run.lo_px + margin < along < run.hi_px - margin
    return Crossing(point, inside, min(a.length_px, b.length_px))


def _cross(u: FloatArray, v: FloatArray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def clear_sight(start: FloatArray, end: FloatArray, free: BoolArray) -> bool:
    """Whether the straight line from ``start`` to ``end`` (pixels) is free all along."""
    dist = float(np.hypot(*(end - start)))
    t = np.linspace(0.0, 1.0, max(2, int(np.ceil(2 * dist)) + 1))[:, None]
    cells = np.rint(start + t * (end - start)).astype(np.int64)
    inside = (cells >= 0).all(axis=1) & (cells < free.shape).all(axis=1)
    return bool(inside.all() and free[cells[:, 0], cells[:, 1]].all())


def merge_collinear(
    runs: Sequence[Run], *, max_off_px: float, max_angle_rad: float = math.radians(10.0)
) -> list[Run]:
    """Join runs that are one corridor: nearly parallel, the shorter along the longer's line.

    A door or a lobby can split a corridor's skeleton into runs a few degrees apart;
    joined, they get one line fitted to all their pixels.
    """
    parent = list(range(len(runs)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    def ends(run: Run) -> FloatArray:
        return run.line.centre + np.outer([run.lo_px, run.hi_px], run.line.direction)

    def off(pts: FloatArray, line: Line) -> float:
        rel = pts - line.centre
        d = line.direction
        return float(np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max())

    min_cos = math.cos(max_angle_rad)
    for i, a in enumerate(runs):
        for j in range(i + 1, len(runs)):
            b = runs[j]
            if abs(float(a.line.direction @ b.line.direction)) < min_cos:
                continue
            short, long = (a, b) if a.length_px < b.length_px else (b, a)
            if off(ends(short), long.line) <= max_off_px:
                parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for k in range(len(runs)):
        groups.setdefault(root(k), []).append(k)
    out = []
    for members in groups.values():
        if len(members) == 1:
            out.append(runs[members[0]])
            continue
        pixels = np.concatenate([runs[k].pixels for k in members])
        pts = pixels.astype(np.float64)
        centre = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
        along = (pts - centre) @ vt[0]
        out.append(Run(Line(centre, vt[0]), pixels, float(along.min()), float(along.max())))
    return out
