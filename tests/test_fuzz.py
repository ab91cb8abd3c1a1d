"""Property-based fuzzing (issue 14) of scenario files and library calls.

Every generated input either loads (and, within a small work budget, simulates to the end or
stops with a reported divergence) or is refused with the documented exception and a one-line
message: ScenarioError for scenario tables, ValueError for the library calls, RunLoadError for
saved run folders. Nothing else may escape. Bounds: examples are capped (``max_examples``), runs
by a work budget of 5000 vehicle-substeps each; no wall-clock deadline.
"""
from __future__ import annotations

import copy
import json
import math
import shutil
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gyroavoid.errors import ScenarioError
from gyroavoid.scenarios.loader import scenario_from_dict

FUZZ = settings(max_examples=150, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

BASE = tomllib.loads("""
name = "fuzz"
duration = 0.05
dt = 0.01
[[vehicles]]
name = "sat"
model = "satellite"
position = [-3.0, 0.2, 0.0]
velocity = [0.1, 0.0, 0.0]
attitude = [1.0, 0.0, 0.0, 0.0]
goal = { position = [0.0, 0.0, 0.0], attitude = [1.0, 0.0, 0.0, 0.0], tolerance = 0.05 }
controller = { k_g = 5.0, detection_range = 2.0 }
params = { mass = 10.0 }
[[obstacles]]
type = "sphere"
radius = 0.5
position = [-1.5, 0.0, 0.0]
appears_at = 0.0
""")

LEAVES = [("name",), ("duration",), ("dt",), ("substeps",), ("record_every",), ("stop_on_collision",),
          ("vehicles", 0, "name"), ("vehicles", 0, "model"), ("vehicles", 0, "position"), ("vehicles", 0, "position", 0),
          ("vehicles", 0, "velocity", 1), ("vehicles", 0, "attitude"), ("vehicles", 0, "attitude", 0),
          ("vehicles", 0, "goal"), ("vehicles", 0, "goal", "position", 2), ("vehicles", 0, "goal", "tolerance"),
          ("vehicles", 0, "controller", "k_g"), ("vehicles", 0, "controller", "detection_range"),
          ("vehicles", 0, "controller", "type"), ("vehicles", 0, "params", "mass"), ("vehicles", 0, "params", "inertia"),
          ("vehicles", 0, "shape"), ("vehicles", 0, "sensor"), ("vehicles",), ("obstacles", 0, "radius"),
          ("obstacles", 0, "type"), ("obstacles", 0, "position"), ("obstacles", 0, "appears_at"), ("obstacles",),
          ("environment",), ("fleet",), ("latching",), ("extra_key",)]

finite = st.floats(allow_nan=False, allow_infinity=False)
numbers = st.one_of(finite, st.floats(), st.integers(), st.integers(min_value=-10**30, max_value=10**30),
                    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, -1e300, 1e9, 1e-9, float("nan"), float("inf")]))
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=20),
                    st.sampled_from(["sphere", "box", "satellite", "quadrotor", "gyroscopic", "none", "grid"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                       st.dictionaries(st.sampled_from(
                                                           ["type", "radius", "size", "count", "kind", "position",
                                                            "gravity", "orbit_rate", "model", "x"]), inner, max_size=4)),
                      max_leaves=12)


def _set(data, path, value):
    target = data
    for k in path[:-1]:
        if isinstance(target, dict):
            target = target.setdefault(k, {})
        elif isinstance(target, list) and isinstance(k, int) and k < len(target):
            target = target[k]
        else:
            return
    last = path[-1]
    if isinstance(target, dict):
        target[last] = value
    elif isinstance(target, list) and isinstance(last, int) and last < len(target):
        target[last] = value


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(LEAVES), values), min_size=1, max_size=4))
def test_scenario_tables_load_or_are_refused_in_one_line(edits):
    from gyroavoid.simulation import simulate
    data = copy.deepcopy(BASE)
    for path, value in edits:
        _set(data, path, value)
    try:
        sc = scenario_from_dict(data)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(err)
        return
    work = sc.n_steps * sc.substeps * len(sc.vehicles)
    if work <= 5000 and not sc.obstacles[5:]:
        res = simulate(sc)
        if "diverged" not in res.metrics:
            assert np.all(np.isfinite(res.position)) and np.all(np.isfinite(res.velocity))


