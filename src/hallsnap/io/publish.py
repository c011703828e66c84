"""Publish a run's files into a folder: the whole old result or the whole new one.

:class:`OutputSet` publishes the files of one run into a folder, all of them or none,
and touches no file that hallsnap did not write:

- **A run owns only what it writes.**  Beside its results the folder holds a manifest,
  ``.hallsnap-outputs.json``, of the files hallsnap wrote there (size and SHA-256 of
  each).  A run replaces or removes only files of its own names (``owns``) that the
  manifest lists and that are unchanged since; a file of an output's name that hallsnap
  did not write (or that was changed since) is refused up front, before any work, with
  exit code 2, and so is an output that would overwrite one of the run's inputs; unless
  ``force``, which replaces or removes such files like an earlier run's.  Every other file
  in the folder is left alone.
- **One run at a time.**  The folder is locked (``flock``) from the start of the run to its
  end; a second run into a busy folder is refused at once.
- **All or nothing.**  The result is staged in a hidden folder, each file and the folder
  flushed to disk (``fsync``).  Where the folder holds nothing but hallsnap's files, the
  staged folder then takes its place in one atomic exchange (``renameat2`` with
  ``RENAME_EXCHANGE``; Linux): a reader, or a run killed at any moment, sees the whole old
  result or the whole new one.  In a folder shared with other files (``--out .``), or
  where the exchange is not possible, each file is renamed into place after a commit
  record was written; a run killed among those renames is finished by the next run into
  the folder, before anything else.  Staging left by killed runs is removed by the next
  run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from hallsnap.errors import InputFileError
from hallsnap.io.fsutil import (
    TEMP_MARK,
    check_path_names,
    exchange,
    exchange_available,
    fsync_dir,
    listdir,
    locked_dir,
    make_dirs,
    open_dir,
    reason,
    remove_dirs,
    remove_tree,
    try_lock,
    try_mkdtemp,
)

__all__ = [
    "MANIFEST_NAME",
    "STAGE_MARK",
    "FolderBusyError",
    "OutputConflictError",
    "OutputSet",
]

logger = logging.getLogger(__name__)

MANIFEST_NAME = ".hallsnap-outputs.json"
MANIFEST_FORMAT = "hallsnap.outputs/1"
STAGE_MARK = ".hallsnap-stage-"  # staging folders: inside the folder, or beside it
COMMIT_NAME = ".commit"  # in a staging folder: the renames still to do
_CHUNK = 1 << 20


class FolderBusyError(InputFileError):
    """Another hallsnap run is writing into the output folder."""


class OutputConflictError(InputFileError):
    """An output would replace a file hallsnap did not write, or one of the run's inputs."""


@dataclass(frozen=True, slots=True)
class _Entry:
    """One file of a manifest: what hallsnap wrote, to tell it from anybody else's."""

    size: int
    sha256: str
    mtime_ns: int
    inode: int

    def as_dict(self) -> dict[str, Any]:
        return {
            "bytes": self.size,
            "sha256": self.sha256,
            "mtime_ns": self.mtime_ns,
            "inode": self.inode,
        }


