from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest

from conftest import stretched_grid_walk, toy_map

mpl.use("Agg")

from hallsnap import plot, snap_odometry, start_at_node, walk_odometry


@pytest.fixture
def match():  # type: ignore[no-untyped-def]
    hmap = toy_map("grid")
    odo = walk_odometry(hmap, ["00", "01", "11", "12"], rng=np.random.default_rng(0))
    return hmap, snap_odometry(hmap, odo, start_at_node(hmap, "00", 0.0))


def test_report_is_a_png(tmp_path: Path, match) -> None:  # type: ignore[no-untyped-def]
    hmap, run = match
    p = tmp_path / "r.png"
    plot.save_report(p, hmap, run)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_functions_return_their_axes(match) -> None:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    hmap, run = match
    _, ax = plt.subplots()
    assert plot.plot_report(hmap, run, ax) is ax
    labels = {line.get_label() for line in ax.get_lines()}
    assert {"dead reckoning", "snapped path", "start"} <= labels
    assert len(ax.collections[0].get_segments()) == len(hmap.hallways)
    assert plot.plot_corrections(run) is not None
    plt.close("all")


def test_long_trajectories_are_thinned() -> None:
    import matplotlib.pyplot as plt

    x = np.arange(100_000, dtype=float)
    ax = plot.plot_trajectory(x, x)
    assert len(ax.get_lines()[0].get_xdata()) <= plot.MAX_POINTS
    plt.close("all")


def test_doubtful_snaps_are_marked_in_the_report() -> None:
    import matplotlib.pyplot as plt

    hmap, bent = stretched_grid_walk()
    run = snap_odometry(hmap, bent, start_at_node(hmap, "00", 0.0))
    ax = plot.plot_corrections(run)
    assert "doubtful snap" in [line.get_label() for line in ax.get_lines()]
    plt.close("all")


def test_the_noise_picture_is_a_png(tmp_path: Path) -> None:
    t = np.arange(10.0)
    p = tmp_path / "n.png"
    plot.save_noise(p, t, np.r_[np.zeros(9), 0.5], np.zeros(10), np.r_[[False] * 9, True])
    assert p.read_bytes()[:4] == b"\x89PNG"


def test_the_report_draws_excursions_and_the_drift_free_dead_reckoning() -> None:
    import matplotlib.pyplot as plt

    from hallsnap import Odometry

    hmap = toy_map("grid")
    walk = ["11", "12", "02", "01", "00", "10", "20", "21", "22", "12", "11"]
    odo = walk_odometry(hmap, walk, rng=np.random.default_rng(5), start_heading_rad=0.0)
    drifting = Odometry(odo.t, odo.dm, odo.dr - 0.03 * odo.dm)
    run = snap_odometry(hmap, drifting, start_at_node(hmap, "11", 0.0), excursions=True)
    _, ax = plt.subplots()
    plot.plot_report(hmap, run, ax)
    labels = {line.get_label() for line in ax.get_lines()}
    assert "dead reckoning less its drift (1.72 deg/m to the right)" in labels
    plt.close("all")


@pytest.mark.parametrize("n", [2, 19_999, 20_001, 70_000, 131_072])
def test_the_thinned_dead_reckoning_is_the_dead_reckoning_thinned(n: int) -> None:
    from hallsnap import Odometry
    from hallsnap.plot import _thinned_dead_reckoning

    rng = np.random.default_rng(n)
    odo = Odometry(np.arange(n) * 0.05, rng.normal(0.05, 0.02, n), rng.normal(0, 0.05, n))
    x, y, _ = odo.dead_reckon(1.5, -2.0, 0.7)
    step = max(1, int(np.ceil(n / plot.MAX_POINTS)))
    tx, ty = _thinned_dead_reckoning(odo, 1.5, -2.0, 0.7)
    assert np.array_equal(tx, x[::step])
    assert np.array_equal(ty, y[::step])


def test_the_report_is_laid_out_as_savefig_would(tmp_path: Path, match) -> None:  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    hmap, run = match
    plot.save_report(tmp_path / "once.png", hmap, run)
    fig = Figure(figsize=(8, 9), layout="constrained")  # laid out by savefig itself
    top, bottom = fig.subplots(2, 1, height_ratios=[4, 1])
    plot.plot_report(hmap, run, top)
    plot.plot_corrections(run, bottom)
    FigureCanvasAgg(fig)
    fig.savefig(tmp_path / "twice.png", format="png", dpi=plot.REPORT_DPI)
    image = mpl.image.imread
    assert np.array_equal(image(tmp_path / "once.png"), image(tmp_path / "twice.png"))
