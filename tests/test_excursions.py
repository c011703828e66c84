"""Global search with excursions off the map (rooms), and placing their samples."""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import legs_odometry, toy_map
from hallsnap import (
    HallwayMap,
    Odometry,
    OdometryNoise,
    SnapError,
    snap,
    snap_odometry,
    start_at_node,
    start_at_pose,
    walk_odometry,
)
from hallsnap.calibrate import estimate_systematic
from hallsnap.chords import segment_chords
from hallsnap.cli import main
from hallsnap.excursion_path import place_excursions
from hallsnap.geometry import nearest_on_segments
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.io.results import path_geojson, summary_dict
from hallsnap.pipeline import route_ids
from hallsnap.search import excursions
from hallsnap.search.excursions import chord_cost, snap_excursions
from hallsnap.turnarounds import turnarounds, waypoints

Q = np.pi / 2
# a 30 m corridor A-B, with a hallway north from C at 20 m
CORRIDOR = HallwayMap.from_records(
    [("A", 0, 0), ("C", 20, 0), ("B", 30, 0), ("N", 20, 12)],
    [("A", "C"), ("C", "B"), ("C", "N")],
    name="corridor",
)


def _room_visit() -> Odometry:
    """8 m east, 5 m into a room on the right and 3 m about in it, back out, on to C, north."""
    return legs_odometry(
        (0.0, 8.0), (-Q, 5.0), (Q, 3.0), (np.pi, 3.0), (-Q, 5.0), (-Q, 12.0), (Q, 12.0)
    )


def _distance_to_map(hmap: HallwayMap, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, b = hmap.xy_m[hmap.hallways[:, 0]], hmap.xy_m[hmap.hallways[:, 1]]
    d, _ = nearest_on_segments(np.column_stack([x, y])[:, None, :], a, b)
    return np.asarray(d.min(axis=1))


def test_a_room_visit_is_one_excursion_and_the_rest_is_on_the_map() -> None:
    odo = _room_visit()
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    away = [s for s in run.result.segments if s.off_map]
    assert len(away) == 1
    ids = run.hmap.ids
    assert (ids[away[0].nodes[0]], ids[away[0].nodes[-1]]) == ("A~C@8", "A~C@8")
    assert away[0].dm_m == pytest.approx(16.0, abs=0.5)
    assert [ids[i] for i in waypoints(run.hmap, run.result.intersections)] == ["A", "C", "N"]
    off = _distance_to_map(run.hmap, run.path.x, run.path.y)
    inside = np.zeros(len(odo), dtype=bool)
    inside[away[0].segment.i_start : away[0].segment.i_end] = True
    assert off[~inside].max() < 1e-6  # on the hallways outside the excursion
    assert off[inside].max() == pytest.approx(5.0, abs=0.3)  # 5 m into the room
    assert run.path.y[inside].min() == pytest.approx(-5.0, abs=0.3)  # on the right


def test_without_rooms_there_are_no_excursions(rng: np.random.Generator) -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "10", "20", "21", "22", "12"]
    noise = OdometryNoise(motion_scale=1.04, motion_noise=0.01, rotation_noise_rad=0.002)
    odo = walk_odometry(hmap, walk, rng=rng, noise=noise, start_heading_rad=0.0)
    run = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0), excursions=True)
    assert not any(s.off_map for s in run.result.segments)
    assert [run.hmap.ids[i] for i in waypoints(run.hmap, run.result.intersections)] == walk


def test_an_exit_through_another_door_lands_there() -> None:
    # into a room on the left at 4 m, across it, out of a second door at 12 m, on east
    odo = legs_odometry((0.0, 4.0), (Q, 4.0), (-Q, 8.0), (-Q, 4.0), (Q, 16.0))
    start = start_at_node(CORRIDOR, "A", 0.0)
    run = snap_odometry(CORRIDOR, odo, start, excursions=True, open_end=True)
    (away,) = [s for s in run.result.segments if s.off_map]
    xy = run.hmap.xy_m
    assert xy[away.nodes[0]] == pytest.approx([4.0, 0.0])
    assert xy[away.nodes[-1]] == pytest.approx([12.0, 0.0])
    assert run.path.x[-1] == pytest.approx(28.0, abs=0.6)
    # without open_end, stopping 2 m short of B costs more than 2 m of length error
    closed = snap_odometry(CORRIDOR, odo, start, excursions=True)
    assert closed.path.x[-1] == pytest.approx(30.0)


@pytest.mark.parametrize("seed", range(4))
def test_priced_out_excursions_give_the_plain_global_search(seed: int) -> None:
    hmap = toy_map("grid")
    rng = np.random.default_rng(seed)
    walk = ["00", "01", "02", "12", "11", "21", "22"]
    noise = OdometryNoise(motion_scale=1.1, turn_scale_left=0.9, rotation_noise_rad=0.01)
    odo = walk_odometry(hmap, walk, rng=rng, noise=noise, start_heading_rad=0.0)
    segs = segment_chords(odo)
    starts = start_at_node(hmap, "00", 0.0)
    mine = snap_excursions(hmap, segs, starts, cost=1e12)
    plain = snap(hmap, segs, starts, method="global", metric=chord_cost)
    assert [s.nodes for s in mine.segments] == [s.nodes for s in plain.segments]
    assert mine.score == pytest.approx(plain.score)


