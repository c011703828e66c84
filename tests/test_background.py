from __future__ import annotations

from pathlib import Path

import pytest

from hallsnap import background


def fail(message: str) -> None:
    raise ValueError(message)


def test_a_job_runs_and_its_file_is_there(tmp_path: Path) -> None:
    target = tmp_path / "x.txt"
    background.start(target.write_text, "hello").wait()
    assert target.read_text() == "hello"


def test_a_failing_job_raises_in_the_parent() -> None:
    job = background.start(fail, "no ink")
    with pytest.raises(background.WorkerError, match="ValueError: no ink"):
        job.wait()


def test_a_cancelled_job_leaves_nothing(tmp_path: Path) -> None:
    import time

    target = tmp_path / "late.txt"

    def slow() -> None:
        time.sleep(0.5)
        target.write_text("too late")

    job = background.start(slow)
    job.cancel()
    time.sleep(0.8)
    assert not target.exists()
