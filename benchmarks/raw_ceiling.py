"""The best success rate any search can reach on the robustness study's raw-level walks.

At raw level (``hallsnap study --level raw``) a walk of 20 hallways is logged at 20 Hz and
cut by the segmentation, so that a segment is a straight run of one hallway or more.  The
study's ``ceiling`` column is the success rate of picking uniformly among the walks within
the noise bounds (a weak decoder), and counts a walk as 0 when the true walk falls outside
them: it is not a bound, and the default search beats it by 19-55 points.  This script
computes one from the exact probability model of those walks:

- **walk** (:func:`hallsnap.simulate.random_walk`): a uniformly random hallway at every
  intersection but the one arrived by (a U-turn only at a dead end); the start and its
  first hallway are given, as they are to the searches;
- **motion**: hallway ``i`` is logged ``1 + eta_i`` times its length, ``eta_i ~ U(-alpha,
  alpha)``, so a segment of run ``h_1 .. h_k`` has length ``sum h_i (1 + eta_i)``, whose
  density is the convolution of uniforms (computed on a grid), widened by a small Gaussian
  for the sensor (``MOTION_SENSOR``);
- **rotation**: a turn is logged ``eps ~ U(-beta, beta)`` off, a hallway driven straight
  on has no such error (:func:`hallsnap.simulate.simulate_walk`), both with the sensor's
  own spread ``ROTATION_SENSOR_RAD`` (noise, wobble, gyro bias); so every cut is a turn,
  weak cuts included.

For the observed segments, the posterior probability of each walk from the known start is
``prior(walk) * prod_k p(segment k | its run and turn)``, summed (forward algorithm) and
maximised (Viterbi) exactly by dynamic programming over arrival states and the number of
hallways walked so far (the study's walks have 20).  Then:

- **Bayes ceiling** = the mean over walks of ``max_w P(w | segments)``: on average the most
  probable walk is right with that probability, and no decoder that reads the segments'
  lengths and turns is right more often;
- **MAP decoder**: the success rate of returning that walk;
- **MAP, length unknown**: the most probable walk of any length (hallsnap's searches are
  not told the length; an empirical rate, not a bound).

The model conditions on a segmentation that cuts at every turn and nowhere else.  A walk
cut otherwise (its segments are not one per turn: a 45-degree turn read below the weak
threshold, a turn cut twice, a cut misplaced) counts 1 in the ceiling, so that it stays a
bound, and is reported, with how many of them the default search still gets right.  The
segmentation's own probability is left out, and the sensor spreads are estimates.

Run from the repository root, with the study's walks (``hallsnap study MAP --alpha
0.25:0.25:0.1 --beta 0.8:0.8:0.1 --iterations 300 --level raw --seed 1``: same seed, same
walks)::

    python benchmarks/raw_ceiling.py [--walks 300] [--maps office,grid8,corridors]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr  # type: ignore[import-untyped]

from hallsnap import HallwayMap, Segment, snap, start_at_node
from hallsnap.geometry import wrap_angle
from hallsnap.io import read_map
from hallsnap.map import Moves
from hallsnap.search.joins import decide
from hallsnap.search.states import StateSpace, state_nodes
from hallsnap.simulate import random_walk, walk_headings
from hallsnap.study import Level, trajectory

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MOTION_SENSOR = (0.005, 0.05)  # spread of a segment's logged length: share of it, metres
ROTATION_SENSOR_RAD = 0.04  # spread of a segment's logged turn from the sensor alone
WALK_LENGTH = 20
GRID_POINTS = 4001


@dataclass(frozen=True)
class RunModel:
    """The study's walk prior and noise over the runs (moves) and transitions of a map."""

    moves: Moves
    space: StateSpace
    hallways: IntArray  # per move: how many hallways it walks
    shape: IntArray  # per move: which distinct run of hallway lengths it is
    densities: list[tuple[FloatArray, FloatArray]]  # per shape: motion_log_density
    passing: FloatArray  # per move: log P(going straight on where it passes through)
    log_prior: FloatArray  # per transition: log P(taking that run from that state)
    turns: NDArray[np.bool_]  # per transition: the run starts with a turn

    @classmethod
    def of(cls, hmap: HallwayMap, alpha: float) -> RunModel:
        moves = hmap.moves()
        space = StateSpace.of(hmap, moves)
        degree = np.bincount(hmap.hallways.ravel(), minlength=len(hmap))
        log_options = np.log(np.maximum(degree - 1, 1))
        keys: dict[tuple[float, ...], int] = {}
        shape = np.empty(len(moves), dtype=np.int64)
        hallways = np.empty(len(moves), dtype=np.int64)
        passing = np.empty(len(moves))
        for k in range(len(moves)):
            nodes = np.asarray(moves.nodes[k])
            lengths = np.hypot(*np.diff(hmap.xy_m[nodes], axis=0).T)
            shape[k] = keys.setdefault(tuple(np.round(lengths, 6)), len(keys))
            hallways[k] = lengths.size
            passing[k] = -log_options[nodes[1:-1]].sum()
        here = state_nodes(hmap)[space.src]
        back = moves.second[space.move] == hmap.hallways.ravel()[space.src]  # a U-turn
        choice = np.where(~back | (degree[here] == 1), -log_options[here], -np.inf)
        return cls(
            moves,
            space,
            hallways,
            shape,
            [motion_log_density(np.array(s), alpha) for s in keys],
            passing,
            choice + passing[space.move],
            np.abs(space.hr_rad) > 1e-6,
        )

    def motion(self, dm_m: FloatArray) -> FloatArray:
        """log p(segment lengths ``dm_m`` | each move), shape (segments, moves)."""
        out = np.empty((dm_m.size, len(self.moves)))
        for k, (x, log_p) in enumerate(self.densities):
            out[:, self.shape == k] = np.interp(dm_m, x, log_p, left=-np.inf, right=-np.inf)[
                :, None
            ]
        return out


