"""Systematic odometry errors of the real ACES log: hallsnap's estimates against ground truth.

Run from the repository root::

    python benchmarks/real_calibration.py

hallsnap's estimate comes from snapping the log onto its hand-marked map
(``examples/aces/map.json``) and :func:`hallsnap.calibrate.calibrate`.  The reference comes
from the SLAM ground truth: over the intervals between consecutive ground-truth
keyframes, the odometry's travel against the ground truth's (motion scale), and a least
squares fit of the odometry's rotation to ``kL * left + kR * right + drift * dt`` of the
ground truth's rotation (turn scales and drift).  Also: whether the calibrated snap is
closer to the ground truth.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import hallsnap
from hallsnap.calibrate import calibrate
from hallsnap.io import read_map

ROOT = Path(__file__).resolve().parent.parent
MAP = ROOT / "examples" / "aces" / "map.json"
DATA = ROOT / "tests" / "data" / "aces"


def reference(raw: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """Scales and drift of the odometry measured against the ground truth."""
    t = gt[:, 0]
    ox, oy = np.interp(t, raw[:, 0], raw[:, 1]), np.interp(t, raw[:, 0], raw[:, 2])
    oth = np.interp(t, raw[:, 0], np.unwrap(raw[:, 3]))
    odo_step = np.hypot(np.diff(ox), np.diff(oy))
    gt_step = np.hypot(np.diff(gt[:, 1]), np.diff(gt[:, 2]))
    dg = np.diff(np.unwrap(gt[:, 3]))
    do = np.diff(oth)
    design = np.column_stack([np.maximum(dg, 0), np.minimum(dg, 0), np.diff(t)])
    (k_left, k_right, drift), *_ = np.linalg.lstsq(design, do, rcond=None)
    return {
        "motion_scale": float(odo_step.sum() / gt_step.sum()),
        "turn_scale_left": k_left,
        "turn_scale_right": k_right,
        "drift_deg_per_min": float(np.degrees(drift) * 60),
    }


def errors(gt: np.ndarray, path: hallsnap.SnappedPath) -> np.ndarray:
    return np.hypot(
        np.interp(gt[:, 0], path.t, path.x) - gt[:, 1],
        np.interp(gt[:, 0], path.t, path.y) - gt[:, 2],
    )


def main() -> int:
    hmap = read_map(MAP)
    raw = np.loadtxt(DATA / "odometry.csv", delimiter=",", skiprows=1)
    gt = np.loadtxt(DATA / "groundtruth.csv", delimiter=",", skiprows=1)
    odo = hallsnap.Odometry.from_poses(*raw[raw[:, 0] >= gt[0, 0]].T)
    starts = hallsnap.start_at_pose(hmap, *gt[0, 1:])
    done = calibrate(odo, lambda o: hallsnap.snap_odometry(hmap, o, starts, open_end=True))
    c = done.calibration
    ref = reference(raw[raw[:, 0] >= gt[0, 0]], gt)
    print("| | motion scale | turn scale left | turn scale right | drift (deg/min) |")
    print("|---|---:|---:|---:|---:|")
    print(
        f"| hallsnap `--calibrate` | {c.motion_scale.value:.3f} ± {c.motion_scale.stderr:.3f} "
        f"| {c.turn_scale_left.value:.3f} ± {c.turn_scale_left.stderr:.3f} "
        f"| {c.turn_scale_right.value:.3f} ± {c.turn_scale_right.stderr:.3f} "
        f"| {np.degrees(c.drift_rad_s.value) * 60:.2f} ± "
        f"{np.degrees(c.drift_rad_s.stderr) * 60:.2f} |"
    )
    print(
        f"| ground truth | {ref['motion_scale']:.3f} | {ref['turn_scale_left']:.3f} "
        f"| {ref['turn_scale_right']:.3f} | {ref['drift_deg_per_min']:.2f} |"
    )
    for name, match in (("snapped", done.first), ("snapped after --calibrate", done.match)):
        e = errors(gt, match.path)
        print(
            f"{name}: median {np.median(e):.2f} m, within 2 m {np.mean(e <= 2):.0%}, "
            f"score {match.result.score:.3f}, {len(done.history) - 1} rounds"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
