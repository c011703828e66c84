"""Snap many logs: on every core of this machine, or on any executor (a Dask cluster, Ray).

A batch is a list of :class:`Log` records (a file each, its start, and optionally its own
map, readings and ground truth), and gives one row per log for a table of them all
(:func:`row_columns`): its status, ``ok`` or ``error:`` and a one-line message, and the
figures of its snap.  A log that fails, or runs past its time limit, is a row with its
error; it never ends the batch.

- :func:`snap_many` snaps the logs onto one map through :func:`hallsnap.snap_odometry`
  (or any function of its signature) and returns each log's match and row, in memory.
- :func:`run_batch` runs a task that writes each log's files into a folder of its own,
  ``out/<log name>/``, and keeps that log's row beside them (``batch-row.json``, written
  last): a folder holding it is complete, so that a batch run again with ``resume``
  skips the logs it holds and a killed batch loses nothing it had finished.
  ``hallsnap batch`` runs the snap command's own task through it.

The figures of a snap (:func:`figures`) are its ``summary.json`` document flattened
(``noise.motion_error.median``; a list gives its length: ``segments``, ``intersections``), so
that whatever the snap reports shows in the table, plus ``samples`` and
``off_map_share``.  Executors are those of :mod:`hallsnap.parallel`; every job carries
what it needs, so that a worker of a cluster needs only hallsnap and the files.

Examples
--------
>>> import numpy as np, pathlib, tempfile
>>> from hallsnap import HallwayMap, walk_odometry
>>> from hallsnap.io.odometry_csv import write_odometry_csv
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0), ("C", 20, 15)],
...                                [("A", "B"), ("B", "C")])
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_odometry_csv(folder / "walk.csv",
...                    walk_odometry(hmap, ["A", "B", "C"], rng=np.random.default_rng(0)))
>>> logs = [Log(folder / "walk.csv", "walk", start="A", heading_deg=0.0),
...         Log(folder / "gone.csv", "gone", start="A")]
>>> found = snap_many(hmap, logs)
>>> [(r.row["status"], r.row.get("intersections")) for r in found]  # doctest: +ELLIPSIS
[('ok', 3), ('error: ...gone.csv: odometry file not found', None)]
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hallsnap.calibrate import Calibrated
from hallsnap.deadline import call_within
from hallsnap.errors import BatchError, HallsnapError
from hallsnap.evaluate import Evaluation, evaluate
from hallsnap.io.atomic import OutputSet
from hallsnap.io.formats import read_odometry, read_poses
from hallsnap.io.results import summary_dict
from hallsnap.map import HallwayMap
from hallsnap.outputs import calibration_dict
from hallsnap.parallel import Executor, Inline, completed
from hallsnap.path import SnappedPath
from hallsnap.pipeline import PathMatch, snap_odometry
from hallsnap.search import Start, start_at_node, start_at_pose

__all__ = [
    "HEAD",
    "MARKER",
    "Log",
    "LogResult",
    "Row",
    "error_row",
    "evaluate_path",
    "evaluation_figures",
    "figures",
    "off_map_share",
    "row_columns",
    "run_batch",
    "snap_many",
    "starts_of",
]

logger = logging.getLogger(__name__)

Scalar = str | int | float | bool | None
Row = dict[str, Scalar]

HEAD = ("log", "status", "samples", "segments", "score", "off_map_share", "time_s")
"""The table's first columns; the rest follow in the order the rows bring them."""

MARKER = "batch-row.json"
"""A log's row, written into its folder after everything else: the folder is complete."""

AUTO = "auto"  # a start to search for (global localisation), unless a node has that id


@dataclass(frozen=True, slots=True)
class Log:
    """One log of a batch.

    Attributes
    ----------
    odometry : Path
        The odometry file (any format :func:`hallsnap.io.formats.read_odometry` reads).
    name : str
        Its name in the table, and its folder under the batch's output folder:
        ``/``-separated, relative (``a/odometry``).
    start : str or None
        The intersection it starts at, ``"auto"`` to search for it, or None (with
        ``start_pose``, or for a caller to fill in).
    heading_deg : float or None
        The heading at ``start``, degrees counter-clockwise from +x; None: every hallway
        leaving it is tried.
    start_pose : (float, float, float) or None
        A start on a hallway instead, ``x, y`` (m) and heading (degrees).
    map, readings, groundtruth : Path or None
        Its own map (else the batch's), sensor readings to locate, and ground-truth poses
        to evaluate the path against.
    """

    odometry: Path
    name: str
    start: str | None = None
    heading_deg: float | None = None
    start_pose: tuple[float, float, float] | None = None
    map: Path | None = None
    readings: Path | None = None
    groundtruth: Path | None = None


@dataclass(frozen=True, slots=True, eq=False)
class LogResult:
    """A log of :func:`snap_many`, its table row, and its match (None if it failed)."""

    log: Log
    row: Row
    match: PathMatch | None


