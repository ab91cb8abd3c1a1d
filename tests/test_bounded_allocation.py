"""Bounded thruster allocation (dynamics/bounded_allocation.py): exact when reachable, BVLS-optimal
otherwise, never outside the bounds."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from gyroavoid.dynamics.bounded_allocation import (ALLOC_WORK_SIZE, allocate_bounded, allocate_bounded_ws,
                                                   bounded_allocation, force_priority_weights,
                                                   prioritised_allocation)
from gyroavoid.vehicles import satellite_allocation_matrix

B_SAT = satellite_allocation_matrix(0.1, 0.1)
C = B_SAT.shape[1]
U_MAX = 1.0


def _reachable_thrusts(rng, n, c=C, lo=0.0, hi=U_MAX):
    """Thrust vectors inside the box, with many on its faces (the hard cases)."""
    U = rng.uniform(lo, hi, (n, c))
    U[rng.random((n, c)) < 0.35] = lo
    U[rng.random((n, c)) < 0.15] = hi
    return U


def _alloc(B, w, lo, hi, weights=None, u0=None):
    c = B.shape[1]
    lo = np.broadcast_to(lo, (c,)).astype(float)
    hi = np.broadcast_to(hi, (c,)).astype(float)
    wt = np.ones(6) if weights is None else np.asarray(weights, float)
    u = np.zeros(c) if u0 is None else np.array(u0, float)
    err, n_sat = allocate_bounded(B, c, np.asarray(w, float), lo, hi, wt, u, u0 is not None)
    return u, err, n_sat


def test_exact_whenever_reachable_even_where_the_pseudo_inverse_violates_the_bounds():
    rng = np.random.default_rng(8)
    P = np.linalg.pinv(B_SAT)
    lo, hi = np.zeros(C), np.full(C, U_MAX)
    worst = 0.0
    pinv_out = 0
    for ut in _reachable_thrusts(rng, 3000):
        w = B_SAT @ ut
        up = P @ w
        pinv_out += bool(np.any(up < 0) or np.any(up > U_MAX))
        u, err, n_sat = _alloc(B_SAT, w, lo, hi)
        assert np.all(u >= lo) and np.all(u <= hi)          # exactly, no tolerance
        scale = max(np.linalg.norm(w), 1e-300)
        rel = np.linalg.norm(B_SAT @ u - w) / scale
        worst = max(worst, rel)
        assert err <= 1e-9 * max(scale, 1e-12)
        assert n_sat == 0
    assert worst < 1e-9
    assert pinv_out > 2500       # the pseudo-inverse of eq. (13) is infeasible almost always


def test_single_force_axis_uses_the_null_space():
    # f_x = 1 N: B⁺ gives negative thrusts; thrusters 3 and 6 (f_x = +1 each) with zero torque exist
    w = np.array([0, 0, 0, 1.0, 0, 0])
    assert np.any(np.linalg.pinv(B_SAT) @ w < -1e-6)
    u, err, n_sat = _alloc(B_SAT, w, 0.0, U_MAX)
    assert np.all(u >= 0) and np.all(u <= U_MAX)
    np.testing.assert_allclose(B_SAT @ u, w, atol=1e-14)
    assert err < 1e-14 and n_sat == 0


def test_unreachable_matches_bvls_and_reports_the_error():
    rng = np.random.default_rng(9)
    lo, hi = np.zeros(C), np.full(C, U_MAX)
    n_unreach = 0
    for k in range(2000):
        w = rng.normal(size=6) * rng.uniform(0.2, 6.0)
        u, err, n_sat = _alloc(B_SAT, w, lo, hi)
        assert np.all(u >= lo) and np.all(u <= hi)
        ref = lsq_linear(B_SAT, w, bounds=(lo, hi), method="bvls", tol=1e-13)
        e_ref = np.linalg.norm(B_SAT @ ref.x - w)
        assert err == pytest.approx(np.linalg.norm(B_SAT @ u - w), rel=1e-12, abs=1e-13)
        assert err <= e_ref * (1 + 1e-7) + 1e-9 * np.linalg.norm(w)
        if e_ref > 1e-6:
            n_unreach += 1
            assert n_sat > 0
    assert n_unreach > 1000


def test_weights_follow_the_weighted_bvls_and_protect_the_force():
    rng = np.random.default_rng(10)
    lo, hi = np.zeros(C), np.full(C, U_MAX)
    W = force_priority_weights(0.01)
    f_better = 0
    n = 0
    for k in range(500):
        w = rng.normal(size=6) * np.array([0.3, 0.3, 0.3, 3, 3, 3])
        u, err, _ = _alloc(B_SAT, w, lo, hi, W)
        ref = lsq_linear(W[:, None] * B_SAT, W * w, bounds=(lo, hi), method="bvls", tol=1e-13)
        e_ref = np.linalg.norm(W * (B_SAT @ ref.x - w))
        assert err <= e_ref * (1 + 1e-7) + 1e-9 * np.linalg.norm(W * w)
        u1, err1, _ = _alloc(B_SAT, w, lo, hi)
        if err1 > 1e-6:
            n += 1
            f_w = np.linalg.norm((B_SAT @ u - w)[3:])
            f_1 = np.linalg.norm((B_SAT @ u1 - w)[3:])
            f_better += f_w <= f_1 + 1e-12
    assert n > 100 and f_better == n


def test_general_matrices_boxes_and_warm_start():
    rng = np.random.default_rng(11)
    for k in range(600):
        c = int(rng.integers(6, 13))
        B = rng.normal(size=(6, c))
        lo = rng.uniform(-1.0, 0.5, c)
        hi = lo + rng.uniform(0.1, 2.0, c)
        ut = rng.uniform(lo, hi)
        mask = rng.random(c) < 0.3
        ut[mask] = lo[mask]
        w = B @ ut
        u, err, _ = _alloc(B, w, lo, hi)
        assert np.all(u >= lo) and np.all(u <= hi)
        assert np.linalg.norm(B @ u - w) <= 1e-9 * np.linalg.norm(w) * max(1.0, np.linalg.cond(B))
        # warm start from a perturbed command gives the same wrench error
        w2 = rng.normal(size=6) * 3
        u_cold, e_cold, _ = _alloc(B, w2, lo, hi)
        u_warm, e_warm, _ = _alloc(B, w2, lo, hi, u0=np.clip(u + rng.normal(size=c) * 0.3, lo - 1, hi + 1))
        assert np.all(u_warm >= lo) and np.all(u_warm <= hi)
        assert e_warm == pytest.approx(e_cold, rel=1e-7, abs=1e-10)
        ref = lsq_linear(B, w2, bounds=(lo, hi), method="bvls", tol=1e-13)
        assert e_cold <= np.linalg.norm(B @ ref.x - w2) * (1 + 1e-7) + 1e-9 * np.linalg.norm(w2)


def test_degenerate_inputs_never_nan():
    lo, hi = np.zeros(C), np.full(C, U_MAX)
    u, err, n_sat = _alloc(B_SAT, np.zeros(6), lo, hi)
    assert np.all(u == 0.0) and err == 0.0 and n_sat == 0
    u, err, n_sat = _alloc(B_SAT, [np.nan, 0, 0, np.inf, 0, 1.0], lo, hi)
    assert np.all(np.isfinite(u)) and np.all(u >= lo) and np.all(u <= hi) and err == np.inf
    u, err, _ = _alloc(B_SAT, np.ones(6), lo, hi, u0=np.full(C, np.nan))   # NaN warm start
    assert np.all(np.isfinite(u)) and np.isfinite(err)
    # a degenerate box (u_min = u_max) is a fixed thrust
    u, err, _ = _alloc(B_SAT, np.ones(6), np.full(C, 0.3), np.full(C, 0.3))
    assert np.all(u == 0.3)


def test_workspace_variant_and_wrapper():
    rng = np.random.default_rng(12)
    w = B_SAT @ _reachable_thrusts(rng, 1)[0]
    u1, e1, n1 = _alloc(B_SAT, w, 0.0, U_MAX)
    u2 = np.zeros(C)
    e2, n2 = allocate_bounded_ws(B_SAT, C, w, np.zeros(C), np.full(C, U_MAX), np.ones(6), u2, False,
                                 np.empty(ALLOC_WORK_SIZE))
    np.testing.assert_array_equal(u1, u2)
    u3, e3, n3 = bounded_allocation(B_SAT, w, 0.0, U_MAX)
    np.testing.assert_array_equal(u1, u3)
    # a padded B (6 × 12, as VEHICLE_DTYPE stores it) with n_act = 10 gives the same result
    Bp = np.zeros((6, 12))
    Bp[:, :C] = B_SAT
    u4 = np.zeros(12)
    allocate_bounded(Bp, C, w, np.zeros(12), np.full(12, U_MAX), np.ones(6), u4, False)
    np.testing.assert_array_equal(u4[:C], u1)
    with pytest.raises(ValueError, match="wrench"):
        bounded_allocation(B_SAT, np.ones(5), 0.0, 1.0)
    with pytest.raises(ValueError, match="u_min"):
        bounded_allocation(B_SAT, np.ones(6), 1.0, 0.0)
    with pytest.raises(ValueError, match="weights"):
        bounded_allocation(B_SAT, np.ones(6), 0.0, 1.0, weights=[1, 1, 1, 1, 1, 0])
    with pytest.raises(ValueError, match="B"):
        bounded_allocation(np.ones((5, 10)), np.ones(6), 0.0, 1.0)
    with pytest.raises(ValueError, match="torque_per_newton"):
        force_priority_weights(0.0)


def test_prioritised_keeps_the_avoidance_force_first():
    rng = np.random.default_rng(13)
    hi = 0.5
    reach = lambda w: _alloc(B_SAT, w, 0.0, hi)[1] <= 1e-9 * (1 + np.linalg.norm(w))
    for k in range(40):
        keep = np.r_[0, 0, 0, rng.normal(size=3) * 0.3]        # Γẋ (+ f_ext) in the body frame
        torque = np.r_[rng.normal(size=3) * 0.2, 0, 0, 0]
        goal = np.r_[0, 0, 0, rng.normal(size=3) * 2.0]
        u, (s0, s1, s2), err, _ = prioritised_allocation(B_SAT, keep, torque, goal, 0.0, hi, n_bisect=20)
        assert np.all(u >= 0) and np.all(u <= hi)
        if reach(keep):
            assert s0 == 1.0
        applied = B_SAT @ u
        np.testing.assert_allclose(applied, s0 * keep + s1 * torque + s2 * goal, atol=1e-8)
        # each scaling is maximal: a little more is out of reach (unless it is already 1)
        if s1 < 1.0:
            assert not reach(s0 * keep + min(1.0, s1 + 2e-5) * torque)
        if s2 < 1.0:
            assert not reach(s0 * keep + s1 * torque + min(1.0, s2 + 2e-5) * goal)
        full = keep + torque + goal
        assert err == pytest.approx(np.linalg.norm(applied - full), abs=1e-12)


def test_exactness_does_not_depend_on_the_size_of_the_box():
    """Huge bounds (effectively one-sided thrusters) must not loosen the tolerances."""
    rng = np.random.default_rng(14)
    for hi in (1e3, 1e6, 1e9):
        for ut in _reachable_thrusts(rng, 300, hi=3.0):
            w = B_SAT @ ut
            u, err, n_sat = _alloc(B_SAT, w, 0.0, hi)
            assert np.linalg.norm(B_SAT @ u - w) <= 1e-12 * np.linalg.norm(w) and n_sat == 0
            assert np.all(u >= 0.0) and np.all(u <= hi)
