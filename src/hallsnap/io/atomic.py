"""Write one file so that a reader never sees half of it; check input files before reading.

:func:`open_atomic` and :func:`write_atomic` write one file through a temporary name
beside it, flushed to disk, then renamed.  :func:`check_readable` refuses, before anything
is opened, a missing file, a directory, a special file (FIFO, device, socket) and a file
over a size cap; :func:`check_not_input` refuses an output that would overwrite an input.
A run's folder of outputs is published by :class:`~hallsnap.io.publish.OutputSet`
(re-exported here).
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from hallsnap.errors import InputFileError
from hallsnap.io.fsutil import (
    TEMP_MARK,
    check_path_names,
    file_mode,
    fsync_dir,
    kind,
    listdir,
    make_dirs,
    reason,
    remove_dirs,
    size,
    try_lock,
)
from hallsnap.io.publish import (
    MANIFEST_NAME,
    STAGE_MARK,
    FolderBusyError,
    OutputConflictError,
    OutputSet,
)

__all__ = [
    "MANIFEST_NAME",
    "STAGE_MARK",
    "TEMP_MARK",
    "FolderBusyError",
    "OutputConflictError",
    "OutputSet",
    "check_not_input",
    "check_readable",
    "open_atomic",
    "write_atomic",
]


def check_readable(
    path: str | os.PathLike[str], what: str, *, max_bytes: int | None = None
) -> Path:
    """Return ``path`` as a Path if it is a readable regular file, else raise a clear error.

    Special files (FIFOs, devices, sockets) are refused before they are opened: reading
    one may block forever or never end.

    Parameters
    ----------
    path : path
    what : str
        What the file should be, for messages: ``"map"``, ``"odometry"``.
    max_bytes : int, keyword-only, optional
        A file larger than this is refused.

    Raises
    ------
    InputFileError
        Missing, a directory, a special file, unreadable, or too large.

    Examples
    --------
    >>> check_readable("/dev/null", "map")
    Traceback (most recent call last):
    ...
    hallsnap.errors.InputFileError: /dev/null: expected a map file, got a character device
    """
    p = Path(path)
    article = "an" if what[:1] in "aeiou" else "a"
    try:
        st = p.stat()
    except (FileNotFoundError, NotADirectoryError):
        raise InputFileError(f"{p}: {what} file not found") from None
    except OSError as err:
        raise InputFileError(f"{p}: cannot read the {what} file: {reason(err)}") from err
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{p}: expected {article} {what} file, got a directory")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{p}: expected {article} {what} file, got {kind(st.st_mode)}")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputFileError(
            f"{p}: expected {article} {what} file of at most {size(max_bytes)}, got "
            f"{size(st.st_size)}"
        )
    try:
        with p.open("rb"):
            pass
    except OSError as err:
        raise InputFileError(f"{p}: cannot read the {what} file: {reason(err)}") from err
    return p


def check_not_input(
    target: str | os.PathLike[str],
    inputs: Iterable[str | os.PathLike[str] | None],
    *,
    force: bool = False,
) -> None:
    """Refuse to write ``target`` if it is one of ``inputs`` (unless ``force``).

    Raises
    ------
    OutputConflictError
        ``target`` is the same file as an input.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "points.csv"
    >>> _ = p.write_text("id,x,y")
    >>> check_not_input(p, [p])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    hallsnap.io.publish.OutputConflictError: ...points.csv: is an input; ...
    """
    if force:
        return
    for p in inputs:
        if p is not None and _same_file(Path(target), Path(p)):
            raise OutputConflictError(
                f"{target}: is an input; writing the output there would overwrite it "
                "(choose another name, or pass --force)"
            )


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return False


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    with open_atomic(path) as f:
        f.write(data)


@contextmanager
def open_atomic(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through; renamed into place only if all went well.

    The file is flushed to disk before the rename, and the folder after it.  Missing
    folders on the way are created (and removed again if the write fails); temporaries
    that killed writers left beside ``path`` are removed.

    Raises
    ------
    InputFileError
        The folder cannot be made, or ``path`` is a directory or a special file.
    """
    target = Path(path)
    check_path_names(target)
    _check_target(target)
    try:
        created = make_dirs(target.parent)
    except OSError as err:
        raise InputFileError(f"{target.parent}: cannot create the folder: {reason(err)}") from err
    if not target.parent.is_dir():
        raise InputFileError(f"{target.parent}: expected a folder to write into, got a file")
    _remove_stale_temporaries(target)
    try:
        fd, tmp = tempfile.mkstemp(
            prefix=f".{target.name[:200]}.", suffix=TEMP_MARK, dir=target.parent
        )
    except OSError as err:
        remove_dirs(created)
        raise InputFileError(f"{target}: cannot write: {reason(err)}") from err
    try_lock(fd)  # held while writing: not taken for a killed writer's temporary
    try:
        with os.fdopen(fd, "wb", closefd=False) as f:
            yield f
            f.flush()
            os.fsync(fd)
        Path(tmp).chmod(file_mode())  # mkstemp makes 0600; published files follow the umask
        Path(tmp).replace(target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        remove_dirs(created)
        raise
    finally:
        os.close(fd)
    fsync_dir(target.parent)


def _check_target(target: Path) -> None:
    try:
        st = target.stat()
    except FileNotFoundError:
        return
    except OSError as err:
        raise InputFileError(f"{target}: cannot write: {reason(err)}") from err
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{target}: expected a file to write, got a directory")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{target}: expected a file to write, got {kind(st.st_mode)}")


def _remove_stale_temporaries(target: Path) -> None:
    prefix = f".{target.name[:200]}."
    for name in listdir(target.parent):
        if not (name.startswith(prefix) and name.endswith(TEMP_MARK)):
            continue
        p = target.parent / name
        try:
            fd = os.open(p, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        except OSError:
            continue
        try:
            if try_lock(fd):
                p.unlink(missing_ok=True)
        finally:
            os.close(fd)
