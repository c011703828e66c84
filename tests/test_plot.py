from __future__ import annotations

from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest

from conftest import toy_map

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
