"""Write a benchmark's table into benchmarks/README.md, between its marker comments.

A section is the text between ``<!-- begin NAME -->`` and ``<!-- end NAME -->``; it is
replaced whole (written to a temporary file, then renamed).  A README without the markers
gets the section appended at its end.
"""

from __future__ import annotations

import datetime
import os
import tempfile
from pathlib import Path

import hallsnap


def replace_section(readme: Path, name: str, text: str) -> None:
    """Put ``text`` between the markers of section ``name`` in ``readme``."""
    begin, end = f"<!-- begin {name} -->", f"<!-- end {name} -->"
    old = readme.read_text(encoding="utf-8") if readme.exists() else ""
    block = f"{begin}\n{text.rstrip()}\n{end}"
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        _, tail = rest.split(end, 1)
        new = head + block + tail
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    fd, tmp = tempfile.mkstemp(dir=readme.parent, prefix=".readme-", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(new)
    Path(tmp).chmod(readme.stat().st_mode & 0o777 if readme.exists() else 0o644)  # not 0600
    Path(tmp).replace(readme)


def measured() -> str:
    """A line saying when and on what a table was measured: date, version, the load."""
    return (
        f"Measured {datetime.date.today()} (hallsnap {hallsnap.__version__}; load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)."
    )
