r"""TUM trajectory files, the format of evo (``evo_ape tum truth.txt path.tum``).

One pose per line, ``timestamp tx ty tz qx qy qz qw``, separated by spaces; lines starting
with ``#`` are comments.  Time in seconds, position in metres, orientation a unit
quaternion with ``qw`` last.

hallsnap is planar: the reader keeps ``tx, ty`` and the yaw of the quaternion (rotation
about +z) and drops ``tz``, roll and pitch; a trajectory whose poses are mostly tilted
away from upright (a camera frame with z forward, say) gets a warning, since its yaw is
then not the heading.  The writer gives ``tz = 0`` and the quaternion of a rotation by
``theta`` about +z, and skips samples without a position (NaN), so that evo sees only
the poses the snap placed.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "traj.tum"
>>> _ = p.write_text("# timestamp tx ty tz qx qy qz qw\n"
...                  "0.0 0 0 0 0 0 0 1\n"
...                  "1.0 1 0 0 0 0 0.7071068 0.7071068\n")
>>> poses = read_poses_tum(p)
>>> poses.x.tolist(), round(float(poses.theta[1]), 4)
([0.0, 1.0], 1.5708)
"""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.poses import MAX_JITTER_S, Poses, repair_jitter, yaw_of_quaternion
from hallsnap.io.text import check_not_binary, first_non_number
from hallsnap.io.textfmt import CHUNK_ROWS, format_csv
from hallsnap.odometry import Odometry
from hallsnap.path import SnappedPath

__all__ = ["read_odometry_tum", "read_poses_tum", "write_path_tum", "write_poses_tum"]

logger = logging.getLogger(__name__)

COLUMNS = ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
HEADER = b"# timestamp tx ty tz qx qy qz qw\n"
MAX_TILT_DEG = 30.0


def read_poses_tum(path: str | os.PathLike[str], *, max_jitter_s: float = MAX_JITTER_S) -> Poses:
    """Read a TUM trajectory file as planar poses.

    Parameters
    ----------
    path : path
    max_jitter_s : float, keyword-only
        Steps back in time smaller than this are repaired with a warning
        (:func:`hallsnap.io.poses.repair_jitter`); larger ones are an error.

    Returns
    -------
    Poses
        Time, ``tx``, ``ty`` and the yaw of each quaternion (rad, wrapped to (-pi, pi]).

    Raises
    ------
    InputFileError
        Missing file, a directory, or binary data.
    OdometryError
        A line without 8 numbers, NaN or inf, a zero quaternion, fewer than two poses,
        or time going back by ``max_jitter_s`` or more; the message names the line.
    """
    p = check_readable(path, "TUM trajectory")
    data = _load(p)
    lines = _data_lines(p) if data.shape[0] else []
    _check_values(p, data, lines)
    yaw = yaw_of_quaternion(*data[:, 4:8].T)
    _warn_if_tilted(p, data[:, 4:8])
    t = repair_jitter(
        data[:, 0], source=str(p), where=lambda i: f"line {lines[i][0]}", max_jitter_s=max_jitter_s
    )
    return Poses(t, data[:, 1], data[:, 2], yaw)


def read_odometry_tum(
    path: str | os.PathLike[str], *, max_jitter_s: float = MAX_JITTER_S
) -> Odometry:
    """Read a TUM trajectory file as odometry increments.

    The poses of :func:`read_poses_tum` turned into increments by
    :meth:`hallsnap.Odometry.from_poses`.
    """
    return read_poses_tum(path, max_jitter_s=max_jitter_s).to_odometry()


def write_path_tum(path: str | os.PathLike[str], poses: SnappedPath) -> None:
    """Write a snapped path as a TUM trajectory file for evo.

    Samples whose position or heading is NaN (no position there) are left out.  Times
    are written to the microsecond, positions to 0.1 mm, quaternions to 9 decimals.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from hallsnap import SnappedPath
    >>> sp = SnappedPath(np.array([0.0, 1.0, 2.0]), np.array([0.0, np.nan, 2.0]),
    ...                  np.zeros(3), np.array([0.0, 0.0, np.pi / 2]),
    ...                  np.zeros((0, 2)), np.zeros(0))
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "path.tum"
    >>> write_path_tum(p, sp)
    >>> print(p.read_text(), end="")
    # timestamp tx ty tz qx qy qz qw
    0.000000 0.0000 0.0000 0 0 0 0.000000000 1.000000000
    2.000000 2.0000 0.0000 0 0 0 0.707106781 0.707106781
    """
    write_poses_tum(path, poses.t, poses.x, poses.y, poses.theta)


