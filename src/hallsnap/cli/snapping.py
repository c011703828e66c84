"""``hallsnap snap``, ``locate``, ``demo``, ``noise`` and ``evaluate``."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np

from hallsnap.calibrate import Calibrated, Estimate, calibrate
from hallsnap.cli.applies import PLAIN, given_needing, settle
from hallsnap.cli.common import (
    AUTO,
    BUILT_MAP,
    DEMO_MISMATCH,
    _load_map,
    _map_file,
    _outputs,
    _plots_available,
    _wrote,
)
from hallsnap.cli.interop import (
    locate_placement,
    map_from_grid,
    read_extras,
    write_built_map,
    write_extras,
)
from hallsnap.cli.parser import _parser
from hallsnap.cli.ranking import (
    describe_alternatives,
    describe_start,
    ranked_paths,
    start_confidence,
)
from hallsnap.curvature import describe_rate
from hallsnap.errors import HallsnapError, SnapError, one_line
from hallsnap.evaluate import evaluate
from hallsnap.floorplan.check import map_parts
from hallsnap.io.atomic import OutputSet, check_readable
from hallsnap.io.evaluation import evaluation_dict, write_errors_csv
from hallsnap.io.formats import read_odometry, read_poses
from hallsnap.io.maps import read_map
from hallsnap.io.poses import Poses
from hallsnap.io.readings import Readings, column_values, located_count, read_readings_csv
from hallsnap.io.results import read_path
from hallsnap.io.text import MAX_COORDINATE_M, read_json
from hallsnap.locate import hallway_profile
from hallsnap.map import HallwayMap
from hallsnap.noise import NoiseEstimate, estimate_noise, noise_of
from hallsnap.outputs import (
    EVALUATION_FILES,
    LOCATE_FILES,
    SNAP_FILES,
    Corrections,
    LocatedReadings,
    path_changed,
    write_located,
    write_noise,
    write_snap,
    write_viewer,
)
from hallsnap.pipeline import (
    ExcursionCheck,
    PathMatch,
    route_ids,
    snap_odometry,
)
from hallsnap.sanity import check_odometry, check_overlap, describe_map_faults
from hallsnap.search import (
    Ranked,
    Start,
    start_at_node,
    start_at_pose,
)
from hallsnap.turnarounds import turnarounds

logger = logging.getLogger(__name__)


def _starts(hmap: HallwayMap, args: argparse.Namespace) -> tuple[Start, ...] | None:
    """The starts to try; ``None`` for ``--start auto`` (unless a node is called auto)."""
    if args.start == AUTO and AUTO not in hmap.ids:
        if args.heading is not None:
            raise HallsnapError("--heading needs a known --start, not auto")
        return None
    if args.start_pose is not None:
        if args.heading is not None:
            raise HallsnapError("--heading goes with --start; --start-pose carries its own")
        x, y, deg = args.start_pose
        return start_at_pose(hmap, x, y, float(np.radians(deg)))
    heading = None if args.heading is None else float(np.radians(args.heading))
    return start_at_node(hmap, args.start, heading)


def _run(
    hmap: HallwayMap,
    odometry_path: Path,
    starts: Sequence[Start] | None,
    args: argparse.Namespace,
) -> tuple[PathMatch, Calibrated | None]:
    """Snap the log, and with ``--calibrate`` correct its systematic errors and snap again."""
    odometry = read_odometry(
        odometry_path,
        format=getattr(args, "format", None),
        topic=getattr(args, "topic", None),
        frames=getattr(args, "tf_frames", None),
    )
    if not np.any(odometry.dm):
        raise HallsnapError(f"{odometry_path}: no forward motion in the log; nothing to snap")
    check_odometry(odometry, source=str(odometry_path))
    _check_turnaround_points(hmap, args.turnarounds)
    snapper = functools.partial(
        snap_odometry,
        hmap,
        starts=starts,
        method=args.method,
        metric=args.metric,
        straight_tolerance_deg=args.straight_tolerance,
        window_s=args.window,
        min_turn_rad=None if args.min_turn is None else float(np.radians(args.min_turn)),
        min_length_m=args.min_length,
        open_end=args.open_end,
        beam_width=max(1, args.beam_width),
        turnaround_spacing_m=args.turnarounds or None,
        excursions=_excursions(args),
    )
    if not getattr(args, "calibrate", False):
        return _ruled_out(snapper(odometry), args), None
    # estimated on the map as given: with turnaround points a reversal lands wherever the
    # distance fits, which hides motion-scale error from the estimate
    calibrated = calibrate(odometry, functools.partial(snapper, turnaround_spacing_m=None))
    if args.turnarounds:
        calibrated = dataclasses.replace(calibrated, match=snapper(calibrated.match.odometry))
    return _ruled_out(calibrated.match, args), calibrated


def _snap(args: argparse.Namespace) -> int:
    done = _snap_and_write(args)
    _print_snap(done, args.units, alternatives=bool(args.alternatives))
    return 0


@dataclass(frozen=True, slots=True, eq=False)
class _SnapRun:
    hmap: HallwayMap
    match: PathMatch
    calibrated: Calibrated | None
    found: LocatedReadings | None
    files: OutputSet
    ranked: list[Ranked]
    start_found: bool  # --start auto
    confidence: float | None = None


def _snap_and_write(args: argparse.Namespace, hmap: HallwayMap | None = None) -> _SnapRun:
    """Lock the output folder, read every input, snap, and publish the outputs.

    Bad input raises before anything is published, and the folder is as it was.  ``hmap``
    is ``args.map`` read already (``hallsnap batch`` reads it once per worker).
    """
    inputs = [args.map, args.odometry, args.readings, getattr(args, "at_times", None)]
    owns = (*SNAP_FILES, *LOCATE_FILES, BUILT_MAP)
    with _outputs(args, args.out, owns, inputs) as files:
        if hmap is None:
            hmap = map_from_grid(args.map) if args.build_map else _load_map(args.map)
        if (faults := describe_map_faults(hmap)) is not None:
            logger.warning(
                "%s: %s: a path cannot cross between parts, nor turn at such a crossing "
                "(hallsnap map check lists them)",
                args.map,
                faults,
            )
        extras = read_extras(args, None if args.build_map else args.map)
        starts = _starts(hmap, args)
        readings = _read_readings(args) if args.readings is not None else None
        match, calibrated = _run(hmap, args.odometry, starts, args)
        _check_turns_possible(match)
        if readings is not None:
            t = match.odometry.t
            check_overlap(
                readings.t,
                float(t[0]),
                float(t[-1]),
                source=str(args.readings),
                allow_none=args.allow_unlocated,
            )
        ranked = ranked_paths(match, starts, args)
        confidence = _confidence(match, starts, ranked, args)
        map_file = write_built_map(files, hmap) if args.build_map else _map_file(args.map)
        summary = write_snap(
            files,
            hmap,
            match,
            map_file,
            plot=not args.no_plot,
            calibrated=calibrated,
            ranked=ranked if args.alternatives else (),
            start_confidence=start_confidence(match, ranked) if starts is None else None,
            placement=extras.placement,
        )
        found = None
        if readings is not None:
            found = write_located(
                files,
                hmap,
                match.path,
                readings,
                value=args.value,
                units=args.units,
                placement=extras.placement,
            )
        write_extras(files, hmap, match, found, extras)
        if not args.no_plot:
            write_viewer(files, hmap, match, summary, found, units=args.units)
    return _SnapRun(hmap, match, calibrated, found, files, ranked, starts is None, confidence)


LOW_CONFIDENCE = 0.5
"""A path (or start) less probable than this, among the best listed, gets a warning: the
others listed are then together more probable than it."""


def _confidence(
    match: PathMatch,
    starts: Sequence[Start] | None,
    ranked: Sequence[Ranked],
    args: argparse.Namespace,
) -> float | None:
    """The confidence to warn by, None where there is none.

    Of the start found (``--start auto``), or of the best path listed (``--alternatives``).
    """
    if starts is None:
        return start_confidence(match, ranked)
    return float(ranked[0].confidence) if args.alternatives and ranked else None


def _check_turns_possible(match: PathMatch) -> None:
    """Refuse a snap that no path could make right.

    The log turns, but the part of the map it starts on cannot (a map in pieces, the
    start on a straight piece of it).
    """
    hmap, result = match.hmap, match.result
    part = map_parts(hmap)
    mine = part[hmap.hallways[:, 0]] == part[result.start.node]
    d = hmap.xy_m[hmap.hallways[mine, 1]] - hmap.xy_m[hmap.hallways[mine, 0]]
    axis = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    bend = np.abs(np.angle(np.exp(2j * (axis - axis[0])))) / 2  # 0 .. pi/2, either way
    if bend.max(initial=0.0) > np.radians(STRAIGHT_DEG):
        return  # the part has a turn
    turns = [
        s.segment.turn_rad
        for s in result.segments[1:]
        if np.radians(45) <= abs(s.segment.turn_rad) <= np.radians(135)
    ]
    if turns:
        raise SnapError(
            f"no path on the map can fit the log: it turns {len(turns)} time(s) (by "
            f"{np.degrees(abs(turns[0])):.0f} deg first), but the part of the map it starts "
            f"on ({float(np.hypot(*d.T).sum()):.0f} m of hallway in one line) has no turn; "
            f"the map is in {int(part.max()) + 1} part(s) (hallsnap map check)"
        )


STRAIGHT_DEG = 10.0  # hallways this parallel are one line (the straight-through tolerance)

MAX_TURNAROUND_POINTS = 2000
"""Most points a map may have with the turnaround points of ``--turnarounds M``: the runs
the search weighs grow with the square of the points along each line of hallways (the
office map, 550 m of hallway: 1 GB at 0.25 m, 2,185 points; 4 GB at 0.15 m).  The option
is to be replaced with the decoder of issue 17; this only bounds it."""


def _check_turnaround_points(hmap: HallwayMap, spacing_m: float) -> None:
    if not spacing_m:
        return
    n = hmap.count_with_turnaround_points(spacing_m=spacing_m)
    if n > MAX_TURNAROUND_POINTS:
        raise SnapError(
            f"--turnarounds {spacing_m:g}: the map would have {n:,} points with its "
            f"turnaround points; at most {MAX_TURNAROUND_POINTS:,} (the search grows with "
            "their square along each hallway): a larger spacing"
        )


def _plain_options(args: argparse.Namespace) -> list[str]:
    """The options given that only the plain snap (without excursions) has a use for."""
    return given_needing(args, PLAIN)


def _excursions(args: argparse.Namespace) -> bool | Literal["auto"]:
    """``--excursions`` for :func:`snap_odometry`: 'auto' only where nothing rules it out."""
    if args.excursions == "auto":
        return False if _plain_options(args) else "auto"
    return str(args.excursions) == "on"


def _ruled_out(match: PathMatch, args: argparse.Namespace) -> PathMatch:
    """``match`` saying why 'auto' did not try excursions, where options ruled it out."""
    if args.excursions != "auto" or not (given := _plain_options(args)):
        return match
    reason = f"not tried: {', '.join(given)} given (the plain snap's options)"
    return dataclasses.replace(match, excursion_check=ExcursionCheck.not_tried(reason))


def _print_snap(done: _SnapRun, units: str | None, *, alternatives: bool) -> None:
    print(_describe(done.hmap, done.match))
    if done.start_found:
        print(describe_start(done.match, done.ranked))
    if alternatives and done.ranked:
        print(describe_alternatives(done.match, done.ranked))
    if done.confidence is not None and done.confidence < LOW_CONFIDENCE:
        logger.warning(
            "low confidence: the path found has a probability of %.2f among the best "
            "paths; others fit the log almost as well (summary.json, --alternatives N)",
            done.confidence,
        )
    print(_describe_noise(noise_of(done.match.result)))
    if done.calibrated is not None:
        print(_describe_calibration(done.calibrated))
    if done.found is not None:
        print(_describe_located(done.hmap, done.found, units))
    print(_wrote(done.files))


def _evaluate(args: argparse.Namespace) -> int:
    out = args.out if args.out is not None else args.path.parent
    inputs = [args.path, args.groundtruth, args.odometry]
    with _outputs(args, out, EVALUATION_FILES, inputs) as files:
        truth = read_poses(args.groundtruth)
        path = read_poses(args.path)
        found = {
            "snapped": evaluate(
                path.t, path.x, path.y, truth.t, truth.x, truth.y, max_error_m=args.max_error
            )
        }
        if found["snapped"].coverage == 0:
            raise HallsnapError(
                f"{args.groundtruth}: no ground-truth time ({truth.t.min():.6g} to "
                f"{truth.t.max():.6g} s) falls where {args.path} has a position (its times "
                f"{path.t.min():.6g} to {path.t.max():.6g} s): on another clock?"
            )
        if args.odometry is not None:
            odometry = read_odometry(
                args.odometry, format=args.format, topic=args.topic, frames=args.tf_frames
            )
            x0, y0, heading = _start_pose(args.path, path)
            x, y, _ = odometry.dead_reckon(x0, y0, heading)
            found["dead_reckoning"] = evaluate(
                odometry.t, x, y, truth.t, truth.x, truth.y, max_error_m=args.max_error
            )
        document = evaluation_dict(found)
        text = json.dumps(document, indent=1, allow_nan=False)
        files.path("evaluation.json").write_text(text + "\n")
        write_errors_csv(files.path("errors.csv"), truth.t, truth.x, truth.y, found)
        if _plots_available():
            from hallsnap import plot_eval

            plot_eval.save_evaluation(files.path("evaluation.png"), found)
    for name, e in found.items():
        within = {2.0: e.within_2m, 5.0: e.within_5m, e.max_error_m: e.within_max}
        shown = ", ".join(f"within {m:g} m {100 * v:.0f} %" for m, v in sorted(within.items()))
        print(
            f"{name}: median {e.median_m:.2f} m, 90 % within {e.p90_m:.2f} m; {shown}; "
            f"coverage {100 * e.coverage:.0f} %"
        )
    print(_wrote(files))
    return 0


def _start_pose(path_file: Path, path: Poses) -> tuple[float, float, float]:
    """The start a snap used (its summary.json), else the path's first pose."""
    summary = path_file.with_name("summary.json")
    if summary.is_file():
        try:
            start = read_json(summary, "summary")["start"]
            pose = float(start["x"]), float(start["y"]), float(np.radians(start["heading_deg"]))
        except (HallsnapError, ValueError, KeyError, TypeError, OverflowError):
            pass
        else:
            if np.isfinite(pose).all() and max(map(abs, pose[:2])) <= MAX_COORDINATE_M:
                return pose
    return float(path.x[0]), float(path.y[0]), float(path.theta[0])


