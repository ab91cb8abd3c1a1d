"""The gyroscopic term (eqs. 7–8), its activation, condition (12) and the attitude law (14).

References: the closed form of docs/paper-notes.md ("Γẋ in closed form") (Γẋ = −(k_g v_max ‖ẋ‖/d) n⊥/‖n⊥‖), the
no-work identity ẋᵀΓẋ = 0, the behaviour documented in control/gyroscopic.py for the
head-on case, Taylor bounds for the smoothness of the activation weight, and the closed
form of (skew(K_R ΔR))ˇ for ΔR = exp(θ â).

Hypothesis runs derandomized (fixed seed, no example database): every run is the same.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gyroavoid.control import (ACTIVATION_ON_OFF, ACTIVATION_SMOOTH, D_MIN, VD_BRAKE, VD_PROJECT,
                               activation_weight, admissible_desired_velocity, attitude_torque, gyroscopic_force,
                               gyroscopic_term, total_gyroscopic_force)
from gyroavoid.control.gyroscopic import W_ENGAGE, engagement
from gyroavoid.dynamics import rigid_body_rates
from gyroavoid.geometry.so3 import expm_so3, logm_so3

DET = settings(max_examples=300, deadline=None, derandomize=True, database=None)
EPS = np.finfo(float).eps

# ----------------------------------------------------------------------------- strategies

# components in {0} ∪ [1e-100, 1]: products stay clear of the subnormal range
_comp = st.floats(-1.0, 1.0).map(lambda x: 0.0 if abs(x) < 1e-100 else x)
unit = st.tuples(_comp, _comp, _comp).filter(
    lambda t: math.sqrt(sum(x * x for x in t)) > 1e-2).map(lambda t: np.array(t) / np.linalg.norm(t))


def _l1(x):
    """‖x‖₁ ≥ ‖x‖₂, without squaring (np.linalg.norm underflows to 0 below ~1e-154)."""
    return float(np.abs(x).sum())


# |ẋ| from 1e-200 (underflows to "at rest") to 1e100; beyond ~1e154 ‖ẋ‖² overflows, which no
# vehicle reaches
log_speed = st.floats(-200.0, 100.0)
distance = st.one_of(st.floats(-10.0, 100.0), st.sampled_from([0.0, -0.0, 1e-300, 1e-12, D_MIN, 1e-3 * (1 + 1e-9)]))
gain = st.floats(1e-3, 1e3)


@st.composite
def case(draw):
    """(velocity, normal, distance, k_g, v_max), with generic, head-on, away, perpendicular and
    zero-velocity relations between ẋ and n."""
    n = draw(unit)
    mode = draw(st.sampled_from(["generic", "generic", "head_on", "away", "perpendicular", "zero"]))
    s = 10.0 ** draw(log_speed)
    if mode == "generic":
        v = s * draw(unit)
    elif mode == "head_on":
        v = s * n
    elif mode == "away":
        v = -s * n
    elif mode == "perpendicular":
        u = draw(unit)
        p = u - (u @ n) * n
        assume(np.linalg.norm(p) > 1e-3)
        v = s * p / np.linalg.norm(p)
    else:
        v = np.zeros(3)
    # the wrapper normalises n: also feed it non-unit normals
    scale = 10.0 ** draw(st.floats(-6.0, 6.0))
    return v, n * scale, draw(distance), draw(gain), draw(gain)


@st.composite
def active_case(draw):
    """Cases where the term is on: nᵀẋ > 0 and ‖ẋ‖ ≥ 1e-9 m/s (below, documented zero)."""
    n = draw(unit)
    s = 10.0 ** draw(st.floats(-8.99, 100.0))  # clear of the 1e-9 m/s rest threshold
    mode = draw(st.sampled_from(["generic", "generic", "near_head_on", "head_on", "near_perpendicular"]))
    u = draw(unit)
    if mode == "generic":
        v = s * u
    elif mode == "head_on":
        v = s * n
    elif mode == "near_head_on":
        v = s * (n + 10.0 ** draw(st.floats(-12.0, -3.0)) * u)
    else:
        p = u - (u @ n) * n
        assume(np.linalg.norm(p) > 1e-3)
        v = s * (p / np.linalg.norm(p) + 10.0 ** draw(st.floats(-12.0, -1.0)) * n)
    if n @ v <= 0.0:  # a generic draw pointing away: flip it (keeps the case active)
        v = -v
    assume((n @ v) / np.linalg.norm(v) > 0.0)  # cos β > 0, as the code tests it
    scale = 10.0 ** draw(st.floats(-6.0, 6.0))
    return v, n * scale, draw(distance), draw(gain), draw(gain)


def _nperp(v, n):
    vh = v / np.linalg.norm(v)
    return n - (n @ vh) * vh


# ----------------------------------------------------------------------------- gyroscopic_force

@DET
@given(case())
def test_gyroscopic_force_is_finite_and_does_no_work(c):
    v, n, d, k_g, v_max = c
    f = gyroscopic_force(v, n, d, k_g, v_max)
    assert f.shape == (3,)
    assert np.all(np.isfinite(f))
    # ẋᵀΓẋ = 0: the force is c × ẋ scaled, so the dot product is a cancellation of a few
    # products each of size ≤ |ẋ||Γẋ|: 1e-14 relative (~50 ε) covers the round-off
    assert abs(v @ f) <= 1e-14 * _l1(v) * _l1(f)


@DET
@given(case())
def test_gyroscopic_force_zero_when_moving_away_or_at_rest(c):
    v, n, d, k_g, v_max = c
    f = gyroscopic_force(v, n, d, k_g, v_max)
    nu = n / np.linalg.norm(n)
    # moving away by more than round-off: at exact tangency n·ẋ is a cancellation whose sign is
    # round-off (hypothesis found ẋ ⟂ n with n·ẋ = ±1e-14), and the on/off switch may go either way
    if not np.any(v) or nu @ v < -1e-12 * np.abs(nu) @ np.abs(v):
        assert np.array_equal(f, np.zeros(3))


@DET
@given(active_case())
def test_gyroscopic_force_magnitude_and_closed_form_direction(c):
    v, n, d, k_g, v_max = c
    nu = n / np.linalg.norm(n)
    speed = np.linalg.norm(v)
    assume((nu @ v) / speed > 0.0)
    f = gyroscopic_force(v, n, d, k_g, v_max)
    expected = k_g * v_max * speed / max(d, 1e-3)
    # a handful of roundings in products and one sqrt: 1e-12 relative
    assert abs(np.linalg.norm(f) - expected) <= 1e-12 * expected
    np_ = _nperp(v, nu)
    if np.linalg.norm(np_) > 1e-6:
        # docs/paper-notes.md, "Γẋ in closed form": Γẋ = −(k_g v_max ‖ẋ‖/d) n⊥/‖n⊥‖. The direction of n⊥ is computed
        # from a difference of O(1) terms: error ≈ ε/‖n⊥‖ ≤ 2e-10, tolerance 1e-9
        assert np.allclose(f / expected, -np_ / np.linalg.norm(np_), rtol=0, atol=1e-9)


@DET
@given(active_case(), st.floats(0.0, 1.0).map(lambda w: 0.0 if w < 1e-100 else w))
def test_gyroscopic_term_is_linear_in_the_weight(c, weight):
    """gyroscopic_term(ẋ, n, d, k_g, v_max, w) = w · Γẋ (n unit); zero for w ≤ 0.

    (Compared with itself at w = 1: near head-on the direction of n⊥ is ill-conditioned,
    ~ε/sin β, so re-normalising n as gyroscopic_force does changes the last bits there.)"""
    v, n, d, k_g, v_max = c
    nu = n / np.linalg.norm(n)
    full = gyroscopic_term(v, nu, d, k_g, v_max, 1.0)
    assert abs(np.linalg.norm(full) - k_g * v_max * np.linalg.norm(v) / max(d, D_MIN)) <= 1e-12 * _l1(full)
    # the weight enters as one extra factor in the gain: a few ε relative
    assert np.allclose(gyroscopic_term(v, nu, d, k_g, v_max, weight), weight * full,
                       rtol=8 * EPS, atol=8 * EPS * _l1(full) * weight)
    assert np.array_equal(gyroscopic_term(v, nu, d, k_g, v_max, -0.5), np.zeros(3))
    assert np.array_equal(gyroscopic_term(v, nu, d, k_g, v_max, 0.0), np.zeros(3))


def test_gyroscopic_force_hand_example():
    # ẋ = (1, 0, 0) m/s, obstacle at 45° ahead-left: n = (1, 1, 0)/√2, d = 2 m, k_g v_max = 3
    f = gyroscopic_force([1.0, 0.0, 0.0], [1.0, 1.0, 0.0], 2.0, 6.0, 0.5)
    # steer right (away from the obstacle), |f| = 3 · 1 / 2 = 1.5 N
    assert np.allclose(f, [0.0, -1.5, 0.0], atol=1e-15)
    # d ≤ 1 mm is clamped: contact and penetration give the largest, finite term
    assert np.allclose(gyroscopic_force([1.0, 0, 0], [1, 1, 0], 0.0, 6.0, 0.5), [0, -3000.0, 0])
    assert np.allclose(gyroscopic_force([1.0, 0, 0], [1, 1, 0], -0.5, 6.0, 0.5), [0, -3000.0, 0])


@pytest.mark.parametrize("bad", [dict(normal=[0.0, 0, 0]), dict(velocity=[np.nan, 0, 0]),
                                 dict(distance=np.inf), dict(normal=[np.inf, 0, 0])])
def test_gyroscopic_force_rejects_bad_input(bad):
    args = dict(velocity=[1.0, 0, 0], normal=[1.0, 0, 0], distance=1.0, k_g=1.0, v_max=1.0)
    args.update(bad)
    with pytest.raises(ValueError):
        gyroscopic_force(**args)


# ----------------------------------------------------------------------------- head-on

horizontal = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).filter(
    lambda t: math.hypot(*t) > 1e-2).map(lambda t: np.array([t[0], t[1], 0.0]))


@DET
@given(unit, st.floats(-8.0, 8.0), st.floats(0.01, 10.0))
def test_head_on_is_deterministic_perpendicular_and_full_strength(n, log_s, d):
    v = 10.0 ** log_s * n
    f1 = gyroscopic_force(v, n, d, 2.0, 0.5)
    f2 = gyroscopic_force(v.copy(), n.copy(), d, 2.0, 0.5)
    assert np.array_equal(f1, f2)  # same input, same output (no random axis as in gcop)
    speed = np.linalg.norm(v)
    expected = 2.0 * 0.5 * speed / d
    assert abs(np.linalg.norm(f1) - expected) <= 1e-12 * expected  # c ⟂ ẋ: full strength
    assert abs(f1 @ v) <= 1e-14 * speed * expected


@DET
@given(horizontal, st.floats(-6.0, 6.0))
def test_head_on_horizontal_velocity_turns_left_in_the_horizontal_plane(vh, log_s):
    v = 10.0 ** log_s * vh
    n = vh / np.linalg.norm(vh)
    f = gyroscopic_force(v, n, 1.0, 1.0, 1.0)
    assert f[2] == 0.0  # documented: c = e_z, so the turn is horizontal (exactly)
    # "to its left when looking along ẋ with z up": along e_z × ẋ
    left = np.cross([0.0, 0.0, 1.0], v)
    assert f @ left > 0.0
    assert np.allclose(f / np.linalg.norm(f), left / np.linalg.norm(left), atol=1e-12)


@pytest.mark.parametrize("n", [[0, 0, 1.0], [0, 0, -1.0], [0.1, 0, 0.995], [0.0, -0.3, -0.95]])
def test_head_on_vertical_uses_a_finite_axis(n):
    n = np.array(n) / np.linalg.norm(n)
    f = gyroscopic_force(3.0 * n, n, 0.5, 1.0, 1.0)
    assert np.all(np.isfinite(f))
    assert abs(np.linalg.norm(f) - 6.0) < 1e-12 and abs(f @ n) < 1e-12


# ----------------------------------------------------------------------------- total / visible

def _total(v, normals, dists, visible, count, k_g, v_max, R, activation, dband, hband, force_limit=0.0):
    """total_gyroscopic_force; force_limit = 0 (no bound) is the paper's term."""
    return total_gyroscopic_force(v, normals, dists, visible, count, k_g, v_max, R, activation, dband, hband,
                                  force_limit)