def test_the_pieces_cover_the_log_and_cost_the_score() -> None:
    odo = _room_visit()
    fine = CORRIDOR.with_turnaround_points(spacing_m=1.0)
    result = snap_excursions(fine, segment_chords(odo), start_at_node(fine, "A", 0.0))
    pieces = result.segments
    assert pieces[0].segment.i_start == 0
    assert pieces[-1].segment.i_end == len(odo)
    assert all(a.segment.i_end == b.segment.i_start for a, b in itertools.pairwise(pieces))
    assert all(a.nodes[-1] == b.nodes[0] for a, b in itertools.pairwise(pieces))
    assert [p.segment.index for p in pieces] == list(range(len(pieces)))
    assert sum(p.cost for p in pieces) == pytest.approx(result.score)
    away = [p for p in pieces if p.off_map]
    assert np.isnan(away[0].motion_error)
    assert np.isnan(away[0].rotation_error_rad)
    assert away[0].cost >= excursions.EXCURSION_COST


def test_excursion_samples_are_bent_to_land() -> None:
    # the room's dead reckoning comes back 1 m short: the bend closes it
    odo = legs_odometry((0.0, 8.0), (-Q, 5.0), (np.pi, 4.0), (-Q, 22.0))
    fine = CORRIDOR.with_turnaround_points(spacing_m=1.0)
    result = snap_excursions(fine, segment_chords(odo), start_at_node(fine, "A", 0.0))
    path = place_excursions(fine, odo, result)
    (away,) = [p for p in result.segments if p.off_map]
    last = away.segment.i_end - 1
    assert [path.x[last], path.y[last]] == pytest.approx(fine.xy_m[away.nodes[-1]])
    assert np.all(np.isfinite(path.x))
    assert np.all(np.isfinite(path.theta))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cost": -1.0}, "cost: expected a finite value >= 0"),
        ({"cost_per_m": np.nan}, "cost_per_m: expected a finite value >= 0"),
        ({"landing_sigma_m": 0.0}, "landing_sigma_m: expected a positive distance"),
        ({"max_segments": 0}, "max_segments: expected a whole number >= 1"),
        ({"max_segments": 2.5}, "max_segments: expected a whole number >= 1"),
        ({"same_door_bonus": -0.5}, "same_door_bonus: expected a finite value >= 0"),
        ({"same_door_bonus": np.inf}, "same_door_bonus: expected a finite value >= 0"),
        ({"same_door_bonus": 2.5}, "same_door_bonus: expected at most the excursion's cost"),
        ({"cost": 1.0, "same_door_bonus": 1.5}, "same_door_bonus: expected at most"),
    ],
)
def test_bad_tuning_is_refused(kwargs: dict[str, float], message: str) -> None:
    segs = segment_chords(legs_odometry((0.0, 10.0)))
    with pytest.raises(SnapError, match=message):
        snap_excursions(CORRIDOR, segs, start_at_node(CORRIDOR, "A", 0.0), **kwargs)


def test_a_log_too_long_for_the_table_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(excursions, "MAX_CELLS", 10)
    segs = segment_chords(legs_odometry((0.0, 10.0), (Q, 5.0)))
    with pytest.raises(SnapError, match="split the log"):
        snap_excursions(CORRIDOR, segs, start_at_node(CORRIDOR, "A", 0.0))


def test_excursions_need_global_search_and_find_an_unknown_start_by_the_plain_snap() -> None:
    odo = _room_visit()
    run = snap_odometry(CORRIDOR, odo, None, excursions=True)
    plain = snap_odometry(CORRIDOR, odo, None)
    assert run.result.metric == "excursions"
    assert np.array_equal(run.result.start.xy_m, plain.result.start.xy_m)
    assert run.excursion_check is None
    with pytest.raises(SnapError, match="expected method 'global'"):  # not about the start
        snap_odometry(CORRIDOR, odo, None, excursions=True, method="beam")
    with pytest.raises(SnapError, match="expected method 'global'"):
        snap_odometry(
            CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True, method="beam"
        )
    with pytest.raises(SnapError, match="starts: snapping with excursions needs a known start"):
        snap_excursions(CORRIDOR, segment_chords(odo), [])


def test_an_excursion_after_a_turn_is_turned_with_the_device() -> None:
    # along A-C, left up C-N; at 3 m a room on the right (east): 4 m in, 5 m north,
    # out of another door at 8 m, and on to N
    odo = legs_odometry((0.0, 20.0), (Q, 3.0), (-Q, 4.0), (Q, 5.0), (Q, 4.0), (-Q, 4.0))
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    (away,) = [s for s in run.result.segments if s.off_map]
    xy = run.hmap.xy_m
    assert xy[away.nodes[0]] == pytest.approx([20.0, 3.0])
    assert xy[away.nodes[-1]] == pytest.approx([20.0, 8.0])
    inside = slice(away.segment.i_start, away.segment.i_end)
    assert run.path.x[inside].max() == pytest.approx(24.0, abs=0.2)  # east of C-N
    assert [run.path.x[-1], run.path.y[-1]] == pytest.approx([20.0, 12.0], abs=0.2)


# --------------------------------------------------------------------- command line


@pytest.fixture
def room_files(tmp_path: Path) -> tuple[Path, Path]:
    write_map_json(tmp_path / "map.json", CORRIDOR)
    write_odometry_csv(tmp_path / "odo.csv", _room_visit())
    return tmp_path / "map.json", tmp_path / "odo.csv"


def _strict_json(text: str) -> Any:
    def refuse(word: str) -> None:
        raise AssertionError(f"not JSON: {word}")

    return json.loads(text, parse_constant=refuse)


