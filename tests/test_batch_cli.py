from __future__ import annotations

import csv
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
from hallsnap import HallwayMap, walk_odometry
from hallsnap.batch import MARKER
from hallsnap.cli import main
from hallsnap.cli.common import SOME_FAILED, _load_map
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.simulate import random_walk

WALKS = {
    "a/odometry": (["00", "01", "02", "12"], 0.0),
    "b/odometry": (["22", "21", "20", "10"], 180.0),
    "c/odometry": (["00", "10", "20", "21", "22"], 90.0),
}


def _write_logs(folder: Path, *more: str) -> Path:
    """A grid map, three walks in subfolders, ground truth for one, and a manifest
    listing them and the rows ``more``."""
    hmap = toy_map("grid")
    write_map_json(folder / "map.json", hmap)
    rows = ["odometry,start,heading_deg,start_pose,groundtruth,map"]
    for k, (name, (walk, heading)) in enumerate(WALKS.items()):
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        odo = walk_odometry(hmap, walk, rng=np.random.default_rng(k))
        write_odometry_csv(folder / f"{name}.csv", odo)
        truth = ""
        if k == 0:
            x0, y0 = hmap.xy_m[hmap.ids.index(walk[0])]
            x, y, theta = odo.dead_reckon(float(x0), float(y0), np.radians(heading))
            lines = [f"{t},{a},{b},{c}" for t, a, b, c in zip(odo.t, x, y, theta, strict=True)]
            (folder / "truth.csv").write_text("t,x,y,theta\n" + "\n".join(lines) + "\n")
            truth = "truth.csv"
        rows.append(f"{name}.csv,{walk[0]},{heading},,{truth},")
    (folder / "runs.csv").write_text("\n".join([*rows, *more]) + "\n")
    return folder / "map.json"


def _write_long_log(folder: Path, hmap: HallwayMap, hallways: int) -> None:
    """``long.csv``: a walk along ``hallways`` hallways of ``hmap`` (``long.json``)."""
    rng = np.random.default_rng(7)
    write_map_json(folder / "long.json", hmap)
    long = walk_odometry(hmap, random_walk(hmap, hallways, rng=rng), rng=rng)
    write_odometry_csv(folder / "long.csv", long)


def _grid(n: int) -> HallwayMap:
    """An n x n grid of 10 m hallways."""
    points = [(f"{r}_{c}", 10.0 * c, 10.0 * r) for r in range(n) for c in range(n)]
    across = [(f"{r}_{c}", f"{r}_{c + 1}") for r in range(n) for c in range(n - 1)]
    along = [(f"{r}_{c}", f"{r + 1}_{c}") for r in range(n - 1) for c in range(n)]
    return HallwayMap.from_records(points, across + along)


def _table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_batch_of_a_manifest_writes_each_logs_outputs_and_one_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hmap = _write_logs(tmp_path)
    out = tmp_path / "out"
    code = main(["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"])
    assert code == 0
    rows = _table(out / "batch.csv")
    assert [r["log"] for r in rows] == list(WALKS)
    assert [r["status"] for r in rows] == ["ok"] * 3
    for r, (walk, _) in zip(rows, WALKS.values(), strict=True):
        summary = json.loads((out / r["log"] / "summary.json").read_text())
        assert summary["intersections"] == walk
        assert float(r["score"]) == summary["score"]  # written in full
        assert int(r["intersections"]) == len(walk)
        assert (out / r["log"] / "path.csv").is_file()
    assert float(rows[0]["eval.within_2m"]) == 1.0  # the one with ground truth
    assert (out / "a/odometry/evaluation.json").is_file()
    assert rows[1]["eval.within_2m"] == ""
    assert "batch: 3 of 3 logs snapped, 0 failed" in capsys.readouterr().out


