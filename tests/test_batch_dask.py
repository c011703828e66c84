"""The batch and the study on a Dask cluster: a LocalCluster of two worker processes."""

from __future__ import annotations

import csv
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import toy_map
from hallsnap import walk_odometry
from hallsnap.batch import Log, snap_many
from hallsnap.cli import main
from hallsnap.io import write_map_json, write_odometry_csv
from hallsnap.study import Level, run_study

distributed = pytest.importorskip("distributed")

WALKS = {
    "a": (["00", "01", "02", "12"], 0.0),
    "b": (["22", "21", "20", "10"], 180.0),
    "c": (["00", "10", "20", "21", "22"], 90.0),
    "d": (["02", "01", "11", "21"], 180.0),
}


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as local:
        yield local


@pytest.fixture
def client(cluster: Any) -> Iterator[Any]:
    with distributed.Client(cluster) as c:
        yield c


@pytest.fixture
def logs(tmp_path: Path) -> list[Log]:
    hmap = toy_map("grid")
    write_map_json(tmp_path / "map.json", hmap)
    out = []
    for k, (name, (walk, heading)) in enumerate(WALKS.items()):
        odo = walk_odometry(hmap, walk, rng=np.random.default_rng(k))
        write_odometry_csv(tmp_path / f"{name}.csv", odo)
        out.append(Log(tmp_path / f"{name}.csv", name, start=walk[0], heading_deg=heading))
    return out


def test_the_cluster_has_two_worker_processes(client: Any) -> None:
    pids = set(client.run(os.getpid).values())
    assert len(pids) == 2
    assert os.getpid() not in pids


def test_snap_many_on_dask_equals_in_process(client: Any, logs: list[Log]) -> None:
    hmap = toy_map("grid")
    there = snap_many(hmap, logs, client)
    here = snap_many(hmap, logs)
    assert [r.row["status"] for r in there] == ["ok"] * 4
    assert [r.row["score"] for r in there] == [r.row["score"] for r in here]
    routes = [[hmap.ids[i] for i in r.match.result.intersections] for r in there if r.match]
    assert routes == [walk for walk, _ in WALKS.values()]


def _table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if k != "time_s"} for r in csv.DictReader(f)]


def test_batch_command_on_the_cluster_equals_the_process_pool(
    cluster: Any, logs: list[Log], tmp_path: Path
) -> None:
    (tmp_path / "bad.csv").write_text("t,dm,dr\n0,0,0\n1,0.5\n")
    names = [str(log.odometry) for log in logs] + [str(tmp_path / "bad.csv")]
    argv = ["batch", str(tmp_path / "map.json"), *names, "--start", "auto", "--no-plot"]
    on_dask = tmp_path / "dask"
    assert main([*argv, "--out", str(on_dask), "--scheduler", cluster.scheduler_address]) == 4
    assert main([*argv, "--out", str(tmp_path / "pool"), "--workers", "2"]) == 4
    rows = _table(on_dask / "batch.csv")
    assert rows == _table(tmp_path / "pool" / "batch.csv")
    assert [r["status"] for r in rows[:4]] == ["ok"] * 4
    assert rows[4]["status"].startswith("error: ")
    assert (on_dask / "a" / "summary.json").is_file()


def test_batch_command_draws_reports_on_dask_workers(
    cluster: Any, logs: list[Log], tmp_path: Path
) -> None:
    pytest.importorskip("matplotlib")
    argv = ["batch", str(tmp_path / "map.json"), str(logs[0].odometry), "--start", "00"]
    out = tmp_path / "out"
    argv += ["--out", str(out), "--scheduler", cluster.scheduler_address]
    assert main(argv) == 0
    assert (out / "a" / "report.png").stat().st_size > 1000


def test_study_on_the_cluster_equals_the_study_here(cluster: Any) -> None:
    hmap = toy_map("grid")
    settings: dict[str, Any] = {"level": Level.SEGMENTS, "seed": 4, "walk_length": 6}
    here = run_study(hmap, [0.0, 0.2], [0.0, 0.3], 3, ["greedy", "global"], workers=1, **settings)
    with distributed.Client(cluster) as client:
        there = run_study(
            hmap, [0.0, 0.2], [0.0, 0.3], 3, ["greedy", "global"], executor=client, **settings
        )
    strip = [(t.alpha, t.beta, t.iteration, t.method, t.success, t.consistent) for t in here]
    assert [(t.alpha, t.beta, t.iteration, t.method, t.success, t.consistent) for t in there] == (
        strip
    )


def test_study_command_takes_a_scheduler(cluster: Any, tmp_path: Path) -> None:
    argv = ["study", "grid8", "--alpha", "0.1", "--beta", "0.2", "--iterations", "2"]
    argv += ["--walk-length", "5", "--methods", "greedy,global"]
    there, here = tmp_path / "there", tmp_path / "here"
    assert main([*argv, "--out", str(there), "--scheduler", cluster.scheduler_address]) == 0
    assert main([*argv, "--out", str(here), "--workers", "1"]) == 0
    assert _results(there) == _results(here)


def _results(folder: Path) -> list[list[str]]:
    """results.csv without its times."""
    with (folder / "results.csv").open(newline="") as f:
        return [row[:5] + row[6:] for row in csv.reader(f)]


def test_relative_paths_reach_workers_in_other_folders(
    cluster: Any, logs: list[Log], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # the workers started elsewhere
    argv = ["batch", "map.json", "a.csv", "b.csv", "--start", "auto", "--no-plot"]
    assert main([*argv, "--out", "out", "--scheduler", cluster.scheduler_address]) == 0
    assert [r["status"] for r in _table(tmp_path / "out" / "batch.csv")] == ["ok", "ok"]
    assert (tmp_path / "out" / "a" / "path.csv").is_file()


def test_a_log_past_the_timeout_is_stopped_in_a_dask_workers_thread(
    cluster: Any, logs: list[Log], tmp_path: Path
) -> None:
    from test_batch_cli import _grid, _write_long_log

    _write_long_log(tmp_path, _grid(12), 900)  # about 20 s with its start unknown
    argv = ["batch", str(tmp_path / "long.json"), str(tmp_path / "long.csv"), "--no-plot"]
    argv += ["--start", "auto", "--timeout", "2", "--out", str(tmp_path / "out")]
    assert main([*argv, "--scheduler", cluster.scheduler_address]) == 4
    (row,) = _table(tmp_path / "out" / "batch.csv")
    assert row["status"] == "error: ran past its time limit of 2 s; stopped"
    again = main(
        [*argv[:-2], "--out", str(tmp_path / "again"), "--scheduler", cluster.scheduler_address]
    )
    assert again == 4  # the worker thread is free again: it takes the next batch


def test_dask_starts_a_cluster_here_for_one_batch(logs: list[Log], tmp_path: Path) -> None:
    argv = ["batch", str(tmp_path / "map.json"), *(str(log.odometry) for log in logs[:2])]
    argv += ["--start", "auto", "--no-plot", "--out", str(tmp_path / "out")]
    assert main([*argv, "--dask", "--workers", "2"]) == 0
    assert [r["status"] for r in _table(tmp_path / "out" / "batch.csv")] == ["ok", "ok"]