def test_the_cli_reports_the_excursion(
    room_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *map(str, room_files), "--start", "A", "--heading", "0", "--excursions"]
    assert main([*argv, "--out", str(out)]) == 0
    summary = _strict_json((out / "summary.json").read_text())
    assert summary["metric"] == "excursions"
    assert summary["curvature_bias_deg_per_m"] == 0.0  # noise-free: no drift
    assert summary["intersections"] == ["A", "C", "N"]
    (away,) = summary["excursions"]
    assert (away["from"], away["to"]) == ("A~C@8", "A~C@8")
    assert away["travel_m"] == pytest.approx(16.0, abs=0.5)
    assert away["t_start"] == pytest.approx(8.0, abs=0.3)
    assert away["t_end"] == pytest.approx(24.5, abs=0.5)
    (room,) = [s for s in summary["segments"] if s["off_map"]]
    assert room["motion_error"] is None
    assert room["rotation_error_rad"] is None
    assert room["hR"] is None
    assert "(1 excursion off the map)" in capsys.readouterr().out
    assert (out / "report.png").stat().st_size > 0
    # the corrections read back: the excursion has none
    assert main(["noise", str(out)]) == 0
    assert (out / "noise.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("more", "message"),
    [
        (["--alternatives", "3"], "--alternatives: not with --excursions"),
        (["--calibrate"], "--calibrate: not with --excursions"),
        (["--method", "greedy"], "expected method 'global'"),
        (["--metric", "gaussian"], "--metric: not with --excursions"),
        (["--min-turn", "30"], "--min-turn: not with --excursions"),
        (["--min-length", "2"], "--min-length: not with --excursions"),
        (["--window", "3"], "--window: not with --excursions"),
        (["--beam-width", "9"], "--beam-width: not with --excursions"),
    ],
)
def test_what_excursions_cannot_do_is_one_line_and_exit_2(
    room_files: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    more: list[str],
    message: str,
) -> None:
    argv = ["snap", *map(str, room_files), "--start", "A", "--excursions", *more]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert "\n" not in err
    assert not (tmp_path / "out").exists()


def test_excursions_with_an_unknown_start_start_where_the_plain_snap_does(
    room_files: tuple[Path, Path], tmp_path: Path
) -> None:
    argv = ["snap", *map(str, room_files), "--start", "auto", "--no-plot"]
    assert main([*argv, "--excursions", "--out", str(tmp_path / "on")]) == 0
    assert main([*argv, "--no-excursions", "--out", str(tmp_path / "off")]) == 0
    on, off = (_strict_json((tmp_path / d / "summary.json").read_text()) for d in ("on", "off"))
    assert on["metric"] == "excursions"
    assert on["excursions_auto"] is None
    assert (on["start"]["x"], on["start"]["y"]) == (off["start"]["x"], off["start"]["y"])


def test_a_log_that_ends_in_a_room_is_not_pulled_back_to_the_map() -> None:
    odo = legs_odometry((0.0, 8.0), (-Q, 5.0), (Q, 3.0))  # into a room on the right, and stops
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    last = run.result.segments[-1]
    assert last.off_map
    assert len(last.nodes) == 1
    assert run.hmap.ids[last.nodes[0]] == "A~C@8"
    assert [run.path.x[-1], run.path.y[-1]] == pytest.approx([11.0, -5.0], abs=0.05)


def test_a_log_all_in_a_room_is_one_excursion() -> None:
    odo = legs_odometry((-Q, 5.0), (Q, 3.0))  # from A straight off the map, and stops
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    (only,) = run.result.segments
    assert only.off_map
    assert only.nodes == (CORRIDOR.index_of("A"),)
    assert [run.path.x[-1], run.path.y[-1]] == pytest.approx([3.0, -5.0], abs=0.05)
    assert np.all(run.path.off_map)


def test_a_path_that_stops_mid_hallway_carries_its_stop_prior() -> None:
    odo = legs_odometry((0.0, 8.0), (-Q, 5.0), (np.pi, 5.0), (-Q, 6.0))  # stops at 14 m
    fine = CORRIDOR.with_turnaround_points(spacing_m=1.0)
    result = snap_excursions(fine, segment_chords(odo), start_at_node(fine, "A", 0.0))
    assert fine.turnaround[result.segments[-1].nodes[-1]]
    assert sum(p.cost for p in result.segments) == pytest.approx(result.score)


def test_landing_elsewhere_is_no_turnaround() -> None:
    # into a room at 8 m and out of it at 5 m (another door), then on east to C and north
    odo = legs_odometry((0.0, 8.0), (-Q, 4.0), (-Q, 3.0), (-Q, 4.0), (-Q, 15.0), (Q, 12.0))
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    (away,) = [s for s in run.result.segments if s.off_map]
    assert run.hmap.xy_m[away.nodes[-1]] == pytest.approx([5.0, 0.0])
    assert turnarounds(run) == ()
    assert route_ids(run) == ["A", "C", "N"]


def test_a_room_visit_comes_back_through_its_door() -> None:
    # into a room at 8 m; its dead reckoning comes out 1 m west (drift in the room)
    odo = legs_odometry((0.0, 8.0), (-Q, 4.0), (-Q, 1.0), (-Q, 4.0), (-Q, 12.0), (Q, 12.0))
    args = (CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0))
    fine = CORRIDOR.with_turnaround_points(spacing_m=1.0)
    door = snap_excursions(fine, segment_chords(odo), args[2])
    (away,) = [s for s in door.segments if s.off_map]
    assert away.nodes[0] == away.nodes[-1]
    assert fine.xy_m[away.nodes[-1]] == pytest.approx([8.0, 0.0])
    drifted = snap_excursions(fine, segment_chords(odo), args[2], same_door_bonus=0.0)
    (away,) = [s for s in drifted.segments if s.off_map]
    assert fine.xy_m[away.nodes[-1]] == pytest.approx([7.0, 0.0])
    run = snap_odometry(*args, excursions=True)
    assert route_ids(run) == ["A", "C", "N"]
    assert [run.path.x[-1], run.path.y[-1]] == pytest.approx([20.0, 12.0], abs=0.3)
    (away,) = [s for s in run.result.segments if s.off_map]
    back = int(np.searchsorted(run.path.t, away.segment.t_end, side="right"))
    assert [run.path.x[back], run.path.y[back]] == pytest.approx([8.0, 0.0], abs=0.05)


