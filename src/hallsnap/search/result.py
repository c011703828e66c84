"""What a search returns: one snapped run per segment, and the total score."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.search.start import Start
from hallsnap.segment import Segment

__all__ = ["SnapResult", "SnappedSegment"]


@dataclass(frozen=True, slots=True, eq=False)
class SnappedSegment:
    """A trajectory segment and the straight run it was snapped to.

    Attributes
    ----------
    segment : Segment
    move : int
        Index into the map's :class:`~hallsnap.map.Moves`.
    nodes : tuple of int
        Intersections of the run, from where it starts to where it ends.
    start_xy_m : ndarray, shape (2,)
        Where the run starts (an intersection, or the start pose on its hallway).
    hm_m : float
        ``hM``: length of the run from ``start_xy_m``.
    hr_rad : float
        ``hR``: rotation from the previous heading onto the run.
    cost : float
        The metric's value for this snap.
    dm_m, dr_rad : float
        The segment as a move of the direction of travel (what the metric compared):
        ``|dM|``, and ``dR`` plus a half turn where the device starts or stops backing up.
    open_end : bool
        The last segment of a log that may stop mid-hallway: falling short of the run
        is no error.
    off_map : bool
        An excursion off the map (:mod:`~hallsnap.search.excursions`): ``segment`` is
        the segments it skipped, merged; ``nodes`` are where it left the map and where
        it came back (only the first if the log ends off the map); ``hm_m`` is the
        distance between them, ``dm_m`` its travel, and
        ``hr_rad`` NaN.  Its corrections are NaN: it was not matched to a hallway.
    join_cost : float
        Of ``cost``, what the weak turns the segment was joined across cost
        (:func:`~hallsnap.search.costs.join_costs`); 0 for most.
    """

    segment: Segment
    move: int
    nodes: tuple[int, ...]
    start_xy_m: NDArray[np.float64]
    hm_m: float
    hr_rad: float
    cost: float
    dm_m: float
    dr_rad: float
    open_end: bool = False
    off_map: bool = False
    join_cost: float = 0.0

    def __post_init__(self) -> None:
        xy = np.array(self.start_xy_m, dtype=np.float64)
        xy.setflags(write=False)
        object.__setattr__(self, "start_xy_m", xy)

    @property
    def motion_error(self) -> float:
        """``(dM - hM) / hM``: the relative motion correction this snap needed.

        For an open end, only overshooting the run counts; NaN off the map.
        """
        if self.off_map:
            return float("nan")
        reach = min(self.hm_m, self.dm_m) if self.open_end else self.hm_m
        return (self.dm_m - reach) / self.hm_m

    @property
    def rotation_error_rad(self) -> float:
        """``dR - hR``, wrapped: the rotation correction this snap needed (NaN off the map)."""
        return float(wrap_angle(self.dr_rad - self.hr_rad))


@dataclass(frozen=True, slots=True, eq=False)
class SnapResult:
    """A snapped trajectory.

    Attributes
    ----------
    method, metric : str
        Names of the search and the metric.
    start : Start
        The start used (with ``--start NODE`` and no heading: the best of those tried).
    segments : tuple of SnappedSegment
        One per trajectory segment, in order.
    score : float
        Sum of the segments' costs.
    """

    method: str
    metric: str
    start: Start
    segments: tuple[SnappedSegment, ...]
    score: float

    @property
    def intersections(self) -> tuple[int, ...]:
        """Intersections in order: the start, every one reached or passed straight through."""
        out = [self.start.node]
        for s in self.segments:
            out.extend(s.nodes[1:])
        return tuple(out)