@DET
@given(st.lists(st.tuples(unit, st.floats(0.0, 5.0), st.booleans()), min_size=1, max_size=6),
       unit, st.floats(0.05, 3.0), st.integers(0, 6))
def test_total_force_sums_visible_obstacles(obstacles, vdir, speed, count):
    count = min(count, len(obstacles))
    normals = np.array([o[0] for o in obstacles])
    dists = np.array([o[1] for o in obstacles])
    visible = np.array([o[2] for o in obstacles])
    v = speed * vdir
    R = 3.0
    f, wmax = _total(v, normals, dists, visible, count, 2.0, 0.5, R, ACTIVATION_ON_OFF, 0.5, 0.5)
    expected = np.zeros(3)
    terms_l1 = 0.0
    active = False
    for k in range(count):
        if visible[k] and dists[k] < R:
            fk = gyroscopic_force(v, normals[k], dists[k], 2.0, 0.5)
            expected += fk
            terms_l1 += _l1(fk)
            active = active or normals[k] @ v > 0
    # identical per-term arithmetic, summed in the same order: round-off of the sum only
    assert np.allclose(f, expected, rtol=1e-13, atol=1e-13 * (1 + np.abs(expected).max()))
    assert wmax == (1.0 if active else 0.0)
    # the sum of skew terms is still workless; terms can cancel (obstacles on both sides),
    # so the round-off is relative to the sum of the terms' sizes, not to the total
    assert abs(f @ v) <= 1e-14 * speed * terms_l1


