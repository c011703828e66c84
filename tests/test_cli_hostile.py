"""Hostile and broken inputs of issue 18: each is one clean line and exit 2, never a crash,
a hang or a file left; messages escaped and cut; a closed pipe ends quietly."""

from __future__ import annotations

import bz2
import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import walk_odometry
from hallsnap.cli import main
from hallsnap.errors import MAX_MESSAGE_CHARS
from hallsnap.io import write_map_json, write_odometry_csv

OFFICE = str(Path(__file__).resolve().parents[1] / "src" / "hallsnap" / "data" / "office.json")


def run(argv: list[str]) -> int | str | None:
    try:
        return main(argv)
    except SystemExit as done:
        return done.code


@pytest.fixture
def grid(tmp_path: Path) -> tuple[Path, Path]:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, ["00", "01", "02", "12", "11"], rng=np.random.default_rng(1))
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", odo)
    return tmp_path / "map.json", tmp_path / "odo.csv"


def one_error(capsys: pytest.CaptureFixture[str], *expected: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("warning: ")]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert "Traceback" not in err
    for text in expected:
        assert text in lines[0]
    return lines[0]


def snap_map(text: str | bytes, tmp_path: Path, grid: tuple[Path, Path]) -> int | str | None:
    bad = tmp_path / "bad.json"
    bad.write_bytes(text.encode() if isinstance(text, str) else text)
    out = tmp_path / "out"
    code = run(["snap", str(bad), str(grid[1]), "--start", "00", "--out", str(out)])
    assert not out.exists()
    return code


