r"""Sensor readings as CSV in, located readings as CSV and GeoJSON out.

A readings file is any CSV with a header and one time column (seconds, on the odometry's
clock); every other column is carried through untouched.  ``readings.csv`` is the input,
row for row with every field's text unchanged (quoted only where CSV needs it), with the
located columns appended, named as :class:`~hallsnap.locate.Located` names them:
``x``, ``y`` (m, map frame), ``hallway_from`` and ``hallway_to`` (the ids of the hallway's
two intersections), ``offset_m`` (from ``hallway_from``) and ``status`` (``ok``,
``before_path``, ``after_path``, ``off_map`` or ``excursion``; the position columns are
empty unless ``ok``, but for ``x`` and ``y`` of a reading taken on an excursion off the
map).  A located column whose name the input already uses gets the
suffix ``_located``.  ``readings.geojson`` has one Point per reading with a position, with every
input column as a property, typed (integers, numbers, or strings; empty is null), in
the map frame or placed in the world (:mod:`hallsnap.io.gis`).

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
>>> _ = p.write_text("t,temp_c,note\n1.5,20.1,door\n2.0,19.8,\n")
>>> r = read_readings_csv(p)
>>> r.t.tolist(), r.header
([1.5, 2.0], ('t', 'temp_c', 'note'))
>>> column_values(r, "temp_c").tolist()
[20.1, 19.8]
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, OdometryError
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.gis import Placement
from hallsnap.io.text import check_not_binary
from hallsnap.io.textfmt import format_csv
from hallsnap.locate import COLUMNS, Located, ReadingStatus

__all__ = [
    "Readings",
    "column_values",
    "read_readings_csv",
    "readings_geojson_lines",
    "write_readings_csv",
    "write_readings_geojson",
]

LOCATED_COLUMNS = COLUMNS
_INT = re.compile(r"^[+-]?\d+$")


@dataclass(frozen=True, slots=True, eq=False)
class Readings:
    """The rows of a readings file, kept as text, and their times.

    Attributes
    ----------
    header : tuple of str
        Column names as written.
    rows : list of list of str
        Every data row's fields, as text.
    t : ndarray, shape (k,)
        The time column, parsed.
    time_column : str
        Its name.
    lines : tuple of int
        The file line of each row, for messages.
    """

    header: tuple[str, ...]
    rows: list[list[str]]
    t: NDArray[np.float64]
    time_column: str
    lines: tuple[int, ...]

    def __len__(self) -> int:
        return len(self.rows)


def read_readings_csv(path: str | os.PathLike[str], *, time_column: str = "t") -> Readings:
    """Read a readings CSV: any columns, one of them the time.

    Raises
    ------
    InputFileError
        Missing file, a directory, binary or undecodable data.
    OdometryError
        No header, no time column, a row with the wrong number of fields, or a time that
        is not a finite number; the message names the line.
    """
    p = check_readable(path, "readings")
    text = _decode(p)
    try:
        records = list(_records(text))
    except csv.Error as err:
        raise OdometryError(f"{p}: expected CSV, {err}") from err
    if not records or not any(f.strip() for f in records[0][1]):
        raise OdometryError(f"{p}: empty file; expected a header line with a time column")
    header = tuple(records[0][1])
    k = _time_index(p, header, time_column)
    rows, numbers = [], []
    for line, fields in records[1:]:
        if len(fields) != len(header):
            raise OdometryError(
                f"{p} line {line}: expected {len(header)} fields, got {len(fields)}"
            )
        rows.append(fields)
        numbers.append(line)
    t = _times(p, [r[k] for r in rows], numbers, header[k])
    return Readings(header, rows, t, header[k], tuple(numbers))


def _decode(p: Path) -> str:
    data = p.read_bytes()
    check_not_binary(p, data[:65536], "a text CSV file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        raise InputFileError(
            f"{p} line {line}: expected UTF-8 text, got undecodable bytes"
        ) from err


def _records(text: str) -> Iterator[tuple[int, list[str]]]:
    """``(line, fields)`` of every non-blank row; quoted fields only cost time if present."""
    if '"' not in text:
        for n, line in enumerate(text.split("\n"), start=1):
            if line.strip():
                yield n, line.rstrip("\r").split(",")
        return
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    for fields in reader:
        if any(f.strip() for f in fields):
            yield reader.line_num, fields


def _time_index(p: Path, header: tuple[str, ...], time_column: str) -> int:
    names = [h.strip().lower() for h in header]
    if time_column.strip().lower() not in names:
        raise OdometryError(
            f"{p} line 1: no time column {time_column!r}; found {', '.join(header)}"
        )
    return names.index(time_column.strip().lower())


def _times(p: Path, text: list[str], lines: list[int], name: str) -> NDArray[np.float64]:
    if not text:
        raise OdometryError(f"{p}: header only; expected readings after line 1")
    try:
        t = np.array(text, dtype=np.float64)
    except ValueError:
        t = np.array([_number_or_nan(s) for s in text])
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        k = int(bad[0])
        raise OdometryError(
            f"{p} line {lines[k]}: column {name}: expected a finite time, got {text[k]!r}"
        )
    return t


def _number_or_nan(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("nan")


def column_values(readings: Readings, name: str) -> NDArray[np.float64]:
    """A column as numbers (NaN where empty or not a number), for colouring a map.

    Raises
    ------
    OdometryError
        If there is no such column, or none of its values is a number.
    """
    names = [h.strip().lower() for h in readings.header]
    if name.strip().lower() not in names:
        raise OdometryError(
            f"value column {name!r}: not in the readings; found {', '.join(readings.header)}"
        )
    k = names.index(name.strip().lower())
    values = np.array([_number_or_nan(r[k]) for r in readings.rows])
    if not np.isfinite(values).any():
        raise OdometryError(f"value column {name!r}: expected numbers, found none")
    return values


def _located_header(readings: Readings) -> list[str]:
    taken = {h.strip().lower() for h in readings.header}
    return [c if c not in taken else f"{c}_located" for c in LOCATED_COLUMNS]


def _numbers(values: NDArray[np.float64], decimals: int) -> list[str]:
    """Fixed-point text, empty for NaN."""
    finite = np.isfinite(values)
    text = format_csv(["v"], [(np.where(finite, values, 0.0), decimals)]).decode()
    out = text.split("\n")[1:-1]
    return [s if f else "" for s, f in zip(out, finite.tolist(), strict=True)]


def write_readings_csv(path: str | os.PathLike[str], readings: Readings, located: Located) -> None:
    """Write the readings with their located columns appended."""
    extra = zip(
        _numbers(located.x, 4),
        _numbers(located.y, 4),
        located.hallway_from.tolist(),
        located.hallway_to.tolist(),
        _numbers(located.offset_m, 4),
        located.status.tolist(),
        strict=True,
    )
    with open_atomic(path) as f:
        text = io.TextIOWrapper(f, encoding="utf-8", newline="")
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow([*readings.header, *_located_header(readings)])
        writer.writerows(row + list(more) for row, more in zip(readings.rows, extra, strict=True))
        text.flush()
        text.detach()


def _json_column(values: list[str]) -> list[str]:
    """A column's values as JSON text: all integers, all numbers, or else strings.

    Empty values, and numbers that are not finite, are ``null``.
    """
    present = [v.strip() for v in values if v.strip()]
    if present and all(_INT.match(v) for v in present):
        return [str(int(v)) if v.strip() else "null" for v in values]
    try:
        numbers = np.array([float(v) if v.strip() else np.nan for v in values])
    except ValueError:
        return _json_strings(values)
    text = [repr(n) for n in numbers.tolist()]
    return [t if f else "null" for t, f in zip(text, np.isfinite(numbers).tolist(), strict=True)]


def _json_strings(values: list[str]) -> list[str]:
    if _NEEDS_ESCAPE.search("".join(values)):
        return [json.dumps(v) if v.strip() else "null" for v in values]
    return [f'"{v}"' if v.strip() else "null" for v in values]


_NEEDS_ESCAPE = re.compile(r'["\\\x00-\x1f\x7f-\uffff]')
_FEATURE = (
    '{{"type": "Feature", "properties": {{{}}}, '
    '"geometry": {{"type": "Point", "coordinates": [{}, {}]}}}}'
).format


def readings_geojson_lines(
    readings: Readings,
    located: Located,
    *,
    placement: Placement | None = None,
    chunk: int = 50_000,
) -> Iterator[str]:
    """The GeoJSON text of the located readings, ``chunk`` features at a time.

    Coordinates are placed by ``placement`` (default: the local map frame, with the
    ``crs`` member that says so; see :mod:`hallsnap.io.gis`).  Every property is encoded
    once per column and the features are assembled as text, which is many times faster
    than building a dict per reading.
    """
    place = placement or Placement.local()
    rows = np.flatnonzero(located.placed)
    keys = [json.dumps(k) for k in (*readings.header, *_located_header(readings)[2:5])]
    columns = [_json_column([r[k] for r in readings.rows]) for k in range(len(readings.header))]
    offsets = np.round(located.offset_m, 4).tolist()
    columns += [_json_strings(located.hallway_from.tolist())]
    columns += [_json_strings(located.hallway_to.tolist())]
    columns += [[repr(v) if v == v else "null" for v in offsets]]
    wx, wy = place.to_world(located.x, located.y)
    x = [repr(v) for v in np.round(wx, place.decimals).tolist()]
    y = [repr(v) for v in np.round(wy, place.decimals).tolist()]
    head: dict[str, Any] = {"type": "FeatureCollection", "name": "readings"}
    crs = place.geojson_crs()
    head |= {} if crs is None else {"crs": crs}
    head |= {"placement": place.as_dict(), "features": []}
    yield json.dumps(head)[:-2] + "\n"  # the features follow in the open list
    for a in range(0, rows.size, chunk):
        take = rows[a : a + chunk].tolist()
        pairs = [
            [f"{key}: {column[i]}" for i in take]
            for key, column in zip(keys, columns, strict=True)
        ]
        props = map(", ".join, zip(*pairs, strict=True))
        text = map(_FEATURE, props, (x[i] for i in take), (y[i] for i in take))
        yield ("" if a == 0 else ",\n") + ",\n".join(text)
    yield "\n]}\n"


def write_readings_geojson(
    path: str | os.PathLike[str],
    readings: Readings,
    located: Located,
    *,
    placement: Placement | None = None,
) -> None:
    """Write the located readings as GeoJSON Points, placed by ``placement``.

    The default is the local map frame (metres), with a ``crs`` member that says so.
    """
    with open_atomic(path) as f:
        for piece in readings_geojson_lines(readings, located, placement=placement):
            f.write(piece.encode())


def located_count(located: Located) -> dict[str, int]:
    """How many readings have each status."""
    return {s.value: int(np.count_nonzero(located.status == s.value)) for s in ReadingStatus}
