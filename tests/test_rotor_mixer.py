"""Prioritised rotor mixer (dynamics/rotor_mixer.py): exact when reachable, never outside the speed
limits, yaw given up first, then roll/pitch (scaled together), then thrust."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.dynamics.actuators import quadrotor_mix
from gyroavoid.dynamics.rotor_mixer import (MIX_EXACT, MIX_ROLL_PITCH, MIX_THRUST, MIX_YAW, mix_prioritised,
                                            mix_prioritised_level, rotor_wrench)
from gyroavoid.vehicles import QuadrotorParams

P = QuadrotorParams()
KT, KM, L = P.k_t, P.k_m, P.arm
W_MIN, W_MAX = 200.0, 700.0        # a tight speed range, so that saturation is common


def _mix(thrust, tau, lo=W_MIN, hi=W_MAX):
    sp = np.zeros(4)
    level, thr, tq = mix_prioritised_level(KT, KM, L, float(thrust), np.asarray(tau, float), lo, hi, sp)
    return sp, level, thr, np.array(tq)


def _feasible(thrust, tau, lo=W_MIN, hi=W_MAX):
    """Squared speeds of the exact inverse, and whether they are inside the limits."""
    A, X, Y, Z = thrust / KT, tau[0] / (L * KT), tau[1] / (L * KT), tau[2] / KM
    s = np.array([(A + Z) / 4 - Y / 2, (A - Z) / 4 - X / 2, (A + Z) / 4 + Y / 2, (A - Z) / 4 + X / 2])
    return s, bool(np.all(s >= lo * lo - 1e-9) and np.all(s <= hi * hi + 1e-9))


def _some_yaw_works(thrust, tau_xy, lo=W_MIN, hi=W_MAX):
    """Is there a yaw torque with which (thrust, τ_x, τ_y) is exact? Each s_i is affine in Z:
    intersect the eight half-lines."""
    z_lo, z_hi = -np.inf, np.inf
    s_at0, _ = _feasible(thrust, np.r_[tau_xy, 0.0], lo, hi)
    slope = np.array([1, -1, 1, -1]) / (4 * KM)            # ds_i / dτ_z
    for si, g in zip(s_at0, slope):
        a, b = (lo * lo - si) / g, (hi * hi - si) / g
        z_lo, z_hi = max(z_lo, min(a, b)), min(z_hi, max(a, b))
    return z_lo <= z_hi


def test_exact_when_reachable_and_equal_to_the_clipping_mixer():
    rng = np.random.default_rng(1)
    for k in range(3000):
        w = rng.uniform(W_MIN, W_MAX, 4)
        thrust, tau = rotor_wrench(KT, KM, L, w)
        sp, level, thr, tq = _mix(thrust, tau)
        assert level == MIX_EXACT
        np.testing.assert_allclose(sp, w, rtol=1e-9)
        assert thr == pytest.approx(thrust, rel=1e-12)
        np.testing.assert_allclose(tq, tau, atol=1e-12 * thrust)
        sp2 = np.zeros(4)
        quadrotor_mix(KT, KM, L, thrust, np.array(tau), W_MIN, W_MAX, sp2)
        np.testing.assert_allclose(sp, sp2, rtol=1e-9)


def test_speeds_never_leave_the_limits():
    rng = np.random.default_rng(2)
    for k in range(20000):
        thrust = rng.uniform(-5, 20) if k % 7 else rng.choice([0.0, 1e9, -1e9, np.nan, np.inf])
        tau = rng.normal(size=3) * rng.choice([0.01, 0.1, 1.0, 10.0])
        if k % 11 == 0:
            tau[rng.integers(3)] = rng.choice([np.nan, np.inf, -np.inf])
        lo = rng.choice([0.0, W_MIN])
        sp, level, thr, tq = _mix(thrust, tau, lo, W_MAX)
        assert np.all(sp >= lo) and np.all(sp <= W_MAX)          # exactly
        assert np.all(np.isfinite(sp)) and math.isfinite(thr) and np.all(np.isfinite(tq))
        t2, q2 = rotor_wrench(KT, KM, L, sp)
        assert thr == pytest.approx(t2, rel=1e-12)
        np.testing.assert_allclose(tq, q2, atol=1e-12 * max(t2, 1.0))
        if not (np.isfinite(thrust) and np.all(np.isfinite(tau))):
            assert level != MIX_EXACT


def test_yaw_is_given_up_first():
    rng = np.random.default_rng(3)
    n = 0
    for k in range(3000):
        w = rng.uniform(W_MIN + 60, W_MAX - 60, 4)
        thrust, tau = rotor_wrench(KT, KM, L, w)
        tau = np.array(tau)
        tau[2] *= rng.uniform(3, 30)              # ask for more yaw than there is
        if _feasible(thrust, tau)[1]:
            continue
        sp, level, thr, tq = _mix(thrust, tau)
        n += 1
        assert level == MIX_YAW
        assert thr == pytest.approx(thrust, rel=1e-12)             # thrust exact
        np.testing.assert_allclose(tq[:2], tau[:2], atol=1e-12)    # roll and pitch exact
        assert np.sign(tq[2]) == np.sign(tau[2]) or tq[2] == 0.0
        assert abs(tq[2]) < abs(tau[2])
        # the yaw given is the largest possible: some rotor sits on a limit
        assert np.min(np.abs(np.r_[sp - W_MIN, sp - W_MAX])) < 1e-6 * W_MAX
    assert n > 1000


def test_roll_pitch_scaled_together_before_the_thrust():
    rng = np.random.default_rng(4)
    n = 0
    for k in range(3000):
        thrust = rng.uniform(4 * KT * W_MIN ** 2 * 1.05, 4 * KT * W_MAX ** 2 * 0.95)
        tau = np.r_[rng.normal(size=2) * 1.0, rng.normal() * 0.05]
        _, ok = _feasible(thrust, tau)
        ok0 = _some_yaw_works(thrust, tau[:2])
        if ok:
            continue
        sp, level, thr, tq = _mix(thrust, tau)
        assert thr == pytest.approx(thrust, rel=1e-12)             # thrust kept
        if ok0:    # roll/pitch feasible with some yaw: only yaw given up
            assert level == MIX_YAW
            np.testing.assert_allclose(tq[:2], tau[:2], atol=1e-12)
            continue
        n += 1
        assert level == MIX_ROLL_PITCH
        rho = np.linalg.norm(tq[:2]) / np.linalg.norm(tau[:2])
        assert 0.0 <= rho < 1.0
        np.testing.assert_allclose(tq[:2], rho * tau[:2], atol=1e-9 * np.linalg.norm(tau[:2]))  # same direction
        # maximal: 1 % more roll/pitch is infeasible whatever the yaw
        assert not _some_yaw_works(thrust, rho * 1.01 * tau[:2])
    assert n > 500


def test_thrust_clamped_last():
    sp, level, thr, tq = _mix(4 * KT * W_MAX ** 2 * 1.5, [0.1, -0.1, 0.01])
    assert level == MIX_THRUST and np.all(sp == W_MAX) and thr == pytest.approx(4 * KT * W_MAX ** 2)
    sp, level, thr, tq = _mix(0.0, [0.1, -0.1, 0.01])
    assert level == MIX_THRUST and np.all(sp == W_MIN)
    sp, level, thr, tq = _mix(np.nan, [0.0, 0.0, 0.0])
    assert level != MIX_EXACT and np.all(sp == W_MIN)


def test_flag_variant_and_tuple_torque():
    sp = np.zeros(4)
    sat, thr, tq = mix_prioritised(KT, KM, L, 4.9, (0.0, 0.0, 0.0), 0.0, 1500.0, sp)
    assert not sat and isinstance(tq, tuple) and len(tq) == 3
    np.testing.assert_allclose(sp, math.sqrt(4.9 / (4 * KT)))
    sat, thr, tq = mix_prioritised(KT, KM, L, 4.9, (0.0, 0.0, 5.0), 0.0, 1500.0, sp)
    assert sat and thr == pytest.approx(4.9)
