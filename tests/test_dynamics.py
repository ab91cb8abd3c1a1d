"""Rigid-body dynamics (eqs. 1–3), f_ext models and thruster allocation, checked against physics.

Every reference here is independent of the integrator: conservation laws of the
torque-free rigid body, exact solutions (constant ω, free fall, a spinning body with a
body-fixed thrust), the order-4 convergence rate, and the Clohessy–Wiltshire closed form,
itself checked against scipy's solve_ivp of the same linear ODE.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import linprog, nnls
from scipy.spatial.transform import Rotation

from gyroavoid.dynamics import (ENV_GRAVITY, ENV_NONE, ENV_ORBIT, angular_momentum_world, cw_closed_form,
                                external_force, kinetic_energy, rkmk4_step)
from gyroavoid.dynamics.actuators import AllocationError, allocation_pseudo_inverse
from gyroavoid.geometry.so3 import expm_so3, logm_so3
from gyroavoid.vehicles import satellite_allocation_matrix

Z3 = np.zeros(3)
J_ASYM = np.array([0.1, 0.2, 0.3])  # kg m², three distinct principal moments
W_TUMBLE = np.array([0.3, 1.0, 0.1])  # rad/s, mostly about the intermediate axis: tumbling


def _run(x, v, R, w, h, n, mass=1.0, J=J_ASYM, f_body=Z3, tau_body=Z3, env=ENV_NONE, g=Z3, wc=0.0):
    for _ in range(n):
        rkmk4_step(x, v, R, w, h, mass, J, f_body, tau_body, env, g, wc)
    return x, v, R, w


# ----------------------------------------------------------------------------- torque-free body

def test_torque_free_tumbling_conserves_energy_momentum_and_stays_on_so3():
    """J=(0.1,0.2,0.3), ω≈(0.3,1,0.1) rad/s, h=0.01 s, 1e5 steps (1000 s, ~160 tumbles).

    Measured on this code: max relative drift of the rotational kinetic energy ½ωᵀJω 3.1e-11
    (total kinetic energy 2.1e-11), of the world-frame angular momentum R J ω 1.2e-10, and
    ‖RᵀR − I‖_max 5.2e-14 (pure round-off accumulation; there is no re-orthonormalisation).
    Tolerances, a few times above: 2e-10 (energies), 6e-10 (momentum), 1e-12 (orthonormality).
    Energy error of RK4 is not bounded a priori (not symplectic) but is ∝ h⁴: ~1e-11 here.
    """
    mass = 2.0
    x = np.zeros(3)
    v = np.array([0.1, -0.2, 0.05])
    R = Rotation.from_rotvec([0.2, -0.4, 0.9]).as_matrix()
    w = W_TUMBLE.copy()
    E0 = kinetic_energy(mass, J_ASYM, v, w)
    Erot0 = kinetic_energy(mass, J_ASYM, np.zeros(3), w)
    L0 = angular_momentum_world(J_ASYM, R, w)
    v0 = v.copy()
    dE = dL = dO = 0.0
    for _ in range(1000):
        _run(x, v, R, w, 0.01, 100, mass=mass)
        dE = max(dE, abs(kinetic_energy(mass, J_ASYM, v, w) - E0) / E0,
                 abs(kinetic_energy(mass, J_ASYM, np.zeros(3), w) - Erot0) / Erot0)
        dL = max(dL, np.linalg.norm(angular_momentum_world(J_ASYM, R, w) - L0) / np.linalg.norm(L0))
        dO = max(dO, np.abs(R.T @ R - np.eye(3)).max())
    assert dE < 2e-10
    assert dL < 6e-10
    assert dO < 1e-12
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    assert np.array_equal(v, v0)  # no force: the centre's momentum is constant (exactly: k·v = 0)


def test_tumbling_really_flips_about_the_intermediate_axis():
    # the tennis-racket effect: ω_y (intermediate axis) reverses sign within ~20 s
    R = np.eye(3)
    w = W_TUMBLE.copy()
    seen_neg = False
    for _ in range(300):
        _run(np.zeros(3), np.zeros(3), R, w, 0.01, 10)
        seen_neg = seen_neg or w[1] < -0.5
    assert seen_neg


def test_constant_body_rate_gives_the_exponential_exactly():
    """Isotropic J (so Jω × ω = 0): ω stays constant and R(t) = R₀ exp(t ω̂).

    The integrator's stages are then exact (dexp⁻¹_{−θ}(ω) = ω for θ ∥ ω), so only round-off
    accumulates: measured 3.2e-14 after 2000 steps; tolerance 1e-12 (~30×).
    """
    J = np.array([0.2, 0.2, 0.2])
    w0 = np.array([0.4, -1.3, 0.8])
    R0 = Rotation.from_rotvec([1.0, 0.2, -0.5]).as_matrix()
    R = R0.copy()
    w = w0.copy()
    h, n = 0.01, 2000
    _run(np.zeros(3), np.zeros(3), R, w, h, n, J=J)
    assert np.array_equal(w, w0) or np.abs(w - w0).max() < 1e-15
    assert np.abs(R - R0 @ expm_so3(n * h * w0)).max() < 1e-12


def test_constant_rate_about_a_principal_axis_of_an_asymmetric_body():
    # a spin about a principal axis is a relative equilibrium of Euler's equations
    w0 = np.array([0.0, 0.0, 2.0])
    R = np.eye(3)
    w = w0.copy()
    _run(np.zeros(3), np.zeros(3), R, w, 0.01, 1000)
    assert np.array_equal(w, w0)
    assert np.abs(R - expm_so3(10.0 * w0)).max() < 1e-12


def test_constant_torque_about_a_principal_axis():
    """τ = τ_z e_z from rest: ω_z = τ t / J_z and R = exp(½ τ t²/J_z ê_z).

    The angle is a polynomial of degree 2 in t, which RK4 integrates exactly: round-off only.
    """
    tau = np.array([0.0, 0.0, 0.06])
    R = np.eye(3)
    w = np.zeros(3)
    h, n = 0.01, 500
    _run(np.zeros(3), np.zeros(3), R, w, h, n, tau_body=tau)
    T = n * h
    assert abs(w[2] - tau[2] * T / J_ASYM[2]) < 1e-12
    assert np.abs(R - expm_so3(np.array([0, 0, 0.5 * tau[2] * T * T / J_ASYM[2]]))).max() < 1e-12


def _tumble_final_state(h, T):
    R = Rotation.from_rotvec([0.3, 0.1, -0.2]).as_matrix()
    w = np.array([0.5, 2.0, 0.3])
    x = np.zeros(3)
    v = np.zeros(3)
    # a body-fixed thrust couples translation to the attitude, so x tests the stage attitudes too
    _run(x, v, R, w, h, int(round(T / h)), f_body=np.array([0.3, 0.0, 0.1]))
    return x, v, R, w


def test_convergence_order_is_four():
    """Halving h divides the global error by ~2⁴ = 16 (RKMK of order 4).

    Reference: h = 1/1600 s (its own error, estimated against h = 1/800, is 6e-14:
    negligible). Measured errors 6.6e-6, 4.4e-7, 2.8e-8, ratios 15.1 and 15.6 (the
    asymptotic 16 is approached from below); accepted 13–19 (a 3rd-order method would give
    8, a 5th-order one 32).
    """
    T = 4.0
    xr, vr, Rr, wr = _tumble_final_state(1.0 / 1600, T)
    errs = []
    for h in (0.1, 0.05, 0.025):
        x, v, R, w = _tumble_final_state(h, T)
        errs.append(max(np.linalg.norm(logm_so3(Rr.T @ R)), np.linalg.norm(w - wr),
                        np.linalg.norm(x - xr), np.linalg.norm(v - vr)))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert errs[0] > 1e-8  # errors far above round-off, so the ratios mean something
    assert np.all((ratios > 13.0) & (ratios < 19.0)), (errs, ratios)


def test_spinning_body_with_body_fixed_thrust():
    """Isotropic body spinning at Ω about z, thrust F along body x, from rest at the origin.

    Closed form: x(t) = F/(mΩ²) (1 − cos Ωt, Ωt − sin Ωt, 0). The thrust is rotated by the
    attitude of every RK stage, so this checks the zero-order hold in the body frame.
    RK4 error for h = 0.01 s, Ω = 1.5 rad/s over 10 s: measured 2.6e-11 m and 4e-12 m/s;
    tolerance 3e-10 (about 10×).
    """
    m, F, Om = 2.0, 0.4, 1.5
    J = np.array([0.1, 0.1, 0.1])
    x = np.zeros(3)
    v = np.zeros(3)
    R = np.eye(3)
    w = np.array([0.0, 0.0, Om])
    _run(x, v, R, w, 0.01, 1000, mass=m, J=J, f_body=np.array([F, 0.0, 0.0]))
    t = 10.0
    k = F / (m * Om * Om)
    assert np.allclose(x, [k * (1 - math.cos(Om * t)), k * (Om * t - math.sin(Om * t)), 0.0], rtol=0, atol=3e-10)
    assert np.allclose(v, [F / (m * Om) * math.sin(Om * t), F / (m * Om) * (1 - math.cos(Om * t)), 0.0],
                       rtol=0, atol=3e-10)


# ----------------------------------------------------------------------------- translation

def test_free_particle_moves_in_a_straight_line():
    # RK4 is exact for polynomial solutions of degree ≤ 4: x0 + v0 t to round-off
    # (measured 1.1e-13 m over 1000 steps of values of order 10 m; tolerance 1e-12)
    x = np.array([1.0, -2.0, 0.5])
    v = np.array([0.3, 0.1, -0.7])
    x0, v0 = x.copy(), v.copy()
    _run(x, v, np.eye(3), np.array([0.1, 0.2, 0.3]), 0.01, 1000)
    assert np.allclose(x, x0 + v0 * 10.0, rtol=0, atol=1e-12)
    assert np.array_equal(v, v0)


def test_constant_gravity_is_a_parabola():
    g = np.array([0.0, 0.0, -9.81])
    x = np.array([0.0, 1.0, 100.0])
    v = np.array([2.0, 0.0, 5.0])
    x0, v0 = x.copy(), v.copy()
    h, n = 0.01, 300
    _run(x, v, np.eye(3), np.zeros(3), h, n, mass=3.0, env=ENV_GRAVITY, g=g)
    t = n * h
    # exact for a quadratic: round-off only (values O(100), 300 steps; measured 4e-14 m,
    # 8e-14 m/s): tolerances 1e-11 m and 1e-12 m/s
    assert np.allclose(x, x0 + v0 * t + 0.5 * g * t * t, rtol=0, atol=1e-11)
    assert np.allclose(v, v0 + g * t, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- orbital model

WC = 0.0011  # rad/s, ≈ a 95-minute low Earth orbit


def _hcw_rhs(t, s):
    p, q = s[:3], s[3:]
    # the paper's §VI-A model divided by m, written out by hand
    a = np.array([2 * WC * q[2], -WC * WC * p[1], -2 * WC * q[0] + 3 * WC * WC * p[2]])
    return np.concatenate([q, a])


def test_cw_closed_form_solves_the_hcw_equations():
    """cw_closed_form against a tight-tolerance DOP853 solution of the same linear ODE.

    Over one orbit (5712 s) with positions of a few metres the integrator error is
    ~6e-12 m and 1e-14 m/s (measured); tolerances 1e-9 m and 1e-12 m/s.
    """
    x0 = np.array([1.0, -2.0, 0.5])
    v0 = np.array([0.001, 0.002, -0.0005])
    T = 2 * math.pi / WC
    ts = np.linspace(0.0, T, 60)
    sol = solve_ivp(_hcw_rhs, (0.0, T), np.concatenate([x0, v0]), method="DOP853",
                    rtol=1e-12, atol=1e-14, t_eval=ts)
    X, V = cw_closed_form(WC, x0, v0, ts)
    assert np.allclose(X, sol.y[:3].T, rtol=0, atol=1e-9)
    assert np.allclose(V, sol.y[3:].T, rtol=0, atol=1e-12)
    assert np.allclose(X[0], x0) and np.allclose(V[0], v0)


def test_cw_closed_form_known_special_solutions():
    # exact special cases of the HCW equations: cross-track motion is a harmonic
    # oscillator at ω_c, and the zero state stays zero
    t = np.linspace(0, 5000, 7)
    X, V = cw_closed_form(WC, np.array([0.0, 1.0, 0.0]), np.zeros(3), t)
    assert np.allclose(X[:, 1], np.cos(WC * t), atol=1e-15)
    assert np.allclose(X[:, [0, 2]], 0.0, atol=1e-15)
    X, V = cw_closed_form(WC, np.zeros(3), np.zeros(3), t)
    assert np.array_equal(X, np.zeros_like(X)) and np.array_equal(V, np.zeros_like(V))
    # a radial offset z0 drifts along-track at 6 ω_c z0 (the secular term): 6 ω_c z0 T after one orbit
    z0 = 0.5
    X, _ = cw_closed_form(WC, np.array([0, 0, z0]), np.zeros(3), np.array([0.0, 2 * math.pi / WC]))
    assert abs(X[1, 0] - 6 * WC * z0 * 2 * math.pi / WC) < 1e-9


def test_rkmk4_with_orbital_model_matches_cw_over_one_orbit():
    """ENV_ORBIT (ω_c = 0.0011 rad/s), no control, h = 1 s, one orbit (5712 steps).

    Measured difference to the closed form: 1.5e-13 m and 1.6e-16 m/s (RK4 error ∝ (ω_c h)⁴
    ≈ 1.5e-12 per radian of orbit, times m-scale positions); tolerances 1e-10 m, 1e-13 m/s. A force that is not
    proportional to the mass would fail here: m = 5 kg.
    """
    x0 = np.array([1.0, -2.0, 0.5])
    v0 = np.array([0.001, 0.002, -0.0005])
    x, v = x0.copy(), v0.copy()
    n = int(2 * math.pi / WC)
    _run(x, v, np.eye(3), np.zeros(3), 1.0, n, mass=5.0, env=ENV_ORBIT, wc=WC)
    X, V = cw_closed_form(WC, x0, v0, np.array([float(n)]))
    assert np.allclose(x, X[0], rtol=0, atol=1e-10)
    assert np.allclose(v, V[0], rtol=0, atol=1e-13)


# ----------------------------------------------------------------------------- f_ext values

def test_external_force_values_by_hand():
    g = np.array([0.0, 0.0, -9.81])
    x = np.array([1.0, 2.0, 3.0])
    v = np.array([-0.5, 0.25, 4.0])
    m, w = 2.0, 0.1
    assert np.array_equal(external_force(ENV_NONE, g, w, m, x, v), np.zeros(3))
    assert np.array_equal(external_force(ENV_GRAVITY, g, w, m, x, v), np.array([0.0, 0.0, -19.62]))
    # m (2 ω ż, −ω² y, −2 ω ẋ + 3 ω² z) = 2 (0.8, −0.02, 0.1 + 0.09)
    assert np.allclose(external_force(ENV_ORBIT, g, w, m, x, v), [1.6, -0.04, 0.38], rtol=0, atol=1e-15)
    # gravity ignores the orbit rate and the state; orbit ignores the gravity vector
    assert np.array_equal(external_force(ENV_GRAVITY, g, 0.0, m, 0 * x, 0 * v), np.array([0.0, 0.0, -19.62]))
    assert np.allclose(external_force(ENV_ORBIT, 100 * g, w, m, x, v), [1.6, -0.04, 0.38], rtol=0, atol=1e-15)


def test_orbital_force_is_a_gyroscopic_plus_conservative_field():
    # the Coriolis part 2mω(ż, 0, −ẋ) does no work: it is perpendicular to v
    v = np.array([0.3, -0.7, 0.2])
    f = external_force(ENV_ORBIT, Z3, WC, 1.0, Z3, v)
    assert abs(f @ v) < 1e-18


# ----------------------------------------------------------------------------- allocation

RNG = np.random.default_rng(2024)
A_H = [(0.1, 0.1), (0.05, 0.3), (1.0, 0.01)] + [tuple(RNG.uniform(0.01, 2.0, 2)) for _ in range(5)]


@pytest.mark.parametrize("a,h", A_H)
def test_satellite_B_has_rank_6_and_pinv_reproduces_wrenches(a, h):
    B = satellite_allocation_matrix(a, h)
    assert B.shape == (6, 10)
    assert np.linalg.matrix_rank(B) == 6
    Bp = allocation_pseudo_inverse(B)
    assert Bp.shape == (10, 6)
    rng = np.random.default_rng(int(1000 * a + 7 * h))
    W = rng.normal(size=(6, 50))
    # B B⁺ = I on R⁶; pinv via SVD is backward stable; cond(B) ≤ 142 here and the measured
    # residual is ≤ 2.5e-14 for O(1) wrenches: 1e-12 absolute
    assert np.abs(B @ (Bp @ W) - W).max() < 1e-12
    # B⁺w is the minimum-norm solution: it has no component in the null space of B
    U, s, Vt = np.linalg.svd(B)
    null = Vt[6:]
    assert np.abs(null @ (Bp @ W)).max() < 1e-12


@pytest.mark.parametrize("bad", [
    np.delete(satellite_allocation_matrix(0.1, 0.1), [8, 9], axis=1),  # no z thrusters: f_z impossible
    satellite_allocation_matrix(0.1, 0.1)[[0, 1, 2, 3, 4, 4]],         # duplicated row
    np.zeros((6, 10)),
    np.ones((6, 10)),
])
def test_rank_deficient_allocation_raises(bad):
    with pytest.raises(AllocationError, match="rank"):
        allocation_pseudo_inverse(bad)


def test_allocation_rejects_wrong_shapes_and_nonfinite():
    with pytest.raises(AllocationError):
        allocation_pseudo_inverse(np.eye(5))
    B = satellite_allocation_matrix(0.1, 0.1)
    B[0, 0] = np.nan
    with pytest.raises(AllocationError):
        allocation_pseudo_inverse(B)


def test_satellite_B_columns_positively_span_R6():
    """docs/paper-notes.md, "The satellite's B positively spans R⁶": every wrench can be made with non-negative thrusts.

    Certificate 1: rank 6 and a strictly positive null vector (u = 1: the columns cancel in
    pairs), which is equivalent to positive spanning. Certificate 2: for random w, nnls and
    linprog find u ≥ 0 with B u = w (residual < 1e-10).
    """
    for a, h in A_H:
        B = satellite_allocation_matrix(a, h)
        assert np.abs(B @ np.ones(10)).max() == 0.0
    B = satellite_allocation_matrix(0.1, 0.2)
    rng = np.random.default_rng(3)
    for _ in range(30):
        w = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 1.0, 1.0, 1.0])
        u, res = nnls(B, w)
        assert np.all(u >= 0.0) and res < 1e-10
        lp = linprog(np.ones(10), A_eq=B, b_eq=w, bounds=[(0, None)] * 10, method="highs")
        assert lp.status == 0
        assert np.all(lp.x >= -1e-12) and np.abs(B @ lp.x - w).max() < 1e-9


def test_pseudo_inverse_needs_negative_thrusts_for_some_wrenches():
    """Why bounded allocation is needed later: B⁺w has negative entries for most w.

    B⁺ is linear, so B⁺(−w) = −B⁺w; for any w with B⁺w ≠ 0 one of ±w needs a negative thrust.
    For a pure +f_z command, u = B⁺w fires thruster 9 forward and thruster 10 backwards.
    """
    B = satellite_allocation_matrix(0.1, 0.1)
    Bp = allocation_pseudo_inverse(B)
    u = Bp @ np.array([0, 0, 0, 0, 0, 1.0])
    assert np.allclose(u[8:], [0.5, -0.5], atol=1e-14)
    assert u.min() < 0
    rng = np.random.default_rng(4)
    W = rng.normal(size=(6, 200))
    frac_negative = np.mean(np.any(Bp @ W < 0.0, axis=0))
    assert frac_negative == 1.0
