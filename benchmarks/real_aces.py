"""Snap the real ACES3 log onto its hand-marked corridor map and score it against ground truth.

Run from the repository root::

    python benchmarks/real_aces.py

Inputs: ``examples/aces/map.json`` (corridor map marked by hand in the ground-truth frame)
and ``tests/data/aces/{odometry,groundtruth}.csv`` (raw odometry poses and SLAM-corrected
keyframe poses on the same clock; see ``tests/data/aces/SOURCE.md``).

Start: the ground-truth pose of the first ground-truth row.  The odometry log begins about
21 s earlier (the robot stands still, then starts turning); it is **trimmed** to samples
with ``t >= t_gt[0]`` before it is turned into increments, so the snap and dead reckoning
both start from the ground-truth pose at (within one odometry sample, < 0.3 s of) the same
instant.  Dead reckoning the untrimmed head instead would need a pose for t = 0, which the
ground truth does not give.

For the snapped path (with and without ``open_end``) and for plain dead reckoning from the
same start pose, x and y are interpolated at the ground-truth times (``np.interp`` on t) and
compared with the ground-truth positions: median and 90th-percentile error, and the fraction
of keyframes within 2 m and 5 m.  A markdown table goes to stdout, a picture to
``benchmarks/_work/aces.png`` (gitignored).  ``--segments`` also prints every segment and
the run it was snapped to.

Two segmentation settings are run: the library defaults, and a fixed 23-degree turn
threshold (see ``SETTINGS``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

import hallsnap
from hallsnap.io import read_map
from hallsnap.pipeline import route_ids

ROOT = Path(__file__).resolve().parent.parent
MAP = ROOT / "examples" / "aces" / "map.json"
DATA = ROOT / "tests" / "data" / "aces"
OUT = ROOT / "benchmarks" / "_work"


def load_csv(path: Path) -> np.ndarray:
    """A ``t,x,y,theta`` CSV as an (n, 4) array."""
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def errors_at(gt: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Position error (m) of the path (t, x, y) at every ground-truth time."""
    px, py = np.interp(gt[:, 0], t, x), np.interp(gt[:, 0], t, y)
    return np.asarray(np.hypot(px - gt[:, 1], py - gt[:, 2]), dtype=np.float64)


def stats(err: np.ndarray) -> dict[str, float]:
    return {
        "median": float(np.median(err)),
        "p90": float(np.percentile(err, 90)),
        "within2": float(np.mean(err <= 2.0)),
        "within5": float(np.mean(err <= 5.0)),
    }


# Segmentation settings compared.  "default" is snap_odometry's defaults (the paper's 1.5 s
# window; turns of at least half the map's smallest turn, here 45 degrees; turns less than
# 4 m apart merged).  "23-degree turns" keeps the fixed threshold a map with 45-degree
# hallways needs, to show what the map-aware threshold buys on this wobbly robot.
SETTINGS: dict[str, dict[str, Any]] = {
    "default": {},
    "23-degree turns": {"min_turn_rad": 0.4},
}


