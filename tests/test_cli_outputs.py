"""The user's files survive every run: the data-loss cases of issue 18, as tests.

Also two runs into one folder, runs killed at random moments, and the report worker of
a killed run.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import walk_odometry
from hallsnap.cli import main
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.io.atomic import MANIFEST_NAME

WALK = ["00", "01", "02", "12", "11"]


@pytest.fixture
def files(tmp_path: Path) -> tuple[Path, Path, Path]:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, WALK, rng=np.random.default_rng(1))
    write_map_json(tmp_path / "map.json", hmap)
    write_odometry_csv(tmp_path / "odo.csv", odo)
    readings = tmp_path / "readings.csv"
    readings.write_text("t,lux\n1.0,300\n2.0,310\n")
    return tmp_path / "map.json", tmp_path / "odo.csv", readings


def snap(map_path: Path, odo: Path, *more: str) -> int:
    return main(["snap", str(map_path), str(odo), "--start", "00", "--no-plot", *more])


def contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_out_dot_never_deletes_the_users_files(
    files: tuple[Path, Path, Path],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    map_path, odo, _ = files
    folder = map_path.parent
    for name in ("values.png", "noise.png", "path.tum"):
        (folder / name).write_bytes(b"the user's own " + name.encode())
    before = contents(folder)
    monkeypatch.chdir(folder)
    assert snap(map_path, odo, "--out", ".") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert err.count("\n") == 1
    assert "not written by hallsnap" in err
    assert "--force" in err
    assert contents(folder) == before


def test_a_readings_input_in_the_output_folder_is_not_overwritten(
    files: tuple[Path, Path, Path],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    map_path, odo, readings = files
    before = readings.read_bytes()
    monkeypatch.chdir(readings.parent)
    assert snap(map_path, odo, "--readings", "readings.csv", "--out", ".") == 2
    assert "is an input of this run and would be overwritten" in capsys.readouterr().err
    assert readings.read_bytes() == before
    assert not (readings.parent / MANIFEST_NAME).exists()


def test_a_rerun_touches_only_its_own_files(files: tuple[Path, Path, Path]) -> None:
    map_path, odo, readings = files
    out = map_path.parent / "out"
    assert snap(map_path, odo, "--out", str(out), "--readings", str(readings)) == 0
    (out / "my-notes.txt").write_text("keep")
    assert snap(map_path, odo, "--out", str(out)) == 0  # no readings this time
    names = sorted(p.name for p in out.iterdir())
    written = ["intersections.geojson", "path.csv", "path.geojson", "summary.json"]
    assert names == sorted([MANIFEST_NAME, "my-notes.txt", *written])
    assert (out / "my-notes.txt").read_text() == "keep"


def test_force_takes_over_a_folder(
    files: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo, _ = files
    out = map_path.parent / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # e.g. written before hallsnap kept manifests
    assert snap(map_path, odo, "--out", str(out)) == 2
    assert "holds summary.json, not written by hallsnap" in capsys.readouterr().err
    assert snap(map_path, odo, "--out", str(out), "--force") == 0
    assert json.loads((out / "summary.json").read_text())["intersections"] == WALK


def test_a_folder_where_an_output_goes_is_refused_before_the_work(
    files: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    map_path, odo, _ = files
    out = map_path.parent / "out"
    assert snap(map_path, odo, "--out", str(out)) == 0
    before = contents(out)
    (out / "path.geojson").unlink()
    (out / "path.geojson").mkdir()
    assert snap(map_path, odo, "--out", str(out)) == 2
    assert "holds path.geojson" in capsys.readouterr().err
    assert contents(out) == {k: v for k, v in before.items() if k != "path.geojson"}
    assert not [p for p in out.parent.iterdir() if "stage" in p.name]


def test_map_build_does_not_overwrite_its_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    walls = tmp_path / "walls.geojson"
    walls.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {"type": "Feature", "geometry": {"type": "LineString", "coordinates": c}}
                    for c in ([[0, 1], [20, 1]], [[0, -1], [20, -1]])
                ],
            }
        )
    )
    points = tmp_path / "points.csv"
    points.write_text("id,x,y\nA,0.5,0\nB,10,0\n")
    argv = ["map", "build", "--walls", str(walls), "--points", str(points), "-o", str(points)]
    assert main(argv) == 2
    assert "is an input" in capsys.readouterr().err
    assert points.read_text() == "id,x,y\nA,0.5,0\nB,10,0\n"


def test_map_show_makes_its_folder(files: tuple[Path, Path, Path]) -> None:
    pytest.importorskip("matplotlib")
    map_path, _, _ = files
    target = map_path.parent / "new" / "map.png"
    assert main(["map", "show", str(map_path), "-o", str(target)]) == 0
    assert target.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in target.parent.iterdir()] == ["map.png"]


# -- separate processes -----------------------------------------------------------------


def hallsnap(*argv: str, cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "hallsnap", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_two_snaps_into_one_folder(files: tuple[Path, Path, Path]) -> None:
    """One publishes, the other is refused at once; every file the winner reports is there."""
    map_path, odo, readings = files
    out = map_path.parent / "out"
    argv = ["snap", str(map_path), str(odo), "--start", "00", "--out", str(out), "--no-excursions"]
    runs = [hallsnap(*argv, "--readings", str(readings), cwd=map_path.parent) for _ in range(2)]
    done = [(r.communicate(timeout=120), r.returncode) for r in runs]
    codes = sorted(code for _, code in done)
    if codes == [0, 0]:  # the first was done before the second started: fine, but rare
        pytest.skip("the runs did not overlap")
    assert codes == [0, 2], done
    (winner_out, _), _ = next(d for d in done if d[1] == 0)
    (_, loser_err), _ = next(d for d in done if d[1] == 2)
    assert "another hallsnap run is writing there" in loser_err
    reported = winner_out.splitlines()[-1].removeprefix("wrote ").split(" in ")[0].split(", ")
    assert all((out / name).is_file() for name in reported)
    assert_complete(out)


def assert_complete(out: Path) -> dict[str, str]:
    """Every file the manifest lists is there, whole; return name -> sha256."""
    listed = json.loads((out / MANIFEST_NAME).read_text())["files"]
    for name, entry in listed.items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == entry["sha256"], name
    return {name: e["sha256"] for name, e in listed.items()}


def test_runs_killed_at_random_moments_leave_the_old_result_or_the_new(
    files: tuple[Path, Path, Path],
) -> None:
    """SIGKILL at random moments of a run: the folder holds a complete result, old or new."""
    map_path, odo, readings = files
    hmap = toy_map("grid")
    other = map_path.parent / "other.csv"
    long_walk = ["00", "01", "02", "12", "22", "21", "20", "10"] * 4 + ["00"]
    write_odometry_csv(other, walk_odometry(hmap, long_walk, rng=np.random.default_rng(2)))
    out = map_path.parent / "out"
    base = ["snap", str(map_path), "--start", "00", "--out", str(out), "--no-excursions"]
    base += ["--readings", str(readings)]

    def run(log: Path) -> float:
        start = time.perf_counter()
        r = hallsnap(*base[:2], str(log), *base[2:], cwd=map_path.parent)
        r.communicate(timeout=120)
        assert r.returncode == 0
        return time.perf_counter() - start

    run(other)
    new = assert_complete(out)
    took = run(odo)
    old = assert_complete(out)
    assert old != new
    rng = np.random.default_rng(18)
    for delay in rng.uniform(0.0, took, 5):
        r = hallsnap(*base[:2], str(other), *base[2:], cwd=map_path.parent)
        time.sleep(delay)
        r.send_signal(signal.SIGKILL)
        r.communicate(timeout=60)
        found = assert_complete(out)
        assert found in (old, new)
        if found == new:  # back to the old result for the next kill
            run(odo)
    run(odo)  # and the next run removes whatever staging the killed ones left
    assert not [p for p in out.parent.iterdir() if "stage" in p.name]
    assert not [p for p in out.iterdir() if "stage" in p.name]


def test_the_report_worker_dies_with_a_killed_run(tmp_path: Path) -> None:
    script = (
        "import os, signal, sys, time\n"
        "from pathlib import Path\n"
        "from hallsnap import background\n"
        "def late():\n"
        "    time.sleep(2)\n"
        "    Path(sys.argv[1]).write_text('written by an orphan')\n"
        "job = background.start(late)\n"
        "print(job._child.pid, flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    target = tmp_path / "late.txt"
    done = subprocess.run(
        [sys.executable, "-c", script, str(target)], capture_output=True, text=True, check=False
    )
    assert done.returncode == -signal.SIGKILL
    child = int(done.stdout.strip())
    time.sleep(3)
    assert not target.exists()
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)
