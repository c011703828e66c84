"""File system primitives of hallsnap's writers: locks, directory syncs, the exchange.

Used by :mod:`hallsnap.io.atomic` (one file) and :mod:`hallsnap.io.publish` (a run's
folder).  :func:`exchange` swaps two directory entries atomically (Linux ``renameat2``
with ``RENAME_EXCHANGE``); :func:`try_lock` takes an ``flock`` without waiting.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import logging
import os
import shutil
import stat
import sys
import tempfile
from pathlib import Path
from typing import Any

from hallsnap.errors import InputFileError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no locks
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "NAME_MAX_BYTES",
    "TEMP_MARK",
    "check_path_names",
    "exchange",
    "exchange_available",
    "fsync_dir",
    "kind",
    "listdir",
    "locked_dir",
    "make_dirs",
    "open_dir",
    "reason",
    "remove_dirs",
    "remove_tree",
    "size",
    "try_lock",
    "try_mkdtemp",
]

logger = logging.getLogger(__name__)

NAME_MAX_BYTES = 255  # longest file name most file systems take
TEMP_MARK = ".hallsnap-tmp"  # temporaries of one file


def kind(mode: int) -> str:
    """What a special file is, for messages: ``"a FIFO (named pipe)"``, ..."""
    kinds = (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "a special file")


def size(n: int) -> str:
    """A size for messages: bytes, or MiB."""
    return f"{n} bytes" if n < 1 << 20 else f"{n / (1 << 20):.1f} MiB"


def reason(err: OSError) -> str:
    """The system's reason for ``err``, without the file name."""
    return str(err.strerror or err)


def check_path_names(p: Path) -> None:
    """Refuse a path with a name longer than file systems take."""
    for part in p.parts:
        if len(os.fsencode(part)) > NAME_MAX_BYTES:
            raise InputFileError(
                f"{short(str(p))}: a name in it is {len(os.fsencode(part))} bytes long; "
                f"file systems take at most {NAME_MAX_BYTES}"
            )


def short(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[: limit // 2] + "..." + text[-limit // 2 :]


def listdir(folder: Path) -> list[str]:
    """The names in ``folder``; none if it cannot be listed."""
    try:
        return [p.name for p in folder.iterdir()]
    except OSError:
        return []


def open_dir(p: Path) -> int:
    """A descriptor of folder ``p``, to lock or sync it."""
    try:
        return os.open(p, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError as err:
        raise InputFileError(f"{p}: cannot open the output directory: {reason(err)}") from err


def try_lock(fd: int) -> bool:
    """An exclusive lock on ``fd`` if nobody holds one (True); without fcntl, True."""
    if fcntl is None:  # pragma: no cover
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as err:  # a file system without locks: go on unlocked
        logger.debug("no lock (%s)", err)
    return True


def locked_dir(p: Path) -> int:
    """A descriptor of folder ``p``, locked (nobody else holds a new folder)."""
    fd = open_dir(p)
    try_lock(fd)
    return fd


def try_mkdtemp(prefix: str, where: Path) -> Path | None:
    """A new hidden folder in ``where``, or None if it cannot be made there."""
    if len(os.fsencode(prefix)) > NAME_MAX_BYTES - 12:
        return None
    try:
        return Path(tempfile.mkdtemp(prefix=prefix, dir=where))
    except OSError:
        return None


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
_libc: Any = None


def renameat2() -> Any:
    global _libc  # loaded once
    if not sys.platform.startswith("linux"):
        return None
    if _libc is None:
        try:
            _libc = ctypes.CDLL(None, use_errno=True)
        except OSError:
            _libc = False
    f = getattr(_libc, "renameat2", None) if _libc else None
    if f is not None:
        f.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
        f.restype = ctypes.c_int
    return f


def exchange_available() -> bool:
    """Whether this system has the atomic exchange of two directory entries."""
    return renameat2() is not None


def exchange(a: Path, b: Path) -> bool:
    """Swap two directory entries atomically; False where the system cannot."""
    f = renameat2()
    if f is None:
        return False
    if f(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EXDEV, errno.EPERM):
        return False
    raise OSError(code, os.strerror(code), str(b))


def fsync_dir(p: Path) -> None:
    """Flush folder ``p`` (its entries: renames into it) to disk, where that is possible."""
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a directory
    finally:
        os.close(fd)


def remove_tree(p: Path) -> None:
    """Remove ``p`` and everything in it, whatever fails."""
    shutil.rmtree(p, ignore_errors=True)


def make_dirs(folder: Path) -> list[Path]:
    """Make ``folder`` and its missing parents; return those made, outermost first.

    Raises OSError (after removing what it made) if one cannot be made.
    """
    missing = []
    for p in (folder, *folder.parents):
        if os.path.lexists(p):
            break
        missing.append(p)
    created: list[Path] = []
    try:
        for p in reversed(missing):
            try:
                p.mkdir()
            except FileExistsError:
                continue  # made meanwhile by someone else
            created.append(p)
    except OSError:
        remove_dirs(created)
        raise
    return created


def remove_dirs(created: list[Path]) -> None:
    """Remove the folders ``make_dirs`` made, deepest first, those still empty."""
    for p in reversed(created):
        with contextlib.suppress(OSError):
            p.rmdir()


def file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask
