"""The table of a batch: ``batch.csv``, and ``batch.parquet`` where pyarrow is installed.

One row per log, the columns of :func:`hallsnap.batch.row_columns`: the first ones fixed
(``log``, ``status``, ...), then every figure the rows carry, in the order met.  A cell
a row has no value for is empty (CSV) or null (Parquet); a Parquet column of mixed kinds
(numbers and text) is text.  Numbers are written in full (``repr``), so that the table
reads back to the very values of each log's ``summary.json``.

Examples
--------
>>> import io
>>> out = io.StringIO()
>>> write_table_csv(out, [{"log": "a", "status": "ok", "score": 0.25, "samples": 3},
...                       {"log": "b", "status": "error: no such file"}])
>>> print(out.getvalue(), end="")
log,status,samples,segments,score,off_map_share,time_s
a,ok,3,,0.25,,
b,error: no such file,,,,,
"""

from __future__ import annotations

import csv
import importlib.util
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TextIO

from hallsnap.batch import Row, Scalar, row_columns
from hallsnap.io.atomic import OutputSet

__all__ = ["TABLE_FILES", "have_parquet", "write_table", "write_table_csv"]

TABLE_FILES = ("batch.csv", "batch.parquet")


def have_parquet() -> bool:
    """Whether ``batch.parquet`` can be written (pyarrow is installed)."""
    return importlib.util.find_spec("pyarrow") is not None


def write_table(files: OutputSet, rows: Sequence[Row]) -> None:
    """Stage ``batch.csv``, and ``batch.parquet`` if pyarrow is installed."""
    with files.path("batch.csv").open("w", newline="", encoding="utf-8") as f:
        write_table_csv(f, rows)
    if have_parquet():
        _write_parquet(files.path("batch.parquet"), rows)


def write_table_csv(f: TextIO, rows: Sequence[Mapping[str, Scalar]]) -> None:
    """Write ``rows`` as CSV with a header (see the module)."""
    columns = row_columns(rows)
    writer = csv.writer(f, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([_cell(row.get(c)) for c in columns] for row in rows)


def _cell(value: Scalar) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _write_parquet(path: Path, rows: Sequence[Mapping[str, Scalar]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for c in row_columns(rows):
        values = [row.get(c) for row in rows]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds: a column of text
            arrays[c] = pa.array([_cell(v) if v is not None else None for v in values])
    pq.write_table(pa.table(arrays), path)
