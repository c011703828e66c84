"""Rebuild docs/img/demo-report-html.png: the demo's report.html in headless Chromium.

Runs ``hallsnap demo`` into a temporary folder, opens its ``report.html`` in Debian's
Chromium (``apt-get install chromium``) through Playwright, moves the time slider to
40 % of the log, points at a segment, and saves the screenshot.

    python scripts/screenshot_viewer.py
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

from hallsnap.cli import main

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "img" / "demo-report-html.png"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def main_() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["demo", "--out", tmp]) == 0
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=FLAGS)
            page = browser.new_page(viewport={"width": 1300, "height": 900})
            page.goto((Path(tmp) / "report.html").as_uri())
            page.wait_for_selector(".js-plotly-plot .scatterlayer .trace")
            rail = page.locator(".slider-rail-rect").bounding_box()
            grip = page.locator(".slider-grip-rect").bounding_box()
            y = grip["y"] + grip["height"] / 2
            page.mouse.move(grip["x"] + grip["width"] / 2, y)
            page.mouse.down()
            page.mouse.move(rail["x"] + 0.4 * rail["width"], y, steps=8)
            page.mouse.up()
            uid = page.evaluate(
                "() => document.querySelector('.js-plotly-plot')._fullData"
                ".find(t => t.name === 'segments').uid"
            )
            mark = page.locator(f".scatterlayer .trace{uid} path.point").nth(6).bounding_box()
            page.mouse.move(mark["x"] + mark["width"] / 2, mark["y"] + mark["height"] / 2)
            page.wait_for_timeout(500)
            page.screenshot(path=str(OUT))
            browser.close()
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main_())
