"""scene.json, load_run and ``gyroavoid show``: a saved run is drawn again without simulating."""
from __future__ import annotations

import json

import numpy as np
import pytest

from _viz_helpers import synthetic_run
from conftest import small_scenario_toml
from gyroavoid.cli import main
from gyroavoid.geometry import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Sphere, quat_to_matrix
from gyroavoid.simulation import Goal, ObstacleSpec, Scenario, VehicleSpec
from gyroavoid.simulation.scene_io import (RunLoadError, Scene, describe_scenario, load_run, scene_from_dict,
                                           scene_to_dict)
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams

ROT = quat_to_matrix([0.8, 0.3, -0.4, 0.3])


def _shapes_scenario():
    obstacles = [
        ObstacleSpec(Sphere(0.6), [-1.6, 0.0, 0.0], name="sphere"),
        ObstacleSpec(Box((0.6, 0.8, 0.5)), [-1.0, 1.8, 0.5], ROT, name="box"),
        ObstacleSpec(Cylinder(0.3, 1.2), [0.5, -1.5, 0.0], ROT, name="cylinder"),
        ObstacleSpec(Capsule(0.25, 0.8), [-2.5, -1.8, -0.6]),
        ObstacleSpec(Ellipsoid((0.5, 0.3, 0.2)), [1.5, 1.0, -0.5], ROT, name="ellipsoid"),
        ObstacleSpec(ConvexHull(np.random.default_rng(1).normal(size=(12, 3))), [3.0, 0, 0], appears_at=1.5),
    ]
    vehicles = [VehicleSpec(name="sat", params=SatelliteParams(), goal=Goal(np.zeros(3), np.eye(3), 0.01),
                            position=[-3.0, 0.4, 0.1], attitude=ROT),
                VehicleSpec(name="quad", params=QuadrotorParams(rotor_speed_max=1200.0),
                            goal=Goal([1.0, 2.0, 3.0]), position=[0, 3, 1])]
    return Scenario(name="all shapes", vehicles=vehicles, obstacles=obstacles, duration=2.0, dt=0.01,
                    description="every shape")


def test_scene_round_trip():
    sc = _shapes_scenario()
    d = json.loads(json.dumps(scene_to_dict(sc)))
    scene = scene_from_dict(d)
    assert isinstance(scene, Scene) and scene.name == "all shapes" and scene.description == "every shape"
    assert scene.duration == 2.0 and scene.dt == 0.01
    live = describe_scenario(sc)
    for a, b in zip(scene.obstacles, sc.obstacles):
        assert type(a.shape) is type(b.shape) and a.shape == b.shape
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.attitude, b.attitude)
        assert a.appears_at == b.appears_at and a.name == b.name
    sat, quad = scene.vehicles
    assert sat.name == "sat" and sat.model == "satellite" and sat.fully_actuated and sat.n_controls == 10
    assert sat.control_unit == "N" and sat.control_limits is None and sat.shape == Box((0.3, 0.3, 0.3))
    np.testing.assert_array_equal(sat.goal.attitude, np.eye(3))
    assert sat.goal.tolerance == 0.01 and sat.controller.detection_range == 2.0
    assert quad.model == "quadrotor" and not quad.fully_actuated and quad.n_controls == 4
    assert quad.control_name == "rotor speed" and quad.control_unit == "rad/s"
    assert quad.control_limits == (0.0, 1200.0) and quad.goal.attitude is None
    assert scene_to_dict(scene) == scene_to_dict(live)
    with pytest.raises(ValueError):
        scene_from_dict({**d, "format": "something else"})


def test_saved_run_loads_with_the_renderers_attributes(tmp_path):
    res = synthetic_run(duration=1.0)
    res.save(tmp_path)
    assert {"metrics.json", "trajectory.npz", "scene.json"} <= {p.name for p in tmp_path.iterdir()}
    run = load_run(tmp_path)
    for key in ("t", "position", "velocity", "clearance", "controls", "avoidance_weight", "lyapunov"):
        got, want = getattr(run, key), getattr(res, key)
        np.testing.assert_allclose(got, want[..., :got.shape[-1]] if key == "controls" else want)
    np.testing.assert_allclose(run.rotation, res.rotation, atol=1e-12)
    assert run.vehicle_names == ["v0", "v1"] and run.scenario.name == "synthetic replay"
    assert len(run.scenario.obstacles) == 3 and run.metrics["scenario"] == "synthetic replay"


