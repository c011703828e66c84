from __future__ import annotations

import threading
import time

import pytest

from hallsnap.deadline import call_within
from hallsnap.errors import TimeLimitError


def _spin(seconds: float) -> str:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass
    return "done"


def test_a_call_within_its_limit_returns_its_value() -> None:
    assert call_within(5.0, _spin, 0.01) == "done"
    assert call_within(None, _spin, 0.01) == "done"


def test_a_call_past_its_limit_is_stopped() -> None:
    t0 = time.monotonic()
    with pytest.raises(TimeLimitError, match=r"time limit of 0\.2 s"):
        call_within(0.2, _spin, 30)
    assert time.monotonic() - t0 < 5


def test_the_calls_own_errors_pass_through() -> None:
    with pytest.raises(ZeroDivisionError):
        call_within(5.0, lambda: 1 / 0)


def test_cleanup_runs_when_stopped() -> None:
    cleaned = []

    def work() -> None:
        try:
            _spin(30)
        finally:
            cleaned.append(True)

    with pytest.raises(TimeLimitError):
        call_within(0.1, work)
    assert cleaned == [True]


def test_except_exception_in_the_call_does_not_swallow_the_stop() -> None:
    def stubborn() -> str:
        try:
            _spin(30)
        except Exception:  # noqa: BLE001 - what a careless call does
            return "swallowed"
        return "finished"

    with pytest.raises(TimeLimitError):
        call_within(0.1, stubborn)


def test_it_stops_a_call_in_another_thread_only() -> None:
    found: list[BaseException] = []

    def worker() -> None:
        try:
            call_within(0.1, _spin, 30)
        except TimeLimitError as err:
            found.append(err)

    thread = threading.Thread(target=worker)
    thread.start()
    assert _spin(0.3) == "done"  # the main thread is not disturbed
    thread.join(10)
    assert len(found) == 1


def test_no_stop_arrives_after_the_call_returned() -> None:
    for _ in range(5):
        assert call_within(0.05, _spin, 0.0) == "done"
    assert _spin(0.3) == "done"  # a timer left armed would raise here
