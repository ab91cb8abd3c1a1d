"""Scenario and spec layer of control bounds and sensing (issue 8, docs/control-bounds.md §6).

Scenario fields: satellite ``params.thrust_max`` / ``thrust_min`` / ``allocation_weights``,
quadrotor ``params.rotor_speed_limits``, ``controller.force_limit_position`` /
``force_limit_velocity`` / ``torque_reserve``, the vehicle (and fleet) tables ``sensor = {...}``
and ``guarantee = {...}``; their validation, ``--set`` overrides, and the packed
VEHICLE_DTYPE record (the closed loop: tests/test_bounds_loop.py, tests/test_sensing_loop.py).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from gyroavoid.cli import main
from gyroavoid.control.config import ControllerConfig
from gyroavoid.control.guarantee import guaranteed_config
from gyroavoid.errors import ScenarioError
from gyroavoid.scenarios import load_scenario, loads_scenario
from gyroavoid.scenarios.loader import scenario_from_dict
from gyroavoid.scenarios.overrides import apply_overrides
from gyroavoid.simulation import Goal, Scenario, VehicleSpec
from gyroavoid.simulation.scene_io import describe_scenario
from gyroavoid.simulation.sensing import SP_AXIS, SP_COS_HALF, SP_EVERY, SP_RANGE, SP_SEED, SP_SIZE, SensorConfig
from gyroavoid.simulation.standalone import AvoidanceController
from gyroavoid.simulation.world import pack_world
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams

HEAD = """
name = "bounds"
duration = 1.0
dt = 0.01
"""

SAT = """
[[vehicles]]
name = "sat"
model = "satellite"
position = [-3.0, 0.0, 0.0]
goal = { position = [0.0, 0.0, 0.0] }
"""

QUAD = """
[environment]
gravity = [0.0, 0.0, -9.81]
[[vehicles]]
name = "quad"
model = "quadrotor"
position = [-3.0, 0.0, 1.0]
goal = { position = [0.0, 0.0, 1.0] }
"""

SECOND_SAT = """
[[vehicles]]
name = "sat2"
model = "satellite"
position = [3.0, 0.0, 0.0]
goal = { position = [3.0, 2.0, 0.0] }
"""


def sat(extra: str = "", head: str = HEAD) -> str:
    return head + SAT + extra + "\n"


def quad(extra: str = "") -> str:
    return HEAD + QUAD + extra + "\n"


def error_of(text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        loads_scenario(text)
    assert "\n" not in str(info.value)
    return info.value


# --------------------------------------------------------------------------- loading

def test_defaults_are_the_paper():
    (v,) = loads_scenario(sat()).vehicles
    assert v.params.thrust_max is None and v.params.thrust_min == 0.0 and v.params.allocation_weights is None
    assert v.params.thrust_bounds() is None
    np.testing.assert_array_equal(v.params.allocation_weight_vector(), [1, 1, 1, 100, 100, 100])
    c = v.controller
    assert (c.force_limit_position, c.force_limit_velocity, c.torque_reserve) == (0.0, 0.0, 0.0)
    assert v.sensor is None
    (q,) = loads_scenario(quad()).vehicles
    assert q.params.rotor_speed_limits is None
    assert (q.params.rotor_speed_min, q.params.rotor_speed_max) == (0.0, 1500.0)


def test_scalar_thrust_bounds():
    (v,) = loads_scenario(sat("params = { thrust_max = 1 }")).vehicles
    assert v.params.thrust_max == 1.0 and isinstance(v.params.thrust_max, float)
    lo, hi = v.params.thrust_bounds()
    np.testing.assert_array_equal(lo, np.zeros(10))
    np.testing.assert_array_equal(hi, np.ones(10))


def test_per_thruster_bounds_and_weights():
    (v,) = loads_scenario(sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 2, 2], thrust_min = 0.1, "
                              "allocation_weights = [1, 1, 1, 10, 10, 10] }")).vehicles
    p = v.params
    assert p.thrust_max == (1.0,) * 8 + (2.0, 2.0) and p.thrust_min == 0.1
    assert p.allocation_weights == (1.0, 1.0, 1.0, 10.0, 10.0, 10.0)
    lo, hi = p.thrust_bounds()
    np.testing.assert_array_equal(lo, np.full(10, 0.1))
    np.testing.assert_array_equal(hi, [1] * 8 + [2, 2])
    hash(p)   # still a hashable parameter set


def test_per_thruster_min():
    (v,) = loads_scenario(sat("params = { thrust_max = 1.0, thrust_min = [0, 0, 0, 0, 0, 0, 0, 0, 0.2, 0.2] }")).vehicles
    lo, hi = v.params.thrust_bounds()
    np.testing.assert_array_equal(lo, [0] * 8 + [0.2, 0.2])


def test_bounds_from_code_accept_arrays():
    p = SatelliteParams(thrust_max=np.full(10, 0.5), thrust_min=[0.0] * 10,
                        allocation_weights=np.array([1, 1, 1, 50, 50, 50])).validated()
    assert p.thrust_max == (0.5,) * 10 and p.thrust_min == (0.0,) * 10
    assert p.allocation_weights == (1, 1, 1, 50, 50, 50)
    hash(p)


def test_custom_allocation_counts_its_columns():
    B = "[[1, -1, 0, 0, 0, 0, 0, 0], [0, 0, 1, -1, 0, 0, 0, 0], [0, 0, 0, 0, 1, -1, 0, 0], " \
        "[1, 1, 0, 0, 0, 0, 0, 0], [0, 0, 1, 1, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, 1, -1]]"
    text = sat(f"params = {{ allocation = {B}, thrust_max = [1, 1, 1, 1, 1, 1, 1, 1], thrust_min = -1 }}")
    (v,) = loads_scenario(text).vehicles
    lo, hi = v.params.thrust_bounds()
    assert lo.shape == hi.shape == (8,)
    msg = str(error_of(sat(f"params = {{ allocation = {B}, thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 1, 1] }}")))
    assert msg.startswith("vehicles[0].params.thrust_max: must be one number or one per thruster (8), got 10")


def test_rotor_speed_limits():
    (q,) = loads_scenario(quad("params = { rotor_speed_limits = [100, 900] }")).vehicles
    assert q.params.rotor_speed_limits == (100.0, 900.0)
    assert (q.params.rotor_speed_min, q.params.rotor_speed_max) == (100.0, 900.0)
    # the same values given both ways agree
    (q2,) = loads_scenario(quad("params = { rotor_speed_limits = [100, 900], rotor_speed_max = 900 }")).vehicles
    assert q2.params.rotor_speed_max == 900.0
    # dataclasses.replace keeps them consistent
    q3 = dataclasses.replace(q.params, mass=0.6)
    assert (q3.rotor_speed_min, q3.rotor_speed_max) == (100.0, 900.0)


def test_controller_bound_fields():
    (q,) = loads_scenario(quad("controller = { force_limit_position = 1.5, force_limit_velocity = 2, "
                               "torque_reserve = 0.05 }")).vehicles
    c = q.controller
    assert (c.force_limit_position, c.force_limit_velocity, c.torque_reserve) == (1.5, 2.0, 0.05)
    assert isinstance(c.force_limit_velocity, float)


def test_sensor_table():
    (v,) = loads_scenario(sat('sensor = { range = 3.0, fov_deg = 120, noise_std = [0.01, 0.02], rate_hz = 20, '
                              'memory_s = 1.5, axis = [0, 1, 0], seed = 7 }')).vehicles
    assert v.sensor == SensorConfig(range=3.0, fov_deg=120.0, noise_std=(0.01, 0.02), rate_hz=20.0, memory_s=1.5,
                                    axis=(0.0, 1.0, 0.0), seed=7)
    assert v.sensing_range == 3.0
    (w,) = loads_scenario(sat("sensor = { fov_deg = 90 }")).vehicles
    assert w.sensor.range is None and w.sensing_range == w.controller.detection_range


# --------------------------------------------------------------------------- bad input

BAD = [
    # satellite thrust bounds
    ("thrust_max string", sat('params = { thrust_max = "1" }'), "vehicles[0].params.thrust_max",
     "must be a number or an array of numbers, got a string ('1')"),
    ("thrust_max bool", sat("params = { thrust_max = true }"), "vehicles[0].params.thrust_max",
     "must be a number or an array of numbers, got a boolean (true)"),
    ("thrust_max nan", sat("params = { thrust_max = nan }"), "vehicles[0].params.thrust_max",
     "must be a finite number, got nan"),
    ("thrust_max inf item", sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 1, inf] }"),
     "vehicles[0].params.thrust_max[9]", "must be a finite number, got inf"),
    ("thrust_max string item", sat('params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 1, "x"] }'),
     "vehicles[0].params.thrust_max[9]", "must be a number, got a string ('x')"),
    ("thrust_max negative", sat("params = { thrust_max = -1.0 }"), "vehicles[0].params.thrust_max",
     "must exceed thrust_min (0.0 N), got -1.0"),
    ("thrust_max = min", sat("params = { thrust_max = 0.5, thrust_min = 0.5 }"), "vehicles[0].params.thrust_max",
     "must exceed thrust_min (0.5 N), got 0.5"),
    ("thrust_max < min item", sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 1, 0.1], thrust_min = 0.2 }"),
     "vehicles[0].params.thrust_max[9]", "must exceed thrust_min[9] (0.2 N), got 0.1"),
    ("thrust_max wrong length", sat("params = { thrust_max = [1, 1, 1] }"), "vehicles[0].params.thrust_max",
     "must be one number or one per thruster (10), got 3"),
    ("thrust_min wrong length", sat("params = { thrust_max = 1, thrust_min = [0, 0] }"),
     "vehicles[0].params.thrust_min", "must be one number or one per thruster (10), got 2"),
    ("thrust_min nan", sat("params = { thrust_max = 1, thrust_min = nan }"), "vehicles[0].params.thrust_min",
     "must be a finite number, got nan"),
    ("thrust_min without max", sat("params = { thrust_min = 0.1 }"), "vehicles[0].params.thrust_min",
     "needs thrust_max"),
    ("zero wrench unreachable", sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 1, 0.2], "
                                    "thrust_min = [0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0] }"),
     "vehicles[0].params.thrust_min",
     "the thrusters cannot produce a zero wrench within [thrust_min, thrust_max]"),
    ("weights wrong length", sat("params = { thrust_max = 1, allocation_weights = [1, 1, 1, 1, 1] }"),
     "vehicles[0].params.allocation_weights", "must have 6 numbers"),
    ("weights zero", sat("params = { thrust_max = 1, allocation_weights = [1, 1, 1, 1, 1, 0] }"),
     "vehicles[0].params.allocation_weights[5]", "must be a finite number > 0, got 0.0"),
    ("weights negative", sat("params = { allocation_weights = [1, 1, -1, 1, 1, 1] }"),
     "vehicles[0].params.allocation_weights[2]", "must be a finite number > 0, got -1.0"),
    ("weights nan", sat("params = { allocation_weights = [1, 1, 1, nan, 1, 1] }"),
     "vehicles[0].params.allocation_weights[3]", "must be a finite number, got nan"),
    ("weights scalar", sat("params = { allocation_weights = 1.0 }"), "vehicles[0].params.allocation_weights",
     "must be an array of numbers, got the number 1.0"),
    # quadrotor rotor limits
    ("rotor limits reversed", quad("params = { rotor_speed_limits = [900, 100] }"),
     "vehicles[0].params.rotor_speed_limits", "min must be below max, got [900.0, 100.0]"),
    ("rotor limits equal", quad("params = { rotor_speed_limits = [500, 500] }"),
     "vehicles[0].params.rotor_speed_limits", "min must be below max"),
    ("rotor limits one number", quad("params = { rotor_speed_limits = [100] }"),
     "vehicles[0].params.rotor_speed_limits", "must be an array of 2 numbers, got 1"),
    ("rotor limits scalar", quad("params = { rotor_speed_limits = 100 }"),
     "vehicles[0].params.rotor_speed_limits", "must be an array of 2 numbers, got the number 100"),
    ("rotor limits negative", quad("params = { rotor_speed_limits = [-1, 100] }"),
     "vehicles[0].params.rotor_speed_limits[0]", "must be a finite number >= 0, got -1.0"),
    ("rotor limits inf", quad("params = { rotor_speed_limits = [0, inf] }"),
     "vehicles[0].params.rotor_speed_limits[1]", "must be a finite number, got inf"),
    ("rotor limits and max", quad("params = { rotor_speed_limits = [100, 900], rotor_speed_max = 1000 }"),
     "vehicles[0].params.rotor_speed_limits", "give rotor_speed_limits or rotor_speed_max, not both"),
    # controller bounds
    ("F_x negative", sat("controller = { force_limit_position = -1 }"), "vehicles[0].controller.force_limit_position",
     "must be a finite number >= 0, got -1.0"),
    ("F_v nan", sat("controller = { force_limit_velocity = nan }"), "vehicles[0].controller.force_limit_velocity",
     "must be a finite number, got nan"),
    ("F_v string", sat('controller = { force_limit_velocity = "big" }'),
     "vehicles[0].controller.force_limit_velocity", "must be a number, got a string ('big')"),
    ("reserve negative", quad("controller = { torque_reserve = -0.1 }"), "vehicles[0].controller.torque_reserve",
     "must be a finite number >= 0, got -0.1"),
    ("reserve too large", quad("controller = { torque_reserve = 5.0 }"), "vehicles[0].controller.torque_reserve",
     "does not fit the rotors' thrust range"),
    ("reserve too large for limits", quad("params = { rotor_speed_limits = [400, 500] }\n"
                                          "controller = { torque_reserve = 0.5 }"),
     "vehicles[0].controller.torque_reserve", "at most 0.1704 N m"),
    # sensor
    ("sensor unknown key", sat("sensor = { fov_degs = 90 }"), "vehicles[0].sensor.fov_degs",
     "unknown key (did you mean 'fov_deg'?); allowed keys: axis, fov_deg, memory_s, noise_std, range"),
    ("sensor not a table", sat("sensor = 3"), "vehicles[0].sensor", "must be a table, got the number 3"),
    ("sensor fov 0", sat("sensor = { fov_deg = 0 }"), "vehicles[0].sensor.fov_deg", "must be > 0, got 0.0"),
    ("sensor fov > 360", sat("sensor = { fov_deg = 361 }"), "vehicles[0].sensor.fov_deg",
     "must be in (0, 360], got 361.0"),
    ("sensor fov nan", sat("sensor = { fov_deg = nan }"), "vehicles[0].sensor.fov_deg", "must be a finite number"),
    ("sensor range negative", sat("sensor = { range = -1 }"), "vehicles[0].sensor.range", "got -1.0"),
    ("sensor range string", sat('sensor = { range = "far" }'), "vehicles[0].sensor.range",
     "must be a number, got a string ('far')"),
    ("sensor noise one number", sat("sensor = { noise_std = [0.1] }"), "vehicles[0].sensor.noise_std",
     "must be an array of 2 numbers, got 1"),
    ("sensor noise negative", sat("sensor = { noise_std = [-0.1, 0.0] }"), "vehicles[0].sensor.noise_std[0]",
     "got -0.1"),
    ("sensor rate zero", sat("sensor = { rate_hz = 0 }"), "vehicles[0].sensor.rate_hz", "got 0.0"),
    ("sensor memory negative", sat("sensor = { memory_s = -1 }"), "vehicles[0].sensor.memory_s", "got -1.0"),
    ("sensor axis zero", sat("sensor = { axis = [0, 0, 0] }"), "vehicles[0].sensor.axis", "must be non-zero"),
    ("sensor axis length", sat("sensor = { axis = [1, 0] }"), "vehicles[0].sensor.axis",
     "must be an array of 3 numbers, got 2"),
    ("sensor seed negative", sat("sensor = { seed = -1 }"), "vehicles[0].sensor.seed",
     "must be an integer >= 0, got -1"),
    ("sensor seed float", sat("sensor = { seed = 1.5 }"), "vehicles[0].sensor.seed",
     "must be an integer, got the number 1.5"),
    # guarantee
    ("guarantee unknown key", sat("guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5, v = 1 }"),
     "vehicles[0].guarantee.v", "unknown key"),
    ("guarantee missing speed", sat("guarantee = { a_max = 0.4, d_safe = 0.1 }"), "vehicles[0].guarantee.speed",
     "missing"),
    ("guarantee a_max zero", sat("guarantee = { a_max = 0, d_safe = 0.1, speed = 0.5 }"),
     "vehicles[0].guarantee.a_max", "must be a finite number > 0, got 0.0"),
    ("guarantee d_safe negative", sat("guarantee = { a_max = 0.4, d_safe = -0.1, speed = 0.5 }"),
     "vehicles[0].guarantee.d_safe", "must be a finite number >= 0, got -0.1"),
    ("guarantee solve_for", sat('guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5, solve_for = "gian" }'),
     "vehicles[0].guarantee.solve_for", "(did you mean 'gain'?)"),
    ("guarantee too fast for the range", sat('guarantee = { a_max = 0.4, d_safe = 0.1, speed = 5, '
                                             'solve_for = "gain" }'),
     "vehicles[0].guarantee.speed", "detection_range 2 m allows at most"),
    ("guarantee force limit too low", sat("controller = { gyro_force_limit = 1.0 }\n"
                                          "guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }"),
     "vehicles[0].controller.gyro_force_limit", "must exceed mass * a_max = 2 N"),
    ("guarantee sensor too short", sat("sensor = { range = 0.5 }\n"
                                       "guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }"),
     "vehicles[0].sensor.range", "is below the detection range the guarantee needs"),
]


@pytest.mark.parametrize("text, path, fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_input_names_the_field(text, path, fragment):
    err = error_of(text)
    assert err.path == path, str(err)
    assert str(err).startswith(path + ": "), str(err)
    assert fragment in str(err), str(err)


def test_python_api_checks():
    goal = Goal([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^sensor: must be a SensorConfig or None"):
        VehicleSpec(name="a", params=SatelliteParams(), goal=goal, sensor={"fov_deg": 90})
    with pytest.raises(ValueError, match=r"^sensor.fov_deg: must be in \(0, 360\]"):
        VehicleSpec(name="a", params=SatelliteParams(), goal=goal, sensor=SensorConfig(fov_deg=400))
    p = QuadrotorParams()
    with pytest.raises(ValueError, match=r"^controller.torque_reserve: "):
        VehicleSpec(name="q", params=p, goal=goal, controller=p.default_controller().with_overrides(torque_reserve=9))
    with pytest.raises(ValueError, match=r"^params.thrust_floor: "):
        VehicleSpec(name="q", params=dataclasses.replace(p, thrust_floor=60.0), goal=goal)
    for bad in (dict(force_limit_position=math.inf), dict(torque_reserve=-1e-9)):
        with pytest.raises(ValueError, match=r"^controller\.(force_limit_position|torque_reserve): "):
            ControllerConfig(**bad).validated()


# --------------------------------------------------------------------------- --set overrides

def _with(text: str, *overrides: str):
    import tomllib
    return scenario_from_dict(apply_overrides(tomllib.loads(text), overrides))


def test_overrides_of_every_new_field():
    s = _with(sat() + SECOND_SAT, "vehicles[0].params.thrust_max=0.3", "vehicles[0].params.thrust_min=0.01",
              "vehicles[0].params.allocation_weights=[1, 1, 1, 20, 20, 20]", "vehicles[0].sensor.fov_deg=90",
              "vehicles[0].sensor.noise_std=[0.01, 0.001]", "vehicles[1].controller.force_limit_position=1.5")
    a, b = s.vehicles
    assert a.params.thrust_max == 0.3 and a.params.thrust_min == 0.01
    assert a.params.allocation_weights == (1.0, 1.0, 1.0, 20.0, 20.0, 20.0)
    assert a.sensor.fov_deg == 90.0 and a.sensor.noise_std == (0.01, 0.001)
    assert b.sensor is None and b.params.thrust_max is None
    assert b.controller.force_limit_position == 1.5 and a.controller.force_limit_position == 0.0


def test_unindexed_overrides_apply_to_every_vehicle():
    s = _with(sat() + SECOND_SAT, "sensor.fov_deg=120", "params.thrust_max=[1,1,1,1,1,1,1,1,1,1]",
              "guarantee.a_max=0.4", "guarantee.d_safe=0.1", "guarantee.speed=0.5")
    for v in s.vehicles:
        assert v.sensor.fov_deg == 120.0
        assert v.params.thrust_max == (1.0,) * 10
        assert v.controller.detection_range == pytest.approx(_guaranteed(v).detection_range)


def test_overrides_of_quadrotor_fields():
    s = _with(quad(), "vehicles[0].params.rotor_speed_limits=[200, 1000]", "controller.torque_reserve=0.05",
              "controller.force_limit_velocity=1.5")
    (q,) = s.vehicles
    assert (q.params.rotor_speed_min, q.params.rotor_speed_max) == (200.0, 1000.0)
    assert q.controller.torque_reserve == 0.05 and q.controller.force_limit_velocity == 1.5


def test_override_errors_name_the_field(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(sat())
    with pytest.raises(ScenarioError, match=r"^vehicles\[0\]\.sensor\.fov_deg: must be in \(0, 360\]"):
        load_scenario(str(p), overrides=["vehicles[0].sensor.fov_deg=400"])
    with pytest.raises(ScenarioError, match=r"^vehicles\[0\]\.params\.thrust_max: must be a finite number"):
        load_scenario(str(p), overrides=["vehicles[0].params.thrust_max=nan"])
    with pytest.raises(ScenarioError, match=r"^vehicles\[0\]\.sensor\.fov: unknown key"):
        load_scenario(str(p), overrides=["vehicles[0].sensor.fov=90"])


# --------------------------------------------------------------------------- guarantee

def _guaranteed(v, solve_for="detection_range", a_max=0.4, d_safe=0.1, speed=0.5, base=None, dt=0.01):
    base = base or v.params.default_controller()
    return guaranteed_config(base, mass=v.params.mass, a_max=a_max, speed=speed, d_safe=d_safe, dt=dt,
                             solve_for=solve_for, fully_actuated=v.params.fully_actuated,
                             vehicle_radius=v.shape.bounding_radius)


def test_guarantee_sets_the_detection_range():
    (v,) = loads_scenario(sat("guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }")).vehicles
    want = _guaranteed(v)
    assert v.controller == want
    assert v.controller.detection_range != v.params.default_controller().detection_range


def test_guarantee_solves_for_the_gain_and_uses_the_scenario_dt():
    head = HEAD.replace("dt = 0.01", "dt = 0.02")
    (v,) = loads_scenario(sat('guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5, solve_for = "gain" }',
                              head=head)).vehicles
    want = _guaranteed(v, "gain", dt=0.02)
    assert v.controller.k_g == want.k_g and v.controller.detection_range == 2.0
    assert want.k_g != _guaranteed(v, "gain", dt=0.01).k_g   # dt matters (the delay δ = h)


def test_guarantee_on_the_controller_given_and_a_sphere():
    text = sat("controller = { v_max = 0.8, gyro_force_limit = 2.5 }\n"
               "guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5, obstacle_radius = 1.0 }")
    (v,) = loads_scenario(text).vehicles
    base = v.params.default_controller().with_overrides(v_max=0.8, gyro_force_limit=2.5)
    want = guaranteed_config(base, mass=5.0, a_max=0.4, speed=0.5, d_safe=0.1, dt=0.01, radius=1.0,
                             vehicle_radius=v.shape.bounding_radius)
    assert v.controller == want
    plane = _guaranteed(v, base=base)
    assert want.detection_range < plane.detection_range   # a sphere needs less than a wall


def test_guarantee_quadrotor_uses_the_backstepping_delay():
    (q,) = loads_scenario(quad("guarantee = { a_max = 2.8, d_safe = 0.1, speed = 1.0 }")).vehicles
    want = guaranteed_config(q.params.default_controller(), mass=0.5, a_max=2.8, speed=1.0, d_safe=0.1, dt=0.01,
                             fully_actuated=False, vehicle_radius=q.shape.bounding_radius)
    assert q.controller == want


# --------------------------------------------------------------------------- fleet tables

FLEET = HEAD + """
[fleet]
count = 4
model = "satellite"
start = { kind = "grid", spacing = 1.0, dims = [2, 2, 1], attitude = "identity" }
formation = { kind = "grid", spacing = 1.0, center = [0.0, 0.0, 5.0] }
assignment = "index"
params = { thrust_max = 0.5 }
sensor = { fov_deg = 150, range = 3.0, seed = 11 }
guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }
"""


def test_fleet_table_takes_sensor_and_guarantee():
    s = loads_scenario(FLEET)
    assert len(s.vehicles) == 4
    want = _guaranteed(s.vehicles[0])
    for v in s.vehicles:
        assert v.params.thrust_max == 0.5
        assert v.sensor == SensorConfig(range=3.0, fov_deg=150.0, seed=11)
        assert v.controller == want
    w = pack_world(s)
    np.testing.assert_array_equal(w.veh["index"], [0, 1, 2, 3])
    assert w.margin == 3.0


def test_fleet_errors_name_the_fleet():
    err = error_of(FLEET.replace("fov_deg = 150", "fov_deg = 0"))
    assert str(err).startswith("fleet.sensor.fov_deg: must be > 0")
    err = error_of(FLEET.replace("speed = 0.5 }", "speed = 0.5, x = 1 }"))
    assert err.path == "fleet.guarantee.x"
    err = error_of(FLEET.replace('model = "satellite"', 'model = "quadrotor"').replace(
        "params = { thrust_max = 0.5 }", "controller = { torque_reserve = 10.0 }").replace(
        "guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }", ""))
    assert str(err).startswith("fleet.controller.torque_reserve: ")


# --------------------------------------------------------------------------- packed records

def test_packed_satellite_record():
    s = loads_scenario(sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 2, 2], thrust_min = 0.05, "
                           "allocation_weights = [2, 2, 2, 30, 30, 30] }\n"
                           "controller = { force_limit_position = 1.5, force_limit_velocity = 0.5 }\n"
                           "sensor = { range = 3.5, fov_deg = 90, rate_hz = 25, seed = 4 }") + SECOND_SAT)
    w = pack_world(s)
    r, r2 = w.veh[0], w.veh[1]
    assert r["bounded_alloc"] == 1 and r2["bounded_alloc"] == 0
    np.testing.assert_array_equal(r["u_lo"], [0.05] * 10 + [0, 0])
    np.testing.assert_array_equal(r["u_hi"], [1] * 8 + [2, 2, 0, 0])
    np.testing.assert_array_equal(r2["u_lo"], np.zeros(12))
    np.testing.assert_array_equal(r2["u_hi"], np.zeros(12))
    np.testing.assert_array_equal(r["alloc_w"], [2, 2, 2, 30, 30, 30])
    np.testing.assert_array_equal(r2["alloc_w"], [1, 1, 1, 100, 100, 100])
    assert (r["F_x"], r["F_v"], r["torque_reserve"]) == (1.5, 0.5, 0.0)
    # the second satellite gives no force limits: the safe profile derives them from the cruise speed
    assert (r2["F_x"], r2["F_v"]) == s.vehicles[1].controller.goal_force_limits() and r2["F_x"] > 0.0
    assert (r["env_lo"], r["env_hi"]) == (0.0, 0.0)
    assert r["has_sensor"] == 1 and r2["has_sensor"] == 0
    np.testing.assert_array_equal(r["sensor"], s.vehicles[0].sensor.packed(0.01, 2.0))
    assert r["sensor"][SP_RANGE] == 3.5 and r["sensor"][SP_EVERY] == 4.0 and r["sensor"][SP_SEED] == 4.0
    assert r["sensor"][SP_COS_HALF] == pytest.approx(math.cos(math.radians(45)))
    # without a sensor the record holds the pass-through defaults at the detection range
    np.testing.assert_array_equal(r2["sensor"], SensorConfig().packed(0.01, 2.0))
    np.testing.assert_array_equal(w.veh["index"], [0, 1])
    assert w.margin == 3.5   # covers the sensor range beyond both detection ranges (2 m)


def test_sensor_without_range_uses_the_detection_range():
    s = loads_scenario(sat("controller = { detection_range = 2.5 }\nsensor = { fov_deg = 60, axis = [0, 0, 2] }"))
    r = pack_world(s).veh[0]
    assert r["sensor"][SP_RANGE] == 2.5
    np.testing.assert_array_equal(r["sensor"][SP_AXIS:SP_AXIS + 3], [0, 0, 1])
    assert r["sensor"].shape == (SP_SIZE,)
    assert pack_world(s).margin == 2.5


def test_margin_is_the_largest_detection_range_when_sensors_see_less():
    s = loads_scenario(sat("controller = { detection_range = 3.0 }\nsensor = { range = 1.0 }") + SECOND_SAT)
    assert pack_world(s).margin == 3.0


def test_packed_quadrotor_envelope():
    from gyroavoid.control.saturation import thrust_envelope

    s = loads_scenario(quad("params = { rotor_speed_limits = [200, 900] }\n"
                            "controller = { torque_reserve = 0.05, force_limit_position = 1.5, "
                            "force_limit_velocity = 1.5 }"))
    r = pack_world(s).veh[0]
    p = s.vehicles[0].params
    lo, hi = thrust_envelope(p.k_t, p.arm, 200.0, 900.0, 0.05)
    assert r["env_lo"] == pytest.approx(lo, rel=1e-15) and r["env_hi"] == pytest.approx(hi, rel=1e-15)
    assert r["env_lo"] == pytest.approx(4 * p.k_t * 200.0 ** 2 + 0.05 / p.arm)
    assert (r["rotor_min"], r["rotor_max"]) == (200.0, 900.0)
    assert (r["F_x"], r["F_v"], r["torque_reserve"]) == (1.5, 1.5, 0.05)
    assert r["bounded_alloc"] == 0 and r["has_sensor"] == 0
    # with the rotors allowed to stop, the envelope's lower end is the thrust floor
    r0 = pack_world(loads_scenario(quad())).veh[0]
    assert r0["env_lo"] == p.thrust_floor
    assert r0["env_hi"] == pytest.approx(4 * p.k_t * 1500.0 ** 2)


def test_standalone_controller_packs_the_new_fields():
    p = SatelliteParams(thrust_max=1.0)
    v = VehicleSpec(name="s", params=p, goal=Goal([0.0, 0.0, 0.0], np.eye(3)), sensor=SensorConfig(fov_deg=90))
    ctrl = AvoidanceController(v, dt=0.02)
    r = ctrl._rec[0]
    assert r["bounded_alloc"] == 1 and r["index"] == 0 and r["has_sensor"] == 1
    np.testing.assert_array_equal(r["u_hi"][:10], np.ones(10))


def test_scene_limits_with_per_thruster_bounds():
    s = loads_scenario(sat("params = { thrust_max = [1, 1, 1, 1, 1, 1, 1, 1, 2, 2], thrust_min = 0.05 }")
                       + SECOND_SAT)
    a, b = describe_scenario(s).vehicles
    assert a.control_limits == (0.05, 2.0) and b.control_limits is None
    (q,) = describe_scenario(loads_scenario(quad("params = { rotor_speed_limits = [100, 900] }"))).vehicles
    assert q.control_limits == (100.0, 900.0)


def test_scenario_in_code_round_trip():
    p = QuadrotorParams(rotor_speed_limits=(150.0, 1200.0))
    ctrl = p.default_controller().with_overrides(torque_reserve=0.05)
    v = VehicleSpec(name="q", params=p, goal=Goal([1.0, 0.0, 1.0]), position=[-1.0, 0.0, 1.0], controller=ctrl,
                    sensor=SensorConfig(range=1.5, fov_deg=200))
    w = pack_world(Scenario(name="q", vehicles=[v], duration=1.0, dt=0.005))
    r = w.veh[0]
    assert r["rotor_min"] == 150.0 and r["has_sensor"] == 1 and w.margin == 1.5


# --------------------------------------------------------------------------- the command line

CLI_BAD = [
    (sat('params = { thrust_max = [1, 2] }'), "vehicles[0].params.thrust_max: must be one number or one per thruster"),
    (sat("sensor = { fov_deg = 0 }"), "vehicles[0].sensor.fov_deg: must be > 0"),
    (sat("sensor = { fov = 90 }"), "vehicles[0].sensor.fov: unknown key"),
    (quad("controller = { torque_reserve = 5.0 }"), "vehicles[0].controller.torque_reserve: "),
    (sat('guarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5, solve_for = "range" }'),
     "vehicles[0].guarantee.solve_for: unknown solve_for 'range'"),
]


@pytest.mark.parametrize("text, fragment", CLI_BAD)
def test_cli_bad_field_exit_2_one_line_nothing_written(tmp_path, capsys, monkeypatch, text, fragment):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"gyroavoid: error: {path}: "), captured.err
    assert fragment in lines[0] and "Traceback" not in captured.err
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_cli_bad_set_override_exit_2(tmp_path, capsys):
    path = tmp_path / "ok.toml"
    path.write_text(sat())
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--set", "vehicles[0].params.thrust_max=-0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vehicles[0].params.thrust_max: must exceed thrust_min (0.0 N), got -0.3" in err[0]
    assert not out.exists()


def test_cli_run_with_the_new_fields(tmp_path, capsys):
    """The fields load, pack and run; scene.json shows the thrust box and the guaranteed range."""
    path = tmp_path / "ok.toml"
    path.write_text(sat("sensor = { fov_deg = 120 }\nguarantee = { a_max = 0.4, d_safe = 0.1, speed = 0.5 }",
                        head=HEAD.replace("duration = 1.0", "duration = 0.2")))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-figure", "--no-replay",
                 "--set", "vehicles[0].params.thrust_max=2.0"]) == 0
    scene = json.loads((out / "scene.json").read_text())
    (v,) = scene["vehicles"]
    assert v["control_limits"] == [0.0, 2.0]
    assert v["detection_range"] == pytest.approx(_guaranteed(loads_scenario(sat()).vehicles[0]).detection_range)


# --------------------------------------------------------------------------- the README's example

def test_readme_bounds_example_loads():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme[readme.index("**Control bounds and sensing**"):]
    block = re.search(r"```toml\n(.*?)```", section, flags=re.S).group(1)
    (v,) = loads_scenario(HEAD + block).vehicles
    assert v.params.thrust_max == 1.0 and v.params.thrust_min == 0.0
    np.testing.assert_array_equal(v.params.allocation_weight_vector(), v.params.allocation_weights)
    assert v.params.allocation_weights == tuple(SatelliteParams().allocation_weight_vector())   # "the default"
    assert v.controller.force_limit_position == 1.5 and v.controller.force_limit_velocity == 1.5
    assert v.sensor == SensorConfig(range=3.0, fov_deg=120.0, noise_std=(0.01, 0.005), rate_hz=20.0, memory_s=1.0)
    base = v.params.default_controller().with_overrides(force_limit_position=1.5, force_limit_velocity=1.5)
    assert v.controller == _guaranteed(v, base=base)
