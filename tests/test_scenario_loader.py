"""Scenario TOML loading: the built-in scenario, the data model it builds, and every
validation error (one line, naming the field path)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from gyroavoid.control.config import ControllerConfig
from gyroavoid.errors import ScenarioError
from gyroavoid.geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Sphere
from gyroavoid.geometry.so3 import quat_to_matrix
from gyroavoid.scenarios import (builtin_files, list_builtin, load_builtin, load_scenario, load_scenario_file,
                                 loads_scenario, scenario_from_dict)
from gyroavoid.simulation.spec import Scenario
from gyroavoid.vehicles import MODELS, SatelliteParams

HEAD = """
name = "t"
description = "a test"
duration = 1.0
dt = 0.01
"""

VEHICLE = """
[[vehicles]]
name = "a"
model = "satellite"
position = [-3.0, 0.0, 0.0]
goal = { position = [0.0, 0.0, 0.0] }
"""

SECOND = """
[[vehicles]]
name = "b"
model = "satellite"
position = [3.0, 0.0, 0.0]
goal = { position = [1.0, 0.0, 0.0] }
"""

SPHERE = """
[[obstacles]]
type = "sphere"
radius = 0.5
position = [0.0, 2.0, 0.0]
"""


def scenario_text(head: str = HEAD, vehicle_extra: str = "", obstacles: str = "", second_extra: str | None = None,
                  environment: str = "") -> str:
    """HEAD, optional [environment], vehicles[0] (+ extra keys), optional vehicles[1], obstacles."""
    text = head + environment + VEHICLE + vehicle_extra
    if second_extra is not None:
        text += SECOND + second_extra
    return text + obstacles


def error_of(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        loads_scenario(text)
    err = info.value
    assert "\n" not in str(err), f"message is not one line: {err!r}"
    return err


# --------------------------------------------------------------------------- the built-in scenario

def test_paper_satellite_fields():
    s = load_scenario("paper-satellite")
    assert isinstance(s, Scenario)
    assert s.name == "paper-satellite"
    assert s.description.startswith("Fig. 2:")
    assert s.duration == 60.0 and s.dt == 0.01 and s.n_steps == 6000
    assert s.substeps == 1 and s.record_every == 1 and s.stop_on_collision is False
    assert s.environment.orbit_rate == pytest.approx(0.0011) and s.environment.gravity is None
    (v,) = s.vehicles
    assert v.name == "satellite"
    assert isinstance(v.params, SatelliteParams) and v.params == SatelliteParams()
    np.testing.assert_array_equal(v.position, [-7.0, 0.5, 0.0])
    np.testing.assert_array_equal(v.velocity, np.zeros(3))
    np.testing.assert_array_equal(v.angular_velocity, np.zeros(3))
    q = np.array([0.8, 0.3, -0.4, 0.3])
    np.testing.assert_allclose(v.attitude, quat_to_matrix(q / np.linalg.norm(q)), atol=1e-6)
    np.testing.assert_array_equal(v.goal.position, np.zeros(3))
    np.testing.assert_allclose(v.goal.attitude, np.eye(3))
    assert v.goal.tolerance == 0.01
    assert v.controller == SatelliteParams().default_controller("paper")   # the file pins profile = "paper"
    assert v.shape == SatelliteParams().default_shape()
    (o,) = s.obstacles
    assert o.shape == Sphere(1.0) and o.name == "sphere" and o.appears_at == 0.0
    np.testing.assert_array_equal(o.position, [-3.5, 0.0, 0.0])
    np.testing.assert_array_equal(o.attitude, np.eye(3))


def test_paper_satellite_quaternion_is_unit_in_the_file():
    import tomllib
    f = next(f for f in builtin_files() if tomllib.loads(f.read_text())["name"] == "paper-satellite")
    q = tomllib.loads(f.read_text())["vehicles"][0]["attitude"]
    assert abs(math.sqrt(sum(x * x for x in q)) - 1.0) < 1e-6


def test_list_builtin_and_round_trip():
    items = list_builtin()
    assert ("paper-satellite",
            "Fig. 2: the 10-thruster satellite steers around a sphere and stabilises at the origin") in items
    names = [n for n, _ in items]
    assert len(names) == len(set(names)) and names == sorted(names)
    for name, desc in items:
        s = load_scenario(name)
        assert s.name == name and s.description == desc


@pytest.mark.parametrize("name", [n for n, _ in list_builtin()])
def test_every_builtin_loads(name):
    assert load_builtin(name).name == name


def test_load_by_path_str_and_pathlike(tmp_path, monkeypatch):
    f = tmp_path / "my.toml"
    f.write_text(scenario_text())
    for arg in (str(f), f):
        s = load_scenario(arg)
        assert s.name == "t" and s.description == "a test"
    assert load_scenario_file(f).vehicles[0].name == "a"
    # a bare word that is not a built-in but is an existing file is read as a file
    bare = tmp_path / "bare"
    bare.write_text(scenario_text())
    monkeypatch.chdir(tmp_path)
    assert load_scenario("bare").name == "t"


def test_builtin_file_by_path_round_trip():
    f = next(iter(builtin_files()))
    assert load_scenario(str(f)).name == load_scenario(load_scenario(str(f)).name).name


# --------------------------------------------------------------------------- what the loader builds

def test_defaults_and_merging():
    s = loads_scenario(scenario_text(vehicle_extra="""
