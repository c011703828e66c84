"""Run one job in a forked process while the caller goes on (Linux), or right away elsewhere.

Used by the command line to draw ``report.png`` on the second core while the CSV and
GeoJSON files are written: drawing is Python-bound and would otherwise hold the GIL.  A
forked child sees the parent's data without copying or pickling it.

Examples
--------
>>> import pathlib, tempfile
>>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
>>> job = start(target.write_text, "done")
>>> job.wait()
>>> target.read_text()
'done'
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["Job", "WorkerError", "start"]


class WorkerError(RuntimeError):
    """The job failed in the worker: a bug, not bad input (the CLI exits 1)."""


class Job:
    """A job started by :func:`start`: wait for it, or cancel it."""

    def __init__(self, child: Any = None, receive: Any = None) -> None:
        self._child = child
        self._receive = receive

    def wait(self) -> None:
        """Wait for the job; raise :class:`WorkerError` with its message if it failed."""
        if self._child is None:
            return
        message = self._receive.recv() if self._receive.poll(None) else "the worker died"
        self._finish()
        if message is not None:
            raise WorkerError(str(message))

    def cancel(self) -> None:
        """Stop the job (if it still runs) and wait until it has."""
        if self._child is None:
            return
        self._child.terminate()
        self._finish()

    def _finish(self) -> None:
        self._child.join()
        self._receive.close()
        self._child = None


def start(job: Callable[..., Any], *args: Any) -> Job:
    """Start ``job(*args)`` in a forked child (Linux); elsewhere run it now.

    In a daemonic process (a Dask worker, which multiprocessing lets have no children)
    it runs now too.

    A failure in the child comes back from :meth:`Job.wait` as a :class:`WorkerError`
    carrying the child's message.
    """
    if not sys.platform.startswith("linux") or multiprocessing.current_process().daemon:
        job(*args)  # a daemonic process (a Dask worker) may not have children
        return Job()
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(send, os.getpid(), job, args), daemon=True)
    with warnings.catch_warnings():
        # The child only draws and writes one file.  The parent's other threads are
        # numpy's idle BLAS workers, which hold no lock the child needs.
        warnings.filterwarnings("ignore", "This process .* is multi-threaded", DeprecationWarning)
        child.start()
    send.close()
    return Job(child, receive)


PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent dies


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when ``parent`` dies (Linux)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not glibc or musl
        return
    if os.getppid() != parent:  # it died before the request was made
        os._exit(1)


def _child(send: Any, parent: int, job: Callable[..., Any], args: tuple[Any, ...]) -> None:
    _die_with_parent(parent)
    try:
        job(*args)
    except Exception as err:  # noqa: BLE001 - every failure goes back to the parent
        send.send(f"{type(err).__name__}: {err}")
    else:
        send.send(None)
    finally:
        send.close()