def test_total_force_respects_mask_count_and_smooth_weights():
    v = np.array([1.0, 0.0, 0.0])
    n1 = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    n2 = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)
    normals = np.array([n1, n2, n1])
    dists = np.array([1.8, 2.4, 0.5])
    f, w = _total(v, normals, dists, np.array([True, False, True]), 2, 2.0, 0.5, 3.0,
                                  ACTIVATION_ON_OFF, 0.5, 0.5)
    assert np.allclose(f, gyroscopic_force(v, n1, 1.8, 2.0, 0.5), atol=1e-15) and w == 1.0
    # smooth weights multiply each term
    R, band, hb = 3.0, 0.5, 0.9
    f, w = _total(v, normals, dists, np.array([True, True, False]), 3, 2.0, 0.5, R,
                                  ACTIVATION_SMOOTH, band, hb)
    w1 = activation_weight(ACTIVATION_SMOOTH, 1.8, n1 @ v, R, band, hb)
    w2 = activation_weight(ACTIVATION_SMOOTH, 2.4, n2 @ v, R, band, hb)
    assert 0 < w2 < w1 < 1
    expected = w1 * gyroscopic_force(v, n1, 1.8, 2.0, 0.5) + w2 * gyroscopic_force(v, n2, 2.4, 2.0, 0.5)
    assert np.allclose(f, expected, atol=1e-14) and w == w1
    # at rest: zero, weight zero
    f, w = _total(np.zeros(3), normals, dists, np.ones(3, bool), 3, 2.0, 0.5, R,
                                  ACTIVATION_SMOOTH, band, hb)
    assert np.array_equal(f, np.zeros(3)) and w == 0.0