def _noise(args: argparse.Namespace) -> int:
    summary_path = args.run / "summary.json" if args.run.is_dir() else args.run
    check_readable(summary_path, "summary")
    with _outputs(args, summary_path.parent, ("noise.png",), [summary_path]) as files:
        summary = read_json(summary_path, "summary", HallsnapError)
        corrections = Corrections.from_summary(summary, str(summary_path))
        noise = estimate_noise(corrections.motion_error, corrections.rotation_error_rad)
        write_noise(files, corrections, title=f"corrections each snap needed: {_name_of(summary)}")
    print(_describe_noise(noise))
    print(_wrote(files))
    return 0


def _describe_noise(noise: NoiseEstimate) -> str:
    m, r = noise.motion, noise.rotation
    text = (
        f"noise: motion median {100 * m.median:+.1f} % (MAD {100 * m.mad:.1f} %, 90 % "
        f"within {100 * m.p90_abs:.1f} %, max {100 * m.max_abs:.1f} %); rotation median "
        f"{np.degrees(r.median):+.1f} deg (MAD {np.degrees(r.mad):.1f}, 90 % within "
        f"{np.degrees(r.p90_abs):.1f}, max {np.degrees(r.max_abs):.1f} deg)"
    )
    if not noise.doubtful:
        return text + "; no doubtful snaps"
    lines = [text + f"; {len(noise.doubtful)} doubtful snap(s):"]
    lines += [f"  segment {d.segment}: {d.reason}" for d in noise.doubtful[:10]]
    if len(noise.doubtful) > 10:
        lines.append(f"  ... and {len(noise.doubtful) - 10} more in summary.json")
    return "\n".join(lines)


