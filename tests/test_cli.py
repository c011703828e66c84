from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import walk_odometry
from hallsnap.cli import main
from hallsnap.io import read_path_csv, write_map_json, write_odometry_csv

MANIFEST = ".hallsnap-outputs.json"  # what hallsnap wrote in the folder
OUTPUTS = [
    MANIFEST,
    "intersections.geojson",
    "path.csv",
    "path.geojson",
    "report.html",
    "report.png",
    "summary.json",
]


@pytest.fixture
def grid_files(tmp_path: Path) -> tuple[Path, Path]:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, ["00", "01", "02", "12", "11"], rng=np.random.default_rng(1))
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", odo)
    return tmp_path / "map.json", tmp_path / "odo.csv"


def test_snap_writes_every_output(
    grid_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        ["snap", *map(str, grid_files), "--start", "00", "--heading", "0", "--out", str(out)]
    )
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == OUTPUTS
    summary = json.loads((out / "summary.json").read_text())
    assert summary["intersections"] == ["00", "01", "02", "12", "11"]
    assert summary["method"] == "global"
    assert summary["metric"] == "gaussian"
    assert [s["from"] for s in summary["segments"]] == ["00", "02", "12"]
    assert set(summary["segments"][0]) >= {
        "index",
        "t_start",
        "t_end",
        "from",
        "to",
        "dM",
        "dR",
        "hM",
        "hR",
        "motion_error",
        "rotation_error_rad",
    }
    _, x, y, _ = read_path_csv(out / "path.csv")
    assert (x[-1], y[-1]) == pytest.approx((10.0, 10.0))
    geo = json.loads((out / "path.geojson").read_text())
    assert [f["geometry"]["type"] for f in geo["features"]] == ["LineString"]
    points = json.loads((out / "intersections.geojson").read_text())["features"]
    assert {f["properties"]["id"] for f in points} == {"00", "01", "02", "12", "11"}
    assert summary["placement"]["kind"] == "local"
    printed = capsys.readouterr().out
    assert "path: 00 > 01 > 02 > 12 > 11" in printed
    assert "wrote intersections.geojson, path.csv" in printed


