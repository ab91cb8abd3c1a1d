"""Multirotors as data (issue 13): layouts, the N-rotor prioritised mixer, presets, RotorPy dicts,
scenario fields, motor lag, and the hexarotor preset flying past a block with its default gains."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.dynamics.bounded_allocation import ALLOC_WORK_SIZE, force_priority_weights
from gyroavoid.dynamics.rotor_mixer import (MIX_EXACT, MIX_ROLL_PITCH, MIX_YAW, mix_prioritised, mix_rotors)
from gyroavoid.vehicles import PRESETS, QuadrotorParams, from_rotorpy, preset, ring_layout, x_layout
from gyroavoid.simulation.world import VEHICLE_DTYPE

G = 9.81


def _record(p):
    rec = np.zeros(1, VEHICLE_DTYPE)[0]
    p.pack(rec)
    return rec


def _mix(p, thrust, tau):
    rec = _record(p)
    n = p.n_rotors
    speeds = np.zeros(12)
    work = np.empty(ALLOC_WORK_SIZE + 9)
    level, f, t = mix_rotors(rec["B"], n, rec["u_lo"], rec["u_hi"], p.rotor_speed_min, p.rotor_speed_max,
                             force_priority_weights(0.01), thrust, np.asarray(tau, float), speeds, work)
    return level, f, np.array(t), speeds[:n]


def _wrench(p, speeds):
    """Eqs. (15)-(16) for any layout, summed rotor by rotor: thrust k_t ω² along z at r_j,
    drag moment σ_j k_m ω² about z (independent of the mixer's matrix)."""
    pos, dirs = p.layout()
    f = 0.0
    tau = np.zeros(3)
    for r, s, w in zip(pos, dirs, speeds):
        T = p.k_t * w * w
        f += T
        tau += np.cross(r, [0.0, 0.0, T]) + [0.0, 0.0, s * p.k_m * w * w]
    return f, tau


LAYOUTS = {
    "plus-as-data": QuadrotorParams(rotor_positions=((0.17, 0, 0), (0, -0.17, 0), (-0.17, 0, 0), (0, 0.17, 0)),
                                    rotor_directions=(1, -1, 1, -1)),
    "x": QuadrotorParams(rotor_positions=x_layout(0.17)[0], rotor_directions=x_layout(0.17)[1]),
    "hexa": preset("hexarotor"),
    "octo": QuadrotorParams(mass=2.0, rotor_positions=ring_layout(8, 0.3)[0], rotor_directions=ring_layout(8, 0.3)[1]),
    "non-planar": QuadrotorParams(rotor_positions=((0.2, 0, 0.05), (0, -0.15, -0.03), (-0.2, 0.02, 0.05),
                                                   (0, 0.15, -0.03)), rotor_directions=(1, -1, 1, -1)),
}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_reachable_command_is_met_exactly(name):
    p = LAYOUTS[name].validated()
    hover = p.mass * G
    tau = np.array([0.02, -0.015, 0.004])
    level, f, t, speeds = _mix(p, hover, tau)
    assert level == MIX_EXACT
    f_phys, t_phys = _wrench(p, speeds)
    assert f_phys == pytest.approx(hover, rel=1e-9)
    np.testing.assert_allclose(t_phys, tau, atol=1e-9)
    assert f == pytest.approx(f_phys, rel=1e-12)
    np.testing.assert_allclose(t, t_phys, atol=1e-12)
    assert np.all(speeds >= p.rotor_speed_min) and np.all(speeds <= p.rotor_speed_max)


def test_general_mixer_equals_closed_form_on_the_paper_layout():
    p = LAYOUTS["plus-as-data"].validated()
    paper = QuadrotorParams()
    rng = np.random.default_rng(7)
    for _ in range(50):
        u = rng.uniform(2.0, 8.0)
        tau = rng.normal(0.0, [0.05, 0.05, 0.01])
        s_cf = np.zeros(4)
        sat, f_cf, t_cf = mix_prioritised(paper.k_t, paper.k_m, paper.arm, u, tau, 0.0, 1500.0, s_cf)
        level, f, t, s = _mix(p, u, tau)
        if not sat:
            assert level == MIX_EXACT
            np.testing.assert_allclose(s, s_cf, rtol=1e-7)


def test_yaw_gives_way_first_then_roll_pitch():
    p = preset("hexarotor")
    hover = p.mass * G
    level, f, t, speeds = _mix(p, hover, [0.0, 0.0, 5.0])            # far beyond the yaw authority
    assert level == MIX_YAW
    assert f == pytest.approx(hover, rel=1e-9)
    assert abs(t[0]) < 1e-9 and abs(t[1]) < 1e-9 and 0.0 < t[2] < 5.0
    level, f, t, speeds = _mix(p, hover, [50.0, 25.0, 0.0])          # roll/pitch beyond reach
    assert level == MIX_ROLL_PITCH
    assert f == pytest.approx(hover, rel=1e-9)
    assert t[0] / t[1] == pytest.approx(2.0, rel=1e-6)              # the direction of the torque is kept
    assert np.all(speeds <= p.rotor_speed_max + 1e-9)


def test_non_finite_command_gives_finite_speeds():
    p = preset("crazyflie")
    level, f, t, speeds = _mix(p, math.nan, [math.inf, 0.0, math.nan])
    assert level != MIX_EXACT and np.all(np.isfinite(speeds))


def test_rank_deficient_layout_is_refused_in_one_line():
    p = QuadrotorParams(rotor_positions=((0.1, 0, 0), (0.2, 0, 0), (-0.1, 0, 0), (-0.2, 0, 0)))
    with pytest.raises(ValueError, match=r"^params.rotor_positions: this layout cannot produce thrust and three "
                                         r"independent torques \(mixing matrix rank 3 < 4"):
        p.validated()
    same_spin = QuadrotorParams(rotor_positions=x_layout(0.1)[0], rotor_directions=(1, 1, 1, 1))
    with pytest.raises(ValueError, match="rank 3 < 4"):
        same_spin.validated()
    with pytest.raises(ValueError, match="rotor_directions: each must be"):
        QuadrotorParams(rotor_positions=x_layout(0.1)[0], rotor_directions=(1, -1, 2, -1)).validated()


def test_presets_hover_and_scale():
    for name in PRESETS:
        p = preset(name)
        n = p.n_rotors
        assert n * p.k_t * p.hover_rotor_speed ** 2 == pytest.approx(p.mass * G, rel=1e-12)
        assert p.hover_rotor_speed < p.rotor_speed_max
        assert p.mass >= 2.0 if name == "quad-2kg" else True
    cf = preset("crazyflie")
    assert (cf.mass, cf.n_rotors, cf.motor_time_constant, cf.rotor_speed_max) == (0.03, 4, 0.072, 2500.0)
    assert preset("hexarotor").n_rotors == 6
    assert preset("paper") == QuadrotorParams()
    with pytest.raises(ValueError, match="unknown preset 'crazy'"):
        preset("crazy")


def test_chain_bandwidths_rule():
    assert QuadrotorParams().chain_bandwidths() == (12.0, 6.0, 1.5)    # the paper vehicle keeps its gains
    k_zeta, k_eta, w = preset("crazyflie").chain_bandwidths()
    assert k_zeta == pytest.approx(0.5 / 0.072) and k_eta == pytest.approx(0.25 / 0.072)
    assert w == pytest.approx(k_eta / 4)


rotorpy = pytest.importorskip("rotorpy")


def test_from_rotorpy_matches_rotorpy_allocation():
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.hummingbird_params import quad_params as hb
    from rotorpy.vehicles.multirotor import Multirotor

    for qp in (quad_params, hb):
        p = from_rotorpy(qp)
        M = p.mixing_matrix()                             # [u; τ] per ω²
        ref = Multirotor(qp).f_to_TM * qp["k_eta"]        # RotorPy's [T; M] per ω² (per rotor force k_eta ω²)
        np.testing.assert_allclose(M, ref, rtol=1e-12, atol=1e-18)
    cf = from_rotorpy(quad_params)
    assert cf.mass == 0.03 and cf.motor_time_constant == 0.072 and cf.rotor_speed_max == 2500.0
    with pytest.raises(ValueError, match="rotorpy params: missing 'k_eta'"):
        from_rotorpy({k: v for k, v in quad_params.items() if k != "k_eta"})


# ------------------------------------------------------------------ scenario files

def _toml(params: str) -> str:
    return f"""
name = "mr"
duration = 1.0
dt = 0.01
[environment]
gravity = [0.0, 0.0, -9.81]
[[vehicles]]
name = "v"
model = "quadrotor"
position = [0.0, 0.0, 1.0]
goal = {{ position = [1.0, 0.0, 1.0] }}
params = {{ {params} }}
"""


def test_scenario_preset_and_layout_fields():
    from gyroavoid.scenarios import loads_scenario

    s = loads_scenario(_toml('preset = "crazyflie", motor_time_constant = 0.05'))
    p = s.vehicles[0].params
    assert (p.mass, p.n_rotors, p.motor_time_constant) == (0.03, 4, 0.05)
    assert s.vehicles[0].controller.k_zeta == pytest.approx(10.0)      # gains from the vehicle: 0.5/τ_m
    s = loads_scenario(_toml('rotor_positions = [[0.2, 0, 0], [0.1, 0.17, 0], [-0.1, 0.17, 0], [-0.2, 0, 0], '
                             '[-0.1, -0.17, 0], [0.1, -0.17, 0]], rotor_directions = [1, -1, 1, -1, 1, -1]'))
    assert s.vehicles[0].params.n_rotors == 6


@pytest.mark.parametrize("params, msg", [
    ('preset = "crazyfly"', "vehicles[0].params.preset: unknown preset 'crazyfly' (did you mean 'crazyflie'?)"),
    ('rotor_positions = [[0.1, 0, 0], [0.2, 0, 0], [-0.1, 0, 0], [-0.2, 0, 0]]', "rank 3 < 4"),
    ('rotor_positions = [[0.1, 0, 0], [0.2, 0]]',
     "vehicles[0].params.rotor_positions[1]: must be an array of 3 numbers, got 2"),
    ('motor_time_constant = -1.0', "motor_time_constant: must be a finite number >= 0"),
])
def test_scenario_field_errors_are_one_line(params, msg):
    from gyroavoid.errors import ScenarioError
    from gyroavoid.scenarios import loads_scenario

    with pytest.raises(ScenarioError) as e:
        loads_scenario(_toml(params))
    assert msg in str(e.value) and "\n" not in str(e.value)


# ------------------------------------------------------------------ flying, in gyroavoid's simulator

def _block_run(p, duration=30.0, dt=0.005, start=(-3.0, 0.05, 1.0), goal=(3.0, 0.0, 1.0), **controller):
    from gyroavoid.geometry.shapes import Box
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation.spec import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec

    ctrl = p.default_controller().with_overrides(**controller)
    v = VehicleSpec(name="v", params=p, goal=Goal(list(goal), None, 0.02), position=list(start), controller=ctrl)
    ob = ObstacleSpec(shape=Box((0.5, 0.5, 3.0)), position=(0.0, 0.0, 1.5))
    sc = Scenario(name="block", vehicles=[v], obstacles=[ob], duration=duration, dt=dt,
                  environment=Environment(gravity=(0.0, 0.0, -G)), record_every=10)
    return simulate(sc)


def test_hexarotor_preset_flies_past_the_block_with_its_motor_lag():
    """The issue's criteria in gyroavoid's own simulator: hexarotor preset (30 ms motors simulated),
    default gains: no collision, within 2 cm of the goal, never 5 cm below the start, rotor
    commands within the speed limits (measured: clearance 0.167 m with the gentle turn, above
    0.3 m with the previous k_g = 10 m)."""
    p = preset("hexarotor")
    assert p.motor_time_constant == 0.03
    r = _block_run(p)
    m = r.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.1
    assert m["final_position_error_m"] < 0.02
    assert 1.0 - r.position[:, 0, 2].min() < 0.05
    assert p.rotor_speed_min <= m["min_rotor_speed_rad_s"] and m["max_rotor_speed_rad_s"] <= p.rotor_speed_max
    assert m["rotor_energy_J"] > 0.0 and m["net_force_impulse_N_s"] > 0.0


def test_rotor_energy_and_net_impulse_against_closed_form_at_hover():
    """At an exact hover: rotor energy = n k_m ω_h³ T (ω_h = √(m g / n k_t)), net-force impulse 0."""
    p = preset("hexarotor", motor_time_constant=0.0)
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation.spec import Environment, Goal, Scenario, VehicleSpec

    v = VehicleSpec(name="v", params=p, goal=Goal([0.0, 0.0, 1.0], None, 0.02), position=[0.0, 0.0, 1.0])
    sc = Scenario(name="hover", vehicles=[v], duration=2.0, dt=0.01, environment=Environment(gravity=(0, 0, -G)))
    m = simulate(sc).metrics["vehicles"][0]
    wh = p.hover_rotor_speed
    assert m["rotor_energy_J"] == pytest.approx(6 * p.k_m * wh ** 3 * 2.0, rel=1e-9)
    assert m["net_force_impulse_N_s"] < 1e-9


@pytest.mark.parametrize("name", ["paper", "crazyflie", "hexarotor", "quad-2kg"])
def test_every_preset_flies_its_scaled_fig4_scene_with_default_gains(name):
    """Fig. 4's scene (start (−3, 0.15, 1), goal (3, 0, 1), a 0.3 m cylinder at the origin) scaled
    horizontally by the preset's bounding radius over the paper vehicle's, 40 s, default gains
    (safe profile), motor lag simulated: no collision, at the goal, no altitude lost, rotor speeds
    within the preset's limits. Measured 2026-12-20 with the gentle turn: clearance 0.26 / 0.59 / 0.24 / 0.30 m, time
    to goal 13.2 / 16.9 / 15.5 / 18.9 s (paper, crazyflie, hexarotor, quad-2kg; with the previous k_g = 10 m
    0.51 / 0.59 / 0.49 / 0.55 m and 14.5 / 20.4 / 16.7 / 19.9 s)."""
    from gyroavoid.geometry import Cylinder
    from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec, simulate
    p = preset(name)
    s = p.default_shape().radius / preset("paper").default_shape().radius
    v = VehicleSpec(name="v", params=p, position=[-3.0 * s, 0.15 * s, 1.0], goal=Goal([3.0 * s, 0.0, 1.0], None, 0.02),
                    controller=p.default_controller())
    ob = ObstacleSpec(Cylinder(radius=0.3 * s, length=3.0), position=[0.0, 0.0, 1.5])
    r = simulate(Scenario(name="fig4", vehicles=[v], obstacles=[ob], duration=40.0, dt=0.002,
                          environment=Environment(gravity=[0.0, 0.0, -9.81])))
    m = r.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert m["final_position_error_m"] < 1e-3 and m["time_to_goal_s"] < 25.0
    assert 1.0 - r.position[:, 0, 2].min() < 0.01
    assert p.rotor_speed_min <= m["min_rotor_speed_rad_s"] and m["max_rotor_speed_rad_s"] <= p.rotor_speed_max


def test_a_hexarotor_run_saves_and_reloads_all_six_rotor_speeds(tmp_path):
    """trajectory.npz and scene.json carry every rotor of a six-rotor vehicle (they held 4)."""
    p = preset("hexarotor", motor_time_constant=0.0)
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation.scene_io import load_run
    from gyroavoid.simulation.spec import Environment, Goal, Scenario, VehicleSpec

    v = VehicleSpec(name="v", params=p, goal=Goal([0.5, 0.0, 1.0], None, 0.02), position=[0.0, 0.0, 1.0])
    sc = Scenario(name="hexa", vehicles=[v], duration=1.0, dt=0.01, environment=Environment(gravity=(0, 0, -G)))
    r = simulate(sc)
    r.save(tmp_path)
    with np.load(tmp_path / "trajectory.npz") as z:
        assert z["controls"].shape == (len(r.t), 1, 6) and int(z["controls_count"][0]) == 6
        np.testing.assert_array_equal(z["controls"], np.asarray(r.controls)[:, :, :6])
        assert np.all(z["controls"][:, 0, 4:] > 0.0)    # rotors 5 and 6 spin
        z_controls = z["controls"]
    run = load_run(tmp_path)
    assert run.scenario.vehicles[0].n_controls == 6
    np.testing.assert_array_equal(run.controls[:, :, :6], z_controls)