def _describe_calibration(calibrated: Calibrated) -> str:
    c = calibrated.calibration

    def show(e: Estimate, scale: float = 1.0, digits: int = 3) -> str:
        return f"{e.value * scale:.{digits}f} +- {e.stderr * scale:.{digits}f}"

    before, after = calibrated.first.result, calibrated.corrected.result
    changed = "changed" if path_changed(calibrated) else "unchanged"
    verdict = (
        ""
        if calibrated.accepted
        else "; REFUSED: the corrected log fits the map "
        "worse or a scale is implausible (rooms off the map?), the uncorrected path "
        "is kept"
    )
    return (
        f"calibration ({len(calibrated.history) - 1} rounds): motion scale "
        f"{show(c.motion_scale)}, turn scale left {show(c.turn_scale_left)} right "
        f"{show(c.turn_scale_right)}, heading drift "
        f"{show(c.drift_rad_s, float(np.degrees(60.0)), 2)} deg/min; score "
        f"{before.score:.3f} -> {after.score:.3f}, path {changed}{verdict}"
    )


def _locate(args: argparse.Namespace) -> int:
    inputs = [args.path, args.readings, args.map]
    with _outputs(args, args.out, LOCATE_FILES, inputs) as files:
        path = read_path(args.path)
        map_file = args.map if args.map is not None else _map_of(args.path)
        hmap = read_map(map_file)
        readings = _read_readings(args)
        check_overlap(
            readings.t,
            float(np.min(path.t)),
            float(np.max(path.t)),
            source=str(args.readings),
            allow_none=args.allow_unlocated,
        )
        placement = locate_placement(args, map_file)
        found = write_located(
            files, hmap, path, readings, value=args.value, units=args.units, placement=placement
        )
    print(_describe_located(hmap, found, args.units))
    print(_wrote(files))
    return 0


