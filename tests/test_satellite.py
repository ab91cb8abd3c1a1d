"""The fully actuated satellite in closed loop (Algorithm 1, §VI-A, Fig. 2): physics, not code."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gyroavoid.control import gyroscopic_force
from gyroavoid.dynamics import cw_closed_form
from gyroavoid.geometry import Sphere, quat_to_matrix
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import AvoidanceController, Environment, Goal, ObstacleSpec, VehicleSpec, simulate
from gyroavoid.vehicles import SatelliteParams

from conftest import satellite_scenario


@pytest.fixture(scope="module")
def fig2():
    return simulate(load_scenario("paper-satellite"))


def test_paper_satellite_reproduces_fig2(fig2):
    sc = fig2.scenario
    v = fig2.metrics["vehicles"][0]
    start = sc.vehicles[0].position
    sphere = sc.obstacles[0]
    # the straight path from start to goal is blocked: it passes through the sphere
    s = np.linspace(0, 1, 1001)[:, None]
    line = start + s * (sc.vehicles[0].goal.position - start)
    assert np.min(np.linalg.norm(line - sphere.position, axis=1)) < sphere.shape.radius
    assert not v["collided"] and v["min_clearance_m"] > 0.3
    assert v["final_position_error_m"] < 0.01
    assert v["final_attitude_error_deg"] < 1.0
    assert v["time_to_goal_s"] is not None and v["time_to_goal_s"] < sc.duration
    # the vehicle went around: it left the straight line by more than the sphere radius
    dev = np.abs(fig2.position[:, 0, 1:]).max()
    assert dev > sphere.shape.radius
    # avoidance acted only while passing the sphere (the goal and start are out of range)
    w = fig2.avoidance_weight[:, 0]
    assert 0.0 < np.mean(w > 0) < 0.5 and w[-1] == 0.0


def test_lyapunov_eq9_non_increasing_with_braking(fig2):
    """V of eq. (9) along the run: V̇ = −k_v‖Δẋ‖² ≤ 0 with ẋ_d = 0 (eq. 11-12).

    Up to the zero-order hold: within a period the held Γẋ and f_ext drift from the state;
    measured increases are ~1e-9 of V(0), so 1e-7 V(0) is the bound.
    """
    V = fig2.lyapunov[:, 0]
    assert np.max(np.diff(V)) <= 1e-7 * V[0]
    assert V[-1] < 1e-6 * V[0]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_lyapunov_non_increasing_in_random_sphere_fields(seed):
    rng = np.random.default_rng(seed)
    obstacles = []
    while len(obstacles) < 6:
        c = np.array([rng.uniform(-5.5, -1.0), rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)])
        r = rng.uniform(0.3, 0.7)
        if np.linalg.norm(c - [-7, 0.5, 0]) < r + 2.5 or np.linalg.norm(c) < r + 2.5:
            continue
        if all(np.linalg.norm(c - o.position) > r + o.shape.radius + 0.6 for o in obstacles):
            obstacles.append(ObstacleSpec(Sphere(r), c))
    res = simulate(satellite_scenario(obstacles, duration=80.0))
    m = res.metrics["vehicles"][0]
    V = res.lyapunov[:, 0]
    assert not m["collided"]
    assert np.max(np.diff(V)) <= 1e-7 * V[0]
    assert m["final_position_error_m"] < 0.01 and m["final_attitude_error_deg"] < 1.0


def test_applied_force_is_the_force_law_and_allocation_is_exact():
    """The thrusters' wrench B u equals [τ_d; Rᵀ f_d] with f_d of eq. (6) built independently."""
    p = SatelliteParams()
    cfg = p.default_controller("paper")   # the linear law of eq. (6) (the safe profile bounds its goal terms)
    spec = VehicleSpec(name="s", params=p, goal=Goal([0, 0, 0], np.eye(3)), position=[-2, 0, 0], controller=cfg)
    rate = 0.0011
    ctrl = AvoidanceController(spec, 0.01, Environment(orbit_rate=rate))
    rng = np.random.default_rng(0)
    B = p.allocation_matrix()
    for _ in range(50):
        x = rng.normal(size=3)
        v = rng.normal(size=3) * 0.5
        R = quat_to_matrix(rng.normal(size=4))
        w = rng.normal(size=3) * 0.2
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = rng.uniform(0.1, 1.9)
        out = ctrl.update(0.0, x, v, R, w, obstacles=[(d, n)])
        g = gyroscopic_force(v, n, d, cfg.k_g, cfg.v_max)
        f_ext = p.mass * np.array([2 * rate * v[2], -rate ** 2 * x[1], -2 * rate * v[0] + 3 * rate ** 2 * x[2]])
        f_d = -cfg.k_x * x - cfg.k_v * v - f_ext + g  # ẋ_d = 0 (goal at rest)
        np.testing.assert_allclose(R @ out.force_body, f_d, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B @ out.commands, np.concatenate([out.torque_body, out.force_body]), atol=1e-12)


def test_open_loop_orbit_matches_clohessy_wiltshire():
    """controller 'none': the simulator's free motion under f_ext is the closed-form HCW solution."""
    p = SatelliteParams()
    x0, v0 = np.array([10.0, -5.0, 3.0]), np.array([0.01, 0.02, -0.015])
    spec = VehicleSpec(name="s", params=p, goal=Goal([0, 0, 0]), position=x0, velocity=v0,
                       controller=p.default_controller().with_overrides(type="none"))
    from gyroavoid.simulation import Scenario
    res = simulate(Scenario(name="cw", vehicles=[spec], duration=5700.0, dt=1.0, environment=Environment(orbit_rate=0.0011)))
    pos, vel = cw_closed_form(0.0011, x0, v0, res.t)
    np.testing.assert_allclose(res.position[:, 0], pos, atol=1e-8)
    np.testing.assert_allclose(res.velocity[:, 0], vel, atol=1e-10)
    assert np.all(res.controls == 0.0)


finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


@settings(max_examples=300, deadline=None)
@given(x=vec3, v=vec3, q=st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3),
       w=vec3, n=vec3, d=st.floats(-1.0, 5.0), head_on=st.booleans(), still=st.booleans())
def test_controller_never_returns_nan(x, v, q, w, n, d, head_on, still):
    """Random states, including zero speed, head-on motion and zero or negative distance."""
    p = SatelliteParams()
    spec = VehicleSpec(name="s", params=p, goal=Goal([0, 0, 0], np.eye(3)))
    ctrl = AvoidanceController(spec, 0.01, Environment(orbit_rate=0.0011))
    if np.linalg.norm(n) < 1e-9:
        n = np.array([1.0, 0.0, 0.0])
    if still:
        v = np.zeros(3)
    elif head_on:
        v = 0.7 * n / np.linalg.norm(n)
    out = ctrl.update(0.0, x, v, quat_to_matrix(np.array(q)), w, obstacles=[(d, n)])
    assert np.all(np.isfinite(out.commands)) and np.all(np.isfinite(out.force_body))
    assert np.all(np.isfinite(out.torque_body)) and np.isfinite(out.lyapunov)
