"""The result files of a run, written together or not at all (used by the command line).

:func:`write_snap` writes ``summary.json``, ``path.csv``, the GeoJSON layers of the path
(``path.geojson``, ``intersections.geojson``, ``excursions.geojson``:
:mod:`hallsnap.io.layers`) and ``report.png`` (drawn in a background worker meanwhile);
:func:`write_located` writes ``readings.csv``, ``readings.geojson`` and, for a value
column, ``values.png``; :func:`write_viewer` writes ``report.html``
(:mod:`hallsnap.viewer`).  They write
into an :class:`~hallsnap.io.atomic.OutputSet`, which publishes every file at the end or,
if anything fails, none.  Pictures need the ``plot`` extra; without it they are skipped
with a warning (logged), and so is ``report.html`` without plotly.
"""

from __future__ import annotations

import importlib.util
import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap import background
from hallsnap.calibrate import Calibrated
from hallsnap.errors import HallsnapError
from hallsnap.io.atomic import OutputSet
from hallsnap.io.gis import Placement
from hallsnap.io.layers import LAYER_FILES, write_path_layers
from hallsnap.io.readings import (
    Readings,
    column_values,
    write_readings_csv,
    write_readings_geojson,
)
from hallsnap.io.results import summary_dict, write_path_csv
from hallsnap.locate import Located, locate_readings
from hallsnap.map import HallwayMap
from hallsnap.path import SnappedPath
from hallsnap.pipeline import PathMatch, route_ids
from hallsnap.search import Ranked
from hallsnap.turnarounds import waypoints

logger = logging.getLogger(__name__)

__all__ = [
    "EVALUATION_FILES",
    "LOCATE_FILES",
    "SIMULATE_FILES",
    "SNAP_FILES",
    "STUDY_FILES",
    "Corrections",
    "LocatedReadings",
    "calibration_dict",
    "path_changed",
    "write_located",
    "write_noise",
    "write_snap",
    "write_viewer",
]

SNAP_FILES = (
    "summary.json",
    "path.csv",
    *LAYER_FILES,
    "path.tum",
    "path.gpkg",
    "path.bag",
    "path.mcap",
    "report.png",
    "report.html",
    "noise.png",
)
LOCATE_FILES = ("readings.csv", "readings.geojson", "values.png")
EVALUATION_FILES = ("evaluation.json", "errors.csv", "evaluation.png")
SIMULATE_FILES = ("odometry.csv", "truth.json")
STUDY_FILES = ("results.csv", "summary.csv", "study.png")


@dataclass(frozen=True, slots=True, eq=False)
class LocatedReadings:
    """Readings, where they were taken, and the value column that was mapped (if any)."""

    readings: Readings
    located: Located
    value: str | None
    values: NDArray[np.float64] | None


def write_snap(
    files: OutputSet,
    hmap: HallwayMap,
    match: PathMatch,
    map_file: Path,
    *,
    plot: bool,
    calibrated: Calibrated | None = None,
    ranked: Sequence[Ranked] = (),
    start_confidence: float | None = None,
    placement: Placement | None = None,
) -> dict[str, Any]:
    """Stage the files of a snap; return ``summary.json``, which records the map used.

    ``hmap`` is the map to draw (the caller's, without turnaround points); ids come from
    the map snapped onto, ``match.hmap``, which ``ranked`` must have been found on too.
    ``start_confidence``: for a start that was searched for, the share of the best paths
    that start there (``start.confidence`` in ``summary.json``).  ``placement`` places
    the GeoJSON layers in the world (default: the local map frame); ``summary.json``
    records it.
    """
    place = placement or Placement.local()
    report = _start_report(files, hmap, match) if plot else None
    try:
        summary = {**summary_dict(match), "map_file": str(map_file.resolve())}
        summary["placement"] = place.as_dict()
        if calibrated is not None:
            summary["calibration"] = calibration_dict(calibrated)
        if ranked:
            summary["alternatives"] = [alternative_dict(match.hmap, r) for r in ranked]
        if start_confidence is not None:
            summary["start"]["confidence"] = start_confidence
        files.path("summary.json").write_text(
            json.dumps(summary, indent=1, allow_nan=False) + "\n"
        )
        write_path_csv(files.path("path.csv"), match.path)
        write_path_layers(files, match, place)
        if report is not None:
            report.wait()
    except BaseException:  # an error, or a stop (Ctrl-C, hallsnap batch --timeout)
        if report is not None:
            report.cancel()  # so that it writes nothing after the temporaries are gone
        raise
    return summary


def write_viewer(
    files: OutputSet,
    hmap: HallwayMap,
    match: PathMatch,
    summary: dict[str, Any],
    found: LocatedReadings | None = None,
    *,
    units: str | None = None,
) -> bool:
    """Stage ``report.html``; False (and a warning) without plotly.

    ``summary`` is the ``summary.json`` document :func:`write_snap` returned; ``found``
    the readings :func:`write_located` placed, coloured first by their value column
    (with ``units``).
    """
    if importlib.util.find_spec("plotly") is None:
        _warn_missing("report.html", "plotly")
        return False
    from hallsnap.view_run import readings_view, run_view_of
    from hallsnap.viewer import write_report_html

    shown = None
    if found is not None:
        shown = readings_view(found.readings, found.located, value=found.value, units=units)
    write_report_html(files.path("report.html"), run_view_of(hmap, match, summary, shown))
    return True