def test_batch_rows_equal_single_snap_runs(tmp_path: Path) -> None:
    hmap = _write_logs(tmp_path)
    out = tmp_path / "out"
    main(["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"])
    for name, (walk, heading) in WALKS.items():
        single = tmp_path / "single" / name
        argv = ["snap", str(hmap), str(tmp_path / f"{name}.csv"), "--start", walk[0]]
        argv += ["--heading", str(heading), "--out", str(single), "--no-plot"]
        assert main(argv) == 0
        for file in ("path.csv", "path.geojson"):
            assert (out / name / file).read_bytes() == (single / file).read_bytes()
        batch = json.loads((out / name / "summary.json").read_text())
        alone = json.loads((single / "summary.json").read_text())
        assert batch == alone


def test_parquet_holds_the_same_table(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    hmap = _write_logs(tmp_path)
    out = tmp_path / "out"
    main(["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"])
    table = pq.read_table(out / "batch.parquet").to_pylist()
    rows = _table(out / "batch.csv")
    assert [t["log"] for t in table] == [r["log"] for r in rows]
    assert [t["score"] for t in table] == [float(r["score"]) for r in rows]
    assert list(table[0]) == list(rows[0])


def test_files_and_globs_are_named_from_the_folder_they_share(tmp_path: Path) -> None:
    hmap = _write_logs(tmp_path)
    out = tmp_path / "out"
    pattern = str(tmp_path / "*" / "odometry.csv")
    argv = ["batch", str(hmap), pattern, "--start", "auto", "--out", str(out), "--no-plot"]
    assert main(argv) == 0
    assert [r["log"] for r in _table(out / "batch.csv")] == list(WALKS)
    assert (out / "b/odometry/summary.json").is_file()


def test_a_broken_and_a_timed_out_log_are_rows_and_the_batch_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a long log whose start is searched for, on a map of its own: about 20 s
    _write_long_log(tmp_path, _grid(12), 900)
    hmap = _write_logs(tmp_path, "broken.csv,00,0,,,", "long.csv,auto,,,,long.json")
    (tmp_path / "broken.csv").write_text("t,dm,dr\n0,0,0\n1,0.5\n")
    out = tmp_path / "out"
    argv = ["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"]
    t0 = time.perf_counter()
    code = main([*argv, "--timeout", "3"])
    took = time.perf_counter() - t0
    assert code == SOME_FAILED
    rows = {r["log"]: r for r in _table(out / "batch.csv")}
    assert [rows[n]["status"] for n in WALKS] == ["ok"] * 3
    assert rows["broken"]["status"].startswith("error: ")
    assert "broken.csv line 3" in rows["broken"]["status"]
    assert rows["long"]["status"] == "error: ran past its time limit of 3 s; stopped"
    assert 3 <= float(rows["long"]["time_s"]) < 10
    assert took < 30
    assert not (out / "long").exists() or not any((out / "long").rglob("*.*"))
    err = capsys.readouterr().err
    assert "long: error: ran past its time limit" in err


def test_bad_batch_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hmap = _write_logs(tmp_path)
    out = str(tmp_path / "out")
    assert main(["batch", str(hmap), str(tmp_path / "nothing*.csv"), "--out", out]) == 2
    assert "nothing*.csv: no file matches this pattern" in capsys.readouterr().err
    assert main(["batch", str(hmap), str(tmp_path / "a/odometry.csv"), "--out", out]) == 2
    assert "no start: give --start NODE" in capsys.readouterr().err
    (tmp_path / "bad.csv").write_text("odometry,heading_deg\na/odometry.csv,east\n")
    assert main(["batch", str(hmap), str(tmp_path / "bad.csv"), "--out", out]) == 2
    assert "bad.csv line 2: column heading_deg: expected degrees, got 'east'" in (
        capsys.readouterr().err
    )
    twice = [tmp_path / "a/odometry.csv", tmp_path / "b/odometry.csv", tmp_path / "runs.csv"]
    assert main(["batch", str(hmap), *map(str, twice), "--start", "00", "--out", out]) == 2
    assert "are named 'a/odometry'" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "nomap.json"), str(tmp_path / "runs.csv")]) == 2
    assert not (tmp_path / "out").exists()


