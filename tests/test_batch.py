from __future__ import annotations

import dataclasses
import functools
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import HallwayMap, Odometry, snap_odometry, start_at_node, walk_odometry
from hallsnap.batch import (
    HEAD,
    MARKER,
    Log,
    Row,
    figures,
    off_map_share,
    row_columns,
    run_batch,
    snap_many,
    starts_of,
)
from hallsnap.errors import BatchError
from hallsnap.io import write_odometry_csv
from hallsnap.io.atomic import MANIFEST_NAME, OutputSet
from hallsnap.io.formats import read_odometry
from hallsnap.parallel import process_pool
from hallsnap.search import Start

WALKS = {
    "a": ["00", "01", "02", "12"],
    "b": ["22", "21", "20", "10"],
    "c": ["00", "10", "20", "21", "22"],
}
HEADINGS = {"a": 0.0, "b": 180.0, "c": 90.0}


@pytest.fixture
def logs(tmp_path: Path) -> list[Log]:
    hmap = toy_map("grid")
    out = []
    for k, (name, walk) in enumerate(WALKS.items()):
        odo = walk_odometry(hmap, walk, rng=np.random.default_rng(k))
        write_odometry_csv(tmp_path / f"{name}.csv", odo)
        log = Log(tmp_path / f"{name}.csv", name, start=walk[0], heading_deg=HEADINGS[name])
        out.append(log)
    return out


def _route(result: Any) -> list[str]:
    match = result.match
    return [match.hmap.ids[i] for i in match.result.intersections]


def test_snap_many_finds_every_walk_and_matches_single_snaps(logs: list[Log]) -> None:
    hmap = toy_map("grid")
    found = snap_many(hmap, logs)
    assert [r.log.name for r in found] == ["a", "b", "c"]
    assert [_route(r) for r in found] == list(WALKS.values())
    for r in found:
        single = snap_odometry(hmap, read_odometry(r.log.odometry), starts_of(hmap, r.log))
        assert r.row["score"] == single.result.score
        assert r.match is not None
        np.testing.assert_array_equal(r.match.path.x, single.path.x)
        assert r.row["status"] == "ok"
        assert r.row["samples"] == len(single.odometry)
        assert r.row["segments"] == len(single.result.segments)


def test_snap_many_on_a_process_pool_equals_in_process(logs: list[Log]) -> None:
    hmap = toy_map("grid")
    here = snap_many(hmap, logs)
    with process_pool(2) as pool:
        there = snap_many(hmap, logs, pool)
    assert [r.row["score"] for r in there] == [r.row["score"] for r in here]
    assert [_route(r) for r in there] == [_route(r) for r in here]


def test_a_bad_log_is_a_row_and_the_rest_go_on(logs: list[Log], tmp_path: Path) -> None:
    (tmp_path / "bad.csv").write_text("t,dm,dr\n0,0,0\n1,x,0\n")
    batch = [logs[0], Log(tmp_path / "bad.csv", "bad", start="00"), logs[1]]
    found = snap_many(toy_map("grid"), batch)
    assert [r.row["status"] for r in found][::2] == ["ok", "ok"]
    status = str(found[1].row["status"])
    assert status.startswith("error: ")
    assert "bad.csv line 3" in status
    assert found[1].match is None
    assert "\n" not in status


def test_an_unknown_start_node_is_that_logs_error(logs: list[Log]) -> None:
    bad = Log(logs[0].odometry, "nowhere", start="ZZ")
    (found,) = snap_many(toy_map("grid"), [bad])
    assert "ZZ" in str(found.row["status"])


def _forever(hmap: HallwayMap, odometry: Odometry, starts: Any) -> Any:
    while True:
        pass


def test_a_log_past_the_time_limit_is_stopped_and_reported(logs: list[Log]) -> None:
    hmap = toy_map("grid")
    (stopped,) = snap_many(hmap, logs[:1], snapper=_forever, timeout_s=0.3)
    assert stopped.row["status"] == "error: ran past its time limit of 0.3 s; stopped"
    assert 0.3 <= float(stopped.row["time_s"]) < 5  # type: ignore[arg-type]
    (fine,) = snap_many(hmap, logs[:1], timeout_s=30)
    assert fine.row["status"] == "ok"


def test_figures_flatten_the_summary() -> None:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, WALKS["a"], rng=np.random.default_rng(0))
    match = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0))
    row = figures(match)
    assert row["intersections"] == 4  # a list is its length
    assert row["start.intersection"] == "00"
    assert row["score"] == match.result.score
    assert row["noise.doubtful_segments"] == 0
    assert all(v is not None for v in row.values())
    assert all(isinstance(v, str | int | float | bool) for v in row.values())


