"""Control bounds in the closed loop (issue 8): thrust and rotor limits hold, the allocation is
exact when the wrench is reachable, the bounded chain keeps Algorithm 2 stable.

Physics checks, not self-consistency: every recorded command is inside its box; a box wide
enough to contain the pseudo-inverse solution gives the paper's trajectory; the paper's chain
with tight rotors and stiff gains leaves for kilometres while the bounded chain converges.
"""
from __future__ import annotations

import numpy as np
import pytest

from gyroavoid.dynamics.bounded_allocation import bounded_allocation, force_priority_weights
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate, simulate_batch
from gyroavoid.vehicles.satellite import satellite_allocation_matrix


def _vehicle(result):
    return result.metrics["vehicles"][0]


def test_fig2_with_one_way_thrusters_stays_inside_the_bounds_and_converges():
    r = simulate(load_scenario("paper-satellite-bounded"))
    m = _vehicle(r)
    u = r.controls[:, 0, :10]
    assert u.min() >= 0.0 and u.max() <= 0.3            # every recorded thrust in [0, 0.3] N, exactly
    assert m["min_thrust_N"] >= 0.0 and m["max_thrust_N"] <= 0.3
    assert m["max_thrust_N"] == pytest.approx(0.3)      # and the limit is actually used
    assert not m["collided"] and m["min_clearance_m"] > 1.0
    assert m["final_position_error_m"] < 1e-3 and m["final_attitude_error_deg"] < 1e-6
    # the command was reachable nearly always: the force (which carries Γẋ) is met to 1e-7 N
    assert m["peak_force_error_N"] < 1e-6
    assert m["max_lyapunov_increase"] < 1e-9            # V of eq. (9) with the bounded spring does not increase
    # the path still bends around the sphere (Fig. 2): it leaves the straight line by > 1 m
    assert np.abs(r.position[:, 0, 1]).max() > 1.0


def test_a_box_containing_the_pseudo_inverse_gives_the_paper_trajectory():
    """thrust_min = −1e3, thrust_max = 1e3 N: B⁺ w is inside the box, so the bounded allocation
    must return the least-norm exact solution, i.e. B⁺ w, and the run must be the paper's."""
    paper = simulate(load_scenario("paper-satellite"))
    boxed = simulate(load_scenario("paper-satellite", overrides=["params.thrust_min=-1000.0",
                                                                 "params.thrust_max=1000.0"]))
    assert _vehicle(boxed)["peak_wrench_error"] < 1e-9
    assert _vehicle(boxed)["saturated_fraction"] == 0.0
    assert np.abs(boxed.position - paper.position).max() < 1e-9
    assert np.abs(boxed.controls - paper.controls).max() < 1e-9


def test_unreachable_wrench_is_reported_and_the_force_is_kept_before_the_torque():
    """0.1 N thrusters cannot follow Fig. 2's default gains: the run reports saturation and a
    wrench error; the allocation shares the error in favour of the force (weights 1 : 100)."""
    r = simulate(load_scenario("paper-satellite", overrides=["params.thrust_max=0.1", "duration=5.0"]))
    m = _vehicle(r)
    assert r.controls[:, 0, :10].min() >= 0.0 and r.controls[:, 0, :10].max() <= 0.1
    assert m["saturated_fraction"] > 0.5 and m["peak_wrench_error"] > 0.1
    # the allocation itself: a box-feasible least-squares answer whose force error is the smaller share
    B = satellite_allocation_matrix(0.1, 0.1)
    w = np.array([0.3, -0.2, 0.1, 0.05, 0.02, -0.04])   # torque far beyond 0.1 N thrusters, small force
    u, err = bounded_allocation(B, w, np.zeros(10), np.full(10, 0.1), force_priority_weights(0.01))[:2]
    u1 = bounded_allocation(B, w, np.zeros(10), np.full(10, 0.1))[0]   # equal weights, for comparison
    assert np.linalg.norm((B @ u - w)[3:]) < np.linalg.norm((B @ u1 - w)[3:])
    res = B @ u - w
    assert np.all(u >= 0.0) and np.all(u <= 0.1)
    assert np.linalg.norm(res[3:]) < 0.05 * np.linalg.norm(res[:3])


def test_fig4_with_rotor_limits_stays_inside_them_and_converges():
    r = simulate(load_scenario("paper-quadrotor-bounded"))
    m = _vehicle(r)
    w = r.controls[:, 0, :4]
    assert w.min() >= 300.0 and w.max() <= 600.0
    assert m["min_rotor_speed_rad_s"] >= 300.0 and m["max_rotor_speed_rad_s"] <= 600.0
    assert not m["collided"] and m["min_clearance_m"] > 0.3
    assert m["final_position_error_m"] < 0.02
    assert m["saturated_fraction"] < 0.005              # the envelope keeps the chain's requests reachable
    assert np.abs(r.position[:, 0, 1]).max() > 0.4       # it bends around the cylinder (Fig. 4)


def test_bounded_chain_keeps_algorithm2_stable_where_the_paper_chain_flips():
    """Rotors limited to 560 rad/s (1.4 m g), stiff gains k_x = k_v = 3, start 11 m away: the
    paper's chain winds up and turns over; the bounded chain converges without saturating."""
    base = ["params.rotor_speed_limits=[0.0, 560.0]", "controller.k_x=3.0", "controller.k_v=3.0",
            "vehicles[0].position=[-10.0, 4.0, 1.0]", "duration=40.0"]
    paper = simulate(load_scenario("paper-quadrotor", overrides=base))
    bounded = simulate(load_scenario("paper-quadrotor", overrides=base + [
        "controller.force_limit_position=1.5", "controller.force_limit_velocity=1.5",
        "controller.torque_reserve=0.05"]))
    mp, mb = _vehicle(paper), _vehicle(bounded)
    assert mp["final_position_error_m"] > 100.0 and paper.rotation[:, 0, 2, 2].min() < 0.0   # flipped
    assert mb["final_position_error_m"] < 1e-6 and mb["saturated_fraction"] == 0.0
    assert bounded.rotation[:, 0, 2, 2].min() > 0.95                                     # tilt < 18°
    for res in (paper, bounded):                                                         # limits hold in both
        assert res.controls[:, 0, :4].min() >= 0.0 and res.controls[:, 0, :4].max() <= 560.0


def test_batch_equals_single_run_with_bounds():
    scs = [load_scenario("paper-satellite-bounded", overrides=["duration=20.0"]),
           load_scenario("paper-satellite", overrides=["params.thrust_max=0.2", "duration=20.0"])]
    batch = simulate_batch(scs, record_every=1, record=("position", "controls"), dtype=np.float64)
    for k, sc in enumerate(scs):
        single = simulate(sc)
        assert np.abs(batch.records["position"][k] - single.position).max() < 1e-9
        assert np.abs(batch.records["controls"][k][..., :10] - single.controls[..., :10]).max() < 1e-9
