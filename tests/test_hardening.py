"""Issue 14: nothing lost, no traceback, bounded work — the targeted checks.

Output folders (staged beside --out, never following planted links, previous results kept on
failure), work and input limits, value ranges, divergence (exit 3), --set on fleets, goals
inside obstacles, campaign names, expressions, seeds, databases and schedulers, and the
library's input checks. The broad sweep is tests/test_adversarial_corpus.py.
"""
from __future__ import annotations

import json
import os
import socket
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from conftest import small_scenario_toml
from gyroavoid.cli import main

SMALL = small_scenario_toml(0.2)


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def one_error(err: str, fragment: str = "") -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gyroavoid: error: "), err
    assert "Traceback" not in err
    assert fragment in lines[0], lines[0]
    return lines[0]


def snapshot(root: Path) -> dict:
    """Every path below root with its kind and content (links not followed)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            if p.is_symlink():
                out[str(p.relative_to(root))] = ("link", os.readlink(p))
            elif p.is_file():
                out[str(p.relative_to(root))] = ("file", p.read_bytes())
            else:
                out[str(p.relative_to(root))] = ("dir", None)
    return out


# ----------------------------------------------------------------------------- output folders

def test_empty_out_is_refused_and_the_working_directory_untouched(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("figure.png", "replay.html", "animation.mp4"):
        (tmp_path / name).write_bytes(b"mine")
    before = snapshot(tmp_path)
    s = write(tmp_path, SMALL)
    before = snapshot(tmp_path)
    assert main(["run", str(s), "--out", "", "--no-figure", "--no-replay"]) == 2
    one_error(capsys.readouterr().err, "--out: must be a folder path, got an empty string")
    assert main(["run", str(s), "--out", ".", "--no-figure", "--no-replay"]) == 2
    one_error(capsys.readouterr().err, "working directory")
    assert snapshot(tmp_path) == before


def test_a_folder_of_other_files_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out), "--no-figure", "--no-replay"]) == 2
    one_error(capsys.readouterr().err, "holds no earlier gyroavoid run output")
    assert snapshot(out) == {"notes.txt": ("file", b"mine")}


def test_rerun_replaces_the_earlier_run_keeps_other_files_and_writes_a_manifest(tmp_path, capsys):
    s = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    man = json.loads((out / "gyroavoid-output.json").read_text())
    assert man["kind"] == "run" and set(man["files"]) == {"metrics.json", "trajectory.npz", "scene.json"}
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay",
                 "--set", "duration=0.1"]) == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "metrics.json").read_text())["duration_s"] == pytest.approx(0.1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]   # no partial folder left
    capsys.readouterr()


def test_planted_links_are_never_followed(tmp_path, capsys):
    s = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    for name in ("metrics.json.tmp", "trajectory.npz.tmp", "scene.json.tmp"):
        (out / name).symlink_to(victim)
    (out / "metrics.json").unlink()
    (out / "metrics.json").symlink_to(victim)
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    assert victim.read_text() == "precious"
    assert not (out / "metrics.json").is_symlink()
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "small"
    # show: a planted link named like a view is replaced, not written through
    (out / "replay.html").symlink_to(victim)
    assert main(["show", str(out), "--no-figure"]) == 0
    assert victim.read_text() == "precious" and not (out / "replay.html").is_symlink()
    capsys.readouterr()


def test_a_failed_save_leaves_the_previous_results_intact(tmp_path, capsys, monkeypatch):
    s = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    before = snapshot(out)
    capsys.readouterr()
    import gyroavoid.simulation.result as result

    def disk_full(self, out_dir):
        (Path(out_dir) / "metrics.json").write_text("{half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(result.SimulationResult, "save", disk_full)
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay", "--set", "duration=0.1"]) == 1
    one_error(capsys.readouterr().err, "No space left on device; nothing there was changed")
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]


def test_a_failed_animation_keeps_the_old_one(tmp_path, capsys, monkeypatch):
    s = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(s), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    (out / "animation.mp4").write_bytes(b"old animation")
    import gyroavoid.visualization.animation as animation

    def broken(run, path, **kw):
        Path(path).write_bytes(b"half")
        raise OSError("ffmpeg failed")

    monkeypatch.setattr(animation, "save_animation", broken)
    capsys.readouterr()
    assert main(["animate", str(out)]) == 1
    one_error(capsys.readouterr().err, "ffmpeg failed")
    assert (out / "animation.mp4").read_bytes() == b"old animation"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]


# ----------------------------------------------------------------------------- limits

@pytest.mark.parametrize("patch, fragment", [
    ("duration = 1e7\ndt = 1e-4\nrecord_every = 1000000000", "vehicle-substeps"),
    ("duration = 100.0\ndt = 0.01\nsubsteps = 100000000", "vehicle-substeps"),
    ("duration = 1e6\ndt = 0.01\nrecord_every = 1", "bytes of recorded time series"),
    ("duration = 1.0\ndt = 0.01\nrecord_every = 100000000000000000000", "must be an integer within"),
])
def test_work_budget_refusals_name_the_figure_the_limit_and_the_variable(tmp_path, capsys, patch, fragment):
    text = SMALL.replace("duration = 0.2\ndt = 0.01", patch)
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, text)), "--out", str(out)]) == 2
    line = one_error(capsys.readouterr().err, fragment)
    if "limit" in fragment or "substeps" in fragment or "bytes" in fragment:
        assert "limit" in line and "GYROAVOID_MAX_" in line
    assert not out.exists()


def test_a_limit_can_be_raised(tmp_path, capsys, monkeypatch):
    text = SMALL.replace("duration = 0.2", "duration = 0.2\nsubsteps = 10")
    monkeypatch.setenv("GYROAVOID_MAX_WORK", "100")
    assert main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o"), "--no-figure", "--no-replay"]) == 2
    line = one_error(capsys.readouterr().err, "20 controller periods x 10 substeps x 1 vehicle(s) = 200")
    assert "limit 100 (raise it with GYROAVOID_MAX_WORK=...)" in line
    monkeypatch.setenv("GYROAVOID_MAX_WORK", "1000")
    assert main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o"), "--no-figure", "--no-replay"]) == 0


def test_huge_fleets_are_refused_before_generation(tmp_path, capsys):
    for count in (20_000, 2_000_000_000):
        text = FLEET.replace("count = 4", f"count = {count}")
        assert main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
        one_error(capsys.readouterr().err, f"fleet.count: {count} vehicles, limit 5000 (raise it with "
                                           "GYROAVOID_MAX_VEHICLES=...)")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_devices_fifos_and_huge_files_are_refused(tmp_path, capsys, monkeypatch):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    assert main(["run", str(fifo)]) == 2
    one_error(capsys.readouterr().err, "not a regular file")
    assert main(["run", "/dev/zero"]) == 2
    one_error(capsys.readouterr().err, "not a regular file")
    assert main(["campaign", str(fifo)]) == 2
    one_error(capsys.readouterr().err, "not a regular file")
    big = write(tmp_path, "# " + "x" * 2000 + "\n" + SMALL, "big.toml")
    monkeypatch.setenv("GYROAVOID_MAX_INPUT", "1000")
    assert main(["run", str(big)]) == 2
    one_error(capsys.readouterr().err, "limit 1000 for a scenario file (raise it with GYROAVOID_MAX_INPUT=...)")


# ----------------------------------------------------------------------------- values

@pytest.mark.parametrize("patch, where", [
    ('params = { mass = 1e300 }', "vehicles[0].params.mass: must be a number within ±1e+09"),
    ('controller = { k_g = 1e300 }', "vehicles[0].controller.k_g: must be a number within"),
    ('velocity = [1e300, 0.0, 0.0]', "vehicles[0].velocity[0]: must be a number within"),
])
def test_extreme_values_are_refused_at_load_time(tmp_path, capsys, patch, where):
    text = SMALL.replace('model = "satellite"', f'model = "satellite"\n{patch}')
    assert main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    one_error(capsys.readouterr().err, where)


def test_a_diverging_run_stops_names_the_vehicle_and_time_exit_3_and_saves_what_it_has(tmp_path, capsys):
    text = SMALL.replace('model = "satellite"', 'model = "satellite"\nparams = { mass = 1e-300 }')
    out = tmp_path / "o"
    code = main(["run", str(write(tmp_path, text)), "--out", str(out), "--no-figure", "--no-replay"])
    err = capsys.readouterr().err
    if code == 0:   # finite all the way (a legitimate outcome): simulated to completion
        assert "Traceback" not in err
        return
    assert code == 3
    line = one_error(err, "the state of vehicle 'sat' became non-finite at t = ")
    if "the first evaluation" in line:   # nothing finite to save: nothing written
        assert "nothing was saved" in line and not out.exists()
        return
    assert "samples before are saved" in line
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"]["vehicle"] == "sat"
    assert main(["show", str(out), "--no-figure", "--no-replay"]) == 0   # what was saved is a valid run


def test_divergence_is_detected_from_the_recorded_state():
    from gyroavoid.simulation.simulator import _first_non_finite
    t = np.arange(5.0)
    pos = np.zeros((5, 2, 3))
    pos[3, 1, 2] = np.nan
    n, d = _first_non_finite(5, t, (pos,), (np.zeros((2, 3)),), ["a", "b"], 1.0)
    assert n == 3 and d == {"vehicle": "b", "time_s": 3.0, "samples_kept": 3}
    n, d = _first_non_finite(5, t, (np.zeros((5, 2, 3)),), (np.array([[0, 0, 0], [np.inf, 0, 0]]),), ["a", "b"], 1.0)
    assert n == 5 and d["vehicle"] == "b" and d["time_s"] == 5.0
    assert _first_non_finite(5, t, (np.zeros((5, 2, 3)),), (np.zeros((2, 3)),), ["a", "b"], 1.0) == (5, None)


def test_goal_inside_an_obstacle_is_refused(tmp_path, capsys):
    text = SMALL.replace("goal = { position = [0.0, 0.0, 0.0]", "goal = { position = [-1.5, 0.0, 0.0]")
    assert main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    one_error(capsys.readouterr().err, "vehicles[0].goal.position: the goal of 'sat' lies inside obstacle obstacles[0]")


# ----------------------------------------------------------------------------- overrides

FLEET = """
name = "fl"
duration = 0.2
dt = 0.01
[fleet]
count = 4
model = "satellite"
start = { kind = "grid", spacing = 3.0, center = [0.0, 0.0, 0.0] }
formation = { kind = "grid", spacing = 1.5, center = [0.0, 0.0, 0.0] }
"""


def test_set_applies_to_fleets_and_unmatched_overrides_are_errors(tmp_path):
    from gyroavoid.errors import ScenarioError
    from gyroavoid.scenarios import load_scenario
    f = write(tmp_path, FLEET)
    sc = load_scenario(f, overrides=["controller.k_g=123.0", "name=renamed"])
    assert sc.name == "renamed"
    assert {v.controller.k_g for v in sc.vehicles} == {123.0}
    assert [v.name for v in sc.vehicles] == [v.name for v in load_scenario(f).vehicles]
    with pytest.raises(ScenarioError, match=r"position: matches nothing in this scenario: the scenario's \[fleet\]"):
        load_scenario(f, overrides=["position=[0, 0, 1]"])
    single = write(tmp_path, SMALL, "single.toml")
    sc = load_scenario(single, overrides=["name=other", "vehicles[0].name=v9"])
    assert sc.name == "other" and sc.vehicles[0].name == "v9"


def test_compare_on_a_fleet_varies_the_rows(tmp_path, capsys):
    f = write(tmp_path, FLEET)
    assert main(["compare", str(f), "--vary", "params.mass=10.0,1000.0"]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| params.mass")]
    assert len(rows) == 8
    assert rows[0].split("|")[3:] != rows[4].split("|")[3:]


# ----------------------------------------------------------------------------- campaigns

CAMPAIGN = """
name = "{name}"
model = "satellite"
methods = ["none"]
seeds = {seeds}
[run]
duration = 1.0
[[scenes]]
kind = "trap"
"""


@pytest.mark.parametrize("name", ["../../x", "/abs/path", ".hidden", "a/b", ""])
def test_campaign_names_cannot_escape(tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    spec = write(tmp_path, CAMPAIGN.format(name=name, seeds=1), "c.toml")
    before = snapshot(tmp_path)
    assert main(["campaign", str(spec), "--no-progress"]) == 2
    one_error(capsys.readouterr().err, "name:")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("seeds, fragment", [
    ("1000000000000000000", "seeds: 1e+18 runs (seeds x scene grid x methods x controller grid), limit 200000"),
    ("4000000", "seeds: 4000000 runs (seeds x scene grid x methods x controller grid), limit 200000 (raise it with GYROAVOID_MAX_RUNS=...)"),
    ("{ start = 0, count = 4000000 }", "seeds.count: 4000000 runs"),
])
def test_campaign_seed_counts_are_bounded_before_anything(tmp_path, capsys, seeds, fragment):
    spec = write(tmp_path, CAMPAIGN.format(name="c", seeds=seeds), "c.toml")
    assert main(["campaign", str(spec), "--db", str(tmp_path / "c.sqlite")]) == 2
    one_error(capsys.readouterr().err, fragment)
    assert not (tmp_path / "c.sqlite").exists()


@pytest.mark.parametrize("expr, fragment", [
    ("9 ** 9 ** 10", "OverflowError"),
    ("2 ** 100000", "OverflowError"),
    ("(" * 300 + "1" + ")" * 300, "expr"),
    ("1+" * 300 + "1", "902 syntax nodes, limit 200"),
])
def test_campaign_expressions_are_bounded(tmp_path, capsys, expr, fragment):
    text = CAMPAIGN.format(name="c", seeds=1) + f'\n[params]\nmass = {{ expr = "{expr}" }}\n'
    spec = write(tmp_path, text, "c.toml")
    assert main(["campaign", str(spec), "--db", str(tmp_path / "c.sqlite")]) == 2
    one_error(capsys.readouterr().err, fragment)


@pytest.mark.parametrize("content", [b"not a database at all, just text" * 10, b"SQLite format 3\x00" + b"\x00" * 50])
def test_a_corrupt_database_is_one_line_before_anything(tmp_path, capsys, content):
    db = tmp_path / "c.sqlite"
    db.write_bytes(content)
    spec = write(tmp_path, CAMPAIGN.format(name="c", seeds=1), "c.toml")
    assert main(["campaign", str(spec), "--db", str(db), "--no-progress"]) == 2
    one_error(capsys.readouterr().err, str(db))
    assert main(["report", str(db)]) == 2
    one_error(capsys.readouterr().err, str(db))
    assert db.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.sqlite", "c.toml"]


def test_a_truncated_database_is_one_line(tmp_path, capsys):
    db = tmp_path / "c.sqlite"
    conn = sqlite3.connect(db)
    conn.execute("CREATE TABLE runs (hash TEXT PRIMARY KEY, x TEXT)")
    conn.executemany("INSERT INTO runs VALUES (?, ?)", [(str(i), "y" * 500) for i in range(500)])
    conn.commit()
    conn.close()
    db.write_bytes(db.read_bytes()[: db.stat().st_size // 3])
    assert main(["report", str(db)]) == 2
    one_error(capsys.readouterr().err, str(db))


def test_an_unreachable_scheduler_is_one_line_within_seconds(tmp_path, capsys):
    pytest.importorskip("distributed")
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                         # nothing listens there now
    spec = write(tmp_path, CAMPAIGN.format(name="c", seeds=1), "c.toml")
    db = tmp_path / "c.sqlite"
    assert main(["campaign", str(spec), "--db", str(db), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    one_error(capsys.readouterr().err, f"nothing answers at 127.0.0.1:{port} within 3 s")
    assert not db.exists()


@pytest.mark.parametrize("greeting", [b"\xff" * 64, b"", b"HTTP/1.1 400 Bad Request\r\n\r\n"])
def test_a_scheduler_address_that_is_not_dask_is_one_line(tmp_path, capsys, greeting):
    import threading
    pytest.importorskip("distributed")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]

    def serve():
        try:
            conn, _ = srv.accept()
            conn.sendall(greeting)
            conn.recv(1)
            conn.close()
        except OSError:
            pass
    threading.Thread(target=serve, daemon=True).start()
    spec = write(tmp_path, CAMPAIGN.format(name="c", seeds=1), "c.toml")
    db = tmp_path / "c.sqlite"
    assert main(["campaign", str(spec), "--db", str(db), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    one_error(capsys.readouterr().err, "is not a Dask scheduler")
    assert not db.exists()
    srv.close()


def test_a_real_scheduler_passes_the_check():
    distributed = pytest.importorskip("distributed")
    from gyroavoid.cli import _check_scheduler
    with distributed.LocalCluster(host="127.0.0.1", n_workers=0, processes=True, dashboard_address=None) as cluster:
        _check_scheduler(cluster.scheduler_address)


def test_two_processes_on_one_database_share_the_work(tmp_path):
    """Claims: a run claimed by a live process is left to it; a dead owner's claim is taken over."""
    from gyroavoid.campaign.storage import claim_run, new_owner, open_db, release_claims
    db = tmp_path / "c.sqlite"
    a, b = open_db(db), open_db(db)
    me, other = new_owner(), new_owner()
    assert claim_run(a, "h1", me)
    assert not claim_run(b, "h1", other)       # held by a live process (this one)
    assert claim_run(b, "h2", other)
    release_claims(b, other)
    assert claim_run(a, "h2", me)
    host = socket.gethostname()
    dead = f"{host}:999999999:00"
    a.execute("INSERT OR REPLACE INTO claims VALUES ('h3', ?, 1e18)", (dead,))
    assert claim_run(b, "h3", other)           # its owner is gone
    a.close()
    b.close()


