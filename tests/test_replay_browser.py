"""replay.html opened in headless Chromium (Debian's package) through Playwright.

Checks: no console errors or page errors, no network request besides the file itself,
the expected obstacle and vehicle traces, the slider (dragged with the mouse and driven
through Plotly.animate) moves the vehicles, and a screenshot that is not blank.

Chromium missing: the tests FAIL when CI is set (CI must have it: .ci/run installs it) and
skip otherwise. Playwright never downloads a browser here: it launches /usr/bin/chromium.
"""
from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from _viz_helpers import synthetic_run
from gyroavoid.visualization.replay import MAX_FRAMES, save_replay

CHROMIUM = os.environ.get("GYROAVOID_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update"]
VIEWPORT = {"width": 1280, "height": 760}


def _need_browser():
    problems = []
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        problems.append(f"{CHROMIUM} not found (apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        problems.append("the playwright package is not installed (pip install playwright; "
                        "no 'playwright install' needed)")
    if problems:
        msg = "headless Chromium tests cannot run: " + "; ".join(problems)
        if os.environ.get("CI"):
            pytest.fail(msg, pytrace=False)
        pytest.skip(msg)


@pytest.fixture(scope="module")
def replay_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    return save_replay(synthetic_run(duration=6.0, n_vehicles=2), d / "replay.html")


@pytest.fixture(scope="module")
def browser():
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture()
def page(browser, replay_file):
    ctx = browser.new_context(viewport=VIEWPORT)
    pg = ctx.new_page()
    pg.problems = []
    pg.requests = []
    pg.on("console", lambda m: pg.problems.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
    pg.on("pageerror", lambda e: pg.problems.append(f"pageerror: {e}"))
    pg.on("requestfailed", lambda r: pg.problems.append(f"request failed: {r.url}"))
    pg.on("request", lambda r: pg.requests.append(r.url))
    # nothing may leave the machine: any http(s)/ws request is aborted (and then fails the test)
    ctx.route("http://**/*", lambda route: route.abort())
    ctx.route("https://**/*", lambda route: route.abort())
    pg.goto(replay_file.as_uri(), wait_until="load")
    pg.wait_for_selector("#replay[data-ready='1']", timeout=60_000)
    yield pg
    ctx.close()


def _roles(pg):
    return pg.evaluate("document.getElementById('replay').data.map(d => d.meta && d.meta.role)")


def _vehicle_coords(pg):
    xs = pg.evaluate("""document.getElementById('replay').data
        .filter(d => d.meta.role === 'vehicle').map(d => [Array.from(d.x), Array.from(d.y), Array.from(d.z)])""")
    return [np.array(v, dtype=float) for v in xs]


def test_html_is_self_contained(replay_file):
    text = replay_file.read_text()
    assert text.startswith("<!DOCTYPE html>")
    import re
    tags = re.findall(r"<script\b[^>]*>", text)
    assert tags and not [t for t in tags if "src" in t], tags   # everything inline
    assert not re.findall(r"<link\b[^>]*href", text)
    assert text.count("\"name\":\"f") >= 2
    size = replay_file.stat().st_size
    assert size < 12e6, size


def _settle(page):
    """Wait until the page is idle: no network activity and two animation frames drawn (no fixed sleep)."""
    page.wait_for_load_state("networkidle")
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def test_loads_without_errors_or_network(page, replay_file):
    _settle(page)
    assert page.problems == []
    assert page.requests == [replay_file.as_uri()]
    bad = [u for u in page.requests if not u.startswith("file://")]
    assert not bad


def test_scene_traces(page):
    roles = _roles(page)
    assert roles.count("obstacle") == 3
    assert roles.count("vehicle") == 2 and roles.count("trail") == 2
    assert roles.count("clearance") == 2
    names = page.evaluate("""document.getElementById('replay').data
        .filter(d => d.meta.role === 'vehicle').map(d => d.meta.name)""")
    assert names == ["v0", "v1"]
    full = page.evaluate("document.getElementById('replay')._fullData.filter(d => d.type === 'mesh3d').length")
    assert full == 5
    n_frames = page.evaluate("document.getElementById('replay')._transitionData._frames.length")
    assert 2 <= n_frames <= MAX_FRAMES
    assert page.evaluate("document.getElementById('replay')._fullLayout.sliders[0].steps.length") == n_frames


def test_animate_to_a_frame_moves_the_vehicles(page):
    before = _vehicle_coords(page)
    page.evaluate("""Plotly.animate('replay', ['f150'],
        {mode: 'immediate', frame: {duration: 0, redraw: true}, transition: {duration: 0}})""")
    page.wait_for_function("document.getElementById('replay')._fullLayout.sliders[0].active === 150")
    after = _vehicle_coords(page)
    for b, a in zip(before, after):
        assert a.shape == b.shape
        assert np.abs(a - b).max() > 1.0                 # moved by metres
    # the late obstacle became opaque and the cursor followed
    opac = page.evaluate("""document.getElementById('replay').data
        .filter(d => d.meta.role === 'obstacle').map(d => d.opacity)""")
    assert opac[2] == 0.5
    cursor_x = page.evaluate("document.getElementById('replay').data.filter(d => d.meta.role === 'cursor')[0].x[0]")
    assert cursor_x > 4.0
    assert page.problems == []


def test_dragging_the_slider_moves_the_vehicles(page):
    before = _vehicle_coords(page)
    rail = page.locator(".slider-rail-rect").first
    box = rail.bounding_box()
    assert box is not None and box["width"] > 100
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 2, y)
    page.mouse.down()
    page.mouse.move(box["x"] + 0.5 * box["width"], y, steps=5)
    page.mouse.move(box["x"] + 0.7 * box["width"], y, steps=5)
    page.mouse.up()
    page.wait_for_function("document.getElementById('replay')._fullLayout.sliders[0].active > 100")
    active = page.evaluate("document.getElementById('replay')._fullLayout.sliders[0].active")
    _settle(page)
    after = _vehicle_coords(page)
    assert 110 <= active <= 170
    assert all(np.abs(a - b).max() > 1.0 for a, b in zip(after, before))
    label = page.locator(".slider-container text.slider-label").first.text_content()
    assert label.startswith("t = ") and label.endswith(" s"), label
    assert page.problems == []


def test_play_button_advances(page):
    page.get_by_text("▶ play").first.click()
    page.wait_for_function("document.getElementById('replay')._fullLayout.sliders[0].active > 3", timeout=20_000)
    page.get_by_text("❚❚ pause").first.click()
    assert page.problems == []


def test_screenshot(page, tmp_path):
    from PIL import Image

    _settle(page)
    png = page.screenshot(full_page=False)
    (tmp_path / "replay.png").write_bytes(png)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert img.shape == (VIEWPORT["height"], VIEWPORT["width"], 3)
    assert img.std() > 10
    colours = np.unique((img[::3, ::3] // 16).reshape(-1, 3), axis=0)
    assert len(colours) > 40                            # shaded meshes, lines, text: not blank
    # the 3-D scene (left two thirds) is drawn, not only the 2-D plots
    left = img[100:650, 50:800]
    assert (np.abs(left.astype(int) - 255).sum(axis=2) > 60).mean() > 0.05
