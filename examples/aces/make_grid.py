"""Rasterise the ACES3 laser scans into a ROS map_server occupancy grid.

Reads the FLASER lines of the SLAM-corrected log (``n r1..rn x y theta ...``: 180 ranges
at 1-degree steps from theta - 90 to theta + 90 degrees, poses in the corrected frame),
casts every beam through a 0.1 m grid (vectorised: points every 5 cm along each beam)
and writes ``aces_map.pgm`` + ``aces_map.yaml`` beside this script.  A cell is occupied
when at least a quarter of the beams reaching it end in it, free when beams only pass,
unknown otherwise.  Max-range readings (50 m) mark free space up to 20 m but no hit.

    python examples/aces/make_grid.py [path/to/aces-corrected.log.gz]
"""

from __future__ import annotations

import gzip
import sys
from pathlib import Path

import numpy as np

from hallsnap.floorplan import OccupancyGrid, write_occupancy

HERE = Path(__file__).resolve().parent
LOG = HERE.parents[1].parent / "shared" / "data" / "real" / "aces" / "aces-corrected.log.gz"
RES_M, STEP_M, MAX_M, FREE_CAP_M, MARGIN_M = 0.1, 0.05, 50.0, 20.0, 1.0


def read_scans(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (scans, 180) and corrected poses (scans, 3) of the FLASER lines."""
    ranges, poses = [], []
    with gzip.open(path, "rt") as f:
        for line in f:
            if line.startswith("FLASER"):
                v = line.split()
                n = int(v[1])
                ranges.append([float(r) for r in v[2 : 2 + n]])
                poses.append([float(p) for p in v[2 + n : 5 + n]])
    return np.array(ranges), np.array(poses)


def main() -> None:
    """Cast the beams and write the grid."""
    ranges, poses = read_scans(Path(sys.argv[1]) if len(sys.argv) > 1 else LOG)
    n = ranges.shape[1]
    angles = poses[:, 2:3] + np.radians(np.arange(n) - 90.0)
    hit = ranges < MAX_M - 0.01
    reach = np.minimum(ranges, FREE_CAP_M)
    ends = poses[:, None, :2] + reach[..., None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    pts = ends[hit]
    lo = np.minimum(pts.min(axis=0), poses[:, :2].min(axis=0)) - MARGIN_M
    hi = np.maximum(pts.max(axis=0), poses[:, :2].max(axis=0)) + MARGIN_M
    cols, rows = np.ceil((hi - lo) / RES_M).astype(int)
    passes = np.zeros(rows * cols)
    hits = np.zeros(rows * cols)

    def cell(xy: np.ndarray) -> np.ndarray:
        c = np.clip(((xy[..., 0] - lo[0]) / RES_M).astype(int), 0, cols - 1)
        r = rows - 1 - np.clip(((xy[..., 1] - lo[1]) / RES_M).astype(int), 0, rows - 1)
        return r * cols + c

    t = np.arange(0.0, FREE_CAP_M, STEP_M)
    for k in range(len(poses)):  # one scan at a time keeps memory small
        along = t[None, :] < (reach[k, :, None] - RES_M)
        d = np.stack([np.cos(angles[k]), np.sin(angles[k])], -1)
        xy = poses[k, None, None, :2] + t[None, :, None] * d[:, None, :]
        passes += np.bincount(cell(xy[along]), minlength=rows * cols)
    hits += np.bincount(cell(pts), minlength=rows * cols)
    occupied = (hits > 0) & (hits >= 0.25 * (hits + passes))
    free = (passes > 0) & ~occupied
    grid = OccupancyGrid(
        occupied.reshape(rows, cols), free.reshape(rows, cols), RES_M, (lo[0], lo[1], 0.0)
    )
    write_occupancy(HERE / "aces_map.yaml", grid)
    print(f"{rows} x {cols} cells, {occupied.sum()} occupied, {free.sum()} free", file=sys.stderr)


if __name__ == "__main__":
    main()
