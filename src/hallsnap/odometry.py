"""Relative odometry and dead reckoning (paper, section 3).

An odometry update ``u = {dm, dr}`` is the forward motion (m) and the rotation (rad) since
the previous update.  :class:`Odometry` holds a log of them as three equal-length arrays;
:meth:`Odometry.from_poses` turns logged poses into increments, and
:meth:`Odometry.dead_reckon` integrates them back into poses from a start pose.

Examples
--------
>>> import numpy as np
>>> from hallsnap import Odometry
>>> odo = Odometry(np.arange(4.0), np.array([0.0, 1.0, 1.0, 0.0]),
...                np.array([0.0, 0.0, 0.0, np.pi / 2]))
>>> x, y, theta = odo.dead_reckon(0.0, 0.0, 0.0)
>>> x.tolist(), theta[-1].round(4).item()
([0.0, 1.0, 2.0, 2.0], 1.5708)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hallsnap.errors import OdometryError
from hallsnap.geometry import wrap_angle

__all__ = ["Odometry"]

FloatArray = NDArray[np.float64]

MAX_INCREMENT = 1e8
"""Largest ``dm`` (m) or ``dr`` (rad) of one sample: beyond it dead reckoning overflows
(a step of 1e8 m is no odometry, and 1e8 rad sixteen million turns)."""


def _as_vector(name: str, values: ArrayLike) -> FloatArray:
    a = np.array(values, dtype=np.float64, copy=True)
    if a.ndim != 1:
        raise OdometryError(f"{name}: expected a 1-D array, got shape {a.shape}")
    a.setflags(write=False)
    return a


def first_invalid(t: FloatArray, *columns: tuple[str, FloatArray]) -> tuple[int, str] | None:
    """Return ``(row, reason)`` for the first non-finite value or backwards time step.

    ``None`` when every value is finite and ``t`` never decreases.  Used by the
    constructor and by file readers, which turn the row into a line number.
    """
    bad = [
        (int(np.argmax(~np.isfinite(a))), f"{name} is {a[np.argmax(~np.isfinite(a))]}")
        for name, a in (("t", t), *columns)
        if not np.isfinite(a).all()
    ]
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        bad.append((i, f"time goes backwards: t = {t[i]:.6g} after {t[i - 1]:.6g}"))
    return min(bad) if bad else None


@dataclass(frozen=True, slots=True, eq=False)
class Odometry:
    """A log of odometry increments.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times in seconds, never decreasing.
    dm : array_like, shape (n,)
        Forward motion since the previous sample, metres (negative when reversing).
    dr : array_like, shape (n,)
        Rotation since the previous sample, radians, counter-clockwise positive.

    Raises
    ------
    OdometryError
        Arrays of different lengths, fewer than two samples, non-finite values, or time
        going backwards.
    """

    t: FloatArray
    dm: FloatArray
    dr: FloatArray

    def __post_init__(self) -> None:
        t, dm, dr = (_as_vector(k, getattr(self, k)) for k in ("t", "dm", "dr"))
        if not t.size == dm.size == dr.size:
            raise OdometryError(
                f"expected t, dm and dr of equal length, got {t.size}, {dm.size}, {dr.size}"
            )
        if t.size < 2:
            raise OdometryError(f"expected at least 2 odometry samples, got {t.size}")
        problem = first_invalid(t, ("dm", dm), ("dr", dr))
        if problem is not None:
            raise OdometryError(f"sample {problem[0]}: {problem[1]}")
        for name, a in (("dm", dm), ("dr", dr)):
            if np.abs(a).max() > MAX_INCREMENT:
                k = int(np.argmax(np.abs(a)))
                raise OdometryError(
                    f"sample {k}: {name} is {a[k]:.3g}; expected at most {MAX_INCREMENT:g} "
                    "in size (metres or radians since the sample before)"
                )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "dm", dm)
        object.__setattr__(self, "dr", dr)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def duration_s(self) -> float:
        """Time from the first sample to the last."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_poses(cls, t: ArrayLike, x: ArrayLike, y: ArrayLike, theta: ArrayLike) -> Odometry:
        """Turn logged poses into increments.

        ``dm`` is the displacement between consecutive poses projected on their mean
        heading (so reversing gives negative ``dm``; sideways slip is dropped), ``dr`` the
        wrapped heading change.  The first sample gets ``dm = dr = 0``.

        Examples
        --------
        >>> odo = Odometry.from_poses([0, 1, 2], [0, 1, 1], [0, 0, 1], [0, 0, np.pi / 2])
        >>> odo.dm.round(4).tolist(), odo.dr.round(4).tolist()
        ([0.0, 1.0, 0.7071], [0.0, 0.0, 1.5708])
        """
        px, py, pth = (np.asarray(v, dtype=np.float64) for v in (x, y, theta))
        dth = wrap_angle(np.diff(pth))
        mid = pth[:-1] + dth / 2
        dm = np.diff(px) * np.cos(mid) + np.diff(py) * np.sin(mid)
        times = np.asarray(t, dtype=np.float64)
        return cls(times, np.concatenate([[0.0], dm]), np.concatenate([[0.0], dth]))

    def dead_reckon(
        self, x0_m: float, y0_m: float, heading0_rad: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Integrate the increments from a start pose (vectorised).

        Each sample rotates by ``dr`` and moves ``dm`` along the mean of the headings
        before and after the rotation (the midpoint rule; the paper's formula uses the
        heading after it, which differs only while turning and moving at once).

        Returns
        -------
        x, y, theta : ndarray, shape (n,)
            Pose after every sample; ``theta`` is unwrapped (cumulative).
        """
        theta = np.cumsum(self.dr)
        theta += heading0_rad
        mid = self.dr / 2
        np.subtract(theta, mid, out=mid)
        return (
            _integrate(self.dm, np.cos(mid), x0_m),
            _integrate(self.dm, np.sin(mid), y0_m),
            theta,
        )


def _integrate(dm: FloatArray, direction: FloatArray, start: float) -> FloatArray:
    """``start + cumsum(dm * direction)``, in place in ``direction`` (one array, not three)."""
    np.multiply(dm, direction, out=direction)
    np.cumsum(direction, out=direction)
    direction += start
    return direction
