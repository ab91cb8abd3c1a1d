"""SO(3) tools of geometry/so3.py checked against mathematics, not against themselves.

References used: the cross product (hat), scipy's Rotation (an independent implementation
of Rodrigues' formula), the defining property of the logarithm, a finite-difference
derivative of t ↦ exp(θ(t)) and the power series of dexp (for dexp⁻¹), and the textbook
quaternion → matrix formula (for the quaternion conversions).

Hypothesis runs derandomized (fixed seed, no example database) so every run is the same.

Tolerances: every quantity here is O(1), so "round-off" means a few to a few hundred
machine epsilons (ε = 2.2e-16); each bound below says where it comes from.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from gyroavoid.geometry.so3 import (dexpinv_so3, expm_so3, hat, logm_so3, matrix_to_quat, quat_to_matrix,
                                    rotation_angle_deg, vee)

EPS = np.finfo(float).eps

# |x| in {0} ∪ [1e-100, 1e3]: keeps products clear of the subnormal range, where "relative
# round-off" has no meaning
finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False).map(
    lambda x: 0.0 if abs(x) < 1e-100 else x)
vec3 = st.tuples(finite, finite, finite).map(np.array)
unit_dir = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(
    lambda t: math.sqrt(sum(x * x for x in t)) > 1e-3).map(lambda t: np.array(t) / np.linalg.norm(t))


def _random_axes(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3))
    return a / np.linalg.norm(a, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- hat / vee

@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(vec3, vec3)
def test_hat_is_the_cross_product_and_vee_inverts_it(w, v):
    W = hat(w)
    # skew: W + Wᵀ = 0 exactly (entries are copies of ±w_i)
    assert np.array_equal(W, -W.T)
    # ŵ v = w × v; both are sums of two products, so they agree to a few ulps of |w||v|
    assert np.allclose(W @ v, np.cross(w, v), rtol=0, atol=4 * EPS * (np.linalg.norm(w) * np.linalg.norm(v) + 1e-300))
    # vee(hat(w)) = w exactly (pure copies), and hat(vee(W)) = W for a skew W
    assert np.array_equal(vee(W), w)
    assert np.array_equal(hat(vee(W)), W)


def test_hat_matches_eq4_layout():
    # eq. (4) of the paper written out
    W = hat(np.array([1.0, 2.0, 3.0]))
    assert np.array_equal(W, np.array([[0, -3, 2], [3, 0, -1], [-2, 1, 0]], float))


# ----------------------------------------------------------------------------- exp

ANGLES = [0.0, 1e-12, 1e-9, 1e-6, 9.9e-5, 1e-4, 1.01e-4, 1e-3, 0.1, 1.0, 2.0, 3.0,
          math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9, math.pi]


@pytest.mark.parametrize("angle", ANGLES)
def test_expm_is_an_orthonormal_rotation_matching_scipy(angle):
    for axis in _random_axes(50, seed=1):
        theta = angle * axis
        R = expm_so3(theta)
        # RᵀR = I and det R = +1 to round-off: Rodrigues' formula sums 3 terms of O(1) entries
        assert np.abs(R.T @ R - np.eye(3)).max() < 10 * EPS
        assert abs(np.linalg.det(R) - 1.0) < 10 * EPS
        # scipy's Rotation.from_rotvec is an independent implementation (quaternion based);
        # both are round-off accurate, entries are O(1): 10 ε covers the two round-offs.
        assert np.abs(R - Rotation.from_rotvec(theta).as_matrix()).max() < 10 * EPS


def test_expm_series_branch_is_continuous_at_its_switch():
    # the Taylor branch is used below 1e-4 rad: both sides must agree with scipy (above)
    # and with each other to round-off across the switch
    axis = _random_axes(1, seed=2)[0]
    R_lo = expm_so3((1e-4 * (1 - 1e-12)) * axis)
    R_hi = expm_so3((1e-4 * (1 + 1e-12)) * axis)
    assert np.abs(R_lo - R_hi).max() < 1e-15


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(vec3)
def test_expm_of_any_vector_is_a_rotation(theta):
    R = expm_so3(theta)
    assert np.abs(R.T @ R - np.eye(3)).max() < 10 * EPS
    assert abs(np.linalg.det(R) - 1.0) < 10 * EPS
    # the axis is fixed by the rotation: R θ = θ (to round-off relative to |θ|)
    assert np.allclose(R @ theta, theta, rtol=0, atol=10 * EPS * (np.linalg.norm(theta) + 1))


# ----------------------------------------------------------------------------- log

@pytest.mark.parametrize("angle", ANGLES)
def test_logm_inverts_expm_on_zero_to_pi(angle):
    for axis in _random_axes(100, seed=3):
        theta = angle * axis
        R = expm_so3(theta)
        log = logm_so3(R)
        if angle == math.pi:
            # exp(π a) = exp(−π a): either sign is a correct logarithm
            err = min(np.linalg.norm(log - theta), np.linalg.norm(log + theta))
        else:
            err = np.linalg.norm(log - theta)
        # logm must be round-off accurate over the whole range, also within 1e-9 of π
        # (where acos(trace) would lose about half the digits): measured ≤ 1.3e-15.
        assert err < 2e-14, (angle, err)
        # and exp(log R) = R
        assert np.abs(expm_so3(log) - R).max() < 2e-14
        assert np.linalg.norm(log) <= math.pi + 1e-15


def test_logm_of_identity_is_zero():
    assert np.array_equal(logm_so3(np.eye(3)), np.zeros(3))


def test_logm_against_scipy_rotvec_for_random_rotations():
    Rs = Rotation.random(500, random_state=4)
    for rot in Rs:
        ref = rot.as_rotvec()
        got = logm_so3(rot.as_matrix())
        # both round-off accurate on O(1) data; skip the exact-π sign ambiguity (measure zero)
        assert np.linalg.norm(got - ref) < 2e-14


# ----------------------------------------------------------------------------- dexp⁻¹

def _dexp_series(x, y, terms=40):
    """dexp_x(y) = Σ_k ad_x^k y / (k+1)!, ad_x y = x × y (power series, independent of the code)."""
    out = np.zeros(3)
    term = np.array(y, float)
    fact = 1.0
    for k in range(terms):
        fact *= (k + 1)
        out += term / fact
        term = np.cross(x, term)
    return out


@pytest.mark.parametrize("angle", [0.0, 1e-6, 1e-4, 1e-3, 0.5, 1.5, 2.5, 3.0])
def test_dexpinv_inverts_the_dexp_series(angle):
    rng = np.random.default_rng(5)
    for axis in _random_axes(30, seed=6):
        x = angle * axis
        y = rng.normal(size=3)
        # 40 terms of the series converge to round-off for |x| ≤ 3 (3^40/41! ≈ 1e-30);
        # dexp⁻¹ has eigenvalues up to (θ/2)/tan(θ/2)... ≈ 10 near θ = 3, so allow 1e-13.
        assert np.allclose(dexpinv_so3(x, _dexp_series(x, y)), y, rtol=0, atol=1e-13)
        assert np.allclose(_dexp_series(x, dexpinv_so3(x, y)), y, rtol=0, atol=1e-13)


@pytest.mark.parametrize("seed", range(8))
def test_dexpinv_gives_the_derivative_of_the_exponential(seed):
    """d/dt exp(θ(t)) = exp(θ) (dexp_{−θ} θ̇)^, i.e. θ̇ = dexp⁻¹_{−θ}(ω) with ω = vee(Rᵀ Ṙ).

    θ(t) is a curved path; Ṙ comes from a 4th-order central difference of expm_so3, which is
    itself validated against scipy above.
    """
    rng = np.random.default_rng(100 + seed)
    a, b, c = rng.normal(size=(3, 3))
    theta = lambda t: a + b * t + c * t * t  # noqa: E731
    theta_dot = lambda t: b + 2 * c * t  # noqa: E731
    t0 = 0.3
    if np.linalg.norm(theta(t0)) > 3.0:  # stay away from the dexp⁻¹ singularity at 2π
        a = a * 2.5 / np.linalg.norm(theta(t0))
    h = 1e-3
    Rd = (-expm_so3(theta(t0 + 2 * h)) + 8 * expm_so3(theta(t0 + h))
          - 8 * expm_so3(theta(t0 - h)) + expm_so3(theta(t0 - 2 * h))) / (12 * h)
    R = expm_so3(theta(t0))
    Om = R.T @ Rd
    assert np.abs(Om + Om.T).max() < 1e-10  # Rᵀ Ṙ is skew (consistency of the FD)
    w = vee(Om)
    # FD truncation ~ h⁴ |d⁵R/dt⁵| ≈ 1e-12·O(10), round-off ~ ε/h ≈ 2e-13: 1e-9 is generous
    assert np.allclose(dexpinv_so3(-theta(t0), w), theta_dot(t0), rtol=0, atol=1e-9)
    # the opposite sign is wrong (sanity check that the test discriminates)
    assert not np.allclose(dexpinv_so3(theta(t0), w), theta_dot(t0), rtol=0, atol=1e-3)


def test_dexpinv_small_angle_branch_is_accurate_on_both_sides_of_its_switch():
    # the series branch is used for |θ|² < 1e-8: just below and just above |θ| = 1e-4 the
    # result must invert the dexp series to round-off (the closed form's cancellation in
    # 1 − (t/2)cot(t/2) costs ~12ε/t² relative on a term of size t², i.e. ~3e-15 absolute)
    rng = np.random.default_rng(12)
    for axis in _random_axes(20, seed=7):
        for ang in (1e-4 * (1 - 1e-6), 1e-4 * (1 + 1e-6)):
            y = rng.normal(size=3)
            x = ang * axis
            assert np.allclose(dexpinv_so3(x, _dexp_series(x, y)), y, rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- quaternions

def _quat_matrix_textbook(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


quat = st.tuples(*[st.floats(-10.0, 10.0)] * 4).filter(
    lambda t: math.sqrt(sum(x * x for x in t)) > 1e-3).map(np.array)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(quat)
def test_quat_to_matrix_is_scalar_first_and_normalises(q):
    R = quat_to_matrix(q)
    assert np.abs(R - _quat_matrix_textbook(q)).max() < 20 * EPS
    assert np.abs(R.T @ R - np.eye(3)).max() < 20 * EPS


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(quat)
def test_quat_matrix_round_trip_with_nonnegative_w(q):
    qn = q / np.linalg.norm(q)
    if qn[0] < 0:
        qn = -qn
    back = matrix_to_quat(quat_to_matrix(q))
    assert back[0] >= 0.0
    assert abs(np.linalg.norm(back) - 1.0) < 10 * EPS
    if qn[0] > 1e-6:  # at w = 0 (angle π) q and −q are both valid with w ≥ 0
        assert np.allclose(back, qn, rtol=0, atol=1e-14)
    else:
        assert np.allclose(quat_to_matrix(back), quat_to_matrix(q), rtol=0, atol=1e-14)


def test_quaternion_convention_matches_rotation_vector():
    # q = (cos θ/2, sin θ/2 · a) ↔ exp(θ â): ties the (w, x, y, z) layout to expm_so3
    for axis in _random_axes(20, seed=8):
        for ang in (0.1, 1.0, 3.0):
            q = np.concatenate([[math.cos(ang / 2)], math.sin(ang / 2) * axis])
            assert np.abs(quat_to_matrix(q) - expm_so3(ang * axis)).max() < 10 * EPS
            assert np.allclose(matrix_to_quat(expm_so3(ang * axis)), q, atol=1e-14)


def test_quaternion_batches_keep_their_shape():
    q = np.random.default_rng(9).normal(size=(2, 5, 4))
    R = quat_to_matrix(q)
    assert R.shape == (2, 5, 3, 3)
    assert matrix_to_quat(R).shape == (2, 5, 4)


@pytest.mark.parametrize("bad", [np.zeros(4), np.array([0.0, 1e-15, 0.0, 0.0]),
                                 np.array([np.nan, 1, 0, 0]), np.array([[1.0, 0, 0, 0], [0, 0, 0, 0]])])
def test_zero_or_nonfinite_quaternion_raises(bad):
    with pytest.raises(ValueError):
        quat_to_matrix(bad)


# ----------------------------------------------------------------------------- geodesic angle

@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-6, 1e-3, 0.5, 2.0, math.pi - 1e-6, math.pi])
def test_rotation_angle_deg_is_the_geodesic_angle(angle):
    Ra = Rotation.random(20, random_state=10).as_matrix()
    axes = _random_axes(20, seed=11)
    Rb = np.array([r @ expm_so3(angle * a) for r, a in zip(Ra, axes)])
    got = rotation_angle_deg(Ra, Rb)
    assert got.shape == (20,)
    # absolute accuracy ~ a few ε in radians at every angle (atan2 form): 1e-14 deg
    assert np.abs(got - math.degrees(angle)).max() < 1e-13
    # symmetric in its arguments, and invariant to a common rotation on the left
    assert np.abs(rotation_angle_deg(Rb, Ra) - got).max() < 1e-13
    G = Rotation.from_rotvec([0.4, -0.2, 1.1]).as_matrix()
    assert np.abs(rotation_angle_deg(G @ Ra, G @ Rb) - got).max() < 1e-12


def test_rotation_angle_deg_scalar():
    assert rotation_angle_deg(np.eye(3), np.eye(3)) == 0.0
    assert abs(float(rotation_angle_deg(np.eye(3), expm_so3(np.array([0, 0, math.pi / 2])))) - 90.0) < 1e-12
