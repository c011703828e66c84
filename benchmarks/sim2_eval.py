"""Simulated walks from two generators, with and without rooms: what the snap makes of them.

Issue 17's simulated "before" table.  Run from the repository root::

    python benchmarks/sim2_eval.py                      # 8 walks per cell (a few minutes)
    python benchmarks/sim2_eval.py --walks 100 --jobs 2 --readme

Generators (``--generators``):

- ``hallsnap``: the project's own, :func:`hallsnap.simulate.simulate_walk` with the
  robustness study's raw-level settings (:func:`sim2.hallsnap_walk`; without rooms the very
  logs of ``hallsnap study --level raw``): the paper's errors per hallway and per turn,
  turns on the spot, 20 Hz;
- ``vehicle`` and ``pedestrian``: :mod:`sim2`, errors per straight run, turns as arcs,
  stops, a weaving vehicle at 10 Hz, or a step log at about 2 Hz with stride noise and
  drift.

For each map (``--maps``, bundled), noise (``paper``: eta +-25 %, eps +-0.8 rad; ``mild``:
+-10 %, +-0.3 rad) and rooms (``no``; ``yes``: half of the walk's hallways of 6 m or more
get a room beside them, visited the first time the walk passes, :func:`sim2.plan_rooms`),
``--walks`` seeded random walks of ``--hallways`` hallways (:func:`hallsnap.simulate.
random_walk`; walk ``w`` draws from the same generator in every cell, seeded as the study
seeds its one cell, so a cell without rooms on the ``hallsnap`` generator at the paper's
noise has the walks of ``benchmarks/raw_ceiling.py``).  Each log is snapped from its true
start (the first intersection and hallway) by :func:`hallsnap.snap_odometry` as
``hallsnap snap`` calls it (every default; ``excursions="auto"``), and with
``excursions=False`` and ``excursions=True``.  Per cell and snap:

- **exact**: the share of walks whose route (:func:`hallsnap.pipeline.route_ids`) is the
  walk's intersections, in order;
- **within 2 m**: the mean over walks of the share of samples within 2 m of the truth;
- **left**: the share of walks whose snap left the map at all (an excursion).

Without rooms, also the **MAP decoder, length unknown** of ``raw_ceiling.py`` (the most
probable walk of any length given the segments, from the true start): on the ``hallsnap``
generator with that script's model unchanged; on :mod:`sim2`'s with its motion model
changed to sim2's (one uniform error per straight run instead of one per hallway) and a
Gaussian for the rest (arcs, stops, strides: its bias and spread, ``share * run + metres``,
fitted to the same generator's walks without per-run errors, ``--fit-walks`` of them).
Its rotation model is the script's (a uniform error per turn and 0.04 rad of sensor
spread: sim2's own is about 0.03 rad).  It has no rooms, so it is left out with them.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr  # type: ignore[import-untyped]

import hallsnap
from hallsnap import HallwayMap
from hallsnap.corridors import WEAK_TURN_FRACTION, merge_length_m, turn_threshold_rad
from hallsnap.evaluate import evaluate
from hallsnap.geometry import wrap_angle
from hallsnap.io import read_map
from hallsnap.pipeline import route_ids
from hallsnap.search.joins import decide
from hallsnap.segment import Segment, segment_turns
from hallsnap.simulate import random_walk, walk_headings

sys.path.insert(0, str(Path(__file__).resolve().parent))
import raw_ceiling  # next to this script
import sim2
from readme_table import measured, replace_section

FloatArray = NDArray[np.float64]
SECTION = "sim2-eval"
README = Path(__file__).resolve().parent / "README.md"
GENERATORS = ("hallsnap", "vehicle", "pedestrian")
NOISE = {"paper": (0.25, 0.8), "mild": (0.10, 0.3)}
ROOMS = ("no", "yes")
MODES: tuple[bool | Literal["auto"], ...] = ("auto", False, True)
ROOM_SHARE = 0.5  # with rooms: the share of a walk's hallways (of 6 m or more) with a room
FIT_SEED = 1017  # the sensor fits' walks: a seed of their own, so no cell's walks are reused


@dataclass(frozen=True, slots=True)
class Cell:
    generator: str
    map: str
    noise: str
    rooms: str


@dataclass(frozen=True, slots=True)
class Outcome:
    """One walk of one cell: per snap mode, exact / within 2 m / left the map; the MAP's."""

    exact: tuple[bool, ...]
    within_2m: tuple[float, ...]
    left: tuple[bool, ...]
    map_exact: bool | None
    visits: int
    in_room: float
    samples: int
    snap_s: float


