"""Small checks the text readers share: binary files, and the first field that is no number.

The readers parse with :func:`numpy.loadtxt` and only fall back to these, line by line,
to name the line and column that stopped it.

Examples
--------
>>> is_number("1e-3"), is_number("fast")
(True, False)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hallsnap.errors import InputFileError, OdometryError

__all__ = ["check_not_binary", "first_non_number", "is_number"]


def is_number(text: str) -> bool:
    """Whether ``float`` reads ``text``."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def first_non_number(
    p: Path, line: int, fields: Sequence[str], columns: Sequence[tuple[str, int]]
) -> OdometryError | None:
    """An error naming the first of ``columns`` (name, field index) that is no number."""
    for name, k in columns:
        if not is_number(fields[k]):
            return OdometryError(
                f"{p} line {line}: column {name}: expected a number, got {fields[k]!r}"
            )
    return None


def check_not_binary(p: Path, head: bytes, what: str) -> None:
    """Refuse a file whose first bytes hold a NUL: ``what`` names the text it should be."""
    if b"\0" in head:
        raise InputFileError(f"{p}: expected {what}, got binary data")
