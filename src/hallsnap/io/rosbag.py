"""ROS 1 and ROS 2 bags: odometry from ``nav_msgs/Odometry``, ``/tf`` or velocities.

Needs the ``ros`` extra (``pip install 'hallsnap[ros]'``), which brings the pure-Python
`rosbags <https://gitlab.com/ternaris/rosbags>`_ library; no ROS installation is needed.
A ROS 1 bag is a ``.bag`` file; a ROS 2 bag is a folder with ``metadata.yaml`` or one of
its storage files (``.db3`` or ``.mcap``) on its own.

Three kinds of topic give the poses (the topic's type decides; without a topic, the
first kind the bag has, in this order, or ``/tf`` first when frames are named):

1. ``nav_msgs/Odometry``: each message's ``pose.pose`` (position x, y and the yaw of the
   orientation);
2. ``tf2_msgs/TFMessage`` (``/tf``, with ``/tf_static``): the pose of a child frame in a
   parent frame (``frames``, default ``odom`` -> ``base_link``, the odometry of REP 105),
   composed along the tf tree between them
   (:func:`hallsnap.io.ros_messages.compose_chain`);
3. ``geometry_msgs/TwistStamped`` (or ``TwistWithCovarianceStamped``): velocities in the
   body frame, integrated (:func:`hallsnap.io.ros_messages.integrate_twist`).

Each sample is timed by its header stamp (when the motion was measured, not when it was
recorded).  A stamp of exactly 0 is unset (or the first instant of a simulation): it is
timed by the bag's own record time of the message, shifted by the median difference
between stamps and record times of the messages that have one (0 if none has), which
gives the simulation's start its 0 back and an unset stamp the time it was recorded; a
warning says how many.  A record time of 0 as well is an error: then neither clock says
when.  Header stamps that jitter backwards a little are repaired
(:func:`hallsnap.io.poses.repair_jitter`).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import HallsnapError, InputFileError, MissingExtraError, OdometryError
from hallsnap.io.atomic import check_readable
from hallsnap.io.poses import MAX_JITTER_S, Poses, repair_jitter, yaw_of_quaternion
from hallsnap.io.ros_messages import Transforms, compose_chain, integrate_twist
from hallsnap.odometry import Odometry

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

__all__ = [
    "DEFAULT_FRAMES",
    "ODOMETRY_TYPES",
    "TF_TYPES",
    "TWIST_TYPES",
    "read_odometry_rosbag",
    "read_poses_rosbag",
]

logger = logging.getLogger(__name__)

ODOMETRY_TYPES = frozenset({"nav_msgs/msg/Odometry", "nav_msgs/Odometry"})
"""Message type names of ``nav_msgs/Odometry`` (rosbags spells ROS 1 types the ROS 2 way)."""
TF_TYPES = frozenset({"tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"})
TWIST_TYPES = frozenset(
    {"geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/TwistWithCovarianceStamped"}
)
DEFAULT_FRAMES = ("odom", "base_link")
"""The parent and child frame read from ``/tf`` by default (REP 105's odometry)."""
TF_STATIC = "/tf_static"

MISSING = "reading ROS bags needs the rosbags package: pip install 'hallsnap[ros]'"
KINDS = "nav_msgs/Odometry, tf2_msgs/TFMessage (/tf) or geometry_msgs/TwistStamped"

FloatArray = NDArray[np.float64]


def read_poses_rosbag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    frames: tuple[str, str] | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Poses:
    """Read the poses a topic of a ROS bag gives (see the module docstring).

    Parameters
    ----------
    path : path
        A ROS 1 ``.bag`` file, a ROS 2 bag folder, or a ROS 2 ``.db3`` or ``.mcap`` file.
    topic : str, keyword-only, optional
        The topic to read, e.g. ``"/odom"``, ``"/tf"`` or ``"/cmd_vel_stamped"``; by
        default the bag's only ``nav_msgs/Odometry`` topic, else its only TFMessage
        topic (``/tf``), else its only twist topic; with ``frames``, ``/tf`` first.
    frames : (str, str), keyword-only, optional
        For ``/tf``: the parent and the child frame (default ``("odom", "base_link")``).
    max_jitter_s : float, keyword-only
        Header stamps going back by less than this are repaired with a warning; larger
        steps back are an error.

    Returns
    -------
    Poses
        Time (s), position (m) and yaw (rad; wrapped for Odometry and tf, as integrated
        for twists) in the odometry's frame (a twist's starts at the origin).

    Raises
    ------
    MissingExtraError
        The ``rosbags`` package is not installed.
    InputFileError
        The path is missing or is not a bag rosbags can read.
    OdometryError
        No such topic, a topic of another type, no topic to read or several (without
        ``topic``), frames not joined in the tf tree, fewer than two samples, stamps
        that neither the header nor the bag sets, or time going back by
        ``max_jitter_s`` or more; the message names the topic and the message.
    """
    p = _bag_path(path)
    with _open(p) as reader:
        name, kind = _choose(p, reader, topic, frames)
        rows = _READERS[kind](p, reader, name, frames or DEFAULT_FRAMES)
    return _poses(p, name, kind, rows, max_jitter_s)


def read_odometry_rosbag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = None,
    frames: tuple[str, str] | None = None,
    max_jitter_s: float = MAX_JITTER_S,
) -> Odometry:
    """Read odometry increments from a ROS bag.

    The poses of :func:`read_poses_rosbag` (same parameters) turned into increments by
    :meth:`hallsnap.Odometry.from_poses`.
    """
    poses = read_poses_rosbag(path, topic=topic, frames=frames, max_jitter_s=max_jitter_s)
    return poses.to_odometry()


