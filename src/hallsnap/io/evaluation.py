r"""The files of ``hallsnap evaluate``: ``evaluation.json`` and the per-sample ``errors.csv``.

``evaluation.json`` holds one object per path evaluated, keyed by a plain identifier
(``snapped``, ``dead_reckoning``), each with the figures of
:meth:`~hallsnap.evaluate.Evaluation.as_dict`.  Files written before the key had no
space (``"dead reckoning"``) are read back with it renamed (:func:`read_evaluation_json`).

``errors.csv`` has one row per ground-truth sample, in the ground truth's order:
``t, truth_x, truth_y``, then for every path evaluated ``{name}_x, {name}_y,
{name}_error_m`` (the path's position interpolated at ``t`` and its distance from the
truth); empty where the path has no position there.  It reads straight into a table
(``pandas.read_csv("errors.csv")``) for plots of one's own.

Examples
--------
>>> import pathlib, tempfile
>>> import numpy as np
>>> from hallsnap.evaluate import evaluate
>>> t = np.array([0.0, 1.0, 2.0])
>>> ev = evaluate(t, t, np.zeros(3), np.array([0.5, 3.0]), np.array([0.5, 3.0]), np.ones(2))
>>> p = pathlib.Path(tempfile.mkdtemp()) / "errors.csv"
>>> write_errors_csv(p, ev.t, np.array([0.5, 3.0]), np.ones(2), {"snapped": ev})
>>> print(p.read_text(), end="")
t,truth_x,truth_y,snapped_x,snapped_y,snapped_error_m
0.500000,0.5000,1.0000,0.5000,0.0000,1.0000
3.000000,3.0000,1.0000,,,
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hallsnap.errors import InputFileError, excerpt
from hallsnap.evaluate import Evaluation
from hallsnap.io.atomic import check_readable, open_atomic
from hallsnap.io.textfmt import format_csv

__all__ = ["OLD_KEYS", "evaluation_dict", "read_evaluation_json", "write_errors_csv"]

OLD_KEYS = {"dead reckoning": "dead_reckoning"}
"""Keys of ``evaluation.json`` as older versions wrote them, and their names now."""

ROWS_PER_CHUNK = 1 << 15


def evaluation_dict(
    found: Mapping[str, Evaluation],
) -> dict[str, dict[str, float | int | None]]:
    """The ``evaluation.json`` document: each evaluation's figures under its name."""
    return {name: ev.as_dict() for name, ev in found.items()}


def read_evaluation_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read an ``evaluation.json``, with the keys of older versions renamed.

    Raises
    ------
    InputFileError
        Missing, not JSON, or not an object.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "evaluation.json"
    >>> _ = p.write_text('{"snapped": {}, "dead reckoning": {}}')
    >>> sorted(read_evaluation_json(p))
    ['dead_reckoning', 'snapped']
    """
    p = check_readable(path, "evaluation")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise InputFileError(
            f"{p}: expected hallsnap's evaluation.json: {excerpt(str(err), limit=120)}"
        ) from err
    if not isinstance(doc, dict):
        raise InputFileError(f"{p}: expected a JSON object, got {type(doc).__name__}")
    return {str(OLD_KEYS.get(k, k)): v for k, v in doc.items()}


def write_errors_csv(
    path: str | os.PathLike[str],
    t: NDArray[np.float64],
    truth_x: NDArray[np.float64],
    truth_y: NDArray[np.float64],
    found: Mapping[str, Evaluation],
) -> None:
    """Write the per-sample error table (see the module docstring).

    ``t, truth_x, truth_y`` are the ground truth the evaluations were made against, in
    the same order (:attr:`Evaluation.t`).  Times to the microsecond, positions and
    errors to 0.1 mm.
    """
    header = ["t", "truth_x", "truth_y"]
    columns: list[tuple[NDArray[np.float64], int]] = [(t, 6), (truth_x, 4), (truth_y, 4)]
    for name, ev in found.items():
        header += [f"{name}_x", f"{name}_y", f"{name}_error_m"]
        columns += [(ev.x, 4), (ev.y, 4), (ev.error_m, 4)]
    with open_atomic(path) as f:
        f.write((",".join(header) + "\n").encode())
        for a in range(0, t.size, ROWS_PER_CHUNK):
            f.write(_rows([(c[a : a + ROWS_PER_CHUNK], d) for c, d in columns]))


def _rows(columns: list[tuple[NDArray[np.float64], int]]) -> bytes:
    """CSV rows of the columns, an empty field for NaN."""
    texts = []
    for values, decimals in columns:
        finite = np.isfinite(values)
        text = format_csv(["v"], [(np.where(finite, values, 0.0), decimals)])
        field = np.array(text.split(b"\n")[1:-1], dtype=object)
        field[~finite] = b""
        texts.append(field)
    lines = [b",".join(row) for row in zip(*texts, strict=True)]
    return b"\n".join(lines) + b"\n" if lines else b""