def test_standing_still_in_a_room_stays_put() -> None:
    # 5 m into a room, 30 s still, back 4 m: the 1 m miss is made up while moving
    still = legs_odometry((0.0, 8.0), (-Q, 5.0))
    rest = legs_odometry((np.pi, 4.0), (-Q, 22.0))
    dm = np.r_[still.dm, np.zeros(300), rest.dm[1:]]
    dr = np.r_[still.dr, np.zeros(300), rest.dr[1:]]
    odo = Odometry(np.arange(dm.size) / 10.0, dm, dr)
    run = snap_odometry(CORRIDOR, odo, start_at_node(CORRIDOR, "A", 0.0), excursions=True)
    stopped = slice(still.t.size, still.t.size + 300)
    assert np.ptp(run.path.y[stopped]) < 1e-9
    assert run.path.y[stopped][0] == pytest.approx(-5.0 + 5.0 / 9.0, abs=0.05)


def test_calibration_skips_excursions() -> None:
    run = snap_odometry(
        CORRIDOR, _room_visit(), start_at_node(CORRIDOR, "A", 0.0), excursions=True
    )
    found = estimate_systematic(run)
    assert found.motion_scale.value == pytest.approx(1.0, abs=0.02)


def test_readings_in_a_room_are_on_no_hallway(
    room_files: tuple[Path, Path], tmp_path: Path
) -> None:
    readings = tmp_path / "r.csv"
    readings.write_text("t,temp\n4,20\n15,21.5\n40,19\n")
    out = tmp_path / "out"
    argv = ["snap", *map(str, room_files), "--start", "A", "--heading", "0", "--excursions"]
    assert main([*argv, "--readings", str(readings), "--no-plot", "--out", str(out)]) == 0
    rows = [line.split(",") for line in (out / "readings.csv").read_text().splitlines()]
    header = rows[0]
    room = dict(zip(header, rows[2], strict=True))
    assert room["status"] == "excursion"
    assert room["hallway_from"] == room["hallway_to"] == ""
    assert room["offset_m"] == ""
    assert float(room["y"]) < -1.0  # in the room, south of the corridor
    assert [dict(zip(header, r, strict=True))["status"] for r in rows[1:]] == [
        "ok",
        "excursion",
        "ok",
    ]
    geo = _strict_json((out / "excursions.geojson").read_text())
    (trip,) = [f for f in geo["features"] if f["properties"]["kind"] == "excursion"]
    assert trip["properties"]["from"] == "A~C@8"
    assert min(y for _, y in trip["geometry"]["coordinates"]) == pytest.approx(-5.0, abs=0.3)
    # read back, the path knows its excursion: hallsnap locate agrees
    again = tmp_path / "again"
    argv = ["locate", str(out / "path.csv"), str(readings), "--map", str(room_files[0])]
    assert main([*argv, "--out", str(again)]) == 0
    assert (again / "readings.csv").read_text() == (out / "readings.csv").read_text()
    placed = _strict_json((out / "readings.geojson").read_text())
    assert len(placed["features"]) == 3


def test_the_drift_is_taken_out_for_each_start_heading_tried() -> None:
    hmap = toy_map("grid")
    walk = ["11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(5), start_heading_rad=0.0)
    drifting = Odometry(odo.t, odo.dm, odo.dr + np.radians(-2.0) * odo.dm)
    run = snap_odometry(hmap, drifting, start_at_node(hmap, "11"), excursions=True)  # 4 ways
    assert np.degrees(run.curvature_bias_rad_per_m) == pytest.approx(-2.0, abs=0.1)
    assert route_ids(run) == walk
    assert run.result.start.heading_rad == pytest.approx(0.0)
    plain = snap_odometry(hmap, odo, start_at_node(hmap, "11", 0.0))
    assert plain.curvature_bias_rad_per_m == 0.0


def test_the_cli_says_what_drift_it_took_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hmap = toy_map("grid")
    walk = ["11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(5), start_heading_rad=0.0)
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", Odometry(odo.t, odo.dm, odo.dr - 0.03 * odo.dm))
    argv = ["snap", str(tmp_path / "map.json"), str(tmp_path / "odo.csv"), "--start", "11"]
    assert main([*argv, "--excursions", "--no-plot", "--out", str(tmp_path / "out")]) == 0
    assert "odometry drift taken out: 1.72 deg/m to the right" in capsys.readouterr().out
    summary = _strict_json((tmp_path / "out" / "summary.json").read_text())
    assert summary["curvature_bias_deg_per_m"] == pytest.approx(-1.72, abs=0.01)


def test_starts_a_whole_turn_apart_are_one_heading(monkeypatch: pytest.MonkeyPatch) -> None:
    import hallsnap.pipeline as pipeline

    calls: list[float] = []
    real = pipeline.curvature_bias

    def counted(*args: Any, **kwargs: Any) -> float:
        calls.append(args[2])
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "curvature_bias", counted)
    (start,) = start_at_node(CORRIDOR, "A", 0.0)
    turned = dataclasses.replace(start, heading_rad=2 * np.pi)
    snap_odometry(CORRIDOR, _room_visit(), [start, turned], excursions=True)
    assert calls == [0.0]


HALL_40M = ([("A", 0, 0), ("B", 40, 0)], [("A", "B")])
SAME_DOOR = {"back where it left": 0.3}  # placed back at its door: this far from the truth
ROOMS = {
    # a room visit that comes back 2.5 m further on, between two 1 m points
    "between points": [(0.0, 10.0), (Q, 3.0), (-Q, 2.5), (-Q, 3.0), (Q, 10.0)],
    # ... 2.4 m on, then a 3.6 m run and a turn back: the run's own length counts
    "then back": [(0.0, 10.0), (Q, 3.0), (-Q, 2.4), (-Q, 3.0), (Q, 3.6), (2 * Q, 8.0)],
    # ... back 0.3 m from where it left: through the same door, so back where it left
    "back where it left": [(0.0, 10.0), (Q, 3.0), (-Q, 0.3), (-Q, 3.0), (Q, 10.0)],
    "two rooms": [
        (0.0, 10.0),
        (Q, 3.0),
        (-Q, 2.4),
        (-Q, 3.0),
        (Q, 3.6),
        (Q, 3.0),
        (-Q, 2.3),
        (-Q, 3.0),
        (Q, 6.0),
    ],
}


def snap_rooms(
    points: list[tuple[str, float, float]], halls: list[tuple[str, str]], legs: Any
) -> tuple[Any, Any, Any]:
    hmap = HallwayMap.from_records(points, halls)
    odo = legs_odometry(*legs)
    run = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0), excursions=True, open_end=True)
    x, y, _ = odo.dead_reckon(0.0, 0.0, 0.0)
    return run, x, y


