from __future__ import annotations

import base64
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from conftest import legs_odometry, stretched_grid_walk, toy_map
from hallsnap import HallwayMap, snap_odometry, start_at_node, walk_odometry
from hallsnap.io.results import summary_dict
from hallsnap.view_run import RunView, run_view_of
from hallsnap.viewer import SLIDER_STEPS, report_figure, segment_text, write_report_html

pytest.importorskip("plotly")


def _names(fig: dict[str, Any]) -> list[str]:
    return [trace["name"] for trace in fig["data"]]


def _decoded(value: Any) -> Any:
    """An array Plotly wrote as base64 (``{"dtype", "bdata", "shape"}``), as numpy."""
    if not (isinstance(value, dict) and "bdata" in value):
        return value
    array = np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
    shape = [int(n) for n in str(value.get("shape", array.size)).split(",")]
    return array.reshape(shape)


def _trace(fig: dict[str, Any], name: str) -> Any:
    """The trace called ``name``, its arrays decoded, its fields as attributes."""
    trace = next(t for t in fig["data"] if t["name"] == name)
    return SimpleNamespace(**{k: _decoded(v) for k, v in trace.items()})


def _grid_view(**snap: Any) -> RunView:
    hmap = toy_map("grid")
    walk = ["00", "01", "11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(0))
    match = snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0), **snap)
    return run_view_of(hmap, match, summary_dict(match))


def test_the_figure_has_the_map_both_tracks_the_segments_and_the_device() -> None:
    run = _grid_view()
    fig = report_figure(run)
    names = _names(fig)
    for name in ("hallways", "intersections", "dead reckoning", "snapped path", "segments"):
        assert name in names
    assert {"device", "device, dead reckoned", "start"} <= set(names)
    path = _trace(fig, "snapped path")
    assert np.nanmax(np.asarray(path.x)) == pytest.approx(20.0, abs=1e-3)
    assert len(_trace(fig, "segments").x) == len(run.summary["segments"])
    assert "segment 0: 00 > 01" in _trace(fig, "segments").text[0]


def test_the_slider_moves_the_device_through_the_whole_log() -> None:
    run = _grid_view()
    fig = report_figure(run)
    assert len(fig["frames"]) == SLIDER_STEPS == len(fig["layout"]["sliders"][0]["steps"])
    device = _names(fig).index("device")
    assert fig["frames"][0]["traces"][0] == device
    where = np.array([[f["data"][0]["x"][0], f["data"][0]["y"][0]] for f in fig["frames"]])
    assert where[0] == pytest.approx([run.path["x"][0], run.path["y"][0]])
    assert where[-1] == pytest.approx([run.path["x"][-1], run.path["y"][-1]])
    assert len(np.unique(where, axis=0)) > SLIDER_STEPS // 4


def test_doubtful_snaps_are_drawn_with_their_reason() -> None:
    hmap, bent = stretched_grid_walk()
    match = snap_odometry(hmap, bent, start_at_node(hmap, "00", 0.0))
    summary = summary_dict(match)
    fig = report_figure(run_view_of(hmap, match, summary))
    doubtful = [s for s in summary["segments"] if s["doubtful"]]
    assert doubtful
    why = _trace(fig, "doubtful: why")
    assert list(why.text) == [f"segment {s['index']}: {s['doubt']}" for s in doubtful]
    assert "doubtful snaps" in _names(fig)


