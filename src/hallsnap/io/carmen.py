r"""CARMEN log files (``.log``, ``.clf``), plain or compressed with gzip or bzip2.

A CARMEN log has one message per line, ``NAME [contents] ipc_timestamp ipc_hostname
logger_timestamp``, and ``#`` comment lines.  Three messages carry the robot's odometry
pose; the first kind the log has, in this order, is read:

- ``ODOM x y theta tv rv accel ...``: the wheel odometry itself;
- ``ROBOTLASER1 laser_type start_angle field_of_view angular_resolution maximum_range
  accuracy remission_mode num_readings [ranges] num_remissions [remissions] laser_pose_x
  laser_pose_y laser_pose_theta robot_pose_x robot_pose_y robot_pose_theta laser_tv
  laser_rv forward_safety_dist side_safety_dist turn_axis ...``: the robot pose (the
  odometry at the scan) is read; the layout of older writers, without
  ``remission_mode``, and that of some format comments, without remissions, are
  recognised by their field counts too;
- ``FLASER num_readings [ranges] x y theta odom_x odom_y odom_theta ...``: the odometry
  pose ``odom_x odom_y odom_theta`` is read (``x y theta`` is the laser's corrected pose).

The time of each sample is the ``logger_timestamp``, the last field: the clock of the
logging machine, which the ground truth of the public SLAM benchmarks uses too.  Times
that jitter backwards a little are repaired (:func:`hallsnap.io.poses.repair_jitter`).
Compression is recognised by the file's first bytes; a name ending in ``.gz`` or
``.bz2`` must match them.  Other messages (``PARAM``, ``SYNC``, ``RLASER``, ...) are
skipped.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "robot.log"
>>> _ = p.write_text(
...     "# CARMEN Logfile\n"
...     "ODOM 0.0 0.0 0.0 0 0 0 100.0 host 0.0\n"
...     "ODOM 0.5 0.0 0.0 0 0 0 100.2 host 0.2\n"
... )
>>> read_odometry_carmen(p).dm.tolist()
[0.0, 0.5]
"""

from __future__ import annotations

import bz2
import gzip
import logging
import math
import os
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import TextIO

import numpy as np

from hallsnap.errors import InputFileError, OdometryError, excerpt
from hallsnap.io.atomic import check_readable
from hallsnap.io.poses import MAX_JITTER_S, Poses, repair_jitter
from hallsnap.io.text import MAX_LINE_CHARS
from hallsnap.odometry import Odometry

__all__ = ["CarmenMessage", "read_odometry_carmen", "read_poses_carmen"]

logger = logging.getLogger(__name__)

GZIP_MAGIC, BZIP2_MAGIC = b"\x1f\x8b", b"BZh"


class CarmenMessage(str, Enum):
    """The CARMEN messages that carry an odometry pose, in the order they are preferred."""

    ODOM = "ODOM"
    ROBOTLASER1 = "ROBOTLASER1"
    FLASER = "FLASER"


Row = tuple[float, float, float, float]  # t, x, y, theta


