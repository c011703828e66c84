"""Greedy snapping: the paper's Algorithms 1 and 2 (section 4.3).

From the start, each segment in turn is compared with every straight run leaving the
current intersection (GetAdjacentHalls, straight-through runs included), the run with the
smallest cost is taken (GetBestMatch), and the device moves to its end with the heading of
its last hallway (GetNextIntersection).  A decision, once made, is never revisited.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap, Moves
from hallsnap.segment import Segment
from hallsnap.snap.metrics import Metric
from hallsnap.snap.result import SnappedSegment
from hallsnap.snap.start import Start

__all__ = ["greedy_snap"]


def candidates(
    moves: Moves, node: int, first_hop: int | None, offset_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Moves that may come next from ``node``, with their remaining lengths ``hM``."""
    idx = moves.starting_at(node)
    if first_hop is not None:
        idx = idx[moves.second[idx] == first_hop]
    hm = moves.length_m[idx] - offset_m
    keep = hm > 1e-6
    return idx[keep], hm[keep]


def travel_updates(segments: Sequence[Segment]) -> tuple[np.ndarray, np.ndarray]:
    """The segments as moves of the direction of travel: lengths ``dM`` and turns ``dR``.

    A segment driven backwards (negative length) travels against the device's heading,
    so where the device starts or stops backing up the direction of travel turns by an
    extra half turn.
    """
    length = np.array([s.length_m for s in segments], dtype=np.float64)
    back = length < 0
    flips = back != np.concatenate([[False], back[:-1]])
    turn = np.array([s.turn_rad for s in segments], dtype=np.float64) + np.pi * flips
    return np.abs(length), turn


def step_costs(
    metric: Metric,
    dm_m: float,
    dr_rad: float,
    hm_m: np.ndarray,
    hr_rad: np.ndarray,
    *,
    open_end: bool,
) -> np.ndarray:
    """The metric for one move against candidates; an open end forgives stopping short.

    With ``open_end`` (the last segment of a log that stops mid-hallway), a candidate
    longer than the segment is compared as if it ended where the device stopped; among
    those, the shortest wins.
    """
    if not open_end:
        return metric(dm_m, dr_rad, hm_m, hr_rad)
    reach = np.minimum(hm_m, max(dm_m, 1e-6))
    return metric(dm_m, dr_rad, reach, hr_rad) + 1e-9 * hm_m


def greedy_snap(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    start: Start,
    metric: Metric,
    *,
    open_end: bool = False,
) -> tuple[SnappedSegment, ...]:
    """Snap ``segments`` one after the other from ``start``, keeping the best each time."""
    node, heading = start.node, start.heading_rad
    hop, offset, where = start.first_hop, start.offset_m, start.xy_m
    out: list[SnappedSegment] = []
    lengths, turns = travel_updates(segments)
    for k, segment in enumerate(segments):
        idx, hm = candidates(moves, node, hop, offset)
        hr = wrap_angle(moves.heading_out_rad[idx] - heading)
        last_open = open_end and k == len(segments) - 1
        dm, dr = float(lengths[k]), float(turns[k])
        cost = step_costs(metric, dm, dr, hm, hr, open_end=last_open)
        j = int(np.argmin(cost))
        m = int(idx[j])
        out.append(
            SnappedSegment(
                segment,
                m,
                moves.nodes[m],
                where,
                float(hm[j]),
                float(hr[j]),
                float(cost[j]),
                dm,
                dr,
                last_open,
            )
        )
        node, heading = int(moves.end[m]), float(moves.heading_in_rad[m])
        hop, offset, where = None, 0.0, hmap.xy_m[node]
    return tuple(out)
