"""Chord segmentation: the simplified dead-reckoned track, cut where it bends."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import legs_odometry, toy_map
from hallsnap import Odometry, OdometryError, walk_odometry
from hallsnap.chords import segment_chords, simplify_track

RATE_HZ = 10.0


def test_a_walk_with_turns_is_cut_at_them() -> None:
    segs = segment_chords(legs_odometry((0.0, 10.0), (np.pi / 2, 5.0), (-np.pi / 2, 8.0)))
    assert [round(s.length_m, 6) for s in segs] == [10.0, 5.0, 8.0]
    assert [round(s.turn_rad, 6) for s in segs] == [0.0, round(np.pi / 2, 6), round(-np.pi / 2, 6)]


def test_the_segments_cover_the_log_in_order() -> None:
    odo = legs_odometry((0.3, 6.0), (2.0, 4.0), (-1.0, 7.5))
    segs = segment_chords(odo)
    assert segs[0].i_start == 0
    assert segs[-1].i_end == len(odo)
    assert all(a.i_end == b.i_start for a, b in itertools.pairwise(segs))
    assert [s.index for s in segs] == list(range(len(segs)))
    assert all(odo.t[s.i_start] == s.t_start and odo.t[s.i_end - 1] == s.t_end for s in segs)


def test_the_first_turn_is_from_the_start_heading() -> None:
    (seg,) = segment_chords(legs_odometry((0.7, 10.0)))
    assert seg.turn_rad == pytest.approx(0.7)


def test_turning_on_the_spot_does_not_cut() -> None:
    # a full turn in place halfway along a corridor changes nothing about the course
    segs = segment_chords(legs_odometry((0.0, 5.0), (2 * np.pi, 5.0)))
    assert len(segs) == 1
    assert segs[0].length_m == pytest.approx(10.0)


def test_backing_up_is_a_half_turn_of_the_course() -> None:
    dm = np.r_[np.full(100, 0.1), np.full(50, -0.1)]
    segs = segment_chords(Odometry(np.arange(150) / RATE_HZ, dm, np.zeros(150)))
    assert [round(s.length_m, 6) for s in segs] == [10.0, 5.0]
    assert abs(segs[1].turn_rad) == pytest.approx(np.pi)


def test_wobble_within_the_tolerance_is_one_chord() -> None:
    t = np.arange(300) / RATE_HZ
    sway = 0.02 * np.sin(2 * np.pi * t / 4.0)  # +-1 deg of heading sway
    odo = Odometry(t, np.full(300, 0.1), np.diff(np.r_[0.0, sway]))
    assert len(segment_chords(odo, tolerance_m=0.4)) == 1


def test_a_noisy_grid_walk_has_about_one_chord_per_leg(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "12", "22", "21"]
    segs = segment_chords(walk_odometry(hmap, walk, rng=rng))
    assert len(segs) == len(walk) - 1
    assert sum(s.length_m for s in segs) == pytest.approx(50.0, abs=2.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.inf, np.nan])
def test_a_bad_tolerance_is_refused(bad: float) -> None:
    with pytest.raises(OdometryError, match="tolerance_m: expected a positive finite distance"):
        segment_chords(legs_odometry((0.0, 3.0)), tolerance_m=bad)


def _distance_to_polyline(x: np.ndarray, y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Each point's distance to the chord (a line segment) of the simplified piece it is in."""
    out = np.zeros(x.size)
    for a, b in itertools.pairwise(keep):
        p = np.column_stack([x[a : b + 1], y[a : b + 1]])
        d = p[-1] - p[0]
        u = np.clip((p - p[0]) @ d / max(d @ d, 1e-300), 0.0, 1.0)
        gap = np.hypot(*(p - p[0] - u[:, None] * d).T)
        out[a : b + 1] = np.maximum(out[a : b + 1], gap)
    return out


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-3, 3), min_size=3, max_size=60),
    st.lists(st.floats(-3, 3), min_size=3, max_size=60),
    st.floats(0.05, 2.0),
)
def test_no_point_is_farther_than_the_tolerance_from_its_chord(
    xs: list[float], ys: list[float], tol: float
) -> None:
    n = min(len(xs), len(ys))
    x, y = np.cumsum(xs[:n]), np.cumsum(ys[:n])
    keep = simplify_track(x, y, tol)
    assert keep[0] == 0
    assert keep[-1] == n - 1
    assert np.all(np.diff(keep) > 0)
    assert _distance_to_polyline(x, y, keep).max() <= tol + 1e-9
