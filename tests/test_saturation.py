"""Bounded virtual inputs for Algorithm 2 (control/saturation.py), tested alone and in a closed loop
with the unchanged Algorithm 2 kernel, the prioritised mixer and the rigid-body integrator."""
from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from gyroavoid.control.saturation import (bounded_goal_force, clamp_thrust_state, limited_spring_potential,
                                          smooth_limit, thrust_envelope)
from gyroavoid.control.underactuated import CS_U, CS_UDOT, DERIV_FINITE_DIFFERENCE, algorithm2
from gyroavoid.dynamics.actuators import quadrotor_mix
from gyroavoid.dynamics.external import ENV_GRAVITY
from gyroavoid.dynamics.integrator import rkmk4_step
from gyroavoid.dynamics.rotor_mixer import mix_prioritised, mix_prioritised_level, MIX_EXACT, MIX_YAW
from gyroavoid.vehicles import QuadrotorParams


def _curve(t):
    """A smooth test curve f(t) and its two derivatives."""
    f = np.array([3 * math.sin(t), 2 * math.cos(1.3 * t), 1.5 * t])
    fd = np.array([3 * math.cos(t), -2.6 * math.sin(1.3 * t), 1.5])
    fdd = np.array([-3 * math.sin(t), -3.38 * math.cos(1.3 * t), 0.0])
    return f, fd, fdd


def test_smooth_limit_bound_and_derivatives():
    F = 2.0
    for t in np.linspace(-2, 3, 41):
        f, fd, fdd = _curve(t)
        g, gd, gdd = (np.array(a) for a in smooth_limit(f, fd, fdd, F))
        assert np.linalg.norm(g) < F
        np.testing.assert_allclose(g, f / math.sqrt(1 + f @ f / F ** 2), rtol=1e-14)
        h = 1e-5
        gp = np.array(smooth_limit(*_curve(t + h), F)[0])
        gm = np.array(smooth_limit(*_curve(t - h), F)[0])
        np.testing.assert_allclose(gd, (gp - gm) / (2 * h), atol=1e-7)
        gdp = np.array(smooth_limit(*_curve(t + h), F)[1])
        gdm = np.array(smooth_limit(*_curve(t - h), F)[1])
        np.testing.assert_allclose(gdd, (gdp - gdm) / (2 * h), atol=1e-6)
    # identity for F = inf and near zero; no NaN at f = 0
    f, fd, fdd = _curve(0.4)
    np.testing.assert_allclose(smooth_limit(f, fd, fdd, math.inf)[0], f, rtol=0)
    z = np.zeros(3)
    assert np.all(np.isfinite(np.array(smooth_limit(z, z, z, 1.0))))


def test_potential_is_the_spring_integral():
    k_x, F = 1.5, 2.0
    rng = np.random.default_rng(3)
    for k in range(50):
        dx = rng.normal(size=3) * rng.uniform(0.01, 10)
        h = 1e-6
        grad = np.array([(limited_spring_potential(k_x, dx + h * e, F) - limited_spring_potential(k_x, dx - h * e, F))
                         / (2 * h) for e in np.eye(3)])
        z = np.zeros(3)
        np.testing.assert_allclose(grad, np.array(smooth_limit(k_x * dx, z, z, F)[0]), rtol=1e-6, atol=1e-9)
    assert limited_spring_potential(k_x, np.array([1e-8, 0, 0]), F) == pytest.approx(0.5 * k_x * 1e-16, rel=1e-9)


