"""Pictures of maps and snapped paths (needs the ``plot`` extra: ``pip install 'hallsnap[plot]'``).

Every function draws onto the Axes it is given (or a new one) and returns it, so the
pieces compose in a user's own figures.  :func:`save_report` makes the ``report.png`` of
``hallsnap snap``: the map, the raw dead-reckoned trajectory and the snapped path, as in
the paper's Fig. 1(e) and Fig. 5, above the corrections each snap needed.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from hallsnap.curvature import describe_rate, without_curvature
from hallsnap.errors import MissingExtraError
from hallsnap.locate import Located, hallway_profile
from hallsnap.map import HallwayMap
from hallsnap.noise import noise_of
from hallsnap.odometry import Odometry
from hallsnap.pipeline import PathMatch

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from hallsnap.floorplan.occupancy import OccupancyGrid

__all__ = [
    "plot_corrections",
    "plot_floorplan",
    "plot_heatmap",
    "plot_map",
    "plot_noise",
    "plot_report",
    "plot_trajectory",
    "plot_values",
    "save_map_picture",
    "save_noise",
    "save_report",
    "save_study",
    "save_values_map",
]

MAX_POINTS = 20_000
REPORT_DPI = 110
RAW_COLOUR, PATH_COLOUR, MAP_COLOUR = "#d62728", "#2ca02c", "#b0b0b0"
DRIFT_FREE_COLOUR = "#ff9896"  # the dead reckoning with its drift per metre taken out
DOUBT_COLOUR = "#d62728"


def _new_axes() -> Axes:
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:
        raise MissingExtraError("plotting needs matplotlib: pip install 'hallsnap[plot]'") from err
    return plt.subplots()[1]


def _new_figure(what: str, figsize: tuple[float, float], dpi: float | None = None) -> Any:
    """A Figure with constrained layout, made without pyplot (nothing global changes).

    Without matplotlib, a clear error that ``what`` needs the ``plot`` extra.  ``dpi``:
    the figure's resolution (matplotlib's default if None).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as err:
        raise MissingExtraError(f"{what} needs matplotlib: pip install 'hallsnap[plot]'") from err
    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