def _read_readings(args: argparse.Namespace) -> Readings:
    """Read (and check) the readings before anything is written."""
    readings = read_readings_csv(args.readings, time_column=args.time_column)
    if args.value is not None:
        column_values(readings, args.value)
    return readings


def _name_of(summary: object) -> str:
    name = summary.get("map", "") if isinstance(summary, dict) else ""
    return one_line(name if isinstance(name, str) else "", limit=ID_CHARS)


def _map_of(path_csv: Path) -> Path:
    """The map a snap used, from the summary.json beside its path.csv."""
    summary = Path(path_csv).with_name("summary.json")
    try:
        return Path(read_json(summary, "summary")["map_file"])
    except (HallsnapError, OSError, ValueError, KeyError, TypeError) as err:
        raise HallsnapError(
            f"{summary}: cannot tell which map {path_csv} was snapped onto; give --map MAP"
        ) from err


def _describe(hmap: HallwayMap, match: PathMatch) -> str:
    r = match.result
    ids = route_ids(match)
    shown = ids if len(ids) <= 16 else [*ids[:8], "...", *ids[-7:]]
    route = " > ".join(_id(i) for i in shown)
    back = turnarounds(match)
    away = sum(s.off_map for s in r.segments)
    kept = sum(s.segment.weak for s in r.segments[1:])
    dropped = sum(len(s.segment.joined_turns_rad) for s in r.segments)
    notes = [
        f"{n} {what}{'s' if n != 1 else ''} {where}"
        for n, what, where in (
            (len(back), "turnaround", "mid-hallway"),
            (away, "excursion", "off the map"),
            (kept, "weak turn", "taken for a turn"),
            (dropped, "weak turn", "taken for none"),
        )
        if n
    ]
    if notes:
        route += f" ({', '.join(notes)})"
    check = match.excursion_check
    auto = [] if check is None else [f"excursions (auto): {check.reason}"]
    on_map = [s for s in r.segments if not s.off_map] or list(r.segments)
    motion = np.median([abs(s.motion_error) for s in on_map]) * 100
    rotation = np.degrees(np.median([abs(s.rotation_error_rad) for s in on_map]))
    return "\n".join(
        [
            f"snapped {len(match.odometry)} samples ({match.odometry.duration_s:.0f} s) in "
            f"{len(r.segments)} segment{'s' if len(r.segments) != 1 else ''} onto "
            f"{hmap.name or 'the map'} ({r.method}, {r.metric})",
            f"path: {route}",
            f"score {r.score:.3f}; median correction: motion {motion:.1f} %, "
            f"rotation {rotation:.1f} deg" + _drift_note(match.curvature_bias_rad_per_m),
            *auto,
        ]
    )


