"""What the text readers share: binary files, JSON, the first field that is no number, caps.

The readers parse with :func:`numpy.loadtxt` and only fall back to these, line by line,
to name the line and column that stopped it.  :func:`read_json` reads any JSON document
hallsnap takes (maps, floor plans, a run's summary) as one clean error whatever the bytes:
not UTF-8, not JSON, or nested too deep for Python's reader.

Examples
--------
>>> is_number("1e-3"), is_number("fast")
(True, False)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hallsnap.errors import HallsnapError, InputFileError, OdometryError, excerpt

__all__ = [
    "MAX_COORDINATE_M",
    "MAX_JSON_BYTES",
    "MAX_LINE_CHARS",
    "check_not_binary",
    "finite_number",
    "first_non_number",
    "is_number",
    "read_json",
]

MAX_JSON_BYTES = 256 << 20
"""Largest JSON document read (256 MiB): a map of a million intersections is about 60 MiB,
a run's summary.json of a day's log a few MiB."""

MAX_LINE_CHARS = 1 << 20
"""Longest line a line-by-line reader takes (1 MiB): the real CARMEN logs' longest is
2 kB (a laser scan); a longer one is corrupt or a decompression bomb."""

MAX_COORDINATE_M = 1e8
"""Largest coordinate, in metres, of a map or a start pose.  A map frame is local or
projected: UTM northings reach 1e7 m; beyond 1e8 m (2.5 times round the Earth) a number
is not a position, and lengths and point counts made from it overflow."""


def read_json(
    p: Path,
    what: str,
    error: type[HallsnapError] = InputFileError,
    *,
    max_bytes: int = MAX_JSON_BYTES,
) -> Any:
    """The JSON document in file ``p`` (checked to be a readable file of at most ``max_bytes``).

    Raises
    ------
    InputFileError
        Missing, a directory or special file, too large, or not UTF-8 text.
    error
        Not JSON, or nested too deep to read; the message names the line.
    """
    from hallsnap.io.atomic import check_readable  # atomic imports nothing from here

    check_readable(p, what, max_bytes=max_bytes)
    try:
        return json.loads(p.read_bytes().decode("utf-8-sig"))
    except UnicodeDecodeError as err:
        raise InputFileError(f"{p}: expected a UTF-8 JSON {what}, got binary data") from err
    except json.JSONDecodeError as err:
        raise error(f"{p} line {err.lineno}: expected JSON, {err.msg.lower()}") from err
    except ValueError as err:  # an integer of more digits than Python converts
        raise error(f"{p}: expected JSON ({what}): {excerpt(str(err), limit=120)}") from err
    except RecursionError as err:
        raise error(
            f"{p}: expected JSON ({what}), found arrays or objects nested too deep"
        ) from err


def finite_number(value: Any, where: str, error: type[HallsnapError]) -> float:
    """A JSON number as a finite float, at most :data:`MAX_COORDINATE_M` in size.

    Raises ``error`` naming ``where`` for anything else: a string, a boolean, NaN, an
    integer too large for a float.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise error(f"{where}: expected a number, got {excerpt(value)}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x) or abs(x) > MAX_COORDINATE_M:
        raise error(
            f"{where}: expected a finite number of at most {MAX_COORDINATE_M:g} in size, "
            f"got {excerpt(value)}"
        )
    return x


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
                f"{p} line {line}: column {name}: expected a number, got {excerpt(fields[k])}"
            )
    return None


def check_not_binary(p: Path, head: bytes, what: str) -> None:
    """Refuse a file whose first bytes hold a NUL: ``what`` names the text it should be."""
    if b"\0" in head:
        raise InputFileError(f"{p}: expected {what}, got binary data")
