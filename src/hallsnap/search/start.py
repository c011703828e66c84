"""Where snapping starts: an intersection with or without a heading, or a free pose.

A :class:`Start` is resolved against a map: the intersection the first move leaves from,
the heading the device has there, and, for a start in the middle of a hallway, the
hallway it must first follow and how much of it lies behind the device.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import MapError, SnapError
from hallsnap.map import HallwayMap

__all__ = ["Start", "start_at_node", "start_at_pose"]


@dataclass(frozen=True, slots=True, eq=False)
class Start:
    """A resolved start.

    Attributes
    ----------
    node : int
        Intersection the first move leaves from (for a pose on a hallway: the one behind it).
    heading_rad : float
        The device's heading at the start, in the map frame.
    xy_m : ndarray, shape (2,)
        Where the device is: the intersection, or the pose projected onto its hallway.
    first_hop : int or None
        For a start on a hallway, the intersection ahead: the first move must take it.
    offset_m : float
        Length of that hallway already behind the device (0 at an intersection).
    """

    node: int
    heading_rad: float
    xy_m: NDArray[np.float64]
    first_hop: int | None = None
    offset_m: float = 0.0

    def __post_init__(self) -> None:
        xy = np.array(self.xy_m, dtype=np.float64)
        xy.setflags(write=False)
        object.__setattr__(self, "xy_m", xy)


def start_at_node(
    hmap: HallwayMap, node_id: str | int, heading_rad: float | None = None
) -> tuple[Start, ...]:
    """Starts at intersection ``node_id``: one with the given heading, or one per hallway.

    Examples
    --------
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 5, 0), ("C", 0, 5)],
    ...                                [("A", "B"), ("A", "C")])
    >>> [round(s.heading_rad, 4) for s in start_at_node(hmap, "A")]
    [0.0, 1.5708]
    """
    try:
        node = hmap.index_of(node_id)
    except MapError as err:
        raise SnapError(f"start: {err}") from err
    xy = hmap.xy_m[node].copy()
    if hmap.headings_from(node).size == 0:
        raise SnapError(f"start: intersection {hmap.ids[node]!r} has no hallways")
    if heading_rad is not None:
        _check_finite("heading", heading_rad)
        return (Start(node, float(heading_rad), xy),)
    return tuple(Start(node, float(h), xy) for h in hmap.headings_from(node))


def start_at_pose(
    hmap: HallwayMap,
    x_m: float,
    y_m: float,
    heading_rad: float,
    *,
    max_distance_m: float = 5.0,
) -> tuple[Start, ...]:
    """A start anywhere on a hallway, heading roughly along it.

    The pose is projected onto the nearest hallway within 45 degrees of its heading; the
    device then first follows that hallway in the direction it faces.

    Raises
    ------
    SnapError
        If the nearest such hallway is farther than ``max_distance_m``.

    Examples
    --------
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
    >>> s, = start_at_pose(hmap, 4.0, 0.3, 0.1)
    >>> hmap.ids[s.node], hmap.ids[s.first_hop], s.offset_m
    ('A', 'B', 4.0)
    """
    for name, value in (("x", x_m), ("y", y_m), ("heading", heading_rad)):
        _check_finite(name, value)
    try:
        on = hmap.locate_pose(x_m, y_m, heading_rad)
    except MapError as err:
        raise SnapError(f"start pose: {err}") from err
    if on.distance_m > max_distance_m:
        raise SnapError(
            f"start pose ({x_m:g}, {y_m:g}): expected within {max_distance_m:g} m of a "
            f"hallway along its heading, the nearest is {on.distance_m:.1f} m away"
        )
    length = float(np.hypot(*(hmap.xy_m[on.ahead] - hmap.xy_m[on.behind])))
    if on.offset_m >= length - 1e-6:  # right at the intersection ahead
        return (Start(on.ahead, float(heading_rad), on.xy_m),)
    return (Start(on.behind, float(heading_rad), on.xy_m, on.ahead, on.offset_m),)


def _check_finite(name: str, value: float) -> None:
    if not np.isfinite(value):
        raise SnapError(f"start {name}: expected a finite number, got {value}")