def write_located(
    files: OutputSet,
    hmap: HallwayMap,
    path: SnappedPath,
    readings: Readings,
    *,
    value: str | None,
    units: str | None,
    placement: Placement | None = None,
) -> LocatedReadings:
    """Locate ``readings`` on ``path`` and stage their files (and the values map)."""
    located = locate_readings(hmap, path, readings.t)
    write_readings_csv(files.path("readings.csv"), readings, located)
    write_readings_geojson(files.path("readings.geojson"), readings, located, placement=placement)
    values = column_values(readings, value) if value is not None else None
    if values is not None and _have_matplotlib("values.png"):
        from hallsnap import plot

        label = f"{value} ({units})" if units else str(value)
        plot.save_values_map(files.path("values.png"), hmap, located, values, label=label)
    return LocatedReadings(readings, located, value, values)


def alternative_dict(hmap: HallwayMap, ranked: Ranked) -> dict[str, object]:
    """One entry of ``"alternatives"``: the path, its score and its confidence.

    ``hmap`` is the map the alternatives were found on (``PathMatch.hmap``); the
    intersections are listed as in ``summary.json`` (see :func:`hallsnap.turnarounds.waypoints`).
    """
    nodes = [ranked.start.node, *(n for s in ranked.segments for n in s.nodes[1:])]
    return {
        "intersections": [hmap.ids[i] for i in waypoints(hmap, nodes)],
        "score": ranked.score,
        "confidence": ranked.confidence,
    }


def calibration_dict(calibrated: Calibrated) -> dict[str, object]:
    """The ``"calibration"`` section: the estimates, each round, and what changed."""
    first, corrected = calibrated.first, calibrated.corrected
    return {
        **calibrated.calibration.as_dict(),
        "accepted": calibrated.accepted,
        "rounds": [c.as_dict() for c in calibrated.history],
        "score_before": first.result.score,
        "score_after": corrected.result.score,
        "path_changed": path_changed(calibrated),
        "intersections_before": route_ids(first),
    }


def path_changed(calibrated: Calibrated) -> bool:
    """Whether the corrected log's path differs from the first (its waypoints do)."""
    return route_ids(calibrated.first) != route_ids(calibrated.corrected)


def write_noise(files: OutputSet, corrections: Corrections, *, title: str) -> bool:
    """Stage ``noise.png`` of a run's corrections; False (and a warning) without matplotlib."""
    if not _have_matplotlib("noise.png"):
        return False
    from hallsnap import plot

    c = corrections
    plot.save_noise(
        files.path("noise.png"),
        c.t_start_s,
        c.motion_error,
        c.rotation_error_rad,
        c.doubtful,
        title=title,
    )
    return True


@dataclass(frozen=True, slots=True, eq=False)
class Corrections:
    """Per segment of a finished run: start time, corrections, and doubtful flags."""

    t_start_s: NDArray[np.float64]
    motion_error: NDArray[np.float64]
    rotation_error_rad: NDArray[np.float64]
    doubtful: NDArray[np.bool_]

    @classmethod
    def from_summary(cls, summary: dict[str, Any], where: str) -> Corrections:
        """From a ``summary.json`` document; ``where`` names it in errors."""
        try:
            segs = summary["segments"]
            values = [
                [float(s["t_start"]), *(_float_or_nan(s[k]) for k in _CORRECTIONS)] for s in segs
            ]
            doubtful = [bool(s.get("doubtful", False)) for s in segs]
        except (KeyError, TypeError, ValueError, OverflowError) as err:
            raise HallsnapError(
                f"{where}: expected hallsnap's summary.json, whose segments carry t_start, "
                f"motion_error and rotation_error_rad ({type(err).__name__}: {err})"
            ) from err
        a = np.array(values, dtype=np.float64).reshape(-1, 3)
        if not (np.isfinite(a[:, 0]).all() and not np.isinf(a).any()):
            raise HallsnapError(f"{where}: expected finite t_start and corrections")
        return cls(a[:, 0], a[:, 1], a[:, 2], np.array(doubtful, dtype=bool))


_CORRECTIONS = ("motion_error", "rotation_error_rad")


def _float_or_nan(value: Any) -> float:
    """A correction from ``summary.json``: ``null`` (an excursion off the map) is NaN."""
    return float("nan") if value is None else float(value)


def _start_report(files: OutputSet, hmap: HallwayMap, match: PathMatch) -> background.Job | None:
    """Start drawing report.png while the rest is written; without matplotlib, warn."""
    if not _have_matplotlib("report.png"):
        return None
    from hallsnap import plot

    return background.start(plot.save_report, files.path("report.png"), hmap, match)


def _have_matplotlib(what: str) -> bool:
    if importlib.util.find_spec("matplotlib") is not None:
        return True
    _warn_missing(what, "matplotlib")
    return False


def _warn_missing(what: str, package: str) -> None:
    logger.warning("no %s: it needs %s: pip install 'hallsnap[plot]'", what, package)
