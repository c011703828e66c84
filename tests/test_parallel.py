from __future__ import annotations

import pytest

from hallsnap.errors import MissingExtraError
from hallsnap.parallel import Inline, completed, core_count, dask_client, process_pool


def _square(x: int) -> int:
    return x * x


def test_completed_gives_every_index_once_on_any_executor() -> None:
    with Inline() as here, process_pool(2) as pool:
        for executor in (here, pool):
            found = {k: f.result() for k, f in completed(executor, _square, range(7))}
            assert found == {k: k * k for k in range(7)}


def test_inline_keeps_a_jobs_exception_in_its_future() -> None:
    ((k, future),) = completed(Inline(), _square, ["x"])
    assert k == 0
    with pytest.raises(TypeError):
        future.result()


def test_core_count_is_positive() -> None:
    assert core_count() >= 1


def test_dask_client_names_the_extra_when_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name: None if name == "distributed" else real(name)
    )
    with pytest.raises(MissingExtraError, match=r"pip install 'hallsnap\[dask\]'"):
        dask_client(None, workers=1)
