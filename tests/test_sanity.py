"""Dubious input gets a warning or an error, never a confident answer (issue 18)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import HallwayMap, Odometry, walk_odometry
from hallsnap.cli import main
from hallsnap.errors import OdometryError
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.sanity import (
    check_odometry,
    check_overlap,
    describe_map_faults,
    peak_turn_rate,
)

WALK = ["00", "01", "02", "12", "11"]


@pytest.fixture
def grid(tmp_path: Path) -> tuple[Path, Odometry]:
    hmap = toy_map("grid")
    write_map_json(tmp_path / "map.json", hmap)
    return tmp_path / "map.json", walk_odometry(hmap, WALK, rng=np.random.default_rng(1))


def snap(map_path: Path, odo: Odometry, tmp_path: Path, *more: str) -> int:
    write_odometry_csv(tmp_path / "odo.csv", odo)
    argv = ["snap", str(map_path), str(tmp_path / "odo.csv"), "--no-plot"]
    return main([*argv, "--out", str(tmp_path / "out"), *more])


def test_time_that_never_advances_is_refused(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    frozen = Odometry(np.full(len(odo), 12.5), odo.dm, odo.dr)
    assert snap(map_path, frozen, tmp_path, "--start", "00") == 2
    assert "time never advances: all 843 samples at t = 12.5 s" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_time_in_the_wrong_unit_is_refused(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    fast = Odometry(odo.t * 1e-6, odo.dm, odo.dr)  # the writer keeps microseconds
    assert snap(map_path, fast, tmp_path, "--start", "00") == 2
    err = capsys.readouterr().err
    assert "m/s); expected an indoor speed (at most 50 m/s)" in err
    assert "are the times in seconds" in err


def test_angles_that_look_like_degrees_are_warned(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    degrees = Odometry(odo.t, odo.dm, np.degrees(odo.dr))
    snap(map_path, degrees, tmp_path, "--start", "00")
    err = capsys.readouterr().err
    assert "warning: " in err
    assert "are the angles in degrees? hallsnap reads radians" in err


def test_radians_are_not_warned(
    grid: tuple[Path, Odometry], caplog: pytest.LogCaptureFixture
) -> None:
    _, odo = grid
    with caplog.at_level(logging.WARNING):
        check_odometry(odo, source="odo.csv")
    assert not caplog.records
    assert peak_turn_rate(odo.t, odo.dr) < 2 * np.pi


def test_readings_on_another_clock_are_refused_unless_allowed(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    readings = tmp_path / "r.csv"
    readings.write_text("t,lux\n1700000000.0,300\n1700000001.0,310\n")  # epoch seconds
    more = ["--start", "00", "--readings", str(readings)]
    assert snap(map_path, odo, tmp_path, *more) == 2
    err = capsys.readouterr().err
    assert "none of the 2 readings (t 1.7e+09 to 1.7e+09 s) falls within" in err
    assert "--allow-unlocated" in err
    assert not (tmp_path / "out").exists()
    assert snap(map_path, odo, tmp_path, *more, "--allow-unlocated") == 0
    assert "located 0 of 2 readings" in capsys.readouterr().out


def test_some_readings_outside_the_log_are_warned(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING):
        check_overlap(np.array([1.0, 5.0, 99.0]), 0.0, 10.0, source="r.csv")
    assert "r.csv: 1 of 3 readings fall outside the log's time span" in caplog.text


def test_locate_refuses_readings_on_another_clock(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    assert snap(map_path, odo, tmp_path, "--start", "00") == 0
    readings = tmp_path / "r.csv"
    readings.write_text("t,lux\n-500,300\n")
    argv = [
        "locate",
        str(tmp_path / "out" / "path.csv"),
        str(readings),
        "--out",
        str(tmp_path / "l"),
    ]
    assert main(argv) == 2
    assert "none of the 1 readings" in capsys.readouterr().err


def test_a_map_in_pieces_is_warned(
    tmp_path: Path, grid: tuple[Path, Odometry], capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    doc = json.loads(map_path.read_text())
    for k in range(29):  # 29 stray hallways far away: 30 parts
        doc["intersections"] += [{"id": f"s{k}", "x": 500 + 10 * k, "y": 0}]
        doc["intersections"] += [{"id": f"t{k}", "x": 500 + 10 * k, "y": 5}]
        doc["hallways"].append([f"s{k}", f"t{k}"])
    map_path.write_text(json.dumps(doc))
    assert snap(map_path, odo, tmp_path, "--start", "00", "--heading", "0") == 0
    err = capsys.readouterr().err
    assert "warning: " in err
    assert "the map is in 30 parts no hallway joins" in err


def test_crossings_without_an_intersection_are_warned() -> None:
    plus = HallwayMap.from_records(
        [("A", 0, 0), ("B", 10, 0), ("C", 5, -5), ("D", 5, 5), ("E", 10, 5)],
        [("A", "B"), ("C", "D"), ("B", "E"), ("D", "E")],
    )
    assert describe_map_faults(plus) == "1 pair of hallways cross without an intersection"
    assert describe_map_faults(toy_map("grid")) is None


def test_a_log_that_turns_where_its_part_of_the_map_cannot_is_refused(
    tmp_path: Path, grid: tuple[Path, Odometry], capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    doc = json.loads(map_path.read_text())
    doc["intersections"] += [{"id": "s", "x": 500, "y": 0}, {"id": "t", "x": 540, "y": 0}]
    doc["hallways"].append(["s", "t"])  # an isolated straight corridor
    map_path.write_text(json.dumps(doc))
    assert snap(map_path, odo, tmp_path, "--start", "s", "--heading", "0") == 2
    err = capsys.readouterr().err
    assert "error: no path on the map can fit the log: it turns " in err
    assert "(40 m of hallway in one line) has no turn; the map is in 2 part(s)" in err


def test_an_unknown_start_comes_with_its_confidence(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, _ = grid
    hmap = toy_map("grid")
    straight = walk_odometry(hmap, ["00", "01", "02"], rng=np.random.default_rng(2))
    assert snap(map_path, straight, tmp_path, "--start", "auto") == 0
    captured = capsys.readouterr()
    assert "confidence" in captured.out
    confidence = float(captured.out.split("confidence ")[1].split()[0])
    assert confidence < 0.5  # a straight 20 m: any side of the grid fits
    assert "warning: low confidence: the path found has a probability of" in captured.err


def test_a_clear_start_has_no_warning(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    assert snap(map_path, odo, tmp_path, "--start", "00", "--alternatives", "3") == 0
    captured = capsys.readouterr()
    assert "confidence" in captured.out
    assert "low confidence" not in captured.err


def test_evaluate_without_overlap_is_an_error_and_its_json_strict(
    grid: tuple[Path, Odometry], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo = grid
    assert snap(map_path, odo, tmp_path, "--start", "00") == 0
    truth = tmp_path / "truth.csv"
    truth.write_text("t,x,y,theta\n5000,0,0,0\n5001,1,0,0\n")
    path = tmp_path / "out" / "path.csv"
    assert main(["evaluate", str(path), str(truth), "--out", str(tmp_path / "ev")]) == 2
    assert "no ground-truth time" in capsys.readouterr().err
    assert not (tmp_path / "ev").exists()
    truth.write_text("t,x,y,theta\n1,0,0,0\n5000,1,0,0\n")
    assert main(["evaluate", str(path), str(truth), "--out", str(tmp_path / "ev")]) == 0
    text = (tmp_path / "ev" / "evaluation.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in evaluation.json"))


def test_check_odometry_in_the_library() -> None:
    with pytest.raises(OdometryError, match="time never advances"):
        check_odometry(Odometry(np.zeros(4), np.ones(4), np.zeros(4)), source="log")
