from __future__ import annotations

import os
import shutil
import subprocess
import sys
import webbrowser
from pathlib import Path

import pytest

from hallsnap.cli import main

pytest.importorskip("plotly")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("view") / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    return out


@pytest.fixture
def opened(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The pages the command asked a browser to open (none is started)."""
    pages: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url: pages.append(url) or True)
    return pages


def test_view_prints_the_page_and_opens_it_where_there_is_a_screen(
    run_folder: Path,
    opened: list[str],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    assert main(["view", str(run_folder)]) == 0
    page = (run_folder / "report.html").resolve()
    assert capsys.readouterr().out == f"{page}\n"
    assert opened == [page.as_uri()]


def test_without_a_screen_view_prints_and_returns(
    run_folder: Path,
    opened: list[str],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["view", str(run_folder / "report.html")]) == 0
    printed = capsys.readouterr()
    assert printed.out == f"{(run_folder / 'report.html').resolve()}\n"
    assert printed.err == "warning: no screen to show a browser on: open the file above in one\n"
    assert opened == []


def test_no_open_opens_nothing_even_with_a_screen(
    run_folder: Path, opened: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    assert main(["view", str(run_folder), "--no-open"]) == 0
    assert opened == []


def test_a_browser_that_cannot_be_found_is_a_warning(
    run_folder: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(webbrowser, "open", lambda url: False)
    assert main(["view", str(run_folder)]) == 0
    assert capsys.readouterr().err == "warning: no browser found: open the file above in one\n"


def test_a_run_without_a_page_gets_one_from_its_files(
    run_folder: Path, tmp_path: Path, opened: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plain"
    shutil.copytree(run_folder, out, ignore=shutil.ignore_patterns("report.html"))
    assert main(["view", str(out), "--no-open"]) == 0
    printed = capsys.readouterr()
    assert printed.err == f"made {out / 'report.html'} from the run's files\n"
    html = (out / "report.html").read_text(encoding="utf-8")
    assert '"snapped path"' in html
    assert '"dead reckoning"' not in html  # no output file holds it


def test_a_page_to_make_without_plotly_says_which_extra_it_needs(
    run_folder: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "plain"
    shutil.copytree(run_folder, out, ignore=shutil.ignore_patterns("report.html"))
    for name in ("plotly", "plotly.io", "plotly.graph_objects", "plotly.subplots"):
        monkeypatch.setitem(sys.modules, name, None)  # as if it were not installed
    assert main(["view", str(out), "--no-open"]) == 2
    assert capsys.readouterr().err == (
        "error: report.html needs plotly: pip install 'hallsnap[plot]'\n"
    )
    assert not (out / "report.html").exists()


def test_view_of_a_folder_that_is_not_there_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["view", str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err == (
        f"error: {tmp_path / 'nothing'}: expected the output folder of hallsnap snap\n"
    )


def test_view_of_a_folder_without_a_run_says_what_is_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["view", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        f"error: {tmp_path / 'summary.json'}: summary file not found\n"
    )


def test_view_does_not_hang_without_a_screen(run_folder: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        [sys.executable, "-m", "hallsnap", "view", str(run_folder)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0
    assert done.stdout.strip().endswith("report.html")
