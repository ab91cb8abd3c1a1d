"""Guarantee-aware activation (control/guarantee.py): the formulas, and a numerical check in the real
simulator — randomised approaches at the derived setting never come closer than d_s, and at clearly
smaller settings they collide (docs/control-bounds.md has the full-size numbers)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.control.guarantee import (backstepping_delay, detection_range_for, gain_for, guaranteed_config,
                                         max_speed_for, turn_distance, turn_radius)
from gyroavoid.geometry.shapes import Box, Sphere
from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec, simulate
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams

# ---------------------------------------------------------------------------------------------
# formulas


def test_plane_and_sphere_turn_distances():
    assert turn_radius(0.5, 1.0) == 2.0
    assert turn_distance(0.5, 1.0, 0.1) == pytest.approx(2.1)
    # circle of radius r tangent to the head-on line: closest approach to a sphere's centre
    a, v, ds, rho, rv = 0.4, 0.9, 0.1, 1.3, 0.2
    D = turn_distance(a, v, ds, rho, rv)
    r = v * v / a
    centre_dist = math.hypot(D + rho + rv, r)
    assert centre_dist - r == pytest.approx(rho + rv + ds, rel=1e-12)
    assert D < turn_distance(a, v, ds)                          # a sphere needs less room than a wall
    assert turn_distance(a, v, ds, 1e9) == pytest.approx(turn_distance(a, v, ds), rel=1e-8)
    assert turn_distance(a, 0.0, ds, rho) == pytest.approx(ds)   # at rest: just the safety distance


def test_detection_range_speed_and_gain_are_consistent():
    a, ds, dt, m, F = 0.4, 0.1, 0.01, 5.0, 2.5
    for rad in (math.inf, 0.5, 2.0):
        for v in (0.2, 0.7, 1.3):
            for f in (0.0, 0.3):
                R = detection_range_for(a, v, ds, f, 0.2, rad, 0.15)
                assert R == pytest.approx((turn_distance(a, v, ds, rad, 0.15) + 0.2 * v) / (1 - f))
                assert max_speed_for(a, R, ds, f, 0.2, rad, 0.15) == pytest.approx(v, rel=1e-9)
            k_g = gain_for(m, a, v, ds, 1.0, F, dt, rad, 0.15)
            # the bounded term delivers exactly m a_max at d* = D_turn + v δ
            d_star = turn_distance(a, v, ds, rad, 0.15) + v * dt
            F_unb = k_g * v / d_star
            assert F_unb / math.sqrt(1 + (F_unb / F) ** 2) == pytest.approx(m * a, rel=1e-12)
            # with that gain the ramp earns nothing; with more gain the range shrinks, never below d*
            R_ramp = detection_range_for(a, v, ds, 0.5, dt, rad, 0.15, mass=m, k_g=k_g, force_limit=F)
            assert R_ramp == pytest.approx(d_star / 0.5, rel=1e-5)   # S is flat at 1: s* to ~1e-6
            R3 = detection_range_for(a, v, ds, 0.5, dt, rad, 0.15, mass=m, k_g=3 * k_g, force_limit=F)
            assert d_star < R3 < R_ramp
            with pytest.raises(ValueError, match="k_g"):
                detection_range_for(a, v, ds, 0.5, dt, rad, 0.15, mass=m, k_g=0.5 * k_g, force_limit=F)
    assert max_speed_for(a, 0.05, 0.1) == 0.0
    assert detection_range_for(a, 0.0, ds) == ds                     # zero speed: no NaN
    assert backstepping_delay(6.0, 12.0, 0.002) == pytest.approx(0.004)
    assert backstepping_delay(6.0, 12.0, 0.002, smooth=False) == pytest.approx(0.25 + 0.002)


def test_input_validation_names_the_argument():
    for call, name in [(lambda: turn_radius(0.0, 1.0), "a_max"), (lambda: turn_radius(1.0, -1.0), "speed"),
                       (lambda: turn_distance(1.0, 1.0, -0.1), "d_safe"),
                       (lambda: turn_distance(1.0, 1.0, 0.1, 0.0), "radius"),
                       (lambda: detection_range_for(1.0, 1.0, 0.1, ramp_fraction=1.0), "ramp_fraction"),
                       (lambda: detection_range_for(1.0, 1.0, 0.1, delay=math.nan), "delay"),
                       (lambda: max_speed_for(1.0, 0.0, 0.1), "detection_range"),
                       (lambda: gain_for(5.0, 1.0, 0.0, 0.1, 1.0), "speed"),
                       (lambda: gain_for(0.0, 1.0, 1.0, 0.1, 1.0), "mass"),
                       (lambda: gain_for(5.0, 1.0, 1.0, 0.1, 1.0, force_limit=4.0), "force_limit"),
                       (lambda: gain_for(5.0, 1.0, 1.0, 0.1, "x"), "v_max"),
                       (lambda: backstepping_delay(0.0, 1.0, 0.01), "k_eta")]:
        with pytest.raises(ValueError, match=name):
            call()


def test_guaranteed_config_sets_the_missing_parameter():
    p = SatelliteParams()
    base = p.default_controller("paper").with_overrides(gyro_force_limit=2.5, k_g=1.0)   # on/off: f = 0
    c = guaranteed_config(base, mass=p.mass, a_max=0.4, speed=0.8, d_safe=0.1, dt=0.01, radius=1.0,
                          vehicle_radius=0.15)
    assert c.k_g == pytest.approx(gain_for(p.mass, 0.4, 0.8, 0.1, base.v_max, 2.5, 0.01, 1.0, 0.15))
    assert c.detection_range == pytest.approx(detection_range_for(0.4, 0.8, 0.1, 0.0, 0.01, 1.0, 0.15))
    g = guaranteed_config(c, mass=p.mass, a_max=0.4, speed=0.8, d_safe=0.1, dt=0.01, solve_for="gain", radius=1.0,
                          vehicle_radius=0.15)
    assert g.detection_range == c.detection_range and g.k_g == pytest.approx(c.k_g)
    # smooth activation: the gain that makes the smaller (ramp-credited) range enough again
    sm = base.with_overrides(activation="smooth", distance_band=0.5, k_g=30.0)
    cs = guaranteed_config(sm, mass=p.mass, a_max=0.4, speed=0.8, d_safe=0.1, dt=0.01, radius=1.0,
                           vehicle_radius=0.15)
    gs = guaranteed_config(cs.with_overrides(k_g=1.0), mass=p.mass, a_max=0.4, speed=0.8, d_safe=0.1, dt=0.01,
                           solve_for="gain", radius=1.0, vehicle_radius=0.15)
    assert gs.k_g == pytest.approx(30.0, rel=1e-6)
    with pytest.raises(ValueError, match="speed"):
        guaranteed_config(c, mass=p.mass, a_max=0.4, speed=1.6, d_safe=0.1, dt=0.01, solve_for="gain", radius=1.0,
                          vehicle_radius=0.15)
    with pytest.raises(ValueError, match="solve_for"):
        guaranteed_config(c, mass=p.mass, a_max=0.4, speed=0.8, d_safe=0.1, dt=0.01, solve_for="speed")


# ---------------------------------------------------------------------------------------------
# numerical check in the simulator
#
# The thrusters are left unbounded here (no thrust_max: B⁺ allocation), so the turning acceleration is
# bounded by the smooth gyroscopic force limit (F_lim = 2.5 N, 5 kg: a_max = 0.4 m/s² is delivered once the term is
# ≥ 1.67 m a_max) and the goal and damping gains are made negligible (k_x = k_v = 1e-6): the
# vehicle coasts at its initial speed, as the derivation assumes, and only the avoidance term acts.

SAT = SatelliteParams()
RV = 0.15                       # the vehicle's shape: a sphere (a point vehicle of radius r_v)
A_MAX, F_LIM, D_S, DT = 0.4, 2.5, 0.1, 0.01


def _frame(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _approaches(n, seed):
    """Random approaches: a sphere (ρ 0.3–3 m, offset up to half its radius) or a wall (incidence
    0–60°), speed 0.3–1 m/s, direction random in 3-D, gain 1–3 × gain_for; every fifth head-on."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        out.append(dict(kind="wall" if rng.random() < 0.35 else "sphere", Q=_frame(rng), rho=rng.uniform(0.3, 3.0),
                        speed=rng.uniform(0.3, 1.0), frac=rng.uniform(0.0, 0.5), ang=rng.uniform(0.0, 60.0),
                        gmul=rng.uniform(1.0, 3.0), head_on=i % 5 == 0))
    return out


