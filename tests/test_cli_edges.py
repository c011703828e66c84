"""The command line's rough edges (issue 19), one test each."""

from __future__ import annotations

import argparse
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from conftest import legs_odometry
from hallsnap import HallwayMap
from hallsnap.cli import main
from hallsnap.cli.parser import _parser
from hallsnap.io import write_map_json, write_odometry_csv


@pytest.fixture
def south(tmp_path: Path) -> tuple[Path, Path]:
    """A corridor from (0, 10) south to (0, -20), and 19.9 m of walking along it."""
    hmap = HallwayMap.from_records([("N", 0, 10), ("S", 0, -20)], [("N", "S")], name="south")
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", legs_odometry((0.0, 19.9)))
    return tmp_path / "map.json", tmp_path / "odo.csv"


@pytest.fixture
def south_run(south: tuple[Path, Path], tmp_path: Path) -> Path:
    """The output folder of a snap of the ``south`` walk."""
    out = tmp_path / "run"
    argv = ["snap", *map(str, south), "--start", "N", "--heading", "-90", "--no-plot"]
    assert main([*argv, "-o", str(out)]) == 0
    return out


@pytest.fixture
def demo() -> tuple[str, str, str]:
    """The bundled office map, the demo log and its readings (paths as text)."""
    data = resources.files("hallsnap") / "data"
    with resources.as_file(data) as folder:
        return tuple(
            str(folder / n) for n in ("office.json", "demo_odometry.csv", "demo_readings.csv")
        )  # type: ignore[return-value]


