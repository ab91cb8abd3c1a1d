"""gyroavoid inside RotorPy's own loop (issue 13), against the real RotorPy package:
the Crazyflie past a 0.5 x 0.5 x 3 m block with RotorPy's crazyflie_params and 72 ms motors,
the state and World conversions, and the simulator's motor lag and aerodynamics against RotorPy's."""
from __future__ import annotations

import copy
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

rotorpy = pytest.importorskip("rotorpy")

from rotorpy.vehicles.crazyflie_params import quad_params   # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor          # noqa: E402
from rotorpy.world import World                             # noqa: E402
from scipy.spatial.transform import Rotation                # noqa: E402

from gyroavoid.geometry.shapes import Box                   # noqa: E402
from gyroavoid.integrations.rotorpy import (GyroavoidController, obstacles_from_world,   # noqa: E402
                                            quaternion_from_rotation, rotation_from_quaternion)
from gyroavoid.simulation import simulate                   # noqa: E402
from gyroavoid.simulation.spec import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec   # noqa: E402
from gyroavoid.vehicles import from_rotorpy                 # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rotorpy_crazyflie.py"


def _example():
    spec = importlib.util.spec_from_file_location("rotorpy_crazyflie", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["rotorpy_crazyflie"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("aero", [False, True])
def test_crazyflie_flies_past_the_block_in_rotorpys_loop(aero):
    out = _example().fly(t_final=30.0, aero=aero)
    assert out["exit"].startswith("Timeout")                # RotorPy's own collision check never fired
    assert not out["collided"]
    assert out["min_clearance_m"] > 0.3
    assert out["goal_distance_m"] < 0.02
    assert out["altitude_loss_m"] < 0.05
    assert 0.0 <= out["rotor_cmd_min"] and out["rotor_cmd_max"] <= 2500.0
    q = out["result"]["state"]["q"]
    assert np.all(np.isfinite(q))


def test_motor_compensation_is_what_keeps_the_altitude():
    """Without the lead a hard turn (the previous default, k_g = 10 m over half the range) breaks
    the 5 cm altitude criterion (the 72 ms motors lag the chain; measured 13.5 cm, 1.7 cm with the
    lead). The default's gentle turn asks less of the motors: 2.2 cm lost even without the lead."""
    ex = _example()
    assert ex.fly(t_final=30.0, motor_compensation=False, k_g_scale=4.0, distance_band=0.5)["altitude_loss_m"] > 0.05
    assert ex.fly(t_final=30.0, motor_compensation=True, k_g_scale=4.0, distance_band=0.5)["altitude_loss_m"] < 0.05


def test_quaternion_conversion_matches_scipy_xyzw():
    rng = np.random.default_rng(3)
    for q in rng.normal(size=(20, 4)):
        q /= np.linalg.norm(q)
        np.testing.assert_allclose(rotation_from_quaternion(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)
        R = Rotation.from_quat(q).as_matrix()
        np.testing.assert_allclose(Rotation.from_quat(quaternion_from_rotation(R)).as_matrix(), R, atol=1e-12)
    with pytest.raises(ValueError, match=r"state\['q'\]"):
        rotation_from_quaternion([0, 0, 0, 0])


def test_world_blocks_become_boxes_with_rotorpys_distances():
    world = World({"bounds": {"extents": [-5, 5, -5, 5, 0, 4]},
                   "blocks": [{"extents": [-0.25, 0.25, -0.25, 0.25, 0.0, 3.0], "color": [1, 0, 0]},
                              {"extents": [1.0, 2.0, 0.5, 1.5, 0.0, 1.0], "color": [0, 1, 0]}]})
    obs = obstacles_from_world(world)
    assert [o.shape for o in obs] == [Box((0.5, 0.5, 3.0)), Box((1.0, 1.0, 1.0))]
    ctrl = GyroavoidController(quad_params, goal=(3, 0, 1), world=world)
    r = ctrl.shape.bounding_radius
    pts = np.array([[-1.0, 0.3, 1.0], [0.6, 0.0, 2.0], [1.5, 2.0, 0.5], [3.0, 3.0, 3.5]])
    closest = world.closest_points(pts)[1]       # RotorPy: distance from each point to the nearest block
    for p, dref in zip(pts, closest):
        d, _ = ctrl.distances(p, np.eye(3))
        assert min(d) + r == pytest.approx(dref, abs=1e-12)


def _replay(aero, substeps, T=3.0, dt=0.01):
    p = from_rotorpy(quad_params, aero=aero)
    # the hard turn of the previous default (k_g = 10 m over half the range): commands that swing
    # widely, the harder test of the plant (the default's gentle turn swings ~300 rad/s here)
    c = p.default_controller()
    v = VehicleSpec(name="cf", params=p, goal=Goal([3.0, 0.0, 1.0], None, 0.02), position=[-1.0, 0.05, 1.0],
                    controller=c.with_overrides(k_g=4.0 * c.k_g, distance_band=0.5))
    ob = ObstacleSpec(shape=Box((0.5, 0.5, 3.0)), position=(0.0, 0.0, 1.5))
    sc = Scenario(name="x", vehicles=[v], obstacles=[ob], duration=T, dt=dt, substeps=substeps,
                  environment=Environment(gravity=(0, 0, -9.81)), record_every=1)
    r = simulate(sc)
    u = r.controls[:, 0, :4]
    s = {"x": np.array([-1.0, 0.05, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
         "wind": np.zeros(3), "rotor_speeds": u[0].copy()}
    veh = Multirotor(copy.deepcopy(quad_params), initial_state=s, aero=aero,
                     integrator_kwargs={"method": "RK45", "rtol": 1e-11, "atol": 1e-13})
    ex = 0.0
    for k in range(len(r.t) - 1):
        s = veh.step(s, {"cmd_motor_speeds": u[k]}, dt)
        ex = max(ex, float(np.linalg.norm(s["x"] - r.position[k + 1, 0])))
    return ex, float(np.linalg.norm(r.position[-1, 0] - r.position[0, 0])), float(np.ptp(u))


@pytest.mark.parametrize("aero", [False, True])
def test_motor_lag_and_aerodynamics_agree_with_rotorpy(aero):
    """The commands of a gyroavoid run (avoiding the block, rotor speeds swinging ~1000 rad/s)
    replayed open-loop in RotorPy's Multirotor (its RK45 at 1e-11): positions agree to 0.2 mm
    over 3 s at 1 ms substeps, and the error falls as h² (the motors and the aerodynamics are
    held over each substep at its midpoint / start)."""
    e10, travelled, swing = _replay(aero, 10)
    e1, _, _ = _replay(aero, 1)
    assert travelled > 0.8 and swing > 500.0
    assert e10 < 2e-4
    assert e1 / e10 > 30.0


def test_ground_plane_is_a_half_space_obstacle():
    ctrl = GyroavoidController(quad_params, goal=(0, 0, 1), ground=0.0)
    r = ctrl.shape.bounding_radius
    d, n = ctrl.distances(np.array([0.3, -2.0, 0.4]), np.eye(3))
    assert d.shape == (1,) and d[0] == pytest.approx(0.4 - r, abs=1e-15)
    np.testing.assert_array_equal(n[0], [0.0, 0.0, -1.0])
    # a descent towards the floor inside the detection range is turned: the gyroscopic force is
    # perpendicular to the velocity (no work), and the vehicle does not reach the floor
    state = {"x": np.array([0.0, 0.0, 0.5]), "v": np.array([0.5, 0.0, -0.5]), "q": np.array([0, 0, 0, 1.0]),
             "w": np.zeros(3)}
    ctrl.update(0.0, state, None)
    assert ctrl.last.avoidance_weight > 0.0


def test_goal_from_the_flat_output_and_hover_commands():
    """No goal given: RotorPy's reference position at the first call becomes the goal; at rest
    there, level, the commands are the hover speed √(m g / (4 k_eta)) (no avoidance)."""
    ctrl = GyroavoidController(quad_params)
    hover = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    state = {"x": np.array([1.0, 2.0, 1.5]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3)}
    out = ctrl.update(0.0, state, {"x": np.array([1.0, 2.0, 1.5])})
    np.testing.assert_array_equal(ctrl.goal, [1.0, 2.0, 1.5])
    np.testing.assert_allclose(out["cmd_motor_speeds"], hover, rtol=1e-9)
    with pytest.raises(ValueError, match="no goal given"):
        GyroavoidController(quad_params).update(0.0, state, {})
