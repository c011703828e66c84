from __future__ import annotations

import numpy as np
import pytest

from conftest import TOY_WALKS, toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    OdometryNoise,
    Segment,
    SnapError,
    relative_similarity,
    segment_turns,
    snap,
    snap_odometry,
    start_at_node,
    start_at_pose,
    walk_odometry,
)
from hallsnap.pipeline import route_ids


def seg(k: int, length: float, turn_deg: float) -> Segment:
    return Segment(k, length, float(np.radians(turn_deg)), 10 * k, 10 * k + 10, k, k + 1)


def ids(hmap: HallwayMap, nodes: tuple[int, ...]) -> list[str]:
    return [hmap.ids[i] for i in nodes]


@pytest.mark.parametrize(
    ("name", "metric"),
    [(name, "relative") for name in sorted(TOY_WALKS)]
    # the distance metric ties a run with its shorter straight prefix when there is no
    # noise (both lie on the trajectory), so it is checked where that cannot happen
    + [(name, "distance") for name in ("L", "corridor", "cross")],
)
def test_noise_free_odometry_recovers_the_walk(
    name: str, metric: str, rng: np.random.Generator
) -> None:
    hmap = toy_map(name)
    walk, heading = TOY_WALKS[name]
    odo = walk_odometry(hmap, walk, rng=rng, start_heading_rad=np.radians(heading))
    run = snap_odometry(
        hmap, odo, start_at_node(hmap, walk[0], np.radians(heading)), metric=metric
    )
    assert route_ids(run) == walk
    assert run.result.score == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("name", sorted(TOY_WALKS))
def test_moderate_drift_still_recovers_the_walk(name: str, rng: np.random.Generator) -> None:
    hmap = toy_map(name)
    walk, heading = TOY_WALKS[name]
    noise = OdometryNoise(
        motion_scale=1.05,
        turn_scale_left=0.93,
        turn_scale_right=1.06,
        gyro_bias_rad_s=0.003,
        rotation_noise_rad=0.002,
        wobble_rad=0.05,
    )
    odo = walk_odometry(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        start_heading_rad=np.radians(heading),
        stop_probability=0.5,
    )
    run = snap_odometry(hmap, odo, start_at_node(hmap, walk[0], np.radians(heading)))
    assert route_ids(run) == walk


def test_a_segment_passes_straight_through_intersections() -> None:
    hmap = toy_map("grid")
    result = snap(hmap, [seg(0, 20.5, 0), seg(1, 19.0, 90)], start_at_node(hmap, "00", 0.0))
    assert ids(hmap, result.intersections) == ["00", "01", "02", "12", "22"]
    assert [ids(hmap, s.nodes) for s in result.segments] == [
        ["00", "01", "02"],
        ["02", "12", "22"],
    ]


def test_fig3_relative_picks_the_long_hallway_distance_the_short_one() -> None:
    hmap = toy_map("fig3")
    start = start_at_node(hmap, "S", np.radians(90))
    update = [seg(0, 10.0, 17.0)]
    relative = snap(hmap, update, start, metric="relative")
    distance = snap(hmap, update, start, metric="distance")
    assert ids(hmap, relative.intersections) == ["S", "M", "T"]
    assert ids(hmap, distance.intersections) == ["S", "M"]


def test_a_metric_is_a_function_handed_to_the_search() -> None:
    hmap = toy_map("T")
    calls: list[int] = []

    def rotation_only(dm, dr, hm, hr):  # type: ignore[no-untyped-def]
        calls.append(np.size(hm))
        return np.abs(np.asarray(dr) - np.asarray(hr)) + 0 * np.asarray(hm)

    result = snap(
        hmap,
        [seg(0, 3.0, 0), seg(1, 50.0, -80)],
        start_at_node(hmap, "A", 0.0),
        metric=rotation_only,
        method="greedy",
    )
    assert result.metric == "rotation_only"
    assert ids(hmap, result.intersections) == ["A", "B", "D"]
    assert calls == [1, 3]  # one candidate from A, three from B (C, D and back to A)


def test_without_a_heading_every_hallway_is_tried() -> None:
    hmap = toy_map("cross")
    result = snap(hmap, [seg(0, 18.0, 0), seg(1, 18.0, 180)], start_at_node(hmap, "O"))
    assert ids(hmap, result.intersections) == ["O", "N", "O"]
    assert result.start.heading_rad == pytest.approx(np.pi / 2)


def test_a_start_pose_mid_hallway_snaps_the_rest_of_it() -> None:
    hmap = toy_map("L")
    starts = start_at_pose(hmap, 6.0, 0.4, np.radians(4))
    result = snap(hmap, [seg(0, 14.5, 0), seg(1, 15.0, 88)], starts)
    assert ids(hmap, result.intersections) == ["A", "B", "C"]
    first = result.segments[0]
    assert first.hm_m == pytest.approx(14.0)
    assert first.start_xy_m.tolist() == [6.0, 0.0]


def test_greedy_cannot_recover_but_scores_what_it_chose() -> None:
    hmap = toy_map("T")
    result = snap(
        hmap, [seg(0, 20.0, 0), seg(1, 12.0, 95)], start_at_node(hmap, "A", 0.0), method="greedy"
    )
    expected = relative_similarity(12.0, np.radians(95), 15.0, np.pi / 2)
    assert result.score == pytest.approx(float(expected))


