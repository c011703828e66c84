"""Which samples of a long log to draw: thinning lines for display (numpy only).

A day of 20 Hz odometry is two million samples; a browser draws a line of twenty
thousand points without effort and a line of two million not at all.  :func:`thin_line`
keeps the samples that carry the line's *shape*, and some evenly spread in time so that
pointing anywhere along it finds a sample near by:

1. every ``k``-th sample, down to at most :data:`PRE_THIN_POINTS` (200,000), keeping the
   first and last of every stretch of finite positions and every break the caller names;
2. of those, the Ramer-Douglas-Peucker vertices (as :func:`hallsnap.chords.simplify_track`
   finds them, but all pieces split at once in numpy: fast on noisy tracks) within
   :data:`SHAPE_TOLERANCE` of the line's extent (1/5000: a tenth of a pixel of a line
   drawn 500 pixels across), the tolerance doubled until at most ``max_points`` remain;
3. and :data:`EVEN_POINTS` (4,000) samples evenly spread over the log (vertices from the
   start of step 2, so that its pieces are short);
4. and the first sample of every stretch without a position: a line drawn through the
   samples kept breaks there, as it does through all of them, rather than bridging it.

Examples
--------
>>> x = np.r_[np.linspace(0, 10, 1001), np.full(1000, 10.0)]  # 10 m east, then north
>>> y = np.r_[np.zeros(1001), np.linspace(0.01, 10, 1000)]
>>> thin_line(x, y, even_points=0).tolist()              # the ends and the corner
[0, 1000, 2000]
>>> thin_line(x, y, even_points=5).tolist()
[0, 500, 1000, 1500, 2000]
>>> thin_line(x, y, even_points=0, breaks=np.array([7])).tolist()
[0, 7, 1000, 2000]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["EVEN_POINTS", "MAX_LINE_POINTS", "PRE_THIN_POINTS", "SHAPE_TOLERANCE", "thin_line"]

PRE_THIN_POINTS = 200_000  # RDP on more than this costs seconds; 2 M at 20 Hz: a sample per 0.5 s
MAX_LINE_POINTS = 20_000  # a line an SVG plot draws and redraws smoothly
SHAPE_TOLERANCE = 1 / 5000  # of the line's extent: a tenth of a pixel 500 pixels across
EVEN_POINTS = 4_000  # hover and the time slider find a sample within 1/4000 of the log

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def thin_line(
    x: FloatArray,
    y: FloatArray,
    *,
    breaks: IntArray | None = None,
    max_points: int = MAX_LINE_POINTS,
    even_points: int = EVEN_POINTS,
) -> IntArray:
    """Indices (sorted) of the samples of the line ``(x, y)`` to draw.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Positions (m); NaN where a sample has none (the line breaks there).
    breaks : ndarray of int, optional, keyword-only
        Samples always kept (where the caller splits the line into pieces).
    max_points : int, keyword-only
        Most shape vertices kept (before the ``even_points`` are added).
    even_points : int, keyword-only
        Samples evenly spread over the log, kept on top of the shape.

    Returns
    -------
    ndarray of int
        At most ``max_points + even_points + len(breaks)`` indices, roughly (the ends of
        stretches of finite positions, and the first sample of each stretch between them,
        are kept too).
    """
    n = x.size
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    step = max(1, -(-n // PRE_THIN_POINTS))
    finite = np.isfinite(x) & np.isfinite(y)
    edges = _stretch_ends(finite)
    even = np.linspace(0, n - 1, min(even_points, n)).round().astype(np.int64)
    forced = np.union1d(edges, even if breaks is None else np.union1d(even, breaks))
    coarse = np.union1d(np.arange(0, n, step), forced)
    shape = _shape(x, y, coarse, forced.astype(np.int64), max_points)
    return np.union1d(shape, _gap_starts(finite)).astype(np.int64)


def _stretch_ends(finite: NDArray[np.bool_]) -> IntArray:
    """The first and last sample of every stretch of finite positions."""
    change = np.flatnonzero(np.diff(finite.astype(np.int8)))
    starts = np.r_[0, change + 1]
    ends = np.r_[change, finite.size - 1]
    return np.union1d(starts[finite[starts]], ends[finite[ends]]).astype(np.int64)


def _gap_starts(finite: NDArray[np.bool_]) -> IntArray:
    """The first sample of every stretch without a position."""
    starts = np.r_[0, np.flatnonzero(np.diff(finite.astype(np.int8))) + 1]
    return np.asarray(starts[~finite[starts]], dtype=np.int64)


def _shape(
    x: FloatArray, y: FloatArray, coarse: IntArray, forced: IntArray, max_points: int
) -> IntArray:
    """The RDP vertices of the ``coarse`` samples, with a tolerance that keeps few enough.

    The ``forced`` samples are vertices from the start: the evenly spread ones cut a
    long log into short pieces, so that a track that comes back over itself (a day of
    rounds) does not make a piece that takes a pass per round to split.
    """
    cx, cy = x[coarse], y[coarse]
    finite = np.isfinite(cx) & np.isfinite(cy)
    if not finite.any():
        return forced
    extent = max(float(np.ptp(cx[finite])), float(np.ptp(cy[finite])), 1e-3)
    tolerance = SHAPE_TOLERANCE * extent
    start = np.searchsorted(coarse, forced)
    while (kept := _simplify(cx, cy, start, tolerance, max_points + start.size)) is None:
        tolerance *= 2
    return coarse[kept]


def _simplify(
    x: FloatArray, y: FloatArray, start: IntArray, tolerance: float, limit: int
) -> IntArray | None:
    """The RDP vertices of ``(x, y)``, from the vertices ``start``; None past ``limit``.

    Every piece between two vertices is split, all pieces at once, at its point farthest
    from its chord (as a line segment, as :func:`hallsnap.chords.simplify_track`
    measures) while that is more than ``tolerance``; samples without a position never
    split a piece.  So each pass costs a few numpy operations over all samples, however
    many pieces there are.
    """
    n = x.size
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    keep[start] = True
    valid = np.isfinite(x) & np.isfinite(y)
    while True:
        v = np.flatnonzero(keep)
        if v.size > limit:
            return None
        if v.size < 2:
            return v.astype(np.int64)
        piece = np.minimum(np.cumsum(keep) - 1, v.size - 2)
        d = _from_chords(x, y, v[piece], v[piece + 1])
        d[~valid | keep] = 0.0
        farthest = np.maximum.reduceat(d, v[:-1])[piece]
        split = np.flatnonzero((d > tolerance) & (d == farthest))
        if not split.size:
            return v.astype(np.int64)
        first = np.unique(piece[split], return_index=True)[1]
        keep[split[first]] = True


def _from_chords(x: FloatArray, y: FloatArray, a: IntArray, b: IntArray) -> FloatArray:
    """Each sample's distance from the line segment between samples ``a`` and ``b``."""
    with np.errstate(invalid="ignore"):
        dx, dy = x[b] - x[a], y[b] - y[a]
        rx, ry = x - x[a], y - y[a]
        squared = dx * dx + dy * dy
        along = np.clip((rx * dx + ry * dy) / np.where(squared > 0, squared, 1.0), 0.0, 1.0)
        d = np.hypot(rx - along * dx, ry - along * dy)
    return np.nan_to_num(np.asarray(d, dtype=np.float64), nan=0.0)