def test_snap_tries_every_heading_and_takes_a_start_pose(
    grid_files: tuple[Path, Path], tmp_path: Path
) -> None:
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start",
                "00",
                "--out",
                str(tmp_path / "a"),
                "--no-plot",
            ]
        )
        == 0
    )
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["start"]["heading_deg"] == 0
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start-pose",
                "0.3,0.2,2",
                "--metric",
                "distance",
                "--out",
                str(tmp_path / "b"),
                "--no-plot",
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["intersections"][0] == "00"
    assert summary["metric"] == "distance"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--start", "ZZ"], "start: unknown intersection 'ZZ'"),
        (["--start", "00", "--heading", "east"], "argument --heading: expected degrees"),
        (["--start-pose", "1,2"], "argument --start-pose: expected X,Y,DEG"),
        (["--start-pose", "1,2,nan"], "argument --start-pose: expected X,Y,DEG"),
        (["--start-pose", "500,500,0"], "expected within 5 m of a hallway"),
        (["--start-pose", "0,0,0", "--heading", "3"], "--heading goes with --start"),
        ([], "one of the arguments --start --start-pose is required"),
    ],
)
def test_bad_start_is_one_line_and_exit_2(
    grid_files: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    out = tmp_path / "out"
    assert run(["snap", *map(str, grid_files), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not out.exists()


def run(argv: list[str]) -> int | str | None:
    """Exit code of the CLI, whether it returns it or argparse exits with it."""
    try:
        return main(argv)
    except SystemExit as done:
        return done.code


@pytest.mark.parametrize(
    ("odometry", "map_text", "message"),
    [
        ("t,dm,dr\n", None, "header only"),
        ("t,dm,dr\n0,0,0\n1,x,0\n", None, "line 3: column dm: expected a number, got 'x'"),
        ("t,dm,dr\n0,0,0\n2,0,0\n1,0,0\n", None, "line 4: time goes backwards"),
        (None, "{", "expected JSON"),
        (None, '{"intersections": [], "hallways": []}', "expected at least one intersection"),
    ],
)
def test_bad_files_exit_2_and_leave_nothing(
    tmp_path: Path,
    grid_files: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
    odometry: str | None,
    map_text: str | None,
    message: str,
) -> None:
    map_path, odo_path = grid_files
    if odometry is not None:
        odo_path.write_text(odometry)
    if map_text is not None:
        map_path.write_text(map_text)
    out = tmp_path / "out"
    code = main(["snap", str(map_path), str(odo_path), "--start", "00", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ")
    assert message in err
    assert err.count("\n") == 1
    assert not out.exists()


def test_missing_odometry_and_directory(
    grid_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, _ = grid_files
    assert main(["snap", str(map_path), str(tmp_path / "nope.csv"), "--start", "00"]) == 2
    assert "odometry file not found" in capsys.readouterr().err
    assert main(["snap", str(map_path), str(tmp_path), "--start", "00"]) == 2
    assert "expected a ROS 2 bag folder (with metadata.yaml)" in capsys.readouterr().err


def test_debug_shows_the_traceback(grid_files: tuple[Path, Path]) -> None:
    from hallsnap import SnapError

    with pytest.raises(SnapError):
        main(["--debug", "snap", *map(str, grid_files), "--start", "ZZ"])


def test_an_existing_output_folder_keeps_other_files(
    grid_files: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert (
        main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out), "--no-plot"]) == 0
    )
    assert (out / "mine.txt").read_text() == "keep"
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_demo_finds_the_known_walk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["demo", "--out", str(tmp_path / "demo")])
    printed = capsys.readouterr().out
    assert code == 0
    assert "the path found is the known walk" in printed
    assert "the coldest metre of hallway is 0.5 m from the draughty window" in printed
    assert "excursions (auto): no excursion off the map: not needed" in printed  # tried
    assert sorted(p.name for p in (tmp_path / "demo").iterdir()) == sorted(
        [*OUTPUTS, "readings.csv", "readings.geojson", "values.png"]
    )


def test_python_dash_m_runs(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "hallsnap", "--version"],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert done.returncode == 0
    assert done.stdout.startswith("hallsnap ")


@pytest.mark.parametrize(
    ("package", "picture"), [("matplotlib", "report.png"), ("plotly", "report.html")]
)
def test_without_a_plotting_package_the_rest_is_written(
    grid_files: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    package: str,
    picture: str,
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == package else real(name, *a),
    )
    out = tmp_path / "out"
    assert main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(set(OUTPUTS) - {picture})
    assert capsys.readouterr().err == (
        f"warning: no {picture}: it needs {package}: pip install 'hallsnap[plot]'\n"
    )


def test_debug_also_goes_after_the_subcommand(grid_files: tuple[Path, Path]) -> None:
    from hallsnap import SnapError

    with pytest.raises(SnapError):
        main(["snap", *map(str, grid_files), "--start", "ZZ", "--debug"])


def test_a_non_number_window_names_the_option(
    grid_files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["snap", *map(str, grid_files), "--start", "00", "--window", "wide"]) == 2
    assert "argument --window: expected a number, got 'wide'" in capsys.readouterr().err


def test_a_new_run_removes_stale_outputs(grid_files: tuple[Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out)]) == 0
    assert (out / "report.png").exists()
    assert (
        main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out), "--no-plot"]) == 0
    )
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "intersections.geojson",
        "path.csv",
        "path.geojson",
        "summary.json",
    ]


def test_a_failed_write_leaves_nothing_behind(
    grid_files: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import time

    from hallsnap import HallsnapError, outputs

    def broken(*_: object) -> None:
        raise HallsnapError("disk full (simulated)")

    monkeypatch.setattr(outputs, "write_path_csv", broken)
    out = tmp_path / "out"
    assert main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out)]) == 2
    time.sleep(0.5)  # a report worker left running would write by now
    assert not out.exists()
    assert "disk full (simulated)" in capsys.readouterr().err