def test_open_end_forgives_stopping_short() -> None:
    hmap = toy_map("corridor")
    result = snap(hmap, [seg(0, 12.0, 0)], start_at_node(hmap, "A", 0.0), open_end=True)
    assert result.score == pytest.approx(0.0, abs=1e-6)
    assert snap(hmap, [seg(0, 12.0, 0)], start_at_node(hmap, "A", 0.0)).score > 0.3


def test_segmentation_and_snap_compose_on_a_real_shape(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk, _ = TOY_WALKS["grid"]
    odo = walk_odometry(hmap, walk, rng=rng)
    segments = segment_turns(odo)
    result = snap(hmap, segments, start_at_node(hmap, "00", 0.0))
    assert len(result.segments) == len(segments)


def test_a_start_pose_across_every_hallway_is_refused() -> None:
    with pytest.raises(SnapError, match="start pose: no hallway runs within 45 degrees"):
        start_at_pose(toy_map("corridor"), 5.0, 0.0, np.pi / 2)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda h: start_at_node(h, "nope"), r"start: unknown intersection 'nope'"),
        (lambda h: start_at_node(h, "A", float("nan")), "start heading: expected a finite"),
        (lambda h: start_at_pose(h, 5.0, 40.0, 0.0), "expected within 5 m of a hallway"),
        (lambda h: snap(h, [], start_at_node(h, "A")), "expected at least one segment"),
        (lambda h: snap(h, [seg(0, 1, 0)], []), "expected at least one start"),
        (
            lambda h: snap(h, [seg(0, 1, 0)], start_at_node(h, "A"), method="magic"),
            "method: expected one of greedy",
        ),
        (
            lambda h: snap(h, [seg(0, 1, 0)], start_at_node(h, "A"), metric="manhattan"),
            "metric: expected one of relative, distance",
        ),
    ],
)
def test_bad_snap_requests_are_refused(call, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SnapError, match=message):
        call(toy_map("L"))


def test_backing_up_a_hallway_is_a_reversal(rng: np.random.Generator) -> None:
    hmap = toy_map("L")
    # 20 m east to B, 6 m back towards A without turning, then forward again to B and north
    t = np.arange(0, 60, 0.1)
    dm = np.select([t < 20, t < 26, t < 32], [0.1, -0.1, 0.1], 0.0)
    dr = np.where((t >= 32) & (t < 33), np.pi / 2 / 10, 0.0)
    dm[(t >= 33) & (t < 48)] = 0.1
    odo = Odometry(t, dm, dr)
    run = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0))
    assert route_ids(run)[:2] == ["A", "B"]
    assert run.segments[1].length_m < 0
    x = run.path.x
    assert x[int(np.argmin(np.abs(t - 26)))] < 20  # it really backed up
    assert run.path.y[-1] == pytest.approx(15.0)


def test_a_start_pose_at_an_intersection_takes_the_aligned_hallway() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 20, 0), ("E", 17, 7)],
        [("A", "B"), ("B", "C"), ("B", "E")],
    )
    for x, y in [(10.0, 0.0), (10.3, 0.2), (10.2, 0.1)]:
        starts = start_at_pose(hmap, x, y, 0.0)
        result = snap(hmap, [seg(0, 9.7, 0)], starts)
        assert ids(hmap, result.intersections)[-1] == "C"


def test_an_isolated_start_intersection_is_refused() -> None:
    hmap = HallwayMap.from_records([("A", 0, 0), ("B", 5, 0), ("Z", 50, 50)], [("A", "B")])
    with pytest.raises(SnapError, match="intersection 'Z' has no hallways"):
        start_at_node(hmap, "Z", 0.0)


def test_reversing_samples_are_placed_backwards() -> None:
    hmap = toy_map("L")
    t = np.arange(0, 40, 0.1)
    dm = np.where(t < 20, 0.1, np.where(t < 30, -0.1, 0.0))
    # the log stops 10 m back down the hallway: an open end, placed by its own travel
    run = snap_odometry(
        hmap, Odometry(t, dm, np.zeros(t.size)), start_at_node(hmap, "A", 0.0), open_end=True
    )
    assert route_ids(run) == ["A", "B", "A"]
    x = run.path.x
    assert x[int(np.argmin(np.abs(t - 20)))] == pytest.approx(20.0, abs=0.2)
    assert x[int(np.argmin(np.abs(t - 25)))] == pytest.approx(15.0, abs=0.6)
    assert x[-1] == pytest.approx(10.0, abs=0.6)


@pytest.mark.parametrize("method", ["greedy", "beam", "global"])
def test_a_start_far_along_a_long_hallway_keeps_its_run(method: str) -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 50, 0), ("C", 50, 12), ("D", 40, 12)],
        [("A", "B"), ("B", "C"), ("C", "D")],
    )
    starts = start_at_pose(hmap, 48.0, 0.0, 0.0)
    segs = [seg(0, 2.0, 0), seg(1, 12.0, 90), seg(2, 10.0, 90)]
    result = snap(hmap, segs, starts, method=method)
    assert ids(hmap, result.intersections) == ["A", "B", "C", "D"]
