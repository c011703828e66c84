"""A snapped path as a ROS bag: ``nav_msgs/Path`` and a ``geometry_msgs/PoseStamped`` per sample.

:func:`write_path_bag` writes, in the ``map`` frame (hallsnap's map frame):

- on ``/hallsnap/pose``, one ``geometry_msgs/PoseStamped`` per odometry sample with a
  position, stamped and recorded at the sample's time (the heading as a rotation about
  +z, z = 0), for ``rviz``, ``rosbag play`` or a bag-reading evaluation;
- on ``/hallsnap/path``, one ``nav_msgs/Path`` of all of them, stamped and recorded at the
  last sample's time.

ROS 1 writes a ``.bag`` file; ROS 2 a single MCAP file (``.mcap``: ``ros2 bag play``,
Foxglove and rosbags open it as it is), both with the ``rosbags`` writers (the ``ros``
extra).  The messages themselves are laid out with numpy, in the byte layout rosbags'
serializers give (ROS 1 and CDR; the tests compare them byte for byte): a day's log has
millions of samples, and building a message object per sample would take a minute.
Samples without a position (NaN) are left out.  ROS time cannot be negative: a path
that starts before t = 0 is refused.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import HallsnapError, MissingExtraError
from hallsnap.path import SnappedPath

__all__ = ["PATH_TOPIC", "POSE_TOPIC", "pose_messages", "write_path_bag"]

PATH_TOPIC = "/hallsnap/path"
POSE_TOPIC = "/hallsnap/pose"
FRAME = "map"
POSE = "geometry_msgs/msg/PoseStamped"
PATH = "nav_msgs/msg/Path"
MISSING = "writing ROS bags needs the rosbags package: pip install 'hallsnap[ros]'"
CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little-endian


def write_path_bag(
    path: str | os.PathLike[str], snapped: SnappedPath, *, ros: int = 2, frame_id: str = FRAME
) -> None:
    """Write the path as a ROS 1 ``.bag`` (``ros=1``) or a ROS 2 ``.mcap`` file (``ros=2``).

    The bag is written under a temporary name beside ``path`` and renamed to it when
    whole, replacing what was there; if anything fails, ``path`` is left as it was.

    Raises
    ------
    MissingExtraError
        rosbags is not installed.
    HallsnapError
        ``ros`` not 1 or 2, no sample with a position, or a time before 0.
    """
    if ros not in (1, 2):
        raise HallsnapError(f"ROS version: expected 1 or 2, got {ros}")
    if not frame_id:
        raise HallsnapError("ROS bag: expected a frame id, got an empty one")
    t, poses = pose_messages(snapped, ros=ros, frame_id=frame_id)
    whole = _path_message(poses, ros=ros, frame_id=frame_id, stamp=float(t[-1]))
    stamps = _nanoseconds(t)
    target = Path(path)
    writer = _write_ros1 if ros == 1 else _write_ros2
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=f".{target.name}.") as work:
        writer(Path(work), stamps, poses, whole).replace(target)


def pose_messages(
    snapped: SnappedPath, *, ros: int, frame_id: str = FRAME
) -> tuple[NDArray[np.float64], NDArray[np.void]]:
    """The samples' times and their ``PoseStamped`` messages, serialized, one row each.

    Returns
    -------
    t : ndarray, shape (k,)
        The times of the samples with a position.
    messages : ndarray of void, shape (k,)
        Each row the bytes of one message (ROS 1, or CDR with its 4-byte header).
    """
    t, x, y, theta = (
        np.asarray(a, dtype=np.float64) for a in (snapped.t, snapped.x, snapped.y, snapped.theta)
    )
    keep = np.isfinite(t) & np.isfinite(x) & np.isfinite(y) & np.isfinite(theta)
    if not keep.any():
        raise HallsnapError("ROS bag: no sample of the path has a position")
    t, x, y, theta = t[keep], x[keep], y[keep], theta[keep]
    if t[0] < 0:
        raise HallsnapError(
            f"ROS bag: the path starts at t = {t[0]:g} s; ROS time cannot be negative "
            "(shift the log's clock)"
        )
    pose = np.column_stack([x, y, np.zeros_like(x), *_yaw_quaternion(theta)])
    return t, _records(t, pose, ros=ros, frame_id=frame_id)


def _yaw_quaternion(theta: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    zero = np.zeros_like(theta)
    return [zero, zero, np.sin(theta / 2), np.cos(theta / 2)]


def _stamp(t: NDArray[np.float64]) -> tuple[NDArray[np.uint32], NDArray[np.uint32]]:
    ns = _nanoseconds(t)
    return (ns // 1_000_000_000).astype(np.uint32), (ns % 1_000_000_000).astype(np.uint32)


def _nanoseconds(t: NDArray[np.float64]) -> NDArray[np.int64]:
    whole = np.floor(t)
    return whole.astype(np.int64) * 1_000_000_000 + np.rint((t - whole) * 1e9).astype(np.int64)


def _records(
    t: NDArray[np.float64], pose: NDArray[np.float64], *, ros: int, frame_id: str
) -> NDArray[np.void]:
    """``PoseStamped`` messages as rows of a record array (ROS 1 or CDR layout)."""
    sec, nsec = _stamp(t)
    name = frame_id.encode()
    fields: list[tuple[Any, ...]]
    if ros == 1:  # seq, stamp, frame_id (length, bytes), pose: packed, no padding
        fields = [("seq", "<u4"), ("sec", "<u4"), ("nsec", "<u4"), ("len", "<u4")]
        fields += [("frame", f"S{len(name)}"), ("pose", "<f8", (7,))]
        rec = np.zeros(t.size, dtype=np.dtype(fields))
        rec["seq"] = np.arange(t.size)
        rec["len"] = len(name)
    else:  # CDR: encapsulation, stamp, frame_id (length with NUL, bytes, NUL), pose at 8
        text = len(name) + 1
        pad = -(8 + 4 + text) % 8
        fields = [("cdr", "S4"), ("sec", "<i4"), ("nsec", "<u4"), ("len", "<u4")]
        fields += [("frame", f"V{text + pad}"), ("pose", "<f8", (7,))]
        rec = np.zeros(t.size, dtype=np.dtype(fields))
        rec["cdr"] = CDR_HEADER
        rec["len"] = text
    rec["sec"], rec["nsec"] = sec, nsec
    frame = rec.dtype["frame"]
    rec["frame"] = np.frombuffer(name.ljust(frame.itemsize, b"\0"), dtype=frame)[0]
    rec["pose"] = pose
    return rec.view(np.dtype((np.void, rec.dtype.itemsize)))


def _path_message(poses: NDArray[np.void], *, ros: int, frame_id: str, stamp: float) -> bytes:
    """``nav_msgs/Path``: a header, the count, then the poses (each a PoseStamped as above)."""
    sec, nsec = (int(v[0]) for v in _stamp(np.array([stamp])))
    name = frame_id.encode()
    count = bytes(np.uint32(poses.size).tobytes())
    if ros == 1:
        head = bytes(np.array([0, sec, nsec, len(name)], dtype="<u4").tobytes()) + name
        return head + count + bytes(poses.tobytes())
    text = len(name) + 1
    head = CDR_HEADER + np.array([sec, nsec, text], dtype="<u4").tobytes() + name + b"\0"
    head += b"\0" * (-(len(head) - 4) % 4) + count
    elements = poses.view(np.uint8).reshape(poses.size, -1)[:, 4:]  # without encapsulation
    return bytes(head + _cdr_sequence(elements, len(head) - 4, 12 + text))


def _cdr_sequence(elements: NDArray[np.uint8], at: int, header: int) -> bytes:
    """CDR elements placed from offset ``at``: each pose 8-aligned.

    A message on its own starts aligned, so its pose follows its header after ``own``
    padding bytes; in a sequence the first element starts at ``at`` and needs ``first``;
    after it every element starts aligned again and is laid out as on its own.
    """
    own, first = -header % 8, -(at + header) % 8
    row = elements[0]
    lead = bytes(row[:header].tobytes()) + b"\0" * first + bytes(row[header + own :].tobytes())
    return lead + bytes(elements[1:].tobytes())


def _rosbags() -> Any:
    try:
        import rosbags.rosbag1
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    return rosbags


def _write_ros1(
    work: Path, stamps: NDArray[np.int64], poses: NDArray[np.void], whole: bytes
) -> Path:
    """Write the ``.bag`` in the folder ``work``; return it."""
    rosbags = _rosbags()
    store = rosbags.typesys.get_typestore(rosbags.typesys.Stores.ROS1_NOETIC)
    bag = work / "path.bag"
    with rosbags.rosbag1.Writer(bag) as writer:
        _write_all(writer, store, stamps, poses, whole)
    return bag


def _write_ros2(
    work: Path, stamps: NDArray[np.int64], poses: NDArray[np.void], whole: bytes
) -> Path:
    """Write a ROS 2 bag in the folder ``work``; return its one storage file (MCAP)."""
    rosbags = _rosbags()
    store = rosbags.typesys.get_typestore(rosbags.typesys.Stores.ROS2_HUMBLE)
    plugin = rosbags.rosbag2.StoragePlugin.MCAP
    folder = work / "path"
    with rosbags.rosbag2.Writer(folder, version=8, storage_plugin=plugin) as writer:
        _write_all(writer, store, stamps, poses, whole)
    (storage,) = folder.glob("*.mcap")
    return storage


def _write_all(
    writer: Any, store: Any, stamps: NDArray[np.int64], poses: NDArray[np.void], whole: bytes
) -> None:
    pose = writer.add_connection(POSE_TOPIC, POSE, typestore=store)
    path = writer.add_connection(PATH_TOPIC, PATH, typestore=store)
    for ns, message in zip(stamps.tolist(), poses, strict=True):
        writer.write(pose, ns, message.tobytes())
    writer.write(path, int(stamps[-1]), whole)
