"""``hallsnap map propose|build``: the tuning options, run in-process through ``main``."""

from __future__ import annotations

import functools
import inspect
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hallsnap import map_cli
from hallsnap.cli import main
from hallsnap.floorplan import OccupancyGrid, build_map, propose_points, write_occupancy


def run(argv: list[str]) -> int | str | None:
    """Exit code of the CLI, whether it returns it or argparse exits with it."""
    try:
        return main(argv)
    except SystemExit as done:
        return done.code


def tuning_keywords(func: Callable[..., object]) -> dict[str, float]:
    """The keyword-only tuning knobs of ``func`` and their defaults (``name`` is no knob)."""
    params = inspect.signature(func).parameters.values()
    return {p.name: p.default for p in params if p.kind is p.KEYWORD_ONLY and p.name != "name"}


def flag(keyword: str) -> str:
    return "--" + keyword.replace("_", "-")


@pytest.fixture
def cross(tmp_path: Path) -> Path:
    """A 12.5 m by 7.5 m cross of 1.25 m wide corridors, 0.25 m cells."""
    free = np.zeros((40, 60), bool)
    free[18:23, 5:55] = True
    free[5:35, 28:33] = True
    path = tmp_path / "cross.yaml"
    write_occupancy(path, OccupancyGrid(~free, free, 0.25, (0.0, 0.0, 0.0)))
    return path


@pytest.fixture
def wide_and_narrow(tmp_path: Path) -> tuple[Path, Path]:
    """A 4 m wide corridor A-B, y 1 to 5 m, and a 1.5 m wide one from B up to C."""
    free = np.zeros((40, 60), bool)
    free[30:38, 1:40] = True
    free[2:30, 34:37] = True
    path = tmp_path / "plan.yaml"
    write_occupancy(path, OccupancyGrid(~free, free, 0.5, (0.0, 0.0, 0.0)))
    points = tmp_path / "points.csv"
    points.write_text("id,x,y\nA,2,3\nB,17.75,3\nC,17.75,17\n")
    return path, points


def proposed(grid: Path, out: Path, *options: str) -> list[dict[str, Any]]:
    assert run(["map", "propose", "--grid", str(grid), "-o", str(out), *options]) == 0
    features: list[dict[str, Any]] = json.loads(out.read_text())["features"]
    return features


def hallways(grid: Path, points: Path, out: Path, *options: str) -> list[list[str]]:
    argv = ["map", "build", "--grid", str(grid), "--points", str(points), "-o", str(out)]
    assert run([*argv, *options]) == 0
    rows: list[list[str]] = json.loads(out.read_text())["hallways"]
    return rows


