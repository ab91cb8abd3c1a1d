"""The gyroscopic avoidance term Γ(s)ẋ of eqs. (7)–(8) and the desired-velocity rule (12).

    Γ(s) = (k_g v_max / d) ĉ,   c = (n × ẋ) / ‖n × ẋ‖   when moving towards the obstacle.

Γ is skew, so Γẋ ⟂ ẋ and the term does no work: ẋᵀΓẋ = 0 (docs/paper-notes.md, item 8). Its closed
form is −(k_g v_max ‖ẋ‖ / d) n⊥/‖n⊥‖ with n⊥ the part of n normal to ẋ: it turns the
velocity away from the obstacle without changing the speed.

Where this departs from, or completes, the paper:
- β (eq. 8) is arccos(nᵀẋ/‖ẋ‖) ∈ [0, π]; the sgn(arcsin‖c'‖) factor is always +1 (docs/paper-notes.md 4).
- Head-on (ẋ ∥ n, c' = 0, c undefined): c is the world vertical e_z made normal to n, so the
  vehicle turns in the horizontal plane (to its left when looking along ẋ with z up); when n
  is itself vertical, e_x is used instead. Deterministic, never NaN (docs/paper-notes.md 5).
- Near head-on (the ``safe`` profile, ``head_on_band`` > 0): a tiny velocity component
  (1e-5 m/s vertical) must not choose the turn plane, so within sin β < head_on_band the axis
  is biased continuously towards a preferred one (the boundary-following axis, else the
  head-on axis above); see :func:`_gyro_biased`.
- ẋ = 0: the term is zero.
- d ≤ D_MIN (contact or penetration): d is replaced by D_MIN = 1 mm, so the term stays
  finite (and is then at its largest, k_g v_max ‖ẋ‖ / D_MIN).
- Several detected obstacles: the terms are summed, each with its own activation weight; a
  sum of skew maps is skew, so the no-work property holds for the total.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ..geometry.vec3 import ZERO3, as_array, axpy, dot, scale
from .activation import ACTIVATION_ON_OFF, activation_weight, distance_weight, smoothstep5
from .goal_release import release_factor

__all__ = [
    "D_MIN", "gyroscopic_term", "gyroscopic_force", "total_gyroscopic_force",
    "VD_BRAKE", "VD_PROJECT", "W_ENGAGE", "engagement", "admissible_desired_velocity", "approach_free_velocity",
]

D_MIN = 1e-3        # m, smallest distance used in eq. (7)
_SPEED_EPS = 1e-9   # m/s, below this the vehicle is at rest and the term is zero
_AXIS_EPS = 1e-9    # ‖c'‖ below this is treated as head-on

VD_BRAKE = 0    # ẋ_d = 0 (and ẍ_d = 0) while avoidance is active: the paper's choice
VD_PROJECT = 1  # remove from ẋ_d only the part that would violate (12)
W_ENGAGE = 0.1  # activation weight above which condition (12) is enforced in full


@jit(inline="always")
def _head_on_axis(n):
    """The deterministic head-on axis: world z made normal to n (turn left, z up), or world x
    when n is vertical. A unit 3-tuple normal to n (docs/paper-notes.md 5)."""
    if abs(n[2]) < 0.9:
        cx, cy, cz = -n[2] * n[0], -n[2] * n[1], 1.0 - n[2] * n[2]
    else:
        cx, cy, cz = 1.0 - n[0] * n[0], -n[0] * n[1], -n[0] * n[2]
    m = math.sqrt(cx * cx + cy * cy + cz * cz)
    return cx / m, cy / m, cz / m


@jit(inline="always")
def _gyro_biased(v, n, d, k_g, v_max, weight, pref, band):
    """Γ(s)ẋ as a 3-tuple: the one implementation behind every entry point below.

    ``band`` = 0: the paper's axis c = c'/‖c'‖ of eq. (8) (head-on: :func:`_head_on_axis`).
    ``band`` > 0 (the safe profile): within the near-head-on cone ‖c'‖ = sin β < band the axis
    is biased towards ``pref`` (a 3-tuple; zero: the head-on axis), made normal to n:
    c = (c' + (band − ‖c'‖) p̂) / ‖·‖. The bias vanishes at ‖c'‖ = band, so c is continuous
    there; c is still a unit axis, so Γ stays skew and the term does no work. The one
    direction where the sum cancels (c' = −band/2 p̂) repels: the term turns ẋ along c.
    """
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed < _SPEED_EPS or weight <= 0.0:
        return 0.0, 0.0, 0.0
    # c' = n × ẋ / ‖ẋ‖ (eq. 8)
    cx = (n[1] * v[2] - n[2] * v[1]) / speed
    cy = (n[2] * v[0] - n[0] * v[2]) / speed
    cz = (n[0] * v[1] - n[1] * v[0]) / speed
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    if band > 0.0 and s < band:
        pn = pref[0] * n[0] + pref[1] * n[1] + pref[2] * n[2]
        px, py, pz = pref[0] - pn * n[0], pref[1] - pn * n[1], pref[2] - pn * n[2]
        pm = math.sqrt(px * px + py * py + pz * pz)
        if pm < 1e-9:
            px, py, pz = _head_on_axis(n)
            pm = 1.0
        k = (band - s) / pm
        cx += k * px
        cy += k * py
        cz += k * pz
        s = math.sqrt(cx * cx + cy * cy + cz * cz)
    if s > _AXIS_EPS:
        cx /= s
        cy /= s
        cz /= s
    else:
        cx, cy, cz = _head_on_axis(n)
    gain = weight * k_g * v_max / max(d, D_MIN)  # eq. (7)
    # Γẋ = gain · c × ẋ
    return (gain * (cy * v[2] - cz * v[1]), gain * (cz * v[0] - cx * v[2]), gain * (cx * v[1] - cy * v[0]))


@jit(inline="always")
def _gyro(v, n, d, k_g, v_max, weight):
    """Γ(s)ẋ with the paper's axis (no head-on bias), as a 3-tuple."""
    return _gyro_biased(v, n, d, k_g, v_max, weight, ZERO3, 0.0)


@jit
def gyroscopic_term(v, n, d, k_g, v_max, weight):
    """Γ(s)ẋ of eqs. (7)–(8) scaled by an activation weight, N. Shape (3,).

    v: (3,) velocity ẋ (m/s); n: (3,) unit vector towards the obstacle; d: distance (m);
    k_g (kg: Γ = k_g v_max / d has units kg/s); v_max (m/s); weight in [0, 1]. The caller
    decides the weight (activation); this function only builds the term.
    """
    return as_array(_gyro(v, n, d, k_g, v_max, weight))


@jit
def total_gyroscopic_force(v, normals, distances, visible, count, k_g, v_max, detection_range,
                           activation, distance_band, heading_band, force_limit, pref=ZERO3, head_on_band=0.0,
                           goal_offset=ZERO3, release_radius=-1.0, release_slack=0.0, release_margin=1.0):
    """Sum of weighted gyroscopic terms over the visible obstacles, and the largest weight.

    normals (K, 3), distances (K,), visible (K,) bool for the first ``count`` entries;
    force_limit F_max (N): when > 0 the total F is smoothly bounded, F / √(1 + (‖F‖/F_max)²)
    (a C^∞ scalar factor, so the result is still ⟂ ẋ and does no work); 0 means no bound.
    pref (3,), head_on_band: the head-on bias of :func:`_gyro_biased` (0: the paper's axis).
    goal_offset (3,) = x_g − x m, release_radius r_E m (< 0: no release), release_slack m,
    release_margin m: the goal release of control/goal_release.py (each weight times 1 − ρ).
    Returns (force (3,) N, max weight in [0, 1]).
    """
    f, wmax = _total_gyroscopic(v, normals, distances, visible, count, k_g, v_max, detection_range,
                                activation, distance_band, heading_band, force_limit,
                                (pref[0], pref[1], pref[2]), head_on_band,
                                (goal_offset[0], goal_offset[1], goal_offset[2]), release_radius,
                                release_slack, release_margin)
    return as_array(f), wmax


@jit(inline="always")
def _total_gyroscopic(v, normals, distances, visible, count, k_g, v_max, detection_range,
                      activation, distance_band, heading_band, force_limit, pref, head_on_band,
                      goal_offset, release_radius, release_slack, release_margin):
    """The allocation-free form of :func:`total_gyroscopic_force`: ((fx, fy, fz), weight)."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    wmax = 0.0
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed >= _SPEED_EPS:
        for k in range(count):
            if not visible[k]:
                continue
            n = normals[k]
            cosb = (n[0] * v[0] + n[1] * v[1] + n[2] * v[2]) / speed
            wk = activation_weight(activation, distances[k], cosb, detection_range, distance_band, heading_band)
            if wk > 0.0 and release_radius >= 0.0:
                wk *= 1.0 - release_factor(distances[k], n, goal_offset, release_radius, release_slack,
                                           release_margin)
            if wk > 0.0:
                gx, gy, gz = _gyro_biased(v, n, distances[k], k_g, v_max, wk, pref, head_on_band)
                fx += gx
                fy += gy
                fz += gz
                if wk > wmax:
                    wmax = wk
    if force_limit > 0.0:
        q = 1.0 / math.sqrt(1.0 + (fx * fx + fy * fy + fz * fz) / (force_limit * force_limit))
        fx *= q
        fy *= q
        fz *= q
    return (fx, fy, fz), wmax


@jit(inline="always")
def engagement(weight):
    """σ(w) = S(w / W_ENGAGE): how much of the eq. (12) correction of ẋ_d is applied, 0…1.

    σ = 1 for w ≥ W_ENGAGE, so (12) holds exactly there; for 0 < w < W_ENGAGE the correction
    fades in smoothly instead of jumping at w = 0⁺, and the left-over term of eq. (11),
    −ẋ_dᵀΓẋ, is bounded by 0.027 ‖ẋ_d‖ ‖Γ₀ẋ‖ (the maximum of w (1 − S(w/W_ENGAGE)); Γ₀ the unweighted term). With the paper's
    on/off activation w ∈ {0, 1}, so σ = w and the rule is exactly the paper's.
    """
    return smoothstep5(weight / W_ENGAGE)


@jit
def admissible_desired_velocity(vd, f_gyro, weight, rule):
    """ẋ_d that satisfies condition (12), ẋ_dᵀ Γ ẋ ≥ 0, given the gyroscopic force Γẋ. (3,).

    VD_BRAKE: ẋ_d ← (1 − σ) ẋ_d (the paper's braking, ẋ_d = 0, once σ = 1);
    VD_PROJECT: the component of ẋ_d against Γẋ is removed (scaled by σ).
    """
    return as_array(_admissible(vd, f_gyro, weight, rule))


@jit(inline="always")
def _admissible(vd, f_gyro, weight, rule):
    """:func:`admissible_desired_velocity` as a 3-tuple."""
    if weight <= 0.0:
        return (vd[0], vd[1], vd[2])
    sig = engagement(weight)
    if rule == VD_BRAKE:
        return scale(vd, 1.0 - sig)
    d = dot(vd, f_gyro)
    g2 = dot(f_gyro, f_gyro)
    if d < 0.0 and g2 > 0.0:
        return axpy(vd, -sig * d / g2, f_gyro)
    return (vd[0], vd[1], vd[2])


APPROACH_PASSES = 16   # projection passes of approach_free_velocity over several obstacles


@jit(inline="always")
def approach_free_velocity(vd, normals, dists, visible, count, detection_range, distance_band):
    """ẋ_d without its parts towards the static obstacles in range (safe profile, references). 3-tuple, m/s.

    For each visible obstacle k in range (unit normal n_k, vehicle → obstacle, distance d_k,
    ω_k = S((R − d_k)/(b R)) > 0, the activation's distance factor, independent of the heading
    so that it holds at rest) the result x obeys n_kᵀx ≤ (1 − ω_k) max(0, n_kᵀẋ_d): well within
    range nothing of it points towards obstacle k. x is the projection of ẋ_d onto each of
    these half-spaces in turn, repeated until every bound holds (to 1e-12 relative) or
    APPROACH_PASSES passes: with one obstacle the first pass is exact, ẋ_d − ω max(0, nᵀẋ_d) n;
    with several the cyclic projections converge because every half-space contains 0 (a single
    pass could put back an approach towards an obstacle already treated). Why: condition (12)
    only constrains ẋ_d against Γẋ, which vanishes with the speed; a vehicle stopped in front
    of an obstacle was told by the reference to fly into it at the reference's speed, on top of
    the bounded goal pull, and reached 1.5 m/s from 0.3 m (a pop-up scene of the 10,000-scene
    campaign, −4.7 cm). With the approach parts removed the speed towards an obstacle in range
    comes from the bounded goal terms (docs/paper-notes.md, "Reference tracking", which also
    says what is not guarded). Apply before :func:`admissible_desired_velocity`. C⁰ where the
    reference is tangent to an obstacle (the max).
    """
    x0, x1, x2 = vd[0], vd[1], vd[2]
    scale = 1e-12 * (1.0 + abs(vd[0]) + abs(vd[1]) + abs(vd[2]))
    for _ in range(APPROACH_PASSES):
        worst = 0.0
        for k in range(count):
            if not visible[k]:
                continue
            om = distance_weight(dists[k], detection_range, distance_band)
            if om <= 0.0:
                continue
            n = normals[k]
            c = (1.0 - om) * max(0.0, n[0] * vd[0] + n[1] * vd[1] + n[2] * vd[2])
            e = n[0] * x0 + n[1] * x1 + n[2] * x2 - c
            if e > 0.0:
                x0 -= e * n[0]
                x1 -= e * n[1]
                x2 -= e * n[2]
                if e > worst:
                    worst = e
        if worst <= scale:
            break
    return (x0, x1, x2)


def gyroscopic_force(velocity, normal, distance, k_g, v_max) -> np.ndarray:
    """Γ(s)ẋ of eqs. (7)–(8) with the paper's activation: on when moving towards the obstacle.

    Parameters
    ----------
    velocity : array (3,), m/s — the vehicle's velocity ẋ.
    normal : array (3,) — direction from the vehicle towards the obstacle (normalised here).
    distance : float, m — distance d to the obstacle (≤ 1 mm is treated as 1 mm).
    k_g : float — avoidance gain (> 0). v_max : float, m/s — speed scale (> 0).

    Returns
    -------
    array (3,), N — zero when ẋ = 0 or nᵀẋ ≤ 0 (|β| ≥ π/2); otherwise perpendicular to ẋ
    with magnitude k_g v_max ‖ẋ‖ / max(d, 1 mm). Head-on: see the module docstring.
    Detection range is not applied here; the simulator applies it before calling.
    """
    try:
        v = np.asarray(velocity, dtype=float).reshape(3)
        n = np.asarray(normal, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise ValueError("gyroscopic_force: velocity and normal must be arrays of 3 numbers") from None
    for name, a in (("velocity", v), ("normal", n)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"gyroscopic_force: {name} must be finite, got {a.tolist()}")
    for name, x in (("distance", distance), ("k_g", k_g), ("v_max", v_max)):
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) or not math.isfinite(x):
            raise ValueError(f"gyroscopic_force: {name} must be a finite number, got {x!r}")
    for name, x in (("k_g", k_g), ("v_max", v_max)):
        if not x > 0:
            raise ValueError(f"gyroscopic_force: {name} must be > 0, got {x!r}")
    scale_n = float(np.max(np.abs(n)))     # normalise without overflow (|n| up to 1.8e308) or underflow
    if scale_n == 0.0:
        raise ValueError("gyroscopic_force: normal must be non-zero")
    n = n / scale_n
    n = n / float(np.linalg.norm(n))
    speed = float(np.linalg.norm(v))
    cosb = float(n @ v) / speed if speed > 0.0 else 0.0
    weight = activation_weight(ACTIVATION_ON_OFF, float(distance), cosb, math.inf, 0.0, 1.0)
    return gyroscopic_term(v, n, float(distance), float(k_g), float(v_max), weight)
