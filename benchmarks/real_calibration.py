"""Systematic odometry errors of the real logs: hallsnap's estimates against ground truth.

Run from the repository root::

    python benchmarks/real_calibration.py                  # aces, intel, fr079
    python benchmarks/real_calibration.py --logs intel

Logs (Radish, Kümmerle et al. 2009; see each ``SOURCE.md``) and their hand-marked corridor
maps ``examples/<log>/map.json``: aces from ``tests/data/aces/``, intel and fr079 from
``--data`` (default ``../shared/data/real`` next to the repository), each ``odometry.csv``
(raw ``t,x,y,theta`` poses) and ``groundtruth.csv`` (SLAM keyframes in the map's frame, on
the odometry's clock).  As in ``examples/*/README.md``, the odometry is trimmed to start at
the last sample at or before the first ground-truth time and snapped from the first
ground-truth pose with ``open_end=True``.

hallsnap's estimates come from :func:`hallsnap.calibrate.calibrate` of that snap (what
``hallsnap snap --calibrate`` runs): the first round's (from the uncorrected snap) and the
final correction, with the standard errors and counts it reports and whether it kept the
correction (:attr:`hallsnap.calibrate.Calibrated.accepted`, and why not).  The reference
comes from the ground truth: over the intervals between consecutive keyframes, the
odometry's travel against the ground truth's (motion scale), and a least-squares fit of
the odometry's rotation to ``kL * left + kR * right + drift * dt`` of the ground truth's
rotation (turn scales and drift), also without the drift term.  Accuracy at the
ground-truth keyframes (:func:`hallsnap.evaluate.evaluate`): median error and fraction
within 2 m of the plain snap, of the snap of the corrected log, and of what
``--calibrate`` returns (the corrected snap if accepted, else the plain one).  Last, where
the estimates go wrong: the time spent off the map (ground truth more than 1.5 m from
every hallway), and the plain snap's ``sum(dM) / sum(hM)`` (the first motion-scale
estimate, before doubtful segments are left out) over segments whose time span has a
keyframe off the map against the others.  Markdown tables go to stdout, progress to
stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from real_data import DATA, LOGS, Log, load_log  # next to this script

import hallsnap
from hallsnap.calibrate import Calibrated, Estimate, calibrate
from hallsnap.evaluate import Evaluation, evaluate


def reference(raw: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """Scales and drift of the odometry measured against the ground truth.

    Parameters
    ----------
    raw : ndarray, shape (n, 4)
        Logged odometry poses ``t, x, y, theta``.
    gt : ndarray, shape (k, 4)
        Ground-truth keyframes ``t, x, y, theta`` on the same clock.

    Returns
    -------
    dict
        ``motion_scale`` (odometry travel per ground-truth metre, keyframe to keyframe),
        ``turn_scale_left``, ``turn_scale_right`` and ``drift_deg_per_min`` (least squares
        of the odometry's rotation per keyframe interval on the ground truth's left and
        right rotation and the interval's duration), ``turn_scale_left_no_drift`` and
        ``turn_scale_right_no_drift`` (the same fit without the drift term), and
        ``intervals``.
    """
    t = gt[:, 0]
    ox, oy = np.interp(t, raw[:, 0], raw[:, 1]), np.interp(t, raw[:, 0], raw[:, 2])
    oth = np.interp(t, raw[:, 0], np.unwrap(raw[:, 3]))
    odo_step = np.hypot(np.diff(ox), np.diff(oy))
    gt_step = np.hypot(np.diff(gt[:, 1]), np.diff(gt[:, 2]))
    dg = np.diff(np.unwrap(gt[:, 3]))
    do = np.diff(oth)
    design = np.column_stack([np.maximum(dg, 0), np.minimum(dg, 0), np.diff(t)])
    (k_left, k_right, drift), *_ = np.linalg.lstsq(design, do, rcond=None)
    (k_left_0, k_right_0), *_ = np.linalg.lstsq(design[:, :2], do, rcond=None)
    return {
        "motion_scale": float(odo_step.sum() / gt_step.sum()),
        "turn_scale_left": float(k_left),
        "turn_scale_right": float(k_right),
        "drift_deg_per_min": float(np.degrees(drift) * 60),
        "turn_scale_left_no_drift": float(k_left_0),
        "turn_scale_right_no_drift": float(k_right_0),
        "intervals": float(t.size - 1),
    }


def off_map(log: Log) -> NDArray[np.bool_]:
    """Which ground-truth keyframes are off the map (in a room): not on a corridor."""
    off: NDArray[np.bool_] = ~log.on_corridor
    return off


def off_map_s(log: Log, off: NDArray[np.bool_]) -> float:
    """Time (s) of the keyframe intervals with either keyframe off the map.

    Parameters
    ----------
    log : Log
    off : ndarray of bool, shape (k,)
        From :func:`off_map`.

    Returns
    -------
    float
    """
    return float(np.sum(np.diff(log.gt[:, 0])[off[:-1] | off[1:]]))


def in_rooms(log: Log, match: hallsnap.PathMatch, off: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Which snapped segments have a ground-truth keyframe off the map in their time span.

    Parameters
    ----------
    log : Log
    match : PathMatch
        A snap of ``log.odometry``.
    off : ndarray of bool, shape (k,)
        From :func:`off_map`.

    Returns
    -------
    ndarray of bool, shape (segments,)
    """
    t = match.odometry.t
    last = t.size - 1
    spans = [
        (t[min(s.segment.i_start, last)], t[min(s.segment.i_end, last)])
        for s in match.result.segments
    ]
    return np.array(
        [bool(np.any(off & (log.gt[:, 0] >= a) & (log.gt[:, 0] <= b))) for a, b in spans]
    )


def motion_ratio(match: hallsnap.PathMatch, which: NDArray[np.bool_]) -> float:
    """Logged over snapped length, ``sum(dM) / sum(hM)``, of the chosen segments.

    Parameters
    ----------
    match : PathMatch
    which : ndarray of bool, shape (segments,)

    Returns
    -------
    float
        NaN if no segment is chosen.
    """
    segs = [s for s, w in zip(match.result.segments, which, strict=True) if w]
    hm = sum(s.hm_m for s in segs)
    return float(sum(s.dm_m for s in segs) / hm) if hm > 0 else float("nan")


def score(log: Log, path: hallsnap.SnappedPath) -> Evaluation:
    """Errors of a snapped path at the ground-truth keyframes.

    Parameters
    ----------
    log : Log
    path : SnappedPath

    Returns
    -------
    Evaluation
    """
    return evaluate(path.t, path.x, path.y, log.gt[:, 0], log.gt[:, 1], log.gt[:, 2])


def run(log: Log) -> Calibrated:
    """``hallsnap snap --calibrate --open-end`` from the first ground-truth pose.

    Parameters
    ----------
    log : Log

    Returns
    -------
    Calibrated
    """
    starts = hallsnap.start_at_pose(log.hmap, *log.gt[0, 1:4])
    return calibrate(
        log.odometry, lambda o: hallsnap.snap_odometry(log.hmap, o, starts, open_end=True)
    )


def estimate(e: Estimate, *, factor: float = 1.0, digits: int = 3) -> str:
    """``value ± stderr (count)``, the standard error left out when there is none.

    Parameters
    ----------
    e : Estimate
    factor : float, keyword-only
        Unit conversion applied to value and standard error.
    digits : int, keyword-only
        Decimals.

    Returns
    -------
    str
    """
    if not np.isfinite(e.value):
        return f"n/a ({e.count})"
    err = f" ± {e.stderr * factor:.{digits}f}" if np.isfinite(e.stderr) else ""
    return f"{e.value * factor:.{digits}f}{err} ({e.count})"


def parse(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options.

    Parameters
    ----------
    argv : list of str or None
        ``None`` for ``sys.argv[1:]``.

    Returns
    -------
    argparse.Namespace
        ``logs`` as a list of names, ``data`` as a Path.
    """
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--logs", default=",".join(LOGS), help="comma-separated, of " + ",".join(LOGS))
    ap.add_argument("--data", type=Path, default=DATA)
    args = ap.parse_args(argv)
    args.logs = [s for s in args.logs.split(",") if s]
    unknown = sorted(set(args.logs) - set(LOGS))
    if unknown or not args.logs:
        ap.error(f"--logs: expected some of {', '.join(LOGS)}, got {', '.join(unknown)}")
    return args


def refusal(done: Calibrated) -> str:
    """Whether ``--calibrate`` kept its correction, and if not, why.

    Parameters
    ----------
    done : Calibrated

    Returns
    -------
    str
    """
    if done.accepted:
        return "yes"
    c = done.calibration
    scales = (c.motion_scale.value, c.turn_scale_left.value, c.turn_scale_right.value)
    why = []
    if done.corrected.result.score > done.first.result.score:
        why.append("score worse")
    if any(np.isfinite(v) and not 0.5 <= v <= 2.0 for v in scales):
        why.append("scale outside 0.5-2")
    return f"no ({', '.join(why)})"


def main(argv: list[str] | None = None) -> int:
    """Print the estimate, accuracy and off-the-map tables of the chosen logs.

    Parameters
    ----------
    argv : list of str or None
        ``None`` for ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status.
    """
    args = parse(argv)
    per_min = float(np.degrees(1.0)) * 60
    scales = [
        "| log | estimate | motion scale | turn scale left | turn scale right "
        "| drift (deg/min) | accepted |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    accuracy = [
        "| log | snap: median | within 2 m | corrected snap: median | within 2 m "
        "| `--calibrate`: median | within 2 m | score: snap → corrected |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    rooms = [
        "| log | off the map | segments touching rooms | dM/hM on the map "
        "| dM/hM touching rooms |",
        "|---|---:|---:|---:|---:|",
    ]
    for name in args.logs:
        log = load_log(name, args.data)
        print(f"{name}: {len(log.odometry)} samples, {len(log.gt)} keyframes", file=sys.stderr)
        done = run(log)
        ref = reference(log.raw, log.gt)
        for label, c, ok in (
            ("hallsnap, round 1", done.history[0], ""),
            (
                f"hallsnap `--calibrate` ({len(done.history) - 1} rounds)",
                done.calibration,
                refusal(done),
            ),
        ):
            scales.append(
                f"| {name} | {label} | {estimate(c.motion_scale)} "
                f"| {estimate(c.turn_scale_left)} | {estimate(c.turn_scale_right)} "
                f"| {estimate(c.drift_rad_s, factor=per_min, digits=1)} | {ok} |"
            )
        scales.append(
            f"| {name} | ground truth ({ref['intervals']:.0f} intervals) "
            f"| {ref['motion_scale']:.3f} | {ref['turn_scale_left']:.3f} "
            f"| {ref['turn_scale_right']:.3f} | {ref['drift_deg_per_min']:.1f} | |"
        )
        scales.append(
            f"| {name} | ground truth, no drift term | | {ref['turn_scale_left_no_drift']:.3f} "
            f"| {ref['turn_scale_right_no_drift']:.3f} | 0 (fixed) | |"
        )
        evs = [score(log, m.path) for m in (done.first, done.corrected, done.match)]
        cells = " | ".join(f"{e.median_m:.2f} m | {100 * e.within_2m:.0f} %" for e in evs)
        accuracy.append(
            f"| {name} | {cells} "
            f"| {done.first.result.score:.1f} → {done.corrected.result.score:.1f} |"
        )
        off = off_map(log)
        room = in_rooms(log, done.first, off)
        rooms.append(
            f"| {name} | {off_map_s(log, off):.0f} s of {log.gt[-1, 0] - log.gt[0, 0]:.0f} s "
            f"| {room.sum()} of {room.size} | {motion_ratio(done.first, ~room):.3f} "
            f"| {motion_ratio(done.first, room):.3f} |"
        )
    print("\n\n".join("\n".join(table) for table in (scales, accuracy, rooms)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
