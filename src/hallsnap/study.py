"""The robustness study of the paper's section 5.1 (Fig. 4), for every search method.

For each noise cell ``(alpha, beta)`` and each iteration: a seeded random walk on the map,
its noisy trajectory, a snap with each method, and whether the intersections found are the
walk's.  Noise as in the paper: each segment's motion stretched by ``1 + eta``,
``eta ~ U(-alpha, alpha)``, its rotation shifted by ``eps ~ U(-beta, beta)``.  Two levels:

- ``segments``: the paper's model exactly, one segment per hallway (those passed straight
  through included), fed to the search directly;
- ``raw``: a 20 Hz odometry log (turns on the spot, speed variation, stops, sensor noise
  and wobble, and the paper's per-hallway errors on top) that the turn segmentation cuts
  itself, so straight runs merge and some walks become truly ambiguous.  As
  :func:`hallsnap.snap_odometry` does, it also cuts at weak turns (down to
  ``WEAK_TURN_FRACTION`` of the threshold), which the global search may drop again
  (:mod:`hallsnap.search.joins`) and greedy and beam search drop outright.

**Identifiability ceiling.**  For every trajectory the study also counts the walks of the
map (from the true start and heading, as many segments) that fit every observed segment
within the noise bounds: ``|dM / hM - 1| <= alpha`` and ``|dR - hR| <= beta`` (with a
small margin at raw level, where the sensor adds its own).  An ideal decoder with a
uniform prior over those walks is right with probability ``1 / count``; the mean over a
cell's trajectories is the best success rate any method could reach there.  It is
counted on the cuts at the threshold (weak cuts joined).  Where no walk
fits (at raw level the sensor's own error can push the true walk out of the bounds) the
trajectory counts as 0.

Each trajectory's random numbers come from its own generator, spawned from the study's
seed by (cell, iteration), so a table does not depend on how the work is split between
processes.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from hallsnap.corridors import WEAK_TURN_FRACTION, merge_length_m, turn_threshold_rad
from hallsnap.errors import SnapError, excerpt
from hallsnap.geometry import wrap_angle
from hallsnap.map import HallwayMap
from hallsnap.odometry import Odometry
from hallsnap.parallel import Executor, Inline, completed
from hallsnap.search import Method, MetricName, Start, longest_run_m, snap, start_at_node
from hallsnap.search.joins import without_weak_cuts
from hallsnap.search.states import StateSpace, first_moves
from hallsnap.segment import Segment, segment_turns
from hallsnap.simulate import OdometryNoise, random_walk, simulate_walk, walk_headings

__all__ = [
    "RAW_SENSOR",
    "CellSummary",
    "Level",
    "Trial",
    "consistent_walks",
    "method_names",
    "noisy_segments",
    "odometry_of",
    "run_cell",
    "run_study",
    "summarise",
    "trajectory",
    "value_range",
]

RAW_SENSOR = OdometryNoise(
    motion_noise=0.02, rotation_noise_rad=0.001, wobble_rad=0.02, gyro_bias_rad_s=0.0005
)
STRONG_ONLY = "strong"  # a method label's third part: no weak cuts
RAW_MARGIN = (0.03, 0.08)  # the sensor's own error, added to the bounds at raw level


class Level(str, Enum):
    """Where the noise goes: onto the segments directly, or into a raw log."""

    SEGMENTS = "segments"
    RAW = "raw"


@dataclass(frozen=True, slots=True)
class Trial:
    """One trajectory of one cell, snapped by one method."""

    alpha: float
    beta: float
    iteration: int
    method: str
    success: bool
    time_s: float
    consistent: int


def noisy_segments(
    hmap: HallwayMap, walk: Sequence[int], alpha: float, beta: float, rng: np.random.Generator
) -> list[Segment]:
    """The paper's noisy trajectory: one segment per hallway of ``walk``."""
    lengths = np.hypot(*np.diff(hmap.xy_m[np.asarray(walk)], axis=0).T)
    headings = walk_headings(hmap, walk)
    turns = np.r_[0.0, wrap_angle(np.diff(headings))]
    dm = lengths * (1 + rng.uniform(-alpha, alpha, lengths.size))
    dr = turns + rng.uniform(-beta, beta, lengths.size)
    return [
        Segment(k, float(m), float(r), k, k + 1, float(k), float(k + 1))
        for k, (m, r) in enumerate(zip(dm, dr, strict=True))
    ]