def _radius(ap):
    return ap["rho"] if ap["kind"] == "sphere" else math.inf


def _run_satellite(ap, R, k_g, activation, speed=None):
    v0 = ap["speed"] if speed is None else speed
    Q = ap["Q"]
    if ap["kind"] == "sphere":
        off = 0.0 if ap["head_on"] else ap["frac"] * (ap["rho"] + RV)
        start = R + 0.3 + ap["rho"] + RV
        x0, vel = np.array([-start, off, 0.0]), np.array([v0, 0.0, 0.0])
        obs = ObstacleSpec(Sphere(ap["rho"]), [0.0, 0.0, 0.0])
        T = 2 * start / v0 + 2.0
    else:
        th = 0.0 if ap["head_on"] else math.radians(ap["ang"])
        start = R + 0.3 + RV
        x0, vel = np.array([-start, 0.0, 0.0]), v0 * np.array([math.cos(th), math.sin(th), 0.0])
        obs = ObstacleSpec(Box([0.5, 60.0, 60.0]), Q @ np.array([0.25, 0.0, 0.0]), attitude=Q)
        T = start / v0 + math.pi * v0 / A_MAX + 4.0          # past the end of a quarter turn
    ctrl = SAT.default_controller().with_overrides(k_x=1e-6, k_v=1e-6, k_g=k_g, v_max=1.0, detection_range=R,
                                                   gyro_force_limit=F_LIM, activation=activation, distance_band=0.5)
    goal = Q @ (x0 + 40.0 * vel / v0)
    veh = VehicleSpec(name="sat", params=SAT, goal=Goal(goal.tolist(), None, 0.05), position=(Q @ x0).tolist(),
                      velocity=(Q @ vel).tolist(), controller=ctrl, shape=Sphere(RV))
    sc = Scenario(name="guarantee", vehicles=[veh], obstacles=[obs], duration=T, dt=DT, record_every=50)
    return simulate(sc).metrics["vehicles"][0]["min_clearance_m"]


