"""Run one job in a forked process while the caller goes on (Linux), or right away elsewhere.

Used by the command line to draw ``report.png`` on the second core while the CSV and
GeoJSON files are written: drawing is Python-bound and would otherwise hold the GIL.  A
forked child sees the parent's data without copying or pickling it.

Examples
--------
>>> import pathlib, tempfile
>>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
>>> wait = start(target.write_text, "done")
>>> wait()
>>> target.read_text()
'done'
"""

from __future__ import annotations

import multiprocessing
import sys
import warnings
from collections.abc import Callable
from typing import Any

from hallsnap.errors import HallsnapError

__all__ = ["start"]


def start(job: Callable[..., Any], *args: Any) -> Callable[[], None]:
    """Start ``job(*args)``; return a function that waits for it and re-raises its failure.

    On Linux the job runs in a forked child; elsewhere (no safe fork) it runs before
    ``start`` returns.  A failure in the child comes back as a :class:`HallsnapError`
    with the child's message.
    """
    if not sys.platform.startswith("linux"):
        job(*args)
        return lambda: None
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(send, job, args), daemon=True)
    with warnings.catch_warnings():
        # the child only draws and writes one file; it takes no locks the parent holds
        warnings.filterwarnings("ignore", "This process .* is multi-threaded", DeprecationWarning)
        child.start()
    send.close()

    def wait() -> None:
        message = receive.recv() if receive.poll(None) else "the worker died"
        child.join()
        receive.close()
        if message is not None or child.exitcode != 0:
            raise HallsnapError(str(message or f"the worker exited with {child.exitcode}"))

    return wait


def _child(send: Any, job: Callable[..., Any], args: tuple[Any, ...]) -> None:
    try:
        job(*args)
    except Exception as err:  # noqa: BLE001 - every failure goes back to the parent
        send.send(f"{type(err).__name__}: {err}")
    else:
        send.send(None)
    finally:
        send.close()
