r"""Read odometry from any supported file, choosing the reader by name and content.

- ``csv``: ``t,dm,dr`` or ``t,x,y,theta`` with a header (:mod:`hallsnap.io.odometry_csv`);
  ``.csv``, or a first line of column names;
- ``tum``: ``timestamp tx ty tz qx qy qz qw``, evo's TUM format (:mod:`hallsnap.io.tum`);
  ``.tum``, or lines of eight numbers;
- ``carmen``: CARMEN logs, plain, ``.gz`` or ``.bz2`` (:mod:`hallsnap.io.carmen`);
  ``.log``, ``.clf``, or lines starting with CARMEN message names;
- ``rosbag``: ``nav_msgs/Odometry``, ``/tf`` or ``geometry_msgs/TwistStamped`` on a
  topic of a ROS 1 or ROS 2 bag (:mod:`hallsnap.io.rosbag`); ``.bag``, ``.db3``, ``.mcap``,
  a folder, or the first bytes of a bag.

A known extension decides; otherwise (``.txt``, say, or no extension) the first lines do.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "trajectory.txt"
>>> _ = p.write_text("0.0 0 0 0 0 0 0 1\n0.5 0.25 0 0 0 0 0 1\n")
>>> detect_format(p).value
'tum'
>>> read_odometry(p).dm.tolist()
[0.0, 0.25]
"""

from __future__ import annotations

import bz2
import gzip
import os
import re
import zlib
from enum import Enum
from pathlib import Path

from hallsnap.errors import InputFileError, OdometryError
from hallsnap.io.atomic import check_readable
from hallsnap.io.carmen import BZIP2_MAGIC, GZIP_MAGIC, read_poses_carmen
from hallsnap.io.odometry_csv import read_odometry_csv
from hallsnap.io.poses import Poses
from hallsnap.io.results import read_path_csv
from hallsnap.io.rosbag import read_poses_rosbag
from hallsnap.io.tum import read_poses_tum
from hallsnap.odometry import Odometry

__all__ = ["OdometryFormat", "detect_format", "read_odometry", "read_poses"]


class OdometryFormat(str, Enum):
    """The odometry file formats hallsnap reads (also the choices of ``--format``)."""

    CSV = "csv"
    TUM = "tum"
    CARMEN = "carmen"
    ROSBAG = "rosbag"


EXTENSIONS = {
    ".csv": OdometryFormat.CSV,
    ".tum": OdometryFormat.TUM,
    ".log": OdometryFormat.CARMEN,
    ".clf": OdometryFormat.CARMEN,
    ".bag": OdometryFormat.ROSBAG,
    ".db3": OdometryFormat.ROSBAG,
    ".mcap": OdometryFormat.ROSBAG,
}
BAG_MAGIC = (b"#ROSBAG", b"SQLite format 3\0", b"\x89MCAP")
CARMEN_NAMES = re.compile(
    rb"^(ODOM|FLASER|RLASER|ROBOTLASER\d|RAWLASER\d|PARAM|SYNC|TRUEPOS|NMEA\S*)\s"
)
CARMEN_COMMENT = re.compile(rb"^#.*(CARMEN|message_name)")
NUMBER = rb"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"
TUM_ROW = re.compile(rb"^\s*" + NUMBER + rb"(\s+" + NUMBER + rb"){7}\s*$")
CSV_HEADER = re.compile(rb"^\s*[A-Za-z_][\w ]*(,[\w ]*)+\s*$")
SNIFF_BYTES = 1 << 16

FORMATS_HELP = (
    "csv (t,dm,dr or t,x,y,theta with a header), tum (timestamp tx ty tz qx qy qz qw), "
    "carmen (.log or .clf, plain, .gz or .bz2), rosbag (.bag, .db3, .mcap or a ROS 2 bag "
    "folder)"
)


def detect_format(path: str | os.PathLike[str]) -> OdometryFormat:
    """The format of an odometry file, from its name or else its first lines.

    Raises
    ------
    InputFileError
        Missing file, or a file whose format cannot be told; the message lists the
        formats.
    """
    p = Path(path)
    if not _lexists(p):
        raise InputFileError(f"{p}: odometry file not found")
    if p.is_dir() or p.name == "metadata.yaml":
        return OdometryFormat.ROSBAG
    check_readable(p, "odometry")  # not a FIFO or device: sniffing one would block
    name = p.name.lower()
    inner = Path(name.removesuffix(".gz").removesuffix(".bz2"))
    known = EXTENSIONS.get(inner.suffix)
    if known is not None and (known is OdometryFormat.CARMEN or inner.name == name):
        return known
    sniffed = _sniff(p)
    if sniffed is None:
        raise InputFileError(
            f"{p}: cannot tell the odometry format from the name or the first lines; "
            f"expected one of: {FORMATS_HELP}; or name the format"
        )
    return sniffed


