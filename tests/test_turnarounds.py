"""Turning back in the middle of a hallway: turnaround points and what reports make of them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import (
    HallwayMap,
    MapError,
    Odometry,
    SnapError,
    snap_odometry,
    start_at_node,
    start_at_pose,
    walk_odometry,
)
from hallsnap.cli import main
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.pipeline import route_ids
from hallsnap.turnarounds import anchor_starts, turnarounds, waypoints

# S-E: a 30 m corridor; S-N: 10 m north from its west end
CORNER = HallwayMap.from_records(
    [("S", 0, 0), ("E", 30, 0), ("N", 0, 10)], [("S", "E"), ("S", "N")], name="corner"
)
RATE_HZ = 10.0
SPEED = 1.0


def _leg(length_m: float) -> tuple[np.ndarray, np.ndarray]:
    n = round(length_m / SPEED * RATE_HZ)
    return np.full(n, length_m / n), np.zeros(n)


def _turn(angle_rad: float, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    n = round(seconds * RATE_HZ)
    return np.zeros(n), np.full(n, angle_rad / n)


def reversal_log() -> tuple[Odometry, np.ndarray]:
    """12 m east from S, a half turn on the spot, back to S, right into S-N to N.

    Returns the log and the true position of every sample.
    """
    parts = [_leg(12.0), _turn(np.pi), _leg(12.0), _turn(-np.pi / 2), _leg(10.0)]
    dm = np.concatenate([[0.0], *(p[0] for p in parts)])
    dr = np.concatenate([[0.0], *(p[1] for p in parts)])
    t = np.arange(dm.size) / RATE_HZ
    x, y, _ = Odometry(t, dm, dr).dead_reckon(0.0, 0.0, 0.0)
    return Odometry(t, dm, dr), np.column_stack([x, y])


# --------------------------------------------------------------------- the map


def test_turnaround_points_come_after_the_map_s_own_points() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    assert fine.ids[:3] == CORNER.ids
    np.testing.assert_array_equal(fine.xy_m[:3], CORNER.xy_m)
    assert fine.name == "corner"
    # 30 m: 15 pieces; 10 m: 5 pieces
    assert len(fine) == 3 + 14 + 4
    assert fine.turnaround.tolist() == [False] * 3 + [True] * 18
    assert fine.ids[3:6] == ("S~E@2", "S~E@4", "S~E@6")
    assert fine.ids[-1] == "S~N@8"
    np.testing.assert_allclose(fine.xy_m[fine.index_of("S~N@8")], [0.0, 8.0])


def test_the_pieces_of_a_hallway_run_from_its_first_end_to_its_second() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=10.0)
    assert [(fine.ids[a], fine.ids[b]) for a, b in fine.hallways.tolist()] == [
        ("S", "S~E@10"),
        ("S~E@10", "S~E@20"),
        ("S~E@20", "E"),
        ("S", "N"),  # 10 m < 2 x 10 m: not cut
    ]


@pytest.mark.parametrize("spacing_m", [0.37, 1.0, 2.0, 2.5, 3.0, 7.0, 11.0])
def test_pieces_are_equal_and_about_a_spacing_long(spacing_m: float) -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 23.7, 0), ("C", 23.7, 5.2), ("D", 0, 31.1)],
        [("A", "B"), ("B", "C"), ("A", "D"), ("C", "D")],
    )
    fine = hmap.with_turnaround_points(spacing_m=spacing_m)
    assert len(set(fine.ids)) == len(fine)
    lengths = fine.hallway_lengths_m()
    assert lengths.sum() == pytest.approx(hmap.hallway_lengths_m().sum())
    cut = lengths < hmap.hallway_lengths_m().min() - 1e-9
    # round(L / spacing) pieces: 0.83 to 1.25 spacings
    assert np.all(lengths[cut] >= 0.83 * spacing_m)
    assert np.all(lengths[cut] <= 1.25 * spacing_m + 1e-9)
    # hallways shorter than two spacings are not cut
    short = hmap.hallway_lengths_m() < 2 * spacing_m
    for k in np.flatnonzero(short):
        a, b = hmap.hallways[k]
        assert {a, b} in [set(e) for e in fine.hallways.tolist()]
    # every new point lies on its hallway, as its id says
    for k in np.flatnonzero(fine.turnaround):
        m = re.fullmatch(r"([A-D])~([A-D])@([0-9.]+)", fine.ids[k])
        assert m is not None
        a, b = hmap.xy_m[hmap.index_of(m[1])], hmap.xy_m[hmap.index_of(m[2])]
        u = (b - a) / np.hypot(*(b - a))
        expected = a + float(m[3]) * u
        assert np.hypot(*(fine.xy_m[k] - expected)) <= 0.05 + 1e-9  # ids to 0.1 m


def test_fine_spacings_get_more_decimals_in_the_ids() -> None:
    hmap = HallwayMap.from_records([("A", 0, 0), ("B", 1, 0)], [("A", "B")])
    fine = hmap.with_turnaround_points(spacing_m=0.15)  # 7 pieces of 0.1429 m
    assert fine.ids[2:4] == ("A~B@0.14", "A~B@0.29")


def test_the_straight_runs_go_straight_through_turnaround_points() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    moves = fine.moves()
    from_s = moves.starting_at(fine.index_of("S"))
    to_e = from_s[moves.end[from_s] == fine.index_of("E")]
    assert moves.length_m[to_e].tolist() == pytest.approx([30.0])


def test_cutting_again_keeps_the_turnaround_points() -> None:
    twice = CORNER.with_turnaround_points(spacing_m=10.0).with_turnaround_points(spacing_m=2.0)
    assert twice.turnaround[twice.index_of("S~E@10")]
    assert not twice.turnaround[twice.index_of("E")]


@pytest.mark.parametrize("spacing_m", [0.0, -1.0, np.nan, np.inf])
def test_a_spacing_must_be_positive_and_finite(spacing_m: float) -> None:
    with pytest.raises(MapError, match="spacing_m: expected a positive finite distance"):
        CORNER.with_turnaround_points(spacing_m=spacing_m)


def test_turnaround_flags_default_to_none_and_are_read_only() -> None:
    assert CORNER.turnaround.tolist() == [False, False, False]
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    with pytest.raises(ValueError, match="read-only"):
        fine.turnaround[0] = True


def test_turnaround_flags_must_match_the_points() -> None:
    with pytest.raises(MapError, match="turnaround: expected 3 booleans"):
        HallwayMap(CORNER.ids, CORNER.xy_m, CORNER.hallways, turnaround=np.ones(2, bool))
    with pytest.raises(MapError, match="turnaround: expected 3 booleans"):
        HallwayMap(CORNER.ids, CORNER.xy_m, CORNER.hallways, turnaround=np.ones(3) * 0.5)


def test_a_turnaround_point_joins_two_hallways() -> None:
    with pytest.raises(
        MapError, match="turnaround point 'E': expected exactly two hallways, got 1"
    ):
        HallwayMap(CORNER.ids, CORNER.xy_m, CORNER.hallways, turnaround=[False, True, False])
    cross = HallwayMap.from_records(
        [("O", 0, 0), ("A", -5, 0), ("B", 5, 0), ("C", 0, 5)], [("O", "A"), ("O", "B"), ("O", "C")]
    )
    with pytest.raises(
        MapError, match="turnaround point 'O': expected exactly two hallways, got 3"
    ):
        HallwayMap(cross.ids, cross.xy_m, cross.hallways, turnaround=[True, False, False, False])


def test_a_turnaround_point_joins_two_hallways_in_a_straight_line() -> None:
    with pytest.raises(MapError, match="'S': expected its two hallways in a straight line"):
        HallwayMap(CORNER.ids, CORNER.xy_m, CORNER.hallways, turnaround=[True, False, False])


# --------------------------------------------------------------------- snapping


def test_a_reversal_in_the_middle_of_a_hallway_is_snapped_there() -> None:
    odo, truth = reversal_log()
    run = snap_odometry(CORNER, odo, start_at_node(CORNER, "S", 0.0), turnaround_spacing_m=2.0)
    assert route_ids(run) == ["S", "S~E@12", "S", "N"]
    error = np.hypot(run.path.x - truth[:, 0], run.path.y - truth[:, 1])
    assert error.max() < 1.0
    (back,) = turnarounds(run)
    assert (run.hmap.ids[back.hallway[0]], run.hmap.ids[back.hallway[1]]) == ("S", "E")
    assert back.offset_m == pytest.approx(12.0)
    assert back.xy_m == pytest.approx((12.0, 0.0))
    assert back.t_s == pytest.approx(12.0, abs=0.2)


def test_without_turnaround_points_the_reversal_cannot_be_matched() -> None:
    odo, truth = reversal_log()
    run = snap_odometry(CORNER, odo, start_at_node(CORNER, "S", 0.0), turnaround_spacing_m=None)
    assert run.hmap is CORNER
    assert "S~E@12" not in route_ids(run)
    assert turnarounds(run) == ()
    error = np.hypot(run.path.x - truth[:, 0], run.path.y - truth[:, 1])
    assert error.max() > 5.0


@pytest.mark.parametrize("spacing_m", [0.0, -2.0, np.nan])
def test_a_bad_turnaround_spacing_is_refused(spacing_m: float) -> None:
    odo, _ = reversal_log()
    with pytest.raises(SnapError, match="turnaround_spacing_m: expected a positive finite"):
        snap_odometry(CORNER, odo, None, turnaround_spacing_m=spacing_m)


def test_passing_through_turnaround_points_is_not_reported() -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "02", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(1))
    run = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0), turnaround_spacing_m=2.0)
    assert route_ids(run) == walk
    assert len(run.result.intersections) > len(walk)  # the points it passed
    assert turnarounds(run) == ()


def test_a_start_or_end_at_a_turnaround_point_is_read_as_the_building_has_it() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    walk = [fine.index_of(k) for k in ["S~E@4", "S~E@6", "S~E@8", "S~E@6", "S~E@4"]]
    # starts: the intersection behind it; turns back: kept; stops: left out
    assert [fine.ids[i] for i in waypoints(fine, walk)] == ["S", "S~E@8"]
    back = [fine.index_of(k) for k in ["S~E@6", "S~E@4", "S~E@2", "S", "N"]]
    assert [fine.ids[i] for i in waypoints(fine, back)] == ["E", "S", "N"]
    assert waypoints(CORNER, (0, 1)) == (0, 1)


# --------------------------------------------------------------------- starts


def test_a_start_in_the_middle_of_a_hallway_is_moved_onto_its_piece() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    (east,) = anchor_starts(fine, start_at_pose(CORNER, 7.5, 0.2, 0.05))
    assert (fine.ids[east.node], fine.ids[east.first_hop]) == ("S~E@6", "S~E@8")
    assert east.offset_m == pytest.approx(1.5)
    np.testing.assert_allclose(east.xy_m, [7.5, 0.0])
    assert east.heading_rad == 0.05
    (west,) = anchor_starts(fine, start_at_pose(CORNER, 7.5, 0.0, np.pi))
    assert (fine.ids[west.node], fine.ids[west.first_hop]) == ("S~E@8", "S~E@6")
    assert west.offset_m == pytest.approx(0.5)
    # right on a turnaround point: the piece ahead, nothing of it behind
    (on,) = anchor_starts(fine, start_at_pose(CORNER, 8.0, 0.0, 0.0))
    assert (fine.ids[on.node], fine.ids[on.first_hop], on.offset_m) == ("S~E@8", "S~E@10", 0)


def test_starts_at_intersections_and_unknown_starts_stay() -> None:
    fine = CORNER.with_turnaround_points(spacing_m=2.0)
    starts = start_at_node(CORNER, "S")
    assert anchor_starts(fine, starts) == starts
    assert anchor_starts(fine, None) is None
    (pose,) = start_at_pose(CORNER, 7.5, 0.0, 0.0)
    assert anchor_starts(CORNER, (pose,)) == (pose,)
    (moved,) = anchor_starts(fine, (pose,))
    (again,) = anchor_starts(fine, (moved,))  # already on its piece
    assert (again.node, again.first_hop, again.offset_m) == (
        moved.node,
        moved.first_hop,
        pytest.approx(moved.offset_m),
    )


@pytest.mark.parametrize("method", ["greedy", "beam", "global"])
def test_a_start_pose_gives_the_same_path_as_without_turnaround_points(method: str) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "02", "12", "11", "10"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(3))
    keep = odo.t >= 3.0  # the log starts 3 s (about 3 m) along 00-01
    x, y, heading = odo.dead_reckon(0.0, 0.0, 0.0)
    k = int(np.argmax(keep))
    later = Odometry(odo.t[keep], odo.dm[keep], odo.dr[keep])
    starts = start_at_pose(hmap, float(x[k]), float(y[k]), float(heading[k]))
    assert starts[0].first_hop is not None
    runs = [
        snap_odometry(hmap, later, starts, method=method, turnaround_spacing_m=s)
        for s in (None, 2.0)
    ]
    assert route_ids(runs[0]) == route_ids(runs[1]) == walk
    np.testing.assert_allclose(runs[1].path.x, runs[0].path.x, atol=1e-6)
    np.testing.assert_allclose(runs[1].path.y, runs[0].path.y, atol=1e-6)


# --------------------------------------------------------------------- outputs


@pytest.fixture
def reversal_files(tmp_path: Path) -> tuple[Path, Path]:
    odo, _ = reversal_log()
    write_map_json(tmp_path / "map.json", CORNER)
    write_odometry_csv(tmp_path / "odo.csv", odo)
    (tmp_path / "readings.csv").write_text("t,v\n6,1\n12.5,2\n")
    return tmp_path / "map.json", tmp_path / "odo.csv"


def _snap(files: tuple[Path, Path], out: Path, *more: str) -> dict[str, object]:
    argv = ["snap", *map(str, files), "--start", "S", "--heading", "0", "--no-plot"]
    assert main([*argv, *more, "--out", str(out)]) == 0
    summary: dict[str, object] = json.loads((out / "summary.json").read_text())
    return summary


def test_the_summary_lists_the_turnaround_and_no_points_passed(
    reversal_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    readings = reversal_files[0].parent / "readings.csv"
    summary = _snap(
        reversal_files,
        out,
        "--turnarounds",
        "2",
        "--readings",
        str(readings),
        "--alternatives",
        "2",
    )
    assert summary["intersections"] == ["S", "S~E@12", "S", "N"]
    assert summary["start"]["intersection"] == "S"  # type: ignore[index]
    (back,) = summary["turnarounds"]  # type: ignore[misc]
    assert back["hallway"] == ["S", "E"]
    assert back["offset_m"] == pytest.approx(12.0)
    assert back["xy_m"] == pytest.approx([12.0, 0.0])
    assert back["t"] == pytest.approx(12.0, abs=0.2)
    segments = summary["segments"]
    assert [(s["from"], s["to"]) for s in segments] == [  # type: ignore[attr-defined]
        ("S", "S~E@12"),
        ("S~E@12", "S"),
        ("S", "N"),
    ]
    assert all(s["via"] == [] for s in segments)  # type: ignore[attr-defined]
    alternatives = summary["alternatives"]
    assert alternatives[0]["intersections"] == summary["intersections"]  # type: ignore[index]
    for a in alternatives:  # type: ignore[attr-defined]
        ids = a["intersections"]
        # a turnaround point is listed only where the path turns back there
        assert all(ids[k - 1] == ids[k + 1] for k, i in enumerate(ids) if "~" in i)
    geo = json.loads((out / "intersections.geojson").read_text())
    points = [f["properties"] for f in geo["features"] if f["geometry"]["type"] == "Point"]
    assert [(p["id"], p["kind"]) for p in points] == [
        ("S", "intersection"),
        ("S~E@12", "turnaround"),
        ("N", "intersection"),
    ]
    # readings are placed on the building's hallways
    located = (out / "readings.csv").read_text().splitlines()
    assert [line.split(",")[4:6] for line in located[1:]] == [["S", "E"], ["S", "E"]]
    text = capsys.readouterr().out
    assert "path: S > S~E@12 > S > N (1 turnaround mid-hallway)" in text


def test_turnarounds_0_snaps_onto_the_map_alone(
    reversal_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    summary = _snap(reversal_files, tmp_path / "out", "--turnarounds", "0")
    assert summary["turnarounds"] == []
    assert all("~" not in k for k in summary["intersections"])  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("value", "message"),
    [("-1", "expected a number >= 0, got '-1'"), ("off", "expected a number, got 'off'")],
)
def test_a_bad_turnarounds_option_is_one_line_and_exit_2(
    reversal_files: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    value: str,
    message: str,
) -> None:
    argv = ["snap", *map(str, reversal_files), "--start", "S", "--turnarounds", value]
    with pytest.raises(SystemExit) as done:
        main([*argv, "--out", str(tmp_path / "out")])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --turnarounds: {message}" in err
    assert not (tmp_path / "out").exists()


def test_the_demo_still_finds_its_walk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    assert "the path found is the known walk" in capsys.readouterr().out
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["turnarounds"] == []
    assert all("~" not in k for k in summary["intersections"])


# --------------------------------------------------------------------- ends, greedy
def test_a_log_that_does_not_stop_mid_hallway_ends_at_an_intersection() -> None:
    # 26 m logged along the 30 m corridor (13 % short): without open_end, stopping at a
    # turnaround point costs a prior, and the path ends at E, not 4 m short of it
    dm, dr = _leg(26.0)
    odo = Odometry(np.arange(dm.size + 1) / RATE_HZ, np.r_[0.0, dm], np.r_[0.0, dr])
    closed = snap_odometry(CORNER, odo, start_at_node(CORNER, "S", 0.0), turnaround_spacing_m=2.0)
    assert route_ids(closed) == ["S", "E"]
    assert closed.path.x[-1] == pytest.approx(30.0)
    opened = snap_odometry(
        CORNER, odo, start_at_node(CORNER, "S", 0.0), open_end=True, turnaround_spacing_m=2.0
    )
    assert opened.path.x[-1] == pytest.approx(26.0, abs=1.0)


def test_greedy_search_snaps_onto_the_map_as_given() -> None:
    odo, _ = reversal_log()
    run = snap_odometry(
        CORNER, odo, start_at_node(CORNER, "S", 0.0), method="greedy", turnaround_spacing_m=2.0
    )
    assert run.hmap is CORNER
    assert not run.hmap.turnaround.any()


def test_ids_that_look_like_turnaround_ids_do_not_clash() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("A~B@4", 4, 5), ("Z", 4, 9)], [("A", "B"), ("A~B@4", "Z")]
    )
    fine = hmap.with_turnaround_points(spacing_m=2.0)
    assert len(set(fine.ids)) == len(fine.ids)
    assert "A~B@4'" in fine.ids
    assert fine.ids[2] == "A~B@4"


def test_calibrate_with_turnaround_points_estimates_on_the_map_as_given(
    reversal_files: tuple[Path, Path], tmp_path: Path
) -> None:
    summary = _snap(reversal_files, tmp_path / "out", "--turnarounds", "2", "--calibrate")
    assert summary["intersections"] == ["S", "S~E@12", "S", "N"]
    assert "calibration" in summary
