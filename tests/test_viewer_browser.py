"""The viewer in a real browser: headless Chromium (Debian's), driven by Playwright.

``.ci/run`` installs Chromium with apt-get; without it (and outside CI) these tests are
skipped.  Playwright's own browser downloads are never used.
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hallsnap.cli import main

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
PATH_GREEN = np.array([0x2C, 0xA0, 0x2C])


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).is_file():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM}: no Chromium; .ci/run installs it (apt-get install chromium)")
        pytest.skip("no Chromium (apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A snap of the bundled log, with readings and three alternatives: its report.html."""
    out = tmp_path_factory.mktemp("browser") / "run"
    data = resources.files("hallsnap") / "data"
    with resources.as_file(data) as folder:
        argv = [
            "snap",
            str(folder / "office.json"),
            str(folder / "demo_odometry.csv"),
            "--start",
            "R0C0",
            "--heading",
            "0",
            "--readings",
            str(folder / "demo_readings.csv"),
            "--value",
            "temperature_c",
            "--units",
            "degC",
            "--alternatives",
            "3",
            "--out",
            str(out),
        ]
        assert main(argv) == 0
    return out / "report.html"


@pytest.fixture
def page(browser: Any, report: Path) -> Iterator[Any]:
    """The report loaded, every request outside the file refused and recorded."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    outside: list[str] = []
    errors: list[str] = []
    page.on("pageerror", lambda err: errors.append(str(err)))

    def refuse(route: Any) -> None:
        if route.request.url.startswith("file://"):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", refuse)
    page.goto(report.as_uri())
    page.wait_for_selector(".js-plotly-plot .scatterlayer .trace")
    yield page
    assert outside == []  # works offline: nothing fetched from anywhere
    assert errors == []
    page.close()


def _trace_group(page: Any, name: str) -> Any:
    """The SVG group of the visible trace called ``name``."""
    uid = page.evaluate(
        "name => document.querySelector('.js-plotly-plot')._fullData"
        ".find(t => t.name === name).uid",
        name,
    )
    return page.locator(f".scatterlayer .trace{uid}")


def _centre(box: dict[str, float]) -> tuple[float, float]:
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def test_the_page_draws_the_map_the_dead_reckoning_and_the_path(page: Any) -> None:
    plot = page.locator(".js-plotly-plot .subplot.xy").first.bounding_box()
    hallways = _trace_group(page, "hallways").locator("path.js-line")
    assert hallways.count() == 56  # the office's hallways, one piece each
    for name in ("dead reckoning", "snapped path"):
        line = _trace_group(page, name).locator("path.js-line")
        assert line.count() == 1
        assert len(line.get_attribute("d")) > 200  # many vertices, not an empty line
        box = line.bounding_box()
        assert box["width"] > plot["width"] / 3  # spread over the map, not a dot
    extent = _trace_group(page, "hallways").bounding_box()
    path = _trace_group(page, "snapped path").locator("path.js-line").bounding_box()
    assert path["x"] >= extent["x"] - 2
    assert path["x"] + path["width"] <= extent["x"] + extent["width"] + 2
    labels = page.evaluate(
        "() => Array.from(document.querySelectorAll('.scatterlayer .textpoint text'))"
        ".map(e => e.textContent)"
    )
    assert {"R0C0", "R3C8", "D4"} <= set(labels)


def test_the_slider_moves_the_device(page: Any) -> None:
    device = _trace_group(page, "device").locator("path.point")
    before = device.bounding_box()
    rail = page.locator(".slider-rail-rect").bounding_box()
    grip = page.locator(".slider-grip-rect").bounding_box()
    page.mouse.move(*_centre(grip))
    page.mouse.down()
    page.mouse.move(rail["x"] + 0.6 * rail["width"], grip["y"] + grip["height"] / 2, steps=8)
    page.mouse.up()
    page.wait_for_timeout(300)
    after = device.bounding_box()
    assert np.hypot(after["x"] - before["x"], after["y"] - before["y"]) > 20
    shown = page.locator(".slider-container .slider-label", has_text="time:").text_content()
    assert shown.startswith("time: ")
    assert 100 < float(shown.split()[1]) < 220  # 60 % of a 280 s log


def test_a_segment_tells_its_corrections_when_pointed_at(page: Any) -> None:
    marks = _trace_group(page, "segments").locator("path.point")
    page.mouse.move(*_centre(marks.nth(3).bounding_box()))
    label = page.locator(".hoverlayer .hovertext")
    label.wait_for()
    text = label.text_content()
    assert re.search(r"segment 3(?!\d)", text)
    assert re.search(r"motion( correction)? [+-]\d", text)
    assert re.search(r"rotation( correction)? [+-]\d", text)


def test_the_legend_shows_an_alternative_and_the_menu_another_column(page: Any) -> None:
    traces = page.locator(".scatterlayer .trace").count()
    page.locator(".legend .traces", has_text="alternative 2").locator(".legendtoggle").click()
    page.wait_for_function(
        "n => document.querySelectorAll('.scatterlayer .trace').length > n", arg=traces
    )
    assert page.locator(".scatterlayer .trace").count() == traces + 1
    assert page.locator(".colorbar .cbtitle").text_content() == "temperature_c (degC)"
    page.locator(".updatemenu-header-group", has_text="temperature_c").click()
    page.locator(".updatemenu-dropdown-button", has_text="humidity_pct").click()
    page.wait_for_timeout(300)
    assert page.locator(".colorbar .cbtitle").text_content() == "humidity_pct"


def test_a_screenshot_shows_the_path(page: Any, tmp_path: Path) -> None:
    import matplotlib.image

    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot))
    pixels = (matplotlib.image.imread(shot)[..., :3] * 255).round()
    green = np.all(np.abs(pixels - PATH_GREEN) < 30, axis=-1)
    assert green.sum() > 2000  # the snapped path's green, drawn
