from __future__ import annotations

import numpy as np
import pytest

from hallsnap import HallwayMap, Odometry, Segment, SnapError, snap, start_at_node
from hallsnap.segment_frame import segment_frame

L_MAP = HallwayMap.from_records(
    [("A", 0, 0), ("B", 20, 0), ("C", 20, 15)], [("A", "B"), ("B", "C")]
)


def two_segments(odo: Odometry, cut: int) -> list[Segment]:
    n = len(odo)
    return [
        Segment(0, float(odo.dm[:cut].sum()), 0.0, 0, cut, 0.0, float(odo.t[cut - 1])),
        Segment(1, float(odo.dm[cut:].sum()), float(odo.dr[cut:].sum()), cut, n, 0.0, 0.0),
    ]


def test_each_segment_is_turned_and_scaled_onto_its_run() -> None:
    # 10 m logged for the 20 m hallway (scale 2), then a left turn and 5 m of the 15 m one
    odo = Odometry(np.arange(5.0), np.array([0, 5, 5, 0, 5.0]), np.array([0, 0, 0, np.pi / 2, 0]))
    segs = two_segments(odo, 3)
    result = snap(L_MAP, segs, start_at_node(L_MAP, "A", 0.0), open_end=True)
    closed = segment_frame(L_MAP, odo, result)
    assert closed.along_m.tolist() == pytest.approx([0, 10, 20, 0, 15])
    opened = segment_frame(L_MAP, odo, result, open_end=True)
    assert opened.along_m[-1] == pytest.approx(10.0)  # the first segment's scale, not 3
    assert np.all(np.abs(opened.heading_rad) <= np.pi)
    assert opened.left_m.tolist() == pytest.approx([0.0] * 5)


def test_segments_that_do_not_cover_the_log_are_refused() -> None:
    odo = Odometry(np.arange(5.0), np.array([0, 5, 5, 0, 5.0]), np.zeros(5))
    segs = two_segments(odo, 3)
    gap = [segs[0], Segment(1, 5.0, 0.0, 4, 5, 0.0, 0.0)]
    result = snap(L_MAP, gap, start_at_node(L_MAP, "A", 0.0), open_end=True)
    with pytest.raises(SnapError, match="covering all 5 samples"):
        segment_frame(L_MAP, odo, result)


def test_a_single_open_ended_segment_is_placed_as_logged() -> None:
    # 10 m logged along the 20 m hallway, open ended: no other segment gives a scale
    odo = Odometry(np.arange(3.0), np.array([0, 5, 5.0]), np.zeros(3))
    segs = [Segment(0, 10.0, 0.0, 0, 3, 0.0, 2.0)]
    result = snap(L_MAP, segs, start_at_node(L_MAP, "A", 0.0), open_end=True)
    frame = segment_frame(L_MAP, odo, result, open_end=True)
    assert frame.along_m.tolist() == pytest.approx([0, 5, 10])