class OutputSet:
    """Stage the output files of one run and publish them together, touching nothing else.

    Parameters
    ----------
    folder : path
        Where the files go; created if missing (and removed again if the run fails).
    owns : iterable of str, optional
        The names this run is responsible for: it may write them, and those an earlier
        run wrote that it does not write this time are removed, so that no stale file
        sits beside new ones.  Names written that are not listed are owned too.
    inputs : iterable of path, optional
        The run's input files: an output that would replace one is refused.
    force : bool, optional
        Replace or remove files of owned names that hallsnap did not write (or that were
        changed since), and inputs, instead of refusing.

    Raises
    ------
    FolderBusyError
        (On entering.) Another run holds the folder.
    OutputConflictError
        (On entering.) The folder holds a file of an owned name that hallsnap did not
        write, or an owned name is an input; not with ``force``.
    InputFileError
        The folder cannot be made or written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "out"
    >>> with OutputSet(folder, owns=["a.txt"]) as out:
    ...     out.path("a.txt").write_text("hello")
    5
    >>> sorted(p.name for p in folder.iterdir())
    ['.hallsnap-outputs.json', 'a.txt']
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        *,
        owns: Iterable[str] = (),
        inputs: Iterable[str | os.PathLike[str] | None] = (),
        force: bool = False,
    ) -> None:
        self.folder = Path(folder)
        self._owns = set(owns)
        self._inputs = [Path(p) for p in inputs if p is not None]
        self._force = force
        self._written: dict[str, None] = {}  # names, in the order written
        self._created: list[Path] = []
        self._locks: list[int] = []
        self._stage: Path | None = None
        self._swap = False
        self._committed = False
        self._old: dict[str, _Entry] = {}
        self._ours: set[str] = set()

    # -- entering: lock, recover, check ------------------------------------------------

    def __enter__(self) -> OutputSet:
        for name in self._owns:
            _check_name(name)
        try:
            self._enter()
        except BaseException:
            self._release()
            raise
        return self

    def _enter(self) -> None:
        self.folder = _absolute(self.folder)
        check_path_names(self.folder)
        self._make_folder()
        self._lock_folder()
        _recover(self.folder)
        self._old = _read_manifest(self.folder)
        foreign = self._classify()
        self._check_conflicts(foreign)
        self._stage = self._make_stage(exchange=not foreign - self._owns_forced(foreign))

    def _make_folder(self) -> None:
        try:
            st = self.folder.lstat()
        except (FileNotFoundError, NotADirectoryError):
            st = None
        except OSError as err:
            raise InputFileError(
                f"{self.folder}: cannot use as the output directory: {reason(err)}"
            ) from err
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise InputFileError(f"{self.folder}: expected an output directory, got a file")
        try:
            self._created = make_dirs(self.folder)
        except OSError as err:
            raise InputFileError(
                f"{self.folder}: cannot create the output directory: {reason(err)}"
            ) from err

    def _lock_folder(self) -> None:
        for _ in range(100):  # the folder may be exchanged while we wait: then again
            fd = open_dir(self.folder)
            if not try_lock(fd):
                os.close(fd)
                raise FolderBusyError(
                    f"{self.folder}: another hallsnap run is writing there; wait for it to "
                    "finish, or choose another output folder"
                )
            try:
                same = self.folder.stat().st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._locks.append(fd)
                return
            os.close(fd)
            with contextlib.suppress(OSError):
                self._created += make_dirs(self.folder)
        raise FolderBusyError(f"{self.folder}: the folder keeps changing; another run?")

    def _classify(self) -> set[str]:
        """Names in the folder that are not hallsnap's (manifest, and files it lists)."""
        foreign = set()
        for entry in listdir(self.folder):
            if entry == MANIFEST_NAME:
                continue
            if entry in self._old and _matches(self.folder / entry, self._old[entry]):
                self._ours.add(entry)
            else:
                foreign.add(entry)
        return foreign

    def _owns_forced(self, foreign: set[str]) -> set[str]:
        return foreign & self._owns if self._force else set()

    def _check_conflicts(self, foreign: set[str]) -> None:
        if self._force:
            return
        for p in self._inputs:
            name = _output_name_of(p, self.folder)
            if name is not None and name in self._owns:
                raise OutputConflictError(
                    f"{p}: is an input of this run and would be overwritten by its output "
                    f"{name}; choose another output folder (or pass --force)"
                )
        clash = sorted(foreign & self._owns)
        if clash:
            shown = ", ".join(clash[:6]) + (", ..." if len(clash) > 6 else "")
            raise OutputConflictError(
                f"{self.folder}: holds {shown}, not written by hallsnap (or changed since); "
                "hallsnap replaces only its own files: move them, choose another output "
                "folder, or pass --force to replace them"
            )

    def _make_stage(self, *, exchange: bool) -> Path:
        """A locked, empty staging folder.

        Beside the output folder where it may be exchanged with it, else inside.
        """
        self._swap = exchange and _can_exchange(self.folder)
        if self._swap:
            stage = try_mkdtemp(f".{self.folder.name}{STAGE_MARK}", self.folder.parent)
            if stage is not None:
                self._locks.append(locked_dir(stage))
                return stage
            self._swap = False
        stage = try_mkdtemp(STAGE_MARK, self.folder)
        if stage is None:
            raise InputFileError(f"{self.folder}: cannot write into the output directory")
        self._locks.append(locked_dir(stage))
        return stage

    # -- staging ---------------------------------------------------------------------

    def path(self, name: str) -> Path:
        """Where to write output ``name``; it is published when the run succeeds."""
        _check_name(name)
        if self._stage is None:
            raise RuntimeError("OutputSet.path outside its with block")
        if (
            name not in self._owns
            and name not in self._ours
            and not self._force
            and os.path.lexists(self.folder / name)
        ):
            raise OutputConflictError(
                f"{self.folder}: holds {name}, not written by hallsnap; move it, choose "
                "another output folder, or pass --force to replace it"
            )
        self._owns.add(name)
        self._written[name] = None
        return self._stage / name

    def discard(self, name: str) -> None:
        """Drop a staged file: it will not be published."""
        self._written.pop(name)
        if self._stage is not None:
            (self._stage / name).unlink(missing_ok=True)

    @property
    def written(self) -> list[Path]:
        """The final paths of the staged files."""
        return [self.folder / name for name in self._written]

    # -- leaving: publish or roll back ----------------------------------------------

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if exc_type is None:
                self._publish()
            else:
                self._abort()
        except BaseException:
            self._abort()
            raise
        finally:
            self._release()

    def _publish(self) -> None:
        stage = self._stage
        if stage is None:
            raise RuntimeError("OutputSet published twice")
        missing = [n for n in self._written if not (stage / n).is_file()]
        if missing:
            raise RuntimeError(f"output {missing[0]} was staged but never written")
        entries = {n: _flush(stage / n) for n in self._written}
        replaced = (self._ours | self._forced()) & self._owns
        kept = {n: self._old[n] for n in self._ours - self._owns}
        if self._swap and self._unchanged(replaced) and self._link_kept(stage, kept):
            _write_manifest(stage, {**kept, **entries})
            fsync_dir(stage)
            if self._swap_in(stage, replaced):
                return
        _write_manifest(stage, {**kept, **entries})
        fsync_dir(stage)
        self._committed = True
        _commit(
            stage,
            self.folder,
            [*self._written, MANIFEST_NAME],
            sorted(replaced - set(self._written)),
        )

    def _forced(self) -> set[str]:
        if not self._force:
            return set()
        return {n for n in self._owns if os.path.lexists(self.folder / n)}

    def _unchanged(self, replaced: set[str]) -> bool:
        """Whether the folder still holds only what the exchange may take away."""
        allowed = self._ours | replaced | {MANIFEST_NAME}
        return all(name in allowed for name in listdir(self.folder))

    def _link_kept(self, stage: Path, kept: dict[str, _Entry]) -> bool:
        """Hard links, in the staging folder, to the files kept from earlier runs."""
        try:
            for name in kept:
                os.link(self.folder / name, stage / name, follow_symlinks=False)
        except OSError as err:
            logger.debug("%s: no hard links (%s): files renamed one by one", stage, err)
            for name in kept:
                (stage / name).unlink(missing_ok=True)
            return False
        return True

    def _swap_in(self, stage: Path, replaced: set[str]) -> bool:
        """Put the staging folder in the output folder's place; False if not possible.

        The old folder, now under the staging name, loses the files hallsnap knows it
        wrote; anything else found there (made while the run ran) goes back.
        """
        with contextlib.suppress(OSError):
            stage.chmod(stat.S_IMODE(self.folder.stat().st_mode))
        if not exchange(stage, self.folder):
            for name in listdir(stage):  # hard links back out; the rest goes one by one
                if name not in self._written:
                    (stage / name).unlink(missing_ok=True)
            return False
        self._stage = None  # it holds the old result now
        self._created = [p for p in self._created if p != self.folder]
        fsync_dir(self.folder.parent)
        known = self._ours | replaced | {MANIFEST_NAME}
        for name in listdir(stage):
            old = stage / name
            if name in known and not old.is_dir():
                old.unlink(missing_ok=True)
            elif not os.path.lexists(self.folder / name):
                old.replace(self.folder / name)
        with contextlib.suppress(OSError):
            stage.rmdir()
        return True

    def _abort(self) -> None:
        if self._stage is not None and not self._committed:
            remove_tree(self._stage)
        self._stage = None
        self._remove_created()

    def _remove_created(self) -> None:
        remove_dirs(self._created)
        self._created = []

    def _release(self) -> None:
        for fd in self._locks:
            with contextlib.suppress(OSError):
                os.close(fd)
        self._locks = []