NESTED = "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (NESTED, "nested too deep"),
        (
            '{"intersections": [{"id": "A", "x": ' + "9" * 400 + ', "y": 0}], "hallways": []}',
            "expected a finite number",
        ),
        (
            '{"intersections": [{"id": "A", "x": 1e300, "y": 0}], "hallways": []}',
            "at most 1e+08",
        ),
        (
            '{"type": "FeatureCollection", "properties": [1], "features": [{"type": "Feature", '
            '"properties": {"id": "A"}, "geometry": {"type": "Point", "coordinates": [0, 0]}}]}',
            "properties: expected an object",
        ),
        ('{"intersections": "' + "x" * 70_000 + '"}', "expected a list"),
        (
            '{"type": "FeatureCollection", "crs": {"properties": 1.5}, "features": []}',
            "features",
        ),
    ],
)
def test_hostile_maps(
    text: str,
    message: str,
    tmp_path: Path,
    grid: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert snap_map(text, tmp_path, grid) == 2
    line = one_error(capsys, message)
    assert len(line) <= MAX_MESSAGE_CHARS + len("error: ")


def test_a_map_id_with_terminal_codes_is_escaped(
    tmp_path: Path, grid: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    evil = "A\x1b[2J\nB"
    doc = {"intersections": [{"id": evil, "x": 0, "y": 0}] * 2, "hallways": []}
    assert snap_map(json.dumps(doc), tmp_path, grid) == 2
    line = one_error(capsys, "duplicate id")
    assert "\x1b" not in line
    assert "\\x1b" in line
    doc = json.loads(grid[0].read_text())
    doc["intersections"][0]["id"] = evil  # "00", the start
    doc["hallways"] = [[evil if e == "00" else e for e in h] for h in doc["hallways"]]
    grid[0].write_text(json.dumps(doc))
    argv = ["snap", str(grid[0]), str(grid[1]), "--start", evil, "--heading", "0", "--no-plot"]
    assert run([*argv, "--out", str(tmp_path / "o")]) == 0
    printed = capsys.readouterr().out
    assert "\x1b" not in printed
    assert "path: A\\x1b[2J\\nB > 01" in printed


def test_binary_content_is_not_echoed(
    tmp_path: Path, grid: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    odo = tmp_path / "odo.csv"
    odo.write_bytes(b"t,dm,dr\n0,0,0\n1," + bytes(range(1, 256)) * 80 + b",0\n")
    assert run(["snap", str(grid[0]), str(odo), "--start", "00"]) == 2
    line = one_error(capsys)
    assert len(line) <= MAX_MESSAGE_CHARS + len("error: ")
    assert all(c.isprintable() for c in line)


def test_special_files_are_refused_at_once(
    tmp_path: Path, grid: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    assert run(["snap", str(fifo), str(grid[1]), "--start", "00"]) == 2
    one_error(capsys, "got a FIFO")
    assert run(["snap", "/dev/zero", str(grid[1]), "--start", "00"]) == 2
    one_error(capsys, "got a character device")
    assert run(["snap", str(grid[0]), str(fifo), "--start", "00"]) == 2
    one_error(capsys, "got a FIFO")


def test_corrupt_gzip_and_bz2_logs(
    tmp_path: Path, grid: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    lines = "".join(f"ODOM {0.1 * k} 0 0 0 0 0 {k} host {k}\n" for k in range(50)).encode()
    good = gzip.compress(lines)
    bad = tmp_path / "robot.log.gz"
    bad.write_bytes(good[:20] + bytes(reversed(good[20:60])) + good[60:])
    assert run(["snap", str(grid[0]), str(bad), "--start", "00"]) == 2
    one_error(capsys, "robot.log.gz")
    long_line = tmp_path / "bomb.clf.bz2"
    long_line.write_bytes(bz2.compress(b"ODOM " + b"1" * (4 << 20) + b"\n"))
    assert run(["snap", str(grid[0]), str(long_line), "--start", "00"]) == 2
    one_error(capsys, "longer than 1,048,576 characters")


def test_a_log_that_expands_like_a_bomb_is_refused(
    tmp_path: Path,
    grid: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from hallsnap.io import carmen

    monkeypatch.setattr(carmen, "MIN_EXPANDED_CHARS", 1000)
    log = tmp_path / "bomb.log.bz2"
    log.write_bytes(bz2.compress(b"ODOM 0 0 0 0 0 0 1 host 1\n" * 100_000))
    assert run(["snap", str(grid[0]), str(log), "--start", "00"]) == 2
    one_error(capsys, "expands to more than 100 times its size")


def test_a_corrupt_ros_bag(
    tmp_path: Path, grid: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("rosbags")
    sys.path.insert(0, str(Path(__file__).parent / "io"))
    from test_rosbag import samples, write_bag

    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": samples()})
    data = bytearray(bag.read_bytes())
    rng = np.random.default_rng(3)
    for k in rng.integers(200, len(data), 40):
        data[k] ^= 0xFF
    bag.write_bytes(bytes(data))
    assert run(["snap", str(grid[0]), str(bag), "--start", "00"]) == 2
    one_error(capsys, "b.bag")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "office", "--rate", "1e308"], "expected a number <= 1000"),
        (["study", "office", "--alpha", "nan:1:0.1"], "expected START:STOP:STEP"),
        (["study", "office", "--alpha", "0:0.1:1e-7"], "makes more than 1000 values"),
        (["study", "office", "--iterations", "100000", "--beta", "0:1:0.01"], "snaps; at most"),
        (["simulate", "office", "--walk-length", "10000", "--rate", "1000"], "at most 10,000,000"),
        (["simulate", "office", "--alpha", "1.5"], "expected a number < 1"),
        (["snap", OFFICE, "x.csv", "--start", "R0C0", "--heading", "1e300"], "within +-360"),
        (["snap", OFFICE, "x.csv", "--start-pose", "1e300,0,0"], "within +-1e+08"),
        (["snap", OFFICE, "x.csv", "--start", "R0C0", "--beam-width", "10000000"], "10,000"),
    ],
)
def test_numeric_options_are_bounded(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_turnarounds_are_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = Path(OFFICE).parent
    argv = ["snap", OFFICE, str(data / "demo_odometry.csv"), "--start", "R0C0"]
    assert run([*argv, "--turnarounds", "0.1", "--out", str(tmp_path / "o")]) == 2
    one_error(capsys, "--turnarounds 0.1: the map would have 5,485 points")


def test_a_yaml_resolution_beyond_any_floor_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 1e308\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    out = tmp_path / "p.geojson"
    assert run(["map", "propose", "--grid", str(tmp_path / "m.yaml"), "-o", str(out)]) == 2
    one_error(capsys, "resolution")


@pytest.mark.parametrize(
    "image",
    [
        b"P5\n2 2\n255\n",  # no pixels
        b"P5\n-4 2\n255\n\x00",  # a negative width (Pillow: ValueError or SyntaxError)
        b"\x89PNG\r\n\x1a\n" + b"\x00" * 40,
    ],
)
def test_broken_grid_images(
    image: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("PIL")
    (tmp_path / "m.pgm").write_bytes(image)
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    assert (
        run(["map", "propose", "--grid", str(tmp_path / "m.yaml"), "-o", str(tmp_path / "p")]) == 2
    )
    one_error(capsys, "m.pgm")


def test_a_grid_too_large_is_refused_before_it_is_decoded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    pil = pytest.importorskip("PIL.Image")
    from hallsnap.floorplan import occupancy

    monkeypatch.setattr(occupancy, "MAX_CELLS", 10_000)
    pil.new("L", (200, 200), 254).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(
        "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    assert (
        run(["map", "propose", "--grid", str(tmp_path / "m.yaml"), "-o", str(tmp_path / "p")]) == 2
    )
    one_error(capsys, "200 x 200 cells; expected at most 10,000")


def test_map_build_takes_at_most_300_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "w.geojson").write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "geometry": {"type": "LineString", "coordinates": [[0, 1], [400, 1]]},
                    }
                ],
            }
        )
    )
    (tmp_path / "p.csv").write_text("id,x,y\n" + "".join(f"P{k},{k + 1},0\n" for k in range(301)))
    argv = [
        "map",
        "build",
        "--walls",
        str(tmp_path / "w.geojson"),
        "--points",
        str(tmp_path / "p.csv"),
    ]
    assert run([*argv, "-o", str(tmp_path / "m.json")]) == 2
    one_error(capsys, "expected at most 300")