@pytest.mark.parametrize("name", sorted(ROOMS))
def test_landings_and_runs_are_placed_where_their_dead_reckoning_puts_them(name: str) -> None:
    """Noise-free, the path is the truth, though the search's points are 1 m apart.

    But for a room left by the door it was entered by, 0.3 m off: it is put back there.
    """
    run, x, y = snap_rooms(*HALL_40M, ROOMS[name])
    assert any(s.off_map for s in run.result.segments)
    error = np.hypot(run.path.x - x, run.path.y - y)
    if name not in SAME_DOOR:
        assert error.max() < 1e-6
        return
    (away,) = [s for s in run.result.segments if s.off_map]
    # exact until it goes in; the room bent to come out at the door; then that far off
    assert error[: away.segment.i_start + 1].max() < 1e-6
    assert error[away.segment.i_end :] == pytest.approx(SAME_DOOR[name])
    assert error.max() < SAME_DOOR[name] + 1e-6
    for u in turnarounds(run):  # as placed, at the time it turned back
        i = int(np.searchsorted(run.path.t, u.t_s))
        assert u.xy_m == pytest.approx((run.path.x[i], run.path.y[i]), abs=1e-6)
    for f in path_geojson(run)["features"]:
        if f["properties"]["kind"] == "excursion":  # leaves from the path, no jump
            first = np.array(f["geometry"]["coordinates"][:2])
            assert np.hypot(*(first[1] - first[0])) < 0.2


@pytest.mark.parametrize("bend_deg", [0.0, 8.0])
def test_an_intersection_a_run_passes_stays_where_the_map_has_it(bend_deg: float) -> None:
    """Refining a landing moves points along their hallways only, and no intersection."""
    b = np.radians(bend_deg)
    points = [("A", 0, 0), ("C", 20, 0), ("B", 20 + 20 * np.cos(b), 20 * np.sin(b)), ("D", 20, -8)]
    halls = [("A", "C"), ("C", "B"), ("C", "D")]
    run, x, y = snap_rooms(
        points, halls, [(0.0, 10.0), (Q, 3.0), (-Q, 2.5), (-Q, 3.0), (Q, 7.5), (b, 7.0)]
    )
    hmap = run.hmap
    at = [k for k, n in enumerate(run.result.intersections) if hmap.ids[n] == "C"]
    assert at
    for k in at:
        assert run.path.vertices_xy_m[k] == pytest.approx(hmap.xy_m[hmap.index_of("C")])
    on = ~run.path.off_map
    samples = np.column_stack([run.path.x, run.path.y])[on]
    for xy in (samples, run.path.vertices_xy_m):
        gap = np.min(
            [_to_segment(xy, hmap.xy_m[i], hmap.xy_m[j]) for i, j in hmap.hallways], axis=0
        )
        assert gap.max() < 1e-9
    assert np.hypot(run.path.x - x, run.path.y - y).max() <= 0.5 + 1e-9  # half a spacing