def test_off_map_share_counts_travel_off_the_map() -> None:
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, WALKS["a"], rng=np.random.default_rng(0))
    match = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0))
    assert off_map_share(match) == 0.0
    off = np.zeros(len(odo), dtype=bool)
    off[: len(odo) // 2] = True
    away = dataclasses.replace(match, path=dataclasses.replace(match.path, off_map=off))
    dm = np.abs(odo.dm)
    assert off_map_share(away) == pytest.approx(dm[off].sum() / dm.sum())


def test_row_columns_put_the_head_first() -> None:
    rows: list[Row] = [{"status": "ok", "z": 1, "log": "a"}, {"log": "b", "y": 2.0}]
    assert row_columns(rows) == [*HEAD, "z", "y"]


def test_starts_of_each_kind_of_start() -> None:
    hmap = toy_map("grid")
    odo = Path("x.csv")
    assert starts_of(hmap, Log(odo, "x", start="auto")) is None
    assert starts_of(hmap, Log(odo, "x")) is None
    (one,) = starts_of(hmap, Log(odo, "x", start="00", heading_deg=90.0)) or ()
    assert one.heading_rad == pytest.approx(np.pi / 2)
    (pose,) = starts_of(hmap, Log(odo, "x", start_pose=(5.0, 0.0, 0.0))) or ()
    assert isinstance(pose, Start)
    assert tuple(pose.xy_m) == pytest.approx((5.0, 0.0))


def _writing_task(log: Log, folder: Path) -> Row:
    """A task of run_batch: snaps the log and writes its route (or fails, as the log does)."""
    hmap = toy_map("grid")
    match = snap_odometry(hmap, read_odometry(log.odometry), starts_of(hmap, log))
    with OutputSet(folder) as files:
        files.path("route.txt").write_text(
            " ".join(hmap.ids[i] for i in match.result.intersections)
        )
    return figures(match)


def test_run_batch_writes_a_folder_and_a_marker_per_log(logs: list[Log], tmp_path: Path) -> None:
    out = tmp_path / "out"
    rows = run_batch(logs, _writing_task, out, options={"k": "1"})
    assert [r["status"] for r in rows] == ["ok"] * 3
    for log, walk in zip(logs, WALKS.values(), strict=True):
        assert (out / log.name / "route.txt").read_text().split() == walk
        marker = json.loads((out / log.name / MARKER).read_text())
        assert marker["options"] == {"k": "1"}
        assert marker["row"]["score"] == next(r for r in rows if r["log"] == log.name)["score"]


def _counting_task(calls: Path, log: Log, folder: Path) -> Row:
    with calls.open("a") as f:
        f.write(log.name + "\n")
    return _writing_task(log, folder)


def test_resume_skips_finished_logs_with_the_same_options(logs: list[Log], tmp_path: Path) -> None:
    out, calls = tmp_path / "out", tmp_path / "calls.txt"
    task = functools.partial(_counting_task, calls)
    first = run_batch(logs[:2], task, out, options={"k": "1"})
    again = run_batch(logs, task, out, options={"k": "1"}, resume=True)
    assert calls.read_text().split() == ["a", "b", "c"]  # a and b once only
    assert again[:2] == first
    run_batch(logs, task, out, options={"k": "2"}, resume=True)  # other options: all again
    assert calls.read_text().split() == ["a", "b", "c", "a", "b", "c"]


def test_a_failed_log_leaves_no_marker_so_resume_runs_it_again(
    logs: list[Log], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    run_batch(logs[:1], _writing_task, out)
    assert (out / "a" / MARKER).is_file()
    logs[0].odometry.write_text("t,dm,dr\n0,0,nope\n")  # the log breaks; its rerun fails
    (row,) = run_batch(logs[:1], _writing_task, out)
    assert str(row["status"]).startswith("error: ")
    assert not (out / "a" / MARKER).exists()
    left = sorted(p.name for p in (out / "a").iterdir())
    assert left == sorted(["route.txt", MANIFEST_NAME])  # no temporaries


def _dies(log: Log, folder: Path) -> Row:
    os._exit(3)


def test_a_worker_that_dies_is_its_logs_error(logs: list[Log], tmp_path: Path) -> None:
    with ProcessPoolExecutor(1) as pool:
        rows = run_batch(logs[:1], _dies, tmp_path / "out", executor=pool)
    assert str(rows[0]["status"]).startswith("error: its worker died (")


def test_progress_counts_every_log(logs: list[Log], tmp_path: Path) -> None:
    seen: list[int] = []
    run_batch(logs[:2], _writing_task, tmp_path / "out", progress=seen.append)
    assert seen == [1, 2]
    run_batch(logs, _writing_task, tmp_path / "out", resume=True, progress=seen.append)
    assert seen == [1, 2, 2, 3]  # the two done before at once, then the third


def test_resume_runs_a_log_again_whose_own_start_changed(logs: list[Log], tmp_path: Path) -> None:
    out, calls = tmp_path / "out", tmp_path / "calls.txt"
    task = functools.partial(_counting_task, calls)
    run_batch(logs[:1], task, out)
    moved = dataclasses.replace(logs[0], heading_deg=None)  # every hallway tried
    run_batch([moved], task, out, resume=True)
    assert calls.read_text().split() == ["a", "a"]


def test_snap_many_refuses_a_log_with_its_own_map(logs: list[Log]) -> None:
    own = dataclasses.replace(logs[0], map=Path("other.json"))
    with pytest.raises(BatchError, match="a: a log of its own map"):
        snap_many(toy_map("grid"), [own])
