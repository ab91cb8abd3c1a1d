"""``gyroavoid report``: report.html (self-contained, escaped, with intervals, distributions and
re-run commands), escaping of Markdown/HTML/CSV (issue 14: no formula injection), ``--rerun``,
and report.html in headless Chromium (axis titles, legends clear of the plot areas, screenshot
kept in tests/output/)."""
from __future__ import annotations

import csv
import json
import re
import shlex
import sqlite3
from pathlib import Path

import pytest

from gyroavoid.campaign import load_campaign, read_rows, run_campaign
from gyroavoid.campaign.report import csv_safe, md_escape, wilson_interval, write_report
from gyroavoid.cli import main

OUTPUT = Path(__file__).resolve().parent / "output"

SPEC = """
name = "test-report"
description = "a small campaign for the report tests"
model = "satellite"
methods = ["gyroscopic", "none"]
seeds = 3
[run]
duration = 20.0
[[scenes]]
kind = "sphere-field"
count = { int_uniform = [2, 4] }
[[scenes]]
kind = "trap"
"""

EVIL_LABEL = '<script>alert(1)</script>|x'
EVIL_METHOD = '=HYPERLINK("http://evil.example","click")'


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    spec_file = tmp / "spec.toml"
    spec_file.write_text(SPEC)
    path = tmp / "r.sqlite"
    run_campaign(load_campaign(spec_file), path, progress=False)
    # a tampered row: hostile label, method and scene kind (what issue 14 found unescaped)
    con = sqlite3.connect(path)
    con.row_factory = sqlite3.Row
    row = dict(con.execute("SELECT * FROM runs LIMIT 1").fetchone())
    row.update(hash="f" * 64, label=EVIL_LABEL, method=EVIL_METHOD, scene_kind="@SUM(A1:A9)|<b>")
    con.execute(f"INSERT INTO runs ({', '.join(row)}) VALUES ({', '.join('?' * len(row))})", list(row.values()))
    con.commit()
    con.close()
    return path


@pytest.fixture(scope="module")
def report(db):
    out = db.parent / "rep"
    md, files = write_report(db, out)
    return out, md, files


def test_wilson_interval_values():
    lo, hi = wilson_interval(5, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.2366, 0.7634)
    assert wilson_interval(0, 4)[0] == 0.0 and wilson_interval(4, 4)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_escaping_helpers():
    assert md_escape("a|b<script>") == "a\\|b&lt;script&gt;"
    assert md_escape("x\ny") == "x y"
    for bad in ("=1+2", "+cmd", "-2+3", "@SUM(A1)", "\tx", "|pipe", "%0A"):
        assert csv_safe(bad) == "'" + bad
    assert csv_safe("-0.5") == "-0.5" and csv_safe(-0.5) == -0.5 and csv_safe("ok") == "ok"


def test_markdown_and_csv_are_escaped(report):
    out, md, files = report
    text = (out / "summary.md").read_text()
    assert "<script>" not in text and "&lt;script&gt;" in text
    for line in text.splitlines():                     # every table row keeps its column count
        if line.startswith("| model | method | runs"):
            width = len(re.findall(r"(?<!\\)\|", line))
        elif line.startswith("| satellite |") and "---" not in line and "scene" not in line:
            if line.count("|") > 12:
                assert len(re.findall(r"(?<!\\)\|", line)) == width, line
    for name in ("runs.csv", "summary.csv"):
        with open(out / name, newline="") as fh:
            cells = [c for row in csv.reader(fh) for c in row]
        assert not [c for c in cells if c[:1] in ("=", "+", "@") and not re.fullmatch(r"[-+]?[0-9.e+-]+", c)], name
    with open(out / "runs.csv", newline="") as fh:
        evil = [r for r in csv.DictReader(fh) if r["hash"] == "f" * 64][0]
    assert evil["method"] == "'" + EVIL_METHOD and evil["label"] == EVIL_LABEL


def test_report_html_is_self_contained_escaped_and_complete(report, db):
    out, md, files = report
    page = out / "report.html"
    assert page in files
    text = page.read_text()
    assert text.count("<script") == 1 and "src=" not in text.split("<svg")[0]
    assert not re.findall(r"<(?:script|img|link|iframe)[^>]+(?:src|href)=\"https?:", text)
    assert "<script>alert" not in text and "&lt;script&gt;alert(1)&lt;/script&gt;|x" in text
    assert "=HYPERLINK(&quot;http://evil.example&quot;" in text
    assert text.count("<svg") == 3                       # per-kind success, clearance, time to goal
    rows = read_rows(db)
    # run counts and Wilson intervals per scene kind, for every (model, kind, method)
    kinds = {(r["scene_kind"], r["method"]) for r in rows}
    table = text[text.index('id="kind-table"'):text.index("</table>", text.index('id="kind-table"'))]
    assert table.count("<tr>") == len(kinds) + 1
    sel = [r for r in rows if r["scene_kind"] == "trap" and r["method"] == "gyroscopic"]
    k = sum(r["status"] == "success" for r in sel)
    lo, hi = wilson_interval(k, len(sel))
    assert f"<td>{len(sel)}</td><td>{100 * k / len(sel):.1f} % <small>[{100 * lo:.1f}, {100 * hi:.1f}]</small>" in table
    # the summary table has the Markdown summary's columns
    summ = text[text.index('id="summary-table"'):text.index("</table>", text.index('id="summary-table"'))]
    head_md = md.split("\n")[0]
    for col in ("effort median [N s]", "net force impulse median [N s]", "CBF infeasible", "p95 [s]"):
        assert col in summ and col in head_md
    # every run listed, each with its drill-down command and replay link
    for r in rows:
        h = r["hash"][:12]
        assert f"--rerun {h} --out {shlex.quote(str(out / 'runs' / h))}" in text
        assert f'href="runs/{h}/replay.html"' in text


