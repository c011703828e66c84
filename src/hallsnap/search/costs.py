"""The cost of a move, as every search computes it, and a path's snapped segments from it.

All searches (greedy, beam, global) score a segment against a candidate run the same way:
:func:`step_costs` over the segment as a move of the direction of travel
(:func:`travel_updates`).  :func:`assemble` turns a sequence of chosen runs back into
:class:`~hallsnap.search.result.SnappedSegment` records, recomputing every ``hM``, ``hR`` and
cost, so that the scores of different searches compare exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap, Moves
from hallsnap.search.metrics import Metric
from hallsnap.search.result import SnappedSegment
from hallsnap.search.start import Start
from hallsnap.search.states import end_costs
from hallsnap.segment import Segment

__all__ = ["assemble", "join_costs", "step_costs", "travel_updates"]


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


def join_costs(metric: Metric, dm_m: float, turns_rad: Sequence[float]) -> float:
    """The cost of taking each of ``turns_rad`` for no turn in a run ``dm_m`` long.

    Each is ``metric(dm_m, turn, dm_m, 0)``: a run that fits but for the turn (see
    :mod:`~hallsnap.search.joins`).

    Examples
    --------
    >>> from hallsnap.search.metrics import gaussian_cost
    >>> round(join_costs(gaussian_cost, 10.0, [0.35, 0.7]), 3)  # 0.5 + 2.0
    2.5
    """
    if not turns_rad:
        return 0.0
    r = np.asarray(turns_rad, dtype=np.float64)
    d = np.full(r.size, max(dm_m, 1e-6))
    return float(np.sum(metric(d, r, d, np.zeros(r.size))))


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
    return np.asarray(metric(dm_m, dr_rad, reach, hr_rad) + 1e-9 * hm_m)


def assemble(
    hmap: HallwayMap,
    moves: Moves,
    segments: Sequence[Segment],
    start: Start,
    chosen: Sequence[int],
    metric: Metric,
    *,
    open_end: bool,
    free_first_turn: bool = False,
) -> tuple[SnappedSegment, ...]:
    """The snapped segments of a path: ``chosen[k]`` is the run of segment ``k``.

    With ``free_first_turn`` (an unknown start heading) the first rotation costs nothing.
    The last segment's cost includes where the path ends (:func:`~.states.end_costs`),
    and a segment joined across weak cuts the cost of each (:func:`join_costs`).
    """
    m = np.asarray(chosen, dtype=np.int64)
    lengths, turns = travel_updates(segments)
    before = np.r_[start.heading_rad, moves.heading_in_rad[m[:-1]]]
    hm = moves.length_m[m] - np.r_[start.offset_m, np.zeros(m.size - 1)]
    hr = wrap_angle(moves.heading_out_rad[m] - before)
    if free_first_turn:
        hr[0] = wrap_angle(turns[0])
    cost = np.asarray(metric(lengths, turns, hm, hr), dtype=np.float64)
    if open_end:
        cost[-1] = step_costs(
            metric, float(lengths[-1]), float(turns[-1]), hm[-1:], hr[-1:], open_end=True
        )[0]
    cost[-1] += float(end_costs(hmap, moves.end[m[-1:]], open_end=open_end)[0])
    joins = [
        join_costs(metric, float(d), s.joined_turns_rad)
        for s, d in zip(segments, lengths, strict=True)
    ]
    cost += joins
    where = np.vstack([start.xy_m[None, :], hmap.xy_m[moves.end[m[:-1]]]])
    last = len(segments) - 1
    return tuple(
        SnappedSegment(
            segment,
            k_move,
            moves.nodes[k_move],
            where[k],
            h_m,
            h_r,
            c,
            d_m,
            d_r,
            open_end and k == last,
            join_cost=j,
        )
        for k, (segment, k_move, h_m, h_r, c, d_m, d_r, j) in enumerate(
            zip(
                segments,
                m.tolist(),
                hm.tolist(),
                hr.tolist(),
                cost.tolist(),
                lengths.tolist(),
                turns.tolist(),
                joins,
                strict=True,
            )
        )
    )