def test_a_start_pose_of_negative_numbers_is_read_as_one(
    south: tuple[Path, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *map(str, south), "--start-pose", "-0.3,-0.1,-90", "--no-plot"]
    assert main([*argv, "--out", str(out)]) == 0
    start = json.loads((out / "summary.json").read_text())["start"]
    assert (start["x"], start["y"], start["heading_deg"]) == pytest.approx((0.0, -0.1, -90.0))


@pytest.mark.parametrize(
    ("argv", "dest", "value"),
    [
        (["snap", "m", "o", "--start-pose", "-1,-2,-90"], "start_pose", (-1.0, -2.0, -90.0)),
        (["snap", "m", "o", "--start", "A", "--heading", "-90"], "heading", -90.0),
        (["snap", "m", "o", "--start", "A", "--heading", "-.5"], "heading", -0.5),
        (["simulate", "office", "--gyro-bias", "-1e-3"], "gyro_bias", -1e-3),
        (["study", "office", "--beta", "-1:0:0.5"], "beta", "-1:0:0.5"),
        (
            ["snap", "m", "o", "--start", "A", "--geo-origin", "-33.9,151.2"],
            "geo_origin",
            (-33.9, 151.2),
        ),
        (["locate", "p", "r", "--geo-offset", "-500,-20.5"], "geo_offset", (-500.0, -20.5)),
        (["snap", "m", "o", "--start", "A", "--geo-rotation", "-20"], "geo_rotation", -20.0),
    ],
)
def test_a_value_that_starts_with_a_minus_is_a_value(
    argv: list[str], dest: str, value: object
) -> None:
    assert getattr(_parser().parse_args(argv), dest) == value


def test_a_start_pose_that_is_not_three_numbers_is_one_line_and_exit_2(
    south: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["snap", *map(str, south), "--start-pose", "-0.3,-0.1"])
    assert stop.value.code == 2
    assert "expected X,Y,DEG (three numbers), got '-0.3,-0.1'" in capsys.readouterr().err


def test_evaluate_takes_format_and_topic_as_snap_does(
    south: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert (
        main(["snap", *map(str, south), "--start", "N", "--heading", "-90", "-o", str(out)]) == 0
    )
    path = out / "path.csv"
    for flag in ("--format", "--odometry-format"):
        capsys.readouterr()
        argv = ["evaluate", str(path), str(path), "--odometry", str(south[1]), flag, "csv"]
        assert main([*argv, "--out", str(tmp_path / flag)]) == 0
        err = capsys.readouterr().err
        if flag == "--format":
            assert err == ""
        else:
            assert err == (
                "warning: --odometry-format is deprecated and goes in the next release: "
                "use --format\n"
            )
    assert main(["evaluate", str(path), str(path), "--odometry-topic", "/odom"]) == 2
    err = capsys.readouterr().err
    assert "warning: --odometry-topic is deprecated" in err
    assert "error: --topic: it needs --odometry FILE" in err


def test_evaluate_takes_tf_frames_as_snap_does(
    south: tuple[Path, Path],
    south_run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = str(south_run / "path.csv")
    capsys.readouterr()
    assert main(["evaluate", path, path, "--tf-frames", "odom,base_link"]) == 2
    assert capsys.readouterr().err == "error: --tf-frames: it needs --odometry FILE\n"
    argv = ["evaluate", path, path, "--odometry", str(south[1]), "--odometry-tf-frames", "a,b"]
    assert main([*argv, "-o", str(tmp_path / "e")]) == 2  # a CSV has no tf: refused, but read
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (
        "warning: --odometry-tf-frames is deprecated and goes in the next release: use --tf-frames"
    )
    assert err[1] == (
        f"error: {south[1]}: tf frames (('a', 'b')) is only read from ROS bags, but this is csv"
    )


@pytest.mark.parametrize(
    ("more", "message"),
    [
        (
            ["--geo-rotation", "5"],
            "--geo-rotation: it needs --geo-origin LAT,LON or --geo-crs CRS",
        ),
        (["--geo-offset", "1,2"], "--geo-offset: it needs --geo-crs CRS"),
        (["--units", "C"], "--units: it needs --value COLUMN"),
    ],
)
def test_locate_refuses_an_option_without_a_use(
    south_run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    more: list[str],
    message: str,
) -> None:
    readings = tmp_path / "readings.csv"
    readings.write_text("t,temp\n1,20\n")
    capsys.readouterr()
    argv = ["locate", str(south_run / "path.csv"), str(readings), *more]
    assert main([*argv, "-o", str(tmp_path / "located")]) == 2
    assert capsys.readouterr().err == f"error: {message}\n"
    assert not (tmp_path / "located").exists()


def test_old_spellings_are_out_of_the_help() -> None:
    evaluate = _subparser("evaluate").format_help()
    assert "--format" in evaluate
    assert "--odometry-format" not in evaluate
    assert "--odometry-topic" not in evaluate
    assert "--odometry-tf-frames" not in evaluate
    assert "--tf-frames" in evaluate


@pytest.mark.parametrize("command", ["snap", "locate", "demo", "evaluate", "simulate", "study"])
def test_every_command_writes_where_o_or_out_says(command: str) -> None:
    actions = {a.dest: a for a in _subparser(command)._actions}
    assert actions["out"].option_strings == ["-o", "--out"]


@pytest.mark.parametrize("command", ["build", "propose", "show"])
def test_map_commands_take_the_same_o_and_out(command: str) -> None:
    maps = _subparser("map")
    sub = next(a for a in maps._actions if isinstance(a, argparse._SubParsersAction))
    actions = {a.dest: a for a in sub.choices[command]._actions}
    assert actions["out"].option_strings == ["-o", "--out"]


@pytest.mark.parametrize(
    ("more", "message"),
    [
        (
            ["--method", "greedy", "--turnarounds", "2"],
            "--turnarounds: not with --method greedy; it needs --method beam or --method global",
        ),
        (
            ["--beam-width", "3"],
            "--beam-width: not with --method global; it needs --method beam or --alternatives N",
        ),
        (
            ["--excursions", "--metric", "relative"],
            "--metric: not with --excursions; it needs the plain snap (not --excursions)",
        ),
        (["--value", "temp"], "--value: it needs --readings CSV"),
        (["--time-column", "t"], "--time-column: it needs --readings CSV"),
        (["--readings", "r.csv", "--units", "C"], "--units: it needs --value COLUMN"),
        (["--at-times", "truth.tum"], "--at-times: it needs --save-as tum"),
        (["--geo-offset", "1,2"], "--geo-offset: it needs --geo-crs CRS"),
        (
            ["--geo-rotation", "-20"],
            "--geo-rotation: it needs --geo-origin LAT,LON or --geo-crs CRS",
        ),
    ],
)
def test_an_option_without_a_use_is_an_error_not_ignored(
    south: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    more: list[str],
    message: str,
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *map(str, south), "--start", "N", *more, "--out", str(out)]
    assert main(argv) == 2
    assert capsys.readouterr().err == f"error: {message}\n"
    assert not out.exists()


def test_an_option_given_its_default_still_counts_as_given(
    south: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["snap", *map(str, south), "--start", "N", "--method", "greedy", "--beam-width", "5"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    assert "--beam-width: not with --method greedy" in capsys.readouterr().err


def test_the_options_that_apply_are_taken(south: tuple[Path, Path], tmp_path: Path) -> None:
    argv = ["snap", *map(str, south), "--start", "N", "--heading", "-90", "--no-plot"]
    argv += ["--method", "beam", "--beam-width", "3", "--turnarounds", "2", "--window", "2"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["method"] == "beam"


def _every_option() -> list[tuple[str, argparse.Action]]:
    """Every option of every command (and map sub-command) but help and hidden ones."""
    found = []
    stack = [("hallsnap", _parser())]
    while stack:
        name, parser = stack.pop()
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack += [(f"{name} {k}", p) for k, p in action.choices.items()]
            elif (
                action.option_strings
                and action.help is not argparse.SUPPRESS
                and not isinstance(action, (argparse._HelpAction, argparse._VersionAction))
            ):
                found.append((f"{name} {action.option_strings[-1]}", action))
    return found


OPTIONS = _every_option()
UNITS = ("metres", "m²", "seconds", "degrees", "radians", "fraction", "per ", "%")


@pytest.mark.parametrize(("name", "action"), OPTIONS, ids=[n for n, _ in OPTIONS])
def test_every_option_says_what_it_does_its_default_and_its_unit(
    name: str, action: argparse.Action
) -> None:
    text = action.help or ""
    assert len(text) > 10, name
    takes_value = action.nargs is None and not isinstance(action, argparse._StoreConstAction)
    either = "; this or --" in text  # one of a required pair
    if takes_value and not action.required and not either:
        assert "default" in text, name
    numeric = getattr(action.type, "__name__", "") in (
        "_number",
        "_positive",
        "_non_negative",
        "_degrees",
        "_tolerance",
        "_pose",
        "_two_numbers",
    )
    if numeric:
        assert any(unit in text for unit in UNITS), name


def test_library_warnings_come_out_as_the_commands_own(
    south: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    truth = tmp_path / "truth.tum"
    truth.write_text("0 0 10 0 0 0 0 1\n1 0 9 0 0 0 0 1\n0.9 0 8 0 0 0 0 1\n2 0 7 0 0 0 0 1\n")
    out = tmp_path / "out"
    assert (
        main(["snap", *map(str, south), "--start", "N", "--heading", "-90", "-o", str(out)]) == 0
    )
    capsys.readouterr()
    assert main(["evaluate", str(out / "path.csv"), str(truth), "-o", str(tmp_path / "e")]) == 0
    err = capsys.readouterr().err
    assert err == (
        f"warning: {truth}: 1 timestamp went backwards by up to 0.100 s (jitter, the first "
        "at line 3); raised to the running maximum\n"
    )


def test_start_auto_prints_the_start_found_and_its_confidence(
    demo: tuple[str, str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *demo[:2], "--start", "auto", "--no-plot", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    line = next(s for s in printed.splitlines() if s.startswith("start found:"))
    start = json.loads((out / "summary.json").read_text())["start"]
    assert line.startswith(f"start found: {start['intersection']}, heading 0 deg, at (0.00, 0.00)")
    assert f"confidence {start['confidence']:.2f} (its share of the 5 best paths)" in line
    assert 0.5 < start["confidence"] <= 1.0
    assert "alternatives" not in json.loads((out / "summary.json").read_text())


def test_alternatives_are_printed_with_their_confidence(
    demo: tuple[str, str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["snap", *demo[:2], "--start", "R0C0", "--heading", "0", "--alternatives", "3"]
    assert main([*argv, "--no-plot", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    listed = json.loads((out / "summary.json").read_text())["alternatives"]
    k = printed.index("alternatives (3; confidence among those listed):")
    for rank, (line, alt) in enumerate(zip(printed[k + 1 : k + 4], listed, strict=True), 1):
        assert line.startswith(f"  {rank}. confidence {alt['confidence']:.3f}, score ")
    assert printed[k + 1].endswith("the path found (29 intersections)")
    assert not any(s.startswith("start found") for s in printed)  # the start was given


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found: argparse.ArgumentParser = sub.choices[name]
    return found


def test_the_simulated_walk_is_reproducible_with_a_negative_bias(tmp_path: Path) -> None:
    for k in range(2):
        argv = ["simulate", "office", "--gyro-bias", "-0.001", "--seed", "3"]
        assert main([*argv, "--out", str(tmp_path / str(k))]) == 0
    a, b = ((tmp_path / str(k) / "odometry.csv").read_bytes() for k in range(2))
    assert a == b
    assert np.isfinite(
        np.loadtxt(tmp_path / "0" / "odometry.csv", delimiter=",", skiprows=1)
    ).all()
