"""The quadrotor in closed loop (Algorithm 2, §V, §VI-B, Fig. 4)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gyroavoid.geometry import Cylinder, Sphere, quat_to_matrix
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import AvoidanceController, Goal, ObstacleSpec, VehicleSpec, simulate
from gyroavoid.vehicles import QuadrotorParams

from conftest import GRAVITY, quad_scenario


def test_hover_returns_exactly_the_hover_input():
    p = QuadrotorParams()
    spec = VehicleSpec(name="q", params=p, goal=Goal([1.0, 2.0, 3.0]), position=[1.0, 2.0, 3.0])
    ctrl = AvoidanceController(spec, 0.002, GRAVITY)
    for _ in range(5):   # and it stays there: memory initialised consistently
        out = ctrl.update(0.0, [1.0, 2.0, 3.0], np.zeros(3), np.eye(3), np.zeros(3))
        np.testing.assert_allclose(out.commands, p.hover_rotor_speed, rtol=1e-14)
        assert np.all(out.torque_body == 0.0)
        assert out.force_body[2] == pytest.approx(p.mass * 9.81, rel=1e-14)
        assert not out.saturated and out.lyapunov == 0.0
    ctrl.reset()
    assert ctrl.thrust is None


@pytest.mark.parametrize("derivatives", ["finite-difference", "exact"])
@pytest.mark.parametrize("start", [(-3.0, 0.0, 1.0), (-1.0, 0.5, 2.0), (0.5, -0.3, 1.2)])
def test_lyapunov_v2_decreases_without_obstacles(start, derivatives):
    """V₂ of eq. (26): V̇₂ = −k_v‖Δẋ‖² − k_η‖η‖² − k_ζ‖ζ‖² (eq. 28, corrected).

    Up to discretisation (finite differences, Euler dynamic extension, zero-order hold); the
    measured largest step change is −1e-9 V₂(0) or below, so any increase above
    1e-9 V₂(0) fails.
    """
    res = simulate(quad_scenario(start=start, goal=(0.0, 0.0, 1.0), duration=20.0, derivatives=derivatives))
    V = res.lyapunov[:, 0]
    assert np.max(np.diff(V)) <= 1e-9 * V[0]
    assert V[-1] < 1e-4 * V[0]
    assert res.metrics["vehicles"][0]["derivatives"] == derivatives


@pytest.fixture(scope="module")
def fig4():
    return simulate(load_scenario("paper-quadrotor"))


def test_paper_quadrotor_reproduces_fig4(fig4):
    m = fig4.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert m["final_position_error_m"] < 0.02 and m["final_speed_m_s"] < 0.01
    assert m["saturated_fraction"] == 0.0
    rotors = fig4.controls[:, 0, :4]
    assert rotors.min() > 0.0 and rotors.max() < 1500.0          # positive thrust, no saturation
    # it detects the cylinder when within 1 m: first activation at a clearance just under 1 m
    first = np.argmax(fig4.avoidance_weight[:, 0] > 0)
    assert first > 0 and 0.95 < fig4.clearance[first, 0] < 1.0
    assert np.all(fig4.clearance[:first, 0] >= 1.0)
    # and bends its path around it
    assert np.abs(fig4.position[:, 0, 1]).max() > 0.4


def test_smooth_activation_removes_the_switching_spikes():
    """The paper's on/off switch versus the C² weight, same gains (README table)."""
    on_off = simulate(load_scenario("paper-quadrotor", overrides=["controller.activation=on-off"])).metrics["vehicles"][0]
    smooth = simulate(load_scenario("paper-quadrotor")).metrics["vehicles"][0]
    assert smooth["activation"] == "smooth" and on_off["activation"] == "on-off"
    assert not on_off["collided"] and not smooth["collided"]
    assert on_off["max_lyapunov_increase"] > 1e3 * smooth["max_lyapunov_increase"]
    # applied torque: the prioritised mixer caps what saturating rotors can give (about 2x here)
    assert on_off["peak_torque_N_m"] > 1.8 * smooth["peak_torque_N_m"]
    assert on_off["peak_command_rate"] > 10.0 * smooth["peak_command_rate"]
    assert on_off["saturated_fraction"] > 0.0 == smooth["saturated_fraction"]