def test_map_check_exit_codes(
    tmp_path: Path,
    grid: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert run(["map", "check", str(grid[0])]) == 0
    plus = toy_map("grid")
    crossed = tmp_path / "crossed.json"
    doc = json.loads(grid[0].read_text())
    doc["intersections"] += [{"id": "N", "x": 5, "y": -5}, {"id": "S", "x": 5, "y": 5}]
    doc["hallways"].append(["N", "S"])
    crossed.write_text(json.dumps(doc))
    assert len(plus) == 9
    assert run(["map", "check", str(crossed)]) == 1
    assert run(["map", "check", str(tmp_path / "missing.json")]) == 2

    def broken(*_: object) -> list[str]:
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("hallsnap.map_cli.check_map", broken)
    assert run(["map", "check", str(grid[0])]) == 3
    assert "internal error: ZeroDivisionError: a bug" in capsys.readouterr().err


def test_numpy_warnings_do_not_leak(
    grid: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import warnings

    def noisy() -> None:
        with np.errstate(all="warn"):
            np.log(np.zeros(1))
        warnings.warn("a library's warning", UserWarning, stacklevel=1)

    from hallsnap.cli import _warnings_logged

    with _warnings_logged():
        noisy()
    assert "RuntimeWarning" not in capsys.readouterr().err


def test_a_closed_pipe_ends_quietly(grid: tuple[Path, Path], tmp_path: Path) -> None:
    r, w = os.pipe()
    os.close(r)  # the reader (head) is gone
    done = subprocess.run(
        [sys.executable, "-m", "hallsnap", "map", "check", str(grid[0])],
        stdout=w,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    os.close(w)
    assert done.stderr == "" or "Broken pipe" not in done.stderr
    assert "Traceback" not in done.stderr
    assert done.returncode in (0, 141)
    big = tmp_path / "big.json"
    hmap = toy_map("grid")
    write_map_json(big, hmap)
    r, w = os.pipe()
    os.close(r)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "hallsnap",
            "snap",
            str(grid[0]),
            str(grid[1]),
            "--start",
            "00",
            "--no-plot",
            "--out",
            str(tmp_path / "o"),
        ],
        stdout=w,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    os.close(w)
    assert done.returncode == 141
    assert done.stderr == ""