def motion_log_density(lengths_m: FloatArray, alpha: float) -> tuple[FloatArray, FloatArray]:
    """log p(logged length) for a run of hallways ``lengths_m``, on a grid ``(x, log p)``."""
    total = float(lengths_m.sum())
    sigma = MOTION_SENSOR[0] * total + MOTION_SENSOR[1]
    lo, hi = total * (1 - alpha) - 6 * sigma, total * (1 + alpha) + 6 * sigma
    x = np.linspace(lo, hi, GRID_POINTS)
    step = x[1] - x[0]
    density = np.exp(-0.5 * ((x - 0.5 * (lo + hi)) / sigma) ** 2)
    for h in lengths_m:
        box = np.ones(max(1, round(2 * alpha * h / step)))
        density = np.convolve(density, box / box.sum(), mode="same")
    density /= density.sum() * step
    with np.errstate(divide="ignore"):
        return x, np.log(density)


def rotation_log_density(
    error_rad: FloatArray, turn: NDArray[np.bool_], beta: float
) -> FloatArray:
    """log p(turn read ``error_rad`` off): uniform and sensor for a turn, sensor alone else."""
    s = ROTATION_SENSOR_RAD
    box = np.log(np.maximum(ndtr((error_rad + beta) / s) - ndtr((error_rad - beta) / s), 1e-300))
    straight = -0.5 * (error_rad / s) ** 2 - np.log(s * np.sqrt(2 * np.pi))
    return np.asarray(np.where(turn, box - np.log(2 * beta), straight), dtype=np.float64)


@dataclass
class Lattice:
    """Best and summed log-probabilities per (arrival state, hallways walked so far)."""

    best: FloatArray
    total: FloatArray
    pointers: list[tuple[IntArray, IntArray, IntArray]]  # per step: keys, transition, count
    origin: dict[tuple[int, int], int]  # (state, count) after the first step: its move