@DET
@given(st.lists(unit, min_size=1, max_size=4), unit, st.floats(0.05, 3.0), st.floats(0.0, 2.0),
       st.floats(1e-3, 1e3))
def test_total_force_smooth_bound(normals, vdir, speed, d, fmax):
    """force_limit F_max > 0 scales the sum by 1/√(1 + (‖F‖/F_max)²): same direction, still
    workless, ‖·‖ < F_max."""
    normals = np.array(normals)
    dists = np.full(len(normals), d)
    vis = np.ones(len(normals), bool)
    v = speed * vdir
    F, w0 = _total(v, normals, dists, vis, len(normals), 2.0, 0.5, 3.0, ACTIVATION_ON_OFF, 0.5, 0.5)
    G, w1 = _total(v, normals, dists, vis, len(normals), 2.0, 0.5, 3.0, ACTIVATION_ON_OFF, 0.5, 0.5, fmax)
    assert w0 == w1
    nF = np.linalg.norm(F)
    assert np.allclose(G, F / math.sqrt(1.0 + (nF / fmax) ** 2), rtol=1e-14, atol=0)
    assert np.linalg.norm(G) < fmax
    terms_l1 = sum(_l1(gyroscopic_force(v, nk, d, 2.0, 0.5)) for nk in normals)
    assert abs(G @ v) <= 1e-14 * speed * terms_l1


