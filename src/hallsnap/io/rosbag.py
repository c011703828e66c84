"""ROS 1 and ROS 2 bags: ``nav_msgs/Odometry`` messages on one topic.

Needs the ``ros`` extra (``pip install 'hallsnap[ros]'``), which brings the pure-Python
`rosbags <https://gitlab.com/ternaris/rosbags>`_ library; no ROS installation is needed.
A ROS 1 bag is a ``.bag`` file; a ROS 2 bag is a folder with ``metadata.yaml`` or one of
its storage files (``.db3`` or ``.mcap``) on its own.

Each message gives one sample: the time of its header stamp (the time the odometry was
measured, not the time it was recorded), the position ``pose.pose.position.x, y`` and the
yaw of ``pose.pose.orientation``.  Messages are taken in the bag's order; header stamps
that jitter backwards a little are repaired (:func:`hallsnap.io.poses.repair_jitter`).
Without a topic, the bag's only ``nav_msgs/Odometry`` topic is read.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hallsnap.errors import InputFileError, MissingExtraError, OdometryError
from hallsnap.io.poses import MAX_JITTER_S, Poses, repair_jitter, yaw_of_quaternion
from hallsnap.odometry import Odometry

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

__all__ = ["ODOMETRY_TYPES", "read_odometry_rosbag", "read_poses_rosbag"]

logger = logging.getLogger(__name__)

ODOMETRY_TYPES = frozenset({"nav_msgs/msg/Odometry", "nav_msgs/Odometry"})
"""Message type names of ``nav_msgs/Odometry`` (rosbags spells ROS 1 types the ROS 2 way)."""

MISSING = "reading ROS bags needs the rosbags package: pip install 'hallsnap[ros]'"


def read_poses_rosbag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Poses:
    """Read the poses of the ``nav_msgs/Odometry`` messages on a topic of a ROS bag.

    Parameters
    ----------
    path : path
        A ROS 1 ``.bag`` file, a ROS 2 bag folder, or a ROS 2 ``.db3`` or ``.mcap`` file.
    topic : str, keyword-only, optional
        The topic to read, e.g. ``"/odom"``; by default the bag's only odometry topic.
    max_jitter_s : float, keyword-only
        Header stamps going back by less than this are repaired with a warning; larger
        steps back are an error.

    Returns
    -------
    Poses
        Header stamp (s), position (m) and yaw (rad, wrapped to (-pi, pi]).

    Raises
    ------
    MissingExtraError
        The ``rosbags`` package is not installed.
    InputFileError
        The path is missing or is not a bag rosbags can read.
    OdometryError
        No such topic, a topic of another type, no odometry topic or several (without
        ``topic``), fewer than two messages, unset header stamps, or time going back by
        ``max_jitter_s`` or more; the message names the topic and the message.
    """
    p = _bag_path(path)
    with _open(p) as reader:
        connections = _connections(p, reader, topic)
        name = connections[0].topic
        rows = np.array(list(_rows(p, reader, connections)), dtype=np.float64).reshape(-1, 7)
    if rows.shape[0] < 2:
        raise OdometryError(f"{p} topic {name}: expected at least 2 messages, got {rows.shape[0]}")
    unset = np.flatnonzero(rows[:, 0] == 0)
    if unset.size:
        raise OdometryError(
            f"{p} topic {name} message {unset[0] + 1}: header stamp is 0 (unset); expected "
            "the time the odometry was measured"
        )
    t = repair_jitter(
        rows[:, 0],
        source=f"{p} topic {name}",
        where=lambda i: f"message {i + 1}",
        max_jitter_s=max_jitter_s,
    )
    return Poses(t, rows[:, 1], rows[:, 2], yaw_of_quaternion(*rows[:, 3:7].T))


def read_odometry_rosbag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Odometry:
    """Read ``nav_msgs/Odometry`` messages of a ROS bag as odometry increments.

    The poses of :func:`read_poses_rosbag` (same parameters) turned into increments by
    :meth:`hallsnap.Odometry.from_poses`.
    """
    return read_poses_rosbag(path, topic=topic, max_jitter_s=max_jitter_s).to_odometry()


def _bag_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: ROS bag not found")
    if p.name == "metadata.yaml":
        return p.parent
    if p.is_dir() and not (p / "metadata.yaml").is_file():
        raise InputFileError(
            f"{p}: expected a ROS 2 bag folder (with metadata.yaml), got a folder without one"
        )
    return p


@contextmanager
def _open(p: Path) -> Iterator[AnyReader]:
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.rosbag1 import ReaderError as Reader1Error
        from rosbags.rosbag2 import ReaderError as Reader2Error
        from rosbags.typesys import Stores, get_typestore
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    errors = (AnyReaderError, Reader1Error, Reader2Error)
    try:
        reader = AnyReader([p], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except errors as err:
        raise InputFileError(f"{p}: cannot read as a ROS bag: {err}") from err
    try:
        yield reader
    except errors as err:
        raise InputFileError(f"{p}: cannot read the ROS bag: {err}") from err
    finally:
        reader.close()


def _connections(p: Path, reader: AnyReader, topic: str | None) -> list[Connection]:
    """The connections of the topic to read, checked to carry ``nav_msgs/Odometry``."""
    types = {c.topic: c.msgtype for c in reader.connections}
    odometry = sorted(k for k, v in types.items() if v in ODOMETRY_TYPES)
    if topic is None:
        if len(odometry) != 1:
            found = ", ".join(odometry) if odometry else _listing(types)
            what = "several" if odometry else "none"
            raise OdometryError(
                f"{p}: expected one nav_msgs/Odometry topic, found {what} ({found}); "
                "name the topic to read"
            )
        topic = odometry[0]
    if topic not in types:
        raise OdometryError(
            f"{p}: topic {topic}: not in the bag; its topics are {_listing(types)}"
        )
    if types[topic] not in ODOMETRY_TYPES:
        raise OdometryError(
            f"{p} topic {topic}: expected nav_msgs/msg/Odometry messages, got {types[topic]}"
        )
    return [c for c in reader.connections if c.topic == topic]


def _listing(types: dict[str, str]) -> str:
    return ", ".join(f"{k} ({v})" for k, v in sorted(types.items())) or "none"


def _rows(
    p: Path, reader: AnyReader, connections: list[Connection]
) -> Iterator[tuple[float, ...]]:
    """``t, x, y, qx, qy, qz, qw`` of every message, in the bag's order."""
    for connection, _, raw in reader.messages(connections=connections):
        msg: Any = reader.deserialize(raw, connection.msgtype)
        stamp, pose = msg.header.stamp, msg.pose.pose
        q = pose.orientation
        t = stamp.sec + stamp.nanosec * 1e-9
        yield t, pose.position.x, pose.position.y, q.x, q.y, q.z, q.w