controller = { k_g = 3.0, K_R = 0.5, K_omega = [0.1, 0.2, 0.3], activation = "smooth" }
params = { mass = 6, inertia = [0.1, 0.2, 0.3] }
shape = { type = "sphere", radius = 0.2 }
velocity = [0.1, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 0.2]
"""))
    v = s.vehicles[0]
    default = SatelliteParams(mass=6.0, inertia=(0.1, 0.2, 0.3)).default_controller()   # safe gains scale with mass
    assert v.controller == dataclasses.replace(default, k_g=3.0, K_R=(0.5, 0.5, 0.5), K_omega=(0.1, 0.2, 0.3),
                                               activation="smooth")
    assert v.controller.k_x == default.k_x          # merged over the model's default
    assert v.params == SatelliteParams(mass=6.0, inertia=(0.1, 0.2, 0.3))
    assert isinstance(v.params.mass, float)
    assert v.shape == Sphere(0.2)
    np.testing.assert_array_equal(v.velocity, [0.1, 0, 0])
    np.testing.assert_array_equal(v.angular_velocity, [0, 0, 0.2])
    assert v.goal.attitude is None and v.goal.tolerance == 0.05
    assert s.environment.gravity is None and s.environment.orbit_rate is None
    assert s.obstacles == ()


def test_top_level_options_and_gravity():
    head = HEAD + "substeps = 2\nrecord_every = 5\nstop_on_collision = true\n"
    s = loads_scenario(scenario_text(head=head, environment="[environment]\ngravity = [0.0, 0.0, -9.81]\n"))
    assert (s.substeps, s.record_every, s.stop_on_collision) == (2, 5, True)
    np.testing.assert_array_equal(s.environment.gravity, [0, 0, -9.81])


def test_vehicle_name_defaults_to_index():
    text = HEAD + VEHICLE.replace('name = "a"\n', "")
    assert loads_scenario(text).vehicles[0].name == "vehicle0"


def test_every_obstacle_type():
    obstacles = """
