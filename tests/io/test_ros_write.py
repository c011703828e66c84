"""The snapped path as a ROS bag: the bytes rosbags' serializers give, read back by rosbags."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from hallsnap import HallsnapError, SnappedPath
from hallsnap.io.ros_write import PATH_TOPIC, POSE_TOPIC, pose_messages, write_path_bag

pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

STORES = {1: Stores.ROS1_NOETIC, 2: Stores.ROS2_HUMBLE}
typestore = functools.cache(get_typestore)


def path(n: int = 7, t0: float = 12.25) -> SnappedPath:
    t = t0 + 0.05 * np.arange(n)
    x, y = np.linspace(0, 3, n), np.linspace(1, -1, n) ** 2
    theta = np.linspace(-3.0, 3.1, n)
    return SnappedPath(t, x, y, theta, np.column_stack([x, y]), t)


def rosbags_pose(
    store: Stores, seq: int, t: float, x: float, y: float, yaw: float, frame: str
) -> object:
    types = typestore(store).types
    fields = dict(typestore(store).fielddefs["std_msgs/msg/Header"][1])
    sec = int(np.floor(t))
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    head = types["std_msgs/msg/Header"](
        stamp=stamp, frame_id=frame, **({"seq": seq} if "seq" in fields else {})
    )
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)
        ),
    )
    return types["geometry_msgs/msg/PoseStamped"](header=head, pose=pose)


def serialize(store: Stores, message: object, kind: str) -> bytes:
    types = typestore(store)
    how = types.serialize_ros1 if store is Stores.ROS1_NOETIC else types.serialize_cdr
    return bytes(how(message, kind))


@pytest.mark.parametrize("ros", [1, 2])
@pytest.mark.parametrize("frame", ["map", "m", "world", "building_7"])
def test_messages_are_the_bytes_rosbags_serializes(ros: int, frame: str) -> None:
    store, sp = STORES[ros], path()
    t, ours = pose_messages(sp, ros=ros, frame_id=frame)
    theirs = [
        rosbags_pose(store, k, *row, frame)
        for k, row in enumerate(zip(sp.t, sp.x, sp.y, sp.theta, strict=True))
    ]
    for mine, message in zip(ours, theirs, strict=True):
        assert mine.tobytes() == serialize(store, message, "geometry_msgs/msg/PoseStamped")
    from hallsnap.io.ros_write import _path_message

    types = typestore(store).types
    whole = types["nav_msgs/msg/Path"](
        header=rosbags_pose(store, 0, float(t[-1]), 0, 0, 0, frame).header, poses=theirs
    )
    assert _path_message(ours, ros=ros, frame_id=frame, stamp=float(t[-1])) == serialize(
        store, whole, "nav_msgs/msg/Path"
    )


@pytest.mark.parametrize("ros", [1, 2])
def test_the_bag_reads_back_with_rosbags(tmp_path: Path, ros: int) -> None:
    sp = path(50)
    target = tmp_path / ("path.bag" if ros == 1 else "path.mcap")
    target.touch()  # a staged, empty temporary is replaced
    write_path_bag(target, sp, ros=ros)
    with AnyReader([target], default_typestore=get_typestore(Stores.LATEST)) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {
            POSE_TOPIC: "geometry_msgs/msg/PoseStamped",
            PATH_TOPIC: "nav_msgs/msg/Path",
        }
        poses, paths = [], []
        for conn, bag_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            (poses if conn.topic == POSE_TOPIC else paths).append((bag_ns, msg))
    assert len(poses) == 50
    ((last_ns, whole),) = paths
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in poses]
    np.testing.assert_allclose(stamps, sp.t, atol=1e-9)
    assert [ns for ns, _ in poses] == [round(t * 1e9) for t in sp.t]
    assert last_ns == poses[-1][0]
    assert {m.header.frame_id for _, m in poses} == {"map"} == {whole.header.frame_id}
    np.testing.assert_allclose([m.pose.position.x for _, m in poses], sp.x)
    np.testing.assert_allclose([p.pose.position.y for p in whole.poses], sp.y)
    yaw = [2 * np.arctan2(m.pose.orientation.z, m.pose.orientation.w) for _, m in poses]
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.array(yaw) - sp.theta))), 0, atol=1e-12)


def test_samples_without_a_position_are_left_out_and_negative_times_refused() -> None:
    sp = path(5)
    x = sp.x.copy()
    x[2] = np.nan
    gappy = SnappedPath(sp.t, x, sp.y, sp.theta, sp.vertices_xy_m, sp.vertices_t)
    t, _ = pose_messages(gappy, ros=2)
    assert t.tolist() == sp.t[[0, 1, 3, 4]].tolist()
    with pytest.raises(
        HallsnapError, match=r"the path starts at t = -1 s; ROS time cannot be negative"
    ):
        pose_messages(path(3, t0=-1.0), ros=1)
    with pytest.raises(HallsnapError, match="ROS version: expected 1 or 2, got 3"):
        write_path_bag("x.bag", sp, ros=3)
    with pytest.raises(HallsnapError, match="expected a frame id, got an empty one"):
        write_path_bag("x.bag", sp, frame_id="")


def test_snap_writes_both_bags_and_they_read_back(tmp_path: Path) -> None:
    from importlib import resources

    from hallsnap.cli import main
    from hallsnap.io import read_path_csv

    data = resources.files("hallsnap") / "data"
    out = tmp_path / "out"
    with resources.as_file(data) as folder:
        argv = ["snap", str(folder / "office.json"), str(folder / "demo_odometry.csv")]
        argv += ["--start", "R0C0", "--heading", "0", "--no-plot", "--out", str(out)]
        assert main([*argv, "--save-as", "ros1", "--save-as", "ros2"]) == 0
    t, x, y, _ = read_path_csv(out / "path.csv")
    for name in ("path.bag", "path.mcap"):
        with AnyReader([out / name], default_typestore=typestore(Stores.LATEST)) as reader:
            (conn,) = [c for c in reader.connections if c.topic == PATH_TOPIC]
            ((_, _, raw),) = list(reader.messages(connections=[conn]))
            whole = reader.deserialize(raw, conn.msgtype)
        assert len(whole.poses) == t.size
        np.testing.assert_allclose([p.pose.position.x for p in whole.poses], x, atol=1e-4)
        assert whole.poses[-1].pose.position.y == pytest.approx(y[-1], abs=1e-4)


@pytest.mark.parametrize("ros", [1, 2])
def test_a_bag_is_written_whole_or_not_at_all(
    tmp_path: Path, ros: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hallsnap.io.ros_write as ros_write

    target = tmp_path / ("path.bag" if ros == 1 else "path.mcap")
    target.write_bytes(b"an earlier run's bag")
    write_all = ros_write._write_all

    def fail_halfway(writer, store, stamps, poses, whole) -> None:  # type: ignore[no-untyped-def]
        write_all(writer, store, stamps[:3], poses[:3], whole)
        raise OSError("disk full")

    monkeypatch.setattr(ros_write, "_write_all", fail_halfway)
    with pytest.raises(OSError, match="disk full"):
        write_path_bag(target, path(50), ros=ros)
    assert target.read_bytes() == b"an earlier run's bag"  # untouched, not half-written
    assert [p.name for p in tmp_path.iterdir()] == [target.name]  # no temporary left
    monkeypatch.setattr(ros_write, "_write_all", write_all)
    write_path_bag(target, path(50), ros=ros)  # replaced when written whole
    with AnyReader([target], default_typestore=get_typestore(Stores.LATEST)) as reader:
        assert sum(1 for _ in reader.messages()) == 51
    assert [p.name for p in tmp_path.iterdir()] == [target.name]
