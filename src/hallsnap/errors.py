"""The exceptions hallsnap raises.

Every error hallsnap raises on purpose derives from :class:`HallsnapError`, and each
subclass also derives from the builtin it resembles, so ``except ValueError`` keeps
working for callers who do not know hallsnap.  Messages say where the problem is (file,
line, field), what was expected and what was found.
"""

from __future__ import annotations

__all__ = [
    "BatchError",
    "HallsnapError",
    "InputFileError",
    "MapError",
    "MissingExtraError",
    "OdometryError",
    "SnapError",
    "TimeLimitError",
]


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


class TimeLimitError(HallsnapError, TimeoutError):
    """A job ran past its time limit and was stopped (``hallsnap batch --timeout``)."""


class BatchError(HallsnapError, ValueError):
    """The logs of a batch are malformed: a manifest's row, two logs with one name."""