def starts_of(hmap: HallwayMap, log: Log) -> tuple[Start, ...] | None:
    """The starts to try for ``log``; ``None`` for an unknown start (to be searched for)."""
    if log.start_pose is not None:
        x, y, deg = log.start_pose
        return start_at_pose(hmap, x, y, float(np.radians(deg)))
    if log.start is None or (log.start == AUTO and AUTO not in hmap.ids):
        return None
    heading = None if log.heading_deg is None else float(np.radians(log.heading_deg))
    return start_at_node(hmap, log.start, heading)


def figures(match: PathMatch, *, calibrated: Calibrated | None = None) -> Row:
    """The table's figures of one snap: ``samples``, ``off_map_share`` and its summary.

    The summary is the ``summary.json`` document (:func:`hallsnap.io.results.summary_dict`,
    with the ``calibration`` section if ``calibrated``), flattened: nested keys joined by
    dots, a list as its length, nulls left out.

    Examples
    --------
    >>> import numpy as np
    >>> from hallsnap import HallwayMap, snap_odometry, start_at_node, walk_odometry
    >>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 20, 0)], [("A", "B")])
    >>> odo = walk_odometry(hmap, ["A", "B"], rng=np.random.default_rng(0))
    >>> row = figures(snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0)))
    >>> row["segments"], row["off_map_share"], row["start.intersection"]
    (1, 0.0, 'A')
    >>> row["noise.motion_error.mad"]
    0.0
    """
    summary = summary_dict(match)
    if calibrated is not None:
        summary["calibration"] = calibration_dict(calibrated)
    return {"samples": len(match.odometry), "off_map_share": off_map_share(match)} | _flat(summary)


def off_map_share(match: PathMatch) -> float:
    """The share of the log's travel that its path places off the map (0: none)."""
    travel = np.abs(match.odometry.dm)
    total = float(travel.sum())
    off = match.path.off_map
    if total <= 0 or off.size != travel.size:
        return 0.0
    return float(travel[off].sum() / total)


def evaluate_path(path: SnappedPath, groundtruth: Path, *, max_error_m: float) -> Evaluation:
    """The path's errors against the ground-truth poses in the file ``groundtruth``."""
    truth = read_poses(groundtruth)
    return evaluate(path.t, path.x, path.y, truth.t, truth.x, truth.y, max_error_m=max_error_m)


def evaluation_figures(found: Evaluation) -> Row:
    """The table's figures of an evaluation: its ``as_dict()``, each prefixed ``eval.``."""
    return _flat(found.as_dict(), "eval.")


def _flat(document: Mapping[str, Any], prefix: str = "") -> Row:
    """``document``'s leaves under dotted keys; a list becomes its length; no nulls."""
    out: Row = {}
    for key, value in document.items():
        name = prefix + key
        if isinstance(value, Mapping):
            out.update(_flat(value, name + "."))
        elif isinstance(value, list | tuple):
            out[name] = len(value)
        elif isinstance(value, np.generic):
            out[name] = value.item()
        elif value is not None:
            out[name] = value
    return out


def error_row(name: str, err: BaseException, time_s: float) -> Row:
    """The row of a log that failed: its status is ``error:`` and a one-line message."""
    message = str(err) if isinstance(err, HallsnapError) else f"internal error: {err!r}"
    return {"log": name, "status": "error: " + " ".join(message.split()), "time_s": time_s}


def row_columns(rows: Iterable[Mapping[str, Scalar]]) -> list[str]:
    """The table's columns: :data:`HEAD`, then every other key in the order met."""
    seen = dict.fromkeys(HEAD)
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def snap_many(
    hmap: HallwayMap,
    logs: Sequence[Log],
    executor: Executor | None = None,
    *,
    snapper: Callable[..., PathMatch] = snap_odometry,
    timeout_s: float | None = None,
    max_error_m: float = 2.0,
    progress: Callable[[int], None] | None = None,
) -> list[LogResult]:
    """Snap every log onto ``hmap``, on ``executor``; a result per log, in order.

    Parameters
    ----------
    hmap : HallwayMap
        The map, for every log; it travels with each job (a map pickles small).
    logs : sequence of Log
        The logs; each is read by :func:`hallsnap.io.formats.read_odometry`.
    executor : optional
        Anything with ``submit(fn, *args)`` returning a future (see
        :mod:`hallsnap.parallel`): a ``ProcessPoolExecutor``, a Dask ``Client``, or
        another of their kind.  Default: this process, one log after another.
    snapper : callable, keyword-only
        ``snapper(hmap, odometry, starts)`` snaps one log: :func:`hallsnap.snap_odometry`
        by default; a ``functools.partial`` of it sets its options.  It must pickle
        for an executor of other processes.
    timeout_s : float, optional
        A log that takes longer is stopped (:mod:`hallsnap.deadline`) and is an error.
    max_error_m : float
        The ``eval.within_max`` threshold for logs with ground truth.
    progress : callable, optional
        Called with the number of logs done after each one.

    Raises
    ------
    BatchError
        If a log has a map of its own: ``hmap`` is every log's (see :func:`run_batch`).
    """
    if own := [log.name for log in logs if log.map is not None]:
        raise BatchError(f"{own[0]}: a log of its own map; snap_many snaps all onto hmap")
    jobs = [(snapper, hmap, log, timeout_s, max_error_m) for log in logs]
    out: list[LogResult | None] = [None] * len(jobs)
    for done, (k, future) in enumerate(completed(executor or Inline(), _snap_job, jobs), 1):
        try:
            out[k] = future.result()
        except Exception as err:  # noqa: BLE001 - its worker died: the log's error
            out[k] = LogResult(logs[k], error_row(logs[k].name, _died(err), 0.0), None)
        if progress:
            progress(done)
    return [r for r in out if r is not None]


