"""Write files so that a reader never sees half of one.

:class:`OutputSet` collects the files of one run under temporary names in their target
folder and renames them all at the end; if anything fails first, the temporaries are
removed and nothing is left behind.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

from hallsnap.errors import InputFileError

__all__ = ["OutputSet", "check_readable", "open_atomic", "write_atomic"]


def check_readable(path: str | os.PathLike[str], what: str) -> Path:
    """Return ``path`` as a Path if it is a readable regular file, else raise a clear error."""
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: {what} file not found")
    if p.is_dir():
        article = "an" if what[:1] in "aeiou" else "a"
        raise InputFileError(f"{p}: expected {article} {what} file, got a directory")
    return p


class OutputSet:
    """Stage output files and publish them together.

    Parameters
    ----------
    folder : path
        Where the files go; created if missing (and removed again if a failed run
        created it).
    owns : iterable of str, optional
        Names this run is responsible for: those it does not write this time are removed
        on success, so that no stale file from an earlier run sits beside new ones.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with OutputSet(folder) as out:
    ...     out.path("a.txt").write_text("hello")
    5
    >>> sorted(p.name for p in folder.iterdir())
    ['a.txt']
    """

    def __init__(self, folder: str | os.PathLike[str], *, owns: Iterable[str] = ()) -> None:
        self.folder = Path(folder)
        self._owns = set(owns)
        self._staged: dict[Path, Path] = {}
        self._created = False

    def __enter__(self) -> OutputSet:
        if self.folder.exists() and not self.folder.is_dir():
            raise InputFileError(f"{self.folder}: expected an output directory, got a file")
        self._created = not self.folder.exists()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InputFileError(
                f"{self.folder}: cannot create the output directory: {err.strerror or err}"
            ) from err
        return self

    def path(self, name: str) -> Path:
        """A temporary path to write ``name`` to; it is renamed on success."""
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=self.folder)
        except OSError as err:
            raise InputFileError(
                f"{self.folder}: cannot write {name}: {err.strerror or err}"
            ) from err
        os.close(fd)
        self._staged[self.folder / name] = Path(tmp)
        return Path(tmp)

    def discard(self, name: str) -> None:
        """Drop a staged file: it will not be published."""
        self._staged.pop(self.folder / name).unlink(missing_ok=True)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self._publish()
            return
        for tmp in self._staged.values():
            tmp.unlink(missing_ok=True)
        if self._created and not any(self.folder.iterdir()):
            self.folder.rmdir()

    def _publish(self) -> None:
        mode = _file_mode()
        for final, tmp in self._staged.items():
            tmp.chmod(mode)  # mkstemp makes 0600; published files follow the umask
            tmp.replace(final)
        for name in self._owns - {p.name for p in self._staged}:
            (self.folder / name).unlink(missing_ok=True)

    @property
    def written(self) -> list[Path]:
        """The final paths of the staged files."""
        return list(self._staged)


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    with open_atomic(path) as f:
        f.write(data)


@contextmanager
def open_atomic(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through; renamed into place only if all went well."""
    target = Path(path)
    with OutputSet(target.parent) as out, out.path(target.name).open("wb") as f:
        yield f