def _lay_out_once(fig: Any) -> None:
    """Run the figure's constrained layout now, as ``savefig`` would, then keep it.

    ``savefig`` of a figure with a layout engine draws it twice: once, without
    rendering, to lay it out, then for real.  Laid out here (the axes' aspect applied
    first, as that draw does), it is drawn once.  The figure's dpi must be the one saved.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    for ax in fig.axes:
        ax.apply_aspect()
    fig.get_layout_engine().execute(fig)
    fig.set_layout_engine(None)  # no engine at all: savefig then skips its layout draw
    if fig.get_layout_engine() is not None:  # one from the rc settings: keep the layout
        fig.set_layout_engine("none")


def _save(fig: Any, path: str | os.PathLike[str] | BinaryIO, *, dpi: int) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.savefig(path if hasattr(path, "write") else os.fspath(path), format="png", dpi=dpi)


def _lines(segments: NDArray[np.float64], **style: Any) -> Any:
    """A LineCollection of ``segments``, shape (n, 2, 2): one artist for any number of lines."""
    from matplotlib.collections import LineCollection

    return LineCollection(list(segments), **style)


def plot_map(hmap: HallwayMap, ax: Axes | None = None, *, labels: bool = True) -> Axes:
    """Draw the hallways as thick grey lines and the intersections as dots with their ids."""
    ax = ax or _new_axes()
    xy = hmap.xy_m
    segs = np.stack([xy[hmap.hallways[:, 0]], xy[hmap.hallways[:, 1]]], axis=1)
    ax.add_collection(
        _lines(
            segs,
            colors=MAP_COLOUR,
            linewidths=6,
            zorder=1,
            capstyle="round",
            label="hallways",
        )
    )
    ax.scatter(xy[:, 0], xy[:, 1], s=12, color="#606060", zorder=2)
    if labels:
        for k, (x, y) in zip(hmap.ids, xy.tolist(), strict=True):
            ax.annotate(
                k,
                (x, y),
                xytext=(3, 3),
                textcoords="offset points",
                fontsize=6,
                color="#404040",
                zorder=5,
                annotation_clip=False,  # every node is inside the axes: skip the check
            )
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    return ax


def plot_trajectory(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    ax: Axes | None = None,
    *,
    color: str = RAW_COLOUR,
    linewidth: float = 1.0,
    label: str | None = None,
    zorder: float = 3,
) -> Axes:
    """Draw a trajectory, thinned to at most 20,000 points (the shape is kept)."""
    ax = ax or _new_axes()
    step = max(1, int(np.ceil(x.size / MAX_POINTS)))
    ax.plot(x[::step], y[::step], color=color, linewidth=linewidth, label=label, zorder=zorder)
    return ax


def _thinned_dead_reckoning(
    odometry: Odometry, x0_m: float, y0_m: float, heading0_rad: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``odometry.dead_reckon(...)``'s x and y, only at the points :func:`plot_trajectory` keeps.

    The same numbers at every ``step``-th sample, computed chunk by chunk while each
    chunk is in cache; each running sum carries on from the last chunk's, so its
    additions are those of one ``cumsum``, in the same order.
    """
    dm, dr = odometry.dm, odometry.dr
    step = max(1, int(np.ceil(dr.size / MAX_POINTS)))
    chunk = step * max(1, _CHUNK // step)  # whole steps: the kept points line up
    sums = np.zeros(3)  # the running rotation, x and y so far (before the start pose)
    xs: list[NDArray[np.float64]] = [np.zeros(0)]
    ys: list[NDArray[np.float64]] = [np.zeros(0)]
    for a in range(0, dr.size, chunk):
        part = slice(a, a + chunk)
        theta = _carried_cumsum(dr[part], sums, 0)
        theta += heading0_rad
        mid = dr[part] / 2
        np.subtract(theta, mid, out=mid)  # the mean of the headings before and after
        xs.append(_carried_cumsum(dm[part] * np.cos(mid), sums, 1)[::step] + x0_m)
        ys.append(_carried_cumsum(dm[part] * np.sin(mid), sums, 2)[::step] + y0_m)
    return np.concatenate(xs), np.concatenate(ys)


_CHUNK = 1 << 16


def _carried_cumsum(
    values: NDArray[np.float64], sums: NDArray[np.float64], k: int
) -> NDArray[np.float64]:
    """``cumsum`` of ``values`` carrying on from the running sum ``sums[k]`` (updated)."""
    out = np.array(values, dtype=np.float64)
    out[0] += sums[k]
    np.cumsum(out, out=out)
    sums[k] = out[-1]
    return out


def plot_corrections(match: PathMatch, ax: Axes | None = None) -> Axes:
    """Stems of the motion (%) and rotation (deg) corrections of every snapped segment.

    Drawn as two lines with gaps, so a day's thousands of segments cost no more than ten.
    """
    ax = ax or _new_axes()
    segs = match.result.segments
    k = np.arange(len(segs), dtype=np.float64)
    motion = np.array([100 * s.motion_error for s in segs])
    rotation = np.degrees([s.rotation_error_rad for s in segs])
    width = 2.0 if len(segs) < 200 else 0.8
    for offset, values, colour, label in (
        (-0.15, motion, "#1f77b4", "motion error (%)"),
        (0.15, rotation, "#ff7f0e", "rotation error (deg)"),
    ):
        # one line with gaps: stems cost the same for ten segments or ten thousand
        x = np.repeat(k + offset, 3)
        y = np.column_stack([np.zeros_like(values), values, np.full_like(values, np.nan)])
        ax.plot(x, y.ravel(), color=colour, linewidth=width, label=label)
    doubtful = [d.segment for d in noise_of(match.result).doubtful]
    if doubtful:
        ax.plot(
            k[doubtful],
            np.maximum(motion, rotation)[doubtful],
            "x",
            color=DOUBT_COLOUR,
            markersize=8,
            markeredgewidth=2,
            label="doubtful snap",
            linestyle="none",
        )
    ax.autoscale_view()
    ax.axhline(0, color="black", linewidth=0.5)
    ax.set_xlim(-0.5, max(len(segs) - 0.5, 0.5))
    ax.set_xlabel("segment")
    ax.set_ylabel("correction")
    ax.legend(fontsize=7, loc="upper right")
    return ax


def plot_report(hmap: HallwayMap, match: PathMatch, ax: Axes | None = None) -> Axes:
    """The map, the dead-reckoned trajectory from the start pose, and the snapped path."""
    ax = plot_map(hmap, ax)
    start = match.result.start
    pose = (float(start.xy_m[0]), float(start.xy_m[1]), start.heading_rad)
    x, y = _thinned_dead_reckoning(match.odometry, *pose)
    plot_trajectory(x, y, ax, color=RAW_COLOUR, linewidth=1, label="dead reckoning", zorder=3)
    rate = match.curvature_bias_rad_per_m
    if rate:
        x, y = _thinned_dead_reckoning(without_curvature(match.odometry, rate), *pose)
        label = f"dead reckoning less its drift ({describe_rate(rate)})"
        plot_trajectory(x, y, ax, color=DRIFT_FREE_COLOUR, linewidth=0.8, label=label)
    on, off = _on_and_off_map(match)
    ax.plot(on[:, 0], on[:, 1], color=PATH_COLOUR, linewidth=2.5, label="snapped path", zorder=4)
    if off.size:
        ax.plot(
            off[:, 0],
            off[:, 1],
            color=PATH_COLOUR,
            linewidth=1.2,
            linestyle="--",
            label="excursions off the map",
            zorder=4,
        )
    ax.plot(
        *start.xy_m,
        marker="o",
        color="black",
        markersize=7,
        zorder=6,
        label="start",
        linestyle="none",
    )
    r = match.result
    ax.set_title(
        f"{hmap.name or 'map'}: {len(r.segments)} segments, {r.method}/{r.metric}, "
        f"score {r.score:.2f}",
        fontsize=9,
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    # inside the axes, it cannot move the layout: placed ("best") once, when drawn
    ax.legend(fontsize=7, loc="best").set_in_layout(False)
    return ax


def _on_and_off_map(match: PathMatch) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The snapped path's polyline on the map, and its samples off it, NaN between pieces.

    An excursion (:mod:`hallsnap.search.excursions`) is a jump in the polyline from where
    it left the map to where it came back; its samples show where it went.
    """
    v, path = match.path.vertices_xy_m, match.path
    on: list[NDArray[np.float64]] = []
    off: list[NDArray[np.float64]] = []
    gap = np.full((1, 2), np.nan)
    at = 0  # the polyline's vertex where the piece starts
    for s in match.result.segments:
        end = at + len(s.nodes) - 1
        if s.off_map:
            i, j = s.segment.i_start, s.segment.i_end
            off += [v[at : at + 1], np.column_stack([path.x[i:j], path.y[i:j]]), gap]
            on.append(gap)
        else:
            on.append(v[at : end + 1])
        at = end
    return np.vstack(on or [v]), np.vstack(off) if off else np.zeros((0, 2))


def save_report(path: str | os.PathLike[str], hmap: HallwayMap, match: PathMatch) -> None:
    """Write the report picture (PNG) to ``path``, without touching pyplot's state."""
    fig = _new_figure("report.png", figsize=(8, 9), dpi=REPORT_DPI)
    top, bottom = fig.subplots(2, 1, height_ratios=[4, 1])
    plot_report(hmap, match, top)
    plot_corrections(match, bottom)
    _lay_out_once(fig)
    _save(fig, path, dpi=REPORT_DPI)


def plot_values(
    hmap: HallwayMap,
    located: Located,
    values: NDArray[np.float64],
    ax: Axes | None = None,
    *,
    label: str = "value",
    bin_m: float = 1.0,
) -> Axes:
    """The readings over the map: a per-metre profile along each hallway, and the points.

    The hallways are drawn thick, coloured by the mean of the readings in every metre;
    each reading is a small dot of its own value on top.  One colour bar for both.
    """
    ax = plot_map(hmap, ax, labels=True)
    finite = values[located.ok & np.isfinite(values)]
    if finite.size == 0:
        ax.set_title("no located readings with a value", fontsize=9)
        return ax
    from matplotlib.colors import Normalize

    norm = Normalize(float(finite.min()), float(finite.max()))
    pieces, means = hallway_profile(hmap, located, values, bin_m=bin_m)
    profile = _lines(
        pieces, array=means, cmap="coolwarm", norm=norm, linewidths=7, zorder=3, capstyle="butt"
    )
    ax.add_collection(profile)
    ok = np.flatnonzero(located.ok & np.isfinite(values))
    step = max(1, int(np.ceil(ok.size / 50_000)))
    ax.scatter(
        located.x[ok[::step]],
        located.y[ok[::step]],
        c=values[ok[::step]],
        s=4,
        cmap="coolwarm",
        norm=norm,
        zorder=4,
        linewidths=0,
    )
    ax.figure.colorbar(profile, ax=ax, label=label, shrink=0.8)
    ax.set_title(
        f"{label}: {ok.size} located readings, mean per {bin_m:g} m of hallway", fontsize=9
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def save_values_map(
    path: str | os.PathLike[str],
    hmap: HallwayMap,
    located: Located,
    values: NDArray[np.float64],
    *,
    label: str = "value",
) -> None:
    """Write :func:`plot_values` as a PNG to ``path``, without touching pyplot's state."""
    fig = _new_figure("the values map", figsize=(9, 7))
    plot_values(hmap, located, values, fig.subplots(), label=label)
    _save(fig, path, dpi=110)


def plot_noise(
    t_s: NDArray[np.float64],
    errors: NDArray[np.float64],
    doubtful: NDArray[np.bool_],
    axes: tuple[Axes, Axes] | None = None,
    *,
    label: str,
) -> tuple[Axes, Axes]:
    """One kind of correction along the trajectory, flagged snaps marked, and its histogram.

    Like the bottom row of the paper's Fig. 5: ``errors`` per segment at the segments'
    start times ``t_s``; the segments in ``doubtful`` are red crosses.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, (along, hist) = plt.subplots(1, 2, width_ratios=[3, 1])
    else:
        along, hist = axes
    x = np.repeat(t_s, 3)
    y = np.column_stack([np.zeros_like(errors), errors, np.full_like(errors, np.nan)]).ravel()
    along.plot(x, y, color="#1f77b4", linewidth=1.5)
    along.plot(t_s, errors, "o", color="#1f77b4", markersize=3)
    if doubtful.any():
        along.plot(
            t_s[doubtful],
            errors[doubtful],
            "x",
            color=DOUBT_COLOUR,
            markersize=9,
            markeredgewidth=2,
            label="doubtful snap",
            linestyle="none",
        )
        along.legend(fontsize=7, loc="upper right")
    along.axhline(0, color="black", linewidth=0.5)
    along.set_ylabel(label)
    finite = errors[np.isfinite(errors)]
    hist.hist(
        finite, bins=max(5, min(40, finite.size // 3)), orientation="horizontal", color="#1f77b4"
    )
    hist.set_xlabel("segments")
    hist.sharey(along)
    return along, hist


def save_noise(
    path: str | os.PathLike[str],
    t_s: NDArray[np.float64],
    motion_error: NDArray[np.float64],
    rotation_error_rad: NDArray[np.float64],
    doubtful: NDArray[np.bool_],
    *,
    title: str = "",
) -> None:
    """Write the corrections picture (motion above, rotation below) as a PNG."""
    fig = _new_figure("the noise picture", figsize=(9, 6))
    grid = fig.subplots(2, 2, width_ratios=[3, 1])
    plot_noise(
        t_s, 100 * motion_error, doubtful, (grid[0, 0], grid[0, 1]), label="motion error (%)"
    )
    plot_noise(
        t_s,
        np.degrees(rotation_error_rad),
        doubtful,
        (grid[1, 0], grid[1, 1]),
        label="rotation error (deg)",
    )
    grid[1, 0].set_xlabel("segment start (s)")
    fig.suptitle(title or "corrections each snap needed", fontsize=10)
    _save(fig, path, dpi=110)


def plot_heatmap(
    alphas: NDArray[np.float64],
    betas: NDArray[np.float64],
    values: NDArray[np.float64],
    ax: Axes | None = None,
    *,
    title: str,
    difference: bool = False,
) -> Axes:
    """A success-rate table like the paper's Fig. 4(e): motion noise down, rotation across.

    ``values[i, j]`` is the cell of ``alphas[i]`` and ``betas[j]``, in [0, 1] (or in
    [-1, 1] with ``difference``), and is written in every cell.
    """
    ax = ax or _new_axes()
    cmap, lo = ("RdBu", -1.0) if difference else ("viridis", 0.0)
    image = ax.imshow(values, origin="lower", cmap=cmap, vmin=lo, vmax=1.0, aspect="auto")
    ax.set_xticks(range(betas.size), [f"{b:.2g}" for b in betas], fontsize=7)
    ax.set_yticks(range(alphas.size), [f"{a:.2g}" for a in alphas], fontsize=7)
    ax.set_xlabel("rotation noise beta (rad)")
    ax.set_ylabel("motion noise alpha")
    for (i, j), v in np.ndenumerate(values):
        ax.text(
            j,
            i,
            f"{100 * v:.0f}",
            ha="center",
            va="center",
            fontsize=6,
            color="white" if (abs(v) < 0.5) != difference else "black",
        )
    ax.set_title(title, fontsize=9)
    ax.figure.colorbar(image, ax=ax, shrink=0.8)
    return ax


def save_study(
    path: str | os.PathLike[str],
    alphas: NDArray[np.float64],
    betas: NDArray[np.float64],
    tables: dict[str, NDArray[np.float64]],
    ceiling: NDArray[np.float64],
    *,
    title: str = "",
) -> None:
    """Every method's success table, the ceiling, and each method against the first."""
    names = list(tables)
    panels = [(f"{m} (success %)", tables[m], False) for m in names]
    panels.append(("identifiability ceiling (%)", ceiling, False))
    panels += [
        (f"{m} - {names[0]} (points)", tables[m] - tables[names[0]], True) for m in names[1:]
    ]
    columns = min(3, len(panels))
    rows = -(-len(panels) // columns)
    fig = _new_figure("the study's heatmaps", figsize=(4.2 * columns, 3.4 * rows))
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    for ax, (label, values, diff) in zip(axes, panels, strict=False):
        plot_heatmap(alphas, betas, values, ax, title=label, difference=diff)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    _save(fig, path, dpi=100)


def plot_floorplan(grid: OccupancyGrid, ax: Axes | None = None) -> Axes:
    """Draw an occupancy grid: free white, occupied black, unknown grey, in the map frame."""
    from matplotlib.transforms import Affine2D

    ax = ax or _new_axes()
    img = np.full(grid.shape, 0.75)
    img[grid.free] = 1.0
    img[grid.occupied] = 0.0
    x0, y0, yaw = grid.origin
    rows, cols = grid.shape
    extent = (x0, x0 + cols * grid.resolution_m, y0, y0 + rows * grid.resolution_m)
    shown = ax.imshow(img, cmap="gray", vmin=0, vmax=1, extent=extent, zorder=0)
    shown.set_transform(Affine2D().rotate_around(x0, y0, yaw) + ax.transData)
    return ax


def save_map_picture(
    path: str | os.PathLike[str] | BinaryIO, hmap: HallwayMap, grid: OccupancyGrid | None = None
) -> None:
    """Write a PNG of the hallways and their ids, over the floor plan if one is given.

    ``path`` may be a file name or a binary file open for writing.
    """
    fig = _new_figure("the map picture", figsize=(8, 8))
    ax = fig.add_subplot()
    if grid is not None:
        plot_floorplan(grid, ax)
    plot_map(hmap, ax)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    _save(fig, path, dpi=110)
