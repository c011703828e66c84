"""evaluation.json read back (old keys renamed) and the per-sample errors.csv."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from hallsnap import InputFileError
from hallsnap.evaluate import evaluate
from hallsnap.io.evaluation import evaluation_dict, read_evaluation_json, write_errors_csv


def test_old_key_with_a_space_is_read_as_the_new_one(tmp_path: Path) -> None:
    p = tmp_path / "evaluation.json"
    p.write_text('{"snapped": {"median_m": 1}, "dead reckoning": {"median_m": 9}}')
    assert read_evaluation_json(p) == {
        "snapped": {"median_m": 1},
        "dead_reckoning": {"median_m": 9},
    }


@pytest.mark.parametrize(
    ("text", "message"),
    [("[1, 2]", "expected a JSON object, got list"), ("{", "expected hallsnap's evaluation.json")],
)
def test_bad_evaluation_json_is_refused(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "evaluation.json"
    p.write_text(text)
    with pytest.raises(InputFileError, match=message):
        read_evaluation_json(p)


def test_errors_table_has_a_row_per_truth_sample_and_blanks_where_no_position(
    tmp_path: Path,
) -> None:
    t = np.linspace(0.0, 10.0, 11)
    gt_t = np.array([5.0, -1.0, 2.5, 20.0])  # any order; two outside the path
    gt_x, gt_y = gt_t + 0.3, np.zeros(4)
    found = {
        "snapped": evaluate(t, t, np.zeros(11), gt_t, gt_x, gt_y),
        "dead_reckoning": evaluate(t, 2 * t, np.zeros(11), gt_t, gt_x, gt_y),
    }
    p = tmp_path / "errors.csv"
    write_errors_csv(p, gt_t, gt_x, gt_y, found)
    with p.open() as f:
        rows = list(csv.DictReader(f))
    assert [float(r["t"]) for r in rows] == gt_t.tolist()
    assert [r["snapped_error_m"] for r in rows] == ["0.3000", "", "0.3000", ""]
    assert rows[0]["dead_reckoning_x"] == "10.0000"
    assert rows[0]["dead_reckoning_error_m"] == "4.7000"
    assert set(evaluation_dict(found)) == {"snapped", "dead_reckoning"}
