"""A map pose for every odometry sample of a decoded walk.

On the map, a piece's samples are spread along the cells it was walked over in proportion
to how far the odometry had moved within the piece, facing the hallway.  Off the map, they
follow the dead reckoning from where the device left, turned into the map by the walk's
heading offset; a stretch off the map is bent (in proportion to its travel) to end where
the device came back.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hallsnap.geometry import wrap_angle
from hallsnap.odometry import Odometry
from prototype_decoder.lattice import Lattice
from prototype_decoder.pieces import Pieces
from prototype_decoder.viterbi import Decoded

__all__ = ["place"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def place(
    lat: Lattice, odometry: Odometry, pieces: Pieces, walk: Decoded, motion_scale: float = 1.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``x, y, theta`` for every sample of ``odometry`` (the log ``pieces`` was cut from)."""
    n = len(odometry)
    x, y, th = np.zeros(n), np.zeros(n), np.zeros(n)
    _, _, dr_theta = odometry.dead_reckon(0.0, 0.0, 0.0)
    moved = np.cumsum(odometry.dm)
    for j in range(len(pieces)):
        a, b = int(pieces.i_start[j]), int(pieces.i_end[j])
        if b <= a:
            continue
        if walk.on_map[j]:
            _on_map(lat, odometry, pieces, walk, j, moved, x, y, th)
        else:
            _off_map(odometry, walk, j, a, b, dr_theta, motion_scale, x, y, th)
    _bend(pieces, walk, odometry, x, y)
    return x, y, th


def _chain(lat: Lattice, s_from: int, s_to: int, forward: bool) -> IntArray:
    step = lat.fwd if forward else lat.bwd
    out = [s_from]
    s = s_from
    guard = 0
    while s != s_to and s >= 0 and guard < 100_000:
        s = int(step[s])
        out.append(s)
        guard += 1
    if s != s_to:
        return np.array([s_from, s_to])
    return np.array(out)


def _on_map(
    lat: Lattice,
    odometry: Odometry,
    pieces: Pieces,
    walk: Decoded,
    j: int,
    moved: FloatArray,
    x: FloatArray,
    y: FloatArray,
    th: FloatArray,
) -> None:
    a, b = int(pieces.i_start[j]), int(pieces.i_end[j])
    forward = pieces.length_m[j] >= 0
    chain = _chain(lat, int(walk.state_from[j]), int(walk.state_to[j]), forward)
    pxy = lat.position_xy_m[lat.position[chain]]
    seg = np.hypot(*np.diff(pxy, axis=0).T)
    along = np.r_[0.0, np.cumsum(seg)]
    total = along[-1]
    base = moved[a - 1] if a > 0 else 0.0
    prog = np.abs(moved[a:b] - base)
    span = abs(pieces.length_m[j])
    frac = np.clip(prog / span, 0.0, 1.0) if span > 1e-9 else np.ones(b - a)
    dist = frac * total
    x[a:b] = np.interp(dist, along, pxy[:, 0])
    y[a:b] = np.interp(dist, along, pxy[:, 1])
    facing = lat.facing_rad[chain]
    k = np.clip(np.searchsorted(along, dist, side="right") - 1, 0, chain.size - 1)
    th[a:b] = facing[k]


def _off_map(
    odometry: Odometry,
    walk: Decoded,
    j: int,
    a: int,
    b: int,
    dr_theta: FloatArray,
    motion_scale: float,
    x: FloatArray,
    y: FloatArray,
    th: FloatArray,
) -> None:
    delta = walk.offset_rad[j]
    heading = dr_theta[a:b] - delta
    mid = heading - odometry.dr[a:b] / 2
    step = odometry.dm[a:b] * motion_scale
    x0, y0 = walk.xy_from_m[j]
    x[a:b] = x0 + np.cumsum(step * np.cos(mid))
    y[a:b] = y0 + np.cumsum(step * np.sin(mid))
    th[a:b] = wrap_angle(heading)


def _bend(pieces: Pieces, walk: Decoded, odometry: Odometry, x: FloatArray, y: FloatArray) -> None:
    """Bend every stretch off the map to end where the next piece on the map starts."""
    k = len(pieces)
    j = 0
    travel = np.cumsum(np.abs(odometry.dm))
    while j < k:
        if walk.on_map[j]:
            j += 1
            continue
        first = j
        while j < k and not walk.on_map[j]:
            j += 1
        last = j - 1
        a, b = int(pieces.i_start[first]), int(pieces.i_end[last])
        if j >= k or b <= a:
            continue  # the log ends off the map: nothing to bend to
        target = walk.xy_from_m[j]
        miss = target - np.array([x[b - 1], y[b - 1]])
        t0 = travel[a - 1] if a > 0 else 0.0
        span = travel[b - 1] - t0
        frac = (travel[a:b] - t0) / span if span > 1e-9 else np.ones(b - a)
        x[a:b] += frac * miss[0]
        y[a:b] += frac * miss[1]
