"""Run one function over many jobs: in this process, on a process pool, or on a Dask cluster.

Anything with ``submit(fn, *args)`` returning a future with ``result()`` and
``add_done_callback(callback)`` will do as an executor: a
:class:`concurrent.futures.ProcessPoolExecutor`, a Dask ``distributed.Client``, or
:class:`Inline` (each job run right away, in this thread).  :func:`completed` hands the
futures back as they finish, whichever executor ran them, so that a caller can count
progress and keep the results in order.

Examples
--------
>>> with Inline() as executor:
...     done = list(completed(executor, abs, [-2, 3, -1]))
>>> sorted((k, f.result()) for k, f in done)
[(0, 2), (1, 3), (2, 1)]
"""

from __future__ import annotations

import functools
import importlib.util
import multiprocessing
import os
import queue
import sys
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from types import TracebackType
from typing import Any, Protocol

from hallsnap.errors import MissingExtraError

__all__ = [
    "Executor",
    "FutureLike",
    "Inline",
    "completed",
    "core_count",
    "dask_client",
    "process_pool",
]


class FutureLike(Protocol):
    """What :func:`completed` needs of a future: its result, and a call when it is done."""

    def result(self) -> Any:
        """The job's return value (or raise its exception)."""

    def add_done_callback(self, fn: Callable[[Any], object], /) -> None:
        """Call ``fn(future)`` when the job is done."""


class Executor(Protocol):
    """What :func:`completed` needs of an executor: ``submit``."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> FutureLike:
        """Start ``fn(*args)``; a future for its result."""


class Inline:
    """An executor that runs each job at once, in the calling thread.

    For one worker: no process to start, nothing to pickle, and a debugger or a
    traceback sees the job itself.
    """

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> Future[Any]:
        """Run ``fn(*args)`` now; a finished future holding its result or exception."""
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args))
        except Exception as err:  # noqa: BLE001 - it is the future's, as in any executor
            future.set_exception(err)
        return future

    def __enter__(self) -> Inline:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        return None


def completed(
    executor: Executor, fn: Callable[[Any], Any], jobs: Iterable[Any]
) -> Iterator[tuple[int, FutureLike]]:
    """Submit ``fn(job)`` for every job; yield ``(index, future)`` as each finishes.

    Works with any executor of this module's kind: the futures report to a queue, so
    neither :func:`concurrent.futures.as_completed` nor Dask's own is needed.
    """
    done: queue.SimpleQueue[int] = queue.SimpleQueue()
    futures = []
    for k, job in enumerate(jobs):
        future = executor.submit(fn, job)
        future.add_done_callback(functools.partial(_report, done, k))
        futures.append(future)
    for _ in futures:
        k = done.get()
        yield k, futures[k]


def _report(done: queue.SimpleQueue[int], k: int, _future: object) -> None:
    done.put(k)


def core_count() -> int:
    """The cores this process may run on (its CPU affinity where the system tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes.

    Forked on Linux, so that they start at once with everything this process has
    imported and read.
    """
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(method))


def dask_client(scheduler: str | None, *, workers: int) -> Any:
    """A Dask ``distributed.Client`` of the cluster at ``scheduler``, or of a new one here.

    ``scheduler`` is the address of a running cluster's scheduler (``tcp://HOST:PORT``);
    with ``None``, a cluster of ``workers`` processes is started on this machine, and
    closed with the client.

    Its workers need hallsnap installed and the logs' files at the same paths.

    Raises
    ------
    MissingExtraError
        Without Dask distributed installed (``pip install 'hallsnap[dask]'``).
    """
    if importlib.util.find_spec("distributed") is None:
        raise MissingExtraError(
            "a Dask cluster needs Dask distributed: pip install 'hallsnap[dask]'"
        )
    from distributed import Client

    if scheduler is not None:
        return Client(scheduler)  # type: ignore[no-untyped-call]
    # a cluster the client starts is closed with it
    return Client(  # type: ignore[no-untyped-call]
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