def test_excursions_are_dashed_and_the_path_on_the_map_leaves_them_out() -> None:
    hmap = HallwayMap.from_records(
        [("A", 0, 0), ("C", 20, 0), ("B", 30, 0), ("N", 20, 12)],
        [("A", "C"), ("C", "B"), ("C", "N")],
    )
    q = np.pi / 2  # 8 m east, 5 m into a room on the right and about in it, out, on, north
    odo = legs_odometry(
        (0.0, 8.0), (-q, 5.0), (q, 3.0), (np.pi, 3.0), (-q, 5.0), (-q, 12.0), (q, 12.0)
    )
    match = snap_odometry(hmap, odo, start_at_node(hmap, "A", 0.0), excursions=True)
    summary = summary_dict(match)
    assert len(summary["excursions"]) == 1
    fig = report_figure(run_view_of(hmap, match, summary))
    off = _trace(fig, "excursions off the map")
    off_y = np.asarray(off.y, dtype=float)
    assert np.nanmin(off_y) == pytest.approx(-5.0, abs=0.3)  # in the room
    on_y = np.asarray(_trace(fig, "snapped path").y, dtype=float)
    assert np.nanmin(on_y) > -1e-3  # on the hallways only
    assert np.isnan(on_y).any()  # with a gap where the excursion is


def test_turnarounds_and_alternatives_are_marked_and_the_alternatives_start_hidden() -> None:
    run = _grid_view()
    summary = {
        **run.summary,
        "turnarounds": [{"t": 12.5, "hallway": ["00", "01"], "offset_m": 4.0, "xy_m": [4, 0]}],
        "alternatives": [
            {"intersections": ["00", "01", "11"], "score": 1.0, "confidence": 0.75},
            {"intersections": ["00", "00~01@4", "00"], "score": 2.0, "confidence": 0.25},
        ],
    }
    fig = report_figure(RunView(run.hmap, summary, run.path, run.dead_reckoning))
    turns = _trace(fig, "turnarounds")
    assert (turns.x[0], turns.y[0]) == (4.0, 0.0)
    assert "offset" not in turns.text[0]
    assert "4.0 m from 00" in turns.text[0]
    first, second = _trace(fig, "alternative 1 (75 %)"), _trace(fig, "alternative 2 (25 %)")
    assert first.visible == second.visible == "legendonly"
    assert list(second.x) == [0.0, 4.0, 0.0]
    assert list(first.y) == [0.0, 0.0, 10.0]


def test_every_per_sample_column_beyond_the_pose_is_shown_along_the_path() -> None:
    run = _grid_view()
    n = run.path["t"].size
    path = {**run.path, "p_on_map": np.linspace(1, 0.5, n), "sigma_m": np.linspace(0, 2, n)}
    fig = report_figure(RunView(run.hmap, run.summary, path, run.dead_reckoning))
    for name in ("p_on_map", "sigma_m"):
        trace = _trace(fig, f"path coloured by {name}")
        assert trace.visible == "legendonly"
        assert trace.marker["colorbar"]["title"]["text"] == name
        assert name in _trace(fig, "snapped path").hovertemplate
    data = np.asarray(_trace(fig, "snapped path").customdata)
    shown_t = data[:, 0]
    assert data[:, 4] == pytest.approx(
        np.interp(shown_t, run.path["t"], path["p_on_map"]), abs=1e-4
    )


def test_a_map_in_utm_and_times_since_1970_are_drawn_as_they_are() -> None:
    """Millions of metres (a map in its CRS) and a ROS bag's clock keep 64 bits."""
    run = _grid_view()
    shift = np.array([500_000.0, 5_700_000.0])
    ids = run.hmap.ids
    hmap = HallwayMap.from_records(
        [(i, *(xy + shift)) for i, xy in zip(ids, run.hmap.xy_m.tolist(), strict=True)],
        [(ids[a], ids[b]) for a, b in run.hmap.hallways.tolist()],
    )
    t = run.path["t"] + 1.7e9
    path = {"t": t, "x": run.path["x"] + shift[0], "y": run.path["y"] + shift[1]}
    fig = report_figure(RunView(hmap, run.summary, path, run.dead_reckoning + shift))
    snapped, dead = _trace(fig, "snapped path"), _trace(fig, "dead reckoning")
    x, y = np.asarray(snapped.x), np.asarray(snapped.y)
    on = np.isfinite(x)
    assert np.isin(x[on], path["x"]).all()  # every vertex a sample, to the last bit
    assert np.isin(y[on], path["y"]).all()
    assert np.isin(np.asarray(snapped.customdata)[:, 0], t).all()
    assert np.isin(np.asarray(dead.customdata), t).all()
    assert np.isin(np.asarray(dead.y), run.dead_reckoning[:, 1] + shift[1]).all()
    # a map in its own frame keeps the page small: 32 bits
    small = report_figure(run)
    assert np.asarray(_trace(small, "snapped path").x).dtype == np.float32
    assert np.asarray(_trace(small, "snapped path").customdata).dtype == np.float32


