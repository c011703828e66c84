"""Pose logs as readers find them, and the repair of timestamps that jitter backwards.

Logs of real robots are poses (``t, x, y, theta``) more often than increments.  The
readers of :mod:`hallsnap.io.carmen`, :mod:`hallsnap.io.tum` and :mod:`hallsnap.io.rosbag`
return them as :class:`Poses`, which :meth:`Poses.to_odometry` turns into an
:class:`~hallsnap.Odometry`.

Time stamps written by a logger on a busy machine sometimes go backwards by a fraction
of a second (the Intel Research Lab log does so 602 times, by up to 0.9 s, because its
logger printed microseconds without leading zeros).  :func:`repair_jitter` raises each
such time to the running maximum, so that the samples keep their order and the pose
they carry, and logs one warning with the count.  A step back of ``max_jitter_s`` or
more is not jitter but a joined or corrupt log, and stays an error naming the line.

Examples
--------
>>> import numpy as np
>>> t = repair_jitter([0.0, 0.2, 0.1, 0.3], source="log", where=lambda i: f"row {i}")
>>> t.tolist()
[0.0, 0.2, 0.2, 0.3]
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.errors import OdometryError
from hallsnap.odometry import Odometry

__all__ = ["MAX_JITTER_S", "Poses", "repair_jitter", "yaw_of_quaternion"]

FloatArray = NDArray[np.float64]
MAX_M = 1e8  # positions beyond are no positions (hallsnap.io.text.MAX_COORDINATE_M)

MAX_JITTER_S = 1.0
"""Default bound on a repairable step back in time (s).

A microsecond field printed without leading zeros puts a time at most 0.9 s ahead of
where it belongs, so the default repairs every such error and nothing larger.
"""

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, eq=False)
class Poses:
    """Logged poses, one per sample.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time (s), never decreasing.
    x, y : ndarray, shape (n,)
        Position (m) in the log's own frame.
    theta : ndarray, shape (n,)
        Heading (rad), counter-clockwise from +x, as logged (not necessarily wrapped).
    """

    t: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray

    def __post_init__(self) -> None:
        arrays = [np.array(getattr(self, k), dtype=np.float64) for k in ("t", "x", "y", "theta")]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
            shapes = ", ".join(str(a.shape) for a in arrays)
            raise OdometryError(f"expected t, x, y, theta of one 1-D shape, got {shapes}")
        for name, a in zip("xy", arrays[1:3], strict=True):
            largest = float(np.nanmax(np.abs(a), initial=0.0))
            if largest > MAX_M:
                raise OdometryError(
                    f"{name}: expected positions within {MAX_M:g} m, got up to {largest:.3g}"
                )
        for name, a in zip(("t", "x", "y", "theta"), arrays, strict=True):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return int(self.t.size)

    def to_odometry(self) -> Odometry:
        """The increments between consecutive poses (:meth:`hallsnap.Odometry.from_poses`).

        Examples
        --------
        >>> Poses([0, 1], [0, 2], [0, 0], [0, 0]).to_odometry().dm.tolist()
        [0.0, 2.0]
        """
        return Odometry.from_poses(self.t, self.x, self.y, self.theta)


def repair_jitter(
    t: ArrayLike,
    *,
    source: str,
    where: Callable[[int], str],
    max_jitter_s: float = MAX_JITTER_S,
) -> FloatArray:
    """Repair times that jitter: isolated spikes lowered, small steps back raised.

    A single time above the next two while its neighbours are in order (a stamp printed
    wrongly, say) is moved to its neighbours' midpoint, so that it does not hold back the
    samples after it; what still goes backwards by less than ``max_jitter_s`` is raised to
    the running maximum.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times (s) in log order.
    source : str, keyword-only
        What the times came from, for messages: a file name, say.
    where : callable, keyword-only
        Where sample ``i`` is in ``source``, e.g. ``lambda i: f"line {lines[i]}"``.
    max_jitter_s : float, keyword-only
        The smallest step back (below the running maximum) that is an error.

    Returns
    -------
    ndarray, shape (n,)
        A new array; the input is not changed.  When any time was raised, one warning
        on the ``hallsnap.io.poses`` logger gives the count and the largest step.

    Raises
    ------
    OdometryError
        A time ``max_jitter_s`` or more below an earlier one; the message names it.
    """
    times = np.array(t, dtype=np.float64)
    spikes = _lower_spikes(times)
    peak = np.maximum.accumulate(times)
    back = peak - times
    if back.size == 0 or not back.max() > 0:
        if spikes:
            logger.warning(
                "%s: %d isolated timestamp spike%s lowered to their neighbours' midpoint",
                source,
                spikes,
                "" if spikes == 1 else "s",
            )
        return times
    worst = int(np.argmax(back >= max_jitter_s)) if back.max() >= max_jitter_s else -1
    if worst >= 0:
        raise OdometryError(
            f"{source} {where(worst)}: time goes back {back[worst]:.6g} s "
            f"(t = {times[worst]:.6f} after {peak[worst]:.6f}); steps back below "
            f"{max_jitter_s:g} s are repaired as jitter, larger ones are refused"
        )
    count = int(np.count_nonzero(back > 0)) + spikes
    first = int(np.argmax(back > 0))
    logger.warning(
        "%s: %d timestamp%s went backwards by up to %.3f s (jitter, the first at %s); raised "
        "to the running maximum",
        source,
        count,
        "" if count == 1 else "s",
        float(back.max()),
        where(first),
    )
    return peak


def _lower_spikes(times: FloatArray) -> int:
    """Lower, in place, every time that would hold back two or more samples.

    It goes to the midpoint of its neighbours; one that holds back a single sample is left
    to the running maximum.
    """
    if times.size < 4:
        return 0
    before, now, after, later = times[:-3], times[1:-2], times[2:-1], times[3:]
    spike = np.flatnonzero((now > later) & (now > after) & (before <= after)) + 1
    times[spike] = (times[spike - 1] + times[spike + 1]) / 2
    return int(spike.size)


def yaw_of_quaternion(qx: ArrayLike, qy: ArrayLike, qz: ArrayLike, qw: ArrayLike) -> FloatArray:
    """The rotation about +z (rad, in (-pi, pi]) of orientation quaternions.

    The z-y-x (yaw, pitch, roll) Euler yaw.  The quaternions need not be normalised:
    both arguments of the arctangent scale with the squared norm.

    Examples
    --------
    >>> float(yaw_of_quaternion(0.0, 0.0, 2.0, 2.0).round(4))
    1.5708
    """
    q = np.stack(np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (qx, qy, qz, qw))))
    scale = np.max(np.abs(q), axis=0)
    x, y, z, w = q / np.where(scale > 0, scale, 1.0)  # no overflow squaring huge components
    return np.asarray(np.arctan2(2 * (w * z + x * y), w * w + x * x - y * y - z * z))