def _to_segment(p: Any, a: Any, b: Any) -> Any:
    d = b - a
    t = np.clip(((p - a) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)  # a piece may be a point
    return np.hypot(*(p - (a + t[:, None] * d)).T)


def test_an_excursion_back_where_it_left_lands_at_its_last_sample() -> None:
    """The landing vertex's time is the excursion's last sample, where it is placed."""
    run, x, y = snap_rooms(*HALL_40M, [(0.0, 10.3), (Q, 3.0), (-Q, 0.2), (-Q, 3.0), (-Q, 6.0)])
    k = [s.off_map for s in run.result.segments].index(True)
    excursion = run.result.segments[k]
    assert excursion.nodes[0] == excursion.nodes[-1]  # no length on the map
    vt = run.path.vertices_t
    assert np.all(np.diff(vt) >= 0)
    landing = sum(len(s.nodes) - 1 for s in run.result.segments[: k + 1])
    assert vt[landing] == run.path.t[excursion.segment.i_end - 1]
    i = excursion.segment.i_end - 1
    assert run.path.vertices_xy_m[landing] == pytest.approx((run.path.x[i], run.path.y[i]))
    assert run.path.vertices_xy_m[landing] == pytest.approx(run.path.vertices_xy_m[landing - 1])
    assert np.hypot(run.path.x - x, run.path.y - y).max() == pytest.approx(0.2)  # its door


def test_a_start_between_points_is_placed_where_it_is() -> None:
    """A start pose 3.3 m along: the search starts from the point at 3 m, the path at 3.3.

    Each point stays within half a spacing of the search's: here the landing would need
    0.8 m (the start's 0.3 and the room's 0.5), so the path is up to 0.3 m off after it.
    """
    hmap = HallwayMap.from_records(*HALL_40M)
    odo = legs_odometry(*ROOMS["between points"])
    run = snap_odometry(
        hmap, odo, start_at_pose(hmap, 3.3, 0.0, 0.0), excursions=True, open_end=True
    )
    x, y, _ = odo.dead_reckon(3.3, 0.0, 0.0)
    assert (run.path.x[0], run.path.y[0]) == pytest.approx((3.3, 0.0))
    first = run.result.segments[0].segment.i_end
    assert np.hypot(run.path.x - x, run.path.y - y)[:first].max() < 1e-6
    assert np.hypot(run.path.x - x, run.path.y - y).max() <= 0.3 + 1e-6


def test_a_room_left_by_its_door_from_a_start_pose_comes_back_to_the_pose() -> None:
    # from 3.3 m along (the search's point is at 3 m) straight into a room and back out
    hmap = HallwayMap.from_records(*HALL_40M)
    odo = legs_odometry((Q, 3.0), (2 * Q, 3.0), (Q, 10.0))
    run = snap_odometry(
        hmap, odo, start_at_pose(hmap, 3.3, 0.0, 0.0), excursions=True, open_end=True
    )
    (away,) = [s for s in run.result.segments if s.off_map]
    assert away.nodes[0] == away.nodes[-1]
    x, y, _ = odo.dead_reckon(3.3, 0.0, 0.0)
    assert np.hypot(run.path.x - x, run.path.y - y).max() < 1e-6


@pytest.mark.parametrize("name", sorted(ROOMS))
def test_the_geojson_line_keeps_where_excursions_leave_and_land(name: str) -> None:
    """Every sample on the map lies on the path's LineString, near where it is at its time.

    (Near: between vertices a reader interpolates in time, and the device's speed varies.)
    """
    run, x, y = snap_rooms(*HALL_40M, ROOMS[name])
    line = next(f for f in path_geojson(run)["features"] if f["properties"]["kind"] == "path")
    xy = np.asarray(line["geometry"]["coordinates"])
    vt = np.asarray(line["properties"]["times"])
    assert np.all(np.diff(vt) >= 0)
    on = ~run.path.off_map
    t = run.path.t[on]
    # where the line says the device was at each sample's time
    inside = (t >= vt[0]) & (t <= vt[-1])
    at = np.column_stack([np.interp(t, vt, xy[:, 0]), np.interp(t, vt, xy[:, 1])])[inside]
    placed = np.column_stack([run.path.x, run.path.y])[on]
    assert np.hypot(*(at - placed[inside]).T).max() < 0.2
    for k in np.flatnonzero(np.diff(vt) > 0):  # each piece of the line is straight ...
        seen = (t >= vt[k]) & (t <= vt[k + 1])
        if seen.any():  # ... and on it, the samples of its time
            gap = _to_segment(placed[seen], xy[k], xy[k + 1])
            assert gap.max() < 1e-3
    assert np.hypot(run.path.x - x, run.path.y - y).max() < SAME_DOOR.get(name, 0.0) + 1e-6


def test_geojson_turnaround_points_are_where_the_path_turned() -> None:
    """As placed: the run after the room turns back 15.7 m along, between the points."""
    legs = [(0.0, 10.0), (Q, 3.0), (-Q, 2.4), (-Q, 3.0), (Q, 3.3), (2 * Q, 8.0)]
    run, _, _ = snap_rooms(*HALL_40M, legs)
    backs = turnarounds(run)
    assert backs
    features = path_geojson(run)["features"]
    points = [f for f in features if f["properties"]["kind"] == "turnaround"]
    assert [f["properties"]["id"] for f in points] == [run.hmap.ids[u.node] for u in backs]
    for f, u in zip(points, backs, strict=True):
        assert f["geometry"]["coordinates"] == pytest.approx(list(u.xy_m), abs=1e-4)
    assert backs[0].xy_m != tuple(run.hmap.xy_m[backs[0].node])


# excursions="auto": the snap with excursions where the log leaves the map


def test_auto_takes_excursions_for_a_room_visit() -> None:
    starts = start_at_node(CORRIDOR, "A", 0.0)
    run = snap_odometry(CORRIDOR, _room_visit(), starts, excursions="auto")
    away = snap_odometry(CORRIDOR, _room_visit(), starts, excursions=True)
    check = run.excursion_check
    assert check is not None
    assert (check.tried, check.taken, check.excursions) == (True, True, 1)
    assert check.off_map_fraction == pytest.approx(16.0 / 48.0, abs=0.02)
    assert check.reason == "1 excursion off the map, 33.3 % of the travel: taken"
    assert run.result.metric == "excursions"
    assert np.array_equal(run.path.x, away.path.x)
    assert np.array_equal(run.path.y, away.path.y)


def test_auto_keeps_the_plain_snap_where_the_log_stays_on_the_map() -> None:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "10", "20", "21", "22", "12"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(2))
    a, b = hmap.xy_m[hmap.index_of("00")], hmap.xy_m[hmap.index_of("01")]
    starts = start_at_node(hmap, "00", float(np.arctan2(*(b - a)[::-1])))
    run = snap_odometry(hmap, odo, starts, excursions="auto")
    plain = snap_odometry(hmap, odo, starts)
    assert run.excursion_check is not None
    assert run.excursion_check.tried
    assert not run.excursion_check.taken
    assert run.excursion_check.reason == "no excursion off the map: not needed"
    assert route_ids(run) == route_ids(plain) == walk
    assert run.result.score == plain.result.score
    assert np.array_equal(run.path.x, plain.path.x)
    assert plain.excursion_check is None


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"method": "greedy"}, "not tried: method 'greedy' (excursions need global search)"),
        ({"metric": "gaussian"}, "not tried: a metric was chosen"),
    ],
)
def test_auto_does_not_try_what_excursions_cannot_do(kwargs: Any, reason: str) -> None:
    options = {"starts": start_at_node(CORRIDOR, "A", 0.0), **kwargs}
    run = snap_odometry(CORRIDOR, _room_visit(), excursions="auto", **options)
    plain = snap_odometry(CORRIDOR, _room_visit(), **options)
    check = run.excursion_check
    assert check is not None
    assert (check.tried, check.taken, check.excursions) == (False, False, 0)
    assert np.isnan(check.off_map_fraction)
    assert check.reason.startswith(reason)
    assert route_ids(run) == route_ids(plain)
    assert run.result.score == plain.result.score
    assert check.as_dict()["off_map_fraction"] is None