def _describe_confidence(match: PathMatch, confidence: float) -> str:
    start = match.result.start
    return (
        f"start {_id(match.hmap.ids[start.node])}, heading "
        f"{np.degrees(start.heading_rad):.0f} deg: confidence {confidence:.2f} among the best "
        "paths"
    )


def _id(node: str) -> str:
    """An intersection id as printed: escaped (a map's ids are not trusted) and cut."""
    return one_line(node, limit=ID_CHARS)


ID_CHARS = 40  # an id printed longer than this is cut


def _drift_note(rate_rad_per_m: float) -> str:
    """The heading drift per metre taken out of the log, if any (``--excursions``)."""
    return f"; odometry drift taken out: {describe_rate(rate_rad_per_m)}" if rate_rad_per_m else ""


def _describe_located(hmap: HallwayMap, found: LocatedReadings, units: str | None) -> str:
    located = found.located
    counts = {k: v for k, v in located_count(located).items() if v and k != "ok"}
    text = f"located {int(located.ok.sum())} of {len(located)} readings" + "".join(
        f"; {v} {k.replace('_', ' ')}" for k, v in counts.items()
    )
    if found.values is None:
        return text
    use = located.ok & np.isfinite(found.values)
    if not use.any():
        return text + f"\n{found.value}: no located values"
    k = int(np.flatnonzero(use)[np.argmin(found.values[use])])
    unit = f" {units}" if units else ""
    return text + (
        f"\n{found.value}: {found.values[use].min():.4g} to {found.values[use].max():.4g}"
        f"{unit}; lowest at ({located.x[k]:.1f}, {located.y[k]:.1f}) m on hallway "
        f"{_id(located.hallway_from[k])}-{_id(located.hallway_to[k])}"
    )


