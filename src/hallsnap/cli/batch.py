"""``hallsnap batch``: many logs, each snapped as ``hallsnap snap`` does it, into one table.

Every log runs the snap command's own code (:func:`hallsnap.cli.snapping._snap_and_write`)
on the batch's options with its own odometry, start, map, readings and output folder, so
that its folder holds what ``hallsnap snap`` would have written, and its row of
``batch.csv`` the figures of that snap (:func:`hallsnap.batch.figures`).  The work is spread
by :func:`hallsnap.batch.run_batch` over this process, a process pool or a Dask cluster.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hallsnap import __version__
from hallsnap.batch import Log, Row, evaluate_path, evaluation_figures, figures, run_batch
from hallsnap.cli.common import SOME_FAILED, _executor, _load_map, _wrote
from hallsnap.cli.snapping import _snap_and_write
from hallsnap.errors import BatchError
from hallsnap.io.atomic import OutputSet
from hallsnap.io.batch_table import TABLE_FILES, write_table
from hallsnap.io.manifest import gather_logs
from hallsnap.map import HallwayMap
from hallsnap.parallel import core_count

__all__ = ["run_batch_command"]

# not the snap's options: where the logs are and how the batch runs
_NOT_OPTIONS = frozenset(
    {"command", "debug", "logs", "out", "resume", "timeout", "workers", "scheduler", "dask"}
)
_SHOWN_ERRORS = 10  # failed logs named on stderr; batch.csv has them all


def run_batch_command(args: argparse.Namespace) -> int:
    """``hallsnap batch``: 0 if every log was snapped, ``SOME_FAILED`` if some failed."""
    _map_of(args.map)  # a bad map stops the batch before any log; the workers inherit it
    logs = [_with_start(log, args) for log in gather_logs(args.logs)]
    if args.scheduler is not None:  # workers elsewhere, in other folders
        args, logs = _absolute(args), [_absolute_log(log) for log in logs]
    workers = min(args.workers or core_count(), max(1, len(logs)))
    with _executor(args, workers) as executor:
        bar = _progress(len(logs))
        rows = run_batch(
            logs,
            functools.partial(_snap_log, args),
            args.out,
            executor=executor,
            options=_options(args),
            resume=args.resume,
            timeout_s=args.timeout,
            progress=bar,
        )
    with OutputSet(args.out, owns=TABLE_FILES) as files:
        write_table(files, rows)
    return _report(rows, files)


def _with_start(log: Log, args: argparse.Namespace) -> Log:
    """``log`` with the command's start where its manifest gives none."""
    if log.start is not None or log.start_pose is not None:
        return log
    if args.start is None and args.start_pose is None:
        raise BatchError(
            f"{log.odometry}: no start: give --start NODE or --start-pose X,Y,DEG, or a "
            "start or start_pose column in a manifest"
        )
    return dataclasses.replace(
        log, start=args.start, heading_deg=args.heading, start_pose=args.start_pose
    )


def _absolute(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with the output folder and a map file (not a bundled name) absolute."""
    out = argparse.Namespace(**vars(args))
    out.out = args.out.absolute()
    out.map = args.map.absolute() if args.map.exists() else args.map
    return out


def _absolute_log(log: Log) -> Log:
    def absolute(p: Path | None) -> Path | None:
        return None if p is None else p.absolute()

    return dataclasses.replace(
        log,
        odometry=log.odometry.absolute(),
        map=absolute(log.map),
        readings=absolute(log.readings),
        groundtruth=absolute(log.groundtruth),
    )


def _options(args: argparse.Namespace) -> dict[str, str]:
    """The options a log's outputs depend on, as text: a resumed log must match them."""
    given = {k: str(v) for k, v in sorted(vars(args).items()) if k not in _NOT_OPTIONS}
    return given | {"hallsnap": __version__}


def _snap_log(args: argparse.Namespace, log: Log, folder: Path) -> Row:
    """One log, as ``hallsnap snap`` with the batch's options; its figures for the table."""
    each = argparse.Namespace(**vars(args))
    each.odometry, each.out, each.readings = log.odometry, folder, log.readings
    each.start, each.heading, each.start_pose = log.start, log.heading_deg, log.start_pose
    each.map = log.map if log.map is not None else args.map
    each.build_map, each.at_times = False, None  # snap's, for one log's own files
    done = _snap_and_write(each, _map_of(each.map))
    row = figures(done.match, calibrated=done.calibrated)
    if log.groundtruth is not None:
        found = evaluate_path(done.match.path, log.groundtruth, max_error_m=args.max_error)
        with OutputSet(folder) as files:
            document = {"snapped": found.as_dict()}
            files.path("evaluation.json").write_text(json.dumps(document, indent=1) + "\n")
        row |= evaluation_figures(found)
    return row


def _map_of(path: Path) -> HallwayMap:
    """The map at ``path``, read once per process (again if the file changes)."""
    try:
        stat = path.stat()
        stamp = (stat.st_mtime_ns, stat.st_size)
    except OSError:  # a bundled map's name, or missing: _load_map says which
        stamp = (0, 0)
    return _read_map(str(path), stamp)


@functools.lru_cache(maxsize=16)
def _read_map(name: str, stamp: tuple[int, int]) -> HallwayMap:
    return _load_map(name)


def _progress(total: int) -> Callable[[int], None]:
    """A progress bar with an ETA on stderr (tqdm); called with the logs done."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc="batch", unit="log", file=sys.stderr, smoothing=0.1)

    def update(done: int) -> None:
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    if total == 0:
        bar.close()
    return update


def _report(rows: Sequence[Row], files: OutputSet) -> int:
    failed = [r for r in rows if r["status"] != "ok"]
    print(f"batch: {len(rows) - len(failed)} of {len(rows)} logs snapped, {len(failed)} failed")
    for r in failed[:_SHOWN_ERRORS]:
        print(f"  {r['log']}: {r['status']}", file=sys.stderr)
    if len(failed) > _SHOWN_ERRORS:
        print(f"  ... and {len(failed) - _SHOWN_ERRORS} more in batch.csv", file=sys.stderr)
    print(_wrote(files))
    return SOME_FAILED if failed else 0
