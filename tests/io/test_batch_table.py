from __future__ import annotations

import csv
from pathlib import Path

import pytest

from hallsnap.batch import Row
from hallsnap.io.atomic import OutputSet
from hallsnap.io.batch_table import write_table

ROWS: list[Row] = [
    {"log": "a", "status": "ok", "score": 0.1 + 0.2, "samples": 10, "taken": True, "m": "x"},
    {"log": "b", "status": "error: bad, very bad", "time_s": 0.5, "m": 3.5},
]


def test_the_csv_keeps_every_value_exactly(tmp_path: Path) -> None:
    with OutputSet(tmp_path) as files:
        write_table(files, ROWS)
    with (tmp_path / "batch.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:7] == [
        "log",
        "status",
        "samples",
        "segments",
        "score",
        "off_map_share",
        "time_s",
    ]
    assert float(rows[0]["score"]) == 0.1 + 0.2
    assert rows[1]["status"] == "error: bad, very bad"
    assert (rows[0]["taken"], rows[1]["taken"], rows[1]["samples"]) == ("True", "", "")


def test_parquet_has_the_columns_and_types(tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    with OutputSet(tmp_path) as files:
        write_table(files, ROWS)
    table = pq.read_table(tmp_path / "batch.parquet")
    assert table.column_names[:2] == ["log", "status"]
    rows = table.to_pylist()
    assert rows[0]["score"] == 0.1 + 0.2
    assert rows[1]["samples"] is None
    assert rows[0]["taken"] is True
    assert [r["m"] for r in rows] == ["x", "3.5"]  # mixed kinds: text
