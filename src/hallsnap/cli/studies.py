"""``hallsnap simulate`` and ``hallsnap study``."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hallsnap.cli.common import (
    _executor,
    _load_map,
    _outputs,
    _plots_available,
    _wrote,
)
from hallsnap.errors import SnapError
from hallsnap.io.odometry_csv import write_odometry_csv
from hallsnap.map import HallwayMap
from hallsnap.outputs import SIMULATE_FILES, STUDY_FILES
from hallsnap.parallel import core_count
from hallsnap.simulate import OdometryNoise, random_walk, simulate_walk, walk_headings
from hallsnap.study import CellSummary, Level, method_names, run_study, summarise, value_range


def _simulate(args: argparse.Namespace) -> int:
    hmap = _load_map(args.map)
    rng = np.random.default_rng(args.seed)
    walk = random_walk(
        hmap, max(1, args.walk_length), rng=rng, start=args.start, allow_u_turns=args.u_turns
    )
    n = len(walk) - 1
    _check_samples(hmap, walk, args)
    noise = OdometryNoise(
        motion_scale=args.motion_scale,
        turn_scale_left=args.turn_scale_left,
        turn_scale_right=args.turn_scale_right,
        gyro_bias_rad_s=args.gyro_bias,
        motion_noise=args.motion_noise,
        rotation_noise_rad=args.rotation_noise,
        wobble_rad=args.wobble,
    )
    simulated = simulate_walk(
        hmap,
        walk,
        rng=rng,
        noise=noise,
        rate_hz=args.rate,
        speed_mps=SPEED_MPS,
        speed_variation=SPEED_VARIATION,
        stop_probability=args.stop_probability,
        motion_errors=rng.uniform(-args.alpha, args.alpha, n),
        turn_errors_rad=rng.uniform(-args.beta, args.beta, n),
    )
    heading = float(np.degrees(walk_headings(hmap, walk)[0]))
    truth = {
        "map": hmap.name,
        "intersections": [hmap.ids[i] for i in walk],
        "start": hmap.ids[walk[0]],
        "heading_deg": heading,
        "seed": args.seed,
        "rate_hz": args.rate,
        "alpha": args.alpha,
        "beta": args.beta,
        "noise": {k: getattr(noise, k) for k in noise.__dataclass_fields__},
    }
    with _outputs(args, args.out, SIMULATE_FILES, [args.map]) as files:
        write_odometry_csv(files.path("odometry.csv"), simulated.odometry)
        files.path("truth.json").write_text(json.dumps(truth, indent=1, allow_nan=False) + "\n")
    print(
        f"simulated {n} hallways from {hmap.ids[walk[0]]} (heading {heading:.0f} deg): "
        f"{len(simulated.odometry)} samples, {simulated.odometry.duration_s:.0f} s"
    )
    print(
        f"snap it with: hallsnap snap {args.map} {args.out / 'odometry.csv'} --start "
        f"{hmap.ids[walk[0]]} --heading {heading:.6g}"
    )
    print(_wrote(files))
    return 0


MAX_TRIALS = 1_000_000
"""Most snaps a study makes: the default study is 10,800; a million is a day of computing."""
MAX_SAMPLES = 10_000_000
"""Most samples a simulation logs: five days at 20 Hz (the real logs have 4,000 to 40,000)."""
SPEED_MPS, SPEED_VARIATION, STOP_S = 1.1, 0.2, 5.0  # as simulate_walk is called below


def _check_samples(hmap: HallwayMap, walk: Sequence[int], args: argparse.Namespace) -> None:
    """Refuse a simulation that would log more than :data:`MAX_SAMPLES` samples."""
    length = float(np.hypot(*np.diff(hmap.xy_m[np.asarray(walk)], axis=0).T).sum())
    seconds = length / (SPEED_MPS * (1 - SPEED_VARIATION))
    seconds += args.stop_probability * (len(walk) - 1) * STOP_S
    samples = seconds * args.rate
    if samples > MAX_SAMPLES:
        raise SnapError(
            f"simulate: {len(walk) - 1} hallways ({length:.0f} m) at {args.rate:g} Hz log "
            f"about {samples:.3g} samples; at most {MAX_SAMPLES:,}: lower --rate or "
            "--walk-length"
        )


def _study(args: argparse.Namespace) -> int:
    hmap = _load_map(args.map)
    alphas = value_range(args.alpha, "--alpha", upper=1.0)
    betas = value_range(args.beta, "--beta", upper=float(np.pi))
    methods = method_names(args.methods)
    cells = alphas.size * betas.size
    trials = cells * args.iterations * len(methods)
    if trials > MAX_TRIALS:
        raise SnapError(
            f"study: {alphas.size} x {betas.size} cells x {args.iterations} walks x "
            f"{len(methods)} methods is {trials:,} snaps; at most {MAX_TRIALS:,} (days of "
            "computing): fewer values, iterations or methods"
        )
    bar = _progress(cells, f"study of {hmap.name or args.map}")
    on_cluster = args.scheduler is not None or args.dask  # else run_study's own pool
    cluster = _executor(args, args.workers or core_count()) if on_cluster else nullcontext()
    with cluster as executor:
        done = run_study(
            hmap,
            alphas.tolist(),
            betas.tolist(),
            max(1, args.iterations),
            methods,
            level=Level(args.level),
            seed=args.seed,
            walk_length=max(1, args.walk_length),
            workers=args.workers or None,
            executor=executor,
            progress=bar,
        )
    summary = summarise(done)
    tables = {m: _table(summary, alphas, betas, m, "success_rate") for m in methods}
    ceiling = _table(summary, alphas, betas, methods[0], "ceiling")
    with _outputs(args, args.out, STUDY_FILES, [args.map]) as files:
        _write_rows(
            files.path("results.csv"),
            ["alpha", "beta", "iteration", "method", "success", "time_s", "consistent_walks"],
            [
                [t.alpha, t.beta, t.iteration, t.method, int(t.success), t.time_s, t.consistent]
                for t in done
            ],
        )
        _write_rows(
            files.path("summary.csv"),
            ["alpha", "beta", "method", "success_rate", "mean_time_s", "ceiling", "trials"],
            [
                [c.alpha, c.beta, c.method, c.success_rate, c.mean_time_s, c.ceiling, c.trials]
                for c in summary
            ],
        )
        if _plots_available():
            from hallsnap import plot

            plot.save_study(
                files.path("study.png"),
                alphas,
                betas,
                tables,
                ceiling,
                title=f"{hmap.name}: {args.level} level, "
                f"{args.iterations} walks of {args.walk_length} per cell",
            )
    for name, table in [*tables.items(), ("ceiling", ceiling)]:
        print(_markdown(name, alphas, betas, table))
    print(_wrote(files))
    return 0


def _progress(total: int, label: str) -> Callable[[int], None]:
    """A progress bar on stderr (tqdm); the study calls it with the cells done."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=label, unit="cell", file=sys.stderr, leave=False)

    def update(done: int) -> None:
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def _table(
    summary: Sequence[CellSummary],
    alphas: NDArray[np.float64],
    betas: NDArray[np.float64],
    method: str,
    field: str,
) -> NDArray[np.float64]:
    out = np.full((alphas.size, betas.size), np.nan)
    index_a = {round(float(a), 9): i for i, a in enumerate(alphas)}
    index_b = {round(float(b), 9): j for j, b in enumerate(betas)}
    for c in summary:
        if c.method == method:
            out[index_a[round(c.alpha, 9)], index_b[round(c.beta, 9)]] = getattr(c, field)
    return out


def _markdown(
    name: str, alphas: NDArray[np.float64], betas: NDArray[np.float64], table: NDArray[np.float64]
) -> str:
    head = f"{name} (success %) | " + " | ".join(f"beta {b:.2g}" for b in betas)
    rule = "|".join(["---"] + ["---:"] * betas.size)
    rows = [
        f"alpha {a:.2g} | " + " | ".join(f"{100 * v:.0f}" for v in row)
        for a, row in zip(alphas, table, strict=True)
    ]
    return "\n".join([head, rule, *rows, ""])


def _write_rows(path: Path, header: list[str], rows: list[list[object]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)