def test_run_campaign_skips_runs_claimed_elsewhere(tmp_path):
    from gyroavoid.campaign import loads_campaign, read_rows, run_campaign
    from gyroavoid.campaign.storage import claim_run, open_db
    spec = loads_campaign(CAMPAIGN.format(name="c", seeds=3).replace("duration = 1.0", "duration = 0.5"))
    db = tmp_path / "c.sqlite"
    conn = open_db(db)
    assert claim_run(conn, spec.runs[0].hash, "elsewhere:1:aa")   # another host: assumed alive
    s = run_campaign(spec, db, progress=False)
    assert s.completed == len(spec.runs) - 1 and s.elsewhere == 1
    assert spec.runs[0].hash not in {r["hash"] for r in read_rows(db)}
    conn.close()


# ----------------------------------------------------------------------------- library inputs

def _controller():
    from gyroavoid.simulation import Goal, VehicleSpec
    from gyroavoid.simulation.standalone import AvoidanceController
    from gyroavoid.vehicles import SatelliteParams
    v = VehicleSpec(name="sat", params=SatelliteParams(), goal=Goal([0.0, 0.0, 0.0], np.eye(3), 0.01),
                    position=[-3.0, 0.0, 0.0])
    return AvoidanceController(v, dt=0.01)


@pytest.mark.parametrize("field, value, message", [
    ("position", [np.nan, 0.0, 0.0], "position: must be finite"),
    ("position", [0.0, np.inf, 0.0], "position: must be finite"),
    ("velocity", [np.nan, 0.0, 0.0], "velocity: must be finite"),
    ("rotation", np.zeros((3, 3)), "rotation: must be a rotation matrix"),
    ("rotation", 2 * np.eye(3), "rotation: must be a rotation matrix"),
    ("rotation", np.diag([1.0, 1.0, -1.0]), "rotation: must be a rotation matrix"),
    ("rotation", np.eye(3) + 1e-3, "rotation: must be a rotation matrix"),
    ("angular_velocity", [0.0, 0.0, np.nan], "angular_velocity: must be finite"),
])
def test_avoidance_controller_checks_its_inputs(field, value, message):
    ctrl = _controller()
    args = dict(position=[-3.0, 0.0, 0.0], velocity=[0.1, 0.0, 0.0], rotation=np.eye(3),
                angular_velocity=[0.0, 0.0, 0.0])
    args[field] = value
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        ctrl.update(0.0, **args)
    out = ctrl.update(0.0, [-3.0, 0.0, 0.0], [0.1, 0.0, 0.0], np.eye(3) + 1e-8 * np.eye(3), [0.0, 0.0, 0.0])
    assert np.all(np.isfinite(out.commands))      # within the stated tolerance: accepted


