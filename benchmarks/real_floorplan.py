"""A hallway map built from the ACES occupancy grid, against the hand-marked map.

Run from the repository root::

    python benchmarks/real_floorplan.py

Builds the map as ``hallsnap map propose`` then ``hallsnap map build`` do, with their
defaults: :func:`hallsnap.floorplan.propose_points` on ``examples/aces/aces_map.yaml``
(rasterised from the laser scans by ``examples/aces/make_grid.py``), then
:func:`hallsnap.floorplan.build_map` of all the proposed points.  Prints

* for every hallway of the hand-marked ``examples/aces/map.json``, its distance to the
  built map: the largest distance from a point of the hand-marked hallway to the nearest
  built hallway (the directed Hausdorff distance from the segment to the union of the
  built segments), and how many are within 1 m;
* the ACES log snapped on each map (trimmed to the first ground-truth time, started at
  the first ground-truth pose with :func:`hallsnap.start_at_pose`, ``open_end=True``, the
  default segmentation; see ``benchmarks/real_aces.py``): median error and the share of
  ground-truth keyframes within 2 m and 5 m.

``--plot`` also draws the grid, the proposed points and both maps to
``benchmarks/_work/real_floorplan.png`` (gitignored).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import hallsnap
from hallsnap.floorplan import build_map, propose_points, read_occupancy
from hallsnap.io import read_map

ROOT = Path(__file__).resolve().parent.parent
ACES = ROOT / "examples" / "aces"
DATA = ROOT / "tests" / "data" / "aces"
OUT = ROOT / "benchmarks" / "_work"


def hallway_distances(hand: hallsnap.HallwayMap, built: hallsnap.HallwayMap) -> np.ndarray:
    """For every hand-marked hallway, its largest distance (m) to the built hallways."""
    a, b = built.xy_m[built.hallways[:, 0]], built.xy_m[built.hallways[:, 1]]
    out = []
    for i, j in hand.hallways.tolist():
        s = np.linspace(0.0, 1.0, 201)[:, None]
        pts = hand.xy_m[i] + s * (hand.xy_m[j] - hand.xy_m[i])
        out.append(float(_to_segments(pts, a, b).max()))
    return np.array(out)


def _to_segments(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest of the segments ``a[k]``-``b[k]``."""
    d = b - a
    t = ((pts[:, None, :] - a[None]) * d[None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-12)
    near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * d[None]
    return np.asarray(np.hypot(*(pts[:, None, :] - near).transpose(2, 0, 1)).min(axis=1))


def snap_scores(hmap: hallsnap.HallwayMap) -> dict[str, float]:
    """Snap the trimmed ACES log on ``hmap`` from the first ground-truth pose; score it."""
    gt = np.loadtxt(DATA / "groundtruth.csv", delimiter=",", skiprows=1, ndmin=2)
    raw = np.loadtxt(DATA / "odometry.csv", delimiter=",", skiprows=1, ndmin=2)
    odo = hallsnap.Odometry.from_poses(*raw[raw[:, 0] >= gt[0, 0]].T)
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    path = hallsnap.snap_odometry(hmap, odo, starts, open_end=True).path
    err = np.hypot(
        np.interp(gt[:, 0], path.t, path.x) - gt[:, 1],
        np.interp(gt[:, 0], path.t, path.y) - gt[:, 2],
    )
    return {
        "median": float(np.median(err)),
        "within2": float(np.mean(err <= 2.0)),
        "within5": float(np.mean(err <= 5.0)),
    }


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    grid = read_occupancy(ACES / "aces_map.yaml")
    hand = read_map(ACES / "map.json")
    t0 = time.perf_counter()
    points = propose_points(grid)
    t1 = time.perf_counter()
    built = build_map(points, grid, name="aces-built")
    t2 = time.perf_counter()
    print(
        f"proposed {len(points)} points in {t1 - t0:.2f} s; built {len(built.hallways)} "
        f"hallways in {t2 - t1:.2f} s"
    )
    dist = hallway_distances(hand, built)
    print("\n| hand-marked hallway | distance to built map (m) |\n|---|---:|")
    for (i, j), d in zip(hand.hallways.tolist(), dist, strict=True):
        print(f"| {hand.ids[i]}-{hand.ids[j]} | {d:.2f} |")
    print(f"\nwithin 1 m: {int((dist <= 1.0).sum())}/{len(dist)}")
    print("\n| map | median (m) | within 2 m | within 5 m |\n|---|---:|---:|---:|")
    for name, hmap in (("hand-marked", hand), ("built", built)):
        s = snap_scores(hmap)
        print(
            f"| {name} | {s['median']:.2f} | {100 * s['within2']:.1f} % "
            f"| {100 * s['within5']:.1f} % |"
        )
    if "--plot" in args:
        plot(grid, points, hand, built)
    return 0


def plot(grid, points, hand, built) -> None:  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 12), layout="constrained")
    ax = fig.add_subplot()
    img = np.full(grid.shape, 0.6)
    img[grid.free], img[grid.occupied] = 1.0, 0.0
    x0, y0, _ = grid.origin
    rows, cols = grid.shape
    extent = (x0, x0 + cols * grid.resolution_m, y0, y0 + rows * grid.resolution_m)
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=extent)
    for i, j in hand.hallways.tolist():
        ax.plot(*hand.xy_m[[i, j]].T, color="#2ca02c", lw=5, alpha=0.5)
    for i, j in built.hallways.tolist():
        ax.plot(*built.xy_m[[i, j]].T, color="#1f77b4", lw=1.5)
    ax.plot([p.x_m for p in points], [p.y_m for p in points], "o", color="#d62728", ms=4)
    ax.set_title("ACES: hand-marked (green), built from the grid (blue), proposed points")
    OUT.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(OUT / "real_floorplan.png", dpi=80)
    print(f"\nwrote {OUT / 'real_floorplan.png'}")


if __name__ == "__main__":
    sys.exit(main())