def test_an_unwritable_output_folder_is_bad_input(
    grid_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert (
        main(["snap", *map(str, grid_files), "--start", "00", "--out", str(blocker / "sub")]) == 2
    )
    assert "cannot create the output directory" in capsys.readouterr().err


def test_a_log_without_motion_is_refused(
    grid_files: tuple[Path, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    map_path, odo_path = grid_files
    odo_path.write_text("t,dm,dr\n0,0,0\n1,0,0.1\n2,0,0\n")
    assert (
        main(["snap", str(map_path), str(odo_path), "--start", "00", "--out", str(tmp_path / "o")])
        == 2
    )
    assert "no forward motion" in capsys.readouterr().err


def test_straight_tolerance_is_checked_by_the_parser(
    grid_files: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["snap", *map(str, grid_files), "--start", "00", "--straight-tolerance", "95"]) == 2
    assert "argument --straight-tolerance: expected degrees in [0, 90)" in capsys.readouterr().err


def test_locate_after_snap_finds_the_map_in_the_summary(
    grid_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert (
        main(["snap", *map(str, grid_files), "--start", "00", "--out", str(out), "--no-plot"]) == 0
    )
    readings = tmp_path / "r.csv"
    readings.write_text("t,lux\n1.0,300\n5.0,310\n1000,0\n")
    capsys.readouterr()
    assert (
        main(
            [
                "locate",
                str(out / "path.csv"),
                str(readings),
                "--value",
                "lux",
                "--units",
                "lx",
                "--out",
                str(tmp_path / "loc"),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "located 2 of 3 readings; 1 after path" in printed
    assert "lux: 300 to 310 lx" in printed
    names = sorted(p.name for p in (tmp_path / "loc").iterdir())
    assert names == [MANIFEST, "readings.csv", "readings.geojson", "values.png"]
    rows = (tmp_path / "loc" / "readings.csv").read_text().splitlines()
    assert rows[1].startswith("1.0,300,")
    assert rows[1] == "1.0,300,1.0000,0.0000,00,01,1.0000,ok"


def test_snap_with_readings_writes_them_too(grid_files: tuple[Path, Path], tmp_path: Path) -> None:
    readings = tmp_path / "r.csv"
    readings.write_text("t,lux\n1.0,300\n")
    out = tmp_path / "out"
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start",
                "00",
                "--readings",
                str(readings),
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert (out / "readings.csv").exists()
    assert (out / "readings.geojson").exists()


def test_bad_readings_stop_the_snap_before_anything_is_written(
    grid_files: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    readings = tmp_path / "r.csv"
    readings.write_text("t,lux\n1.0,300\nx,2\n")
    out = tmp_path / "out"
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start",
                "00",
                "--readings",
                str(readings),
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert "line 3: column t: expected a finite time, got 'x'" in capsys.readouterr().err
    assert not out.exists()


def test_locate_without_a_summary_needs_a_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path_csv = tmp_path / "path.csv"
    path_csv.write_text("t,x,y,theta\n0,0,0,0\n1,1,0,0\n")
    readings = tmp_path / "r.csv"
    readings.write_text("t,v\n0.5,1\n")
    assert main(["locate", str(path_csv), str(readings), "--out", str(tmp_path / "o")]) == 2
    assert "give --map MAP" in capsys.readouterr().err


def test_calibrate_reports_the_estimates_and_noise_draws_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from importlib import resources

    data = resources.files("hallsnap") / "data"
    out = tmp_path / "out"
    with resources.as_file(data) as folder:
        assert (
            main(
                [
                    "snap",
                    str(folder / "office.json"),
                    str(folder / "demo_odometry.csv"),
                    "--start",
                    "R0C0",
                    "--heading",
                    "0",
                    "--calibrate",
                    "--no-plot",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
    printed = capsys.readouterr().out
    assert "calibration (" in printed
    assert "motion scale 1.03" in printed
    summary = json.loads((out / "summary.json").read_text())
    cal = summary["calibration"]
    assert cal["motion_scale"]["value"] == pytest.approx(1.03, abs=0.005)
    assert cal["path_changed"] is False
    assert cal["score_after"] < cal["score_before"]
    assert set(summary["noise"]) == {"motion_error", "rotation_error_rad", "doubtful_segments"}
    assert main(["noise", str(out)]) == 0
    assert (out / "noise.png").read_bytes()[:4] == b"\x89PNG"


def test_noise_needs_a_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["noise", str(tmp_path)]) == 2
    assert "summary file not found" in capsys.readouterr().err
    (tmp_path / "summary.json").write_text('{"segments": [{"t_start": 0}]}')
    assert main(["noise", str(tmp_path)]) == 2
    assert "expected hallsnap's summary.json" in capsys.readouterr().err


@pytest.mark.parametrize("method", ["greedy", "beam", "global"])
def test_every_method_runs_from_the_command_line(
    grid_files: tuple[Path, Path], tmp_path: Path, method: str
) -> None:
    out = tmp_path / method
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start",
                "00",
                "--heading",
                "0",
                "--method",
                method,
                *(["--beam-width", "3"] if method == "beam" else []),  # else refused
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == method
    assert summary["intersections"] == ["00", "01", "02", "12", "11"]


def test_alternatives_come_with_confidences(grid_files: tuple[Path, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert (
        main(
            [
                "snap",
                *map(str, grid_files),
                "--start",
                "00",
                "--heading",
                "0",
                "--alternatives",
                "4",
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    found = json.loads((out / "summary.json").read_text())["alternatives"]
    assert len(found) == 4
    assert found[0]["intersections"] == ["00", "01", "02", "12", "11"]
    assert [a["score"] for a in found] == sorted(a["score"] for a in found)
    assert sum(a["confidence"] for a in found) == pytest.approx(1.0)
    assert found[0]["confidence"] > 0.9
    assert len({tuple(a["intersections"]) for a in found}) == 4


def test_alternatives_without_turnarounds_end_at_intersections(
    grid_files: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *map(str, grid_files), "--start", "00", "--heading", "0"]
    more = ["--alternatives", "4", "--turnarounds", "0", "--no-plot"]
    assert main([*argv, *more, "--out", str(out)]) == 0
    found = json.loads((out / "summary.json").read_text())["alternatives"]
    assert found[0]["intersections"] == ["00", "01", "02", "12", "11"]
    assert found[0]["confidence"] > 0.9


def test_start_auto_localises_the_walk(tmp_path: Path) -> None:
    from importlib import resources

    data = resources.files("hallsnap") / "data"
    out = tmp_path / "out"
    with resources.as_file(data) as folder:
        assert (
            main(
                [
                    "snap",
                    str(folder / "office.json"),
                    str(folder / "demo_odometry.csv"),
                    "--start",
                    "auto",
                    "--no-plot",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
    truth = json.loads((data / "demo_truth.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["intersections"] == truth["intersections"]
    assert summary["start"]["intersection"] == "R0C0"


def test_evaluate_a_real_snap_against_ground_truth(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = Path(__file__).resolve().parents[1]
    data = root / "tests" / "data" / "aces"
    out = tmp_path / "aces"
    gt = np.loadtxt(data / "groundtruth.csv", delimiter=",", skiprows=1)
    pose = f"{gt[0, 1]},{gt[0, 2]},{np.degrees(gt[0, 3])}"
    assert (
        main(
            [
                "snap",
                str(root / "examples" / "aces" / "map.json"),
                str(data / "odometry.csv"),
                "--start-pose",
                pose,
                "--open-end",
                "--save-as",
                "tum",
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    tum = (out / "path.tum").read_text().splitlines()
    assert tum[0].startswith("#")
    assert len(tum[1].split()) == 8
    capsys.readouterr()
    assert (
        main(
            [
                "evaluate",
                str(out / "path.csv"),
                str(data / "groundtruth.csv"),
                "--odometry",
                str(data / "odometry.csv"),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    result = json.loads((out / "evaluation.json").read_text())
    assert result["snapped"]["within_2m"] > 0.8
    assert result["dead_reckoning"]["within_2m"] < result["snapped"]["within_2m"]
    table = np.genfromtxt(out / "errors.csv", delimiter=",", names=True)
    assert table.dtype.names == (
        "t", "truth_x", "truth_y", "snapped_x", "snapped_y", "snapped_error_m",
        "dead_reckoning_x", "dead_reckoning_y", "dead_reckoning_error_m",
    )  # fmt: skip
    assert table.size == result["snapped"]["samples"]
    errors = table["snapped_error_m"]
    assert np.isfinite(errors).sum() == result["snapped"]["covered"]
    assert np.nanmedian(errors) == pytest.approx(result["snapped"]["median_m"], abs=1e-4)
    gap = np.hypot(table["snapped_x"] - table["truth_x"], table["snapped_y"] - table["truth_y"])
    np.testing.assert_allclose(gap, errors, atol=2e-4)
    assert "snapped: median" in printed
    snapped_line = next(line for line in printed.splitlines() if line.startswith("snapped:"))
    assert snapped_line.count("within 2 m") == 1  # --max-error 2 is not listed twice
    assert "within 5 m" in snapped_line
    assert (out / "evaluation.png").read_bytes()[:4] == b"\x89PNG"
    # the TUM copy evaluates the same
    assert (
        main(
            [
                "evaluate",
                str(out / "path.tum"),
                str(data / "groundtruth.csv"),
                "--out",
                str(tmp_path / "tum"),
            ]
        )
        == 0
    )
    again = json.loads((tmp_path / "tum" / "evaluation.json").read_text())
    assert again["snapped"]["median_m"] == pytest.approx(result["snapped"]["median_m"], abs=0.01)


def test_snap_reads_a_carmen_log(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    excerpt = root / "tests" / "data" / "aces" / "aces-excerpt.clf.bz2"
    out = tmp_path / "out"
    code = main(
        [
            "snap",
            str(root / "examples" / "aces" / "map.json"),
            str(excerpt),
            "--format",
            "carmen",
            "--start",
            "A2",
            "--no-plot",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["intersections"][0] == "A2"


def test_simulate_then_snap_finds_the_walk(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "office",
                "--walk-length",
                "12",
                "--seed",
                "5",
                "--alpha",
                "0.1",
                "--beta",
                "0.2",
                "--motion-noise",
                "0.02",
                "--out",
                str(sim),
            ]
        )
        == 0
    )
    truth = json.loads((sim / "truth.json").read_text())
    assert len(truth["intersections"]) == 13
    out = tmp_path / "out"
    assert (
        main(
            [
                "snap",
                "office",
                str(sim / "odometry.csv"),
                "--start",
                truth["start"],
                "--heading",
                str(truth["heading_deg"]),
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    found = json.loads((out / "summary.json").read_text())["intersections"]
    assert found == truth["intersections"]


def test_a_small_study_writes_its_tables(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "study"
    assert (
        main(
            [
                "study",
                "grid8",
                "--alpha",
                "0:0.2:0.2",
                "--beta",
                "0:0.4:0.4",
                "--iterations",
                "3",
                "--walk-length",
                "6",
                "--workers",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "results.csv",
        "study.png",
        "summary.csv",
    ]
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0] == "alpha,beta,iteration,method,success,time_s,consistent_walks"
    assert len(rows) == 1 + 4 * 3 * 3
    assert "global (success %)" in capsys.readouterr().out


def test_a_bad_range_is_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["study", "office", "--alpha", "0:x", "--out", str(tmp_path / "s")]) == 2
    assert "--alpha: expected START:STOP:STEP" in capsys.readouterr().err


def test_map_commands_run_from_the_main_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = Path(__file__).resolve().parents[1]
    grid = root / "examples" / "aces" / "aces_map.yaml"
    points = tmp_path / "points.geojson"
    assert main(["map", "propose", "--grid", str(grid), "-o", str(points)]) == 0
    assert json.loads(points.read_text())["features"]
    built = tmp_path / "built.json"
    assert (
        main(["map", "build", "--grid", str(grid), "--points", str(points), "-o", str(built)]) == 0
    )
    assert main(["map", "check", str(root / "examples" / "aces" / "map.json")]) == 0
    picture = tmp_path / "map.png"
    assert main(["map", "show", str(built), "--grid", str(grid), "-o", str(picture)]) == 0
    assert picture.read_bytes()[:4] == b"\x89PNG"
    assert (
        main(
            [
                "map",
                "build",
                "--grid",
                str(tmp_path / "none.yaml"),
                "--points",
                str(points),
                "-o",
                str(built),
            ]
        )
        == 2
    )
    assert "map YAML file not found" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("kind", "package", "extra"), [("gpkg", "pyogrio", "gis"), ("ros2", "rosbags", "ros")]
)
def test_an_output_without_its_package_is_refused_before_the_snap(
    grid_files: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    kind: str,
    package: str,
    extra: str,
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == package else real(name, *a)
    )
    out = tmp_path / "out"
    argv = ["snap", *map(str, grid_files), "--start", "00", "--save-as", kind, "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == f"error: --save-as {kind} needs {package}: pip install 'hallsnap[{extra}]'\n"
    assert not out.exists()


def test_a_run_on_a_bundled_map_records_its_file_for_locate(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from importlib import resources

    monkeypatch.chdir(tmp_path)  # no file called "office" here: the bundled map
    data = resources.files("hallsnap") / "data"
    with resources.as_file(data) as folder:
        odometry, readings = folder / "demo_odometry.csv", folder / "demo_readings.csv"
        argv = ["snap", "office", str(odometry), "--start", "R0C0", "--heading", "0"]
        assert main([*argv, "--no-plot", "--out", "out"]) == 0
        summary = json.loads((tmp_path / "out" / "summary.json").read_text())
        assert Path(summary["map_file"]).is_file()
        assert main(["locate", "out/path.csv", str(readings), "--out", "located"]) == 0
    assert (tmp_path / "located" / "readings.csv").is_file()