def test_rerun_reproduces_a_row_and_draws_it(db, tmp_path, capsys):
    rows = [r for r in read_rows(db) if r["hash"] != "f" * 64 and r["method"] == "gyroscopic"]
    row = rows[0]
    out = tmp_path / "again"
    assert main(["report", str(db), "--rerun", row["hash"][:12], "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "reproduced" in printed
    m = json.loads((out / "metrics.json").read_text())["vehicles"][0]
    assert m["min_clearance_m"] == pytest.approx(row["min_clearance_m"], rel=1e-12)
    assert (out / "figure.png").stat().st_size > 0 and (out / "replay.html").stat().st_size > 0
    assert main(["report", str(db), "--rerun", "zz"]) == 2
    assert main(["report", str(db), "--rerun", "0123456789ab"]) == 2
    assert "no run with a hash" in capsys.readouterr().err


def test_report_written_by_the_command_names_its_final_folder(db, tmp_path):
    """``gyroavoid report`` writes into a staging folder and moves it into place: the page's
    re-run commands must name the final folder (they named the vanished staging one), and a
    command copied from the page writes the replay its link opens."""
    out = tmp_path / "rep"
    assert main(["report", str(db), "--out", str(out)]) == 0
    text = (out / "report.html").read_text()
    assert ".partial-" not in text
    rows = [r for r in read_rows(db) if r["hash"] != "f" * 64 and r["method"] == "gyroscopic"]
    h = rows[0]["hash"][:12]
    cmd = f"--rerun {h} --out {shlex.quote(str(out / 'runs' / h))}"
    assert cmd in text and f'href="runs/{h}/replay.html"' in text
    assert main(["report", str(db), "--rerun", h, "--out", str(out / "runs" / h)]) == 0
    assert (out / "runs" / h / "replay.html").stat().st_size > 0


# ----------------------------------------------------------------------------- in the browser

def test_report_page_in_chromium(report):
    from test_replay_browser import CHROMIUM, CHROMIUM_ARGS, _need_browser

    _need_browser()
    from playwright.sync_api import sync_playwright

    out, _, _ = report
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        ctx = b.new_context(viewport={"width": 1280, "height": 900})
        pg = ctx.new_page()
        problems, requests = [], []
        pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        pg.on("pageerror", lambda e: problems.append(str(e)))
        pg.on("request", lambda r: requests.append(r.url))
        ctx.route("http://**/*", lambda route: route.abort())
        ctx.route("https://**/*", lambda route: route.abort())
        pg.goto((out / "report.html").as_uri(), wait_until="load")
        pg.wait_for_selector("#time-to-goal-plot")
        assert problems == [] and requests == [(out / "report.html").as_uri()]
        expected = {"success-by-kind": ("scene kind", "success rate (95 % CI)"),
                    "clearance": ("minimum clearance over the run [m]", "fraction of runs ≤ x"),
                    "time-to-goal": ("time to goal [s]", "fraction of runs ≤ x")}
        for name, titles in expected.items():
            texts = pg.evaluate(f"Array.from(document.querySelectorAll('#{name}-plot text')).map(t => t.textContent)")
            for title in titles:
                assert title in texts, (name, title)
            cut = pg.evaluate(f"""(() => {{ const s = document.getElementById('{name}-plot').getBoundingClientRect();
                return Array.from(document.querySelectorAll('#{name}-plot text')).filter(t => {{
                    const b = t.getBoundingClientRect();
                    return b.left < s.left - 0.5 || b.right > s.right + 0.5 || b.top < s.top - 0.5
                        || b.bottom > s.bottom + 0.5; }}).map(t => t.textContent); }})()""")
            assert cut == [], (name, cut)                       # no title or tick label cut off
            boxes = pg.evaluate(f"""(() => {{ const r = e => {{ const b = e.getBoundingClientRect();
                return [b.left, b.top, b.right, b.bottom]; }};
                return {{legend: r(document.getElementById('{name}-legend')),
                        axes: Array.from(document.querySelectorAll('[id^="{name}-axes-"]')).map(r),
                        svg: r(document.getElementById('{name}-plot'))}}; }})()""")
            lg = boxes["legend"]
            assert boxes["axes"]
            for ax in boxes["axes"]:
                w = min(lg[2], ax[2]) - max(lg[0], ax[0])
                h = min(lg[3], ax[3]) - max(lg[1], ax[1])
                assert w <= 0 or h <= 0, (name, lg, ax)            # the legend is off the plot area
            s = boxes["svg"]
            assert lg[0] >= s[0] and lg[2] <= s[2] and lg[3] <= s[3] + 0.5
        # filtering the runs table
        n_all = pg.evaluate("document.querySelectorAll('#runs-table tr').length") - 1
        pg.fill("#filter", "collision")
        n_shown = pg.evaluate("""Array.from(document.querySelectorAll('#runs-table tr')).slice(1)
            .filter(r => r.style.display !== 'none').length""")
        assert 0 <= n_shown < n_all
        pg.fill("#filter", "")
        OUTPUT.mkdir(exist_ok=True)
        assert pg.evaluate("document.documentElement.scrollWidth") <= 1280    # no sideways scrolling
        pg.screenshot(path=str(OUTPUT / "report.png"), full_page=True)
        ctx.close()
        b.close()
