"""Write a generated table into a markdown file between two marker comments.

A benchmark that measures something writes its table between ``<!-- BEGIN key -->`` and
``<!-- END key -->`` in ``benchmarks/README.md`` (or another file), leaving the rest of the
file as it is; the file is written whole to a temporary file and renamed over the old one.

Examples
--------
>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "README.md"
>>> _ = p.write_text("# T\\n<!-- BEGIN k -->\\nold\\n<!-- END k -->\\nrest\\n")
>>> write_between_markers(p, "k", "| a |\\n|---|")
>>> print(p.read_text(), end="")
# T
<!-- BEGIN k -->
| a |
|---|
<!-- END k -->
rest
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

README = Path(__file__).resolve().parent / "README.md"


def markers(key: str) -> tuple[str, str]:
    """The two marker comments of table ``key``."""
    return f"<!-- BEGIN {key} -->", f"<!-- END {key} -->"


def write_between_markers(path: Path, key: str, text: str) -> None:
    """Replace what is between the markers of ``key`` in ``path`` with ``text``.

    Raises
    ------
    ValueError
        If ``path`` does not hold both markers, once each, in order.
    """
    begin, end = markers(key)
    old = path.read_text(encoding="utf-8")
    if old.count(begin) != 1 or old.count(end) != 1 or old.index(begin) > old.index(end):
        raise ValueError(f"{path}: expected one {begin!r} and, after it, one {end!r}")
    head, rest = old.split(begin)
    _, tail = rest.split(end)
    new = f"{head}{begin}\n{text.strip()}\n{end}{tail}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(new)
        Path(tmp).chmod(path.stat().st_mode & 0o777)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