def _wait_for(condition: object, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while not condition():  # type: ignore[operator]
        assert time.monotonic() < end, "the batch did not get that far"
        time.sleep(0.05)


def test_resume_after_a_kill_skips_the_logs_done(tmp_path: Path) -> None:
    _write_long_log(tmp_path, _load_map("office"), 800)  # a few seconds
    hmap = _write_logs(tmp_path, "long.csv,auto,,,,long.json")
    out = tmp_path / "out"
    argv = ["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"]
    child = subprocess.Popen(
        [sys.executable, "-m", "hallsnap", *argv, "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        markers = [out / name / MARKER for name in WALKS]
        _wait_for(lambda: all(m.is_file() for m in markers), 120)
        time.sleep(0.3)  # into the long log
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()
    assert not (out / "long" / MARKER).exists()
    assert not (out / "batch.csv").exists()
    before = {m: (m.stat().st_mtime_ns, m.read_bytes()) for m in markers}
    assert main([*argv, "--resume", "--workers", "1"]) == 0
    assert {m: (m.stat().st_mtime_ns, m.read_bytes()) for m in markers} == before
    rows = _table(out / "batch.csv")
    assert [r["log"] for r in rows] == [*WALKS, "long"]
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert (out / "long" / MARKER).is_file()
    leftovers = [p for p in out.rglob(".*") if p.suffix == ".tmp"]
    assert leftovers == [] or all("long" in str(p) for p in leftovers)


def test_resume_with_other_options_runs_every_log_again(tmp_path: Path) -> None:
    hmap = _write_logs(tmp_path)
    out = tmp_path / "out"
    argv = ["batch", str(hmap), str(tmp_path / "runs.csv"), "--out", str(out), "--no-plot"]
    assert main(argv) == 0
    marker = out / "a/odometry" / MARKER
    stamp = marker.stat().st_mtime_ns
    assert main([*argv, "--resume"]) == 0
    assert marker.stat().st_mtime_ns == stamp
    assert main([*argv, "--resume", "--method", "beam"]) == 0
    assert marker.stat().st_mtime_ns != stamp
    assert json.loads((out / "a/odometry/summary.json").read_text())["method"] == "beam"


def test_batch_on_two_worker_processes_equals_one(tmp_path: Path) -> None:
    hmap = _write_logs(tmp_path)
    argv = ["batch", str(hmap), str(tmp_path / "runs.csv"), "--no-plot"]
    assert main([*argv, "--out", str(tmp_path / "one"), "--workers", "1"]) == 0
    assert main([*argv, "--out", str(tmp_path / "two"), "--workers", "2"]) == 0
    one, two = _table(tmp_path / "one/batch.csv"), _table(tmp_path / "two/batch.csv")
    assert [{k: v for k, v in r.items() if k != "time_s"} for r in one] == [
        {k: v for k, v in r.items() if k != "time_s"} for r in two
    ]


def test_the_map_is_read_once_per_worker_not_per_log(tmp_path: Path) -> None:
    from hallsnap.cli import batch

    hmap = _write_logs(tmp_path)
    batch._read_map.cache_clear()
    argv = ["batch", str(hmap), str(tmp_path / "runs.csv"), "--no-plot", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 0
    info = batch._read_map.cache_info()
    assert (info.misses, info.hits) == (1, 3)  # the check before the batch, then 3 logs


def test_batch_takes_every_option_of_snap() -> None:
    """A log of a batch runs the snap command's own code, which reads all of its options."""
    from hallsnap.cli.parser import _parser

    commands = next(a for a in _parser()._actions if a.dest == "command")
    options = {
        name: {a.dest for a in parser._actions}
        for name, parser in commands.choices.items()  # type: ignore[attr-defined]
        if name in ("snap", "batch")
    }
    # each log's own (from its manifest row), or set for each log by the batch: its
    # ground truth's stamps for path.tum, a map built from a grid
    per_log = {"odometry", "readings", "at_times", "build_map"}
    assert options["snap"] - per_log <= options["batch"]