# -- the manifest --------------------------------------------------------------------


def _read_manifest(folder: Path) -> dict[str, _Entry]:
    """The files an earlier run wrote, from the folder's manifest.

    None if there is none or it cannot be read: then every file is somebody else's.
    """
    p = folder / MANIFEST_NAME
    try:
        if not p.is_file() or p.stat().st_size > 1 << 20:
            return {}
        doc = json.loads(p.read_text(encoding="utf-8"))
        files = doc["files"] if doc.get("format") == MANIFEST_FORMAT else {}
        return {
            str(name): _Entry(
                int(e["bytes"]), str(e["sha256"]), int(e["mtime_ns"]), int(e["inode"])
            )
            for name, e in files.items()
            if _plain_name(str(name))
        }
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError):
        logger.warning("%s: unreadable; the files beside it are taken as not hallsnap's", p)
        return {}


def _write_manifest(stage: Path, entries: dict[str, _Entry]) -> None:
    doc = {
        "format": MANIFEST_FORMAT,
        "note": "the files hallsnap wrote here; it replaces or removes only these",
        "files": {name: e.as_dict() for name, e in sorted(entries.items())},
    }
    target = stage / MANIFEST_NAME
    target.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    _flush(target)


def _matches(p: Path, entry: _Entry) -> bool:
    """Whether ``p`` is still the file the manifest describes (by content)."""
    try:
        st = p.lstat()
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode) or st.st_size != entry.size:
        return False
    if (st.st_mtime_ns, st.st_ino) == (entry.mtime_ns, entry.inode):
        return True
    try:
        return _sha256(p) == entry.sha256
    except OSError:
        return False