def _derived(ap, activation):
    k_g = gain_for(SAT.mass, A_MAX, ap["speed"], D_S, 1.0, F_LIM, DT, _radius(ap), RV) * ap["gmul"]
    f = 0.5 if activation == "smooth" else 0.0
    R = detection_range_for(A_MAX, ap["speed"], D_S, f, DT, _radius(ap), RV, mass=SAT.mass, k_g=k_g, v_max=1.0,
                            force_limit=F_LIM)
    return R, k_g


@pytest.mark.parametrize("activation", ["on-off", "smooth"])
def test_derived_detection_range_keeps_the_safety_distance(activation):
    aps = _approaches(60, seed=81 if activation == "on-off" else 82)
    head_on = np.array([ap["head_on"] for ap in aps])
    at_R, at_half = [], []
    for ap in aps:
        R, k_g = _derived(ap, activation)
        at_R.append(_run_satellite(ap, R, k_g, activation))
        at_half.append(_run_satellite(ap, 0.5 * R, k_g, activation))
    at_R, at_half = np.array(at_R), np.array(at_half)
    assert np.all(at_R >= D_S), at_R.min()                       # never inside the safety distance
    assert np.mean(at_half <= 0.0) >= 0.3                        # half the range: collisions
    assert np.mean(at_half[head_on] <= 0.0) >= 0.8               # (head-on: nearly all)
    assert np.mean(at_half < D_S) >= 0.6