def _bag_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: ROS bag not found")
    if not p.is_dir():
        check_readable(p, "ROS bag")  # not a FIFO or a device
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
    except HallsnapError:
        raise
    except Exception as err:  # see _corrupt
        raise _corrupt(p, err) from err
    try:
        yield reader
    except errors as err:
        raise InputFileError(f"{p}: cannot read the ROS bag: {err}") from err
    except HallsnapError:
        raise
    except Exception as err:  # see _corrupt
        raise _corrupt(p, err) from err
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _corrupt(p: Path, err: Exception) -> InputFileError:
    """What rosbags raised on a corrupt bag, as a clean error.

    On damaged bytes rosbags lets through whatever its parsers hit (sqlite's
    CorruptError, UnicodeDecodeError, AssertionError, struct.error, KeyError, and a
    MemoryError where a damaged length asks for exabytes), so everything but hallsnap's
    own errors is taken as a corrupt bag.
    """
    return InputFileError(f"{p}: cannot read the ROS bag ({type(err).__name__}: {err}); corrupt?")


def _choose(
    p: Path, reader: AnyReader, topic: str | None, frames: tuple[str, str] | None
) -> tuple[str, str]:
    """The topic to read and its kind (``odometry``, ``tf`` or ``twist``)."""
    types = {c.topic: c.msgtype for c in reader.connections}
    if topic is not None:
        if topic not in types:
            raise OdometryError(
                f"{p}: topic {topic}: not in the bag; its topics are {_listing(types)}"
            )
        kind = _kind(types[topic])
        if kind is None:
            raise OdometryError(
                f"{p} topic {topic}: expected {KINDS} messages, got {types[topic]}"
            )
    else:
        topic, kind = _default_topic(p, types, frames)
    if frames is not None and kind != "tf":
        raise OdometryError(
            f"{p} topic {topic}: frames name a transform of /tf; this topic is {kind}"
        )
    return topic, kind


def _kind(msgtype: str) -> str | None:
    for kind, names in (("odometry", ODOMETRY_TYPES), ("tf", TF_TYPES), ("twist", TWIST_TYPES)):
        if msgtype in names:
            return kind
    return None


def _default_topic(
    p: Path, types: dict[str, str], frames: tuple[str, str] | None
) -> tuple[str, str]:
    """The only Odometry topic; else ``/tf`` (the only TFMessage topic); else a twist."""
    by_kind: dict[str, list[str]] = {}
    for name, msgtype in sorted(types.items()):
        kind = _kind(msgtype)
        if kind is not None and name != TF_STATIC:
            by_kind.setdefault(kind, []).append(name)
    order = ("tf", "odometry", "twist") if frames is not None else ("odometry", "tf", "twist")
    for kind in order:
        found = by_kind.get(kind, [])
        if len(found) == 1:
            return found[0], kind
        if len(found) > 1:
            raise OdometryError(
                f"{p}: expected one {_NAMES[kind]} topic, found several ({', '.join(found)}); "
                "name the topic to read"
            )
    raise OdometryError(f"{p}: expected a topic of {KINDS}, found none ({_listing(types)})")


_NAMES = {"odometry": "nav_msgs/Odometry", "tf": "tf2_msgs/TFMessage", "twist": "twist"}


def _listing(types: dict[str, str]) -> str:
    return ", ".join(f"{k} ({v})" for k, v in sorted(types.items())) or "none"


def _connections(reader: AnyReader, topic: str) -> list[Connection]:
    return [c for c in reader.connections if c.topic == topic]


def _messages(reader: AnyReader, topic: str) -> Iterator[tuple[float, Any]]:
    """``(bag time, message)`` of every message on ``topic``, in the bag's order."""
    for connection, bag_ns, raw in reader.messages(connections=_connections(reader, topic)):
        yield bag_ns * 1e-9, reader.deserialize(raw, connection.msgtype)


def _stamp(header: Any) -> float:
    return float(header.stamp.sec + header.stamp.nanosec * 1e-9)


def _odometry_rows(p: Path, reader: AnyReader, topic: str, frames: tuple[str, str]) -> FloatArray:
    """``header t, bag t, x, y, yaw`` of every message."""
    rows = []
    for bag_t, msg in _messages(reader, topic):
        pose = msg.pose.pose
        q = pose.orientation
        rows.append(
            (_stamp(msg.header), bag_t, pose.position.x, pose.position.y, q.x, q.y, q.z, q.w)
        )
    a = np.array(rows, dtype=np.float64).reshape(-1, 8)
    return np.column_stack([a[:, :4], yaw_of_quaternion(*a[:, 4:].T)])