@functools.cache
def bundled(name: str) -> HallwayMap:
    with resources.as_file(resources.files("hallsnap") / "data" / f"{name}.json") as p:
        return read_map(p)


def simulate(cell: Cell, walk: list[int], rng: np.random.Generator) -> sim2.SimWalk:
    """The walk's log from the cell's generator, with rooms if the cell has them."""
    hmap = bundled(cell.map)
    alpha, beta = NOISE[cell.noise]
    rooms = sim2.plan_rooms(hmap, walk, rng, share=ROOM_SHARE) if cell.rooms == "yes" else None
    if cell.generator == "hallsnap":
        return sim2.hallsnap_walk(hmap, walk, rng=rng, alpha=alpha, beta=beta, rooms=rooms)
    motion = sim2.VEHICLE if cell.generator == "vehicle" else sim2.PEDESTRIAN
    errors = sim2.Errors(alpha, beta)
    return sim2.simulate(hmap, walk, rng=rng, errors=errors, motion=motion, rooms=rooms)


def segments(hmap: HallwayMap, odometry: hallsnap.Odometry) -> list[Segment]:
    """The log's segments as ``snap_odometry`` cuts them for the global search."""
    threshold = turn_threshold_rad(hmap)
    return list(
        segment_turns(
            odometry,
            min_turn_rad=threshold,
            min_length_m=merge_length_m(hmap),
            weak_turn_rad=WEAK_TURN_FRACTION * threshold,
        )
    )


def walk_rngs(seed: int, walks: int) -> Iterator[np.random.Generator]:
    """One generator per walk, as the study seeds the walks of its one cell."""
    for child in np.random.SeedSequence(seed).spawn(1)[0].spawn(walks):
        yield np.random.default_rng(child)


# -- the MAP decoder of raw_ceiling.py, with sim2's motion model -------------------------


@dataclass(frozen=True, slots=True)
class MotionFit:
    """A segment's length less its run's, as a Gaussian: ``bias_m``, ``share * run + m``."""

    bias_m: float
    share: float
    metres: float


@functools.cache
def motion_fit(generator: str, map_name: str, walks: int, hallways: int) -> MotionFit:
    """sim2's segment length errors without per-run errors, on walks cut right."""
    hmap = bundled(map_name)
    errors, runs = [], []
    for rng in walk_rngs(FIT_SEED, walks):
        walk = random_walk(hmap, hallways, rng=rng)
        sim = _noise_free(Cell(generator, map_name, "paper", "no"), walk, rng)
        run = true_runs(hmap, walk)
        segs = list(decide(segments(hmap, sim.odometry)))
        if len(segs) == len(run):
            errors += [s.length_m - h for s, h in zip(segs, run, strict=True)]
            runs += list(run)
    e, h = np.array(errors), np.array(runs)
    spread = np.abs(e - e.mean()) * np.sqrt(np.pi / 2)  # E|x| of a Gaussian is sigma sqrt(2/pi)
    share, metres = np.linalg.lstsq(np.column_stack([h, np.ones_like(h)]), spread, rcond=None)[0]
    if share < 0:  # no growth with the run's length: a constant spread
        share, metres = 0.0, float(spread.mean())
    return MotionFit(float(e.mean()), float(share), max(float(metres), 0.01))


def _noise_free(cell: Cell, walk: list[int], rng: np.random.Generator) -> sim2.SimWalk:
    motion = sim2.VEHICLE if cell.generator == "vehicle" else sim2.PEDESTRIAN
    return sim2.simulate(bundled(cell.map), walk, rng=rng, errors=sim2.NO_ERRORS, motion=motion)


def true_runs(hmap: HallwayMap, walk: list[int]) -> list[float]:
    """The length of each straight run of ``walk`` (hallways between turns)."""
    lengths = np.hypot(*np.diff(hmap.xy_m[np.asarray(walk)], axis=0).T)
    turns = np.abs(wrap_angle(np.diff(walk_headings(hmap, walk)))) > 1e-6
    starts = np.r_[0, np.flatnonzero(turns) + 1, lengths.size]
    return [float(lengths[a:b].sum()) for a, b in itertools.pairwise(starts)]