_SnapJob = tuple[Callable[..., PathMatch], HallwayMap, Log, float | None, float]


def _snap_job(job: _SnapJob) -> LogResult:
    snapper, hmap, log, timeout_s, max_error_m = job
    t0 = time.perf_counter()
    try:
        match = call_within(timeout_s, _snap_log, snapper, hmap, log)
        row = figures(match)
        if log.groundtruth is not None:
            found = evaluate_path(match.path, log.groundtruth, max_error_m=max_error_m)
            row |= evaluation_figures(found)
    except Exception as err:  # every failure is the log's row
        logger.debug("%s failed", log.name, exc_info=True)  # with --debug: the traceback
        return LogResult(log, error_row(log.name, err, time.perf_counter() - t0), None)
    head: Row = {"log": log.name, "status": "ok", "time_s": time.perf_counter() - t0}
    return LogResult(log, head | row, match)


def _snap_log(snapper: Callable[..., PathMatch], hmap: HallwayMap, log: Log) -> PathMatch:
    return snapper(hmap, read_odometry(log.odometry), starts_of(hmap, log))


def _died(err: Exception) -> HallsnapError:
    return HallsnapError(f"its worker died ({type(err).__name__}: {err})")


Task = Callable[[Log, Path], Row]
"""Does one log of :func:`run_batch`: writes its files into the folder, returns its figures."""


def run_batch(
    logs: Sequence[Log],
    task: Task,
    out: Path,
    *,
    executor: Executor | None = None,
    options: Mapping[str, Any] | None = None,
    resume: bool = False,
    timeout_s: float | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Row]:
    """Run ``task(log, out / log.name)`` for every log, on ``executor``; a row per log.

    Each log's row is written into its folder last (:data:`MARKER`, with ``options`` and
    the log's own fields); the marker is removed first, so a folder holds one only when
    the task finished.  With ``resume``, a log whose folder holds its marker with the
    same ``options`` and fields (its start, map, ...) is not run again: its row is read
    back.  ``task`` must pickle for an executor of other
    processes; whatever it raises makes the log's row an error, as does running longer
    than ``timeout_s``.
    """
    settings = dict(options or {})
    rows: list[Row | None] = [
        _done_before(out / log.name, log, settings) if resume else None for log in logs
    ]
    todo = [k for k, row in enumerate(rows) if row is None]
    if progress and len(todo) < len(logs):
        progress(len(logs) - len(todo))
    jobs = [(task, logs[k], out / logs[k].name, settings, timeout_s) for k in todo]
    for done, (j, future) in enumerate(completed(executor or Inline(), _file_job, jobs), 1):
        log = logs[todo[j]]
        try:
            rows[todo[j]] = future.result()
        except Exception as err:  # noqa: BLE001 - its worker died: the log's error
            rows[todo[j]] = error_row(log.name, _died(err), 0.0)
        if progress:
            progress(len(logs) - len(todo) + done)
    return [r for r in rows if r is not None]


_FileJob = tuple[Task, Log, Path, dict[str, Any], float | None]


def _file_job(job: _FileJob) -> Row:
    task, log, folder, options, timeout_s = job
    t0 = time.perf_counter()
    try:
        (folder / MARKER).unlink(missing_ok=True)
        found = call_within(timeout_s, task, log, folder)
        row: Row = {"log": log.name, "status": "ok", "time_s": time.perf_counter() - t0}
        row |= found
        with OutputSet(folder) as files:
            document = {"options": options, "log": _spec(log), "row": row}
            files.path(MARKER).write_text(json.dumps(document, indent=1) + "\n")
    except Exception as err:  # every failure is the log's row
        logger.debug("%s failed", log.name, exc_info=True)  # with --debug: the traceback
        return error_row(log.name, err, time.perf_counter() - t0)
    return row


def _spec(log: Log) -> dict[str, str | None]:
    """``log``'s fields as text, for its marker: a resumed log must be the same log."""
    return {f: None if (v := getattr(log, f)) is None else str(v) for f in Log.__slots__}


def _done_before(folder: Path, log: Log, options: Mapping[str, Any]) -> Row | None:
    """The row a finished earlier run of ``log`` left in ``folder`` with these options."""
    try:
        document = json.loads((folder / MARKER).read_text(encoding="utf-8"))
        row = document["row"]
        same = document["options"] == options and document["log"] == _spec(log)
        same = same and str(row["status"]) == "ok"
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return dict(row) if same else None