def decode(
    model: RunModel,
    segments: list[Segment],
    start: int,
    heading_rad: float,
    beta: float,
    *,
    walk_length: int | None,
) -> tuple[float, list[int]]:
    """``max_w P(w | segments)`` and the walk that attains it; ``(nan, [])`` if none fits.

    With ``walk_length`` the walks are those of that many hallways; with ``None``, of any.
    """
    counts = 1 if walk_length is None else walk_length + 1
    steps = model.hallways if walk_length is not None else np.zeros_like(model.hallways)
    dm = np.array([s.length_m for s in segments])
    dr = np.array([s.turn_rad for s in segments])
    motion = model.motion(dm)
    lattice = _first(model, motion[0], dr[0], start, heading_rad, beta, steps, counts)
    for k in range(1, len(segments)):
        if not _advance(model, lattice, motion[k], dr[k], beta, steps, counts):
            return np.nan, []
    final = slice(None) if walk_length is None else slice(walk_length, walk_length + 1)
    best, total = lattice.best[:, final], lattice.total[:, final]
    if not np.isfinite(best).any():
        return np.nan, []
    state, c = (int(v) for v in np.unravel_index(int(np.argmax(best)), best.shape))
    p_best = float(np.exp(best.max() - np.logaddexp.reduce(total.ravel())))
    return p_best, _walk(model, lattice, start, state, c + (walk_length or 0), counts)


def _first(
    model: RunModel,
    motion: FloatArray,
    dr_rad: float,
    start: int,
    heading_rad: float,
    beta: float,
    steps: IntArray,
    counts: int,
) -> Lattice:
    """The first segment: from the start along its heading (given), so no turn."""
    moves = model.moves
    first = np.flatnonzero(
        (moves.start == start) & (np.abs(wrap_angle(moves.heading_out_rad - heading_rad)) < 1e-6)
    )
    turn = rotation_log_density(np.array([wrap_angle(dr_rad)]), np.array([False]), beta)[0]
    value = motion[first] + turn + model.passing[first]
    arrive, cols = model.space.arrive[first], steps[first]
    keep = cols < counts
    best = np.full((model.space.n_states, counts), -np.inf)
    total = best.copy()
    np.maximum.at(best, (arrive[keep], cols[keep]), value[keep])
    np.logaddexp.at(total, (arrive[keep], cols[keep]), value[keep])
    order = np.argsort(value[keep], kind="stable")  # the best first move last, so it stays
    kept = zip(arrive[keep][order], cols[keep][order], first[keep][order], strict=True)
    origin = {(int(a), int(c)): int(m) for a, c, m in kept}
    return Lattice(best, total, [], origin)


def _advance(
    model: RunModel,
    lattice: Lattice,
    motion: FloatArray,
    dr_rad: float,
    beta: float,
    steps: IntArray,
    counts: int,
) -> bool:
    """One more segment over every transition; False if no walk fits any more."""
    space = model.space
    rotation = rotation_log_density(wrap_angle(dr_rad - space.hr_rad), model.turns, beta)
    # every segment after the first starts at a cut, which going straight on cannot make
    step = np.where(model.turns, motion[space.move] + rotation + model.log_prior, -np.inf)
    c_to = np.arange(counts)[None, :] + steps[space.move][:, None]  # (transitions, counts)
    best = lattice.best[space.src] + step[:, None]
    t_idx, c_idx = np.nonzero((c_to < counts) & np.isfinite(best))
    if t_idx.size == 0:
        return False
    dest, count = space.dest[t_idx], c_to[t_idx, c_idx]
    value = best[t_idx, c_idx]
    summed = lattice.total[space.src[t_idx], c_idx] + step[t_idx]
    lattice.best = np.full_like(lattice.best, -np.inf)
    lattice.total = np.full_like(lattice.total, -np.inf)
    np.maximum.at(lattice.best, (dest, count), value)
    np.logaddexp.at(lattice.total, (dest, count), summed)
    key = dest * counts + count
    order = np.lexsort((-value, key))
    head = order[np.r_[True, key[order][1:] != key[order][:-1]]]
    lattice.pointers.append((key[head], t_idx[head], c_idx[head]))
    return True