[[obstacles]]
type = "sphere"
radius = 0.5
position = [0.0, 3.0, 0.0]
name = "rock"
[[obstacles]]
type = "box"
size = [1.0, 2.0, 3.0]
position = [0.0, -4.0, 0.0]
attitude = [0.0, 0.0, 0.0, 1.0]
[[obstacles]]
type = "cylinder"
radius = 0.3
length = 2.0
position = [3.0, 3.0, 0.0]
appears_at = 0.5
[[obstacles]]
type = "capsule"
radius = 0.3
length = 1.0
position = [3.0, -3.0, 0.0]
[[obstacles]]
type = "ellipsoid"
radii = [0.5, 1.0, 1.5]
position = [0.0, 0.0, 4.0]
[[obstacles]]
type = "convex"
points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
position = [0.0, 0.0, -4.0]
[[obstacles]]
type = "hexagonal_prism"
circumradius = 0.5
thickness = 0.1
position = [6.0, 0.0, 0.0]
"""
    obs = loads_scenario(scenario_text(obstacles=obstacles)).obstacles
    assert [type(o.shape) for o in obs] == [Sphere, Box, Cylinder, Capsule, Ellipsoid, ConvexHull, ConvexHull]
    assert obs[0].shape == Sphere(0.5) and obs[0].name == "rock"
    assert obs[1].shape == Box((1.0, 2.0, 3.0))
    np.testing.assert_allclose(obs[1].attitude, np.diag([-1.0, -1.0, 1.0]), atol=1e-12)  # 180° about z
    assert obs[2].shape == Cylinder(0.3, 2.0) and obs[2].appears_at == 0.5
    assert obs[3].shape == Capsule(0.3, 1.0)
    assert obs[4].shape == Ellipsoid((0.5, 1.0, 1.5))
    assert obs[5].shape.points.shape == (4, 3)
    assert obs[6].shape.points.shape == (12, 3)
    np.testing.assert_allclose(np.abs(obs[6].shape.points[:, 2]), 0.05)


def test_nearly_unit_quaternion_is_normalised():
    s = loads_scenario(scenario_text(vehicle_extra="attitude = [1.0005, 0.0, 0.0, 0.0]\n"))
    np.testing.assert_allclose(s.vehicles[0].attitude, np.eye(3))


def test_obstacle_that_appears_later_may_cover_the_start():
    obstacles = '[[obstacles]]\ntype = "sphere"\nradius = 1.0\nposition = [-3.0, 0.0, 0.0]\nappears_at = 0.5\n'
    assert loads_scenario(scenario_text(obstacles=obstacles)).obstacles[0].appears_at == 0.5


def test_scenario_from_dict():
    s = scenario_from_dict({"name": "d", "vehicles": [{"model": "satellite", "goal": {"position": [1, 2, 3]}}]})
    assert s.name == "d" and s.duration == Scenario.duration and s.dt == Scenario.dt
    np.testing.assert_array_equal(s.vehicles[0].goal.position, [1, 2, 3])


# --------------------------------------------------------------------------- validation errors

BAD_CASES = [
    # (id, toml text, path the message must start with, fragment of the problem)
    ("unknown top-level key", scenario_text(head=HEAD + "duraton = 3.0\n"), "duraton",
     "unknown key (did you mean 'duration'?); allowed keys: description, dt, duration"),
    ("unknown vehicle key", scenario_text(vehicle_extra="speed = 1.0\n"), "vehicles[0].speed",
     "unknown key; allowed keys: angular_velocity, attitude, controller, goal, guarantee, lidar, model, name, params, position"),
    ("unknown goal key", scenario_text().replace("goal = { position", "goal = { tol = 1.0, position"),
     "vehicles[0].goal.tol", "allowed keys: attitude, position, tolerance"),
    ("unknown controller key", scenario_text(vehicle_extra="controller = { kg = 1.0 }\n"),
     "vehicles[0].controller.kg", "unknown key (did you mean 'k_g'?)"),
    ("unknown params key", scenario_text(vehicle_extra="params = { masss = 1.0 }\n"),
     "vehicles[0].params.masss", "allowed keys for model 'satellite': a, allocation, allocation_weights, h, inertia, mass, size, thrust_max, thrust_min"),
    ("unknown environment key", scenario_text(environment="[environment]\ng = 1.0\n"), "environment.g",
     "allowed keys: gravity, orbit_rate"),
    ("unknown obstacle key", scenario_text(obstacles=SPHERE + "size = [1.0, 1.0, 1.0]\n"), "obstacles[0].size",
     "allowed keys for a sphere obstacle: appears_at, attitude, name, position, radius, type"),
    ("unknown shape key", scenario_text(vehicle_extra='shape = { type = "box", radius = 0.3 }\n'),
     "vehicles[0].shape.radius", "allowed keys for a box: size, type"),
    ("string for a number", scenario_text(head=HEAD.replace("dt = 0.01", 'dt = "0.01"')), "dt",
     "must be a number, got a string ('0.01')"),
    ("string in a vector", scenario_text().replace("[-3.0, 0.0, 0.0]", '[-3.0, "0", 0.0]'),
     "vehicles[0].position[1]", "must be a number, got a string"),
    ("boolean for a number", scenario_text(obstacles=SPHERE.replace("radius = 0.5", "radius = true")),
     "obstacles[0].radius", "must be a number, got a boolean (true)"),
    ("date for a number", scenario_text(head=HEAD.replace("duration = 1.0", "duration = 1979-05-27")),
     "duration", "must be a number, got a date"),
    ("number for a string", scenario_text(vehicle_extra='controller = { activation = 1 }\n'),
     "vehicles[0].controller.activation", "must be a string, got the number 1"),
    ("number for a boolean", scenario_text(head=HEAD + "stop_on_collision = 1\n"), "stop_on_collision",
     "must be true or false"),
    ("float for an integer", scenario_text(head=HEAD + "substeps = 1.5\n"), "substeps", "must be an integer"),
    ("zero substeps", scenario_text(head=HEAD + "record_every = 0\n"), "record_every", "must be an integer >= 1"),
    ("nan", scenario_text(head=HEAD.replace("duration = 1.0", "duration = nan")), "duration",
     "must be a finite number, got nan"),
    ("inf in a vector", scenario_text().replace("[-3.0, 0.0, 0.0]", "[-3.0, inf, 0.0]"),
     "vehicles[0].position[1]", "must be a finite number, got inf"),
    ("-inf in params", scenario_text(vehicle_extra="params = { a = -inf }\n"), "vehicles[0].params.a",
     "must be a finite number, got -inf"),
    ("nan in a goal", scenario_text().replace("goal = { position = [0.0, 0.0, 0.0] }",
                                              "goal = { position = [0.0, nan, 0.0] }"),
     "vehicles[0].goal.position[1]", "finite"),
    ("huge integer", scenario_text(head=HEAD.replace("duration = 1.0", "duration = " + "9" * 400)), "duration",
     "must be a finite number"),
    ("zero duration", scenario_text(head=HEAD.replace("duration = 1.0", "duration = 0")), "duration",
     "must be a finite number > 0, got 0.0"),
    ("negative dt", scenario_text(head=HEAD.replace("dt = 0.01", "dt = -0.01")), "dt", "> 0, got -0.01"),
    ("dt above duration", scenario_text(head=HEAD.replace("dt = 0.01", "dt = 2.0")), "dt",
     "must not exceed duration"),
    ("duration not a whole number of periods", scenario_text(head=HEAD.replace("dt = 0.01", "dt = 0.3")), "dt",
     "duration (1.0 s) must be a whole number of controller periods, got 3.33333 periods of 0.3 s"),
    ("negative mass", scenario_text(vehicle_extra="params = { mass = -1.0 }\n"), "vehicles[0].params.mass",
     "must be a finite number > 0, got -1.0"),
    ("zero inertia", scenario_text(vehicle_extra="params = { inertia = [0.1, 0.0, 0.1] }\n"),
     "vehicles[0].params.inertia[1]", "> 0, got 0.0"),
    ("short inertia", scenario_text(vehicle_extra="params = { inertia = [0.1, 0.1] }\n"),
     "vehicles[0].params.inertia", "must be an array of 3 numbers, got 2"),
    ("negative size", scenario_text(vehicle_extra='shape = { type = "box", size = [0.3, 0.3, -0.3] }\n'),
     "vehicles[0].shape.size[2]", "> 0, got -0.3"),
    ("negative radius", scenario_text(obstacles=SPHERE.replace("radius = 0.5", "radius = -1.0")),
     "obstacles[0].radius", "> 0, got -1.0"),
    ("zero thickness", scenario_text(obstacles='[[obstacles]]\ntype = "hexagonal_prism"\ncircumradius = 1.0\n'
                                               'thickness = 0.0\nposition = [5.0, 0.0, 0.0]\n'),
     "obstacles[0].thickness", "> 0"),
    ("missing radius", scenario_text(obstacles='[[obstacles]]\ntype = "cylinder"\nlength = 1.0\n'),
     "obstacles[0].radius", "missing (a cylinder needs radius and length)"),
    ("missing obstacle type", scenario_text(obstacles="[[obstacles]]\nradius = 1.0\n"), "obstacles[0].type",
     "missing; one of sphere, box"),
    ("coplanar hull", scenario_text(obstacles='[[obstacles]]\ntype = "convex"\n'
                                              'points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]\n'),
     "obstacles[0].points", "coplanar"),
    ("too few hull points", scenario_text(obstacles='[[obstacles]]\ntype = "convex"\n'
                                                    'points = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n'),
     "obstacles[0].points", "at least 4 points"),
    ("negative appears_at", scenario_text(obstacles=SPHERE + "appears_at = -1.0\n"), "obstacles[0].appears_at",
     ">= 0"),
    ("vector too short", scenario_text().replace("[-3.0, 0.0, 0.0]", "[-3.0, 0.0]"), "vehicles[0].position",
     "must be an array of 3 numbers, got 2"),
    ("vector too long", scenario_text(obstacles=SPHERE.replace("[0.0, 2.0, 0.0]", "[0.0, 2.0, 0.0, 1.0]")),
     "obstacles[0].position", "must be an array of 3 numbers, got 4"),
    ("number for a vector", scenario_text(vehicle_extra="velocity = 1.0\n"), "vehicles[0].velocity",
     "must be an array of 3 numbers, got the number 1.0"),
    ("short K_R", scenario_text(vehicle_extra="controller = { K_R = [1.0, 2.0] }\n"), "vehicles[0].controller.K_R",
     "must be an array of 3 numbers, got 2"),
    ("string K_omega", scenario_text(vehicle_extra='controller = { K_omega = "big" }\n'),
     "vehicles[0].controller.K_omega", "must be a number or an array of 3 numbers"),
    ("negative k_g", scenario_text(vehicle_extra="controller = { k_g = -1.0 }\n"), "vehicles[0].controller.k_g",
     "must be a finite number >= 0, got -1.0"),
    ("bad controller type", scenario_text(vehicle_extra='controller = { type = "magic" }\n'),
     "vehicles[0].controller.type", "must be one of none, gyroscopic"),
    ("unknown model", scenario_text().replace('model = "satellite"', 'model = "rocket"'), "vehicles[0].model",
     "unknown model 'rocket'; known models: "),
    ("missing model", scenario_text().replace('model = "satellite"\n', ""), "vehicles[0].model", "missing"),
    ("unknown shape type", scenario_text(obstacles='[[obstacles]]\ntype = "cone"\nradius = 1.0\n'),
     "obstacles[0].type", "unknown shape type 'cone'"),
    ("zero quaternion", scenario_text(vehicle_extra="attitude = [0.0, 0.0, 0.0, 0.0]\n"), "vehicles[0].attitude",
     "got the zero quaternion"),
    ("non-unit quaternion", scenario_text(vehicle_extra="attitude = [0.8, 0.3, -0.4, 0.3]\n"),
     "vehicles[0].attitude", "norm 1 within 0.001, got norm 0.989949"),
    ("non-unit goal quaternion", scenario_text().replace(
        "goal = { position = [0.0, 0.0, 0.0] }", "goal = { position = [0.0, 0.0, 0.0], attitude = [2.0, 0, 0, 0] }"),
     "vehicles[0].goal.attitude", "got norm 2"),
    ("3-number quaternion", scenario_text(obstacles=SPHERE + "attitude = [1.0, 0.0, 0.0]\n"),
     "obstacles[0].attitude", "must be an array of 4 numbers, got 3"),
    ("zero goal tolerance", scenario_text().replace("goal = { position = [0.0, 0.0, 0.0] }",
                                                    "goal = { position = [0.0, 0.0, 0.0], tolerance = 0 }"),
     "vehicles[0].goal.tolerance", "> 0"),
    ("missing goal", scenario_text().replace("goal = { position = [0.0, 0.0, 0.0] }\n", ""), "vehicles[0].goal",
     "missing; every vehicle needs a goal"),
    ("rank-deficient allocation", scenario_text(vehicle_extra=(
        "params = { allocation = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1]] }\n")),
     "vehicles[0].params.allocation", "rank 3, needs rank 6"),
    ("allocation with 5 rows", scenario_text(vehicle_extra=(
        "params = { allocation = [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], "
        "[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]] }\n")),
     "vehicles[0].params.allocation", "must be a 6 x c matrix"),
    ("ragged allocation", scenario_text(vehicle_extra="params = { allocation = [[1, 0], [0]] }\n"),
     "vehicles[0].params.allocation", "rows must all have the same length"),
    ("both environments", scenario_text(environment="[environment]\ngravity = [0, 0, -9.81]\norbit_rate = 0.001\n"),
     "environment", "give gravity or orbit_rate, not both"),
    ("negative orbit rate", scenario_text(environment="[environment]\norbit_rate = -0.001\n"),
     "environment.orbit_rate", "> 0"),
    ("vehicles as a table", HEAD + '[vehicles]\nmodel = "satellite"\n', "vehicles",
     "must be an array of tables (write [[vehicles]], not [vehicles])"),
    ("no vehicles", HEAD, "vehicles", "missing; add at least one [[vehicles]] table"),
    ("empty vehicles", HEAD + "vehicles = []\n", "vehicles", "at least one vehicle is needed"),
    ("missing name", scenario_text(head=HEAD.replace('name = "t"\n', "")), "name", "missing"),
    ("unsafe name", scenario_text(head=HEAD.replace('name = "t"', 'name = "../up"')), "name",
     "letters, digits"),
    ("duplicate vehicle names", scenario_text(second_extra="").replace('name = "b"', 'name = "a"'),
     "vehicles[1].name", "duplicate vehicle name 'a' (also vehicles[0].name)"),
    ("second vehicle mass", scenario_text(second_extra="params = { mass = -1.0 }\n"), "vehicles[1].params.mass",
     "must be a finite number > 0, got -1.0"),
    ("second vehicle controller", scenario_text(second_extra="controller = { k_g = nan }\n"),
     "vehicles[1].controller.k_g", "finite"),
    ("too much to record", scenario_text(head=HEAD.replace("dt = 0.01", "dt = 1e-9")), "record_every",
     "raise record_every or dt"),
    ("starts inside an obstacle", scenario_text(obstacles=SPHERE + (
        '[[obstacles]]\ntype = "sphere"\nradius = 1.0\nposition = [-3.5, 0.0, 0.0]\nname = "rock"\n')),
     "vehicles[0].position", "the vehicle starts inside obstacle obstacles[1] ('rock') (signed distance -0.65 m)"),
    ("starts inside a box", scenario_text(obstacles=(
        '[[obstacles]]\ntype = "box"\nsize = [1.0, 1.0, 1.0]\nposition = [-3.0, 0.6, 0.0]\n')),
     "vehicles[0].position", "starts inside obstacle obstacles[0] (signed distance -0.05 m)"),
    ("starts touching an obstacle", scenario_text(obstacles=(
        '[[obstacles]]\ntype = "sphere"\nradius = 1.0\nposition = [-4.15, 0.0, 0.0]\n')),
     "vehicles[0].position", "starts touching obstacle obstacles[0]"),
    ("vehicles overlap", scenario_text(second_extra="").replace("[3.0, 0.0, 0.0]", "[-3.2, 0.0, 0.0]"),
     "vehicles[1].position", "starts overlapping vehicle vehicles[0] ('a') (signed distance -0.1 m)"),
]


@pytest.mark.parametrize("text, path, fragment", [c[1:] for c in BAD_CASES], ids=[c[0] for c in BAD_CASES])
def test_bad_input_names_the_field(text, path, fragment):
    err = error_of(text)
    msg = str(err)
    assert msg.startswith(path + ": "), msg
    assert err.path == path
    assert fragment in msg, msg


def test_bad_cases_are_otherwise_valid():
    """The fixtures themselves are valid, so each bad case tests only its own defect."""
    loads_scenario(scenario_text(obstacles=SPHERE, second_extra=""))


def test_invalid_toml_gives_the_line():
    text = scenario_text() + "oops = = 1\n"
    line = text.count("\n")
    err = error_of(text)
    assert str(err).startswith(f"invalid TOML at line {line}, column ")
    assert err.path is None


def test_unterminated_string():
    err = error_of(scenario_text() + 'x = "abc\n')
    assert str(err).startswith("invalid TOML at line ")


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ScenarioError, match=r"^scenario file not found: .*nope\.toml$"):
        load_scenario(str(tmp_path / "nope.toml"))
    with pytest.raises(ScenarioError, match=r"^scenario path is a directory"):
        load_scenario_file(tmp_path)


def test_unknown_builtin_name_lists_the_known_ones():
    with pytest.raises(ScenarioError) as info:
        load_scenario("no-such-scenario")
    assert "unknown scenario 'no-such-scenario'" in str(info.value)
    assert "paper-satellite" in str(info.value)


def test_file_errors_carry_the_source(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(scenario_text(vehicle_extra="params = { mass = 0 }\n"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(f))
    assert info.value.source == str(f)
    assert str(info.value).startswith("vehicles[0].params.mass: ")
    f.write_bytes(b'name = "t"\n\xff\xfe = 1\n')
    with pytest.raises(ScenarioError, match=r"^invalid TOML at line 2: the file is not UTF-8 text$"):
        load_scenario(str(f))


def test_model_errors_without_the_params_prefix_are_prefixed(monkeypatch):
    """A model whose validation says 'mass: ...' still gets the full path."""

    @dataclass(frozen=True)
    class FakeParams:
        mass: float = 1.0
        inertia: tuple[float, float, float] = (1.0, 1.0, 1.0)
        model_name = "fake"
        fully_actuated = False

        def validated(self):
            if self.mass <= 0:
                raise ValueError(f"mass: must be > 0, got {self.mass!r}")
            return self

        def default_shape(self):
            return Sphere(0.1)

        def default_controller(self, profile="safe"):
            return ControllerConfig(profile=profile)

    monkeypatch.setitem(MODELS, "fake", FakeParams)
    text = scenario_text(second_extra="params = { mass = -1.0 }\n").replace(
        'name = "b"\nmodel = "satellite"', 'name = "b"\nmodel = "fake"')
    assert str(error_of(text)) == "vehicles[1].params.mass: must be > 0, got -1.0"


def test_quadrotor_params_errors_are_prefixed():
    assert "quadrotor" in MODELS    # no silent skip: a renamed model must fail here
    text = scenario_text(vehicle_extra="params = { rotor_speed_min = 2000.0, rotor_speed_max = 1000.0 }\n").replace(
        'model = "satellite"', 'model = "quadrotor"')
    assert str(error_of(text)).startswith("vehicles[0].params.rotor_speed_")


def test_scenario_error_is_a_value_error():
    err = ScenarioError("must be > 0,\n got -1", "vehicles[0].params.mass")
    assert isinstance(err, ValueError)
    assert str(err) == "vehicles[0].params.mass: must be > 0, got -1"
    assert err.path == "vehicles[0].params.mass" and err.problem == "must be > 0, got -1"
    assert str(ScenarioError("no path")) == "no path"


def test_reference_trajectory_table():
    from gyroavoid.simulation import spec
    assert hasattr(spec, "Reference")    # no silent skip
    s = loads_scenario(scenario_text(vehicle_extra=(
        'reference = { kind = "waypoints", times = [0.0, 1.0, 2.0], '
        'points = [[-3.0, 0.0, 0.0], [-2.0, 1.0, 0.0], [0.0, 0.0, 0.0]], lookahead = 0.5 }\n')))
    ref = s.vehicles[0].reference
    assert ref.kind == "waypoints" and ref.lookahead == 0.5
    np.testing.assert_array_equal(ref.times, [0.0, 1.0, 2.0])
    assert ref.points.shape == (3, 3)
    err = error_of(scenario_text(vehicle_extra='reference = { kind = "line", velocity = [1.0, 0.0] }\n'))
    assert str(err).startswith("vehicles[0].reference.velocity: must be an array of 3 numbers")
    err = error_of(scenario_text(vehicle_extra='reference = { kind = "spiral" }\n'))
    assert str(err).startswith("vehicles[0].reference.kind: must be one of")
    err = error_of(scenario_text(vehicle_extra='reference = { kind = "line", speeed = 1.0 }\n'))
    assert str(err).startswith("vehicles[0].reference.speeed: unknown key (did you mean 'speed'?)")


@pytest.mark.parametrize("value", [[5.0, 20.0], "abc", None, True])
def test_controller_number_fields_refuse_what_is_not_a_number(value):
    """ControllerConfig is checked where it enters, not only from TOML: a list, a string, None or
    a boolean for a numeric gain is refused in one line naming the field (from the library, and
    from a campaign file whose controller table gives a list where a number or an axis belongs)."""
    from gyroavoid.campaign.spec import loads_campaign
    from gyroavoid.control.config import ControllerConfig
    with pytest.raises(ValueError, match=r"^controller\.k_g: must be a finite number >= 0, got "):
        ControllerConfig(k_g=value).validated()
    if isinstance(value, list):
        text = ('name = "c"\nmodel = "quadrotor"\nmethods = ["gyroscopic"]\nseeds = 1\n[[scenes]]\n'
                'kind = "sphere-field"\n[controller]\nk_g = [5.0, 20.0]\n')
        with pytest.raises(ValueError, match=r"controller\.k_g: must be a finite number >= 0"):
            loads_campaign(text)
