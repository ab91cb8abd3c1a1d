"""Campaigns: spec validation, run identity, resumability after SIGKILL, local pool and Dask
executors giving the same rows, reports. Small satellite campaigns (fast closed-form runs)."""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from gyroavoid.campaign import load_campaign, loads_campaign, read_rows, run_campaign
from gyroavoid.campaign.report import summarize, write_report
from gyroavoid.campaign.storage import COLUMNS
from gyroavoid.cli import main
from gyroavoid.errors import ScenarioError

GYRO = str(Path(sys.executable).with_name("gyroavoid"))

SPEC = """
name = "test-small"
description = "a small campaign for the tests"
model = "satellite"
methods = ["gyroscopic", "none"]
seeds = {seeds}
[run]
duration = {duration}
[controller]
profile = "paper"
[controller.gyroscopic]
k_g = {{ grid = [5.0, 10.0] }}
[[scenes]]
kind = "sphere-field"
count = {{ int_uniform = [2, 6] }}
[[scenes]]
kind = "trap"
"""


def _spec_file(tmp_path, seeds=3, duration=20.0, name="spec.toml"):
    p = tmp_path / name
    p.write_text(SPEC.format(seeds=seeds, duration=duration))
    return p


def _comparable(rows):
    """Rows keyed by hash, without the wall time (the only non-deterministic column)."""
    return {r["hash"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in rows}


@pytest.fixture(scope="module")
def reference_rows(tmp_path_factory):
    """The rows of an uninterrupted in-process run of the 12-seed campaign (72 runs)."""
    tmp = tmp_path_factory.mktemp("ref")
    spec = load_campaign(_spec_file(tmp, seeds=12, duration=30.0))
    run_campaign(spec, tmp / "ref.sqlite", workers=1, progress=False)
    return _comparable(read_rows(tmp / "ref.sqlite"))


# ----------------------------------------------------------------------------- spec

def test_spec_expands_grid_seeds_methods(tmp_path):
    spec = load_campaign(_spec_file(tmp_path))
    # 2 scene entries × 3 seeds × (gyroscopic × 2 k_g + none)
    assert len(spec.runs) == 2 * 3 * 3
    assert spec.n_scenes == 6
    assert len({r.hash for r in spec.runs}) == len(spec.runs)
    # random draws are per seed and shared by every method: the same scene for each
    counts = {(r.seed, r.method, r.controller.get("k_g")): r.scene_params["count"]
              for r in spec.runs if r.kind == "sphere-field"}
    for seed in range(3):
        assert len({v for (s, *_), v in counts.items() if s == seed}) == 1
    # the same spec gives the same hashes; a changed parameter another hash
    again = load_campaign(_spec_file(tmp_path))
    assert [r.hash for r in again.runs] == [r.hash for r in spec.runs]
    other = load_campaign(_spec_file(tmp_path, duration=21.0))
    assert not {r.hash for r in other.runs} & {r.hash for r in spec.runs}


@pytest.mark.parametrize("patch, message", [
    (("model = \"satellite\"", "model = \"boat\""), "model: must be one of"),
    (("methods = [\"gyroscopic\", \"none\"]", "methods = [\"gyroscopic\", \"magic\"]"), "methods[1]: must be one of"),
    (("kind = \"trap\"", "kind = \"maze\""), "scenes[1].kind: must be one of"),
    (("kind = \"trap\"", "kind = \"trap\"\nwidth = -1.0"), "scenes[1].width: must be"),
    (("kind = \"trap\"", "kind = \"trap\"\nfoo = 1"), "scenes[1].foo: unknown parameter"),
    (("k_g = { grid = [5.0, 10.0] }", "k_g = { grid = [] }"), "controller.gyroscopic.k_g: grid"),
    (("k_g = { grid = [5.0, 10.0] }", "k_gee = 1.0"), "controller.gyroscopic.k_gee: unknown controller field"),
    (("k_g = { grid = [5.0, 10.0] }", "k_v = -1.0"), "controller.gyroscopic.k_v: must be"),
    (("seeds = 3", "seeds = 0"), "seeds: must be >= 1"),
    (("[run]", "[runs]"), "runs: unknown key"),
])
def test_spec_errors_are_one_line_with_the_field(tmp_path, patch, message):
    text = SPEC.format(seeds=3, duration=20.0).replace(*patch)
    with pytest.raises(ScenarioError) as err:
        loads_campaign(text, "x.toml")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_every_method_is_wired():
    from gyroavoid.campaign import method_available
    assert all(method_available(m) for m in ("none", "gyroscopic", "apf", "cbf"))
    spec = loads_campaign(SPEC.format(seeds=1, duration=5.0).replace('"none"]', '"apf", "cbf"]'))
    assert {"apf", "cbf"} <= set(spec.methods)


def test_builtin_campaigns_have_1000_scenes_per_method(monkeypatch):
    import gyroavoid.campaign.spec as spec_mod
    monkeypatch.setattr(spec_mod, "method_available", lambda m: True)
    for model in ("quadrotor", "satellite"):
        spec = spec_mod.load_campaign(f"gyro-vs-apf-vs-cbf-{model}")
        assert spec.model == model and set(spec.methods) == {"gyroscopic", "apf", "cbf"}
        for m in spec.methods:
            assert sum(r.method == m for r in spec.runs) >= 1000
        assert spec.n_scenes >= 1000
        small = spec_mod.load_campaign(f"gyro-vs-apf-vs-cbf-{model}-small")
        assert 0 < len(small.runs) <= 60


# ----------------------------------------------------------------------------- storage and resume

def test_rows_status_and_resume_in_process(tmp_path):
    spec = load_campaign(_spec_file(tmp_path))
    db = tmp_path / "c.sqlite"
    s1 = run_campaign(spec, db, workers=1, progress=False)
    assert s1.completed == len(spec.runs) and s1.skipped == 0
    rows = read_rows(db)
    assert len(rows) == len(spec.runs)
    assert set(rows[0]) == set(COLUMNS)
    for r in rows:
        assert r["status"] in ("success", "collision", "stuck", "timeout")
        m = json.loads(r["metrics"])
        assert m["min_clearance_m"] == r["min_clearance_m"]
        if r["method"] == "none":      # open loop from rest: hardly moves
            assert r["status"] == "stuck" and r["end_speed_max_m_s"] < 1e-3   # orbital f_ext only
        if r["status"] == "success":
            assert r["time_to_goal_s"] is not None and not r["collided"]
    assert any(r["status"] == "success" for r in rows)
    s2 = run_campaign(spec, db, workers=1, progress=False)
    assert s2.completed == 0 and s2.skipped == len(spec.runs)
    assert len(read_rows(db)) == len(spec.runs)
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


KILL_AT_ROW = """
import os, signal, sys
from gyroavoid.campaign import load_campaign, run_campaign
n = [0]
def on_row(row):
    n[0] += 1
    if n[0] == int(sys.argv[3]):
        os.killpg(0, signal.SIGKILL)     # this process and its pool workers, at once, right after the row
run_campaign(load_campaign(sys.argv[1]), sys.argv[2], workers=2, progress=False, on_row=on_row)
"""


def test_sigkill_part_way_then_resume_gives_the_uninterrupted_rows(tmp_path, reference_rows):
    """Killed (SIGKILL, with its workers) right after its 8th row — deterministic, no polling —
    then resumed by the command line: exactly the rows of an uninterrupted run."""
    spec_file = _spec_file(tmp_path, seeds=12, duration=30.0)
    db = tmp_path / "k.sqlite"
    proc = subprocess.run([sys.executable, "-c", KILL_AT_ROW, str(spec_file), str(db), "8"], capture_output=True,
                          text=True, start_new_session=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    partial = read_rows(db)
    assert len(partial) == 8
    cmd = [GYRO, "campaign", str(spec_file), "--db", str(db), "--workers", "2", "--no-progress"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "8 already in the database" in r.stdout
    rows = read_rows(db)
    assert len(rows) == len(reference_rows)
    assert _comparable(rows) == reference_rows


def test_local_pool_gives_the_same_rows(tmp_path, reference_rows):
    spec = load_campaign(_spec_file(tmp_path, seeds=12, duration=30.0))
    db = tmp_path / "p.sqlite"
    s = run_campaign(spec, db, workers=2, progress=False)
    assert s.completed == len(reference_rows)
    assert _comparable(read_rows(db)) == reference_rows


def test_dask_cluster_gives_the_same_rows(tmp_path, reference_rows):
    distributed = pytest.importorskip("distributed")
    spec_file = _spec_file(tmp_path, seeds=12, duration=30.0)
    db = tmp_path / "d.sqlite"
    with distributed.LocalCluster(host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        addr = cluster.scheduler_address
        assert addr.startswith("tcp://127.0.0.1:")
        assert main(["campaign", str(spec_file), "--db", str(db), "--scheduler", addr, "--no-progress"]) == 0
    assert _comparable(read_rows(db)) == reference_rows


def test_cli_campaign_usage_errors(tmp_path, capsys):
    spec = _spec_file(tmp_path)
    assert main(["campaign", str(spec), "--workers", "0"]) == 2
    assert main(["campaign", str(spec), "--scheduler", "localhost:8786"]) == 2
    assert main(["campaign", str(spec), "--scheduler", "tcp://127.0.0.1:1", "--workers", "2"]) == 2
    assert main(["campaign", str(tmp_path / "missing.toml")]) == 2
    assert main(["report", str(tmp_path / "missing.sqlite")]) == 2
    (tmp_path / "junk.sqlite").write_text("not a database")
    assert main(["report", str(tmp_path / "junk.sqlite")]) == 2
    err = capsys.readouterr().err
    assert all(line.startswith("gyroavoid: error: ") for line in err.strip().splitlines())


# ----------------------------------------------------------------------------- report

def test_report_tables_plots_and_csv(tmp_path, capsys):
    spec = load_campaign(_spec_file(tmp_path))
    db = tmp_path / "r.sqlite"
    run_campaign(spec, db, progress=False)
    out = tmp_path / "rep"
    assert main(["report", str(db), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| satellite | gyroscopic |" in printed and "| satellite | none |" in printed
    for f in ("summary.md", "summary.csv", "runs.csv", "success_vs_density.png", "clearance_hist.png"):
        assert (out / f).stat().st_size > 0
    assert (out / "success_vs_density.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import csv
    with open(out / "runs.csv") as fh:
        assert len(list(csv.DictReader(fh))) == len(spec.runs)
    rows = read_rows(db)
    stats = {s["method"]: s for s in summarize(rows)}
    assert stats["none"]["stuck_rate"] == 1.0
    g = stats["gyroscopic"]
    assert g["runs"] == sum(r["method"] == "gyroscopic" for r in rows)
    assert abs(sum(g[f"{s}_rate"] for s in ("success", "collision", "stuck", "timeout", "error")) - 1) < 1e-12


def test_a_change_of_default_gains_changes_every_run_identity(monkeypatch):
    """A database written with other default gains is run again, not resumed (the identity
    holds a digest of the model's defaults)."""
    from gyroavoid.campaign import spec as cspec
    from gyroavoid.vehicles import QuadrotorParams
    run = loads_campaign(SPEC.format(seeds=1, duration=5.0).replace('model = "satellite"', 'model = "quadrotor"')).runs[0]
    before = run.hash
    assert run.identity()["defaults"] == cspec.defaults_digest("quadrotor") != cspec.defaults_digest("satellite")
    original = QuadrotorParams.default_controller
    monkeypatch.setattr(QuadrotorParams, "default_controller",
                        lambda self, profile="safe": original(self, profile).with_overrides(k_g=2.0 * original(self, profile).k_g))
    cspec.defaults_digest.cache_clear()
    try:
        assert run.hash != before
    finally:
        monkeypatch.undo()
        cspec.defaults_digest.cache_clear()
    assert run.hash == before


def _fake_row(method, seed, status, t, path, axes=None, kind="boxes", model="quadrotor"):
    return {"method": method, "model": model, "scene_kind": kind, "seed": seed, "label": None,
            "scene_params": '{"count": 3}', "axes": axes or {}, "status": status,
            "time_to_goal_s": t if status == "success" else None, "path_length_m": path}


def test_common_scenes_takes_medians_only_where_every_method_arrives():
    from gyroavoid.campaign.statistics import common_scenes
    rows = [_fake_row("gyroscopic", s, "success", 10.0 + s, 5.0 + s) for s in range(5)]
    rows += [_fake_row("apf", s, "success" if s != 1 else "stuck", 1.0 + s, 4.0) for s in range(5)]
    rows += [_fake_row("cbf", s, "success" if s != 3 else "timeout", 20.0, 9.0) for s in range(5)]
    rows += [_fake_row("gyroscopic", 0, "success", 99.0, 99.0, model="satellite")]   # one method: no table
    stats = {s["competitor"]: s for s in common_scenes(rows)}
    assert set(stats) == {"gyroscopic", "apf", "cbf"}
    # seeds 0, 2, 4 are solved by all three
    assert [stats[m]["common"] for m in ("gyroscopic", "apf", "cbf")] == [3, 3, 3]
    assert stats["gyroscopic"]["solved"] == 5 and stats["apf"]["solved"] == 4
    assert stats["gyroscopic"]["time_to_goal_median_s"] == 12.0 and stats["gyroscopic"]["path_length_median_m"] == 7.0
    assert stats["apf"]["time_to_goal_median_s"] == 3.0 and stats["cbf"]["time_to_goal_median_s"] == 20.0
    # a grid axis makes a competitor of its own; another database's same method is tagged with its name
    grid = [_fake_row("gyroscopic", s, "success", 5.0, 1.0, axes={"controller.k_g": 1.25}) for s in range(5)]
    other = [_fake_row("gyroscopic", s, "success" if s != 4 else "stuck", 7.0, 2.0) for s in range(5)]
    stats = {s["competitor"]: s for s in common_scenes(rows + grid, (("old", other),))}
    assert "gyroscopic (controller.k_g=1.25)" in stats and "gyroscopic [old]" in stats
    assert stats["apf"]["common"] == 2 and stats["gyroscopic [old]"]["time_to_goal_median_s"] == 7.0
    # two databases of one name are told apart; one method flying a scene twice is refused
    stats = {s["competitor"] for s in common_scenes(rows, (("old", other), ("old", other)))}
    assert {"gyroscopic [old]", "gyroscopic [old-2]"} <= stats
    with pytest.raises(ValueError, match="twice"):
        common_scenes(rows + rows[:1])
    # a database of two campaigns names each method with its campaign
    two = [dict(r, campaign="a") for r in rows] + [dict(r, campaign="b") for r in rows]
    assert "gyroscopic {b}" in {s["competitor"] for s in common_scenes(two)}


def test_report_with_another_database_adds_its_methods_to_the_common_scene_table(tmp_path, capsys):
    spec = load_campaign(_spec_file(tmp_path))
    db = tmp_path / "r.sqlite"
    run_campaign(spec, db, progress=False)
    assert main(["report", str(db), "--with", str(db), "--out", str(tmp_path / "rep")]) == 0
    printed = capsys.readouterr().out
    assert "| satellite | gyroscopic (controller.k_g=5.0) [r] |" in printed and "scenes every method solves" in printed
    assert "| satellite | none | 0 | 0 | n/a | n/a |" in printed   # a method that never arrives leaves no common scene
    assert main(["report", str(db), "--with", str(tmp_path / "absent.sqlite")]) == 2
    assert "absent.sqlite: no such database" in capsys.readouterr().err
    assert main(["report", str(db), "--with", str(db), "--rerun", "0"]) == 2
    assert "--with: only for the report's tables" in capsys.readouterr().err


# ----------------------------------------------------------------------------- baselines (once wired)

@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
def test_small_builtin_campaign_with_baselines(tmp_path, model):
    spec = load_campaign(f"gyro-vs-apf-vs-cbf-{model}-small")
    db = tmp_path / "b.sqlite"
    run_campaign(spec, db, workers=2, progress=False)
    rows = read_rows(db)
    assert {r["method"] for r in rows} == {"gyroscopic", "apf", "cbf"}
    assert all(r["status"] != "error" for r in rows)
    trap = {r["method"]: r for r in rows if r["scene_kind"] == "trap" and r["seed"] == 0}
    assert trap["apf"]["status"] == "stuck"
    assert trap["gyroscopic"]["status"] == "success"
    # CBF infeasibility is counted (the lead adds the metric when wiring the filter)
    assert all(r["cbf_infeasible_fraction"] is not None for r in rows if r["method"] == "cbf")


def test_bounded_chain_campaign_flies_the_comparison_scenes():
    """gyro-bounded-quadrotor: the gyroscopic runs of gyro-vs-apf-vs-cbf-quadrotor, scene for
    scene, with the bounded chain's three controller settings and nothing else changed."""
    import gyroavoid.campaign.spec as spec_mod
    ref = spec_mod.load_campaign("gyro-vs-apf-vs-cbf-quadrotor")
    bounded = spec_mod.load_campaign("gyro-bounded-quadrotor")
    key = lambda r: (r.kind, r.seed, repr(sorted(r.scene_params.items())))   # noqa: E731
    ref_g = sorted(key(r) for r in ref.runs if r.method == "gyroscopic")
    assert sorted(key(r) for r in bounded.runs) == ref_g and len(ref_g) == 1200
    # (and version 0.2's rules, profile = "paper", which that campaign documents)
    assert all(r.controller == {"type": "gyroscopic", "profile": "paper", "force_limit_position": 1.5,
                                "force_limit_velocity": 1.5, "torque_reserve": 0.05}
               for r in bounded.runs)


def test_safe_10k_campaigns_cover_every_kind_with_wide_walls_and_head_on():
    """Issue 15: 10,000 scenes per vehicle over every generator kind, wide walls with the goal
    behind, the sphere exactly on the line and head-on approaches, gyroscopic only."""
    from gyroavoid.scenarios.generators import generator_names
    from gyroavoid.scenarios.generators import generate
    import gyroavoid.campaign.spec as spec_mod
    for model in ("quadrotor", "satellite"):
        spec = spec_mod.load_campaign(f"safe-{model}-10k")
        assert spec.model == model and tuple(spec.methods) == ("gyroscopic",) and spec.n_scenes == 10_000
        kinds = {r.kind for r in spec.runs}
        # every kind but the mesh traps, which need the mesh extra and have their own campaign
        # (mesh-traps-quadrotor: the same scenes on CoACD pieces and exact pieces)
        assert kinds == set(generator_names()) - {"mesh-trap"}
        labels = {r.label for r in spec.runs}
        assert {"wide wall", "sphere on the line", "approach wall"} <= labels
        wide = [r for r in spec.runs if r.label == "wide wall"]
        assert min(r.scene_params["wall_width"] for r in wide) >= 4.0
        assert max(r.scene_params["wall_width"] for r in wide) > 11.0
        # every entry builds its first scene
        for label in labels:
            r = next(r for r in spec.runs if r.label == label)
            g = generate(r.kind, r.seed, model, None, **r.scene_params)
            assert g.scenario.obstacles
