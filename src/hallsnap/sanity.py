"""Checks of input that is well formed but dubious.

An error where no answer can be right, a warning where the answer may be wrong.  A snap
always returns a path; these checks keep it from being a confident wrong one.

- :func:`check_odometry`: time that does not advance, or so little that the device
  would move faster than anything indoors (an error); angles that look like degrees (a
  warning: a rotation rate no device turns at).
- :func:`check_overlap`: readings taken on another clock than the path's (an error when
  none falls within its time span, a warning when some do not).
- :func:`describe_map_faults`: a map that ``hallsnap map check`` would fault for parts
  no hallway joins or hallways crossing without an intersection (a path cannot cross
  between the parts, nor turn at such a crossing).

Warnings go to the ``hallsnap.sanity`` logger; the command line prints them on stderr
as ``warning: ...``.

Examples
--------
>>> import numpy as np
>>> from hallsnap import Odometry
>>> check_odometry(Odometry(np.zeros(3), np.ones(3), np.zeros(3)), source="odo.csv")
Traceback (most recent call last):
...
hallsnap.errors.OdometryError: odo.csv: time never advances: all 3 samples at t = 0 s; ...
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry

__all__ = [
    "MAX_SPEED_MPS",
    "MAX_TURN_RATE_RAD_S",
    "check_odometry",
    "check_overlap",
    "describe_map_faults",
]

logger = logging.getLogger(__name__)

MAX_SPEED_MPS = 50.0
"""Fastest mean speed a log may imply (m/s).  People walk at 1-2 m/s and indoor robots
drive at 0.3-2 m/s; 50 m/s (180 km/h) is no indoor device, but what times in
nanoseconds read as seconds give (10**9 times too fast), or distances in millimetres
(1,000 times)."""

MAX_TURN_RATE_RAD_S = 4 * np.pi
"""Fastest turn (rad/s) a log may show without a warning: two full turns a second.
Robots turn at up to about 3 rad/s, a person about 6; a 90 degree turn logged in degrees
but read as radians turns 90 rad, some 30 rad/s over the second or so it takes."""

TURN_WINDOW_S = 1.0  # the rotation rate is measured over this long (or two samples)


def check_odometry(odometry: Odometry, *, source: str) -> None:
    """Refuse a log whose time does not advance; warn if its angles look like degrees.

    Raises
    ------
    OdometryError
        All samples at one time, or a mean speed above :data:`MAX_SPEED_MPS`.
    """
    t, n = odometry.t, len(odometry)
    duration = float(t[-1] - t[0])
    if duration <= 0:
        raise OdometryError(
            f"{source}: time never advances: all {n} samples at t = {t[0]:.6g} s; expected seconds"
        )
    travel = float(np.abs(odometry.dm).sum())
    if travel / duration > MAX_SPEED_MPS:
        raise OdometryError(
            f"{source}: the log moves {travel:.4g} m in {duration:.4g} s "
            f"({travel / duration:.3g} m/s); expected an indoor speed (at most "
            f"{MAX_SPEED_MPS:g} m/s): are the times in seconds and the distances in metres?"
        )
    rate = peak_turn_rate(odometry.t, odometry.dr)
    if rate > MAX_TURN_RATE_RAD_S:
        logger.warning(
            "%s: the heading turns at up to %.3g rad/s (%.1f turns a second); no device "
            "turns that fast: are the angles in degrees? hallsnap reads radians",
            source,
            rate,
            rate / (2 * np.pi),
        )


def peak_turn_rate(t: NDArray[np.float64], dr: NDArray[np.float64]) -> float:
    """The largest rotation rate (rad/s) over any window of ``TURN_WINDOW_S``.

    Windows are at least two sample steps long, so a slow log is measured between
    samples.

    Examples
    --------
    >>> t = np.arange(0, 5, 0.05)
    >>> round(peak_turn_rate(t, np.full(t.size, 0.05)), 3)  # 1 rad/s
    1.0
    """
    if t.size < 2:
        return 0.0
    step = float(np.median(np.diff(t)))
    window = max(TURN_WINDOW_S, 2 * step)
    heading = np.cumsum(dr)
    end = np.searchsorted(t, t + window, side="right") - 1
    turned = np.abs(heading[end] - heading)
    span = np.maximum(t[end] - t, window)
    return float(np.max(turned / span))


def check_overlap(
    t_readings: NDArray[np.float64],
    t_start: float,
    t_end: float,
    *,
    source: str,
    allow_none: bool = False,
) -> None:
    """Refuse readings none of which falls within ``[t_start, t_end]``; warn if some do not.

    Raises
    ------
    OdometryError
        No reading within the span (readings on another clock?), unless ``allow_none``.

    Examples
    --------
    >>> check_overlap(np.array([1e9, 1e9 + 1]), 0.0, 60.0, source="r.csv")
    Traceback (most recent call last):
    ...
    hallsnap.errors.OdometryError: r.csv: none of the 2 readings (t 1e+09 to 1e+09 s) ...
    """
    inside = (t_readings >= t_start) & (t_readings <= t_end)
    n, k = t_readings.size, int(np.count_nonzero(inside))
    if k == n:
        return
    span = f"the log's time span ({t_start:.6g} to {t_end:.6g} s)"
    if k == 0 and not allow_none:
        raise OdometryError(
            f"{source}: none of the {n} readings (t {t_readings.min():.6g} to "
            f"{t_readings.max():.6g} s) falls within {span}: are they on another clock? "
            "(--allow-unlocated writes them anyway)"
        )
    logger.warning(
        "%s: %d of %d readings fall outside %s and get no position", source, n - k, n, span
    )


def describe_map_faults(hmap: HallwayMap) -> str | None:
    """What ``hallsnap map check`` would fault in ``hmap`` that misleads a snap, or None.

    Parts that no hallway joins (a path cannot cross between them) and hallways that
    cross without an intersection (a path cannot turn there); short hallways and
    near-duplicate points do no such harm.

    Examples
    --------
    >>> plus = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0), ("C", 5, -5),
    ...                                 ("D", 5, 5)], [("A", "B"), ("C", "D")])
    >>> print(describe_map_faults(plus))
    the map is in 2 parts no hallway joins; 1 pair of hallways cross without an intersection
    """
    from hallsnap.floorplan.check import crossing_pairs, map_parts

    parts = int(map_parts(hmap).max()) + 1
    crossings = len(crossing_pairs(hmap)[0])
    faults = []
    if parts > 1:
        faults.append(f"the map is in {parts} parts no hallway joins")
    if crossings:
        pairs = "pair of hallways cross" if crossings == 1 else "pairs of hallways cross"
        faults.append(f"{crossings} {pairs} without an intersection")
    return "; ".join(faults) or None
