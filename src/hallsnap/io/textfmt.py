r"""Fast fixed-point CSV formatting of float columns, vectorised with numpy.

``numpy.savetxt`` formats one row at a time in Python and needs seconds for the two
million rows of a day's log; this builds every number's digits as columns of a byte
matrix and keeps the ones that belong to it, so the cost is a few array passes.

Examples
--------
>>> import numpy as np
>>> format_csv(["t", "x"], [(np.array([0.5, 12.0]), 3), (np.array([-1.25, 0.0004]), 2)])
b't,x\n0.500,-1.25\n12.000,0.00\n'
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

__all__ = ["format_csv", "write_csv"]

CHUNK_ROWS = 1 << 15

_LIMIT = 2.0**52  # whole parts below this are exact in a float


def write_csv(
    f: BinaryIO,
    header: Sequence[str],
    columns: Sequence[tuple[NDArray[np.float64], int]],
    *,
    chunk_rows: int = CHUNK_ROWS,
) -> None:
    """Write CSV to a binary file, formatting ``chunk_rows`` rows at a time.

    Small chunks keep every temporary array in cache and reuse the same memory, which
    matters more than the number of numpy calls.
    """
    n = columns[0][0].size
    f.write((",".join(header) + "\n").encode())
    for a in range(0, n, chunk_rows):
        f.write(_rows([(np.asarray(v)[a : a + chunk_rows], d) for v, d in columns]))


def format_csv(header: Sequence[str], columns: Sequence[tuple[NDArray[np.float64], int]]) -> bytes:
    """CSV bytes: a header line, then the columns with the given numbers of decimals.

    Values must be finite.  Values of 2**52 or more fall back to
    ``%.{decimals}f`` formatting, which gives the same text more slowly.
    """
    return (",".join(header) + "\n").encode() + _rows(columns)


def _rows(columns: Sequence[tuple[NDArray[np.float64], int]]) -> bytes:
    n = columns[0][0].size
    chars: list[NDArray[np.uint8]] = []
    keep: list[NDArray[np.bool_]] = []
    always = np.ones(n, dtype=bool)
    for k, (values, decimals) in enumerate(columns):
        c, m = _fixed(np.asarray(values, dtype=np.float64), decimals)
        chars += c
        keep += m
        chars.append(np.full(n, ord("," if k < len(columns) - 1 else "\n"), dtype=np.uint8))
        keep.append(always)
    matrix, mask = np.stack(chars, axis=1), np.stack(keep, axis=1)
    return bytes(matrix[mask].tobytes())


def _fixed(
    values: NDArray[np.float64], decimals: int
) -> tuple[list[NDArray[np.uint8]], list[NDArray[np.bool_]]]:
    """Character positions of every value: sign, integer digits, point, decimals."""
    n = values.size
    if n and np.abs(values).max() >= _LIMIT:
        return _fallback(values, decimals)
    # whole and fraction apart, so that epoch times with microseconds stay exact
    magnitude = np.abs(values)
    whole = np.floor(magnitude)
    frac = np.rint((magnitude - whole) * 10.0**decimals)
    carry = frac >= 10.0**decimals
    whole[carry] += 1
    frac[carry] = 0
    q = whole + frac  # zero exactly when the printed value is zero
    width = len(str(int(whole.max()))) if n else 1
    int_chars, int_keep = _digits(whole, width)
    int_keep[-1] = np.ones(n, dtype=bool)  # the units digit, even of 0
    chars = [np.full(n, ord("-"), dtype=np.uint8), *int_chars]
    keep = [(values < 0) & (q > 0), *int_keep]
    if decimals:
        chars += [np.full(n, ord("."), dtype=np.uint8), *_digits(frac, decimals)[0]]
        keep += [np.ones(n, dtype=bool)] * (decimals + 1)
    return chars, keep


def _digits(
    values: NDArray[np.float64], count: int
) -> tuple[list[NDArray[np.uint8]], list[NDArray[np.bool_]]]:
    """The last ``count`` decimal digits of whole numbers, most significant first.

    Also says, for each position, whether the number has a digit there (no leading
    zeros).  Float arithmetic is exact for whole numbers below 2**52 and vectorises far
    better than integer division.
    """
    rest = values
    chars, present = [], []
    for _ in range(count):
        present.append(rest > 0)
        tens = np.floor(rest / 10.0)
        chars.append((rest - 10.0 * tens).astype(np.uint8) + np.uint8(48))
        rest = tens
    return chars[::-1], present[::-1]


def _fallback(
    values: NDArray[np.float64], decimals: int
) -> tuple[list[NDArray[np.uint8]], list[NDArray[np.bool_]]]:
    text = [f"{v:.{decimals}f}".encode() for v in values.tolist()]
    width = max(len(s) for s in text)
    matrix = np.frombuffer(b"".join(s.ljust(width) for s in text), dtype=np.uint8)
    matrix = matrix.reshape(-1, width)
    return list(matrix.T), list(ord(" ") != matrix.T)
