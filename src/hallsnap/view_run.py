"""A finished run as the viewer sees it: its output documents, read back or in memory.

The interactive viewer (:mod:`hallsnap.viewer`) draws a :class:`RunView`: the map,
``summary.json`` as a document, ``path.csv``'s columns by name, the dead-reckoned track
if known, and the located readings.  It is made from what a snap writes, so it does not
depend on how the search found the path: a per-sample column that ``path.csv`` gains
(say a probability or an uncertainty) is shown along the path, and a segment's fields in
``summary.json`` are listed where the segment is pointed at, whatever they are.

:func:`read_run` makes one from an output folder (``hallsnap view``); the command line's
snap makes one from what it has just written (:func:`run_view_of`), with the dead
reckoning, which no output file holds.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
>>> point_xy(hmap, "A~B@2.5")
(2.5, 0.0)
>>> numeric_columns(("t", "kind", "temp_c"), [["0", "door", "20.5"], ["1", "", ""]])
{'t': array([0., 1.]), 'temp_c': array([20.5,  nan])}
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import HallsnapError, InputFileError
from hallsnap.io.atomic import check_readable
from hallsnap.io.maps import read_map
from hallsnap.io.readings import LOCATED_COLUMNS, Readings
from hallsnap.io.results import path_columns
from hallsnap.locate import Located
from hallsnap.map import HallwayMap
from hallsnap.pipeline import PathMatch

__all__ = [
    "PATH_POSE_COLUMNS",
    "ReadingsView",
    "RunView",
    "numeric_columns",
    "point_xy",
    "read_run",
    "readings_view",
    "run_view_of",
]

FloatArray = NDArray[np.float64]

PATH_POSE_COLUMNS = ("t", "x", "y", "theta")  # path.csv's pose; any other column is shown


@dataclass(frozen=True, slots=True, eq=False)
class ReadingsView:
    """Located readings: where each was taken and its numeric columns.

    Attributes
    ----------
    x, y : ndarray, shape (k,)
        Position (m, map frame); NaN where a reading has none.
    columns : dict of str to ndarray, shape (k,)
        Every input column whose values are numbers (NaN where empty), by name.
    value : str or None
        The column to colour by first (``--value``), if any.
    units : str or None
        Its units (``--units``).
    """

    x: FloatArray
    y: FloatArray
    columns: Mapping[str, FloatArray]
    value: str | None = None
    units: str | None = None


@dataclass(frozen=True, slots=True, eq=False)
class RunView:
    """What the viewer shows of a run.

    Attributes
    ----------
    hmap : HallwayMap
        The map the run snapped onto (as the user gave it, without turnaround points).
    summary : dict
        The ``summary.json`` document.
    path : dict of str to ndarray, shape (n,)
        ``path.csv``'s columns: ``t, x, y, theta`` and any others.
    dead_reckoning : ndarray, shape (n, 2), or None
        The dead-reckoned position of every sample from the snap's start (m).
    readings : ReadingsView or None
        The located readings, if any.
    """

    hmap: HallwayMap
    summary: Mapping[str, Any]
    path: Mapping[str, FloatArray]
    dead_reckoning: FloatArray | None = None
    readings: ReadingsView | None = None

    def __post_init__(self) -> None:
        missing = [c for c in ("t", "x", "y") if c not in self.path]
        if missing:
            raise HallsnapError(f"path: expected columns t, x, y; missing {', '.join(missing)}")

    def extra_columns(self) -> list[str]:
        """The per-sample columns of ``path.csv`` beyond the pose, in file order."""
        return [c for c in self.path if c not in PATH_POSE_COLUMNS]


def run_view_of(
    hmap: HallwayMap,
    match: PathMatch,
    summary: Mapping[str, Any],
    readings: ReadingsView | None = None,
) -> RunView:
    """The view of a snap just made: ``summary`` is its ``summary.json`` document.

    The path's columns are those ``path.csv`` gets (:func:`hallsnap.io.results.path_columns`);
    the dead reckoning starts at the snap's start pose.
    """
    start = match.result.start
    x, y, _ = match.odometry.dead_reckon(
        float(start.xy_m[0]), float(start.xy_m[1]), start.heading_rad
    )
    columns = {name: values for name, (values, _) in path_columns(match.path).items()}
    return RunView(hmap, summary, columns, np.column_stack([x, y]), readings)


def readings_view(
    readings: Readings, located: Located, *, value: str | None = None, units: str | None = None
) -> ReadingsView:
    """The located readings, with every numeric input column."""
    columns = numeric_columns(readings.header, readings.rows)
    return ReadingsView(located.x, located.y, columns, value, units)


def point_xy(hmap: HallwayMap, name: str) -> tuple[float, float]:
    """The position of an intersection id, or of a turnaround point's id ``A~B@7.5``.

    A turnaround point (:mod:`hallsnap.turnarounds`) is named by its hallway's ends and
    its distance in metres from the first.
    """
    if name in hmap.ids:
        x, y = hmap.xy_m[hmap.index_of(name)]
        return float(x), float(y)
    ends, _, offset = name.rpartition("@")
    for k in range(len(ends)):
        if ends[k] == "~" and ends[:k] in hmap.ids and ends[k + 1 :] in hmap.ids:
            a = hmap.xy_m[hmap.index_of(ends[:k])]
            b = hmap.xy_m[hmap.index_of(ends[k + 1 :])]
            along = float(offset) / max(float(np.hypot(*(b - a))), 1e-12)
            x, y = a + along * (b - a)
            return float(x), float(y)
    raise HallsnapError(f"point {name!r}: not an intersection of map {hmap.name!r}")


def numeric_columns(header: Sequence[str], rows: Sequence[Sequence[str]]) -> dict[str, FloatArray]:
    """The columns of a text table whose every non-empty field is a number (NaN if empty)."""
    out = {}
    for k, name in enumerate(header):
        fields = [r[k].strip() for r in rows]
        try:
            values = np.array([float(f) if f else np.nan for f in fields], dtype=np.float64)
        except ValueError:
            continue
        if np.isfinite(values).any():
            out[name] = values
    return out


def read_run(folder: str | Path) -> RunView:
    """The run in an output folder of ``hallsnap snap``: its summary, path and readings.

    The map is the ``map_file`` named in ``summary.json``; ``readings.csv`` is read if
    present.  The dead reckoning is not in any output file, so it is not shown.

    Raises
    ------
    InputFileError
        A file missing or unreadable.
    HallsnapError
        A file that is not what a snap writes; the message names it.
    """
    root = Path(folder)
    summary = _read_summary(root / "summary.json")
    map_file = summary.get("map_file")
    if not isinstance(map_file, str):
        raise HallsnapError(f"{root / 'summary.json'}: expected a map_file naming the map")
    readings = root / "readings.csv"
    return RunView(
        read_map(map_file),
        summary,
        read_columns(root / "path.csv"),
        readings=_read_readings(readings) if readings.is_file() else None,
    )


def _read_summary(path: Path) -> dict[str, Any]:
    check_readable(path, "summary")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise HallsnapError(f"{path}: expected hallsnap's summary.json: {err}") from err
    if not isinstance(document, dict) or not isinstance(document.get("segments"), list):
        raise HallsnapError(f"{path}: expected hallsnap's summary.json, with segments")
    return document


def read_columns(path: Path) -> dict[str, FloatArray]:
    """Every column of a numeric CSV with a header (``path.csv``), by name; empty is NaN."""
    check_readable(path, "path")
    with path.open(encoding="utf-8-sig") as f:
        header = [h.strip() for h in f.readline().split(",")]
    try:
        data = np.loadtxt(
            path,
            delimiter=",",
            skiprows=1,
            ndmin=2,
            converters=lambda s: float(s.strip() or "nan"),
            encoding="utf-8",
        )
    except ValueError as err:
        raise HallsnapError(f"{path}: expected numbers under {','.join(header)}: {err}") from err
    if data.shape[1] != len(header):
        raise HallsnapError(
            f"{path}: expected {len(header)} columns ({','.join(header)}), got {data.shape[1]}"
        )
    return {name: np.ascontiguousarray(data[:, k]) for k, name in enumerate(header)}


def _read_readings(path: Path) -> ReadingsView:
    """``readings.csv``: the input columns, then the located ones (x, y, ...) at the end."""
    with path.open(encoding="utf-8", newline="") as f:
        table = [r for r in csv.reader(f) if r]
    header, rows = table[0], table[1:]
    n_input = len(header) - len(LOCATED_COLUMNS)
    if n_input < 1 or any(len(r) != len(header) for r in rows):
        raise InputFileError(f"{path}: expected hallsnap's readings.csv, with located columns")
    located = numeric_columns(header[n_input : n_input + 2], [r[n_input:] for r in rows])
    nan = np.full(len(rows), np.nan)
    x, y = (located.get(header[n_input + k], nan) for k in range(2))
    return ReadingsView(x, y, numeric_columns(header[:n_input], rows))
