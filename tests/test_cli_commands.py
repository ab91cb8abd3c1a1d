"""Every CLI command and exit code (issue 14): compare, campaign --list, run --animate, the
default --db and report paths, exit 1 (results not written) and 130 (interrupted)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import small_scenario_toml
from gyroavoid.cli import main

SMALL = small_scenario_toml(0.3)
CAMPAIGN = """
name = "cli-small"
model = "satellite"
methods = ["none", "gyroscopic"]
seeds = 2
[run]
duration = 1.0
[[scenes]]
kind = "trap"
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_compare_prints_and_writes_one_row_per_variant(tmp_path, capsys):
    md = tmp_path / "table.md"
    assert main(["compare", str(write(tmp_path, SMALL)), "--vary", "controller.k_g=1.0,50.0",
                 "--vary", "controller.detection_range=1.0,2.0", "--markdown", str(md)]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.strip().splitlines() if ln.startswith("|")]   # the table (then "figure: ...")
    assert lines[0].startswith("| variant | vehicle | collided |")
    rows = lines[2:]
    assert len(rows) == 4 and all(r.count("|") == len(lines[0].split("|")) - 1 for r in rows)
    assert rows[0].startswith("| controller.k_g=1.0, controller.detection_range=1.0 | sat |")
    assert md.read_text() == "\n".join(lines) + "\n"


def test_compare_errors_exit_2_before_any_run(tmp_path, capsys, monkeypatch):
    import gyroavoid.simulation as simulation
    monkeypatch.setattr(simulation, "simulate", lambda sc: pytest.fail("simulated before validating"))
    s = write(tmp_path, SMALL)
    assert main(["compare", str(s), "--vary", "controller.k_g=1.0,-5.0"]) == 2
    assert "controller.k_g" in capsys.readouterr().err
    assert main(["compare", str(s), "--vary", "controller.k_g"]) == 2
    assert main(["compare", str(s)]) == 2


def test_campaign_list(capsys):
    assert main(["campaign", "--list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert "gyro-vs-apf-vs-cbf-satellite-small" in names and len(names) >= 7


def test_run_animate_writes_the_animation(tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out), "--no-figure", "--no-replay", "--animate",
                 "--animation-format", "gif", "--fps", "4"]) == 0
    assert (out / "animation.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert "animation.gif" in json.loads((out / "gyroavoid-output.json").read_text())["files"]
    assert any(line.startswith("animation: ") for line in capsys.readouterr().out.splitlines())


def test_campaign_default_database_and_report_paths(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = write(tmp_path, CAMPAIGN, "c.toml")
    assert main(["campaign", str(spec), "--no-progress"]) == 0
    db = tmp_path / "campaigns" / "cli-small.sqlite"
    assert db.is_file()
    assert f"results: campaigns/cli-small.sqlite" in capsys.readouterr().out
    assert main(["report", str(db)]) == 0
    report = tmp_path / "campaigns" / "cli-small-report"
    assert report.is_dir() and any(report.iterdir())
    assert json.loads((report / "gyroavoid-output.json").read_text())["kind"] == "report"
    out = capsys.readouterr().out
    assert out.strip().splitlines()[-1].startswith("report: campaigns/cli-small-report/")
    # a second report replaces the first; files the user put there stay
    (report / "notes.txt").write_text("mine")
    assert main(["report", str(db)]) == 0
    assert (report / "notes.txt").read_text() == "mine"


def test_exit_1_when_results_cannot_be_written(tmp_path, capsys, monkeypatch):
    import gyroavoid.campaign.report as report
    spec = write(tmp_path, CAMPAIGN, "c.toml")
    db = tmp_path / "c.sqlite"
    assert main(["campaign", str(spec), "--db", str(db), "--no-progress"]) == 0
    capsys.readouterr()

    def fail(db, out, final_dir=None, compare_with=()):
        (Path(out) / "half.md").write_text("half")
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(report, "write_report", fail)
    assert main(["report", str(db), "--out", str(tmp_path / "rep")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("gyroavoid: error: cannot write the report") and "nothing there was changed" in err
    assert not (tmp_path / "rep").exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_exit_130_when_interrupted(tmp_path, capsys, monkeypatch):
    import gyroavoid.simulation as simulation

    def interrupted(scenario):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "simulate", interrupted)
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out)]) == 130
    assert capsys.readouterr().err.strip() == "gyroavoid: interrupted"
    assert not out.exists()


def test_campaign_interrupted_keeps_its_rows_and_exits_130(tmp_path, capsys, monkeypatch):
    import gyroavoid.campaign.runner as runner
    real = runner.execute_run
    calls = []

    def interrupted_after_one(run, placements=None):
        if calls:
            raise KeyboardInterrupt
        calls.append(run)
        return real(run, placements)

    monkeypatch.setattr(runner, "execute_run", interrupted_after_one)
    db = tmp_path / "c.sqlite"
    assert main(["campaign", str(write(tmp_path, CAMPAIGN, "c.toml")), "--db", str(db), "--no-progress"]) == 130
    assert "interrupted; the rows written so far are in" in capsys.readouterr().err
    from gyroavoid.campaign import read_rows
    assert len(read_rows(db)) == 1
    import sqlite3
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0   # its claims released
