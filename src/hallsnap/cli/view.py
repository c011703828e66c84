"""``hallsnap view OUT_DIR``: open a run's ``report.html`` in the browser.

The path is printed first, so that it can be opened by hand.  A folder whose snap wrote
no viewer (``--no-plot``, or plotly missing then) gets its ``report.html`` made now from
the files there (:func:`hallsnap.view_run.read_run`; without the dead reckoning, which
no output file holds).  The browser is only asked for where there is a screen to show
it on (macOS, Windows, or ``DISPLAY``/``WAYLAND_DISPLAY`` set) and not with
``--no-open``: on a headless machine, or in CI, it prints and returns.
"""

from __future__ import annotations

import argparse
import os
import sys
import webbrowser
from pathlib import Path
from typing import Any

from hallsnap.cli.common import warn
from hallsnap.errors import InputFileError
from hallsnap.io.atomic import OutputSet

__all__ = ["add_view_command", "run_view"]


def add_view_command(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``view`` to the subparsers ``sub``."""
    view = sub.add_parser(
        "view", parents=[common], help="open a run's interactive report.html in the browser"
    )
    view.add_argument(
        "run", type=Path, help="the output folder of hallsnap snap (or its report.html)"
    )
    view.add_argument(
        "--no-open",
        action="store_true",
        help="print the page's path (making the page if missing) but open no browser",
    )


def run_view(args: argparse.Namespace) -> int:
    """Print the report's path, make it if missing, and open it where there is a screen."""
    folder = args.run.parent if args.run.suffix == ".html" else args.run
    page = folder / "report.html"
    if not folder.is_dir():
        raise InputFileError(f"{folder}: expected the output folder of hallsnap snap")
    if not page.is_file():
        _make_page(folder)
    print(page.resolve())
    if args.no_open:
        return 0
    if not _has_screen():
        warn("no screen to show a browser on: open the file above in one")
        return 0
    if not webbrowser.open(page.resolve().as_uri()):
        warn("no browser found: open the file above in one")
    return 0


def _make_page(folder: Path) -> None:
    """Make ``report.html`` from the run's files, saying so."""
    from hallsnap.view_run import read_run
    from hallsnap.viewer import write_report_html

    run = read_run(folder)
    with OutputSet(folder) as files:
        write_report_html(files.path("report.html"), run)
    print(f"made {folder / 'report.html'} from the run's files", file=sys.stderr)


def _has_screen() -> bool:
    """Whether a browser window can be shown: a desktop system, or a display to use."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
