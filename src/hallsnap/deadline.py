"""Stop a call that runs past its time limit, in whichever thread it runs.

:func:`call_within` starts a timer; when it expires, an exception is raised *in the thread
running the call* (CPython's ``PyThreadState_SetAsyncExc``), at its next Python
instruction.  So the call unwinds as from any error: ``with`` blocks close, an
:class:`~hallsnap.io.atomic.OutputSet` removes its temporaries, and nothing half-written
is left.  This works in a process pool's workers and in a Dask worker's threads alike,
where a signal could only reach the main thread.  The limit is checked between Python
instructions: a single long call into compiled code is stopped when it returns.

Examples
--------
>>> call_within(1.0, sum, [1, 2, 3])
6
>>> def forever():
...     while True:
...         pass
>>> call_within(0.05, forever)
Traceback (most recent call last):
...
hallsnap.errors.TimeLimitError: ran past its time limit of 0.05 s; stopped
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from hallsnap.errors import TimeLimitError

__all__ = ["call_within"]

T = TypeVar("T")


class _Overtime(BaseException):
    """Raised into the running thread.

    A BaseException, so that an ``except Exception`` in the call does not swallow it.
    """


class _Alarm:
    """A timer that raises :class:`_Overtime` in one thread, unless disarmed first."""

    def __init__(self, thread_id: int, seconds: float) -> None:
        self._thread_id = thread_id
        self._lock = threading.Lock()
        self._armed = True
        self._timer = threading.Timer(seconds, self._fire)
        self._timer.daemon = True
        self._timer.start()

    def _fire(self) -> None:
        with self._lock:
            if self._armed:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(
                    ctypes.c_ulong(self._thread_id), ctypes.py_object(_Overtime)
                )

    def disarm(self) -> None:
        """No exception after this returns (one already raised is the caller's)."""
        with self._lock:
            self._armed = False
        self._timer.cancel()


_MISSING: Any = object()


def call_within(seconds: float | None, fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)``, stopped if it runs longer than ``seconds`` (``None``: no limit).

    Raises
    ------
    TimeLimitError
        If the call was stopped.  Whatever it raised itself passes through.
    """
    if seconds is None:
        return fn(*args)
    result = _MISSING
    try:
        alarm = _Alarm(threading.get_ident(), seconds)
        try:
            result = fn(*args)
        finally:
            alarm.disarm()
    except _Overtime:
        if result is _MISSING:  # else it came just after the call had returned
            raise TimeLimitError(f"ran past its time limit of {seconds:g} s; stopped") from None
    return result  # type: ignore[no-any-return]