def _walk(
    model: RunModel, lattice: Lattice, start: int, state: int, count: int, counts: int
) -> list[int]:
    """The intersections of the best walk ending in ``state`` after ``count`` hallways."""
    runs = []
    for keys, transition, before in reversed(lattice.pointers):
        at = int(np.searchsorted(keys, state * counts + count))
        assert keys[at] == state * counts + count, "a state on the best path has no pointer"
        t = int(transition[at])
        runs.append(int(model.space.move[t]))
        state, count = int(model.space.src[t]), int(before[at])
    runs.append(lattice.origin[(state, count)])
    walk = [start]
    for m in reversed(runs):
        walk.extend(list(model.moves.nodes[m])[1:])
    return walk


@dataclass
class Tally:
    """Per map: the ceiling's sum, and successes per decoder, over the walks."""

    walks: int = 0
    ceiling: float = 0.0
    broken: int = 0  # walks whose segments the model cannot explain
    broken_solved: int = 0  # ... of which the default search still gets right
    solved_right: int = 0  # walks cut right that the default search gets right
    hits: dict[str, int] = field(
        default_factory=lambda: {"map": 0, "free": 0, "gaussian": 0, "relative": 0}
    )

    def row(self, name: str) -> str:
        n, h = self.walks, self.hits
        cells = [100 * self.ceiling / n] + [100 * h[k] / n for k in h]
        return f"| {name} | " + " | ".join(f"{c:.1f} %" for c in cells) + " |"


def tally(hmap: HallwayMap, args: argparse.Namespace) -> Tally:
    """The study's walks on ``hmap``, each decoded exactly and snapped by the searches."""
    model = RunModel.of(hmap, args.alpha)
    out = Tally()
    for child in np.random.SeedSequence(args.seed).spawn(1)[0].spawn(args.walks):
        rng = np.random.default_rng(child)  # as the study's one cell draws them
        walk = random_walk(hmap, WALK_LENGTH, rng=rng)
        segs = trajectory(hmap, walk, args.alpha, args.beta, rng, level=Level.RAW)
        headings = walk_headings(hmap, walk)
        cuts = list(decide(segs))
        p_best, best = decode(
            model, cuts, walk[0], headings[0], args.beta, walk_length=WALK_LENGTH
        )
        _, free = decode(model, cuts, walk[0], headings[0], args.beta, walk_length=None)
        starts = start_at_node(hmap, hmap.ids[walk[0]], float(headings[0]))
        found = {
            metric: list(snap(hmap, segs, starts, method="global", metric=metric).intersections)
            for metric in ("gaussian", "relative")
        }
        true_turns = int(np.sum(np.abs(wrap_angle(np.diff(headings))) > 1e-6))
        broken = len(cuts) != true_turns + 1 or np.isnan(p_best)
        out.walks += 1
        out.ceiling += 1.0 if broken else p_best  # a broken walk: any method may be right
        out.broken += broken
        out.broken_solved += broken and found["gaussian"] == walk
        out.solved_right += not broken and found["gaussian"] == walk
        out.hits["map"] += best == walk
        out.hits["free"] += free == walk
        for metric, path in found.items():
            out.hits[metric] += path == walk
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--walks", type=int, default=300)
    parser.add_argument("--alpha", type=float, default=0.25)
    parser.add_argument("--beta", type=float, default=0.8)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--maps", default="office,grid8,corridors")
    args = parser.parse_args()
    print(f"motion +-{args.alpha:.0%}, rotation +-{args.beta} rad, {args.walks} walks of 20, raw")
    print(
        "| map | Bayes ceiling | MAP decoder | MAP, length unknown "
        "| global:gaussian (default) | global (paper's metric) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for name in args.maps.split(","):
        tic = time.perf_counter()
        with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
            out = tally(read_map(p), args)
        print(out.row(name), flush=True)
        right = out.walks - out.broken
        print(
            f"{name}: {out.broken} of {out.walks} walks cut so that the model cannot explain "
            f"them (counted 1 in the ceiling; the default search gets {out.broken_solved} "
            f"right); on the {right} cut right, ceiling "
            f"{100 * (out.ceiling - out.broken) / right:.1f} %, default search "
            f"{100 * out.solved_right / right:.1f} %; {time.perf_counter() - tic:.1f} s",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
