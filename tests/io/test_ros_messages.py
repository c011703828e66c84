"""Transforms composed along a tf chain, against scipy's rotations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hallsnap.io.ros_messages import Transforms, compose_chain, quaternion_multiply, rotate


def yaw(angle: np.ndarray | float) -> np.ndarray:
    return Rotation.from_euler("z", np.atleast_1d(angle)[:, None]).as_quat()  # x, y, z, w


def edge(translation: np.ndarray, rotation: np.ndarray, *, static: bool) -> Transforms:
    translation, rotation = np.atleast_2d(translation), np.atleast_2d(rotation)
    t = np.arange(translation.shape[0], dtype=np.float64)
    return Transforms(t, t, translation, rotation, static)


def test_products_and_rotations_are_scipys() -> None:
    rng = np.random.default_rng(0)
    a, b = Rotation.random(50, random_state=rng), Rotation.random(50, random_state=rng)
    v = rng.normal(size=(50, 3))
    np.testing.assert_allclose(
        Rotation.from_quat(quaternion_multiply(a.as_quat(), b.as_quat())).as_matrix(),
        (a * b).as_matrix(),
        atol=1e-12,
    )
    np.testing.assert_allclose(rotate(a.as_quat(), v), a.apply(v), atol=1e-12)


def turned(angle: np.ndarray, xy: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])


def test_fixed_transforms_either_side_of_the_moving_one_compose_in_order() -> None:
    # map -> odom fixed, a quarter turn; odom -> base_footprint moving; base_footprint ->
    # base_link fixed, forward, left and up, rolled and turned; base_link -> sensor fixed,
    # up (so that where it is depends on the roll before it)
    rng = np.random.default_rng(1)
    heading = np.array([0.0, 0.7, -2.0])
    moving = np.column_stack([rng.normal(size=(3, 2)), np.zeros(3)])
    roll, mount = 0.3, 0.5
    chain = [
        ("map", "odom", edge(np.array([5.0, 2.0, 0.0]), yaw(np.pi / 2), static=True)),
        ("odom", "base_footprint", edge(moving, yaw(heading), static=False)),
        (
            "base_footprint",
            "base_link",
            edge(
                np.array([0.3, 0.1, 0.2]),
                Rotation.from_euler("xz", [roll, mount]).as_quat(),
                static=True,
            ),
        ),
        ("base_link", "sensor", edge(np.array([0.0, 0.0, 0.5]), yaw(0.0), static=True)),
    ]
    _, _, t, q = compose_chain(chain, source="test")
    link = moving[:, :2] + turned(heading, np.tile([0.3, 0.1], (3, 1)))
    total = np.pi / 2 + heading + mount  # the sensor's heading in the map
    up = turned(total, np.tile([0.0, -0.5 * np.sin(roll)], (3, 1)))  # 0.5 m up, rolled
    np.testing.assert_allclose(
        t[:, :2], np.array([5.0, 2.0]) + turned(np.pi / 2, link) + up, atol=1e-12
    )
    np.testing.assert_allclose(t[:, 2], 0.2 + 0.5 * np.cos(roll), atol=1e-12)
    expected = Rotation.from_euler("z", total[:, None]) * Rotation.from_euler("x", roll)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), expected.as_matrix(), atol=1e-12)
