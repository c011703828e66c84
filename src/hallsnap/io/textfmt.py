r"""Fast fixed-point CSV formatting of float columns, vectorised with numpy.

``numpy.savetxt`` formats one row at a time in Python and needs seconds for the two
million rows of a day's log; this looks every group of four digits up in a table, writes
the groups of a row side by side into a record array (numbers right-aligned in fixed
widths, padded with spaces) and deletes the spaces from the bytes, so the cost is a few
array passes.

Examples
--------
>>> import numpy as np
>>> format_csv(["t", "x"], [(np.array([0.5, 12.0]), 3), (np.array([-1.25, 0.0004]), 2)])
b't,x\n0.500,-1.25\n12.000,0.00\n'
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

__all__ = ["format_csv", "write_csv"]

CHUNK_ROWS = 1 << 15

_LIMIT = 2.0**52  # whole parts below this are exact in a float
_GROUP = 4  # digits looked up at once

Field = tuple[str, NDArray[np.bytes_]]  # a record field's dtype and its values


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
    """The rows as text: every field padded with spaces in a record, then the spaces cut."""
    n = columns[0][0].size
    fields: list[Field] = []
    for k, (values, decimals) in enumerate(columns):
        fields += _fixed(np.asarray(values, dtype=np.float64), decimals)
        fields.append(("S1", np.array(b"," if k < len(columns) - 1 else b"\n")))
    record = np.empty(n, dtype=[(f"f{k}", kind) for k, (kind, _) in enumerate(fields)])
    for k, (_, value) in enumerate(fields):
        record[f"f{k}"] = value
    text = record.view(np.uint8)
    return bytes(text[text != ord(" ")].tobytes())


def _fixed(values: NDArray[np.float64], decimals: int) -> list[Field]:
    """The fields of every value: sign, groups of integer digits, point, decimals."""
    n = values.size
    if n and np.abs(values).max() >= _LIMIT:
        return [_fallback(values, decimals)]
    # whole and fraction apart, so that epoch times with microseconds stay exact
    magnitude = np.abs(values)
    whole = np.floor(magnitude)
    frac = np.rint((magnitude - whole) * 10.0**decimals)
    carry = frac >= 10.0**decimals
    whole[carry] += 1
    frac[carry] = 0
    negative = (values < 0) & (whole + frac > 0)  # no sign on what prints as zero
    fields: list[Field] = [("S1", np.where(negative, b"-", b" "))] if negative.any() else []
    fields += _whole_groups(whole.astype(np.int64))
    if decimals:
        fields.append(("S1", np.array(b".")))
        fields += _fraction_groups(frac.astype(np.int64), decimals)
    return fields


def _whole_groups(whole: NDArray[np.int64]) -> list[Field]:
    """Groups of up to four digits, most significant first, leading zeros as spaces.

    The units digit is always there, even of 0.
    """
    digits = len(str(int(whole.max()))) if whole.size else 1
    widths = [_GROUP] * ((digits - 1) // _GROUP) + [digits - _GROUP * ((digits - 1) // _GROUP)]
    groups: list[Field] = []
    rest = whole
    for g, width in enumerate(widths):
        higher = rest // 10**width
        index = rest - higher * 10**width
        index += np.where(higher > 0, 0, 10**width)  # zero-padded, or space-padded
        if g:
            index[rest == 0] = 2 * 10**width  # no digit here: blank
        groups.append((f"S{width}", _whole_table(width)[index]))
        rest = higher
    return groups[::-1]


def _fraction_groups(frac: NDArray[np.int64], decimals: int) -> list[Field]:
    """The ``decimals`` digits of ``frac`` with leading zeros, in groups of up to four."""
    widths = [decimals % _GROUP] if decimals % _GROUP else []
    widths += [_GROUP] * (decimals // _GROUP)
    groups: list[Field] = []
    rest = frac
    for width in widths[::-1]:
        higher = rest // 10**width
        digits = rest - higher * 10**width
        rest = higher
        groups.append((f"S{width}", _fraction_table(width)[digits]))
    return groups[::-1]


@functools.cache
def _whole_table(width: int) -> NDArray[np.bytes_]:
    """``width``-character groups: zero-padded, then space-padded (0 as ``0``), then blank."""
    count = 10**width
    zero = [f"{k:0{width}d}".encode() for k in range(count)]
    space = [f"{k:{width}d}".encode() for k in range(count)]
    table = np.array([*zero, *space, b" " * width], dtype=f"S{width}")
    table.setflags(write=False)
    return table


@functools.cache
def _fraction_table(width: int) -> NDArray[np.bytes_]:
    """``width``-digit groups with leading zeros, ``0...0`` to ``9...9``."""
    table = np.array([f"{k:0{width}d}".encode() for k in range(10**width)], dtype=f"S{width}")
    table.setflags(write=False)
    return table


def _fallback(values: NDArray[np.float64], decimals: int) -> Field:
    text = [f"{v:.{decimals}f}".encode() for v in values.tolist()]
    width = max(len(s) for s in text)
    return f"S{width}", np.array([s.rjust(width) for s in text], dtype=f"S{width}")
