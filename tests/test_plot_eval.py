from __future__ import annotations

import sys

import matplotlib as mpl
import numpy as np
import pytest

mpl.use("Agg")

import matplotlib.pyplot as plt

from hallsnap.errors import MissingExtraError
from hallsnap.evaluate import Evaluation, evaluate
from hallsnap.plot_eval import plot_error_cdf, plot_errors


@pytest.fixture
def evaluations() -> dict[str, Evaluation]:
    t = np.linspace(0, 100, 201)
    gt_t = np.linspace(-5, 105, 50)
    rng = np.random.default_rng(1)
    snapped = evaluate(t, t, np.zeros_like(t), gt_t, gt_t, rng.normal(0, 0.5, 50))
    drift = evaluate(t, t, 0.05 * t, gt_t, gt_t, np.zeros(50))
    return {"snapped": snapped, "dead reckoning": drift}


def test_error_over_time(evaluations: dict[str, Evaluation]) -> None:
    fig, ax = plt.subplots()
    assert plot_errors(evaluations, ax) is ax
    assert len(ax.get_lines()) == 3  # two evaluations and the threshold
    assert ax.get_lines()[0].get_label().startswith("snapped: ")
    plt.close(fig)


def test_error_cdf_levels_off_at_the_coverage(evaluations: dict[str, Evaluation]) -> None:
    ax = plot_error_cdf(evaluations)
    top = ax.get_lines()[0].get_ydata()[-1]
    assert top == pytest.approx(evaluations["snapped"].coverage)
    assert top < 1
    plt.close(ax.figure)


def test_no_evaluations_draw_empty_axes() -> None:
    ax = plot_errors({})
    assert ax.get_lines() == []
    plt.close(ax.figure)


def test_missing_matplotlib_names_the_extra(
    evaluations: dict[str, Evaluation], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'hallsnap\[plot\]'"):
        plot_error_cdf(evaluations)