@pytest.mark.parametrize(("command", "func"), [("propose", propose_points), ("build", build_map)])
def test_help_lists_every_keyword_with_its_default(
    command: str, func: Callable[..., object], capsys: pytest.CaptureFixture[str]
) -> None:
    assert run(["map", command, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    usage, tuning = text.split(f"tuning (keywords of {func.__name__}):")
    for keyword, default in tuning_keywords(func).items():
        assert f"[{flag(keyword)} M" in usage
        entry = tuning.split(f"{flag(keyword)} M", 1)[1].split(" --", 1)[0]
        assert entry.endswith(f"; default {default}")
    assert " m; default" in text
    assert " m²; default" in text


@pytest.mark.parametrize(("command", "func"), [("propose", propose_points), ("build", build_map)])
def test_every_option_reaches_the_function(
    command: str,
    func: Callable[..., object],
    tmp_path: Path,
    wide_and_narrow: tuple[Path, Path],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    seen: dict[str, Any] = {}

    @functools.wraps(func)
    def record(*args: object, **kwargs: Any) -> object:
        seen.update(kwargs)
        raise SystemExit(0)

    knobs = {k: v + 0.125 for k, v in tuning_keywords(func).items()}
    monkeypatch.setattr(map_cli, func.__name__, record)
    grid, points = wide_and_narrow
    argv = ["map", command, "--grid", str(grid), "-o", str(tmp_path / "out")]
    argv += ["--points", str(points)] if command == "build" else []
    assert run(argv + [f"{flag(k)}={v}" for k, v in knobs.items()]) == 0
    assert {k: seen[k] for k in knobs} == knobs


def test_a_larger_merge_distance_proposes_fewer_points(cross: Path, tmp_path: Path) -> None:
    out = tmp_path / "points.geojson"
    near = proposed(cross, out, "--min-stub-m", "1")
    assert sorted(f["properties"]["kind"] for f in near) == ["dead end"] * 4 + ["junction"]
    far = proposed(cross, out, "--min-stub-m", "1", "--merge-m", "20")
    assert [f["properties"]["kind"] for f in far] == ["junction"]


def test_the_defaults_are_the_functions(cross: Path, tmp_path: Path) -> None:
    out = tmp_path / "points.geojson"
    defaults = [f"{flag(k)}={v}" for k, v in tuning_keywords(propose_points).items()]
    assert proposed(cross, out) == proposed(cross, out, *defaults)


def test_a_larger_clearance_drops_the_narrow_hallway(
    wide_and_narrow: tuple[Path, Path], tmp_path: Path
) -> None:
    grid, points = wide_and_narrow
    out = tmp_path / "map.json"
    assert hallways(grid, points, out) == [["A", "B"], ["B", "C"]]
    assert hallways(grid, points, out, "--clearance-m", "1") == [["A", "B"]]


ZERO_IS_OFF = [("propose", "smooth_m"), ("propose", "align_m"), ("build", "clearance_m")]
POSITIVE = [
    *(("propose", k) for k in tuning_keywords(propose_points) if k not in {"smooth_m", "align_m"}),
    ("build", "hole_m2"),
    ("build", "collinear_tol_m"),
]
BAD = [
    ("0", "expected a positive number, got '0'"),
    ("-1.5", "expected a positive number, got '-1.5'"),
    ("nan", "got 'nan'"),
    ("inf", "got 'inf'"),
    ("two", "expected a number, got 'two'"),
]


def bad_run(
    command: str, keyword: str, value: str, tmp_path: Path, plan: tuple[Path, Path]
) -> int | str | None:
    out = tmp_path / "out.json"
    argv = ["map", command, "--grid", str(plan[0]), "-o", str(out), f"{flag(keyword)}={value}"]
    code = run(argv + (["--points", str(plan[1])] if command == "build" else []))
    assert not out.exists()
    return code


def has_error_line(err: str, command: str, keyword: str, message: str) -> bool:
    """Whether ``err`` has the one-line error naming the option and ending in ``message``."""
    line = f"hallsnap map {command}: error: argument {flag(keyword)}: "
    return any(row.startswith(line) and row.endswith(message) for row in err.splitlines())


@pytest.mark.parametrize(("command", "keyword"), POSITIVE)
@pytest.mark.parametrize(("value", "message"), BAD)
def test_a_bad_value_is_one_line_and_exit_2(
    command: str,
    keyword: str,
    value: str,
    message: str,
    tmp_path: Path,
    wide_and_narrow: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert bad_run(command, keyword, value, tmp_path, wide_and_narrow) == 2
    err = capsys.readouterr().err
    assert has_error_line(err, command, keyword, message)
    assert "Traceback" not in err


@pytest.mark.parametrize(("command", "keyword"), ZERO_IS_OFF)
@pytest.mark.parametrize(
    ("value", "message"), [("-0.5", "expected a number >= 0, got '-0.5'"), ("inf", "got 'inf'")]
)
def test_zero_turns_a_step_off_but_negative_is_rejected(
    command: str,
    keyword: str,
    value: str,
    message: str,
    tmp_path: Path,
    wide_and_narrow: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert bad_run(command, keyword, value, tmp_path, wide_and_narrow) == 2
    err = capsys.readouterr().err
    assert has_error_line(err, command, keyword, message)
    assert "Traceback" not in err
    out = tmp_path / "zero"
    argv = ["map", command, "--grid", str(wide_and_narrow[0]), "-o", str(out), flag(keyword), "0"]
    assert run(argv + (["--points", str(wide_and_narrow[1])] if command == "build" else [])) == 0
    assert out.exists()


def test_the_positive_and_zero_is_off_lists_cover_every_keyword() -> None:
    covered = {(c, k) for c, k in POSITIVE + ZERO_IS_OFF}
    expected = {("propose", k) for k in tuning_keywords(propose_points)}
    expected |= {("build", k) for k in tuning_keywords(build_map)}
    assert covered == expected


def test_build_writes_geojson_when_asked_and_it_reads_back_the_same(
    wide_and_narrow: tuple[Path, Path], tmp_path: Path
) -> None:
    from hallsnap.io import read_map

    grid, points = wide_and_narrow
    argv = ["map", "build", "--grid", str(grid), "--points", str(points)]
    assert run([*argv, "-o", str(tmp_path / "m.geojson")]) == 0
    assert run([*argv, "-o", str(tmp_path / "m.json")]) == 0
    doc = json.loads((tmp_path / "m.geojson").read_text())
    assert doc["type"] == "FeatureCollection"
    kinds = {f["geometry"]["type"] for f in doc["features"]}
    assert kinds == {"Point", "LineString"}
    a, b = read_map(tmp_path / "m.geojson"), read_map(tmp_path / "m.json")
    assert a.ids == b.ids
    assert a.hallways.tolist() == b.hallways.tolist()


@pytest.fixture
def centre_walk(tmp_path: Path) -> tuple[Path, Path]:
    """The hallways down the middle of ``wide_and_narrow``'s grid, and a walk along them."""
    from hallsnap import HallwayMap, walk_odometry
    from hallsnap.io import write_map_json, write_odometry_csv

    centre = HallwayMap.from_records(
        [("A", 2, 3), ("B", 17.75, 3), ("C", 17.75, 17)], [("A", "B"), ("B", "C")]
    )
    write_map_json(tmp_path / "centre.json", centre)
    odo = tmp_path / "odo.csv"
    write_odometry_csv(odo, walk_odometry(centre, ["A", "B", "C"], rng=np.random.default_rng(0)))
    return tmp_path / "centre.json", odo


def test_snap_onto_a_grid_says_to_build_a_map_or_builds_it_when_asked(
    wide_and_narrow: tuple[Path, Path],
    centre_walk: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from hallsnap.io import read_path_csv

    grid, _ = wide_and_narrow
    _, odo = centre_walk
    out = tmp_path / "out"
    argv = ["snap", str(grid), str(odo), "--start-pose", "2,3,0", "--no-plot", "--out", str(out)]
    assert run(argv) == 2
    err = capsys.readouterr().err
    assert "a ROS map_server occupancy grid, not a hallway map" in err
    assert f"hallsnap map build --grid {grid}" in err
    assert not out.exists()
    assert run([*argv, "--build-map"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert Path(summary["map_file"]) == (out / "built_map.json").resolve()
    _, x, y, _ = read_path_csv(out / "path.csv")
    assert np.hypot(x[-1] - 17.75, y[-1] - 17) < 1.0  # walked up the narrow corridor
    readings = tmp_path / "r.csv"
    readings.write_text("t,v\n1.0,3\n")
    assert run(["locate", str(out / "path.csv"), str(readings), "--out", str(out)]) == 0


def test_a_snap_without_build_map_leaves_no_built_map_of_an_earlier_one(
    wide_and_narrow: tuple[Path, Path], centre_walk: tuple[Path, Path], tmp_path: Path
) -> None:
    grid, _ = wide_and_narrow
    centre, odo = centre_walk
    out = tmp_path / "out"
    options = [str(odo), "--start-pose", "2,3,0", "--no-plot", "--out", str(out)]
    assert run(["snap", str(grid), *options, "--build-map"]) == 0
    assert (out / "built_map.json").is_file()
    assert run(["snap", str(centre), *options]) == 0
    assert not (out / "built_map.json").exists()  # not a map of this run's, beside it