def test_bounded_goal_force_bound_and_derivatives():
    m, k_x, k_v, Fx, Fv = 0.5, 1.0, 1.5, 1.2, 0.8
    z = np.zeros(3)
    rng = np.random.default_rng(4)
    for k in range(100):
        dx, dv, da, dj = (rng.normal(size=3) * s for s in (5.0, 3.0, 2.0, 1.0))
        f, fd, fdd = (np.array(a) for a in bounded_goal_force(m, k_x, k_v, Fx, Fv, dx, dv, da, dj, z, z, z))
        assert np.linalg.norm(f) < Fx + Fv
        # along Δx(t) = dx + dv t + da t²/2 + dj t³/6 the derivatives match finite differences
        def at(t):
            x = dx + dv * t + da * t * t / 2 + dj * t ** 3 / 6
            v = dv + da * t + dj * t * t / 2
            a = da + dj * t
            return bounded_goal_force(m, k_x, k_v, Fx, Fv, x, v, a, dj, z, z, z)
        h = 1e-5
        np.testing.assert_allclose(fd, (np.array(at(h)[0]) - np.array(at(-h)[0])) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(fdd, (np.array(at(h)[1]) - np.array(at(-h)[1])) / (2 * h), atol=1e-5)
    # F = inf: the paper's linear law
    dx, dv = np.array([1.0, -2, 3]), np.array([0.5, 0, -1])
    f = np.array(bounded_goal_force(m, k_x, k_v, math.inf, math.inf, dx, dv, z, z, z, z, z)[0])
    np.testing.assert_allclose(f, -k_x * dx - k_v * dv)


def test_point_mass_lyapunov_with_bounded_goal_and_gyroscopic_terms():
    """V₀ = P(Δx) + ½m‖ẋ‖² never increases (gyroscopic term does no work), and the force is bounded."""
    from gyroavoid.control.gyroscopic import total_gyroscopic_force
    m, k_x, k_v, Fx, Fv, Fg = 2.0, 1.0, 1.0, 0.3, 1.0, 2.0
    c, rho = np.array([5.0, 0.3, 0.0]), 1.0
    z = np.zeros(3)

    def acc(x, v):
        d = np.linalg.norm(x - c) - rho
        n = (c - x) / np.linalg.norm(c - x)
        fg, _ = total_gyroscopic_force(v, n[None, :], np.array([d]), np.array([True]), 1, 5.0, 1.0, 3.0, 1, 0.5,
                                       0.5, Fg)
        fgoal = np.array(bounded_goal_force(m, k_x, k_v, Fx, Fv, x - np.array([10.0, 0, 0]), v, z, z, z, z, z)[0])
        return (fgoal + fg) / m, np.linalg.norm(fgoal + fg)

    x, v = np.array([-10.0, 0.0, 0.0]), np.zeros(3)
    V = lambda x, v: limited_spring_potential(k_x, x - np.array([10.0, 0, 0]), Fx) + 0.5 * m * v @ v
    h, V_prev, f_peak, d_min = 0.01, V(x, v), 0.0, np.inf
    for k in range(15000):
        a1, f1 = acc(x, v)
        a2, _ = acc(x + 0.5 * h * v, v + 0.5 * h * a1)
        a3, _ = acc(x + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
        a4, _ = acc(x + h * (v + 0.5 * h * a2), v + h * a3)
        x, v = x + h * (v + h * (a1 + a2 + a3) / 6), v + h * (a1 + 2 * a2 + 2 * a3 + a4) / 6
        Vk = V(x, v)
        assert Vk <= V_prev + 1e-6
        V_prev = Vk
        f_peak = max(f_peak, f1)
        d_min = min(d_min, np.linalg.norm(x - c) - rho)
    assert f_peak < Fx + Fv + Fg
    assert d_min > 0.0
    assert np.linalg.norm(x - np.array([10.0, 0, 0])) < 0.05


def test_thrust_envelope_leaves_the_torque_reserve():
    p = QuadrotorParams()
    lo_w, hi_w, reserve = 200.0, 700.0, 0.05
    u_lo, u_hi = thrust_envelope(p.k_t, p.arm, lo_w, hi_w, reserve)
    assert u_lo == pytest.approx(4 * p.k_t * lo_w ** 2 + reserve / p.arm)
    assert u_hi == pytest.approx(4 * p.k_t * hi_w ** 2 - reserve / p.arm)
    rng = np.random.default_rng(5)
    sp = np.zeros(4)
    for k in range(3000):
        u = rng.uniform(u_lo, u_hi)
        t = rng.normal(size=2)
        t *= rng.uniform(0, 1) * reserve / np.abs(t).sum()
        for yaw in (0.0, 1e3):   # roll/pitch and thrust exact, whatever yaw is asked for
            level, thr, tq = mix_prioritised_level(p.k_t, p.k_m, p.arm, u, np.r_[t, yaw], lo_w, hi_w, sp)
            assert level <= MIX_YAW and thr == pytest.approx(u) and np.allclose(tq[:2], t, atol=1e-12)
        level, thr, tq = mix_prioritised_level(p.k_t, p.k_m, p.arm, u, np.r_[0.5 * t, 0.0], lo_w, hi_w, sp)
        assert level == MIX_EXACT      # with half the reserve, zero yaw is exact too
    mid = thrust_envelope(p.k_t, p.arm, lo_w, hi_w, 1e3)       # reserve too large: the middle
    assert mid[0] == mid[1]


def test_clamp_thrust_state():
    assert clamp_thrust_state(5.0, 1.0, 1.0, 10.0) == (5.0, 1.0, False)
    assert clamp_thrust_state(12.0, 3.0, 1.0, 10.0) == (10.0, 0.0, True)
    assert clamp_thrust_state(12.0, -3.0, 1.0, 10.0) == (10.0, -3.0, True)
    assert clamp_thrust_state(0.5, -2.0, 1.0, 10.0) == (1.0, 0.0, True)
    assert clamp_thrust_state(0.5, 2.0, 1.0, 10.0) == (1.0, 2.0, True)
    u, ud, c = clamp_thrust_state(math.nan, math.nan, 1.0, 10.0)
    assert (u, ud, c) == (1.0, 0.0, True)


@numba.njit(cache=False)
def _closed_loop(bounded, mass, J, kt, km, arm, wmin, wmax, k_x, k_v, k_eta, k_zeta, Fx, Fv, reserve, x0, xd, h, n):
    """Algorithm 2 (unchanged kernel) + mixer + RKMK4; bounded: the three pieces of control/saturation.py.

    The bounded desired force enters through Algorithm 2's f_gyro argument, which is added to
    f_d and differenced like it (finite-difference mode): f_gyro = f_goal,bounded − f_goal,linear.
    """
    x = x0.copy()
    v = np.zeros(3)
    R = np.eye(3)
    w = np.zeros(3)
    e = np.array([0.0, 0.0, 1.0])
    g = np.array([0.0, 0.0, -9.81])
    cst = np.zeros(16)
    sp = np.zeros(4)
    z3 = np.zeros(3)
    f_ext = mass * g
    u_lo, u_hi = thrust_envelope(kt, arm, wmin, wmax, reserve)
    u_lo = max(u_lo, 0.05)
    n_sat = 0
    min_up = 1.0
    ok = True
    for k in range(n):
        dx = x - xd
        inject = np.zeros(3)
        if bounded:
            fb, _, _ = bounded_goal_force(mass, k_x, k_v, Fx, Fv, dx, v, z3, z3, z3, z3, z3)
            for i in range(3):
                inject[i] = fb[i] + k_x * dx[i] + k_v * v[i]
        thrust, tau, V2 = algorithm2(mass, J, e, k_x, k_v, k_eta, k_zeta, 2.0, 0.05, DERIV_FINITE_DIFFERENCE, h,
                                     x, v, R, w, xd, z3, z3, z3, z3, f_ext, z3, inject, cst)
        if bounded:
            uc, udc, _ = clamp_thrust_state(cst[CS_U], cst[CS_UDOT], u_lo, u_hi)
            cst[CS_U] = uc
            cst[CS_UDOT] = udc
            sat, thr, tq = mix_prioritised(kt, km, arm, uc, tau, wmin, wmax, sp)
        else:
            sat, thr, tqa = quadrotor_mix(kt, km, arm, thrust, tau, wmin, wmax, sp)
            tq = (tqa[0], tqa[1], tqa[2])
        if sat:
            n_sat += 1
        for i in range(4):
            if sp[i] < wmin or sp[i] > wmax:
                ok = False
        fbody = np.array([0.0, 0.0, thr])
        tb = np.array([tq[0], tq[1], tq[2]])
        rkmk4_step(x, v, R, w, h, mass, J, fbody, tb, ENV_GRAVITY, g, 0.0)
        if not np.all(np.isfinite(x)) or np.linalg.norm(x) > 1e3:
            ok = False
            break
        min_up = min(min_up, R[2, 2])
    return ok, np.linalg.norm(x - xd), n_sat / n, min_up


def test_bounded_chain_keeps_algorithm2_stable_when_the_rotors_saturate():
    """Stiff gains (k_x = k_v = 3) and rotors limited to 560 rad/s (7 N, 1.4 m g) from 10.8 m away:
    the paper's chain with a clipping mixer saturates and flips over; with the bounded desired
    force (F_x = F_v = 1.5 N), the anti-windup envelope and the prioritised mixer it converges
    without a single saturated period, nearly level."""
    p = QuadrotorParams()
    J = np.array(p.inertia)
    args = (p.mass, J, p.k_t, p.k_m, p.arm, 0.0, 560.0, 3.0, 3.0, 6.0, 12.0, 1.5, 1.5, 0.05,
            np.array([-10.0, 4.0, 1.0]), np.array([0.0, 0.0, 1.0]), 0.002, 20000)
    ok, err, sat, up = _closed_loop(False, *args)
    assert not ok or err > 1.0 or up < 0.0          # the paper's chain fails
    assert sat > 0.05                             # (the run stops when it diverges)
    ok, err, sat, up = _closed_loop(True, *args)
    assert ok and err < 1e-3 and sat == 0.0 and up > 0.98
