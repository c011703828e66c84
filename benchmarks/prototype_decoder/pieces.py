"""What the decoder observes: the log cut into straight pieces of its dead-reckoned track.

The dead-reckoned track is simplified (Ramer-Douglas-Peucker, ``simplify_track``)
so that every position lies within ``tolerance_m`` of its piece, and pieces longer than
``max_length_m`` are split.  Each piece is then one observation: how far the device moved
along its forward axis (signed: backing up is negative), which way it faced (the
travel-weighted mean heading), how well that facing is known (from how much the heading
varied inside the piece and how short the piece is: a piece cut out of the middle of a
turn says little about the hallway), and where the dead reckoning took it.

Rotating on the spot, wobble within the tolerance and stops do not cut the track; turning,
backing up and turning back do, so every place where the device may change hallway, turn
back or leave the map is a piece boundary.

Examples
--------
>>> from hallsnap import Odometry
>>> dm = np.r_[np.full(10, 1.0), 0.0, np.full(5, 1.0)]    # 10 m, a left turn, 5 m
>>> dr = np.zeros(16)
>>> dr[10] = np.pi / 2
>>> p = cut_pieces(Odometry(np.arange(16.0), dm, dr), max_length_m=6.0)
>>> p.length_m.tolist(), np.degrees(p.facing_rad).round().tolist()
([5.0, 5.0, 5.0], [0.0, 0.0, 90.0])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.chords import simplify_track
from hallsnap.errors import SnapError
from hallsnap.odometry import Odometry

__all__ = ["MAX_PIECE_M", "TOLERANCE_M", "WOBBLE_M", "Pieces", "cut_pieces"]

TOLERANCE_M = 0.3  # farthest a dead-reckoned position may lie from its piece
MAX_PIECE_M = 4.0  # longer pieces are split: where an event may happen between turns
CHORD_FACING = 0  # 1: a piece faces its chord's direction (spins inside it do not count)
WOBBLE_M = 0.4  # sideways weave within a hallway: a piece this long has a facing known to ~1 rad

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Pieces:
    """A log cut into straight pieces (arrays of one row per piece).

    Attributes
    ----------
    i_start, i_end : ndarray of int, shape (k,)
        Piece ``j`` holds samples ``i_start[j]:i_end[j]``; together they cover the log.
    length_m : ndarray, shape (k,)
        Net motion along the forward axis (``sum(dm)``; negative backing up).
    travel_m : ndarray, shape (k,)
        ``sum(|dm|)``.
    facing_rad : ndarray, shape (k,)
        Travel-weighted mean heading of the dead reckoning (from heading 0 at the start),
        wrapped.
    spread_rad : ndarray, shape (k,)
        How much the heading varied within the piece (travel-weighted circular spread),
        plus what a sideways wobble of ``WOBBLE_M`` makes of a piece this short.
    dxy_m : ndarray, shape (k, 2)
        Where the dead reckoning moved over the piece, in its own frame.
    run_m, left_rad, right_rad : ndarray, shape (k,)
        From the middle of the piece before (the start, for the first) to the middle of
        this one: the signed distance driven, and the rotation measured to the left
        (>= 0) and to the right (<= 0).
    """

    i_start: IntArray
    i_end: IntArray
    length_m: FloatArray
    travel_m: FloatArray
    facing_rad: FloatArray
    spread_rad: FloatArray
    dxy_m: FloatArray
    run_m: FloatArray
    left_rad: FloatArray
    right_rad: FloatArray

    def __len__(self) -> int:
        return int(self.i_start.size)


def cut_pieces(
    odometry: Odometry,
    *,
    tolerance_m: float = TOLERANCE_M,
    max_length_m: float = MAX_PIECE_M,
) -> Pieces:
    """Cut ``odometry`` into straight pieces of its dead-reckoned track.

    Raises
    ------
    SnapError
        If ``tolerance_m`` or ``max_length_m`` is not positive and finite.
    """
    for name, value in (("tolerance_m", tolerance_m), ("max_length_m", max_length_m)):
        if not (np.isfinite(value) and value > 0):
            raise SnapError(f"{name}: expected a positive finite distance, got {value}")
    x, y, theta = odometry.dead_reckon(0.0, 0.0, 0.0)
    px, py = np.r_[0.0, x], np.r_[0.0, y]  # before every sample, and after the last
    cut = _split_long(simplify_track(px, py, tolerance_m), np.abs(odometry.dm), max_length_m)
    a, b = cut[:-1], cut[1:]
    w = np.abs(odometry.dm)
    mid = theta - odometry.dr / 2  # the heading each sample moved along
    c, s = _piece_sums(w * np.cos(mid), a, b), _piece_sums(w * np.sin(mid), a, b)
    travel = _piece_sums(w, a, b)
    still = travel <= 1e-12
    # a piece that does not move faces the heading at its middle
    at = np.minimum((a + b) // 2, theta.size - 1)
    c = np.where(still, np.cos(theta[at]), c)
    s = np.where(still, np.sin(theta[at]), s)
    resultant = np.hypot(c, s) / np.where(still, 1.0, travel)
    spread = np.sqrt(np.maximum(-2.0 * np.log(np.clip(resultant, 1e-12, 1.0)), 0.0))
    wobble = WOBBLE_M / np.maximum(travel, WOBBLE_M)
    run, left, right = _between_middles(odometry, a, b)
    facing = np.arctan2(s, c)
    length = _piece_sums(odometry.dm, a, b)
    if CHORD_FACING:
        dx, dy = np.diff(px[cut]), np.diff(py[cut])
        chord = np.hypot(dx, dy)
        course = np.arctan2(dy, dx) + np.where(length < 0, np.pi, 0.0)
        course = np.arctan2(np.sin(course), np.cos(course))
        use = chord > 0.3
        facing = np.where(use, course, facing)
        spread = np.where(use, np.arctan2(tolerance_m, np.maximum(chord, 1e-9)), spread)
    return Pieces(
        i_start=a,
        i_end=b,
        length_m=length,
        travel_m=travel,
        facing_rad=facing,
        spread_rad=np.hypot(spread, wobble),
        dxy_m=np.column_stack([np.diff(px[cut]), np.diff(py[cut])]),
        run_m=run,
        left_rad=left,
        right_rad=right,
    )


def _between_middles(
    odometry: Odometry, a: IntArray, b: IntArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Distance and left and right rotation from each piece's middle to the next one's.

    A piece's middle is where half its travel is done; the first is from the start.
    """
    dm, dr = odometry.dm, odometry.dr
    driven = np.r_[0.0, np.cumsum(np.abs(dm))]
    mid = np.searchsorted(driven, 0.5 * (driven[a] + driven[b]))
    mid = np.clip(mid, 0, dm.size)
    prev = np.r_[0, mid[:-1]]
    moved = np.r_[0.0, np.cumsum(dm)]
    left = np.r_[0.0, np.cumsum(np.maximum(dr, 0.0))]
    right = np.r_[0.0, np.cumsum(np.minimum(dr, 0.0))]
    return moved[mid] - moved[prev], left[mid] - left[prev], right[mid] - right[prev]


def _piece_sums(values: FloatArray, a: IntArray, b: IntArray) -> FloatArray:
    """``values[a[j]:b[j]].sum()`` for every piece (the pieces cover ``values`` in order)."""
    total = np.r_[0.0, np.cumsum(values)]
    return np.asarray(total[b] - total[a], dtype=np.float64)


def _split_long(cut: IntArray, travel: FloatArray, max_length_m: float) -> IntArray:
    """``cut`` with every piece longer than ``max_length_m`` split into equal lengths."""
    driven = np.r_[0.0, np.cumsum(travel)]
    length = driven[cut[1:]] - driven[cut[:-1]]
    parts = np.maximum(1, np.ceil(length / max_length_m - 1e-9)).astype(np.int64)
    if (parts == 1).all():
        return cut
    extra = []
    for j in np.flatnonzero(parts > 1):
        goal = driven[cut[j]] + length[j] * np.arange(1, parts[j]) / parts[j]
        extra.append(np.searchsorted(driven, goal))
    inner = np.concatenate(extra)
    out = np.unique(np.r_[cut, inner])
    return out.astype(np.int64)