def _twist_rows(p: Path, reader: AnyReader, topic: str, frames: tuple[str, str]) -> FloatArray:
    """``header t, bag t, vx, vy, wz`` of every message (integrated later, once timed)."""
    rows = []
    for bag_t, msg in _messages(reader, topic):
        twist = msg.twist.twist if hasattr(msg.twist, "twist") else msg.twist
        v, w = twist.linear, twist.angular
        rows.append((_stamp(msg.header), bag_t, v.x, v.y, w.z))
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def _tf_rows(p: Path, reader: AnyReader, topic: str, frames: tuple[str, str]) -> FloatArray:
    """``header t, bag t, x, y, yaw`` of the child frame in the parent frame."""
    edges = _tf_edges(reader, topic)
    chain = _chain(p, topic, edges, frames)
    header_t, bag_t, t, q = compose_chain(chain, source=f"{p} topic {topic}")
    yaw = yaw_of_quaternion(q[:, 0], q[:, 1], q[:, 2], q[:, 3])
    return np.column_stack([header_t, bag_t, t[:, 0], t[:, 1], yaw])


def _tf_edges(reader: AnyReader, topic: str) -> dict[tuple[str, str], Transforms]:
    """Every parent -> child edge of ``topic`` and ``/tf_static``, with its transforms."""
    rows: dict[tuple[str, str, bool], list[tuple[float, ...]]] = {}
    sources = [(topic, False)]
    if topic != TF_STATIC and any(c.topic == TF_STATIC for c in reader.connections):
        sources.append((TF_STATIC, True))
    for name, static in sources:
        for bag_t, msg in _messages(reader, name):
            for tf in msg.transforms:
                key = (tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/"), static)
                v, q = tf.transform.translation, tf.transform.rotation
                row = (_stamp(tf.header), bag_t, v.x, v.y, v.z, q.x, q.y, q.z, q.w)
                rows.setdefault(key, []).append(row)
    edges = {}
    for (parent, child, static), values in rows.items():
        a = np.array(values, dtype=np.float64)
        edges[(parent, child)] = Transforms(a[:, 0], a[:, 1], a[:, 2:5], a[:, 5:9], static)
    return edges


def _chain(
    p: Path, topic: str, edges: dict[tuple[str, str], Transforms], frames: tuple[str, str]
) -> list[tuple[str, str, Transforms]]:
    """The edges from the parent frame down to the child frame (tf is a tree)."""
    parent, child = (f.lstrip("/") for f in frames)
    up = {c: p_ for p_, c in edges}
    chain: list[tuple[str, str, Transforms]] = []
    frame = child
    while frame != parent and frame in up and len(chain) <= len(up):
        chain.append((up[frame], frame, edges[(up[frame], frame)]))
        frame = up[frame]
    if frame != parent:
        known = ", ".join(f"{a} -> {b}" for a, b in sorted(edges)) or "none"
        raise OdometryError(
            f"{p} topic {topic}: no transforms from {parent} to {child}; its transforms "
            f"are {known}; name the frames to read (parent, child)"
        )
    return chain[::-1]


_READERS = {"odometry": _odometry_rows, "tf": _tf_rows, "twist": _twist_rows}


def _poses(p: Path, topic: str, kind: str, rows: FloatArray, max_jitter_s: float) -> Poses:
    source = f"{p} topic {topic}"
    if rows.shape[0] < 2:
        raise OdometryError(f"{source}: expected at least 2 messages, got {rows.shape[0]}")
    stamps = _timed(rows[:, 0], rows[:, 1], source)
    t = repair_jitter(
        stamps, source=source, where=lambda i: f"message {i + 1}", max_jitter_s=max_jitter_s
    )
    if kind == "twist":
        x, y, theta = integrate_twist(t, rows[:, 2], rows[:, 3], rows[:, 4])
        return Poses(t, x, y, theta)
    return Poses(t, rows[:, 2], rows[:, 3], rows[:, 4])


def _timed(header_t: FloatArray, bag_t: FloatArray, source: str) -> FloatArray:
    """Header stamps, with those of 0 timed by the bag's record time (module docstring)."""
    unset = header_t == 0
    if not unset.any():
        return header_t
    bad = np.flatnonzero(unset & (bag_t <= 0))
    if bad.size:
        raise OdometryError(
            f"{source} message {bad[0] + 1}: header stamp is 0 (unset) and so is the bag's "
            "record time; expected the time the odometry was measured"
        )
    offset = float(np.median(header_t[~unset] - bag_t[~unset])) if (~unset).any() else 0.0
    t: FloatArray = header_t.copy()
    t[unset] = bag_t[unset] + offset
    logger.warning(
        "%s: %d message%s with header stamp 0 timed by the bag's record time%s",
        source,
        int(unset.sum()),
        "" if unset.sum() == 1 else "s",
        f" {offset:+.3f} s (the median difference of the others)" if offset else "",
    )
    return t