def trajectory(
    hmap: HallwayMap,
    walk: Sequence[int],
    alpha: float,
    beta: float,
    rng: np.random.Generator,
    *,
    level: Level,
    rate_hz: float = 20.0,
) -> list[Segment]:
    """The segments a search sees for ``walk`` at the given noise and level."""
    if level is Level.SEGMENTS:
        return noisy_segments(hmap, walk, alpha, beta, rng)
    n = len(walk) - 1
    simulated = simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=RAW_SENSOR,
        rate_hz=rate_hz,
        speed_mps=1.1,
        speed_variation=0.2,
        stop_probability=0.1,
        motion_errors=rng.uniform(-alpha, alpha, n),
        turn_errors_rad=rng.uniform(-beta, beta, n),
    )
    threshold = turn_threshold_rad(hmap)
    return list(
        segment_turns(
            simulated.odometry,
            min_turn_rad=threshold,
            min_length_m=merge_length_m(hmap),
            weak_turn_rad=WEAK_TURN_FRACTION * threshold,
        )
    )


def consistent_walks(
    hmap: HallwayMap,
    segments: Sequence[Segment],
    start: int,
    heading_rad: float,
    alpha: float,
    beta: float,
) -> int:
    """How many walks from ``start`` fit every segment within the bounds.

    At least 1 when the true walk does.  Counted by dynamic programming over arrival
    states: the number of fitting walks ending in each state, after each segment.
    """
    moves = hmap.moves(max_length_m=longest_run_m(segments))
    space = StateSpace.of(hmap, moves)
    dm = np.array([abs(s.length_m) for s in segments])
    dr = np.array([s.turn_rad for s in segments])
    first = first_moves(moves, [Start(start, heading_rad, hmap.xy_m[start])])
    ok = _fits(dm[0], dr[0], first.hm_m, first.hr_rad, alpha, beta)
    count = np.zeros(space.n_states + 1)
    np.add.at(count, space.arrive[first.move[ok]], 1.0)
    src = np.append(space.src, space.n_states)[space.into]
    hm = np.append(space.hm_m, 1.0)[space.into]
    hr = np.append(space.hr_rad, 0.0)[space.into]
    real = space.into < space.src.size
    for k in range(1, len(segments)):
        fit = real & _fits(dm[k], dr[k], hm, hr, alpha, beta)
        count = np.append((count[src] * fit).sum(axis=1), 0.0)
    return round(float(count.sum()))


def _fits(
    dm: float,
    dr: float,
    hm: NDArray[np.float64],
    hr: NDArray[np.float64],
    alpha: float,
    beta: float,
) -> NDArray[np.bool_]:
    return np.asarray(
        (np.abs(dm / hm - 1) <= alpha + 1e-9) & (np.abs(wrap_angle(dr - hr)) <= beta + 1e-9)
    )


def run_cell(
    hmap: HallwayMap,
    alpha: float,
    beta: float,
    iterations: int,
    methods: Sequence[str],
    seed: np.random.SeedSequence,
    *,
    level: Level,
    walk_length: int,
    start: int | None = None,
) -> Iterator[Trial]:
    """Every trial of one cell: ``iterations`` trajectories, each snapped by ``methods``."""
    for i, child in enumerate(seed.spawn(iterations)):
        rng = np.random.default_rng(child)
        walk = random_walk(hmap, walk_length, rng=rng, start=start)
        segments = trajectory(hmap, walk, alpha, beta, rng, level=level)
        heading = float(walk_headings(hmap, walk)[0])
        margin = RAW_MARGIN if level is Level.RAW else (0.0, 0.0)
        plain = without_weak_cuts(segments)
        count = consistent_walks(
            hmap,
            plain,
            walk[0],
            heading,
            alpha + margin[0],
            beta + margin[1],
        )
        starts = start_at_node(hmap, hmap.ids[walk[0]], heading)
        for label in methods:
            method, _, rest = label.partition(":")
            metric, _, cuts = rest.partition(":")
            t0 = time.perf_counter()
            try:
                found = snap(
                    hmap,
                    plain if cuts == STRONG_ONLY else segments,
                    starts,
                    method=method,
                    metric=metric or "relative",
                ).intersections
            except SnapError:
                found = ()
            elapsed = time.perf_counter() - t0
            yield Trial(alpha, beta, i, label, list(found) == list(walk), elapsed, count)


def method_names(text: str) -> list[str]:
    """``"greedy,beam,global:gaussian"`` as a checked list: methods, each with a metric.

    A method alone uses the paper's relative metric.  A third part ``:strong`` (as in
    ``global:relative:strong``) snaps the segments without their weak cuts: the cuts at
    the turn threshold only, as the paper makes them.
    """
    names = [m.strip() for m in text.split(",") if m.strip()]
    if not names:
        raise SnapError(f"methods: expected a comma-separated list of methods, got {text!r}")
    known = {m.value for m in Method}
    metrics = {m.value for m in MetricName}
    for name in names:
        method, _, rest = name.partition(":")
        metric, _, cuts = rest.partition(":")
        if cuts not in ("", STRONG_ONLY):
            raise SnapError(
                f"methods: {name!r}: expected nothing or {STRONG_ONLY!r} after the metric"
            )
        if method not in known:
            raise SnapError(f"methods: expected some of {', '.join(sorted(known))}, got {name!r}")
        if metric and metric not in metrics:
            raise SnapError(
                f"methods: {name!r}: expected a metric of {', '.join(sorted(metrics))}"
            )
    return names