def test_auto_with_an_unknown_start_starts_where_the_plain_snap_did() -> None:
    """Here the room visit misleads the plain snap's start (B, not A), and so this one."""
    run = snap_odometry(CORRIDOR, _room_visit(), None, excursions="auto")
    plain = snap_odometry(CORRIDOR, _room_visit(), None)
    check = run.excursion_check
    assert check is not None
    assert (check.tried, check.taken) == (True, True)
    assert check.reason.endswith("(from the start the plain snap found, B)")
    assert run.result.metric == "excursions"
    assert np.array_equal(run.result.start.xy_m, plain.result.start.xy_m)
    assert run.result.start.heading_rad == plain.result.start.heading_rad


def test_auto_does_not_try_a_log_too_long(monkeypatch: pytest.MonkeyPatch) -> None:
    import hallsnap.pipeline as pipeline

    monkeypatch.setattr(pipeline, "AUTO_MAX_SAMPLES", 100)
    starts = start_at_node(CORRIDOR, "A", 0.0)
    run = snap_odometry(CORRIDOR, _room_visit(), starts, excursions="auto")
    assert run.excursion_check is not None
    assert not run.excursion_check.tried
    assert run.excursion_check.reason == (
        f"not tried: {len(_room_visit()):,} samples, more than 100"
    )
    assert run.result.metric != "excursions"