def _demo(args: argparse.Namespace) -> int:
    data = resources.files("hallsnap") / "data"
    truth = json.loads((data / "demo_truth.json").read_text())
    with resources.as_file(data) as folder:
        argv = [
            "snap",
            str(folder / truth["map"]),
            str(folder / truth["odometry"]),
            "--start",
            truth["start"],
            "--heading",
            str(truth["heading_deg"]),
            "--readings",
            str(folder / truth["readings"]),
            "--value",
            "temperature_c",
            "--units",
            "degC",
            "--out",
            str(args.out),
            *(["--force"] if args.force else []),
        ]
        snap_args = _parser().parse_args(argv)
        settle(snap_args)
        done = _snap_and_write(snap_args)
    _print_snap(done, "degC", alternatives=False)
    hmap, match, found = done.hmap, done.match, done.found
    if found is not None and found.values is not None:
        pieces, means = hallway_profile(hmap, found.located, found.values)
        cold = pieces[np.argmin(means)].mean(axis=0)
        spot = np.array([truth["cold_spot"]["x"], truth["cold_spot"]["y"]])
        print(
            f"the coldest metre of hallway is {np.hypot(*(cold - spot)):.1f} m from the "
            f"draughty window at ({spot[0]:g}, {spot[1]:g}): see values.png"
        )
    ids = route_ids(match)
    if ids == truth["intersections"]:
        print(f"the path found is the known walk ({len(ids)} intersections)")
        return 0
    print("the path found differs from the known walk", file=sys.stderr)
    return DEMO_MISMATCH