def test_a_summary_of_another_search_still_shows_its_segment_fields() -> None:
    run = _grid_view()
    segments = [
        {
            "index": k,
            "t_start": s["t_start"],
            "t_end": s["t_end"],
            "from": s["from"],
            "to": s["to"],
            "p_segment": 0.9,
        }
        for k, s in enumerate(run.summary["segments"])
    ]
    summary = {"map": "grid", "segments": segments, "start": run.summary["start"]}
    fig = report_figure(RunView(run.hmap, summary, run.path))
    assert "p_segment 0.9" in _trace(fig, "segments").text[0]
    assert "dead reckoning" not in _names(fig)
    assert fig["layout"]["title"]["text"] == f"grid: {len(segments)} segments"


def test_segment_text_lists_the_corrections_the_doubt_and_anything_else() -> None:
    text = segment_text(
        {
            "index": 2,
            "from": "A",
            "via": ["B"],
            "to": "C",
            "t_start": 0.0,
            "t_end": 4.0,
            "dR": 1.5,
            "hR": np.pi / 2,
            "rotation_error_rad": np.pi / 2 - 1.5,
            "doubtful": False,
            "doubt": None,
            "weak_turn": True,
        }
    ).split("<br>")
    assert text == [
        "segment 2: A > B > C",
        "t 0.0 - 4.0 s",
        "dR 85.9 deg, hR 90.0 deg: rotation correction +4.1 deg",
        "weak_turn True",
    ]


def test_the_page_is_one_file_that_loads_nothing_from_outside(tmp_path: Path) -> None:
    out = tmp_path / "report.html"
    write_report_html(out, _grid_view())
    html = out.read_text(encoding="utf-8")
    assert "<script src=" not in html
    assert "cdn.plot.ly" not in html.replace("https://cdn.plot.ly", "")  # only in comments
    assert "Plotly.newPlot" in html
    assert '"hallsnap-report"' in html


def test_the_page_is_the_same_for_the_same_run(tmp_path: Path) -> None:
    run = _grid_view()
    write_report_html(tmp_path / "a.html", run)
    write_report_html(tmp_path / "b.html", run)
    assert (tmp_path / "a.html").read_bytes() == (tmp_path / "b.html").read_bytes()


def test_two_million_samples_make_a_page_of_a_few_megabytes() -> None:
    hmap = toy_map("grid")
    n = 2_000_000
    t = np.arange(n) * 0.05
    s = np.mod(t, 80.0) / 2.0  # around the grid's outer square, 40 m a lap, again and again
    x = np.interp(s, [0, 10, 20, 30, 40], [0, 20, 20, 0, 0])
    y = np.interp(s, [0, 10, 20, 30, 40], [0, 0, 20, 20, 0])
    rng = np.random.default_rng(0)
    dead = np.column_stack([x, y]) + np.cumsum(rng.normal(0, 0.01, (n, 2)), axis=0)
    segments = [
        {
            "index": k,
            "t_start": float(a),
            "t_end": float(a + 20),
            "from": "00",
            "to": "02",
            "motion_error": 0.01,
            "rotation_error_rad": 0.02,
        }
        for k, a in enumerate(np.arange(0, t[-1], 20.0))
    ]
    run = RunView(hmap, {"segments": segments}, {"t": t, "x": x, "y": y}, dead)
    fig = report_figure(run)
    assert len(_trace(fig, "snapped path").x) <= 24_100
    assert len(_trace(fig, "dead reckoning").x) <= 24_100
    import plotly.io

    page = plotly.io.to_html(fig, include_plotlyjs=False, validate=False)
    assert len(page) < 3e6  # Plotly's script adds about 5 MB
