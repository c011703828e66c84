"""Poses from the ROS messages that carry motion: transforms (``/tf``) and velocities.

- :func:`compose_chain`: the pose of a child frame in a parent frame (``odom`` ->
  ``base_link``) from the transforms of ``/tf`` and ``/tf_static``, composed along the
  tree between them (``odom`` -> ``base_footprint`` -> ``base_link``: one moving
  transform and fixed ones), in 3-D, then taken to the plane (x, y and the yaw).
- :func:`integrate_twist`: the poses a ``geometry_msgs/TwistStamped`` stream integrates
  to, by the trapezoidal rule: velocities in the body frame (``linear.x`` forward,
  ``linear.y`` to the left, ``angular.z`` counter-clockwise), each turned by the heading
  halfway through its step.

Examples
--------
A robot driving 1 m/s forward while turning 0.1 rad/s, for 2 s:

>>> import numpy as np
>>> t = np.linspace(0.0, 2.0, 201)
>>> x, y, theta = integrate_twist(t, np.ones(201), np.zeros(201), np.full(201, 0.1))
>>> round(float(theta[-1]), 6), round(float(np.hypot(x[-1], y[-1])), 4)  # chord of the arc
(0.2, 1.9967)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import OdometryError

__all__ = ["Transforms", "compose_chain", "integrate_twist", "quaternion_multiply", "rotate"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Transforms:
    """The transforms of one parent -> child edge of the tf tree, in the bag's order.

    Attributes
    ----------
    header_t, bag_t : ndarray, shape (k,)
        Header stamps and the bag's record times (s).
    translation : ndarray, shape (k, 3)
    rotation : ndarray, shape (k, 4)
        Quaternions ``x, y, z, w``.
    static : bool
        From ``/tf_static`` (the latest one holds at all times).
    """

    header_t: FloatArray
    bag_t: FloatArray
    translation: FloatArray
    rotation: FloatArray
    static: bool


def quaternion_multiply(q1: FloatArray, q2: FloatArray) -> FloatArray:
    """Hamilton products of quaternions ``x, y, z, w`` (shapes broadcast, last axis 4)."""
    x1, y1, z1, w1 = np.moveaxis(np.asarray(q1, dtype=np.float64), -1, 0)
    x2, y2, z2, w2 = np.moveaxis(np.asarray(q2, dtype=np.float64), -1, 0)
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        axis=-1,
    )


def rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Vectors ``v`` (last axis 3) rotated by unit quaternions ``q`` (last axis 4)."""
    q = np.asarray(q, dtype=np.float64)
    u, w = q[..., :3], q[..., 3:]
    twice = 2.0 * np.cross(u, v)
    return np.asarray(v + w * twice + np.cross(u, twice), dtype=np.float64)


def compose_chain(
    edges: list[tuple[str, str, Transforms]], *, source: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The pose of the chain's last frame in its first, at every stamp of its moving edge.

    Parameters
    ----------
    edges : list of (parent, child, Transforms)
        The tf edges from the parent frame down to the child frame, in order; exactly one
        of them moving (not static).
    source : str
        What they came from, for messages.

    Returns
    -------
    header_t, bag_t : ndarray, shape (k,)
        The moving edge's stamps.
    translation : ndarray, shape (k, 3)
    rotation : ndarray, shape (k, 4)

    Raises
    ------
    OdometryError
        No moving edge (the pose never changes) or several (name the frames of one).
    """
    moving = [e for e in edges if not e[2].static]
    chain = " -> ".join([edges[0][0], *(c for _, c, _ in edges)])
    if not moving:
        raise OdometryError(f"{source}: {chain} is static (from /tf_static): it never moves")
    if len(moving) > 1:
        names = ", ".join(f"{p} -> {c}" for p, c, _ in moving)
        raise OdometryError(
            f"{source}: {chain} has {len(moving)} moving transforms ({names}); name the "
            "frames of one of them"
        )
    base = moving[0][2]
    t = np.zeros((base.header_t.size, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (base.header_t.size, 1))
    for _, _, e in edges:
        et, eq = (e.translation[-1], e.rotation[-1]) if e.static else (e.translation, e.rotation)
        t = t + rotate(q, np.broadcast_to(et, t.shape))
        q = quaternion_multiply(q, eq)
    return base.header_t, base.bag_t, t, q


def integrate_twist(
    t: FloatArray, vx: FloatArray, vy: FloatArray, wz: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Planar poses from body-frame velocities, by the trapezoidal rule, from the origin.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times (s), never decreasing.
    vx, vy : ndarray, shape (n,)
        Forward and leftward velocity (m/s) in the body frame.
    wz : ndarray, shape (n,)
        Yaw rate (rad/s), counter-clockwise.

    Returns
    -------
    x, y, theta : ndarray, shape (n,)
        Position (m) and heading (rad, not wrapped), starting at 0.
    """
    dt = np.diff(t)
    turn = (wz[:-1] + wz[1:]) / 2 * dt
    theta = np.concatenate([[0.0], np.cumsum(turn)])
    middle = theta[:-1] + turn / 2
    fx, fy = (vx[:-1] + vx[1:]) / 2 * dt, (vy[:-1] + vy[1:]) / 2 * dt
    dx = np.cos(middle) * fx - np.sin(middle) * fy
    dy = np.sin(middle) * fx + np.cos(middle) * fy
    x = np.concatenate([[0.0], np.cumsum(dx)])
    y = np.concatenate([[0.0], np.cumsum(dy)])
    return x, y, theta
