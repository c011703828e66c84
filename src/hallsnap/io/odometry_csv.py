r"""Odometry logs as CSV: a header, then one sample per line.

Columns are found by name (case-insensitive, surrounding spaces ignored); extra columns
are ignored.  Two layouts are accepted:

- ``t,dm,dr``: time (s), forward motion (m) and rotation (rad) since the previous sample;
- ``t,x,y,theta``: poses as logged (m, m, rad), turned into increments by
  :meth:`hallsnap.Odometry.from_poses`.

Parsing is done by :func:`numpy.loadtxt`; only when it fails, or a value is not finite, or
time goes backwards, does a second pass find the first offending line to name it.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "odo.csv"
>>> _ = p.write_text("t,dm,dr,note\n0,0,0,start\n0.05,0.04,0.001,\n")
>>> read_odometry_csv(p).dm.tolist()
[0.0, 0.04]
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, OdometryError
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.text import check_not_binary, first_non_number
from hallsnap.io.textfmt import write_csv
from hallsnap.odometry import Odometry, first_invalid

__all__ = ["read_odometry_csv", "write_odometry_csv"]

LAYOUTS = (("t", "dm", "dr"), ("t", "x", "y", "theta"))
ALIASES = {"time": "t", "timestamp": "t", "yaw": "theta", "heading": "theta"}


def read_odometry_csv(path: str | os.PathLike[str]) -> Odometry:
    """Read an odometry CSV file.

    Raises
    ------
    InputFileError
        Missing file, a directory, or not a text file.
    OdometryError
        No header or no samples, missing columns, a value that is not a number, a short
        row, NaN or inf, or time going backwards; the message names the line.
    """
    p = check_readable(path, "odometry")
    header = _read_header(p)
    names = [ALIASES.get(c, c) for c in (h.strip().lower() for h in header.split(","))]
    layout = _choose_layout(p, names)
    usecols = [names.index(c) for c in layout]
    data = _load(p, usecols, len(names), layout)
    cols = dict(zip(layout, data.T, strict=True))
    if layout == LAYOUTS[0]:
        try:  # the constructor checks every value; only a failure needs the line
            odometry = Odometry(cols["t"], cols["dm"], cols["dr"])
        except OdometryError:
            _check_values(p, layout, cols)
            raise
        _check_seconds(p, odometry.t)
        return odometry
    _check_values(p, layout, cols)
    _check_seconds(p, cols["t"])
    return Odometry.from_poses(cols["t"], cols["x"], cols["y"], cols["theta"])


def _check_values(p: Path, layout: tuple[str, ...], cols: dict[str, NDArray[np.float64]]) -> None:
    """Refuse NaN, inf and time going backwards, naming the first line with one."""
    problem = first_invalid(cols["t"], *((c, cols[c]) for c in layout[1:]))
    if problem is not None:
        raise OdometryError(f"{p} line {_line_of_row(p, problem[0])}: {problem[1]}")


MAX_STEP_S = 60.0


def _check_seconds(p: Path, t: NDArray[np.float64]) -> None:
    """Refuse times that are plainly not seconds (nanosecond ticks, say)."""
    steps = np.diff(t)
    if 2 * np.count_nonzero(steps > MAX_STEP_S) < steps.size:
        return  # fewer than half the steps are long: the median is not
    step = float(np.median(steps))
    if step > MAX_STEP_S:
        hint = " (nanoseconds? divide by 1e9)" if step > 1e6 else ""
        raise OdometryError(
            f"{p}: column t: expected seconds, but the median step between samples is "
            f"{step:.3g}{hint}"
        )


def _read_header(p: Path) -> str:
    with p.open("rb") as f:
        head = f.read(65536)
    check_not_binary(p, head, "a text CSV file")
    try:
        text = head.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        if err.start < len(head) - 4:  # not just a character cut at the buffer's end
            raise InputFileError(f"{p}: expected UTF-8 text, got undecodable bytes") from err
        text = head[: err.start].decode("utf-8-sig")
    first = text.split("\n", 1)[0].strip()
    if not first:
        raise OdometryError(f"{p}: empty file; expected a header line such as t,dm,dr")
    return first


def _choose_layout(p: Path, names: list[str]) -> tuple[str, ...]:
    for layout in LAYOUTS:
        if all(c in names for c in layout):
            return layout
    raise OdometryError(
        f"{p} line 1: expected columns t,dm,dr or t,x,y,theta, found {','.join(names)}"
    )


def _load(p: Path, usecols: list[int], ncols: int, layout: tuple[str, ...]) -> NDArray[np.float64]:
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "loadtxt: input contained no data")
            data = np.loadtxt(
                p,
                delimiter=",",
                skiprows=1,
                ndmin=2,
                encoding="utf-8-sig",
                usecols=None if usecols == list(range(ncols)) else usecols,
            )
    except (ValueError, UnicodeDecodeError) as err:
        raise _diagnose(p, usecols, ncols, layout) or OdometryError(
            f"{p}: cannot parse: {err}"
        ) from err
    if data.shape[0] == 0:
        raise OdometryError(f"{p}: header only; expected at least 2 samples after line 1")
    if data.shape[0] < 2:
        raise OdometryError(f"{p}: expected at least 2 samples after line 1, got 1")
    return np.asarray(data, dtype=np.float64)


def _data_lines(p: Path) -> list[tuple[int, str]]:
    with p.open("r", encoding="utf-8-sig", errors="replace") as f:
        next(f, None)
        return [(n, s) for n, s in enumerate(f, start=2) if s.strip() and not s.startswith("#")]


def _diagnose(
    p: Path, usecols: list[int], ncols: int, layout: tuple[str, ...]
) -> OdometryError | None:
    """The first line that does not parse, as an error naming it."""
    for number, line in _data_lines(p):
        fields = line.rstrip("\r\n").split(",")
        if len(fields) < ncols:
            return OdometryError(f"{p} line {number}: expected {ncols} fields, got {len(fields)}")
        bad = first_non_number(p, number, fields, list(zip(layout, usecols, strict=True)))
        if bad is not None:
            return bad
    return None


def _line_of_row(p: Path, row: int) -> int:
    lines = _data_lines(p)
    return lines[row][0] if row < len(lines) else row + 2


def write_odometry_csv(path: str | os.PathLike[str], odometry: Odometry) -> None:
    """Write ``t,dm,dr`` with microsecond times and micro-unit increments."""
    columns = [(odometry.t, 6), (odometry.dm, 6), (odometry.dr, 7)]
    with open_atomic(path) as f:
        write_csv(f, ["t", "dm", "dr"], columns)
