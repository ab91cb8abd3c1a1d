"""The ``gyroavoid`` command line: run / list / --version, exit codes and error reporting."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from conftest import small_scenario_toml
from gyroavoid.cli import main

SMALL = small_scenario_toml(2.0)

# open loop, heading straight into the sphere: collides within the 2 s
CRASH = SMALL.replace('name = "small"', 'name = "crash"').replace(
    'goal = {', 'velocity = [1.5, -0.2, 0.0]\ncontroller = { type = "none" }\ngoal = {')

BAD = SMALL.replace('model = "satellite"', 'model = "satellite"\nparams = { mass = -1.0 }')

METRIC_KEYS = {"scenario", "duration_s", "dt_s", "steps", "wall_time_s", "collided", "vehicles"}
VEHICLE_KEYS = {"name", "collided", "first_collision_time_s", "min_clearance_m", "final_position_error_m",
                "final_attitude_error_deg", "final_speed_m_s", "time_to_goal_s", "path_length_m",
                "control_effort", "avoidance_active_fraction"}

HAVE_FIGURE = importlib.util.find_spec("gyroavoid.visualization.figure") is not None


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def single_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("gyroavoid: error: "), err
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------- run

def test_run_writes_metrics_trajectory_and_figure(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out)]) == 0
    stdout = capsys.readouterr().out

    m = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(m)
    assert m["scenario"] == "small" and m["dt_s"] == 0.01 and m["steps"] == 200
    assert m["duration_s"] == pytest.approx(2.0) and m["collided"] is False
    (v,) = m["vehicles"]
    assert VEHICLE_KEYS <= set(v)
    assert v["name"] == "sat" and v["collided"] is False and v["first_collision_time_s"] is None
    assert v["min_clearance_m"] > 0 and v["path_length_m"] > 0

    with np.load(out / "trajectory.npz", allow_pickle=False) as z:
        T = z["t"].shape[0]
        assert z["t"].shape == (T,) and T >= 200
        assert z["position"].shape == (T, 1, 3)
        assert z["velocity"].shape == (T, 1, 3)
        assert z["quaternion"].shape == (T, 1, 4)
        assert z["angular_velocity"].shape == (T, 1, 3)
        assert z["clearance"].shape == (T, 1)
        assert z["controls"].shape[:2] == (T, 1)
        np.testing.assert_allclose(z["position"][0, 0], [-3.0, 0.2, 0.0])
        np.testing.assert_allclose(np.linalg.norm(z["quaternion"], axis=-1), 1.0)

    lines = stdout.strip().splitlines()
    assert lines[0].startswith("small: simulated 2 s in 200 steps")
    sat = next(line for line in lines if line.strip().startswith("sat:"))
    for part in ("collided no", "min clearance", "position error", "attitude error", "time to goal"):
        assert part in sat
    assert lines[-1] == f"results: {out}"

    assert HAVE_FIGURE      # no silent skip: the figure module must exist
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_default_directory_and_builtin_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, SMALL, "small.toml")
    assert main(["run", "small.toml", "--no-figure"]) == 0
    out = tmp_path / "runs" / "small"
    assert (out / "metrics.json").is_file() and (out / "trajectory.npz").is_file()
    assert not (out / "figure.png").exists()
    assert capsys.readouterr().out.strip().endswith(f"results: {Path('runs') / 'small'}")


def test_run_with_collision_exits_zero(tmp_path, capsys):
    out = tmp_path / "crash"
    assert main(["run", str(write(tmp_path, CRASH)), "--out", str(out), "--no-figure"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["collided"] is True and m["vehicles"][0]["first_collision_time_s"] > 0
    assert "collided yes (t = " in capsys.readouterr().out


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("text, fragment", [
    (BAD, "vehicles[0].params.mass: must be a finite number > 0, got -1.0"),
    (SMALL + "oops = = 1\n", f"invalid TOML at line {SMALL.count(chr(10)) + 1}, column 8: "),
    (SMALL.replace("position = [-3.0, 0.2, 0.0]", "position = [-1.5, 0.2, 0.0]"),
     "vehicles[0].position: the vehicle starts inside obstacle obstacles[0]"),
    (SMALL.replace('model = "satellite"', 'model = "satellite"\nparams = { allocation = '
                   '[[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1]] }'),
     "vehicles[0].params.allocation: matrix B has rank 3"),
])
def test_bad_scenario_exit_2_one_line_nothing_written(tmp_path, capsys, monkeypatch, text, fragment):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, text, "bad.toml")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert main(["run", str(path)]) == 2          # default directory
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 2 and lines[0] == lines[1]
    line = single_error_line(lines[0])
    assert line.startswith(f"gyroavoid: error: {path}: ")
    assert fragment in line
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_missing_file_and_unknown_name(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    line = single_error_line(capsys.readouterr().err)
    assert line == f"gyroavoid: error: scenario file not found: {tmp_path / 'missing.toml'}"
    assert main(["run", "no-such-scenario", "--out", str(out)]) == 2
    line = single_error_line(capsys.readouterr().err)
    assert "unknown scenario 'no-such-scenario'" in line and "paper-satellite" in line
    assert not out.exists()


def test_out_is_a_file(tmp_path, capsys):
    out = write(tmp_path, "x", "not-a-dir")
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out)]) == 2
    assert "exists and is not a directory" in single_error_line(capsys.readouterr().err)
    assert out.read_text() == "x"


def test_library_set_up_error_is_reported(tmp_path, capsys, monkeypatch):
    """ValueError/AllocationError raised by the packing during set-up → exit 2, one line."""
    import gyroavoid.simulation.world as world
    from gyroavoid.dynamics.actuators import AllocationError

    def broken(scenario):
        raise AllocationError("vehicles[sat].params.allocation: matrix B has rank 5")

    monkeypatch.setattr(world, "pack_world", broken)
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out)]) == 2
    assert "params.allocation: matrix B has rank 5" in single_error_line(capsys.readouterr().err)
    assert not out.exists()


def test_internal_errors_are_one_line_exit_1_and_not_hidden(tmp_path, monkeypatch, capsys):
    """A bug is reported in one line (exit 1), never as a traceback; GYROAVOID_TRACEBACK=1 re-raises it."""
    import gyroavoid.simulation as simulation

    def boom(scenario):
        raise RuntimeError("internal bug")

    monkeypatch.setattr(simulation, "simulate", boom)
    args = ["run", str(write(tmp_path, SMALL)), "--out", str(tmp_path / "out")]
    assert main(args) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("gyroavoid: internal error: RuntimeError: internal bug") and "\n" not in err
    assert not (tmp_path / "out").exists()
    monkeypatch.setenv("GYROAVOID_TRACEBACK", "1")
    with pytest.raises(RuntimeError, match="internal bug"):
        main(args)


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    assert "required: COMMAND" in capsys.readouterr().err
    assert main(["frobnicate"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert "SCENARIO" in capsys.readouterr().err
    assert main(["list", "--bogus"]) == 2


# --------------------------------------------------------------------------- list / version

def test_list(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    paper = [line for line in lines if line.split()[0] == "paper-satellite"]
    assert len(paper) == 1
    assert paper[0].endswith("Fig. 2: the 10-thruster satellite steers around a sphere and stabilises at the origin")


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"gyroavoid {version('gyroavoid')}"


def test_help(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "run" in out and "list" in out


# --------------------------------------------------------------------------- real processes

def _commands():
    cmds = [[sys.executable, "-m", "gyroavoid.cli"]]
    script = Path(sys.executable).with_name("gyroavoid")
    if script.is_file() and os.access(script, os.X_OK):
        cmds.append([str(script)])
    return cmds


@pytest.mark.parametrize("cmd", _commands(), ids=lambda c: Path(c[-1]).name)
def test_subprocess_bad_file(tmp_path, cmd):
    path = write(tmp_path, BAD, "bad.toml")
    out = tmp_path / "out"
    proc = subprocess.run(cmd + ["run", str(path), "--out", str(out)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 2, proc.stderr
    line = single_error_line(proc.stderr)
    assert "vehicles[0].params.mass" in line
    assert proc.stdout == ""
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_subprocess_list_and_version():
    cmd = _commands()[-1]
    proc = subprocess.run(cmd + ["list"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "paper-satellite" in proc.stdout
    proc = subprocess.run(cmd + ["--version"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == f"gyroavoid {version('gyroavoid')}"


def test_run_without_the_figure_module(tmp_path, capsys, monkeypatch):
    """If the figure module cannot be imported the run still completes, with a warning."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "figure.png").write_bytes(b"stale")
    monkeypatch.setitem(sys.modules, "gyroavoid.visualization.figure", None)   # import → ModuleNotFoundError
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "gyroavoid: warning: figure not written" in captured.err
    assert (out / "metrics.json").is_file() and not (out / "figure.png").exists()


def test_rerun_overwrites_results_and_drops_a_stale_figure(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("{}")
    (out / "figure.png").write_bytes(b"stale")
    assert main(["run", str(write(tmp_path, SMALL)), "--out", str(out), "--no-figure"]) == 0
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "small"
    assert not (out / "figure.png").exists()
