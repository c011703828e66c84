"""ROS bags written here with rosbags' own writers, then read back."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np
import pytest

from hallsnap import InputFileError, OdometryError
from hallsnap.errors import MissingExtraError
from hallsnap.io import read_odometry_rosbag, read_poses_rosbag

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

ODOMETRY = "nav_msgs/msg/Odometry"
T0 = 1_700_000_000.0
Sample = tuple[float, float, float, float]  # t, x, y, yaw


def samples(n: int = 20) -> list[Sample]:
    return [(T0 + 0.1 * i, 0.5 * i, 0.1 * i**0.5, 0.05 * i - 0.4) for i in range(n)]


def message(store: Stores, t: float, x: float, y: float, yaw: float) -> object:
    types = get_typestore(store).types
    header_fields = dict(get_typestore(store).fielddefs["std_msgs/msg/Header"][1])
    sec = int(t)
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    seq = {"seq": 0} if "seq" in header_fields else {}
    vector = types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)
        ),
    )
    return types[ODOMETRY](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id="odom", **seq),
        child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](linear=vector, angular=vector),
            covariance=np.zeros(36),
        ),
    )


def write_bag(
    path: Path,
    kind: str,
    topics: dict[str, list[Sample]],
    *,
    extra: tuple[str, ...] = (),
    receive_t0: float = T0,
) -> Path:
    """A bag of ``kind`` ("ros1", "sqlite3", "mcap") with odometry on ``topics``.

    ``extra`` topics carry a std_msgs/msg/String each.
    """
    store = Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE
    typestore = get_typestore(store)
    if kind == "ros1":
        writer: Writer1 | Writer2 = Writer1(path)
        serialize = typestore.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
        serialize = typestore.serialize_cdr
    with writer:
        for topic, rows in topics.items():
            conn = writer.add_connection(topic, ODOMETRY, typestore=typestore)
            for i, (t, x, y, yaw) in enumerate(rows):
                data = serialize(message(store, t, x, y, yaw), ODOMETRY)
                writer.write(conn, int((receive_t0 + i) * 1e9), data)  # receive time differs
        for topic in extra:
            conn = writer.add_connection(topic, "std_msgs/msg/String", typestore=typestore)
            text = typestore.types["std_msgs/msg/String"](data="hello")
            writer.write(conn, int(T0 * 1e9), serialize(text, "std_msgs/msg/String"))
    return path


def suffix(kind: str) -> str:
    return ".bag" if kind == "ros1" else ""


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
def test_round_trip(tmp_path: Path, kind: str) -> None:
    rows = samples()
    bag = write_bag(tmp_path / f"run{suffix(kind)}", kind, {"/odom": rows})
    poses = read_poses_rosbag(bag, topic="/odom")
    t, x, y, yaw = np.array(rows).T
    np.testing.assert_allclose(poses.t, t, atol=1e-6, rtol=0)  # header stamps
    np.testing.assert_allclose(poses.x, x, atol=1e-12)
    np.testing.assert_allclose(poses.y, y, atol=1e-12)
    np.testing.assert_allclose(poses.theta, yaw, atol=1e-12)


@pytest.mark.parametrize("kind", ["sqlite3", "mcap"])
def test_a_ros2_bag_is_read_by_folder_metadata_or_storage_file(tmp_path: Path, kind: str) -> None:
    bag = write_bag(tmp_path / "run", kind, {"/odom": samples()})
    storage = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    for path in (bag, bag / "metadata.yaml", storage):
        assert len(read_poses_rosbag(path)) == 20


def test_odometry_is_the_increments(tmp_path: Path) -> None:
    rows = [(T0, 0.0, 0.0, 0.0), (T0 + 1, 1.0, 0.0, 0.0), (T0 + 2, 1.0, 1.0, np.pi / 2)]
    odo = read_odometry_rosbag(write_bag(tmp_path / "b.bag", "ros1", {"/odom": rows}))
    np.testing.assert_allclose(odo.dm, [0.0, 1.0, np.sqrt(0.5)], atol=1e-9)
    np.testing.assert_allclose(odo.dr, [0.0, 0.0, np.pi / 2], atol=1e-9)


def test_the_topic_is_chosen(tmp_path: Path) -> None:
    wheel, fused = samples(), [(t, -x, y, a) for t, x, y, a in samples()]
    bag = write_bag(tmp_path / "two", "sqlite3", {"/wheel/odom": wheel, "/fused": fused})
    assert read_poses_rosbag(bag, topic="/fused").x[1] == -0.5
    with pytest.raises(
        OdometryError, match=r"expected one nav_msgs/Odometry topic, found several \(/fused, "
    ):
        read_poses_rosbag(bag)


def test_unknown_and_wrong_topics(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": samples()}, extra=("/chatter",))
    with pytest.raises(
        OdometryError, match=r"topic /imu: not in the bag; its topics are /chatter"
    ):
        read_poses_rosbag(bag, topic="/imu")
    with pytest.raises(
        OdometryError,
        match=r"topic /chatter: expected nav_msgs/Odometry, tf2_msgs/TFMessage \(/tf\) or "
        r"geometry_msgs/TwistStamped messages, got std_msgs/msg/String",
    ):
        read_poses_rosbag(bag, topic="/chatter")


def test_a_bag_without_odometry(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b.bag", "ros1", {}, extra=("/chatter",))
    with pytest.raises(
        OdometryError,
        match=r"expected a topic of nav_msgs/Odometry, .* found none "
        r"\(/chatter \(std_msgs/msg/String\)\)",
    ):
        read_poses_rosbag(bag)


def test_header_stamp_jitter_is_repaired(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    rows = samples(5)
    rows[2] = (rows[1][0] - 0.05, *rows[2][1:])
    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": rows})
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        poses = read_poses_rosbag(bag)
    assert poses.t[2] == poses.t[1]
    assert "topic /odom: 1 timestamp went backwards" in caplog.text
    assert "the first at message 3" in caplog.text


def test_a_jump_back_and_unset_stamps_are_refused(tmp_path: Path) -> None:
    rows = samples(5)
    rows[3] = (rows[3][0] - 10, *rows[3][1:])
    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": rows})
    with pytest.raises(OdometryError, match=r"topic /odom message 4: time goes back 9\.9 s"):
        read_poses_rosbag(bag)


def test_unset_stamps_are_timed_by_the_bag_where_it_has_a_time(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    # every stamp unset: the bag's record times (T0 + i), a warning
    rows = [(0.0, *r[1:]) for r in samples(3)]
    bag = write_bag(tmp_path / "c.bag", "ros1", {"/odom": rows})
    with caplog.at_level(logging.WARNING, logger="hallsnap"):
        poses = read_poses_rosbag(bag)
    np.testing.assert_allclose(poses.t, [T0, T0 + 1, T0 + 2])
    assert (
        "topic /odom: 3 messages with header stamp 0 timed by the bag's record time" in caplog.text
    )
    # a simulation's first instant: stamps 0, 1, 2, ... s of sim time, recorded on the
    # wall clock at T0 + 0, 1, 2, ...: the 0 stays 0 (the others' offset is -T0)
    rows = [(1.0 * i, *r[1:]) for i, r in enumerate(samples(5))]
    bag = write_bag(tmp_path / "sim", "sqlite3", {"/odom": rows})
    poses = read_poses_rosbag(bag)
    np.testing.assert_allclose(poses.t, [0.0, 1.0, 2.0, 3.0, 4.0], atol=1e-6)
    # neither clock set: refused
    bag = write_bag(tmp_path / "none.bag", "ros1", {"/odom": rows[:3]}, receive_t0=0.0)
    with pytest.raises(
        OdometryError,
        match=r"topic /odom message 1: header stamp is 0 \(unset\) and so is the bag's",
    ):
        read_poses_rosbag(bag)


def test_one_message_is_too_few(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": samples(1)})
    with pytest.raises(OdometryError, match=r"topic /odom: expected at least 2 messages, got 1"):
        read_poses_rosbag(bag)


@pytest.mark.parametrize("name", ["junk.bag", "junk.db3", "junk.mcap", "junk.txt"])
def test_not_a_bag(tmp_path: Path, name: str) -> None:
    p = tmp_path / name
    p.write_text("not a bag at all\n")
    with pytest.raises(InputFileError, match=rf"{name}: cannot read as a ROS bag"):
        read_poses_rosbag(p)


def test_missing_bag_and_folder_without_metadata(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match=r"gone\.bag: ROS bag not found"):
        read_poses_rosbag(tmp_path / "gone.bag")
    with pytest.raises(
        InputFileError, match=r"expected a ROS 2 bag folder \(with metadata\.yaml\)"
    ):
        read_poses_rosbag(tmp_path)


def test_missing_extra_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = write_bag(tmp_path / "b.bag", "ros1", {"/odom": samples()})
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'hallsnap\[ros\]'"):
        read_poses_rosbag(bag)