# ----------------------------------------------------------------------------- condition (12)

vec = st.tuples(*[st.floats(-10.0, 10.0)] * 3).map(np.array)


@DET
@given(vec, unit, st.floats(0.01, 3.0), st.floats(W_ENGAGE, 1.0), vec)
def test_admissible_desired_velocity_satisfies_condition_12(v, n, d, weight, vd):
    """Exact (12) once the weight reaches W_ENGAGE (always, with the paper's on/off weights)."""
    f = weight * gyroscopic_force(v, n, d, 2.0, 0.5)
    for rule in (VD_BRAKE, VD_PROJECT):
        out = admissible_desired_velocity(vd, f, weight, rule)
        # (12): ẋ_dᵀ Γẋ ≥ 0, up to the round-off of a projection (1e-14 relative)
        assert out @ f >= -1e-14 * _l1(vd) * _l1(f)
        # the kernel's own dot product may round to the other sign than numpy's when ẋ_dᵀΓẋ is at
        # round-off level: there both outcomes (untouched, or a projection by a round-off amount) are right
        band = 1e-13 * np.linalg.norm(vd) * np.linalg.norm(f)
        if rule == VD_BRAKE:
            assert np.array_equal(out, np.zeros(3))  # the paper's braking: ẋ_d = 0
        elif abs(vd @ f) <= band:
            assert np.linalg.norm(out - vd) <= 1e-12 * np.linalg.norm(vd)
        elif vd @ f > 0:
            assert np.array_equal(out, vd)  # already admissible: untouched
        else:
            # the smallest change: the Euclidean projection of ẋ_d onto the half-space
            # {u : uᵀΓẋ ≥ 0}, i.e. only the component along Γẋ is removed (to ~ε|ẋ_d|)
            proj = vd - (vd @ f) / (f @ f) * f
            assert np.linalg.norm(out - proj) <= 1e-15 * np.linalg.norm(vd)
    # inactive avoidance: ẋ_d is the reference, unchanged
    assert np.array_equal(admissible_desired_velocity(vd, f, 0.0, VD_BRAKE), vd)
    assert np.array_equal(admissible_desired_velocity(vd, f, 0.0, VD_PROJECT), vd)


@DET
@given(vec, unit, st.floats(0.01, 3.0), st.floats(1e-6, W_ENGAGE), vec)
def test_admissible_desired_velocity_fade_in_band(v, n, d, weight, vd):
    """For 0 < w < W_ENGAGE the correction fades in (σ = S(w/W_ENGAGE)): (12) is violated by
    at most the documented W_ENGAGE ‖ẋ_d‖ ‖Γ₀ẋ‖ (Γ₀ the unweighted term), and exactly by
    (1 − σ) min(0, ẋ_dᵀΓẋ) for both rules."""
    f0 = gyroscopic_force(v, n, d, 2.0, 0.5)
    f = weight * f0
    sig = engagement(weight)
    assert 0.0 <= sig <= 1.0 + 8 * EPS  # smoothstep5 overshoots 1 by a few ulp (see below)
    for rule in (VD_BRAKE, VD_PROJECT):
        out = admissible_desired_velocity(vd, f, weight, rule)
        left_over = -(out @ f)
        # (‖·‖₁ ≥ ‖·‖₂ keeps the bound valid and free of underflow for tiny ẋ_d)
        assert left_over <= W_ENGAGE * _l1(vd) * _l1(f0)
        dot = vd @ f
        # braking scales all of ẋ_d by 1 − σ; projecting removes σ of the violating part only
        expected = (1.0 - sig) * dot if (rule == VD_BRAKE or dot < 0.0) else dot
        assert abs(out @ f - expected) <= 1e-13 * _l1(vd) * _l1(f)


# ----------------------------------------------------------------------------- activation

RANGE, DBAND, HBAND = 2.0, 0.5, 0.5  # weight is 1 for d ≤ 1 m and cos β ≥ 0.5