def _run_dir(tmp_path):
    out = tmp_path / "run"
    synthetic_run(duration=2.0).save(out)
    return out


def test_show_renders_without_simulating(tmp_path, capsys, monkeypatch):
    out = _run_dir(tmp_path)
    import gyroavoid.simulation as simulation
    import gyroavoid.simulation.simulator as simulator

    def boom(*a, **k):
        raise AssertionError("show must not simulate")
    monkeypatch.setattr(simulation, "simulate", boom)
    monkeypatch.setattr(simulator, "simulate", boom)
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "figure:" in text and "replay:" in text
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<html" in (out / "replay.html").read_bytes()[:200]
    assert not (out / "animation.mp4").exists()
    sizes = {n: (out / n).stat().st_size for n in ("figure.png", "replay.html")}
    blobs = {n: (out / n).read_bytes() for n in sizes}
    for n in sizes:
        (out / n).unlink()
    assert main(["show", str(out), "--animate", "--fps", "5", "--speed", "4"]) == 0
    for n in sizes:                                   # re-created, identical
        assert (out / n).stat().st_size == sizes[n] and (out / n).read_bytes() == blobs[n]
    assert (out / "animation.mp4").is_file()
    # an animation already there is re-rendered by a plain 'show'; --no-figure / --no-replay skip
    (out / "figure.png").unlink()
    page = (out / "replay.html").read_bytes()
    assert main(["show", str(out), "--no-figure", "--no-replay", "--animation-format", "gif", "--fps", "4"]) == 0
    assert (out / "animation.mp4").is_file() and not (out / "figure.png").exists()
    assert (out / "replay.html").read_bytes() == page   # not re-rendered, and not deleted: a view of this same run


SMALL = small_scenario_toml(1.0)


def test_run_then_show_after_the_scenario_file_is_gone(tmp_path, capsys):
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "replay:" in printed and printed.strip().splitlines()[-1] == f"results: {out}"
    first = {n: (out / n).read_bytes() for n in ("figure.png", "replay.html", "scene.json")}
    scenario.unlink()
    (out / "figure.png").unlink()
    (out / "replay.html").unlink()
    assert main(["show", str(out)]) == 0
    for n, blob in first.items():
        assert (out / n).read_bytes() == blob, n     # same size and content as the run wrote
    # --no-replay on a new run removes the stale page; an earlier animation is removed too
    (out / "animation.gif").write_bytes(b"stale")
    scenario.write_text(SMALL)
    assert main(["run", str(scenario), "--out", str(out), "--no-replay"]) == 0
    assert not (out / "replay.html").exists() and not (out / "animation.gif").exists()


def _bad_dirs(tmp_path):
    good = _run_dir(tmp_path)
    cases = {"missing": tmp_path / "nope"}
    f = tmp_path / "file"
    f.write_text("x")
    cases["file"] = f
    empty = tmp_path / "empty"
    empty.mkdir()
    cases["empty"] = empty
    for name, damage in [("no-scene", lambda d: (d / "scene.json").unlink()),
                         ("bad-scene", lambda d: (d / "scene.json").write_text("{not json")),
                         ("wrong-scene", lambda d: (d / "scene.json").write_text('{"format": "gyroavoid-scene"}')),
                         ("bad-npz", lambda d: (d / "trajectory.npz").write_bytes(b"garbage")),
                         ("bad-metrics", lambda d: (d / "metrics.json").write_text("[1,"))]:
        d = tmp_path / name
        d.mkdir()
        for p in good.iterdir():
            (d / p.name).write_bytes(p.read_bytes())
        damage(d)
        cases[name] = d
    return cases


@pytest.mark.parametrize("command", ["show", "animate"])
def test_bad_dir_exit_2_one_line(tmp_path, capsys, command):
    for name, d in _bad_dirs(tmp_path).items():
        assert main([command, str(d)]) == 2, name
        cap = capsys.readouterr()
        err = cap.err.strip()
        assert err.startswith("gyroavoid: error: ") and "\n" not in err, (name, err)
        assert str(d) in err and cap.out == ""
        if d.is_dir():
            assert not (d / "figure.png").exists() and not (d / "replay.html").exists()
    with pytest.raises(RunLoadError, match="no scene.json"):
        load_run(tmp_path / "no-scene")
