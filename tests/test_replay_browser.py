"""replay.html opened in headless Chromium (Debian's package) through Playwright.

Checks: no console errors or page errors, no network request besides the file itself,
the expected obstacle and vehicle traces, the slider (dragged with the mouse and driven
through Plotly.animate) moves the vehicles, the axis titles as written and inside the page,
the whole scene in view at load (a wide scene and the built-in quadrotor-popup too), every
caption inside the page, the legend clear of the 3-D scene and of
the plots, the body axes following the recorded attitude, and screenshots (kept in
tests/output/, git-ignored) that are not blank.

Chromium missing: the tests FAIL when CI is set (CI must have it: .ci/run installs it) and
skip otherwise. Playwright never downloads a browser here: it launches /usr/bin/chromium.
"""
from __future__ import annotations

import base64
import dataclasses
import gzip
import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from _viz_helpers import synthetic_run
from gyroavoid.simulation import Goal
from gyroavoid.visualization.glyphs import vehicle_glyph
from gyroavoid.visualization.figure import _scene
from gyroavoid.visualization.replay import MAX_FRAMES, SCENE_FILL, _nearest, save_replay

OUTPUT = Path(__file__).resolve().parent / "output"     # screenshots (git-ignored test artefacts)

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


RUN = synthetic_run(duration=6.0, n_vehicles=2)


def _wide_run():
    """One quadrotor over 40 m of x (a wide scene: the camera must still show all of it)."""
    r = synthetic_run(duration=6.0, n_vehicles=2)
    pos = r.position[:, 1:].copy()
    pos[..., 0] *= 6.5
    quad = dataclasses.replace(r.scenario.vehicles[1], goal=Goal(pos[-1, 0], None), position=pos[0, 0])
    sc = dataclasses.replace(r.scenario, vehicles=[quad], name="wide scene")
    return dataclasses.replace(r, scenario=sc, position=pos, velocity=r.velocity[:, 1:], rotation=r.rotation[:, 1:],
                               angular_velocity=r.angular_velocity[:, 1:], clearance=r.clearance[:, 1:],
                               controls=r.controls[:, 1:, :4], force=r.force[:, 1:], torque=r.torque[:, 1:],
                               avoidance_weight=r.avoidance_weight[:, 1:], lyapunov=r.lyapunov[:, 1:])


@pytest.fixture(scope="module")
def replay_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    return save_replay(RUN, d / "replay.html")


@pytest.fixture(scope="module")
def wide_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("wide")
    return save_replay(_wide_run(), d / "replay.html")


@pytest.fixture(scope="module")
def popup_file(tmp_path_factory):
    """A built-in scenario's page as `gyroavoid run` writes it: quadrotor-popup, where 0.2 cut the
    y title ("y [r") and let the legend cover the z ticks."""
    from gyroavoid.scenarios import load_builtin
    from gyroavoid.simulation import simulate

    d = tmp_path_factory.mktemp("popup")
    return save_replay(simulate(load_builtin("quadrotor-popup")), d / "replay.html")


def _payload(path: Path) -> dict:
    blob = re.search(r'id="run-gz">([^<]*)<', path.read_text()).group(1)
    return json.loads(gzip.decompress(base64.b64decode(blob)))


@pytest.fixture(scope="module")
def browser():
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


def _open(browser, path):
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
    pg.goto(path.as_uri(), wait_until="load")
    pg.wait_for_selector("#replay[data-ready='1']", timeout=60_000)
    return ctx, pg


@pytest.fixture()
def page(browser, replay_file):
    ctx, pg = _open(browser, replay_file)
    yield pg
    ctx.close()


@pytest.fixture(params=["synthetic", "wide", "quadrotor-popup"])
def any_page(request, browser, replay_file, wide_file, popup_file):
    ctx, pg = _open(browser, {"synthetic": replay_file, "wide": wide_file, "quadrotor-popup": popup_file}[request.param])
    pg.scene_name = request.param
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
    assert not re.findall(r"https?://(?!www\.w3\.org)", text.split('id="plotly-gz"')[0])
    spec = _payload(replay_file)
    assert 2 <= len(spec["frames"]) <= MAX_FRAMES
    size = replay_file.stat().st_size
    assert size < 3e6, size          # plotly.js and the run travel gzip-compressed


def _settle(page):
    """Wait until the page is idle: no network activity and two animation frames drawn (no fixed sleep)."""
    page.wait_for_load_state("networkidle")
    page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def test_loads_without_errors_or_network(page, replay_file):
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
    # the frame of the slider's step is drawn once the vehicle traces hold its coordinates
    page.wait_for_function(f"""(() => {{ const gd = document.getElementById('replay');
        const f = gd._transitionData._frames[{active}];
        const k = gd.data.findIndex(d => d.meta.role === 'vehicle');
        const j = f.traces.indexOf(k);
        return j >= 0 && gd.data[k].x[0] === f.data[j].x[0]; }})()""")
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


def _rect(pg, selector):
    return pg.evaluate(f"""(() => {{ const e = document.querySelector({json.dumps(selector)});
        if (!e) return null; const r = e.getBoundingClientRect();
        return [r.left, r.top, r.right, r.bottom]; }})()""")