@FUZZ
@given(st.lists(numbers, min_size=3, max_size=3), st.lists(numbers, min_size=3, max_size=3), numbers, numbers, numbers)
def test_gyroscopic_force_returns_a_finite_force_or_refuses(v, n, d, k_g, v_max):
    from gyroavoid.control.gyroscopic import gyroscopic_force
    try:
        f = gyroscopic_force(v, n, d, k_g, v_max)
    except ValueError as err:
        assert str(err).startswith("gyroscopic_force: ") and "\n" not in str(err)
        return
    assert f.shape == (3,)
    speed = float(np.linalg.norm(np.asarray(v, float)))
    if speed < 1e100 and float(k_g) * float(v_max) < 1e100:
        assert np.all(np.isfinite(f))
        assert abs(float(f @ np.asarray(v, float))) <= 1e-9 * max(1.0, np.linalg.norm(f) * speed)   # no work


@pytest.fixture(scope="module")
def controller_factory():
    from gyroavoid.simulation import Goal, VehicleSpec
    from gyroavoid.simulation.standalone import AvoidanceController
    from gyroavoid.vehicles import SatelliteParams
    v = VehicleSpec(name="sat", params=SatelliteParams(), goal=Goal([0.0, 0.0, 0.0], np.eye(3), 0.01),
                    position=[-3.0, 0.0, 0.0])
    return lambda: AvoidanceController(v, dt=0.01)


arrays3 = st.lists(st.one_of(st.floats(-1e3, 1e3), numbers), min_size=3, max_size=3)


@FUZZ
@given(arrays3, arrays3, st.one_of(st.just(None), st.lists(st.one_of(st.floats(-1.0, 1.0), numbers), min_size=9,
                                                            max_size=9)),
       arrays3, st.lists(st.one_of(st.tuples(numbers, arrays3), numbers, st.tuples(numbers), st.text(max_size=3)),
                         max_size=3))
def test_avoidance_controller_commands_or_refuses(controller_factory, x, v, R, w, obstacles):
    ctrl = controller_factory()
    rot = np.eye(3) if R is None else np.array(R, dtype=float).reshape(3, 3)
    try:
        out = ctrl.update(0.0, x, v, rot, w, obstacles=obstacles)
    except ValueError as err:
        assert str(err) and "\n" not in str(err)
        return
    small = all(abs(float(c)) <= 1e3 for c in list(x) + list(v) + list(w))
    if small:
        assert np.all(np.isfinite(out.commands)) and 0.0 <= out.avoidance_weight <= 1.0


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    from gyroavoid.simulation import simulate
    d = tmp_path_factory.mktemp("saved") / "run"
    simulate(scenario_from_dict(BASE)).save(d)
    return d


json_values = st.recursive(st.one_of(st.none(), st.booleans(), numbers.filter(
    lambda x: not isinstance(x, float) or math.isfinite(x)), st.text(max_size=10)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=10)
SCENE_PATHS = [("name",), ("vehicles",), ("vehicles", 0, "attitude"), ("vehicles", 0, "position"),
               ("vehicles", 0, "n_controls"), ("vehicles", 0, "shape"), ("vehicles", 0, "goal"),
               ("vehicles", 0, "detection_range"), ("obstacles", 0, "shape", "radius"), ("obstacles", 0, "appears_at"),
               ("obstacles",), ("format",), ("version",), ("duration",)]
METRIC_PATHS = [("vehicles",), ("vehicles", 0, "min_clearance_m"), ("vehicles", 0, "collided"), ("duration_s",),
                ("vehicles", 0, "time_to_goal_s")]


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["scene.json", "metrics.json"]), st.integers(0, 100), json_values),
                min_size=1, max_size=3))
def test_tampered_run_folders_load_or_are_refused(tmp_path_factory, saved_run, edits):
    from gyroavoid.simulation.scene_io import RunLoadError, load_run
    d = tmp_path_factory.mktemp("t") / "run"
    shutil.copytree(saved_run, d)
    for name, k, value in edits:
        paths = SCENE_PATHS if name == "scene.json" else METRIC_PATHS
        data = json.loads((d / name).read_text())
        _set(data, paths[k % len(paths)], value)
        (d / name).write_text(json.dumps(data))
    try:
        run = load_run(d)
    except RunLoadError as err:
        assert "\n" not in str(err)
        return
    assert np.all(np.isfinite(run.rotation))
