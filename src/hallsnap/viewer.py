"""The interactive viewer: ``report.html``, one file that opens offline in any browser.

Drawn with Plotly (the ``plot`` or ``view`` extra), its JavaScript inlined: no server,
no network.  Above, the map with the dead-reckoned track and the snapped path; pointing
at the path tells the time, the segment and the corrections its snap needed (and every
per-sample column ``path.csv`` has beyond the pose); each segment has a marker listing
its fields from ``summary.json``, doubtful snaps are drawn over in red with their
reason, excursions off the map dashed, turnarounds as triangles.  The readings are
dots coloured by a column chosen from a menu, with a colour bar.  The legend toggles
every layer: the alternatives (``--alternatives N``) start hidden, so do the path
coloured by each extra per-sample column.  A time slider (with play and pause) moves
the device along the snapped path and the dead reckoning.  Below, the corrections of
every segment over time, with the slider's time as a line.

Long logs are thinned for display (:mod:`hallsnap.display`): each line keeps the
samples that carry its shape (at most 20,000) and 4,000 evenly spread in time; the
readings keep every ``k``-th, at most :data:`MAX_READINGS`; the slider has
:data:`SLIDER_STEPS` steps.  The files it writes stay at a few megabytes, most of it
Plotly's own JavaScript.

Examples
--------
>>> import numpy as np, pathlib, tempfile
>>> from hallsnap import HallwayMap
>>> from hallsnap.view_run import RunView
>>> hmap = HallwayMap.from_records([("A", 0, 0), ("B", 10, 0)], [("A", "B")])
>>> summary = {"segments": [{"index": 0, "t_start": 0.0, "t_end": 10.0, "from": "A",
...                          "to": "B", "motion_error": 0.01, "rotation_error_rad": 0.0}]}
>>> t = np.linspace(0, 10, 101)
>>> run = RunView(hmap, summary, {"t": t, "x": t, "y": 0 * t})
>>> out = pathlib.Path(tempfile.mkdtemp()) / "report.html"
>>> write_report_html(out, run)
>>> "<script src=" in out.read_text()                       # nothing loaded from outside
False
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.display import thin_line
from hallsnap.errors import MissingExtraError
from hallsnap.view_run import RunView, point_xy

__all__ = ["MAX_READINGS", "SLIDER_STEPS", "report_figure", "write_report_html"]

MAX_READINGS = 20_000  # dots an SVG plot redraws smoothly when a column is chosen
SLIDER_STEPS = 200  # steps of the time slider; each is a frame of three points
MAX_LABELS = 300  # intersections labelled with their id (more: on hover only)
XY_RESOLUTION_M = 1e-4  # coordinates drawn as path.csv writes them, to 0.1 mm
T_RESOLUTION_S = 0.05  # times as the hover shows them, to 0.1 s
RAW_COLOUR, PATH_COLOUR, MAP_COLOUR = "#d62728", "#2ca02c", "#c8c8c8"
DOUBT_COLOUR, TURN_COLOUR = "rgba(214, 39, 40, 0.35)", "#9467bd"
MISSING = "report.html needs plotly: pip install 'hallsnap[plot]'"

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def write_report_html(path: str | os.PathLike[str], run: RunView) -> None:
    """Write the viewer of ``run`` to ``path``: one HTML file, Plotly's script inlined.

    Raises
    ------
    MissingExtraError
        plotly is not installed.
    """
    figure = report_figure(run)
    _plotly_io().write_html(
        figure,
        os.fspath(path),
        validate=False,
        include_plotlyjs=True,
        full_html=True,
        auto_play=False,
        div_id="hallsnap-report",
        default_height="96vh",
        config={"scrollZoom": True, "displaylogo": False, "responsive": True},
    )


def report_figure(run: RunView) -> dict[str, Any]:
    """The viewer as a Plotly figure: a dict of ``data``, ``layout`` and ``frames``.

    The traces and the layout are checked by Plotly's figure objects; the slider's
    frames, two hundred copies of three one-point traces, are added as they are.
    """
    go, make_subplots = _plotly()
    fig = make_subplots(rows=2, cols=1, row_heights=[0.8, 0.2], vertical_spacing=0.06)
    scene = _Scene(run)
    for trace in scene.map_traces(go):
        fig.add_trace(trace, row=1, col=1)
    for trace in scene.time_traces(go):
        fig.add_trace(trace, row=2, col=1)
    first = len(fig.data)
    for trace, row in scene.device_traces(go):
        fig.add_trace(trace, row=row, col=1)
    for k, trace in enumerate(fig.data):
        trace.uid = f"trace-{k}"  # the same page for the same run (Plotly's are random)
    readings = [i for i, trace in enumerate(fig.data) if trace.legendgroup == "readings"]
    fig.update_layout(**scene.layout(readings), template="plotly_white")
    fig.update_yaxes(scaleanchor="x", scaleratio=1, title_text="y (m)", row=1, col=1)
    fig.update_xaxes(title_text="x (m)", row=1, col=1)
    fig.update_xaxes(title_text="t (s)", row=2, col=1)
    fig.update_yaxes(title_text="correction (%, deg)", row=2, col=1)
    document: dict[str, Any] = fig.to_plotly_json()
    document["frames"] = scene.frames(range(first, len(fig.data)))
    return document


def _plotly() -> tuple[Any, Any]:
    try:
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    return go, make_subplots


def _plotly_io() -> Any:
    try:
        import plotly.io
    except ImportError as err:
        raise MissingExtraError(MISSING) from err
    return plotly.io


class _Scene:
    """The pieces of one run's viewer, thinned for display."""

    def __init__(self, run: RunView) -> None:
        self.run = run
        self.t = np.asarray(run.path["t"], dtype=np.float64)
        self.x = np.asarray(run.path["x"], dtype=np.float64)
        self.y = np.asarray(run.path["y"], dtype=np.float64)
        self.segments: list[Mapping[str, Any]] = list(run.summary.get("segments", []))
        starts = np.array([float(s["t_start"]) for s in self.segments] or [0.0])
        self.segment_of = np.clip(np.searchsorted(starts, self.t, "right") - 1, 0, None)
        self.off_map = _off_map(self.t, run.summary.get("excursions") or [])
        edges = np.flatnonzero(np.diff(self.off_map.astype(np.int8)))
        self.shown = thin_line(self.x, self.y, breaks=np.r_[edges, edges + 1])
        self.motion = self._segment_values("motion_error", 100.0)
        self.rotation = self._segment_values("rotation_error_rad", 180.0 / math.pi)
        self.texts = [segment_text(s) for s in self.segments]
        self.steps = self._steps()

    # the map panel -----------------------------------------------------------------

    def map_traces(self, go: Any) -> list[Any]:
        traces = [*self._map(go)]
        traces += self._dead_reckoning(go)
        traces += self._readings(go)  # under the path: coloured dots either side of it
        traces += self._doubtful(go)
        traces += self._path(go)
        traces += self._path_columns(go)
        traces += self._alternatives(go)
        traces += [self._segment_marks(go)]
        traces += self._turnarounds(go)
        traces += self._start(go)
        return traces

    def _map(self, go: Any) -> list[Any]:
        hmap = self.run.hmap
        ends = hmap.xy_m[hmap.hallways]  # (h, 2, 2)
        gaps = np.full((len(hmap.hallways), 1, 2), np.nan)
        lines = np.concatenate([ends, gaps], axis=1).reshape(-1, 2)
        labelled = len(hmap) <= MAX_LABELS
        return [
            go.Scatter(
                x=lines[:, 0],
                y=lines[:, 1],
                mode="lines",
                line={"color": MAP_COLOUR, "width": 8},
                name="hallways",
                hoverinfo="skip",
            ),
            go.Scatter(
                x=hmap.xy_m[:, 0],
                y=hmap.xy_m[:, 1],
                mode="markers+text" if labelled else "markers",
                text=list(hmap.ids),
                textposition="top right",
                textfont={"size": 9, "color": "#505050"},
                marker={"size": 6, "color": "#707070"},
                name="intersections",
                hovertemplate="intersection %{text}<br>(%{x:.2f}, %{y:.2f}) m<extra></extra>",
            ),
        ]

    def _dead_reckoning(self, go: Any) -> list[Any]:
        dr = self.run.dead_reckoning
        if dr is None:
            return []
        keep = thin_line(dr[:, 0], dr[:, 1])
        return [
            go.Scatter(
                x=_xy(dr[keep, 0]),
                y=_xy(dr[keep, 1]),
                customdata=_times(self.t[keep]),
                mode="lines",
                line={"color": RAW_COLOUR, "width": 1},
                name="dead reckoning",
                hovertemplate="dead reckoning<br>t %{customdata:.1f} s<extra></extra>",
            )
        ]

    def _path(self, go: Any) -> list[Any]:
        k = self.shown
        on = np.where(self.off_map[k], np.nan, 1.0)
        off = self._off_map_points(k)
        data = self._path_data(k)
        doubts = self._doubts()[self.segment_of[k]].tolist()
        traces = [
            go.Scatter(
                x=_xy(self.x[k] * on),
                y=_xy(self.y[k] * on),
                customdata=data,
                text=doubts,
                mode="lines",
                line={"color": PATH_COLOUR, "width": 2.5},
                name="snapped path",
                hovertemplate=self._path_hover(),
            )
        ]
        if off.size:
            traces.append(
                go.Scatter(
                    x=_xy(self.x[k] * off),
                    y=_xy(self.y[k] * off),
                    customdata=data,
                    text=doubts,
                    mode="lines",
                    line={"color": PATH_COLOUR, "width": 1.5, "dash": "dash"},
                    name="excursions off the map",
                    hovertemplate=self._path_hover(),
                )
            )
        return traces

    def _off_map_points(self, k: IntArray) -> FloatArray:
        """1 on shown samples of an excursion or next to one (where it left), else NaN."""
        off = self.off_map[k]
        near = off | np.r_[off[1:], False]
        return np.where(near, 1.0, np.nan) if off.any() else np.zeros(0)

    def _path_data(self, k: IntArray) -> NDArray[np.float32]:
        """Per shown sample: t, segment, motion and rotation correction, extra columns."""
        seg = self.segment_of[k]
        columns = [self.t[k], seg.astype(np.float64), self.motion[seg], self.rotation[seg]]
        columns += [np.asarray(self.run.path[c])[k] for c in self.run.extra_columns()]
        return np.column_stack(columns).astype(_times(self.t[k]).dtype)

    def _doubts(self) -> NDArray[np.str_]:
        """Per segment, ``<br>DOUBTFUL: why`` for a doubtful snap, else empty."""
        return np.array(
            [f"<br>DOUBTFUL: {s.get('doubt')}" if s.get("doubtful") else "" for s in self.segments]
            or [""]
        )

    def _path_hover(self) -> str:
        lines = [
            "t %{customdata[0]:.1f} s, segment %{customdata[1]}",
            "correction: motion %{customdata[2]:+.1f} %, rotation %{customdata[3]:+.1f} deg",
        ]
        lines += [
            f"{name} %{{customdata[{4 + j}]:.4g}}"
            for j, name in enumerate(self.run.extra_columns())
        ]
        return "<br>".join(lines) + "%{text}<extra>snapped path</extra>"

    def _segment_values(self, key: str, scale: float) -> FloatArray:
        return np.array(
            [_number(s.get(key)) * scale for s in self.segments] or [np.nan], dtype=np.float64
        )

    def _doubtful(self, go: Any) -> list[Any]:
        doubtful = [bool(s.get("doubtful")) for s in self.segments]
        if not any(doubtful):
            return []
        k = self.shown
        mask = np.asarray(doubtful)[self.segment_of[k]]
        breaks = mask & ~np.r_[False, self.segment_of[k][1:] == self.segment_of[k][:-1]]
        xy = np.column_stack([self.x[k], self.y[k]])
        xy = np.where(mask[:, None], xy, np.nan)
        xy = np.insert(xy, np.flatnonzero(breaks), np.nan, axis=0)
        gap = np.isnan(xy[:, 0])
        xy = xy[~(gap & np.r_[True, gap[:-1]])]  # one NaN between stretches is enough
        reasons = [str(s.get("doubt") or "") for s in self.segments]
        sx, sy = self._segment_xy()
        return [
            go.Scatter(
                x=_xy(xy[:, 0]),
                y=_xy(xy[:, 1]),
                mode="lines",
                line={"color": DOUBT_COLOUR, "width": 12},
                name="doubtful snaps",
                hoverinfo="skip",
            ),
            go.Scatter(
                x=sx[np.asarray(doubtful)],
                y=sy[np.asarray(doubtful)],
                mode="markers",
                marker={"symbol": "x", "size": 11, "color": "#d62728"},
                name="doubtful: why",
                text=[f"segment {i}: {r}" for i, r in enumerate(reasons) if doubtful[i]],
                hovertemplate="%{text}<extra>doubtful snap</extra>",
            ),
        ]

    def _segment_xy(self) -> tuple[FloatArray, FloatArray]:
        """Where each segment's marker goes: the path at the segment's middle time."""
        mid = [(float(s["t_start"]) + float(s["t_end"])) / 2 for s in self.segments]
        i = np.clip(np.searchsorted(self.t, mid), 0, max(self.t.size - 1, 0))
        return self.x[i], self.y[i]

    def _segment_marks(self, go: Any) -> Any:
        x, y = self._segment_xy()
        return go.Scatter(
            x=x,
            y=y,
            mode="markers",
            marker={"size": 7, "color": "white", "line": {"color": PATH_COLOUR, "width": 2}},
            name="segments",
            text=self.texts,
            hovertemplate="%{text}<extra></extra>",
        )

    def _turnarounds(self, go: Any) -> list[Any]:
        turns = self.run.summary.get("turnarounds") or []
        if not turns:
            return []
        xy = np.array([u["xy_m"] for u in turns], dtype=np.float64).reshape(-1, 2)
        text = [
            f"turned back at t {u['t']:.1f} s<br>on {'-'.join(u['hallway'])}, "
            f"{u['offset_m']:.1f} m from {u['hallway'][0]}"
            for u in turns
        ]
        return [
            go.Scatter(
                x=xy[:, 0],
                y=xy[:, 1],
                mode="markers",
                marker={"symbol": "triangle-up", "size": 12, "color": TURN_COLOUR},
                name="turnarounds",
                text=text,
                hovertemplate="%{text}<extra></extra>",
            )
        ]

    def _start(self, go: Any) -> list[Any]:
        start = self.run.summary.get("start") or {}
        if "x" not in start or "y" not in start:
            return []
        text = ", ".join(f"{k} {v}" for k, v in start.items() if k not in ("x", "y"))
        return [
            go.Scatter(
                x=[start["x"]],
                y=[start["y"]],
                mode="markers",
                marker={"size": 11, "color": "black"},
                name="start",
                text=[text],
                hovertemplate="start: %{text}<extra></extra>",
            )
        ]

    def _path_columns(self, go: Any) -> list[Any]:
        """The path coloured by each per-sample column beyond the pose (hidden at first)."""
        k = self.shown
        return [
            _dots(
                go,
                (self.x[k], self.y[k]),
                np.asarray(self.run.path[name], dtype=np.float64)[k],
                name,
                colours=("Viridis", 1.12 + 0.1 * j, 5),
                name=f"path coloured by {name}",
                visible="legendonly",
            )
            for j, name in enumerate(self.run.extra_columns())
        ]

    def _readings(self, go: Any) -> list[Any]:
        """One trace per numeric column of the readings; a menu shows one at a time."""
        readings = self.run.readings
        if readings is None or not readings.columns:
            return []
        where = np.isfinite(readings.x) & np.isfinite(readings.y)
        k = np.flatnonzero(where)[:: max(1, -(-int(where.sum()) // MAX_READINGS))]
        first = _first_column(readings.columns, readings.value)
        return [
            _dots(
                go,
                (readings.x[k], readings.y[k]),
                values[k],
                f"{name} ({readings.units})" if readings.units and name == first else name,
                colours=("RdYlBu_r", 1.02, 9),
                name=f"readings: {name}",
                legendgroup="readings",
                visible=name == first,
            )
            for name, values in readings.columns.items()
        ]

    def _alternatives(self, go: Any) -> list[Any]:
        """Each listed alternative path through its intersections (hidden at first)."""
        traces = []
        for rank, alt in enumerate(self.run.summary.get("alternatives") or [], start=1):
            ids = [str(i) for i in alt.get("intersections", [])]
            xy = np.array([point_xy(self.run.hmap, i) for i in ids]).reshape(-1, 2)
            confidence = _number(alt.get("confidence"))
            traces.append(
                go.Scatter(
                    x=xy[:, 0],
                    y=xy[:, 1],
                    mode="lines",
                    line={"width": 2, "dash": "dot"},
                    name=f"alternative {rank} ({100 * confidence:.0f} %)",
                    visible="legendonly",
                    text=[" > ".join(ids)] * len(ids),
                    hovertemplate=f"alternative {rank}: confidence {confidence:.3f}, "
                    f"score {_number(alt.get('score')):.3f}<extra></extra>",
                )
            )
        return traces

    # the time panel ----------------------------------------------------------------

    def time_traces(self, go: Any) -> list[Any]:
        if not self.segments:
            return []
        mid = np.array([(float(s["t_start"]) + float(s["t_end"])) / 2 for s in self.segments])
        return [
            go.Scatter(
                x=mid,
                y=values,
                mode="markers",
                marker={"size": 6, "color": colour},
                name=name,
                customdata=np.arange(len(self.segments)),
                hovertemplate=f"segment %{{customdata}}: %{{y:+.1f}} {unit}<extra>{name}</extra>",
            )
            for values, colour, name, unit in (
                (self.motion, "#1f77b4", "motion correction (%)", "%"),
                (self.rotation, "#ff7f0e", "rotation correction (deg)", "deg"),
            )
        ]

    # the device and the slider -----------------------------------------------------

    def _steps(self) -> IntArray:
        """The sample shown at each slider step: evenly spread in time."""
        if self.t.size == 0:
            return np.zeros(0, dtype=np.int64)
        times = np.linspace(self.t[0], self.t[-1], SLIDER_STEPS)
        return np.clip(np.searchsorted(self.t, times), 0, self.t.size - 1).astype(np.int64)

    def device_traces(self, go: Any) -> list[tuple[Any, int]]:
        return [(go.Scatter(**data), row) for data, row in self._device(0)]

    def _device(self, step: int) -> list[tuple[dict[str, Any], int]]:
        """The device's traces at slider step ``step``, with their panel's row."""
        i = int(self.steps[step]) if self.t.size else 0
        t = float(self.t[i]) if self.t.size else 0.0
        out: list[tuple[dict[str, Any], int]] = [
            (
                {
                    "x": [_plain(self.x[i])],
                    "y": [_plain(self.y[i])],
                    "mode": "markers",
                    "marker": {"size": 16, "color": "#1f1f1f", "symbol": "circle"},
                    "name": "device",
                    "text": [f"t {t:.1f} s, segment {int(self.segment_of[i])}"],
                    "hovertemplate": "device: %{text}<extra></extra>",
                },
                1,
            ),
            (
                {
                    "x": [t, t],
                    "y": list(self._time_range()),
                    "mode": "lines",
                    "line": {"color": "#1f1f1f", "width": 1},
                    "name": "time",
                    "showlegend": False,
                    "hoverinfo": "skip",
                },
                2,
            ),
        ]
        dr = self.run.dead_reckoning
        if dr is not None:
            out.insert(
                1,
                (
                    {
                        "x": [_plain(dr[i, 0])],
                        "y": [_plain(dr[i, 1])],
                        "mode": "markers",
                        "marker": {"size": 12, "color": RAW_COLOUR, "symbol": "circle-open"},
                        "name": "device, dead reckoned",
                        "hoverinfo": "skip",
                    },
                    1,
                ),
            )
        return out

    def _time_range(self) -> tuple[float, float]:
        """The corrections' range: where the time line of the lower panel runs."""
        values = np.r_[self.motion, self.rotation, 0.0]
        values = values[np.isfinite(values)]
        return float(values.min()), float(values.max())

    def frames(self, indices: Sequence[int]) -> list[dict[str, Any]]:
        """One frame per slider step, moving the traces ``indices`` (the device's)."""
        return [
            {
                "name": str(step),
                "data": [{"type": "scatter", **data} for data, _ in self._device(step)],
                "traces": list(indices),
            }
            for step in range(self.steps.size)
        ]

    def layout(self, readings: Sequence[int]) -> dict[str, Any]:
        """Title, legend, the slider and the menus; ``readings``: the readings' traces."""
        times = self.t[self.steps] if self.t.size else np.zeros(0)
        steps = [
            {
                "label": f"{t:.0f} s",
                "method": "animate",
                "args": [[str(k)], _IMMEDIATE],
            }
            for k, t in enumerate(times.tolist())
        ]
        menus = [
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": -0.02,
                "xanchor": "right",
                "yanchor": "top",
                "showactive": False,
                "buttons": [
                    {
                        "label": "play",
                        "method": "animate",
                        "args": [None, {**_IMMEDIATE, "fromcurrent": True, "frame": _PLAY}],
                    },
                    {"label": "pause", "method": "animate", "args": [[None], _IMMEDIATE]},
                ],
            },
            *self._readings_menu(readings),
        ]
        return {
            "title": {
                "text": _title(self.run.summary, self.run.hmap.name),
                "x": 0.01,
                "y": 0.99,
                "yanchor": "top",
            },
            "hovermode": "closest",
            "legend": {"orientation": "h", "x": 0.0, "y": 1.02, "yanchor": "bottom"},
            "margin": {"l": 60, "r": 40, "t": 130, "b": 40},
            "sliders": [
                {
                    "active": 0,
                    "steps": steps,
                    "x": 0.0,
                    "y": -0.02,
                    "len": 1.0,
                    "pad": {"t": 30},
                    "currentvalue": {"prefix": "time: "},
                }
            ],
            "updatemenus": menus,
        }

    def _readings_menu(self, traces: Sequence[int]) -> list[dict[str, Any]]:
        """A menu of the readings' columns: choosing one shows its trace, hides the rest."""
        readings = self.run.readings
        if readings is None or len(readings.columns) < 2:
            return []
        names = list(readings.columns)
        buttons = [
            {
                "label": name,
                "method": "restyle",
                "args": [{"visible": [j == k for j in range(len(names))]}, list(traces)],
            }
            for k, name in enumerate(names)
        ]
        chosen = names.index(_first_column(readings.columns, readings.value))
        return [
            {
                "type": "dropdown",
                "buttons": buttons,
                "active": chosen,
                "x": 1.02,
                "y": 1.0,
                "xanchor": "left",
                "yanchor": "top",
            }
        ]


_IMMEDIATE = {
    "mode": "immediate",
    "frame": {"duration": 0, "redraw": False},
    "transition": {"duration": 0},
}
_PLAY = {"duration": 60, "redraw": False}


def segment_text(segment: Mapping[str, Any]) -> str:
    """A segment's fields from ``summary.json`` as hover text: the known ones first.

    Examples
    --------
    >>> text = segment_text({"index": 3, "from": "A", "to": "B", "t_start": 1.0,
    ...                      "t_end": 9.5, "dM": 8.2, "hM": 8.0, "motion_error": 0.025,
    ...                      "doubtful": True, "doubt": "motion 4 MADs", "cost": 0.1})
    >>> for line in text.split("<br>"):
    ...     print(line)
    segment 3: A > B
    t 1.0 - 9.5 s
    dM 8.20 m, hM 8.00 m: motion correction +2.5 %
    DOUBTFUL: motion 4 MADs
    cost 0.1
    """
    s = dict(segment)
    via = s.pop("via", None) or []
    route = " > ".join(str(v) for v in [s.pop("from", "?"), *via, s.pop("to", None) or "?"])
    lines = [f"segment {s.pop('index', '?')}: {route}"]
    if "t_start" in s and "t_end" in s:
        lines.append(f"t {_number(s.pop('t_start')):.1f} - {_number(s.pop('t_end')):.1f} s")
    lines += _corrections(s)
    doubtful, doubt = s.pop("doubtful", False), s.pop("doubt", None)
    if doubtful:
        lines.append(f"DOUBTFUL: {doubt}")
    lines += [f"{k} {_shown(v)}" for k, v in s.items() if v not in (None, [], False)]
    return "<br>".join(lines)


def _corrections(s: dict[str, Any]) -> list[str]:
    """The motion and rotation lines, taking their fields out of ``s``."""
    out = []
    if any(k in s for k in ("dM", "hM", "motion_error")):
        dm, hm, e = (_number(s.pop(k, None)) for k in ("dM", "hM", "motion_error"))
        out.append(f"dM {dm:.2f} m, hM {hm:.2f} m: motion correction {100 * e:+.1f} %")
    if any(k in s for k in ("dR", "hR", "rotation_error_rad")):
        dr, hr, e = (
            math.degrees(_number(s.pop(k, None))) for k in ("dR", "hR", "rotation_error_rad")
        )
        out.append(f"dR {dr:.1f} deg, hR {hr:.1f} deg: rotation correction {e:+.1f} deg")
    return out


def _shown(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_shown(v) for v in value)
    return str(value)


def _number(value: Any) -> float:
    """A number from a JSON document; ``null`` (or anything else) is NaN."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _plain(value: float) -> float | None:
    """A float for JSON: ``None`` for NaN (a sample without a position)."""
    return None if not np.isfinite(value) else round(float(value), 4)


def _dots(
    go: Any,
    xy: tuple[FloatArray, FloatArray],
    values: FloatArray,
    label: str,
    *,
    colours: tuple[str, float, float],
    name: str,
    visible: bool | str,
    legendgroup: str | None = None,
) -> Any:
    """Dots at ``xy`` coloured by ``values``; ``colours``: scale, colour bar x, dot size."""
    scale, bar_x, size = colours
    return go.Scatter(
        x=_xy(xy[0]),
        y=_xy(xy[1]),
        mode="markers",
        marker={
            "size": size,
            "color": _f32(values),
            "colorscale": scale,
            "colorbar": {"title": {"text": label}, "x": bar_x, "len": 0.75},
            "showscale": True,
            "line": {"width": 0},
        },
        customdata=_f32(values),
        hovertemplate=f"{label} %{{customdata:.4g}}<extra></extra>",
        name=name,
        visible=visible,
        legendgroup=legendgroup,
    )


def _f32(values: NDArray[Any]) -> NDArray[np.float32]:
    """Values to colour by as 32-bit floats (7 digits, more than the hover's 4)."""
    return np.asarray(values, dtype=np.float32)


def _xy(values: NDArray[Any]) -> NDArray[np.floating[Any]]:
    """Coordinates, as 32-bit floats if that keeps them to :data:`XY_RESOLUTION_M`."""
    return _compact(values, within=XY_RESOLUTION_M)


def _times(values: NDArray[Any]) -> NDArray[np.floating[Any]]:
    """Times, as 32-bit floats if that keeps them to :data:`T_RESOLUTION_S`."""
    return _compact(values, within=T_RESOLUTION_S)


def _compact(values: NDArray[Any], *, within: float) -> NDArray[np.floating[Any]]:
    """``values`` in 32 bits (half the bytes in the page) if none moves more than ``within``.

    Else as they are, in 64 bits.  A building's map in its own frame keeps 0.1 mm in 32
    bits within 2 km of its origin; a map in UTM coordinates (millions of metres: 0.5 m
    steps in 32 bits) or the times of a ROS bag (seconds since 1970: 128 s steps) do not.

    >>> _compact(np.array([0.0, 12.3456]), within=1e-4).dtype
    dtype('float32')
    >>> _compact(np.array([5_700_000.1234, np.nan]), within=1e-4).dtype
    dtype('float64')
    """
    wide = np.asarray(values, dtype=np.float64)
    narrow = wide.astype(np.float32)
    moved = np.abs(narrow.astype(np.float64) - wide)
    return narrow if not (moved > within).any() else wide


def _off_map(t: FloatArray, excursions: Sequence[Mapping[str, Any]]) -> NDArray[np.bool_]:
    """The samples of the excursions off the map, by their times."""
    off = np.zeros(t.size, dtype=bool)
    for e in excursions:
        off |= (t >= _number(e.get("t_start"))) & (t <= _number(e.get("t_end")))
    return off


def _first_column(columns: Mapping[str, FloatArray], value: str | None) -> str:
    """The readings' column shown first: ``value`` if given, else the second.

    The first is mostly the time.
    """
    names = list(columns)
    match = [n for n in names if value is not None and n.lower() == value.strip().lower()]
    return match[0] if match else names[min(1, len(names) - 1)]


def _title(summary: Mapping[str, Any], name: str) -> str:
    segments = summary.get("segments") or []
    parts = [f"{summary.get('map') or name or 'map'}: {len(segments)} segments"]
    how = "/".join(str(summary[k]) for k in ("method", "metric") if summary.get(k))
    if how:
        parts.append(how)
    if isinstance(summary.get("score"), (int, float)):
        parts.append(f"score {summary['score']:.2f}")
    return ", ".join(parts)