def _plot_rects(pg):
    """Pixel rectangles [left, top, right, bottom] of the 3-D scene and of the 2-D plot areas."""
    return pg.evaluate("""(() => { const L = document.getElementById('replay')._fullLayout, s = L._size;
        const d = L.scene.domain;
        const out = {scene: [s.l + d.x[0] * s.w, s.t + (1 - d.y[1]) * s.h, s.l + d.x[1] * s.w,
                             s.t + (1 - d.y[0]) * s.h]};
        for (const [xa, ya] of [['xaxis', 'yaxis'], ['xaxis2', 'yaxis2']]) {
            const x = L[xa], y = L[ya];
            out[ya] = [x._offset, y._offset, x._offset + x._length, y._offset + y._length]; }
        return out; })()""")


def _overlap(a, b) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(w, 0.0) * max(h, 0.0)


def _inside(a, b, tol=0.5) -> bool:
    return a[0] >= b[0] - tol and a[1] >= b[1] - tol and a[2] <= b[2] + tol and a[3] <= b[3] + tol


def test_axis_titles_read_as_written_and_are_inside_the_page(any_page):
    pg = any_page
    rects = _plot_rects(pg)
    texts = pg.evaluate("""Array.from(document.querySelectorAll('.annotation-text')).map(a => {
        const r = a.getBoundingClientRect(); return [a.textContent, [r.left, r.top, r.right, r.bottom]]; })""")
    found = {t: r for t, r in texts}
    for title in ("x [m]", "y [m]", "z [m]"):           # the 3-D titles, upright page text
        assert title in found, list(found)
        assert _inside(found[title], rects["scene"]), (title, found[title], rects["scene"])
    assert not any(t.startswith("[m]") for t in found)
    view = [0, 0, VIEWPORT["width"], VIEWPORT["height"]]
    for sel, text in ((".g-ytitle", "clearance [m]"), (".g-x2title", "time [s]"), (".g-y2title", "avoidanceweight")):
        got = pg.evaluate(f"document.querySelector('{sel}').textContent")
        assert got == text, (sel, got)
        assert _inside(_rect(pg, sel), view), (sel, _rect(pg, sel))      # not cut at the page's edge
    assert any("detection range" in t for t in found)                    # the dashed line is labelled
    for t, r in texts:                                                   # no caption cut at the page's edge
        assert _inside(r, view), (t, r)


def test_whole_scene_in_view_at_load(any_page):
    extent = any_page.evaluate("window.replaySceneExtent()")
    assert 0.6 <= extent <= SCENE_FILL + 0.01, extent       # every corner of the scene box inside the view
    # and the screen agrees: the edges of the 3-D scene's area are background (nothing cut)
    from PIL import Image

    png = any_page.screenshot()
    OUTPUT.mkdir(exist_ok=True)
    (OUTPUT / f"replay-{any_page.scene_name}.png").write_bytes(png)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    left, top, right, bottom = (int(round(v)) for v in _plot_rects(any_page)["scene"])
    border = np.concatenate([img[top + 2, left:right - 40], img[bottom - 2, left:right - 40],
                             img[top:bottom, left + 2]])
    assert (np.abs(border - 255).sum(axis=1) < 30).mean() > 0.97


def test_legend_clear_of_the_scene_and_the_plots(any_page):
    rects = _plot_rects(any_page)
    legend = _rect(any_page, ".legend")
    assert legend is not None
    for name, r in rects.items():
        assert _overlap(legend, r) == 0.0, (name, legend, r)
    assert _inside(legend, [0, 0, VIEWPORT["width"], VIEWPORT["height"]])


def test_body_axes_follow_the_recorded_attitude(page):
    f = 150
    page.evaluate(f"""Plotly.animate('replay', ['f{f}'],
        {{mode: 'immediate', frame: {{duration: 0, redraw: true}}, transition: {{duration: 0}}}})""")
    page.wait_for_function(f"document.getElementById('replay')._fullLayout.sliders[0].active === {f}")
    axes = page.evaluate("""document.getElementById('replay').data.filter(d => d.meta.role === 'axes')
        .map(d => [d.meta.name, Array.from(d.x), Array.from(d.y), Array.from(d.z)])""")
    assert [a[0] for a in axes] == ["v0", "v1"]
    n_frames = page.evaluate("document.getElementById('replay')._transitionData._frames.length")
    times = np.linspace(RUN.t[0], RUN.t[-1], n_frames)
    k = _nearest(RUN.t, times)[f]
    for i, (_, x, y, z) in enumerate(axes):
        pts = np.array([x, y, z], dtype=float).T.reshape(3, 3, 3)[:, :2]      # 3 segments (+ gap)
        L = vehicle_glyph(_scene(RUN).vehicles[i]).axis_length
        for j in range(3):
            np.testing.assert_allclose(pts[j, 0], RUN.position[k, i], atol=2e-3)
            np.testing.assert_allclose((pts[j, 1] - pts[j, 0]) / L, RUN.rotation[k, i][:, j], atol=2e-2)
    kinds = page.evaluate("""document.getElementById('replay').data.filter(d => d.meta.role === 'vehicle')
        .map(d => d.meta.kind)""")
    assert kinds == ["body", "multirotor"]


def test_screenshot(page):
    from PIL import Image

    png = page.screenshot(full_page=False)
    OUTPUT.mkdir(exist_ok=True)
    (OUTPUT / "replay.png").write_bytes(png)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert img.shape == (VIEWPORT["height"], VIEWPORT["width"], 3)
    assert img.std() > 10
    colours = np.unique((img[::3, ::3] // 16).reshape(-1, 3), axis=0)
    assert len(colours) > 40                            # shaded meshes, lines, text: not blank
    # the 3-D scene (left two thirds) is drawn, not only the 2-D plots
    left = img[100:650, 50:800]
    assert (np.abs(left.astype(int) - 255).sum(axis=2) > 60).mean() > 0.05