@DET
@given(st.floats(-5.0, 10.0), st.floats(-1.0, 1.0))
def test_on_off_activation(d, cosb):
    w = activation_weight(ACTIVATION_ON_OFF, d, cosb, RANGE, DBAND, HBAND)
    assert w == (1.0 if (d < RANGE and cosb > 0.0) else 0.0)


@DET
@given(st.floats(-5.0, 10.0), st.floats(-1.0, 1.0), st.floats(0.01, 1.0), st.floats(0.01, 1.0))
def test_smooth_activation_range_and_limits(d, cosb, dband, hband):
    w = activation_weight(ACTIVATION_SMOOTH, d, cosb, RANGE, dband, hband)
    # [0, 1] up to a few ulp: smoothstep5's Horner form rounds to up to 1 + 1.3e-15 just
    # below s = 1 (see test_smooth_activation_never_exceeds_one, a defect of activation.py)
    assert 0.0 <= w <= 1.0 + 8 * EPS
    if d >= RANGE or cosb <= 0.0:
        assert w == 0.0
    if d <= (1.0 - dband) * RANGE and cosb >= hband:
        assert w == 1.0
    # monotone: closer and more head-on never weighs less (up to the round-off of the
    # quintic near its flat ends, including its overshoot of 1: 8 ε)
    assert activation_weight(ACTIVATION_SMOOTH, d - 0.1, cosb, RANGE, dband, hband) >= w - 8 * EPS
    assert activation_weight(ACTIVATION_SMOOTH, d, min(1.0, cosb + 0.1), RANGE, dband, hband) >= w - 8 * EPS


def test_smooth_activation_never_exceeds_one():
    """s³(s(6s−15)+10) rounds to 1 + 1.3e-15 just below s = 1; the kernel clamps it."""
    ws = [activation_weight(ACTIVATION_SMOOTH, d, 1.0, RANGE, 1.0, 1.0) for d in (1e-8, 8.756274465196149e-13)]
    assert max(ws) <= 1.0


# Smoothness at the band edges from one-sided differences with step h:
#   first differences  D± = f' ± f''h/2 + O(h²)       → |D₊ − D₋| ≤ h·max|f''|
#   second differences D2± = f'' ± f'''h + O(h²)       → |D2₊ − D2₋| ≤ 2h·max|f'''|
# The quintic smoothstep S has max|S''| = 10/√3 ≈ 5.77 and max|S'''| = 60; the bands here have
# unit scale in s (distance band 1 m, cos band 0.5 → factors 1 and 2, 4, 8). A jump in f' or
# f'' would instead give differences of O(1) that do not shrink with h.
H = 1e-4


def _one_sided(f, x0, h=H):
    d1p = (f(x0 + h) - f(x0)) / h
    d1m = (f(x0) - f(x0 - h)) / h
    d2p = (f(x0 + 2 * h) - 2 * f(x0 + h) + f(x0)) / h ** 2
    d2m = (f(x0) - 2 * f(x0 - h) + f(x0 - 2 * h)) / h ** 2
    return abs(d1p - d1m), abs(d2p - d2m)


def _assert_c2_at(f, x0, scale):
    j1, j2 = _one_sided(f, x0)
    assert j1 <= 1.05 * H * 5.78 / scale ** 2, j1
    # + 4ε/h² ≈ 1e-7 for the round-off of the second difference
    assert j2 <= 1.05 * 2 * H * 60.0 / scale ** 3 + 1e-6, j2


@pytest.mark.parametrize("cosb", [0.3, 0.8])
@pytest.mark.parametrize("edge", [RANGE, (1 - DBAND) * RANGE])
def test_smooth_activation_is_c2_in_distance(cosb, edge):
    f = lambda d: activation_weight(ACTIVATION_SMOOTH, d, cosb, RANGE, DBAND, HBAND)  # noqa: E731
    _assert_c2_at(f, edge, DBAND * RANGE)


@pytest.mark.parametrize("d", [0.5, 1.5])
@pytest.mark.parametrize("edge", [0.0, HBAND])
def test_smooth_activation_is_c2_in_heading(d, edge):
    f = lambda c: activation_weight(ACTIVATION_SMOOTH, d, c, RANGE, DBAND, HBAND)  # noqa: E731
    _assert_c2_at(f, edge, HBAND)