def odometry_of(
    hmap: HallwayMap,
    walk: Sequence[int],
    rng: np.random.Generator,
    *,
    noise: OdometryNoise,
    rate_hz: float,
) -> Odometry:
    """A raw log of ``walk`` with the study's driving, for ``hallsnap simulate``."""
    return simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        rate_hz=rate_hz,
        speed_mps=1.1,
        speed_variation=0.2,
        stop_probability=0.1,
    ).odometry


MAX_VALUES = 1000  # values in one range: a study of 1000 x 1000 cells would run for days


def value_range(
    text: str, name: str, *, upper: float = np.inf, max_count: int = MAX_VALUES
) -> NDArray[np.float64]:
    """``"start:stop:step"`` (stop included) or one number, as an array.

    Every value must be finite, at least 0 and at most ``upper``; at most ``max_count``
    values.

    Examples
    --------
    >>> value_range("0:0.5:0.1", "alpha").round(2).tolist()
    [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    """
    try:
        parts = [float(p) for p in text.split(":")]
    except ValueError:
        parts = []
    usage = (
        f"{name}: expected START:STOP:STEP (STOP >= START >= 0, STEP > 0, at most "
        f"{upper:g}) or a number, got {excerpt(text)}"
    )
    if not parts or not np.isfinite(parts).all() or not 0 <= parts[0] <= parts[-1] <= upper:
        raise SnapError(usage)
    if len(parts) == 1:
        return np.array(parts)
    if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
        raise SnapError(usage)
    count = int(min(np.floor((parts[1] - parts[0]) / parts[2] + 1e-9), max_count)) + 1
    if count > max_count:
        raise SnapError(f"{name}: {excerpt(text)} makes more than {max_count} values")
    return np.asarray(parts[0] + parts[2] * np.arange(count), dtype=np.float64)


def run_study(
    hmap: HallwayMap,
    alphas: Sequence[float],
    betas: Sequence[float],
    iterations: int,
    methods: Sequence[str],
    *,
    level: Level,
    seed: int,
    walk_length: int = 20,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Trial]:
    """Every cell of the study, over a process pool; the same seed gives the same trials.

    ``executor`` (any of :mod:`hallsnap.parallel`'s kind, e.g. a Dask ``Client``) runs
    the cells instead of a pool of ``workers`` processes.  ``progress`` is called with
    the number of cells done after each one.
    """
    cells = [(a, b) for a in alphas for b in betas]
    seeds = np.random.SeedSequence(seed).spawn(len(cells))
    jobs: list[_Job] = [
        (hmap, a, b, iterations, list(methods), s, level, walk_length)
        for (a, b), s in zip(cells, seeds, strict=True)
    ]
    workers = workers or os.cpu_count() or 1
    if executor is not None:
        return _run_cells(executor, jobs, progress)
    if workers == 1:
        return _run_cells(Inline(), jobs, progress)
    with ProcessPoolExecutor(max_workers=workers, mp_context=_context()) as pool:
        return _run_cells(pool, jobs, progress)


def _run_cells(
    executor: Executor, jobs: Sequence[_Job], progress: Callable[[int], None] | None
) -> list[Trial]:
    out: list[list[Trial]] = [[] for _ in jobs]
    for done, (k, future) in enumerate(completed(executor, _cell, jobs), start=1):
        out[k] = future.result()
        if progress:
            progress(done)
    return [t for cell in out for t in cell]


_Job = tuple[HallwayMap, float, float, int, list[str], np.random.SeedSequence, Level, int]


def _cell(job: _Job) -> list[Trial]:
    hmap, a, b, iterations, methods, seed, level, walk_length = job
    return list(
        run_cell(hmap, a, b, iterations, methods, seed, level=level, walk_length=walk_length)
    )


def _context() -> multiprocessing.context.BaseContext:
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return multiprocessing.get_context(method)


@dataclass(frozen=True, slots=True)
class CellSummary:
    """One (alpha, beta, method) cell: success rate, mean time, and the ceiling."""

    alpha: float
    beta: float
    method: str
    success_rate: float
    mean_time_s: float
    ceiling: float
    trials: int


def summarise(trials: Sequence[Trial]) -> list[CellSummary]:
    """Success rate per cell and method, with the cell's identifiability ceiling."""
    groups: dict[tuple[float, float, str], list[Trial]] = {}
    for t in trials:
        groups.setdefault((t.alpha, t.beta, t.method), []).append(t)
    return [
        CellSummary(
            a,
            b,
            m,
            float(np.mean([t.success for t in g])),
            float(np.mean([t.time_s for t in g])),
            float(np.mean([1.0 / t.consistent if t.consistent else 0.0 for t in g])),
            len(g),
        )
        for (a, b, m), g in groups.items()
    ]
