"""The most probable walk: a Viterbi pass over the pieces, on and off the map.

Every hypothesis is a state of the lattice (on the map) or a point off it, with a cost (its
negative log-probability so far) and the odometry's heading offset as that hypothesis sees
it: a Gaussian (``delta``, ``var``) of the dead reckoning's heading minus the map's, which
each piece on the map observes through its facing and a Kalman update refines, and which
grows uncertain with travel and with every rotation (the turn-scale error).  A hypothesis
inherits its offset from the predecessor it came from; that makes the search approximate
where two hypotheses with different offsets meet in one state (the cheaper wins), and exact
otherwise.

Per piece, in order:

1. predict: the offsets' variance grows;
2. turn: at an intersection the facing may change (a prior cost per turn, more for a
   U-turn), anywhere it may reverse; a point off the map may come back onto the map near
   where its dead reckoning puts it (a return cost, and how far off it lands);
3. observe: the piece's facing against each state's, through its offset (a robust
   Gaussian: some pieces fit no hallway);
4. move: along the facing by the piece's motion, to the cell whose distance fits best (a
   Gaussian whose variance grows with the travel);
5. off the map: points move by the piece's dead reckoning, turned into the map by their
   offset, for a cost per metre and a prior on how the device turns off the map; any state
   may leave the map (a leaving cost).

Costs are kept within a beam of the best: states outside it cost as much as they do, but
no point off the map is kept that cannot catch up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import SnapError
from hallsnap.geometry import wrap_angle
from prototype_decoder.lattice import Lattice, MoveTable, PositionIndex
from prototype_decoder.model import LOG_2PI, Model
from prototype_decoder.pieces import Pieces

__all__ = ["BEAM", "Decoded", "Start", "viterbi"]

BEAM = 25.0  # off-map points costing this much more than the best hypothesis are dropped
MAX_OFF_MAP_POINTS = 400  # at most this many points off the map are kept per piece
OFF_BIN_M = 0.25  # points off the map closer than this (and of one offset) are one
OFFSET_BIN_RAD = np.radians(2.0)  # ... offsets closer than this are one
START_SIGMA_M = 0.5  # how far from a start pose its state may be
START_HEADING_SIGMA_RAD = np.radians(5.0)  # how well a start pose's heading is known
LANDING_REACH_M = 6.0  # the farthest a point off the map can come back onto it
GUIDE_W = 0.5  # with a guide (the ground truth): cost per m^2 off it, capped at 3 m
UNKNOWN = np.inf  # an offset variance: not known at all (any facing is as likely)
# Experiment switches, at the best configuration found (see prototype_decoder_eval.py):
RELATIVE = 0  # 1: rotations between pieces costed relative (no offset tracking on the map)
LEVER = 0.0  # 1: a landing's spread stretched by the offset's uncertainty times the lever arm
LATERAL = 0.0  # 1: a Kalman offset from the hallway's centre line, the width its measurement
DOOR_SIGMA_M = 0.5  # how far from where it left a device coming back by that door is
LATERAL_WALK_M2_PER_M = 0.01  # the offset from the centre line wanders this much per metre
FLOOR = 1e-12  # a floor under the facing density (no piece is impossible)

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Start:
    """Where the log starts: a pose, an intersection, or anywhere.

    Attributes
    ----------
    xy_m : tuple of float or None
        A start pose's position (map frame).
    node : int or None
        A start intersection (index in the map).
    heading_rad : float or None
        The device's heading at the start, if known.
    """

    xy_m: tuple[float, float] | None = None
    node: int | None = None
    heading_rad: float | None = None


@dataclass(frozen=True, slots=True, eq=False)
class Decoded:
    """The most probable walk, piece by piece.

    Attributes
    ----------
    score : float
        Its cost (negative log-probability, up to a constant).
    on_map : ndarray of bool, shape (k,)
        Whether each piece was walked on the map.
    state_from, state_to : ndarray of int, shape (k,)
        On the map: the state the piece starts from (after its turn) and ends at (-1
        off the map).
    xy_from_m, xy_to_m : ndarray, shape (k, 2)
        Where each piece starts and ends (on the map, the states' positions).
    offset_rad : ndarray, shape (k,)
        The heading offset (dead reckoning minus map) the walk had over each piece.
    offset_var : ndarray, shape (k,)
        Its variance.
    start_state : int
        The state before the first piece (-1 if the walk starts off the map).
    """

    score: float
    on_map: BoolArray
    state_from: IntArray
    state_to: IntArray
    xy_from_m: FloatArray
    xy_to_m: FloatArray
    offset_rad: FloatArray
    offset_var: FloatArray
    start_state: int


@dataclass(slots=True)
class _Heading:
    """Gaussian heading states, one row per hypothesis.

    ``mean[:, 0]`` is the heading offset (dead reckoning minus map), then the residual
    drift per metre and the residual shares of left and right rotation that are error;
    ``cov`` their covariance.  ``cov[:, 0, 0]`` inf: the offset is not known at all.
    """

    mean: FloatArray  # (h, 4)
    cov: FloatArray  # (h, 4, 4)
    side: FloatArray  # (h, 2): offset from the hallway's centre line, and its variance

    def take(self, idx: IntArray) -> _Heading:
        return _Heading(self.mean[idx], self.cov[idx], self.side[idx])

    def put(self, idx: IntArray, other: _Heading, src: IntArray) -> None:
        self.mean[idx] = other.mean[src]
        self.cov[idx] = other.cov[src]
        self.side[idx] = other.side[src]

    @classmethod
    def concat(cls, a: _Heading, b: _Heading) -> _Heading:
        return cls(
            np.concatenate([a.mean, b.mean]),
            np.concatenate([a.cov, b.cov]),
            np.concatenate([a.side, b.side]),
        )

    def predict(self, run: float, left: float, right: float, q: float) -> _Heading:
        """Move the states on by one boundary (see :mod:`hallsnap.decode.heading`)."""
        g = np.array([0.0, run, left, right])
        mean = self.mean.copy()
        mean[:, 0] += mean @ g
        cov = self.cov.copy()
        v = self.cov @ g  # (h, 4)
        cov[:, 0, :] += v
        cov[:, :, 0] += v
        cov[:, 0, 0] += v @ g + q
        return _Heading(mean, cov, self.side)

    @property
    def offset(self) -> FloatArray:
        return self.mean[:, 0]

    @property
    def var(self) -> FloatArray:
        return self.cov[:, 0, 0]


@dataclass(slots=True)
class _OffMap:
    """The points off the map after a piece (one row each)."""

    xy: FloatArray  # (h, 2)
    heading: _Heading
    cost: FloatArray
    travel: FloatArray  # travelled off the map since leaving it
    parent: IntArray  # >= 0: a point of the piece before; < 0: -(state + 1) left from
    door: FloatArray  # (h, 2): where it left the map

    @classmethod
    def empty(cls) -> _OffMap:
        z = np.zeros(0)
        return cls(
            np.zeros((0, 2)),
            _Heading(np.zeros((0, 4)), np.zeros((0, 4, 4)), np.zeros((0, 2))),
            z,
            z,
            np.zeros(0, dtype=np.int64),
            np.zeros((0, 2)),
        )

    def __len__(self) -> int:
        return int(self.cost.size)

    def take(self, idx: IntArray) -> _OffMap:
        return _OffMap(
            self.xy[idx],
            self.heading.take(idx),
            self.cost[idx],
            self.travel[idx],
            self.parent[idx],
            self.door[idx],
        )


def viterbi(
    lat: Lattice,
    pieces: Pieces,
    model: Model,
    start: Start,
    guide: FloatArray | None = None,
    *,
    parameter_cov: FloatArray | None = None,
) -> Decoded:
    """The most probable walk of ``pieces`` on ``lat`` (see the module docstring).

    ``parameter_cov`` (3 x 3) is the uncertainty of the drift and the turn-scale excesses
    the pieces were corrected by; default: the model's priors.

    Raises
    ------
    SnapError
        If the start is outside the lattice (an unknown node) or no walk fits.
    """
    run = _Run(lat, pieces, model)
    run.guide = guide
    cost, head, off = run.initial(start, parameter_cov)
    turn_src, move_src, offs, on_delta, on_var = [], [], [], [], []
    for j in range(len(pieces)):
        cost, head, off, ts, ms, dl, vr = run.step(j, cost, head, off)
        turn_src.append(ts)
        move_src.append(ms)
        offs.append(off)
        on_delta.append(dl)
        on_var.append(vr)
    return run.backtrack(cost, off, turn_src, move_src, offs, on_delta, on_var)


PRIOR_DRIFT_SD_RAD_PER_M = np.radians(1.0)  # residual drift, before any estimate
PRIOR_EXCESS_SD = 0.1  # residual turn-scale excess, before any estimate


class _Run:
    """One Viterbi pass: the lattice, the pieces and the model's numbers, worked out once."""

    def __init__(self, lat: Lattice, pieces: Pieces, model: Model) -> None:
        e = model.errors
        self.lat, self.pieces, self.model = lat, pieces, model
        self.start_heading: float | None = None
        self.guide: FloatArray | None = None
        self.n = len(lat)
        self.length = pieces.length_m * e.motion_scale
        self.travel = pieces.travel_m * e.motion_scale
        self.facing = pieces.facing_rad
        self.rho = wrap_angle(np.diff(np.r_[0.0, pieces.facing_rad]))
        self.obs_var = e.heading_sigma_rad**2 + pieces.spread_rad**2
        self.swerve_var = np.arctan2(model.hallway_half_width_m, self.travel) ** 2
        self.motion_var = (
            e.motion_var_m * self.travel
            + e.motion_rel_var * self.travel**2
            + (lat.cell_m**2) / 12.0
        )
        self.walk_var = (
            e.heading_walk_rad2_per_m * np.abs(pieces.run_m)
            + (e.turn_sigma * (pieces.left_rad - pieces.right_rad)) ** 2
        )
        longest = float(np.max(np.abs(self.length), initial=0.0))
        reach = longest + 4.0 * float(np.sqrt(np.max(self.motion_var, initial=0.0)))
        shortest = float(np.min(np.r_[lat.fwd_m[lat.fwd >= 0], lat.cell_m]))
        self.shortest = shortest
        k_max = int(np.ceil(reach / shortest)) + 1
        self.ahead = MoveTable.build(lat.fwd, lat.fwd_m, k_max)
        self.behind = MoveTable.build(lat.bwd, lat.bwd_m, k_max)
        self.index = PositionIndex.build(lat.position_xy_m, bin_m=1.0, reach_m=LANDING_REACH_M)
        self.state_at = _states_by_position(lat)
        self.uturn_ok = lat.uturn >= 0
        big = np.abs(lat.turn_rad) > 0.75 * np.pi
        self.turn_prior = np.where(big, model.uturn_cost, model.turn_cost)

    # -- the start -------------------------------------------------------------------------

    def initial(
        self, start: Start, parameter_cov: FloatArray | None
    ) -> tuple[FloatArray, _Heading, _OffMap]:
        lat, n = self.lat, self.n
        cost = np.full(n, np.inf)
        known = start.heading_rad is not None
        h = float(start.heading_rad) if known else 0.0  # type: ignore[arg-type]
        self.start_heading = h if known else None
        c0 = np.zeros((4, 4))
        c0[0, 0] = START_HEADING_SIGMA_RAD**2 if known else UNKNOWN
        if parameter_cov is None:
            c0[1:, 1:] = np.diag([PRIOR_DRIFT_SD_RAD_PER_M, PRIOR_EXCESS_SD, PRIOR_EXCESS_SD]) ** 2
        else:
            c0[1:, 1:] = parameter_cov
        m0 = np.array([-h, 0.0, 0.0, 0.0])
        side0 = np.array([0.0, self.model.hallway_half_width_m**2])
        head = _Heading(np.tile(m0, (n, 1)), np.tile(c0, (n, 1, 1)), np.tile(side0, (n, 1)))
        off = _OffMap.empty()
        if start.xy_m is not None:
            x, y = start.xy_m
            d = np.hypot(*(lat.position_xy_m[lat.position] - (x, y)).T)
            near = d <= 4.0 * START_SIGMA_M
            if not near.any():
                near = d <= d.min() + START_SIGMA_M
            cost[near] = 0.5 * (d[near] / START_SIGMA_M) ** 2
            if known:
                off = _OffMap(
                    np.array([[x, y]]),
                    _Heading(m0[None].copy(), c0[None].copy(), side0[None].copy()),
                    np.array([self.model.leave_cost]),
                    np.zeros(1),
                    np.array([-(n + 1)], dtype=np.int64),  # the start itself
                    np.array([[x, y]]),
                )
        elif start.node is not None:
            if not 0 <= start.node < len(lat.hmap):
                raise SnapError(f"start: no intersection {start.node} in the map")
            cost[lat.position == start.node] = 0.0
        else:
            cost[:] = 0.0
        return cost, head, off

    # -- one piece -------------------------------------------------------------------------

    def step(
        self, j: int, cost: FloatArray, head: _Heading, off: _OffMap
    ) -> tuple[FloatArray, _Heading, _OffMap, IntArray, IntArray, FloatArray, FloatArray]:
        p = self.pieces
        args = (
            float(p.run_m[j]),
            float(p.left_rad[j]),
            float(p.right_rad[j]),
            float(self.walk_var[j]),
        )
        head = head.predict(*args)
        off_head = off.heading.predict(*args) if len(off) else off.heading
        if RELATIVE:
            c1, src1 = self._turn_relative(j, cost)
        else:
            c1, src1 = self._turn(cost)
        h1 = head.take(src1)
        self._turned(src1, h1)
        self._land(j, off, off_head, c1, src1, h1)
        if RELATIVE:
            obs = np.zeros(self.n)
            h1 = self._relative_offsets(j, h1)
        else:
            obs, h1 = self._observe(j, h1)
        c1 = c1 + obs
        c2, src2 = self._move(j, c1)
        h2 = h1.take(src2)
        if self.guide is not None:
            g = self.guide[j]
            c2 = (
                c2
                + GUIDE_W
                * np.minimum(np.hypot(*(self.lat.position_xy_m[self.lat.position] - g).T), 3.0)
                ** 2
            )
        nxt = self._off_map(j, cost, head, off, off_head, c2)
        if self.guide is not None and len(nxt):
            nxt.cost = (
                nxt.cost + GUIDE_W * np.minimum(np.hypot(*(nxt.xy - self.guide[j]).T), 3.0) ** 2
            )
        return c2, h2, nxt, src1, src2, h1.offset.copy(), h1.var.copy()

    def _turn(self, cost: FloatArray) -> tuple[FloatArray, IntArray]:
        lat = self.lat
        c1 = cost.copy()
        src = np.arange(self.n)
        if lat.turn_src.size:
            cand = cost[lat.turn_src] + self.turn_prior
            _scatter_min(c1, src, lat.turn_dst, cand, lat.turn_src)
        u = np.flatnonzero(self.uturn_ok)
        cand = cost[lat.uturn[u]] + self.model.uturn_cost
        better = cand < c1[u]
        c1[u[better]] = cand[better]
        src[u[better]] = lat.uturn[u[better]]
        return c1, src

    def _rotation_cost(self, j: int, err: FloatArray) -> FloatArray:
        """Cost of a rotation error between piece j - 1 and piece j (robust Gaussian)."""
        e = self.model.errors
        prev = self.obs_var[j - 1] if j else 0.0
        v = (
            self.obs_var[j]
            + prev
            + (e.turn_sigma * (self.pieces.left_rad[j] - self.pieces.right_rad[j])) ** 2
        )
        r = wrap_angle(err)
        w = self.model.heading_outlier
        dens = (1 - w) * np.exp(-0.5 * r * r / v) / np.sqrt(2 * np.pi * v) + w / (2 * np.pi)
        return np.asarray(-np.log(dens))

    def _turn_relative(self, j: int, cost: FloatArray) -> tuple[FloatArray, IntArray]:
        """Turns, with the rotation of piece j from piece j - 1 costed against each."""
        lat = self.lat
        if j == 0:
            h = self.start_heading
            if h is None:
                return self._turn(cost)
            base = self._rotation_cost(0, self.facing[0] + h - lat.facing_rad)
            return cost + base, np.arange(self.n)
        rho = self.rho[j]
        c1 = cost + self._rotation_cost(j, np.full(self.n, rho))
        src = np.arange(self.n)
        if lat.turn_src.size:
            cand = (
                cost[lat.turn_src] + self.turn_prior + self._rotation_cost(j, rho - lat.turn_rad)
            )
            _scatter_min(c1, src, lat.turn_dst, cand, lat.turn_src)
        u = np.flatnonzero(self.uturn_ok)
        cand = (
            cost[lat.uturn[u]]
            + self.model.uturn_cost
            + self._rotation_cost(j, np.full(u.size, rho - np.pi))
        )
        better = cand < c1[u]
        c1[u[better]] = cand[better]
        src[u[better]] = lat.uturn[u[better]]
        return c1, src

    def _relative_offsets(self, j: int, head: _Heading) -> _Heading:
        """On the map, the offset is what this piece's facing says (landed states keep theirs)."""
        mean, cov = head.mean.copy(), head.cov.copy()
        mean[:, 0] = self.facing[j] - self.lat.facing_rad
        cov[:, 0, :] = 0.0
        cov[:, :, 0] = 0.0
        cov[:, 0, 0] = self.obs_var[j]
        return _Heading(mean, cov, head.side)

    def _turned(self, src: IntArray, head: _Heading) -> None:
        """The offset from the centre line after a turn: kept reversed by a U-turn, else anew."""
        moved = np.flatnonzero(src != np.arange(self.n))
        if not moved.size:
            return
        back = np.abs(wrap_angle(self.lat.facing_rad[moved] - self.lat.facing_rad[src[moved]]))
        u = back > 0.75 * np.pi
        head.side[moved[u], 0] *= -1.0
        head.side[moved[~u]] = (0.0, self.model.hallway_half_width_m**2)

    def _land(
        self,
        j: int,
        off: _OffMap,
        off_head: _Heading,
        c1: FloatArray,
        src1: IntArray,
        h1: _Heading,
    ) -> None:
        """Points off the map come back onto it: into ``c1`` (in place), ``src1 = -(h+1)``."""
        if not len(off):
            return
        m = self.model
        cand_pos = self.index.candidates(off.xy)  # (h, w)
        h_idx, col = np.nonzero(cand_pos >= 0)
        pos = cand_pos[h_idx, col]
        q = self.lat.position_xy_m[pos]
        cost = (
            off.cost[h_idx]
            + m.leave_cost
            + self._landing_fit(off, off_head, h_idx, q)
            + self._return_prior(np.hypot(*(q - off.door[h_idx]).T))
        )
        keep = np.isfinite(cost)
        h_idx, pos, cost = h_idx[keep], pos[keep], cost[keep]
        if not h_idx.size:
            return
        lo, hi = self.state_at[pos], self.state_at[pos + 1]
        count = hi - lo
        rep = np.repeat(np.arange(h_idx.size), count)
        state = np.arange(rep.size) - np.repeat(np.cumsum(count) - count, count) + lo[rep]
        code = -(h_idx[rep] + 1)
        cand = cost[rep]
        if RELATIVE:
            hh = h_idx[rep]
            v = off_head.var[hh] + self.obs_var[j]
            r = wrap_angle(self.facing[j] - off_head.offset[hh] - self.lat.facing_rad[state])
            w = m.heading_outlier
            dens = (1 - w) * np.exp(-0.5 * r * r / v) / np.sqrt(2 * np.pi * v) + w / (2 * np.pi)
            cand = cand - np.log(dens)
        before = c1.copy()
        _scatter_min(c1, src1, state, cand, code)
        won = np.flatnonzero(c1 < before)
        if won.size:
            h1.put(won, off_head, -src1[won] - 1)
            h1.side[won] = (0.0, m.hallway_half_width_m**2)

    def _landing_fit(
        self, off: _OffMap, off_head: _Heading, h_idx: IntArray, q: FloatArray
    ) -> FloatArray:
        """How well landing at ``q`` fits where the dead reckoning puts each point.

        A 2-D Gaussian: round, from the motion noise over the travel off the map, and
        stretched across the line from where the device left, by the heading offset's
        uncertainty (a heading error turns the whole stretch about that point).
        """
        m = self.model
        d = q - off.xy[h_idx]
        v = off.xy[h_idx] - off.door[h_idx]
        lever = np.hypot(v[:, 0], v[:, 1])
        n = np.column_stack([-v[:, 1], v[:, 0]]) / np.maximum(lever, 1e-9)[:, None]
        iso = m.landing_sigma_m**2 + m.errors.motion_var_m * off.travel[h_idx]
        across = iso + LEVER * off_head.var[h_idx] * lever**2
        d_across = np.sum(d * n, axis=1)
        d_along2 = np.maximum(np.sum(d * d, axis=1) - d_across**2, 0.0)
        base = m.landing_sigma_m**2
        return np.asarray(
            0.5 * d_along2 / iso
            + 0.5 * d_across**2 / across
            + 0.5 * np.log(iso / base)
            + 0.5 * np.log(across / iso)
        )

    def _return_prior(self, from_door_m: FloatArray) -> FloatArray:
        """Cost of coming back at a distance from where the device left the map.

        A mixture: back through the door it left by (``same_door``, within about
        ``DOOR_SIGMA_M``), or anywhere along the hallways within reach.
        """
        m = self.model
        cell = self.lat.cell_m
        door = cell / (DOOR_SIGMA_M * np.sqrt(2.0 * np.pi))
        door = door * np.exp(-0.5 * (from_door_m / DOOR_SIGMA_M) ** 2)
        anywhere = cell / LANDING_REACH_M
        return np.asarray(-np.log(m.same_door * door / anywhere + (1.0 - m.same_door)))

    def _observe(self, j: int, head: _Heading) -> tuple[FloatArray, _Heading]:
        """The piece's facing against every state's: the cost, and the updated headings.

        Two parts.  The facing: it fits the state's through the offset (a Gaussian of the
        offset's variance and the piece's spread), or it is a sidestep (any facing across
        the hallway, ``heading_outlier`` of the time), which then does not inform the
        offset.  The side: how far from the hallway's centre line the piece takes the
        device, which a hallway keeps within about ``hallway_half_width_m`` (a Kalman
        filter on that offset, the hallway's width its measurement): a sidestep that
        comes back costs little, a stretch that heads away from the hallway a lot.
        """
        m = self.model
        obs_var = self.obs_var[j]
        var = head.var
        unknown = ~np.isfinite(var)
        r = wrap_angle(self.facing[j] - head.offset - self.lat.facing_rad)
        s = np.where(unknown, 1.0, var) + obs_var
        inlier = (1.0 - m.heading_outlier) * np.exp(-0.5 * r * r / s) / np.sqrt(2.0 * np.pi * s)
        if LATERAL:
            side = m.heading_outlier / np.pi * (np.abs(r) <= np.pi / 2)
        else:
            sw = self.swerve_var[j]
            side = m.heading_outlier * np.exp(-0.5 * r * r / sw) / np.sqrt(2.0 * np.pi * sw)
        density = inlier + side + FLOOR / (2.0 * np.pi)
        cost = np.where(unknown, LOG_2PI, -np.log(density))
        gamma = np.where(unknown, 0.0, inlier / density)
        mean, cov = head.mean.copy(), head.cov.copy()
        known = ~unknown
        if known.any():
            k = np.flatnonzero(known)
            col = cov[k, :, 0]  # (h, 4)
            gain = (gamma[k] / s[k])[:, None] * col
            mean[k] += gain * r[k, None]
            cov[k] -= gain[:, :, None] * col[:, None, :]
        if unknown.any():
            u = np.flatnonzero(unknown)
            mean[u, 0] = self.facing[j] - self.lat.facing_rad[u]
            cov[u, 0, :] = 0.0
            cov[u, :, 0] = 0.0
            cov[u, 0, 0] = obs_var
        # the offset from the centre line: moved on by the piece, measured by the hallway
        ell = self.length[j]
        w2 = m.hallway_half_width_m**2
        lateral = np.where(unknown, 0.0, ell * np.sin(r))
        pred = head.side[:, 0] + lateral
        pvar = (
            head.side[:, 1]
            + (ell**2) * np.minimum(s, 1.0) * gamma
            + LATERAL_WALK_M2_PER_M * abs(ell)
        )
        total = pvar + w2
        cost = cost + LATERAL * (0.5 * pred * pred / total + 0.5 * np.log(total / w2))
        gain_l = pvar / total
        side_new = np.column_stack([pred * (1.0 - gain_l), pvar * (1.0 - gain_l)])
        return cost, _Heading(mean, cov, side_new)

    def _move(self, j: int, c1: FloatArray) -> tuple[FloatArray, IntArray]:
        length = self.length[j]
        table = self.ahead if length >= 0 else self.behind
        goal = abs(length)
        sd = float(np.sqrt(self.motion_var[j]))
        k_lo = max(0, int(np.floor((goal - 4.0 * sd) / self.lat.cell_m)))
        k_hi = min(table.source.shape[0] - 1, int(np.ceil((goal + 4.0 * sd) / self.shortest)))
        src = table.source[k_lo : k_hi + 1]
        err = table.distance_m[k_lo : k_hi + 1] - goal
        ext = np.r_[c1, np.inf]
        total = ext[src] + 0.5 * err * err / self.motion_var[j]
        best = np.argmin(total, axis=0)
        cols = np.arange(self.n)
        c2 = total[best, cols] + 0.5 * np.log(2.0 * np.pi * self.motion_var[j])
        s2 = src[best, cols]
        dead = s2 >= self.n
        c2[dead] = np.inf
        s2[dead] = 0
        return c2, s2

    def _off_map(
        self,
        j: int,
        cost: FloatArray,
        head: _Heading,
        off: _OffMap,
        off_head: _Heading,
        c2: FloatArray,
    ) -> _OffMap:
        """The points off the map after piece ``j``: moved on, and newly left from ``cost``.

        Every point pays the off-map cost per metre travelled, more the farther it is from
        the map (rooms are next to hallways), and the prior on how it turned.
        """
        m = self.model
        turn = self._off_turn_cost(j)
        per_m = m.off_map_cost_per_m * self.travel[j]
        best = min(float(c2.min()), float(off.cost.min(initial=np.inf)) + turn + per_m)
        limit = best + BEAM
        leave = np.flatnonzero(
            np.isfinite(head.var) & (cost + m.leave_cost + turn + per_m <= limit)
        )
        stay = np.flatnonzero(off.cost + turn + per_m <= limit)
        xy = np.vstack([off.xy[stay], self.lat.position_xy_m[self.lat.position[leave]]])
        hd = _Heading.concat(off_head.take(stay), head.take(leave))
        cs = np.r_[off.cost[stay], cost[leave] + m.leave_cost] + turn
        tr = np.r_[off.travel[stay], np.zeros(leave.size)] + self.travel[j]
        parent = np.r_[stay, -(leave + 1)]
        door = np.vstack([off.door[stay], self.lat.position_xy_m[self.lat.position[leave]]])
        dl = hd.offset
        dx, dy = self.pieces.dxy_m[j] * m.errors.motion_scale
        c, s = np.cos(-dl), np.sin(-dl)
        moved = xy + np.column_stack([c * dx - s * dy, s * dx + c * dy])
        far = 0.5 * (self._distance_to_map(xy) + self._distance_to_map(moved))
        cs = cs + per_m * (1.0 + far / m.room_depth_m)
        return _dedupe(_OffMap(moved, hd, cs, tr, parent, door))

    def _distance_to_map(self, xy: FloatArray) -> FloatArray:
        """Distance from each point to the nearest position (at most LANDING_REACH_M)."""
        cand = self.index.candidates(xy)
        pos = self.lat.position_xy_m[np.maximum(cand, 0)]
        d = np.hypot(pos[..., 0] - xy[:, None, 0], pos[..., 1] - xy[:, None, 1])
        d = np.where(cand >= 0, d, LANDING_REACH_M)
        return np.asarray(np.minimum(d.min(axis=1, initial=LANDING_REACH_M), LANDING_REACH_M))

    def _off_turn_cost(self, j: int) -> float:
        m = self.model
        s = m.errors.heading_sigma_rad**2 + self.obs_var[j] + (self.obs_var[j - 1] if j else 0.0)
        r = self.rho[j]
        inlier = (1.0 - m.off_turn_rate) * np.exp(-0.5 * r * r / s) / np.sqrt(2.0 * np.pi * s)
        return float(-np.log(inlier + m.off_turn_rate / (2.0 * np.pi)))

    # -- the walk --------------------------------------------------------------------------

    def backtrack(
        self,
        cost: FloatArray,
        off: _OffMap,
        turn_src: list[IntArray],
        move_src: list[IntArray],
        offs: list[_OffMap],
        on_delta: list[FloatArray],
        on_var: list[FloatArray],
    ) -> Decoded:
        k = len(self.pieces)
        best_on = int(np.argmin(cost))
        best_off = int(np.argmin(off.cost)) if len(off) else -1
        on_score = float(cost[best_on])
        off_score = float(off.cost[best_off]) if best_off >= 0 else np.inf
        if not np.isfinite(min(on_score, off_score)):
            raise SnapError("no walk on the map fits the odometry from this start")
        on_map = np.zeros(k, dtype=np.bool_)
        s_from = np.full(k, -1, dtype=np.int64)
        s_to = np.full(k, -1, dtype=np.int64)
        xy_to = np.zeros((k, 2))
        delta = np.zeros(k)
        dvar = np.zeros(k)
        here_on = on_score <= off_score
        state, point = (best_on, -1) if here_on else (-1, best_off)
        xy = self.lat.position_xy_m
        for j in range(k - 1, -1, -1):
            if state >= 0:  # piece j on the map, ending in ``state``
                on_map[j] = True
                s_to[j] = state
                xy_to[j] = xy[self.lat.position[state]]
                s1 = int(move_src[j][state])
                s_from[j] = s1
                delta[j], dvar[j] = on_delta[j][s1], on_var[j][s1]
                src = int(turn_src[j][s1])
                if src >= 0:
                    state, point = src, -1
                else:
                    state, point = -1, -src - 1
            else:  # piece j off the map, ending at ``point`` of offs[j]
                row = offs[j]
                xy_to[j] = row.xy[point]
                delta[j], dvar[j] = row.heading.offset[point], row.heading.var[point]
                parent = int(row.parent[point])
                if parent >= 0:
                    point = parent
                else:
                    state, point = -parent - 1, -1
        # before the first piece: a state, or the start pose off the map (state n)
        start_state = state if state < self.n else -1
        xy_from = np.vstack([xy_to[:1] * 0, xy_to[:-1]])
        if start_state >= 0:
            xy_from[0] = xy[self.lat.position[start_state]]
        else:
            xy_from[0] = xy_to[0] - self._first_off(delta[0])
        xy_from[on_map] = xy[self.lat.position[s_from[on_map]]]
        return Decoded(
            score=min(on_score, off_score),
            on_map=on_map,
            state_from=s_from,
            state_to=s_to,
            xy_from_m=xy_from,
            xy_to_m=xy_to,
            offset_rad=delta,
            offset_var=dvar,
            start_state=int(start_state),
        )

    def _first_off(self, delta: float) -> FloatArray:
        dx, dy = self.pieces.dxy_m[0] * self.model.errors.motion_scale
        c, s = np.cos(-delta), np.sin(-delta)
        return np.array([c * dx - s * dy, s * dx + c * dy])


def _states_by_position(lat: Lattice) -> IntArray:
    """``bounds[p]:bounds[p + 1]`` are the states at position ``p`` (states sorted by it)."""
    return np.searchsorted(lat.position, np.arange(lat.n_positions + 1)).astype(np.int64)


def _scatter_min(
    cost: FloatArray, src: IntArray, dst: IntArray, cand: FloatArray, code: IntArray
) -> None:
    """``cost[dst] = min(cost[dst], cand)`` (in place), ``src[dst] = code`` where it won."""
    if not dst.size:
        return
    order = np.lexsort((cand, dst))
    d, c, k = dst[order], cand[order], code[order]
    first = np.r_[True, d[1:] != d[:-1]]
    d, c, k = d[first], c[first], k[first]
    better = c < cost[d]
    cost[d[better]] = c[better]
    src[d[better]] = k[better]


def _dedupe(off: _OffMap) -> _OffMap:
    """One point per bin of position and offset: the cheapest; at most MAX_OFF_MAP_POINTS."""
    if not len(off):
        return off
    kx = np.floor(off.xy[:, 0] / OFF_BIN_M).astype(np.int64)
    ky = np.floor(off.xy[:, 1] / OFF_BIN_M).astype(np.int64)
    kd = np.round(wrap_angle(off.heading.offset) / OFFSET_BIN_RAD).astype(np.int64)
    order = np.lexsort((off.cost, kd, ky, kx))
    kx, ky, kd = kx[order], ky[order], kd[order]
    first = np.r_[True, (kx[1:] != kx[:-1]) | (ky[1:] != ky[:-1]) | (kd[1:] != kd[:-1])]
    keep = order[first]
    if keep.size > MAX_OFF_MAP_POINTS:
        keep = keep[np.argpartition(off.cost[keep], MAX_OFF_MAP_POINTS)[:MAX_OFF_MAP_POINTS]]
    return off.take(keep)