def _sha256(p: Path) -> str:
    digest = hashlib.sha256()
    with p.open("rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _flush(p: Path) -> _Entry:
    """Flush a staged file to disk and describe it for the manifest."""
    digest = hashlib.sha256()
    fd = os.open(p, os.O_RDONLY)
    try:
        while chunk := os.read(fd, _CHUNK):
            digest.update(chunk)
        os.fsync(fd)
        st = os.fstat(fd)
    finally:
        os.close(fd)
    return _Entry(st.st_size, digest.hexdigest(), st.st_mtime_ns, st.st_ino)


# -- commit records: renames one by one, finished by the next run if killed ---------------


def _commit(stage: Path, folder: Path, move: list[str], remove: list[str]) -> None:
    record = {"folder": str(folder), "move": move, "remove": remove}
    tmp = stage / f"{COMMIT_NAME}{TEMP_MARK}"
    tmp.write_text(json.dumps(record), encoding="utf-8")
    _flush(tmp)
    tmp.replace(stage / COMMIT_NAME)
    fsync_dir(stage)
    _roll_forward(stage, folder, record)


def _roll_forward(stage: Path, folder: Path, record: dict[str, Any]) -> None:
    for name in record["move"]:
        source = stage / name
        if source.exists():
            source.replace(folder / name)
    for name in record["remove"]:
        (folder / name).unlink(missing_ok=True)
    fsync_dir(folder)
    remove_tree(stage)


def _recover(folder: Path) -> None:
    """Finish or drop what runs killed in this folder left: its staging folders."""
    stages = [folder / n for n in listdir(folder) if n.startswith(STAGE_MARK)]
    mark = f".{folder.name}{STAGE_MARK}"
    stages += [folder.parent / n for n in listdir(folder.parent) if n.startswith(mark)]
    for stage in stages:
        try:
            fd = open_dir(stage)
        except InputFileError:
            continue
        try:
            if not try_lock(fd):
                continue  # a live run's
            record = _commit_record(stage, folder)
            if record is not None:
                logger.warning("%s: finishing a run that was stopped while publishing", folder)
                _roll_forward(stage, folder, record)
            else:
                remove_tree(stage)
        finally:
            os.close(fd)


def _commit_record(stage: Path, folder: Path) -> dict[str, Any] | None:
    try:
        record = json.loads((stage / COMMIT_NAME).read_text(encoding="utf-8"))
        names = [n for n in (*record["move"], *record["remove"]) if n != MANIFEST_NAME]
        if record["folder"] != str(folder) or not all(_plain_name(n) for n in names):
            return None
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return dict(record)


# -- names and places --------------------------------------------------------------


def _absolute(p: Path) -> Path:
    try:
        return p.resolve()
    except (OSError, RuntimeError) as err:
        raise InputFileError(f"{p}: cannot use as the output directory: {err}") from err


def _check_name(name: str) -> None:
    if not _plain_name(name):
        raise ValueError(f"output name {name!r}: expected a plain file name")


def _plain_name(name: str) -> bool:
    return (
        bool(name)
        and name not in (".", "..", MANIFEST_NAME)
        and "/" not in name
        and "\0" not in name
        and os.sep not in name
    )


def _output_name_of(p: Path, folder: Path) -> str | None:
    """The name ``p`` has in ``folder``, if it is a file there."""
    try:
        if p.resolve().parent == folder:
            return p.resolve().name
    except (OSError, RuntimeError):
        return None
    return None


def _can_exchange(folder: Path) -> bool:
    """Whether the output folder may be swapped for a new one as a whole.

    Not a mount point, nor the working directory or one of its parents (a shell in it
    would be left in the old folder), and only where the exchange exists.
    """
    if not exchange_available():
        return False
    try:
        cwd = Path.cwd().resolve()
        return not os.path.ismount(folder) and folder not in (cwd, *cwd.parents)
    except OSError:
        return False
