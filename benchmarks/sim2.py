"""A second simulator, different in kind from :mod:`hallsnap.simulate`, for issue 17.

:mod:`hallsnap.simulate` (and the robustness study on it) turns on the spot at every
intersection, drives each hallway straight at a speed of its own, and puts the paper's
errors on each *hallway* (motion) and each turn, with the sensor's noise and sway added to
the log only.  This one differs in kind:

- **errors per straight run**: a run through several collinear hallways (and through the
  doors on them) is logged with *one* motion scale error, ``eta ~ U(-run_scale,
  run_scale)``; every turn of more than ``RUN_BREAK_RAD`` ends a run and gets its own
  rotation error, ``eps ~ U(-turn_rad, turn_rad)``, spread over the turn's samples;
- **turns as arcs**: at a corner the device follows a circular arc tangent to both legs
  (a radius drawn per corner, smaller where the legs are short), so a turn is spread over
  time and travel and cuts the corner; only a U-turn (at a dead end) turns on the spot,
  slowly;
- **stops** in the middle of straight legs;
- **wobble**: the device itself weaves while driving (its true heading oscillates and its
  position follows), rather than the log alone swaying;
- **pedestrian** mode: a step log at about 2 Hz, each sample one stride (``STRIDE_M``,
  0.7 m), the stride estimate with per-step noise and a slow drift (an Ornstein-Uhlenbeck
  process in its log), a gait sway of the heading that alternates from step to step,
  and no samples while the walker stands still;
- **rooms**: a walk may leave a hallway through a doorway into a rectangular room beside
  it, wander to a few points in it and come back by the same door or another one
  (:func:`plan_rooms`, :func:`tour`).  The same tour can be simulated by
  :mod:`hallsnap.simulate` (:func:`hallsnap_walk`), whose model then covers the room's
  legs like hallways.

Every random choice draws from an explicit :class:`numpy.random.Generator`: the same
generator state gives the same walk, sample for sample.

Examples
--------
>>> import numpy as np
>>> from hallsnap import HallwayMap
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 15)],
...                                [("A", "B"), ("B", "C")])
>>> from dataclasses import replace
>>> sim = simulate(hmap, [0, 1, 2], rng=np.random.default_rng(0), errors=NO_ERRORS,
...                motion=replace(VEHICLE, wobble_rad=0.0), sensor=NO_SENSOR)
>>> x, y, _ = sim.odometry.dead_reckon(0.0, 0.0, 0.0)
>>> bool(np.allclose([x[-1], y[-1]], [20.0, 15.0], atol=1e-6))
True
>>> float(np.max(np.hypot(sim.x - x, sim.y - y))) < 1e-6
True
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap import HallwayMap, Odometry
from hallsnap.geometry import wrap_angle
from hallsnap.simulate import simulate_walk

__all__ = [
    "NO_ERRORS",
    "NO_SENSOR",
    "PEDESTRIAN",
    "PEDESTRIAN_SENSOR",
    "VEHICLE",
    "Corner",
    "Errors",
    "Mode",
    "Motion",
    "Room",
    "Sensor",
    "SimWalk",
    "hallsnap_walk",
    "off_map_m",
    "plan_rooms",
    "simulate",
    "tour",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

RUN_BREAK_RAD = np.radians(10.0)  # a corner turning more than this ends a straight run
U_TURN_RAD = np.radians(175.0)  # a corner turning more than this is turned on the spot
STRIDE_M = 0.7  # a pedestrian's nominal stride
ROOM_MIN_HALLWAY_M = 6.0  # rooms only beside hallways at least this long
DOOR_MARGIN_M = 1.5  # doors at least this far from a hallway's ends
CORRIDOR_HALF_M = 1.0  # a room's wall is this far from the hallway's centre line


class Mode(str, Enum):
    """How the device moves and logs."""

    VEHICLE = "vehicle"
    PEDESTRIAN = "pedestrian"


@dataclass(frozen=True, slots=True)
class Errors:
    """The per-run and per-turn errors (the paper's eta and eps, per straight run here).

    Attributes
    ----------
    run_scale : float
        A straight run is logged ``1 + eta`` times its length, ``eta ~ U(-run_scale,
        run_scale)``, one ``eta`` per run.
    turn_rad : float
        A turn is logged ``eps ~ U(-turn_rad, turn_rad)`` off, spread over its samples.
    """

    run_scale: float = 0.25
    turn_rad: float = 0.8


NO_ERRORS = Errors(0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Motion:
    """How the device moves: the truth.

    Attributes
    ----------
    mode : Mode
    rate_hz : float
        Vehicle: samples per second.  Pedestrian: steps per second (each step's duration
        varies by ``step_time_spread``).
    speed_mps : float
        Vehicle: mean speed on straight legs; each run's is drawn ``+- speed_spread``.
    speed_spread : float
    arc_speed_share : float
        Vehicle: speed on an arc, as a share of the run's.
    spin_rad_s : float
        Vehicle: turning rate of a U-turn on the spot (a pedestrian takes three steps).
    radius_m : tuple of float
        An arc's radius is drawn uniformly from this range (then capped so that it fits
        within 45 % of the shorter leg).
    stop_probability : float
        Chance of a stop in the middle of each straight leg over 2 m long.
    stop_s : tuple of float
        A stop's duration, drawn uniformly from this range.
    wobble_rad : float
        Vehicle: amplitude of the heading's oscillation while driving (the device weaves).
    wobble_wavelength_m : float
        Travel per oscillation.
    stride_spread : float
        Pedestrian: spread (standard deviation, as a share) of the true stride.
    step_time_spread : float
        Pedestrian: spread of a step's duration, as a share.
    """

    mode: Mode = Mode.VEHICLE
    rate_hz: float = 10.0
    speed_mps: float = 0.8
    speed_spread: float = 0.25
    arc_speed_share: float = 0.6
    spin_rad_s: float = 0.5
    radius_m: tuple[float, float] = (0.5, 1.5)
    stop_probability: float = 0.15
    stop_s: tuple[float, float] = (2.0, 8.0)
    wobble_rad: float = 0.04
    wobble_wavelength_m: float = 4.0
    stride_spread: float = 0.04
    step_time_spread: float = 0.05


VEHICLE = Motion()
PEDESTRIAN = Motion(
    mode=Mode.PEDESTRIAN, rate_hz=2.0, radius_m=(0.4, 1.0), stop_probability=0.1, wobble_rad=0.0
)


@dataclass(frozen=True, slots=True)
class Sensor:
    """What the odometry adds besides the per-run and per-turn errors.

    Attributes
    ----------
    motion_noise : float
        Vehicle: per-sample motion noise (share).  Pedestrian: per-step noise of the
        stride estimate (share).
    stride_drift : float
        Pedestrian: stationary spread of the stride estimate's slow drift (share; an
        Ornstein-Uhlenbeck process in its log with time constant ``stride_drift_s``).
    stride_drift_s : float
    rotation_noise_rad : float
        Per-sample rotation noise.
    gyro_bias_rad_s : float
        Constant rotation rate added (heading drift).
    sway_rad : float
        Pedestrian: the logged heading swings this much left and right, alternately, from
        step to step (gait).
    """

    motion_noise: float = 0.015
    stride_drift: float = 0.04
    stride_drift_s: float = 60.0
    rotation_noise_rad: float = 0.002
    gyro_bias_rad_s: float = 0.001
    sway_rad: float = 0.0


NO_SENSOR = Sensor(0.0, 0.0, 60.0, 0.0, 0.0, 0.0)
PEDESTRIAN_SENSOR = Sensor(motion_noise=0.06, rotation_noise_rad=0.01, sway_rad=0.03)


@dataclass(frozen=True, slots=True)
class Room:
    """A rectangular room beside hallway ``hallway`` of a map, with one or two doors.

    Attributes
    ----------
    hallway : int
        Its row in ``hmap.hallways``; offsets are from that row's first end.
    doors_m : tuple of float
        Where its doors open onto the hallway, metres from the first end, in order.
    side : float
        +1: left of the hallway (from its first end), -1: right.
    along_m : tuple of float
        The room's extent along the hallway (offsets).
    depth_m : float
        How deep it is, from its wall (``CORRIDOR_HALF_M`` off the centre line).
    """

    hallway: int
    doors_m: tuple[float, ...]
    side: float
    along_m: tuple[float, float]
    depth_m: float


@dataclass(frozen=True, slots=True)
class Corner:
    """A corner of a tour: where it is, and a key naming the place (equal keys, same place).

    ``key`` is ``("node", i)`` for intersection ``i`` of the map, ``("door", room, k)``,
    ``("inside", room, k)`` (a step inside door ``k``) or ``("wander", room, j)`` (the
    ``j``-th point of the room's visit), ``room`` being its hallway's row.
    """

    xy: tuple[float, float]
    key: tuple[object, ...]
    in_room: bool = False


@dataclass(frozen=True, slots=True, eq=False)
class SimWalk:
    """A simulated walk: what was logged and where the device really was.

    Attributes
    ----------
    walk : list of int
        The intersections walked, in order (room visits left out).
    odometry : Odometry
        The log.
    x, y : ndarray, shape (n,)
        The true position at every sample.
    in_room : ndarray of bool, shape (n,)
        Samples taken in a room (off the map).
    visits : int
        Room visits.
    rooms : tuple of Room
        The rooms planned beside the walk's hallways.
    """

    walk: list[int]
    odometry: Odometry
    x: FloatArray
    y: FloatArray
    in_room: NDArray[np.bool_]
    visits: int = 0
    rooms: tuple[Room, ...] = field(default=())


def plan_rooms(
    hmap: HallwayMap, walk: Sequence[int], rng: np.random.Generator, *, share: float
) -> dict[int, Room]:
    """Rooms beside the hallways of ``walk``: each hallway of it long enough gets one with
    probability ``share``, its door(s) at random, a second door with probability 1/2.
    """
    rows = _rows(hmap, walk)
    lengths = hmap.hallway_lengths_m()
    out = {}
    for k in sorted(set(rows)):
        length = float(lengths[k])
        if length < ROOM_MIN_HALLWAY_M or rng.random() >= share:
            continue
        door = float(rng.uniform(DOOR_MARGIN_M, length - DOOR_MARGIN_M))
        doors = [door]
        other = door + float(rng.choice([-1.0, 1.0]) * rng.uniform(2.5, 4.5))
        if rng.random() < 0.5 and DOOR_MARGIN_M <= other <= length - DOOR_MARGIN_M:
            doors.append(other)
        lo, hi = min(doors) - rng.uniform(0.5, 2.0), max(doors) + rng.uniform(0.5, 2.0)
        side = float(rng.choice([-1.0, 1.0]))
        out[k] = Room(k, tuple(sorted(doors)), side, (lo, hi), float(rng.uniform(3.0, 5.0)))
    return out


def tour(
    hmap: HallwayMap,
    walk: Sequence[int],
    rooms: dict[int, Room],
    rng: np.random.Generator,
    *,
    same_door: float = 0.6,
) -> list[Corner]:
    """The corners of ``walk`` with the visits to ``rooms``: each room is visited the first
    time its hallway is walked, entered by the first door reached and left by the same
    door with probability ``same_door`` (always, if it has one), else by the other.

    Doors of a hallway walked past are corners too (going straight on).
    """
    rows = _rows(hmap, walk)
    out = [Corner(_xy(hmap.xy_m[walk[0]]), ("node", walk[0]))]
    seen: set[int] = set()
    for step, (a, b) in enumerate(itertools.pairwise(walk)):
        room = rooms.get(rows[step])
        if room is not None:
            out += _pass(hmap, room, a, rng, visit=rows[step] not in seen, same_door=same_door)
            seen.add(rows[step])
        out.append(Corner(_xy(hmap.xy_m[b]), ("node", b)))
    return out


def _pass(
    hmap: HallwayMap,
    room: Room,
    start: int,
    rng: np.random.Generator,
    *,
    visit: bool,
    same_door: float,
) -> list[Corner]:
    """The corners of one pass along a room's hallway from node ``start``."""
    forward = start == hmap.hallways[room.hallway][0]
    order = list(range(len(room.doors_m)))
    if not forward:
        order.reverse()
    if not visit:
        return [_door(hmap, room, k) for k in order]
    exit_door = order[0] if len(order) == 1 or rng.random() < same_door else order[1]
    out = [_door(hmap, room, order[0]), _inside(hmap, room, order[0])]
    out += _wander(hmap, room, rng)
    out += [_inside(hmap, room, exit_door), _door(hmap, room, exit_door)]
    return out + [_door(hmap, room, k) for k in order[order.index(exit_door) + 1 :]]


def _frame(hmap: HallwayMap, room: Room) -> tuple[FloatArray, FloatArray, FloatArray]:
    a, b = hmap.xy_m[hmap.hallways[room.hallway]]
    along = (b - a) / np.hypot(*(b - a))
    return a, along, room.side * np.array([-along[1], along[0]])


def _door(hmap: HallwayMap, room: Room, k: int) -> Corner:
    a, along, _ = _frame(hmap, room)
    return Corner(_xy(a + along * room.doors_m[k]), ("door", room.hallway, k))


def _inside(hmap: HallwayMap, room: Room, k: int) -> Corner:
    a, along, side = _frame(hmap, room)
    xy = a + along * room.doors_m[k] + side * (CORRIDOR_HALF_M + 0.7)
    return Corner(_xy(xy), ("inside", room.hallway, k), in_room=True)


def _wander(hmap: HallwayMap, room: Room, rng: np.random.Generator) -> list[Corner]:
    """One to three points inside the room, 0.5 m off its walls."""
    a, along, side = _frame(hmap, room)
    out = []
    for j in range(int(rng.integers(1, 4))):
        u = rng.uniform(room.along_m[0] + 0.5, room.along_m[1] - 0.5)
        v = rng.uniform(CORRIDOR_HALF_M + 1.0, CORRIDOR_HALF_M + room.depth_m - 0.5)
        xy = _xy(a + along * u + side * v)
        out.append(Corner(xy, ("wander", room.hallway, j), in_room=True))
    return out


def _xy(p: FloatArray) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def _rows(hmap: HallwayMap, walk: Sequence[int]) -> list[int]:
    """The row of ``hmap.hallways`` of each step of ``walk``."""
    index = {frozenset(map(int, h)): k for k, h in enumerate(hmap.hallways.tolist())}
    return [index[frozenset((int(a), int(b)))] for a, b in itertools.pairwise(walk)]


@dataclass(frozen=True, slots=True)
class _Piece:
    """A piece of the smooth path: a straight line, an arc, or a turn on the spot."""

    start: FloatArray  # (2,)
    heading_rad: float  # at its start
    length_m: float  # travel (0 for a turn on the spot)
    turn_rad: float  # heading change (0 for a line)
    run: int  # the straight run it belongs to (its eta)
    turn: int  # the turn it makes (its eps), -1 for none
    in_room: bool

    @property
    def radius_m(self) -> float:
        return self.length_m / abs(self.turn_rad) if self.turn_rad else np.inf

    def poses(self, u_m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``x, y, heading`` after ``u_m`` metres of it (a line or an arc)."""
        h0 = self.heading_rad
        if not self.turn_rad:
            return (
                self.start[0] + u_m * np.cos(h0),
                self.start[1] + u_m * np.sin(h0),
                np.full(u_m.size, h0),
            )
        sign, r = np.sign(self.turn_rad), self.radius_m
        centre = self.start + sign * r * np.array([-np.sin(h0), np.cos(h0)])
        h = h0 + sign * u_m / r
        return centre[0] + sign * r * np.sin(h), centre[1] - sign * r * np.cos(h), h


def pieces(corners: Sequence[Corner], motion: Motion, rng: np.random.Generator) -> list[_Piece]:
    """The smooth path through ``corners``: lines joined by arcs (turns on the spot at
    U-turns), each piece with its straight run and turn numbered."""
    xy = np.array([c.xy for c in corners])
    legs = np.diff(xy, axis=0)
    length = np.hypot(legs[:, 0], legs[:, 1])
    heading = np.arctan2(legs[:, 1], legs[:, 0])
    turn = np.r_[0.0, wrap_angle(np.diff(heading)), 0.0]  # at each corner
    cut = np.zeros(len(corners))  # how far before and after a corner its arc starts and ends
    for i in np.flatnonzero((np.abs(turn) > 1e-9) & (np.abs(turn) < U_TURN_RAD)).tolist():
        half = np.tan(abs(turn[i]) / 2)
        cut[i] = min(rng.uniform(*motion.radius_m) * half, 0.45 * min(length[i - 1], length[i]))
    out: list[_Piece] = []
    run, turns = 0, -1
    for i in range(len(legs)):
        room = corners[i].in_room or corners[i + 1].in_room
        if i > 0 and abs(turn[i]) > 1e-9:
            breaks = abs(turn[i]) > RUN_BREAK_RAD
            run, turns = run + breaks, turns + breaks
            start = xy[i] - cut[i] * np.array([np.cos(heading[i - 1]), np.sin(heading[i - 1])])
            arc = cut[i] / np.tan(abs(turn[i]) / 2) * abs(turn[i]) if cut[i] else 0.0
            out.append(
                _Piece(start, heading[i - 1], arc, turn[i], run, turns if breaks else -1, room)
            )
        start = xy[i] + cut[i] * np.array([np.cos(heading[i]), np.sin(heading[i])])
        out.append(_Piece(start, heading[i], length[i] - cut[i] - cut[i + 1], 0.0, run, -1, room))
    return out


@dataclass(frozen=True, slots=True)
class _Track:
    """The true samples of a path: time, pose, travel and where on the path each lies."""

    t: FloatArray
    x: FloatArray
    y: FloatArray
    heading: FloatArray  # along the path (without the wobble)
    s: FloatArray  # travel so far
    piece: IntArray  # the piece it lies on
    progress: FloatArray  # the share of that piece's turn done by then
    spin: NDArray[np.bool_]  # a step of a pedestrian's turn on the spot


def _join(first: tuple[float, ...], chunks: Sequence[tuple[NDArray[Any], ...]]) -> _Track:
    """A track from its first sample ``(x, y, heading)`` and per-piece chunks of
    ``(dt, x, y, heading, s, piece, progress, spin)``."""
    cols = [np.concatenate([c[k] for c in chunks]) for k in range(8)]
    x0, y0, h0 = first
    return _Track(
        np.cumsum(np.r_[0.0, cols[0]]),
        np.r_[x0, cols[1]],
        np.r_[y0, cols[2]],
        np.r_[h0, cols[3]],
        np.r_[0.0, cols[4]],
        np.r_[0, cols[5]].astype(np.int64),
        np.r_[0.0, cols[6]],
        np.r_[False, cols[7]].astype(np.bool_),
    )


def _drive(path: list[_Piece], motion: Motion, rng: np.random.Generator) -> _Track:
    """A vehicle along ``path``, sampled at ``motion.rate_hz``."""
    dt = 1.0 / motion.rate_hz
    runs = max(p.run for p in path) + 1
    speed = motion.speed_mps * (1 + rng.uniform(-motion.speed_spread, motion.speed_spread, runs))
    chunks: list[tuple[NDArray[Any], ...]] = []
    travelled = 0.0
    for k, p in enumerate(path):
        if p.length_m <= 0 and not p.turn_rad:
            continue
        if p.length_m <= 0:  # a U-turn on the spot
            n = max(1, int(np.ceil(abs(p.turn_rad) / (motion.spin_rad_s * dt))))
            f = np.arange(1, n + 1) / n
            x, y = np.full(n, p.start[0]), np.full(n, p.start[1])
            h, u = p.heading_rad + p.turn_rad * f, np.zeros(n)
        else:
            v = speed[p.run] * (motion.arc_speed_share if p.turn_rad else 1.0)
            n = max(1, int(np.ceil(p.length_m / (v * dt))))
            u = p.length_m * np.arange(1, n + 1) / n
            x, y, h = p.poses(u)
            f = u / p.length_m
            if not p.turn_rad and p.length_m > 2 and rng.random() < motion.stop_probability:
                hold = np.r_[
                    np.arange(n // 2),
                    np.full(round(rng.uniform(*motion.stop_s) / dt), n // 2),
                    np.arange(n // 2, n),
                ]
                x, y, h, u, f = x[hold], y[hold], h[hold], u[hold], f[hold]
        m = x.size
        chunks.append(
            (np.full(m, dt), x, y, h, travelled + u, np.full(m, k), f, np.zeros(m, bool))
        )
        travelled += p.length_m
    return _join((path[0].start[0], path[0].start[1], path[0].heading_rad), chunks)


def _walk(path: list[_Piece], motion: Motion, rng: np.random.Generator) -> _Track:
    """A pedestrian along ``path``: a sample per step, at about ``motion.rate_hz``."""
    chunks: list[tuple[NDArray[Any], ...]] = []
    travelled = 0.0
    group: list[int] = []
    for k, p in enumerate([*path, None]):
        if p is not None and p.length_m > 0:
            group.append(k)
            continue
        if group:
            chunks.append(_strides(path, group, travelled, motion, rng))
            travelled += sum(path[j].length_m for j in group)
            group = []
        if p is not None and p.turn_rad:  # turning round on the spot: three steps
            f = np.arange(1, 4) / 3
            n = f.size
            h = p.heading_rad + p.turn_rad * f
            dt = _step_times(n, motion, rng)
            xy = (np.full(n, p.start[0]), np.full(n, p.start[1]))
            chunks.append((dt, *xy, h, np.full(n, travelled), np.full(n, k), f, np.ones(n, bool)))
    return _join((path[0].start[0], path[0].start[1], path[0].heading_rad), chunks)


def _strides(
    path: list[_Piece],
    group: list[int],
    travelled: float,
    motion: Motion,
    rng: np.random.Generator,
) -> tuple[FloatArray, ...]:
    """Steps along consecutive pieces ``group`` of ``path``: the last one ends at its end."""
    lengths = np.array([path[j].length_m for j in group])
    ends = np.cumsum(lengths)
    total = float(ends[-1])
    n = int(np.ceil(total / STRIDE_M * 1.5)) + 2
    s = np.cumsum(STRIDE_M * np.maximum(1 + motion.stride_spread * rng.standard_normal(n), 0.5))
    s = np.r_[s[s < total - 0.25 * STRIDE_M], total]
    which = np.minimum(np.searchsorted(ends, s, side="left"), len(group) - 1)
    u = s - np.r_[0.0, ends][which]
    x, y, h, f = (np.empty(s.size) for _ in range(4))
    for i, j in enumerate(group):
        at = which == i
        x[at], y[at], h[at] = path[j].poses(u[at])
        f[at] = u[at] / path[j].length_m
    dt = _step_times(s.size, motion, rng)
    for i, j in enumerate(group):  # a stop: standing still before the step past the middle
        p = path[j]
        if not p.turn_rad and p.length_m > 2 and rng.random() < motion.stop_probability:
            middle = int(np.searchsorted(s, ends[i] - p.length_m / 2))
            dt[min(middle, s.size - 1)] += rng.uniform(*motion.stop_s)
    piece = np.asarray(group)[which]
    return dt, x, y, h, travelled + s, piece, f, np.zeros(s.size, bool)


def _step_times(n: int, motion: Motion, rng: np.random.Generator) -> FloatArray:
    spread = np.maximum(1 + motion.step_time_spread * rng.standard_normal(n), 0.5)
    return spread / motion.rate_hz


def _weave(track: _Track, motion: Motion, rng: np.random.Generator) -> tuple[FloatArray, ...]:
    """The true ``x, y, heading``: the path, with the vehicle weaving about it."""
    if not motion.wobble_rad:
        return track.x, track.y, track.heading
    phase = 2 * np.pi * track.s / motion.wobble_wavelength_m + rng.uniform(0, 2 * np.pi)
    offset = motion.wobble_rad * motion.wobble_wavelength_m / (2 * np.pi) * np.sin(phase)
    x = track.x - offset * np.sin(track.heading)
    y = track.y + offset * np.cos(track.heading)
    return x, y, track.heading + np.arctan(motion.wobble_rad * np.cos(phase))


def _logged(
    track: _Track,
    truth: Odometry,
    path: list[_Piece],
    errors: Errors,
    motion: Motion,
    sensor: Sensor,
    rng: np.random.Generator,
) -> Odometry:
    """What the odometry logs of ``truth``: per-run and per-turn errors, then the sensor's."""
    eta = rng.uniform(-errors.run_scale, errors.run_scale, max(p.run for p in path) + 1)
    turns = np.array([p.turn for p in path])
    eps = np.zeros(len(path))
    eps[turns >= 0] = rng.uniform(-errors.turn_rad, errors.turn_rad, int(np.sum(turns >= 0)))
    run = np.array([p.run for p in path])[track.piece]
    n = track.t.size
    if motion.mode is Mode.VEHICLE:
        dm = truth.dm * (1 + eta[run]) * (1 + sensor.motion_noise * rng.standard_normal(n))
    else:
        dm = STRIDE_M * _drift(track.t, sensor, rng) * (1 + eta[run])
        dm = dm * (1 + sensor.motion_noise * rng.standard_normal(n))
        dm[track.spin] = 0.0
    done = np.r_[0.0, np.cumsum(eps)[:-1]][track.piece] + eps[track.piece] * track.progress
    dt = np.diff(track.t, prepend=track.t[0])
    sway = sensor.sway_rad * (-1.0) ** np.arange(n)
    dr = truth.dr + np.diff(done + sway, prepend=done[0] + sway[0])
    dr = dr + sensor.rotation_noise_rad * rng.standard_normal(n) + sensor.gyro_bias_rad_s * dt
    dm[0] = dr[0] = 0.0
    return Odometry(track.t, dm, dr)


def _drift(t: FloatArray, sensor: Sensor, rng: np.random.Generator) -> FloatArray:
    """The stride estimate's slow drift: ``exp`` of an Ornstein-Uhlenbeck process."""
    from scipy.signal import lfilter  # type: ignore[import-untyped]

    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    keep = np.exp(-dt / sensor.stride_drift_s)
    shocks = sensor.stride_drift * np.sqrt(1 - keep**2) * rng.standard_normal(t.size)
    shocks[0] = sensor.stride_drift * rng.standard_normal()
    return np.asarray(np.exp(lfilter([1.0], [1.0, -keep], shocks)), dtype=np.float64)


def off_map_m(hmap: HallwayMap, x: FloatArray, y: FloatArray) -> FloatArray:
    """Distance (m) from each point to the nearest hallway of ``hmap``."""
    a = hmap.xy_m[hmap.hallways[:, 0]]
    d = hmap.xy_m[hmap.hallways[:, 1]] - a
    out = np.full(x.size, np.inf)
    for k in range(len(a)):  # one hallway at a time: (samples,) arrays, not (samples, m)
        px, py = x - a[k, 0], y - a[k, 1]
        s = np.clip((px * d[k, 0] + py * d[k, 1]) / (d[k] @ d[k]), 0.0, 1.0)
        np.minimum(out, np.hypot(px - s * d[k, 0], py - s * d[k, 1]), out=out)
    return out


def simulate(
    hmap: HallwayMap,
    walk: Sequence[int],
    *,
    rng: np.random.Generator,
    errors: Errors = Errors(),
    motion: Motion = VEHICLE,
    sensor: Sensor | None = None,
    rooms: dict[int, Room] | None = None,
    same_door: float = 0.6,
) -> SimWalk:
    """This simulator's log of a device following ``walk`` (intersection indices).

    ``sensor`` defaults to :class:`Sensor`'s defaults for a vehicle and to
    ``PEDESTRIAN_SENSOR`` for a pedestrian; ``rooms`` (from :func:`plan_rooms`) are
    visited as :func:`tour` says.
    """
    if sensor is None:
        sensor = Sensor() if motion.mode is Mode.VEHICLE else PEDESTRIAN_SENSOR
    corners = tour(hmap, walk, rooms or {}, rng, same_door=same_door)
    path = pieces(corners, motion, rng)
    track = (_drive if motion.mode is Mode.VEHICLE else _walk)(path, motion, rng)
    x, y, heading = _weave(track, motion, rng)
    truth = Odometry.from_poses(track.t, x, y, heading)
    logged = _logged(track, truth, path, errors, motion, sensor, rng)
    visits = sum(c.key[0] == "inside" for c in corners) // 2
    room = off_map_m(hmap, x, y) > CORRIDOR_HALF_M
    return SimWalk(list(walk), logged, x, y, room, visits, tuple((rooms or {}).values()))


def hallsnap_walk(
    hmap: HallwayMap,
    walk: Sequence[int],
    *,
    rng: np.random.Generator,
    alpha: float,
    beta: float,
    rooms: dict[int, Room] | None = None,
    same_door: float = 0.6,
) -> SimWalk:
    """The project's own simulator on the same tour: :func:`hallsnap.simulate.simulate_walk`
    with the robustness study's raw-level settings (``hallsnap.study.trajectory``).

    The tour's corners become the intersections of a map of their own, so its room legs
    are logged like hallways: the paper's errors per hallway (``eta ~ U(-alpha, alpha)``)
    and per turn (``eps ~ U(-beta, beta)``), turns on the spot.  The pieces of a hallway
    between its doors share the hallway's ``eta``.  Without rooms the random numbers are
    drawn as ``trajectory`` draws them, so the log is the study's, sample for sample.
    """
    from hallsnap.study import RAW_SENSOR

    corners = tour(hmap, walk, rooms or {}, rng, same_door=same_door)
    keys = list(dict.fromkeys(c.key for c in corners))
    index = {k: i for i, k in enumerate(keys)}
    xy = {c.key: c.xy for c in corners}
    nodes = [index[c.key] for c in corners]
    pairs = list(dict.fromkeys(tuple(sorted(p)) for p in itertools.pairwise(nodes)))
    tour_map = HallwayMap(tuple(map(str, keys)), np.array([xy[k] for k in keys]), np.array(pairs))
    in_room = np.array([a.in_room or b.in_room for a, b in itertools.pairwise(corners)])
    passes = np.cumsum([c.key[0] == "node" for c in corners[1:]])
    passes = np.r_[0, passes[:-1]]  # the step of the walk each corner-to-corner step is on
    eta = rng.uniform(-alpha, alpha, len(walk) - 1)
    eps = rng.uniform(-beta, beta, len(nodes) - 1)
    eta_room = rng.uniform(-alpha, alpha, int(in_room.sum()))
    motion = eta[passes].copy()
    motion[in_room] = eta_room
    sim = simulate_walk(
        tour_map,
        nodes,
        rng=rng,
        noise=RAW_SENSOR,
        rate_hz=20.0,
        speed_mps=1.1,
        speed_variation=0.2,
        stop_probability=0.1,
        motion_errors=motion,
        turn_errors_rad=eps,
    )
    x, y, _ = sim.true_poses()
    visits = sum(c.key[0] == "inside" for c in corners) // 2
    room = off_map_m(hmap, x, y) > CORRIDOR_HALF_M
    return SimWalk(list(walk), sim.odometry, x, y, room, visits, tuple((rooms or {}).values()))
