"""Chord segmentation: cut an odometry log where its dead-reckoned track bends.

:func:`hallsnap.segment_turns` cuts a log where the device *rotates*; a robot that turns on
the spot, wobbles, or drives a diagonal across a corner rotates where it does not change
its course, and the reverse.  :func:`segment_chords` looks at the *track* instead: the
dead-reckoned positions are simplified by the Ramer-Douglas-Peucker algorithm, which keeps
the fewest vertices such that no position is farther than ``tolerance_m`` from the
polyline through them (distances to its pieces as line segments, so that a turn back
along the same line is kept), and each piece between two vertices is a :class:`Segment` whose
``dM`` is its chord (the straight-line distance, not the travel) and whose ``dR`` is the
change of chord direction.  Rotating in place, backing up and turning back all show as
changes of direction of motion, which is what a hallway map constrains.

The track is integrated from heading 0, so the first segment's ``dR`` is the direction of
its chord from the start heading, as the searches expect of a first segment.

Examples
--------
>>> import numpy as np
>>> from hallsnap import Odometry
>>> dm = np.r_[np.full(10, 1.0), 0.0, np.full(5, 1.0)]    # 10 m, a left turn, 5 m
>>> dr = np.zeros(16)
>>> dr[10] = np.pi / 2
>>> segs = segment_chords(Odometry(np.arange(16.0), dm, dr))
>>> [(round(s.length_m, 3), round(s.turn_rad, 3), s.i_start, s.i_end) for s in segs]
[(10.0, 0.0, 0, 10), (5.0, 1.571, 10, 16)]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError
from hallsnap.geometry import wrap_angle
from hallsnap.odometry import Odometry
from hallsnap.segment import Segment

__all__ = ["CHORD_TOLERANCE_M", "segment_chords", "simplify_track"]

CHORD_TOLERANCE_M = 0.4  # farthest a position may lie from its chord (real logs: 0.3-0.5)

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def segment_chords(
    odometry: Odometry, *, tolerance_m: float = CHORD_TOLERANCE_M
) -> tuple[Segment, ...]:
    """Cut ``odometry`` into the chords of its simplified dead-reckoned track.

    Parameters
    ----------
    odometry : Odometry
    tolerance_m : float, keyword-only
        Farthest (m) any dead-reckoned position may be from the chord of its segment.

    Returns
    -------
    tuple of Segment
        In order, covering every sample: segment ``k`` holds samples
        ``i_start:i_end``; ``length_m`` is its chord, ``turn_rad`` the change of chord
        direction from the one before (from heading 0 for the first).

    Raises
    ------
    OdometryError
        If ``tolerance_m`` is not a positive finite distance.
    """
    if not (np.isfinite(tolerance_m) and tolerance_m > 0):
        raise OdometryError(f"tolerance_m: expected a positive finite distance, got {tolerance_m}")
    x, y, _ = odometry.dead_reckon(0.0, 0.0, 0.0)
    px, py = np.r_[0.0, x], np.r_[0.0, y]  # the position before every sample, and the last
    cut = simplify_track(px, py, tolerance_m)
    dx, dy = np.diff(px[cut]), np.diff(py[cut])
    chord = np.hypot(dx, dy)
    course = np.arctan2(dy, dx)
    turn = wrap_angle(np.diff(np.r_[0.0, course]))
    t = odometry.t
    return tuple(
        Segment(k, float(chord[k]), float(turn[k]), int(a), int(b), float(t[a]), float(t[b - 1]))
        for k, (a, b) in enumerate(zip(cut[:-1].tolist(), cut[1:].tolist(), strict=True))
    )


def simplify_track(x: FloatArray, y: FloatArray, tolerance_m: float) -> IntArray:
    """Indices of the Ramer-Douglas-Peucker vertices of the polyline ``(x, y)``.

    The first and last point are always kept; then, in every piece, the point farthest
    from its chord (the line segment between the piece's ends) while more than
    ``tolerance_m`` from it.

    Examples
    --------
    >>> simplify_track(np.array([0, 1, 2, 3, 4.0]), np.array([0, 0.1, 2, 0.1, 0]), 0.5)
    array([0, 1, 2, 3, 4])
    >>> simplify_track(np.array([0, 1, 2, 3, 4.0]), np.array([0, 0.1, 0, 0.1, 0]), 0.5)
    array([0, 4])
    """
    n = x.size
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        d = _distances(x[a : b + 1], y[a : b + 1])
        i = int(np.argmax(d))
        if d[i] > tolerance_m:
            far = a + 1 + i
            keep[far] = True
            stack.extend([(a, far), (far, b)])
    return np.flatnonzero(keep).astype(np.int64)


def _distances(x: FloatArray, y: FloatArray) -> FloatArray:
    """Distances of the inner points of a piece from the chord between its ends.

    From the chord as a line *segment*: a point beyond its ends (the track went on and
    came back, a turn back along the same line) is as far as from the nearer end.
    """
    dx, dy = x[-1] - x[0], y[-1] - y[0]
    rx, ry = x[1:-1] - x[0], y[1:-1] - y[0]
    squared = dx * dx + dy * dy
    along = np.clip((rx * dx + ry * dy) / squared, 0.0, 1.0) if squared > 0 else 0.0
    return np.asarray(np.hypot(rx - along * dx, ry - along * dy), dtype=np.float64)