def read_poses_carmen(
    path: str | os.PathLike[str],
    *,
    message: CarmenMessage | str | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Poses:
    """Read the odometry poses of a CARMEN log.

    Parameters
    ----------
    path : path
        A ``.log`` or ``.clf`` file, plain or compressed (``.gz``, ``.bz2``).
    message : CarmenMessage or str, keyword-only, optional
        The message to read the poses of; by default ``ODOM`` if the log has any, else
        ``ROBOTLASER1``, else ``FLASER``.
    max_jitter_s : float, keyword-only
        Steps back in time smaller than this are repaired with a warning; larger ones
        are an error.

    Returns
    -------
    Poses
        Logger time (s), odometry position (m) and heading (rad), as logged.

    Raises
    ------
    InputFileError
        Missing file, a directory, binary or undecodable data, or a compressed file that
        is corrupt or truncated.
    OdometryError
        A malformed message line, fewer than two poses, or time going back by
        ``max_jitter_s`` or more; the message names the line.
    """
    p = check_readable(path, "CARMEN log")
    wanted = _message(message)
    found, lines, names = _scan(p, wanted)
    kind = wanted or next((m for m in CarmenMessage if found[m]), None)
    if kind is None or len(found[kind]) < 2:
        raise _too_few(p, kind, len(found[kind]) if kind else 0, names)
    data = np.array(found[kind], dtype=np.float64)
    where = lines[kind]
    t = repair_jitter(
        data[:, 0], source=str(p), where=lambda i: f"line {where[i]}", max_jitter_s=max_jitter_s
    )
    logger.debug("%s: %d %s poses", p, data.shape[0], kind.value)
    return Poses(t, data[:, 1], data[:, 2], data[:, 3])


def read_odometry_carmen(
    path: str | os.PathLike[str],
    *,
    message: CarmenMessage | str | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Odometry:
    """Read a CARMEN log as odometry increments.

    The poses of :func:`read_poses_carmen` (same parameters) turned into increments
    by :meth:`hallsnap.Odometry.from_poses`.
    """
    return read_poses_carmen(path, message=message, max_jitter_s=max_jitter_s).to_odometry()


def _message(message: CarmenMessage | str | None) -> CarmenMessage | None:
    if message is None:
        return None
    try:
        return CarmenMessage(str(message.value if isinstance(message, Enum) else message).upper())
    except ValueError as err:
        choices = ", ".join(m.value for m in CarmenMessage)
        raise OdometryError(f"CARMEN message: expected one of {choices}, got {message!r}") from err


def _scan(
    p: Path, wanted: CarmenMessage | None
) -> tuple[dict[CarmenMessage, list[Row]], dict[CarmenMessage, list[int]], set[str]]:
    """One pass over the log: the pose rows of each message kind and their line numbers.

    Once an ``ODOM`` line has been seen (and no message was asked for), laser lines are
    no longer parsed: they would not be used.
    """
    rows: dict[CarmenMessage, list[Row]] = {m: [] for m in CarmenMessage}
    lines: dict[CarmenMessage, list[int]] = {m: [] for m in CarmenMessage}
    names: set[str] = set()
    with _open_log(p) as f:
        for number, line in _numbered(p, f):
            head = line.split(maxsplit=1)
            if not head or head[0].startswith("#"):
                continue
            names.add(head[0])
            kind = PARSERS.get(head[0])
            if kind is None or not _wanted(kind, wanted, bool(rows[CarmenMessage.ODOM])):
                continue
            rows[kind].append(_PARSE[kind](p, number, line.split()))
            lines[kind].append(number)
    return rows, lines, names


PARSERS = {m.value: m for m in CarmenMessage}


def _wanted(kind: CarmenMessage, wanted: CarmenMessage | None, have_odom: bool) -> bool:
    if wanted is not None:
        return kind is wanted
    return kind is CarmenMessage.ODOM or not have_odom


def _too_few(p: Path, kind: CarmenMessage | None, count: int, names: set[str]) -> OdometryError:
    if kind is None:
        seen = ", ".join(sorted(names)) if names else "none"
        return OdometryError(
            f"{p}: expected CARMEN ODOM, ROBOTLASER1 or FLASER lines, found none "
            f"(message types in the file: {seen})"
        )
    return OdometryError(f"{p}: expected at least 2 {kind.value} lines, got {count}")


MAX_EXPANSION = 100
"""A compressed log may expand to at most this many times its size (at least
:data:`MIN_EXPANDED_CHARS`): the real logs expand 4 to 10 times; a decompression bomb,
a million times."""
MIN_EXPANDED_CHARS = 64 << 20


def _numbered(p: Path, f: TextIO) -> Iterator[tuple[int, str]]:
    """The lines of ``f`` with their numbers; decompression errors name the line reached.

    A line longer than :data:`~hallsnap.io.text.MAX_LINE_CHARS`, or a compressed log
    expanding more than :data:`MAX_EXPANSION` times, is refused as it is reached.
    """
    number, read = 0, 0
    budget = max(MIN_EXPANDED_CHARS, MAX_EXPANSION * p.stat().st_size)
    try:
        for number, line in enumerate(iter(lambda: f.readline(MAX_LINE_CHARS + 1), ""), 1):
            read += len(line)
            if len(line) > MAX_LINE_CHARS:
                raise InputFileError(
                    f"{p} line {number}: longer than {MAX_LINE_CHARS:,} characters; expected "
                    "CARMEN messages (corrupt?)"
                )
            if read > budget:
                raise InputFileError(
                    f"{p}: expands to more than {MAX_EXPANSION} times its size by line "
                    f"{number}; expected a compressed text log (a decompression bomb?)"
                )
            if "\0" in line:
                raise InputFileError(
                    f"{p} line {number}: expected a text CARMEN log, got binary data"
                )
            yield number, line
    except InputFileError:
        raise
    except (OSError, EOFError, zlib.error, ValueError) as err:
        raise InputFileError(
            f"{p}: cannot decompress after line {number}: {err} (truncated or corrupt?)"
        ) from err


@contextmanager
def _open_log(p: Path) -> Iterator[TextIO]:
    """Open a log as text, decompressing by its first bytes."""
    with p.open("rb") as f:
        magic = f.read(3)
    opener: Callable[..., TextIO]
    if magic.startswith(GZIP_MAGIC):
        opener, kind = gzip.open, ".gz"
    elif magic.startswith(BZIP2_MAGIC):
        opener, kind = bz2.open, ".bz2"
    else:
        opener, kind = open, ""
    suffix = p.suffix.lower()
    if suffix in (".gz", ".bz2") and suffix != kind:
        found = f"{kind} data" if kind else "no compressed data"
        raise InputFileError(
            f"{p}: the name ends in {suffix}, but the file starts with {found} "
            f"(first bytes {magic!r})"
        )
    with opener(p, "rt", encoding="utf-8", errors="replace") as text:
        yield text


def _number(p: Path, number: int, kind: str, field: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise OdometryError(
            f"{p} line {number}: {kind} field {field}: expected a finite number, got "
            f"{excerpt(text)}"
        )
    return value


def _count(p: Path, number: int, kind: str, field: str, text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise OdometryError(
            f"{p} line {number}: {kind} field {field}: expected a count (a whole number "
            f"0 or more), got {excerpt(text)}"
        )
    return value


def _fields(p: Path, number: int, what: str, fields: list[str], expected: int) -> None:
    if len(fields) != expected:
        raise OdometryError(
            f"{p} line {number}: {what}: expected {expected} fields, got {len(fields)}"
        )


def _pose(p: Path, number: int, kind: str, fields: list[str], at: int, names: str) -> Row:
    """Time from the last field, and the pose from the three fields at ``at``."""
    x, y, th = (
        _number(p, number, kind, name, fields[at + k]) for k, name in enumerate(names.split())
    )
    return _number(p, number, kind, "logger_timestamp", fields[-1]), x, y, th


def _odom(p: Path, number: int, fields: list[str]) -> Row:
    layout = "ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp"
    _fields(p, number, layout, fields, 10)
    return _pose(p, number, "ODOM", fields, 1, "x y theta")


def _flaser(p: Path, number: int, fields: list[str]) -> Row:
    if len(fields) < 2:
        raise OdometryError(f"{p} line {number}: FLASER: expected num_readings after the name")
    n = _count(p, number, "FLASER", "num_readings", fields[1])
    _fields(p, number, f"FLASER with {n} readings", fields, n + 11)
    return _pose(p, number, "FLASER", fields, n + 5, "odom_x odom_y odom_theta")


ROBOT_POSE = "robot_pose_x robot_pose_y robot_pose_theta"

# where num_readings is, and whether num_remissions follows the ranges: CARMEN's writer,
# an older writer without remission_mode, and the layout of some format comments
ROBOTLASER_LAYOUTS = ((8, True), (7, True), (8, False))


def _robotlaser(p: Path, number: int, fields: list[str]) -> Row:
    for at, remissions in ROBOTLASER_LAYOUTS:
        pose_at = _robot_pose_index(fields, at, remissions=remissions)
        if pose_at is not None:
            return _pose(p, number, "ROBOTLASER1", fields, pose_at, ROBOT_POSE)
    raise OdometryError(
        f"{p} line {number}: ROBOTLASER1: expected laser_type start_angle field_of_view "
        "angular_resolution maximum_range accuracy remission_mode num_readings [ranges] "
        "num_remissions [remissions], 6 pose fields, 5 motion fields and 3 time fields; "
        f"the {len(fields)} fields do not fit that (nor its older layouts)"
    )


def _robot_pose_index(fields: list[str], at: int, *, remissions: bool) -> int | None:
    """Index of robot_pose_x if the line fits the layout, else None."""
    n = _count_at(fields, at)
    if n is None:
        return None
    if not remissions:
        return at + n + 4 if len(fields) == at + n + 15 else None
    m = _count_at(fields, at + n + 1)
    if m is None:
        return None
    return at + n + m + 5 if len(fields) == at + n + m + 16 else None


def _count_at(fields: list[str], i: int) -> int | None:
    if i >= len(fields):
        return None
    try:
        value = int(fields[i])
    except ValueError:
        return None
    return value if value >= 0 else None


_PARSE: dict[CarmenMessage, Callable[[Path, int, list[str]], Row]] = {
    CarmenMessage.ODOM: _odom,
    CarmenMessage.ROBOTLASER1: _robotlaser,
    CarmenMessage.FLASER: _flaser,
}
