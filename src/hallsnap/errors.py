"""The exceptions hallsnap raises.

Every error hallsnap raises on purpose derives from :class:`HallsnapError`, and each
subclass also derives from the builtin it resembles, so ``except ValueError`` keeps
working for callers who do not know hallsnap.  Messages say where the problem is (file,
line, field), what was expected and what was found.
"""

from __future__ import annotations

__all__ = [
    "MAX_MESSAGE_CHARS",
    "BatchError",
    "HallsnapError",
    "InputFileError",
    "MapError",
    "MissingExtraError",
    "OdometryError",
    "SnapError",
    "TimeLimitError",
    "excerpt",
    "one_line",
]

MAX_MESSAGE_CHARS = 500
"""Longest message the command line prints: a few lines of a terminal, and every message
hallsnap writes itself fits (the longest, a map's list of mistakes, is cut with a count).
"""


class HallsnapError(Exception):
    """Root of every error hallsnap raises on purpose."""


class InputFileError(HallsnapError, OSError):
    """A file cannot be read at all: missing, a directory, binary, not text."""


class MapError(HallsnapError, ValueError):
    """A hallway map is malformed or inconsistent."""


class OdometryError(HallsnapError, ValueError):
    """An odometry log is malformed: columns, values, or time order."""


class SnapError(HallsnapError, ValueError):
    """Snapping cannot start: an unknown start node, a start pose off the map, bad options."""


class MissingExtraError(HallsnapError, ImportError):
    """An optional feature needs a package that is not installed; the message names the extra."""


def one_line(text: str, *, limit: int = MAX_MESSAGE_CHARS) -> str:
    r"""``text`` as one printable line, at most ``limit`` characters.

    Line breaks, terminal escape codes and other characters that do not print are
    written as Python escapes (``\n``, ``\x1b``), so that text taken from a file can
    neither break the line nor drive the terminal; a longer text is cut, saying by how
    much.

    Examples
    --------
    >>> one_line("map.json: id 'A\x1b[31mB'\nsecond line")
    "map.json: id 'A\\x1b[31mB'\\nsecond line"
    >>> one_line("x" * 30, limit=20)
    'xxxxxxxx... (22 more)'
    """
    head = text[: 4 * limit]
    shown = "".join(c if c.isprintable() else _escape(c) for c in head)
    rest = len(text) - len(head)
    if len(shown) <= limit and not rest:
        return shown
    cut = max(0, limit - 12)
    return f"{shown[:cut]}... ({len(shown) - cut + rest} more)"


def excerpt(value: object, *, limit: int = 60) -> str:
    """``repr(value)``, cut to about ``limit`` characters: file content quoted in a message.

    Examples
    --------
    >>> excerpt("fast")
    "'fast'"
    >>> excerpt("ab" * 100, limit=10)
    "'ababababab'... (200 characters)"
    """
    text = value if isinstance(value, str) else repr(value)
    if len(text) <= limit:
        return repr(value) if isinstance(value, str) else text
    return f"{text[:limit]!r}... ({len(text)} characters)"


def _escape(c: str) -> str:
    return c.encode("unicode_escape").decode("ascii")


class TimeLimitError(HallsnapError, TimeoutError):
    """A job ran past its time limit and was stopped (``hallsnap batch --timeout``)."""


class BatchError(HallsnapError, ValueError):
    """The logs of a batch are malformed: a manifest's row, two logs with one name."""
