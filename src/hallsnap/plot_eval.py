"""Pictures of evaluations against ground truth (needs the ``plot`` extra).

Both functions take several :class:`~hallsnap.evaluate.Evaluation` by name (the snapped
path and dead reckoning, say), draw onto the Axes they are given (or a new one) and
return it.

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import numpy as np
>>> from hallsnap.evaluate import evaluate
>>> t = np.linspace(0, 10, 11)
>>> ev = evaluate(t, t, np.zeros(11), t, t + 0.5, np.zeros(11))
>>> plot_error_cdf({"snapped": ev}).get_xlabel()
'position error (m)'
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from hallsnap.errors import MissingExtraError
from hallsnap.evaluate import Evaluation

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_error_cdf", "plot_errors", "save_evaluation"]


def _new_axes() -> Axes:
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:
        raise MissingExtraError("plotting needs matplotlib: pip install 'hallsnap[plot]'") from err
    return plt.subplots()[1]


def plot_errors(evaluations: Mapping[str, Evaluation], ax: Axes | None = None) -> Axes:
    """Position error over time, one line per evaluation; gaps where a path has none.

    A dashed line marks the ``max_error_m`` of the first evaluation.
    """
    ax = ax or _new_axes()
    for name, ev in evaluations.items():
        order = np.argsort(ev.t, kind="stable")
        ax.plot(ev.t[order], ev.error_m[order], lw=1, label=_label(name, ev))
    _threshold(ax, evaluations, "y")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position error (m)")
    ax.set_ylim(bottom=0)
    if evaluations:
        ax.legend(loc="upper left", fontsize="small")
    return ax


def plot_error_cdf(evaluations: Mapping[str, Evaluation], ax: Axes | None = None) -> Axes:
    """Fraction of all ground-truth samples within each error, one step line per evaluation.

    The fraction is of all samples, so a curve levels off at the evaluation's coverage.
    """
    ax = ax or _new_axes()
    for name, ev in evaluations.items():
        errors = np.sort(ev.error_m[np.isfinite(ev.error_m)])
        fraction = np.arange(1, errors.size + 1) / max(len(ev), 1)
        ax.step(
            np.concatenate([[0.0], errors]),
            np.concatenate([[0.0], fraction]),
            where="post",
            label=_label(name, ev),
        )
    _threshold(ax, evaluations, "x")
    ax.set_xlabel("position error (m)")
    ax.set_ylabel("fraction of ground-truth samples")
    ax.set_xlim(left=0)
    ax.set_ylim(0, 1.02)
    if evaluations:
        ax.legend(loc="lower right", fontsize="small")
    return ax


def _label(name: str, ev: Evaluation) -> str:
    return f"{name.replace('_', ' ')}: {100 * ev.within_max:.0f} % within {ev.max_error_m:g} m"


def _threshold(ax: Axes, evaluations: Mapping[str, Evaluation], axis: str) -> None:
    first = next(iter(evaluations.values()), None)
    if first is None:
        return
    line = ax.axhline if axis == "y" else ax.axvline
    line(first.max_error_m, color="0.5", ls="--", lw=0.8)


def save_evaluation(path: str | os.PathLike[str], evaluations: Mapping[str, Evaluation]) -> None:
    """Write the error over time above its CDF as a PNG, without touching pyplot's state."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:
        raise MissingExtraError(
            "the evaluation picture needs matplotlib: pip install 'hallsnap[plot]'"
        ) from err
    fig = Figure(figsize=(9, 7), layout="constrained")
    over_time, cdf = fig.subplots(2, 1)
    plot_errors(evaluations, over_time)
    plot_error_cdf(evaluations, cdf)
    FigureCanvasAgg(fig)
    fig.savefig(os.fspath(path), format="png", dpi=110)