def test_the_smoothness_check_detects_c1_and_c0_functions():
    # the harness above must fail for a cubic smoothstep (C¹, f'' jumps by 6) and for the
    # on-off switch (f jumps by 1): it discriminates
    cubic = lambda s: 0.0 if s <= 0 else (1.0 if s >= 1 else s * s * (3 - 2 * s))  # noqa: E731
    assert _one_sided(cubic, 0.0)[1] > 1.0
    onoff = lambda d: activation_weight(ACTIVATION_ON_OFF, d, 0.5, RANGE, DBAND, HBAND)  # noqa: E731
    assert _one_sided(onoff, RANGE)[0] > 1.0


def test_smooth_activation_values_inside_the_band():
    # halfway through both bands: S(1/2)² = 1/4
    assert abs(activation_weight(ACTIVATION_SMOOTH, 1.5, 0.25, RANGE, DBAND, HBAND) - 0.25) < 1e-15
    # deep inside, head-on: 1; just outside range: 0
    assert activation_weight(ACTIVATION_SMOOTH, 0.2, 1.0, RANGE, DBAND, HBAND) == 1.0
    assert activation_weight(ACTIVATION_SMOOTH, 2.0, 1.0, RANGE, DBAND, HBAND) == 0.0


# ----------------------------------------------------------------------------- attitude law (14)

KR = np.array([0.2, 0.5, 0.9])
KW = np.array([0.3, 0.4, 0.6])
JJ = np.array([0.1, 0.2, 0.3])


def _R(seed):
    from scipy.spatial.transform import Rotation
    return Rotation.random(random_state=seed).as_matrix()


def test_attitude_torque_zero_at_the_goal():
    for seed in range(20):
        Rd = _R(seed)
        tau = attitude_torque(KR, KW, JJ, Rd.copy(), np.zeros(3), Rd, np.zeros(3), np.zeros(3))
        # ΔR = RdᵀRd = I to round-off (~1e-16): τ ~ K_R·1e-16
        assert np.abs(tau).max() < 1e-14


@DET
@given(unit, st.floats(1e-6, math.pi - 1e-6), st.integers(0, 1000))
def test_attitude_torque_is_restoring_with_the_closed_form(a, angle, seed):
    """ΔR = exp(θ â): (skew(K_R ΔR))ˇ = sin θ (tr K − K) a + (1 − cos θ) a × (K a), so
    τᵀ log ΔR = −θ sin θ aᵀ(tr K − K) a < 0 for every angle in (0, π), not only small ones."""
    Rd = _R(seed)
    R = Rd @ expm_so3(angle * a)
    tau = attitude_torque(KR, KW, JJ, R, np.zeros(3), Rd, np.zeros(3), np.zeros(3))
    K = np.diag(KR)
    e = math.sin(angle) * (np.trace(K) * a - K @ a) + (1 - math.cos(angle)) * np.cross(a, K @ a)
    # O(1) data through one matrix product: 1e-14
    assert np.allclose(tau, -e, rtol=0, atol=1e-14)
    theta = logm_so3(Rd.T @ R)
    assert tau @ theta < 0.0
    assert abs(tau @ theta + angle * math.sin(angle) * (a @ (np.trace(K) * a - K @ a))) < 1e-13


def test_attitude_torque_damps_rate_and_tracks_feedforward():
    rng = np.random.default_rng(0)
    for seed in range(20):
        Rd = _R(seed)
        w = rng.normal(size=3)
        # at the goal attitude with ω_d = 0: τ = −K_ω ω, which dissipates: τᵀω < 0
        tau = attitude_torque(KR, KW, JJ, Rd.copy(), w, Rd, np.zeros(3), np.zeros(3))
        assert np.allclose(tau, -KW * w, atol=1e-14) and tau @ w < 0
        # on the reference (R = R_d, ω = ω_d): eq. (2) with this τ gives ω̇ = ω̇_d exactly
        wd, dwd = rng.normal(size=3), rng.normal(size=3)
        tau = attitude_torque(KR, KW, JJ, Rd.copy(), wd.copy(), Rd, wd, dwd)
        _, wdot = rigid_body_rates(1.0, JJ, wd, np.zeros(3), tau)
        assert np.allclose(wdot, dwd, rtol=0, atol=1e-13)