def write_poses_tum(
    path: str | os.PathLike[str],
    t: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    theta: NDArray[np.float64],
) -> None:
    """Write planar poses (s, m, m, rad) as a TUM trajectory file, as :func:`write_path_tum`.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "truth.tum"
    >>> write_poses_tum(p, np.array([1.5, 2.5]), np.array([2.0, 3.0]), np.zeros(2), np.zeros(2))
    >>> read_poses_tum(p).x.tolist()
    [2.0, 3.0]
    """
    t, x, y, theta = (np.asarray(a, dtype=np.float64) for a in (t, x, y, theta))
    keep = np.isfinite(t) & np.isfinite(x) & np.isfinite(y) & np.isfinite(theta)
    t, x, y, theta = t[keep], x[keep], y[keep], theta[keep]
    zero = np.zeros(t.size)
    columns = [(t, 6), (x, 4), (y, 4), (zero, 0), (zero, 0), (zero, 0)]
    columns += [(np.sin(theta / 2), 9), (np.cos(theta / 2), 9)]
    with open_atomic(path) as f:
        f.write(HEADER)
        for a in range(0, t.size, CHUNK_ROWS):
            chunk = [(c[a : a + CHUNK_ROWS], d) for c, d in columns]
            f.write(format_csv(["t"], chunk)[2:].replace(b",", b" "))


def _load(p: Path) -> NDArray[np.float64]:
    _check_text(p)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "loadtxt: input contained no data")
            data = np.loadtxt(p, comments="#", ndmin=2, encoding="utf-8", dtype=np.float64)
    except (ValueError, UnicodeDecodeError) as err:
        raise _diagnose(p) or OdometryError(f"{p}: cannot parse: {err}") from err
    if data.shape[0] and data.shape[1] != len(COLUMNS):
        first = _data_lines(p)[0]
        raise OdometryError(
            f"{p} line {first[0]}: expected 8 numbers ({' '.join(COLUMNS)}), got {data.shape[1]}"
        )
    if data.shape[0] < 2:
        raise OdometryError(f"{p}: expected at least 2 poses, got {data.shape[0]}")
    return np.asarray(data, dtype=np.float64)


def _check_text(p: Path) -> None:
    with p.open("rb") as f:
        head = f.read(65536)
    check_not_binary(p, head, "a text TUM trajectory file")


def _data_lines(p: Path) -> list[tuple[int, str]]:
    """The lines that hold data, with their numbers (comments and blank lines skipped)."""
    with p.open("r", encoding="utf-8", errors="replace") as f:
        return [
            (n, s)
            for n, s in enumerate(f, start=1)
            if s.strip() and not s.lstrip().startswith("#")
        ]


def _diagnose(p: Path) -> OdometryError | None:
    """The first line that does not parse, as an error naming it."""
    for number, line in _data_lines(p):
        fields = line.split("#", 1)[0].split()
        if len(fields) != len(COLUMNS):
            return OdometryError(
                f"{p} line {number}: expected 8 numbers ({' '.join(COLUMNS)}), "
                f"got {len(fields)} fields"
            )
        bad = first_non_number(p, number, fields, [(c, k) for k, c in enumerate(COLUMNS)])
        if bad is not None:
            return bad
    return None


def _check_values(p: Path, data: NDArray[np.float64], lines: list[tuple[int, str]]) -> None:
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise OdometryError(
            f"{p} line {lines[row][0]}: column {COLUMNS[col]}: expected a finite number, "
            f"got {data[row, col]}"
        )
    norm = np.max(np.abs(data[:, 4:8]), axis=1)
    if (norm < 1e-9).any():
        row = int(np.argmax(norm < 1e-9))
        raise OdometryError(
            f"{p} line {lines[row][0]}: expected a unit quaternion qx qy qz qw, got all zeros"
        )


def _warn_if_tilted(p: Path, quaternions: NDArray[np.float64]) -> None:
    """Warn when the body z axis is mostly far from upright: the yaw is then no heading."""
    q = quaternions / np.max(np.abs(quaternions), axis=1, keepdims=True)
    qx, qy = (q[:, :2] / np.linalg.norm(q, axis=1, keepdims=True)).T
    cos_tilt = 1 - 2 * (qx**2 + qy**2)  # z component of the body's z axis
    tilt = float(np.degrees(np.arccos(np.clip(np.median(cos_tilt), -1, 1))))
    if tilt > MAX_TILT_DEG:
        logger.warning(
            "%s: the poses are tilted %.0f deg from upright (median); hallsnap uses the "
            "yaw about +z as the heading, which is wrong for a camera frame with z forward",
            p,
            tilt,
        )
