"""The same log as Odometry, as /tf and as TwistStamped: one snapped path.

The bundled demo log (20 Hz, the office floor) is dead-reckoned and written, with
rosbags' own writer, into ROS 2 bags that carry it in one way each: ``nav_msgs/Odometry``
on ``/odom``; only ``/tf`` (``odom -> base_footprint``, moving) with ``/tf_static``
(``base_footprint -> base_link``, 0.1 m up); only ``geometry_msgs/TwistStamped``
(the velocity over each sample's interval).  Each is snapped through the command line.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from hallsnap import OdometryError
from hallsnap.cli import main
from hallsnap.io import read_odometry_csv, read_path_csv, read_poses_rosbag

pytest.importorskip("rosbags")

from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

TYPES = get_typestore(Stores.ROS2_HUMBLE)
T0 = 1_700_000_000.0
DATA = resources.files("hallsnap") / "data"


def demo_poses() -> tuple[np.ndarray, ...]:
    with resources.as_file(DATA / "demo_odometry.csv") as p:
        odo = read_odometry_csv(p)
    x, y, theta = odo.dead_reckon(0.0, 0.0, 0.0)
    return odo.t + T0, x, y, theta, odo.dm, odo.dr


def msg(name: str, **fields: object) -> object:
    return TYPES.types[name](**fields)


def header(t: float, frame: str) -> object:
    sec = int(t)
    stamp = msg("builtin_interfaces/msg/Time", sec=sec, nanosec=round((t - sec) * 1e9))
    return msg("std_msgs/msg/Header", stamp=stamp, frame_id=frame)


def vector(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> object:
    return msg("geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def yaw_quaternion(yaw: float) -> object:
    return msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2))


def odometry(t: float, x: float, y: float, yaw: float) -> object:
    pose = msg(
        "geometry_msgs/msg/Pose",
        position=msg("geometry_msgs/msg/Point", x=x, y=y, z=0.0),
        orientation=yaw_quaternion(yaw),
    )
    twist = msg("geometry_msgs/msg/Twist", linear=vector(), angular=vector())
    return msg(
        "nav_msgs/msg/Odometry",
        header=header(t, "odom"),
        child_frame_id="base_link",
        pose=msg("geometry_msgs/msg/PoseWithCovariance", pose=pose, covariance=np.zeros(36)),
        twist=msg("geometry_msgs/msg/TwistWithCovariance", twist=twist, covariance=np.zeros(36)),
    )


def transform(t: float, parent: str, child: str, xyz: tuple[float, ...], yaw: float) -> object:
    tf = msg("geometry_msgs/msg/Transform", translation=vector(*xyz), rotation=yaw_quaternion(yaw))
    return msg(
        "geometry_msgs/msg/TransformStamped",
        header=header(t, parent),
        child_frame_id=child,
        transform=tf,
    )


def write(path: Path, topics: dict[str, tuple[str, list[tuple[float, object]]]]) -> Path:
    """A ROS 2 bag (sqlite3) with ``topic: (type, [(record time, message)])``."""
    with Writer(path, version=8) as writer:
        for topic, (kind, messages) in topics.items():
            conn = writer.add_connection(topic, kind, typestore=TYPES)
            for t, m in messages:
                writer.write(conn, int(t * 1e9), TYPES.serialize_cdr(m, kind))
    return path


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("bags")
    t, x, y, theta, dm, dr = demo_poses()
    late = t + 0.004  # recorded a little after it was measured
    odom = [(r, odometry(*row)) for r, *row in zip(late, t, x, y, theta, strict=True)]
    moving = [
        (
            r,
            msg(
                "tf2_msgs/msg/TFMessage",
                transforms=[transform(s, "odom", "base_footprint", (a, b, 0.0), c)],
            ),
        )
        for r, s, a, b, c in zip(late, t, x, y, theta, strict=True)
    ]
    up = transform(t[0], "base_footprint", "base_link", (0.0, 0.0, 0.1), 0.0)
    static = [(late[0], msg("tf2_msgs/msg/TFMessage", transforms=[up]))]
    dt = np.diff(t, prepend=t[0] - 0.05)
    twists = [
        (
            r,
            msg(
                "geometry_msgs/msg/TwistStamped",
                header=header(s, "base_link"),
                twist=msg(
                    "geometry_msgs/msg/Twist", linear=vector(m / d), angular=vector(z=w / d)
                ),
            ),
        )
        for r, s, m, w, d in zip(late, t, dm, dr, dt, strict=True)
    ]
    return {
        "odometry": write(folder / "odometry", {"/odom": ("nav_msgs/msg/Odometry", odom)}),
        "tf": write(
            folder / "tf",
            {
                "/tf": ("tf2_msgs/msg/TFMessage", moving),
                "/tf_static": ("tf2_msgs/msg/TFMessage", static),
            },
        ),
        "twist": write(folder / "twist", {"/vel": ("geometry_msgs/msg/TwistStamped", twists)}),
    }


def snap(bag: Path, out: Path, *options: str) -> tuple[list[str], np.ndarray]:
    with resources.as_file(DATA / "office.json") as office:
        argv = ["snap", str(office), str(bag), "--start", "R0C0", "--heading", "0"]
        assert main([*argv, *options, "--no-plot", "--out", str(out)]) == 0
    route = json.loads((out / "summary.json").read_text())["intersections"]
    _, x, y, _ = read_path_csv(out / "path.csv")
    return route, np.column_stack([x, y])


def test_tf_and_twist_bags_snap_to_the_path_of_the_odometry_bag(
    bags: dict[str, Path], tmp_path: Path
) -> None:
    truth = json.loads((DATA / "demo_truth.json").read_text())["intersections"]
    route, xy = snap(bags["odometry"], tmp_path / "odometry")
    assert route == truth
    tf_route, tf_xy = snap(bags["tf"], tmp_path / "tf", "--tf-frames", "odom,base_link")
    assert tf_route == route
    np.testing.assert_allclose(tf_xy, xy, atol=1e-4)  # the same poses, through the tree
    twist_route, twist_xy = snap(bags["twist"], tmp_path / "twist")
    assert twist_route == route
    # integrated by the trapezoidal rule from velocities measured over each sample's
    # interval: half a sample behind, so within one sample's travel (measured: 5 cm)
    gap = np.hypot(*(twist_xy - xy).T)
    assert gap.max() < np.abs(demo_poses()[4]).max()


def test_the_tf_chain_is_composed_in_three_dimensions(bags: dict[str, Path]) -> None:
    t, x, y, theta, *_ = demo_poses()
    poses = read_poses_rosbag(bags["tf"])  # /tf by default, odom -> base_link
    np.testing.assert_allclose(poses.t, t, atol=1e-6)
    np.testing.assert_allclose(poses.x, x, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (poses.theta - theta))), 0, atol=1e-9)
    footprint = read_poses_rosbag(bags["tf"], frames=("odom", "base_footprint"))
    np.testing.assert_allclose(footprint.y, y, atol=1e-9)


@pytest.mark.parametrize(
    ("frames", "message"),
    [
        (
            ("map", "base_link"),
            r"no transforms from map to base_link; its transforms are "
            r"base_footprint -> base_link, odom -> base_footprint",
        ),
        (("base_footprint", "base_link"), r"base_footprint -> base_link is static"),
    ],
)
def test_frames_not_joined_or_not_moving_are_refused(
    bags: dict[str, Path], frames: tuple[str, str], message: str
) -> None:
    with pytest.raises(OdometryError, match=message):
        read_poses_rosbag(bags["tf"], frames=frames)


def test_frames_name_a_transform_of_tf_only(bags: dict[str, Path]) -> None:
    with pytest.raises(OdometryError, match=r"frames name a transform of /tf; this topic is"):
        read_poses_rosbag(bags["odometry"], topic="/odom", frames=("odom", "base_link"))
