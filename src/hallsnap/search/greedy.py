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
from hallsnap.search.costs import join_costs, step_costs, travel_updates
from hallsnap.search.metrics import Metric
from hallsnap.search.result import SnappedSegment
from hallsnap.search.start import Start
from hallsnap.search.states import end_costs
from hallsnap.segment import Segment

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


def greedy_snap(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    start: Start,
    metric: Metric,
    *,
    open_end: bool = False,
) -> tuple[SnappedSegment, ...]:
    """Snap ``segments`` one after the other from ``start``, keeping the best each time.

    A segment joined across weak cuts costs their join costs more, whichever run it takes
    (as :func:`~hallsnap.search.costs.assemble` scores it).
    """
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
        if k == len(segments) - 1:
            cost = cost + end_costs(hmap, moves.end[idx], open_end=open_end)
        j = int(np.argmin(cost))
        m = int(idx[j])
        extra = join_costs(metric, dm, segment.joined_turns_rad)
        out.append(
            SnappedSegment(
                segment,
                m,
                moves.nodes[m],
                where,
                float(hm[j]),
                float(hr[j]),
                float(cost[j]) + extra,
                dm,
                dr,
                last_open,
                join_cost=extra,
            )
        )
        node, heading = int(moves.end[m]), float(moves.heading_in_rad[m])
        hop, offset, where = None, 0.0, hmap.xy_m[node]
    return tuple(out)