def test_auto_keeps_the_plain_snap_if_excursions_fail(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(excursions, "MAX_CELLS", 10)
    starts = start_at_node(CORRIDOR, "A", 0.0)
    run = snap_odometry(CORRIDOR, _room_visit(), starts, excursions="auto")
    check = run.excursion_check
    assert check is not None
    assert (check.tried, check.taken) == (True, False)
    assert check.reason.startswith("tried, and failed: excursions: ")
    assert "split the log" in check.reason
    assert run.result.metric != "excursions"


def test_excursions_must_be_a_known_mode() -> None:
    with pytest.raises(SnapError, match="excursions: expected True, False or 'auto', got 'yes'"):
        snap_odometry(CORRIDOR, _room_visit(), start_at_node(CORRIDOR, "A", 0.0), excursions="yes")  # type: ignore[arg-type]


def test_the_cli_tries_excursions_by_default(
    room_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["snap", *map(str, room_files), "--start", "A", "--heading", "0", "--no-plot"]
    assert main([*argv, "--out", str(tmp_path / "auto")]) == 0
    text = capsys.readouterr().out
    assert "excursions (auto): 1 excursion off the map, 33.3 % of the travel: taken" in text
    summary = _strict_json((tmp_path / "auto" / "summary.json").read_text())
    assert summary["metric"] == "excursions"
    assert summary["excursions_auto"]["taken"] is True
    assert len(summary["excursions"]) == 1
    # --no-excursions: the plain snap, as before
    assert main([*argv, "--no-excursions", "--out", str(tmp_path / "off")]) == 0
    assert "excursions (auto)" not in capsys.readouterr().out
    plain = _strict_json((tmp_path / "off" / "summary.json").read_text())
    assert plain["metric"] == "gaussian"
    assert plain["excursions_auto"] is None
    assert plain["excursions"] == []


def test_the_cli_does_not_try_excursions_with_plain_options(
    room_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Options only the plain snap has rule 'auto' out, without an error."""
    argv = ["snap", *map(str, room_files), "--start", "A", "--heading", "0", "--no-plot"]
    assert main([*argv, "--alternatives", "2", "--out", str(tmp_path / "out")]) == 0
    why = "not tried: --alternatives given (the plain snap's options)"
    assert f"excursions (auto): {why}" in capsys.readouterr().out
    summary = _strict_json((tmp_path / "out" / "summary.json").read_text())
    assert summary["metric"] == "gaussian"
    assert summary["alternatives"]
    assert summary["excursions_auto"] == {
        "tried": False,
        "taken": False,
        "off_map_fraction": None,
        "excursions": 0,
        "reason": why,
    }
    assert main([*argv, "--calibrate", "--metric", "relative", "--out", str(tmp_path / "c")]) == 0
    assert "not tried: --calibrate, --metric given" in capsys.readouterr().out


def test_the_cli_takes_excursions_or_not_excursions() -> None:
    with pytest.raises(SystemExit) as exc:
        main(["snap", "m.json", "o.csv", "--excursions", "--no-excursions"])
    assert exc.value.code == 2


@pytest.mark.parametrize(
    ("room_m", "reason"),
    [
        (1.0, r"1 excursion off the map, 1\.0 % of the travel \(under 2 %\): not taken"),
        (1.995, r"1 excursion off the map, 1\.9\d % of the travel \(under 2 %\): not taken"),
        (3.0, r"1 excursion off the map, 2\.9 % of the travel: taken"),
    ],
)
def test_auto_takes_excursions_from_2_percent_of_the_travel(room_m: float, reason: str) -> None:
    """A step into a doorway on the way: 2 x room_m off the map in about 200 m."""
    hmap = HallwayMap.from_records(*HALL_40M)
    legs = [(0.0, 40.0), (np.pi, 40.0), (np.pi, 40.0), (np.pi, 20.0), (Q, room_m)]
    legs += [(np.pi, room_m), (Q, 20.0), (np.pi, 40.0)]
    run = snap_odometry(
        hmap, legs_odometry(*legs), start_at_node(hmap, "A", 0.0), excursions="auto"
    )
    assert run.excursion_check is not None
    assert re.fullmatch(reason, run.excursion_check.reason)  # 2.0 would read as taken
    assert (run.result.metric == "excursions") == reason.endswith(": taken")
    assert route_ids(run) == ["A", "B", "A", "B", "A", "B"]


def test_several_starts_are_one_search_from_the_plain_snaps(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A node without a heading: the search with excursions runs once, not per heading."""
    import hallsnap.pipeline as pipeline

    calls: list[int] = []
    real = pipeline.snap_excursions

    def counted(*args: Any, **kwargs: Any) -> Any:
        calls.append(len(args[2]))
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "snap_excursions", counted)
    (start,) = start_at_node(CORRIDOR, "A", 0.0)
    starts = [dataclasses.replace(start, heading_rad=h) for h in (np.pi, 0.0)]
    run = snap_odometry(CORRIDOR, _room_visit(), starts, excursions="auto")
    assert calls == [1]
    assert run.excursion_check is not None
    assert run.excursion_check.reason.endswith("(from the start the plain snap found, A)")
    assert route_ids(run) == ["A", "C", "N"]


def test_a_log_all_off_the_map_from_between_points_has_outputs(tmp_path: Path) -> None:
    """The path never leaves its first point: that point is its route, no IndexError."""
    hmap = HallwayMap.from_records(*HALL_40M)
    odo = legs_odometry((Q, 3.0), (-Q, 2.0))
    run = snap_odometry(hmap, odo, start_at_pose(hmap, 5.3, 0.0, 0.0), excursions=True)
    assert [s.off_map for s in run.result.segments] == [True]
    assert route_ids(run) == ["A~B@5"]
    summary = summary_dict(run)
    assert summary["intersections"] == ["A~B@5"]
    assert summary["start"]["intersection"] == "A~B@5"
    kinds = [f["properties"]["kind"] for f in path_geojson(run)["features"]]
    assert kinds == ["path", "excursion"]
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", odo)
    argv = ["snap", str(tmp_path / "map.json"), str(tmp_path / "odo.csv")]
    argv += ["--start-pose", "5.3,0,0", "--no-plot", "--out", str(tmp_path / "out")]
    assert main(argv) == 0
    assert _strict_json((tmp_path / "out" / "summary.json").read_text())["excursions"]


def test_an_unknown_start_that_turns_first_is_kept_as_the_plain_snap_found_it() -> None:
    """The log starts with a turn on the spot: the start the plain snap finds has a
    heading along no hallway there.  The search with excursions takes it as it is (made a
    start pose again, it found no hallway along it and the snap failed)."""
    legs = [(-Q, 8.0), (-Q, 5.0), (Q, 3.0), (np.pi, 3.0), (-Q, 5.0), (-Q, 12.0), (Q, 12.0)]
    odo = legs_odometry(*legs)
    plain = snap_odometry(CORRIDOR, odo, None)
    found = plain.result.start
    with pytest.raises(SnapError, match="expected within 5 m of a hallway along its heading"):
        start_at_pose(CORRIDOR, float(found.xy_m[0]), float(found.xy_m[1]), found.heading_rad)
    for mode in ("auto", True):
        run = snap_odometry(CORRIDOR, odo, None, excursions=mode)
        assert run.result.metric == "excursions"
        assert run.result.start.node == found.node
        assert run.result.start.heading_rad == found.heading_rad


def test_auto_does_not_try_a_map_too_big(monkeypatch: pytest.MonkeyPatch) -> None:
    import hallsnap.pipeline as pipeline

    monkeypatch.setattr(pipeline, "AUTO_MAX_POINTS", 10)
    starts = start_at_node(CORRIDOR, "A", 0.0)
    for spacing, points in ((None, 43), (2.0, 22)):
        run = snap_odometry(
            CORRIDOR, _room_visit(), starts, excursions="auto", turnaround_spacing_m=spacing
        )
        assert run.excursion_check is not None
        assert run.excursion_check.reason == (
            f"not tried: the map with turnaround points every {spacing or 1:g} m has "
            f"{points} points, more than 10"
        )
        assert points == len(CORRIDOR.with_turnaround_points(spacing_m=spacing or 1.0))