def test_max_speed_keeps_the_safety_distance_and_twice_it_does_not():
    aps = _approaches(40, seed=83)
    head_on = np.array([ap["head_on"] for ap in aps])
    safe, fast = [], []
    for ap in aps:
        R = 1.5
        v = max_speed_for(A_MAX, R, D_S, 0.0, DT, _radius(ap), RV)
        k_g = 1.5 * gain_for(SAT.mass, A_MAX, 2 * v, D_S, 1.0, F_LIM, DT, _radius(ap), RV)
        safe.append(_run_satellite(ap, R, k_g, "on-off", speed=v))
        fast.append(_run_satellite(ap, R, k_g, "on-off", speed=2 * v))
    safe, fast = np.array(safe), np.array(fast)
    assert np.all(safe >= D_S), safe.min()
    assert np.mean(fast <= 0.0) >= 0.6 and np.all(fast[head_on] <= 0.0)


def test_quadrotor_at_the_derived_range():
    """Algorithm 2 with its smooth activation, delay 2h (backstepping_delay): clears by d_s at R;
    at R/2 the safety distance is lost in most approaches."""
    P = QuadrotorParams()
    rv = P.arm + P.rotor_radius
    a_max, dtq = 2.8, 0.002                    # F_lim = 1.5 N on 0.5 kg: 3 m/s² asymptotically
    base = P.default_controller()
    delay = backstepping_delay(base.k_eta, base.k_zeta, dtq, smooth=True)
    rng = np.random.default_rng(84)
    at_R, at_half = [], []
    for trial in range(6):
        wall = trial % 2 == 0
        rho, v = rng.uniform(0.3, 2.0), rng.uniform(0.6, 1.5)
        rad = math.inf if wall else rho
        k_g = 1.5 * gain_for(P.mass, a_max, v, D_S, base.v_max, 1.5, delay, rad, rv)
        R = detection_range_for(a_max, v, D_S, base.distance_band, delay, rad, rv, mass=P.mass, k_g=k_g,
                                v_max=base.v_max, force_limit=1.5)
        yaw = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        c = np.array([0.0, 0.0, 2.0])
        for scale, out in ((1.0, at_R), (0.5, at_half)):
            Rs = scale * R
            if wall:
                start = Rs + 0.3 + rv
                Rw = np.column_stack([d, [-d[1], d[0], 0.0], [0.0, 0.0, 1.0]])
                obs = ObstacleSpec(Box([0.5, 60.0, 60.0]), (c + 0.25 * d).tolist(), attitude=Rw)
                T = start / v + math.pi * v / a_max + 3.0
            else:
                start = Rs + 0.3 + rho + rv
                obs = ObstacleSpec(Sphere(rho), c.tolist())
                T = 2 * start / v + 2.0
            x0 = c - start * d
            ctrl = base.with_overrides(k_x=1e-6, k_v=1e-6, k_g=k_g, detection_range=Rs, gyro_force_limit=1.5)
            veh = VehicleSpec(name="quad", params=P, goal=Goal((x0 + 40 * d).tolist(), None, 0.05),
                              position=x0.tolist(), velocity=(v * d).tolist(), controller=ctrl)
            sc = Scenario(name="guarantee-quad", vehicles=[veh], obstacles=[obs], duration=T, dt=dtq,
                          record_every=100, environment=Environment(gravity=[0.0, 0.0, -9.81]))
            out.append(simulate(sc).metrics["vehicles"][0]["min_clearance_m"])
    assert min(at_R) >= D_S, at_R
    assert np.mean(np.array(at_half) < D_S) >= 0.5, at_half
