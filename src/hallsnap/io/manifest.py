r"""The logs of a batch: files, globs, and manifests (a CSV with one row per log).

A manifest has a header and the columns (found by name, case-insensitive; others are
ignored):

- ``odometry``: the log's file, a path relative to the manifest;
- ``start`` with ``heading_deg`` (optional), or ``start_pose`` as ``X,Y,DEG`` (quoted);
  either may be empty, and the batch's own start is used;
- optional ``map``, ``readings`` and ``groundtruth``: paths relative to the manifest.

Each log is named by its path without its suffix (and without ``.gz``, ``.bz2`` or
``.xz`` before that), relative to the manifest's folder, or, for logs given as files or
globs, or a manifest that lists logs outside its folder, to the deepest folder all of
them share: ``runs/a/odometry.csv`` and ``runs/b/odometry.csv`` are ``a/odometry`` and
``b/odometry``.  Names are the logs' output folders, so two logs with one name are an
error.

Examples
--------
>>> import pathlib, tempfile
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "runs.csv").write_text(
...     'odometry,start,heading_deg,start_pose\n'
...     'a/odometry.csv,A,90,\n'
...     'b/odometry.csv.gz,,,"1.5,0,180"\n')
>>> [(log.name, log.start, log.heading_deg, log.start_pose) for log in read_manifest(
...     folder / "runs.csv")]
[('a/odometry', 'A', 90.0, None), ('b/odometry', None, None, (1.5, 0.0, 180.0))]
"""

from __future__ import annotations

import csv
import dataclasses
import glob
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hallsnap.batch import Log
from hallsnap.errors import BatchError, InputFileError
from hallsnap.io.atomic import check_readable

__all__ = ["MANIFEST_COLUMNS", "gather_logs", "is_manifest", "log_name", "read_manifest"]

MANIFEST_COLUMNS = (
    "odometry",
    "start",
    "heading_deg",
    "start_pose",
    "map",
    "readings",
    "groundtruth",
)
_PATHS = ("map", "readings", "groundtruth")
_COMPRESSED = (".gz", ".bz2", ".xz")


def is_manifest(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a manifest: a CSV file whose header has an ``odometry`` column."""
    p = Path(path)
    if p.suffix.lower() != ".csv" or not p.is_file():
        return False
    try:
        with p.open(encoding="utf-8-sig", newline="") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return False
    return "odometry" in (h.strip().lower() for h in header)


def read_manifest(path: str | os.PathLike[str]) -> list[Log]:
    """The logs a manifest lists, named relative to its folder (see the module).

    Raises
    ------
    BatchError
        Naming the line and column of a missing odometry path, a heading or start pose
        that is no number, or a row with both a start and a start pose.
    """
    p = check_readable(path, "manifest")
    with p.open(encoding="utf-8-sig", newline="") as f:
        reader = csv.reader(f)
        header = [h.strip().lower() for h in next(reader, [])]
        if "odometry" not in header:
            raise BatchError(f"{p} line 1: expected a column odometry, got {','.join(header)}")
        rows = [(n, dict(zip(header, r, strict=False))) for n, r in enumerate(reader, 2)]
    logs = [_log(p, n, row) for n, row in rows if any(v.strip() for v in row.values())]
    return _named(logs, p.parent)


def _log(manifest: Path, line: int, row: dict[str, str]) -> Log:
    where = f"{manifest} line {line}"
    value = {k: (row.get(k) or "").strip() for k in MANIFEST_COLUMNS}
    if not value["odometry"]:
        raise BatchError(f"{where}: column odometry: expected a path, got nothing")
    if value["start"] and value["start_pose"]:
        raise BatchError(f"{where}: expected start or start_pose, got both")
    folder = manifest.parent
    paths = {k: folder / value[k] if value[k] else None for k in _PATHS}
    return Log(
        folder / value["odometry"],
        "",
        start=value["start"] or None,
        heading_deg=_number(where, "heading_deg", value["heading_deg"]),
        start_pose=_pose(where, value["start_pose"]),
        **paths,
    )


def _number(where: str, column: str, text: str) -> float | None:
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value):
        raise BatchError(f"{where}: column {column}: expected degrees, got {text!r}")
    return value


def _pose(where: str, text: str) -> tuple[float, float, float] | None:
    if not text:
        return None
    parts = [_number(where, "start_pose", t.strip()) for t in text.split(",")]
    if len(parts) != 3 or None in parts:
        raise BatchError(f"{where}: column start_pose: expected X,Y,DEG, got {text!r}")
    x, y, deg = (float(v) for v in parts if v is not None)
    return x, y, deg


def gather_logs(items: Sequence[str]) -> list[Log]:
    r"""The logs of a batch's command line: files, globs and manifests, in that order.

    A glob is expanded (sorted; ``**`` goes into subfolders).  A manifest's logs are
    named relative to it; the other files relative to the deepest folder they share.

    Raises
    ------
    InputFileError
        If a glob matches nothing.
    BatchError
        If two logs get one name (one output folder).
    """
    plain: list[Path] = []
    logs: list[Log] = []
    for item in items:
        for p in _expand(item):
            if is_manifest(p):
                logs += read_manifest(p)
            else:
                plain.append(p)
    logs += _named([Log(p, "") for p in plain], None)
    _check_unique(logs)
    return logs


def _expand(item: str) -> list[Path]:
    if Path(item).exists() or not glob.has_magic(item):
        return [Path(item)]  # a missing file is its log's error, not the batch's
    found = sorted(glob.glob(item, recursive=True))  # noqa: PTH207 - a pattern, not a folder
    if not found:
        raise InputFileError(f"{item}: no file matches this pattern")
    return [Path(f) for f in found]


def _named(logs: Sequence[Log], base: Path | None) -> list[Log]:
    """``logs`` named relative to ``base``, or to their deepest common folder."""
    if not logs:
        return []
    common = Path(os.path.commonpath([_absolute(log.odometry.parent) for log in logs]))
    if base is not None and common.is_relative_to(_absolute(base)):
        common = _absolute(base)
    return [dataclasses.replace(log, name=log_name(log.odometry, Path(common))) for log in logs]


def log_name(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` (a folder holding it), without its suffix.

    Examples
    --------
    >>> from pathlib import Path
    >>> log_name(Path("/runs/a/robot.clf.bz2"), Path("/runs"))
    'a/robot'
    """
    relative = Path(os.path.relpath(_absolute(path), _absolute(base)))
    if relative.suffix.lower() in _COMPRESSED:
        relative = relative.with_suffix("")
    return relative.with_suffix("").as_posix()


def _absolute(path: Path) -> Path:
    """``path`` made absolute and normalised, without following links."""
    return Path(os.path.normpath(Path(path).absolute()))


def _check_unique(logs: Iterable[Log]) -> None:
    seen: dict[str, Path] = {}
    for log in logs:
        if log.name in seen:
            raise BatchError(
                f"{seen[log.name]} and {log.odometry}: both are named {log.name!r}, and a "
                "log's name is its output folder; rename one or list them in a manifest"
            )
        seen[log.name] = log.odometry