@pytest.mark.parametrize("obstacles, message", [
    ([1.0], r"obstacles\[0\]: must be a ProximityResult or a \(distance, normal\) pair, got float"),
    ([(1.0, [1.0, 0.0])], r"obstacles\[0\]: the normal must have 3 numbers"),
    ([(1.0, [1.0, 0.0, 0.0]), ("x", [1.0, 0.0, 0.0])], r"obstacles\[1\]: must be"),
    ([(1.0, [1.0, 0.0, 0.0], 3)], r"obstacles\[0\]: must be"),
    (3.0, r"obstacles: must be a list"),
    ([(np.nan, [1.0, 0.0, 0.0])], r"obstacles\[0\]: needs a finite distance"),
    ([(1.0, [0.0, 0.0, 0.0])], r"obstacles\[0\]: needs a finite distance and a finite, non-zero normal"),
])
def test_malformed_obstacle_entries_get_a_clear_error(obstacles, message):
    with pytest.raises(ValueError, match=message):
        _controller().update(0.0, [-3.0, 0.0, 0.0], [0.1, 0.0, 0.0], np.eye(3), [0.0, 0.0, 0.0], obstacles=obstacles)


@pytest.mark.parametrize("kw, message", [
    (dict(k_g=np.nan), "k_g must be a finite number"), (dict(k_g=-1.0), "k_g must be > 0"),
    (dict(k_g=np.inf), "k_g must be a finite number"), (dict(k_g=0.0), "k_g must be > 0"),
    (dict(v_max=np.nan), "v_max must be a finite number"), (dict(v_max=-2.0), "v_max must be > 0"),
    (dict(v_max=np.inf), "v_max must be a finite number"), (dict(distance=np.nan), "distance must be a finite"),
    (dict(k_g="5"), "k_g must be a finite number"), (dict(normal=[0.0, 0.0, 0.0]), "normal must be non-zero"),
    (dict(normal=[1.0, 2.0]), "arrays of 3 numbers"),
])
def test_gyroscopic_force_rejects_bad_gains_and_inputs(kw, message):
    from gyroavoid.control.gyroscopic import gyroscopic_force
    args = dict(velocity=[1.0, 0.0, 0.0], normal=[1.0, 0.5, 0.0], distance=1.0, k_g=1.0, v_max=1.0)
    args.update(kw)
    with pytest.raises(ValueError, match=message):
        gyroscopic_force(**args)


@pytest.mark.parametrize("scale", [1.0, 1e154, 1e200, 1e300, 1.7e308, 1e-200])
def test_gyroscopic_force_normalises_huge_and_tiny_normals(scale):
    from gyroavoid.control.gyroscopic import gyroscopic_force
    ref = gyroscopic_force([1.0, 0.0, 0.0], [1.0, 1.0, 0.0], 2.0, 3.0, 1.0)
    f = gyroscopic_force([1.0, 0.0, 0.0], [scale, scale, 0.0], 2.0, 3.0, 1.0)
    np.testing.assert_allclose(f, ref, rtol=1e-12)
    assert np.linalg.norm(ref) == pytest.approx(1.5)