def read_odometry(
    path: str | os.PathLike[str],
    *,
    format: OdometryFormat | str | None = None,
    topic: str | None = None,
    frames: tuple[str, str] | None = None,
) -> Odometry:
    """Read odometry increments from a file of any supported format.

    Parameters
    ----------
    path : path
    format : OdometryFormat or str, keyword-only, optional
        ``"csv"``, ``"tum"``, ``"carmen"`` or ``"rosbag"``; by default told from the
        name and content (:func:`detect_format`).
    topic : str, keyword-only, optional
        The ROS bag topic to read (default: the bag's only ``nav_msgs/Odometry`` topic,
        else ``/tf``, else its twist topic: :mod:`hallsnap.io.rosbag`).
    frames : (str, str), keyword-only, optional
        The parent and child frame to read from a bag's ``/tf`` (default ``odom``,
        ``base_link``).

    Raises
    ------
    InputFileError, OdometryError, MissingExtraError
        As the chosen reader raises them; also an unknown ``format``, a format that
        cannot be told, or ``topic`` or ``frames`` given for a file that is not a ROS bag.
    """
    fmt = _choose(path, format, topic, frames)
    if fmt is OdometryFormat.CSV:
        return read_odometry_csv(path)
    return read_poses(path, format=fmt, topic=topic, frames=frames).to_odometry()


def read_poses(
    path: str | os.PathLike[str],
    *,
    format: OdometryFormat | str | None = None,
    topic: str | None = None,
    frames: tuple[str, str] | None = None,
) -> Poses:
    """Read poses ``t, x, y, theta`` from a file of any supported format.

    As :func:`read_odometry`, but a CSV file must have the four columns ``t,x,y,theta``
    (as ``path.csv`` and the ground truth of the real logs have); its NaN positions are
    kept.  Useful for ground truth and for snapped paths written as TUM.
    """
    fmt = _choose(path, format, topic, frames)
    if fmt is OdometryFormat.CSV:
        return Poses(*read_path_csv(path))
    if fmt is OdometryFormat.TUM:
        return read_poses_tum(path)
    if fmt is OdometryFormat.CARMEN:
        return read_poses_carmen(path)
    return read_poses_rosbag(path, topic=topic, frames=frames)


def _choose(
    path: str | os.PathLike[str],
    format: OdometryFormat | str | None,
    topic: str | None,
    frames: tuple[str, str] | None = None,
) -> OdometryFormat:
    fmt = detect_format(path) if format is None else _format(format)
    if fmt is not OdometryFormat.ROSBAG:
        for what, given in (("a topic", topic), ("tf frames", frames)):
            if given is not None:
                raise OdometryError(
                    f"{path}: {what} ({given}) is only read from ROS bags, but this is {fmt.value}"
                )
    return fmt


def _format(format: OdometryFormat | str) -> OdometryFormat:
    text = format.value if isinstance(format, OdometryFormat) else str(format).strip().lower()
    try:
        return OdometryFormat(text)
    except ValueError as err:
        raise OdometryError(
            f"odometry format: expected one of {FORMATS_HELP}; got {format!r}"
        ) from err


def _sniff(p: Path) -> OdometryFormat | None:
    """The format the first bytes and lines suggest, or None."""
    with p.open("rb") as f:
        head = f.read(SNIFF_BYTES)
    if head.startswith(BAG_MAGIC):
        return OdometryFormat.ROSBAG
    compressed = head.startswith((GZIP_MAGIC, BZIP2_MAGIC))
    if compressed:
        head = _decompressed_head(p, head)
    lines = [s.strip() for s in head.splitlines()[:200] if s.strip()]
    if any(CARMEN_NAMES.match(s) or CARMEN_COMMENT.match(s) for s in lines):
        return OdometryFormat.CARMEN
    data = [s for s in lines if not s.startswith(b"#")]
    if len(head) == SNIFF_BYTES:
        data = data[:-1]  # the last line may be cut short
    fmt = None
    if data and CSV_HEADER.match(data[0]):
        fmt = OdometryFormat.CSV
    elif data and all(TUM_ROW.match(s) for s in data):
        fmt = OdometryFormat.TUM
    if fmt is not None and compressed:
        raise InputFileError(
            f"{p}: a compressed {fmt.value} file; only CARMEN logs are read compressed, "
            "decompress it first"
        )
    return fmt


def _decompressed_head(p: Path, head: bytes) -> bytes:
    opener = gzip.open if head.startswith(GZIP_MAGIC) else bz2.open
    try:
        with opener(p, "rb") as f:
            return bytes(f.read(SNIFF_BYTES))
    except (OSError, EOFError, zlib.error, ValueError):
        return b""


def _lexists(p: Path) -> bool:
    try:
        return os.path.lexists(p)
    except (OSError, ValueError):
        return False