def _placements(seed, n):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        if rng.random() < 0.5:
            r = rng.uniform(0.2, 0.5)
            yield ObstacleSpec(Cylinder(r, 4.0), [rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), 1.0])
        else:
            r = rng.uniform(0.2, 0.6)
            yield ObstacleSpec(Sphere(r), [rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), rng.uniform(0.8, 1.2)])


def test_randomised_placements_avoided_and_converged():
    """Cylinders and spheres in front of the vehicle, within the assumptions (convex, detected
    in time: the start is > 1 m away; controls unsaturated, checked): every run avoids and converges."""
    worst = np.inf
    for obstacle in _placements(seed=7, n=60):
        m = simulate(quad_scenario([obstacle], record_every=100)).metrics["vehicles"][0]
        assert not m["collided"], obstacle
        assert m["final_position_error_m"] < 0.02, obstacle
        assert m["saturated_fraction"] == 0.0, obstacle
        worst = min(worst, m["min_clearance_m"])
    assert worst > 0.2


@pytest.mark.parametrize("obstacle", [
    ObstacleSpec(Sphere(0.5), [0.0, 0.0, 1.0]),
    ObstacleSpec(Cylinder(0.3, 3.0), [0.0, 0.0, 1.5]),
    ObstacleSpec(Cylinder(0.3, 10.0), [0.0, 0.0, 1.0]),
], ids=["sphere", "cylinder-3m", "cylinder-10m"])
def test_head_on_at_the_centre(obstacle):
    """Straight at the obstacle's centre: c' = 0 at first; the deterministic axis resolves it."""
    m = simulate(quad_scenario([obstacle])).metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.05
    assert m["final_position_error_m"] < 0.02 and m["saturated_fraction"] == 0.0


def test_popup_obstacle_avoided_and_tracking_resumes():
    res = simulate(load_scenario("quadrotor-popup"))
    sc = res.scenario
    m = res.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert "tracking_error_rms_m" in m and "tracking_error_max_m" in m
    appears = sc.obstacles[0].appears_at
    w = res.avoidance_weight[:, 0]
    assert np.all(w[res.t < appears] == 0.0) and np.any(w[res.t >= appears] > 0)
    # before the obstacle appears the obstacle does not count for clearance either
    assert np.all(np.isinf(res.clearance[res.t < appears, 0]))
    # back on the reference once past the obstacle
    xr, _ = sc.vehicles[0].reference.evaluate(res.t)
    err = np.linalg.norm(res.position[:, 0] - xr, axis=1)
    assert err[res.t > 13.0].max() < 0.05
    assert m["final_position_error_m"] < 0.05


finite = st.floats(-20, 20, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)


@settings(max_examples=300, deadline=None)
@given(x=vec3, v=vec3, q=st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3),
       w=vec3, n=vec3, d=st.floats(-1.0, 2.0), still=st.booleans(), steps=st.integers(1, 4),
       derivatives=st.sampled_from(["finite-difference", "exact"]))
def test_controller_never_returns_nan(x, v, q, w, n, d, still, steps, derivatives):
    p = QuadrotorParams()
    spec = VehicleSpec(name="q", params=p, goal=Goal([0, 0, 1]),
                       controller=p.default_controller().with_overrides(derivatives=derivatives))
    ctrl = AvoidanceController(spec, 0.002, GRAVITY)
    if np.linalg.norm(n) < 1e-9:
        n = np.array([0.0, 1.0, 0.0])
    if still:
        v = np.zeros(3)
    R = quat_to_matrix(np.array(q))
    for _ in range(steps):
        out = ctrl.update(0.0, x, v, R, w, obstacles=[(d, n)])
        assert np.all(np.isfinite(out.commands)) and np.all(out.commands >= 0.0)
        assert np.all(out.commands <= p.rotor_speed_max)
        assert np.all(np.isfinite(out.torque_body)) and np.isfinite(out.lyapunov)