def per_run_density(total_m: float, alpha: float, fit: MotionFit) -> tuple[FloatArray, FloatArray]:
    """log p(logged length) of a run of ``total_m``: ``U(+-alpha)`` of it, then the fit."""
    sigma = fit.share * total_m + fit.metres
    lo, hi = total_m * (1 - alpha) + fit.bias_m, total_m * (1 + alpha) + fit.bias_m
    x = np.linspace(lo - 6 * sigma, hi + 6 * sigma, raw_ceiling.GRID_POINTS)
    if hi - lo < 1e-9:
        density = np.exp(-0.5 * ((x - lo) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    else:
        density = (ndtr((x - lo) / sigma) - ndtr((x - hi) / sigma)) / (hi - lo)
    return x, np.asarray(np.log(np.maximum(density, 1e-300)), dtype=np.float64)


@functools.cache
def run_model(
    generator: str, map_name: str, noise: str, fit_walks: int, hallways: int
) -> raw_ceiling.RunModel:
    """raw_ceiling's model for the cell: as it is for ``hallsnap``, per run for sim2."""
    hmap = bundled(map_name)
    alpha = NOISE[noise][0]
    model = raw_ceiling.RunModel.of(hmap, alpha)
    if generator == "hallsnap":
        return model
    fit = motion_fit(generator, map_name, fit_walks, hallways)
    totals = np.zeros(len(model.densities))
    totals[model.shape] = model.moves.length_m
    return replace(model, densities=[per_run_density(t, alpha, fit) for t in totals])


def map_decoder_exact(cell: Cell, walk: list[int], segs: list[Segment], args: Namespace) -> bool:
    """Whether raw_ceiling's MAP decoder, length unknown, finds ``walk`` from ``segs``."""
    model = run_model(cell.generator, cell.map, cell.noise, args.fit_walks, args.hallways)
    heading = float(walk_headings(bundled(cell.map), walk)[0])
    beta = NOISE[cell.noise][1]
    _, found = raw_ceiling.decode(
        model, list(decide(segs)), walk[0], heading, beta, walk_length=None
    )
    return bool(found == walk)


# -- one walk ------------------------------------------------------------------------------

Namespace = argparse.Namespace


def route(match: hallsnap.PathMatch) -> list[str]:
    """The match's route (:func:`route_ids`), a place repeated in a row listed once.

    An excursion from an intersection back to it (a room visit there) lists it twice.
    """
    ids = route_ids(match)
    return [v for k, v in enumerate(ids) if k == 0 or v != ids[k - 1]]


def run_walk(cell: Cell, w: int, args: Namespace) -> Outcome:
    """Walk ``w`` of ``cell``: simulated, snapped three ways, decoded by the MAP decoder."""
    hmap = bundled(cell.map)
    rng = list(walk_rngs(args.seed, args.walks))[w]
    walk = random_walk(hmap, args.hallways, rng=rng)
    sim = simulate(cell, walk, rng)
    heading = float(walk_headings(hmap, walk)[0])
    starts = hallsnap.start_at_node(hmap, hmap.ids[walk[0]], heading)
    truth = [hmap.ids[i] for i in walk]
    t = sim.odometry.t
    exact, within, left = [], [], []
    tic = time.process_time()
    for mode in MODES:
        match = hallsnap.snap_odometry(hmap, sim.odometry, starts, excursions=mode)
        p = match.path
        exact.append(route(match) == truth)
        within.append(evaluate(p.t, p.x, p.y, t, sim.x, sim.y).within_2m)
        left.append(any(s.off_map for s in match.result.segments))
    snap_s = time.process_time() - tic
    map_ok = None
    if cell.rooms == "no" and not args.no_map_decoder:
        map_ok = map_decoder_exact(cell, walk, segments(hmap, sim.odometry), args)
    return Outcome(
        tuple(exact),
        tuple(within),
        tuple(left),
        map_ok,
        sim.visits,
        float(sim.in_room.mean()),
        t.size,
        snap_s,
    )


# -- the table -----------------------------------------------------------------------------


def cells(args: Namespace) -> list[Cell]:
    return [
        Cell(g, m, n, r)
        for g in args.generators
        for m in args.maps
        for n in args.noise
        for r in args.rooms
    ]


def _task(job: tuple[Cell, int, Namespace]) -> tuple[Cell, Outcome]:
    cell, w, args = job
    return cell, run_walk(cell, w, args)


def row(cell: Cell, found: list[Outcome]) -> str:
    n = len(found)
    parts = []
    for k in range(len(MODES)):
        exact = 100 * np.mean([o.exact[k] for o in found])
        within = 100 * np.mean([o.within_2m[k] for o in found])
        left = 100 * np.mean([o.left[k] for o in found])
        parts.append(f"{exact:.0f} · {within:.1f} · {left:.0f}")
    decoded = [o.map_exact for o in found if o.map_exact is not None]
    map_cell = f"{100 * np.mean(decoded):.0f}" if decoded else "—"
    visits = np.mean([o.visits for o in found])
    rooms = f"{visits:.1f} ({100 * np.mean([o.in_room for o in found]):.0f} %)"
    return (
        f"| {cell.generator} | {cell.map} | {cell.noise} | {rooms} | {n} | "
        + " | ".join(parts)
        + f" | {map_cell} |"
    )


def table(results: dict[Cell, list[Outcome]]) -> list[str]:
    lines = [
        "| generator | map | noise | room visits per walk (samples in rooms) | walks "
        "| default (`auto`): exact · within 2 m · left | `excursions=False` "
        "| `excursions=True` | MAP, length unknown: exact |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [row(cell, found) for cell, found in results.items()]
    return lines


def parse(argv: list[str] | None) -> Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", type=int, default=8, help="walks per cell (default 8)")
    ap.add_argument("--hallways", type=int, default=20, help="hallways per walk (default 20)")
    ap.add_argument("--maps", default="office,grid8")
    ap.add_argument("--generators", default=",".join(GENERATORS))
    ap.add_argument("--noise", default=",".join(NOISE))
    ap.add_argument("--rooms", default=",".join(ROOMS))
    ap.add_argument("--seed", type=int, default=1, help="as the study's --seed (default 1)")
    ap.add_argument("--fit-walks", type=int, default=40, help="walks for sim2's MAP motion fit")
    ap.add_argument("--no-map-decoder", action="store_true", help="leave the MAP column out")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--readme", action="store_true", help="write the table into README.md")
    args = ap.parse_args(argv)
    for name, known in (
        ("maps", ("office", "grid8", "corridors")),
        ("generators", GENERATORS),
        ("noise", tuple(NOISE)),
        ("rooms", ROOMS),
    ):
        chosen = [s for s in getattr(args, name).split(",") if s]
        if not chosen or set(chosen) - set(known):
            ap.error(f"--{name}: expected some of {', '.join(known)}, got {getattr(args, name)}")
        setattr(args, name, chosen)
    if min(args.walks, args.hallways, args.fit_walks, args.jobs) < 1:
        ap.error("--walks, --hallways, --fit-walks and --jobs must be at least 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    tic = time.perf_counter()
    jobs = [(cell, w, args) for cell in cells(args) for w in range(args.walks)]
    results: dict[Cell, list[Outcome]] = {cell: [] for cell in cells(args)}
    if args.jobs == 1:
        done: Iterator[tuple[Cell, Outcome]] = map(_task, jobs)
        for cell, outcome in done:
            results[cell].append(outcome)
    else:
        with ProcessPoolExecutor(args.jobs) as pool:
            for cell, outcome in pool.map(_task, jobs, chunksize=max(1, args.walks // 2)):
                results[cell].append(outcome)
    lines = table(results)
    fits = [
        f"{g} on {m}: bias {f.bias_m:+.2f} m, spread {f.share:.3f} x run + {f.metres:.2f} m"
        for g in args.generators
        if g != "hallsnap" and not args.no_map_decoder and "no" in args.rooms
        for m in args.maps
        for f in [motion_fit(g, m, args.fit_walks, args.hallways)]
    ]
    took = time.perf_counter() - tic
    notes = [
        "",
        f"{args.walks} walks of {args.hallways} hallways per cell, seed {args.seed}; "
        f"{took:.0f} s with {args.jobs} process(es).",
    ]
    if fits:
        notes.append("sim2's motion fits for the MAP decoder: " + "; ".join(fits) + ".")
    text = "\n".join([measured(), "", *lines, *notes])
    print(text)
    if args.readme:
        replace_section(README, SECTION, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