def main(argv: list[str] | None = None) -> int:
    verbose = "--segments" in (sys.argv[1:] if argv is None else argv)
    hmap = read_map(MAP)
    gt = load_csv(DATA / "groundtruth.csv")
    raw = load_csv(DATA / "odometry.csv")
    t0, x0, y0, th0 = gt[0]
    keep = raw[:, 0] >= t0
    odo = hallsnap.Odometry.from_poses(*raw[keep].T)
    print(
        f"odometry: {len(raw)} samples, {int(keep.sum())} kept from t >= {t0:.2f} s "
        f"(first kept t = {odo.t[0]:.2f} s); ground truth: {len(gt)} keyframes"
    )
    starts = hallsnap.start_at_pose(hmap, x0, y0, th0)

    rows: list[tuple[str, dict[str, float]]] = []
    matches: dict[tuple[str, bool], hallsnap.PathMatch] = {}
    for name, knobs in SETTINGS.items():
        for open_end in (False, True):
            match = hallsnap.snap_odometry(hmap, odo, starts, open_end=open_end, **knobs)
            matches[name, open_end] = match
            p = match.path
            label = f"snapped, {name} segmentation, open_end={open_end}"
            rows.append((label, stats(errors_at(gt, p.t, p.x, p.y))))
            ids = route_ids(match)
            print(f"\n{label}: {len(match.segments)} segments, score {match.result.score:.2f}")
            print("  route: " + " > ".join(ids))
            if verbose:
                print_segments(match)
    dx, dy, _ = odo.dead_reckon(x0, y0, th0)
    rows.append(("dead reckoning", stats(errors_at(gt, odo.t, dx, dy))))

    print("\n| path | median (m) | p90 (m) | within 2 m | within 5 m |")
    print("|---|---:|---:|---:|---:|")
    for name, s in rows:
        print(
            f"| {name} | {s['median']:.2f} | {s['p90']:.2f} | {100 * s['within2']:.0f} % "
            f"| {100 * s['within5']:.0f} % |"
        )

    try:
        plot(hmap, gt, matches, dx, dy)
    except ImportError:
        print("(matplotlib missing: no picture)", file=sys.stderr)
    return 0


def print_segments(match: hallsnap.PathMatch) -> None:
    hmap = match.hmap  # the map snapped onto, with its turnaround points
    for s in match.result.segments:
        seg = s.segment
        print(
            f"  seg {seg.index:2d} t {seg.t_start:7.1f}-{seg.t_end:7.1f}  "
            f"dM {seg.length_m:6.2f}  dR {np.degrees(seg.turn_rad):7.1f}  -> "
            f"{'>'.join(hmap.ids[n] for n in s.nodes)}  hM {s.hm_m:5.1f} "
            f"hR {np.degrees(s.hr_rad):7.1f}  cost {s.cost:.2f}"
        )


def plot(
    hmap: hallsnap.HallwayMap,
    gt: np.ndarray,
    matches: dict[tuple[str, bool], hallsnap.PathMatch],
    dx: np.ndarray,
    dy: np.ndarray,
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from hallsnap.plot import plot_map

    fig = Figure(figsize=(13, 17), layout="constrained")
    grid = fig.add_gridspec(3, 2, height_ratios=[1, 1, 0.55])
    axes = [fig.add_subplot(grid[r, c]) for r in range(2) for c in range(2)]
    errs = fig.add_subplot(grid[2, :])
    for ax, (name, open_end) in zip(axes, matches, strict=True):
        match = matches[name, open_end]
        plot_map(hmap, ax)
        ax.plot(dx, dy, color="#d62728", lw=0.8, label="dead reckoning")
        ax.plot(gt[:, 1], gt[:, 2], color="black", lw=1.0, label="ground truth")
        ax.plot(match.path.x, match.path.y, color="#ff7f0e", lw=1.2, label="snapped")
        ax.plot(gt[0, 1], gt[0, 2], "ko", ms=6)
        ax.set_title(
            f"aces, {name} segmentation, open_end={open_end}: {len(match.segments)} segments",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="upper right")
        p = match.path
        errs.plot(
            gt[:, 0],
            errors_at(gt, p.t, p.x, p.y),
            lw=1,
            color={"default": "#1f77b4"}.get(name, "#2ca02c"),
            linestyle="--" if open_end else "-",
            label=f"snapped, {name}, open_end={open_end}",
        )
    odo_t = next(iter(matches.values())).odometry.t
    errs.plot(
        gt[:, 0], errors_at(gt, odo_t, dx, dy), color="#d62728", lw=1, label="dead reckoning"
    )
    errs.set_xlabel("t (s)")
    errs.set_ylabel("position error at GT keyframes (m)")
    errs.grid(True, alpha=0.4)
    errs.legend(fontsize=7, loc="upper left")
    OUT.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(OUT / "aces.png", dpi=80)
    print(f"\nwrote {OUT / 'aces.png'}")


if __name__ == "__main__":
    sys.exit(main())
