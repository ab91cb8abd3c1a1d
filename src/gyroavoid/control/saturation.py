"""Bounded virtual inputs for Algorithm 2, so the backstepping chain stays inside the rotor envelope.

Algorithm 2 asks for whatever thrust and torque the chain needs; with bounded rotor speeds
the mixer then gives less (:mod:`gyroavoid.dynamics.rotor_mixer`), the dynamic-extension
state u keeps integrating ü as if it had been given (wind-up), and the Lyapunov argument of
eqs. (21)–(28) no longer holds. Three pieces keep the chain's commands reachable:

1. **A bounded desired force** (line 1). The goal terms of eq. (19) are replaced by smooth
   radial limiters, φ_F(y) = y / √(1 + ‖y‖²/F²) (C^∞, ‖φ_F(y)‖ < F, φ_F(y) ≈ y for ‖y‖ ≪ F):

       f_d = m ẍ_d − φ_{F_x}(k_x Δx) − φ_{F_v}(k_v Δẋ) − f_ext + Γ(s)ẋ.

   So ‖f_d + f_ext‖ < m‖ẍ_d‖ + F_x + F_v + F_g (F_g = ``gyro_force_limit`` bounds Γẋ). The
   avoidance term keeps its full (bounded) share and is never scaled down by the goal terms.
   The proof survives: φ_{F_x}(k_x Δx) is the gradient of the radial potential
   P(Δx) = (F_x²/k_x)(√(1 + k_x²‖Δx‖²/F_x²) − 1) (:func:`limited_spring_potential`), so with
   V₀ = P(Δx) + ½m‖Δẋ‖² in place of eq. (17), V̇₀ = −Δẋᵀφ_{F_v}(k_vΔẋ) + Δẋᵀη − ẋ_dᵀΓẋ,
   the same structure as eq. (20) with −k_v‖Δẋ‖² replaced by −k_v‖Δẋ‖²/√(1 + k_v²‖Δẋ‖²/F_v²)
   (still negative definite in Δẋ); V₁, V₂ and eqs. (22)–(32) are unchanged, as they only use
   f_d through η = Reu − f_d and its derivatives. With gravity g and F_x + F_v + F_g + m‖ẍ_d‖
   < m g, f_d always points upwards: the steady-state thrust u = ‖f_d‖ stays in
   [m g − F_sum, m g + F_sum] and the tilt below asin(F_sum/(m g)).
2. **An anti-windup clamp** of the dynamic extension (after lines 12–13): u is kept in the
   thrust envelope [u_lo, u_hi] of :func:`thrust_envelope` and u̇ is zeroed when it points out
   of it (:func:`clamp_thrust_state`), so the internal u is the thrust the rotors really give
   and line 10 (ω̇ = e × d/u) divides by the applied thrust.
3. **A reserve for torques**: the envelope leaves a thrust margin τ_r / l at each end, so at
   any thrust inside it the prioritised mixer still gives every roll/pitch torque with
   |τ_x| + |τ_y| ≤ τ_r exactly (yaw comes last).

:func:`bounded_goal_force` returns the bounded goal force and its first two time
derivatives (for Algorithm 2's exact-derivative mode); in finite-difference mode only the
value is needed. What the lead changes in Algorithm 2 is listed in docs/control-bounds.md.
"""
from __future__ import annotations

import math

from .._jit import jit

__all__ = ["thrust_envelope", "smooth_limit", "limited_spring_potential", "bounded_goal_force",
           "clamp_thrust_state"]


@jit(inline="always")
def thrust_envelope(k_t, arm, speed_min, speed_max, torque_reserve):
    """(u_lo, u_hi) N: the total thrust range of four rotors that leaves room for roll/pitch torque.

    k_t N/(rad/s)²; arm l (m); speed_min, speed_max rad/s; torque_reserve τ_r (N m, ≥ 0): at
    any thrust u in [u_lo, u_hi] the prioritised mixer produces every roll/pitch torque with
    |τ_x| + |τ_y| ≤ τ_r exactly (the mixer's ρ-conditions (A − 4L) ≥ |X| + |Y| and
    (4H − A) ≥ |X| + |Y| need a thrust margin τ_r / l at each end). If the reserve does not
    fit, both ends are the middle of the range.
    """
    lo = 4.0 * k_t * speed_min * speed_min
    hi = 4.0 * k_t * speed_max * speed_max
    m = torque_reserve / arm
    if lo + m > hi - m:
        mid = 0.5 * (lo + hi)
        return mid, mid
    return lo + m, hi - m


@jit(inline="always")
def smooth_limit(f, fdot, fddot, f_max):
    """φ(f) = f / √(1 + ‖f‖²/F²) and its time derivatives along f(t): three 3-tuples.

    f, ḟ, f̈: 3-vectors (arrays or tuples) in any unit; f_max = F > 0 in the same unit.
    ‖φ(f)‖ < F always; φ(f) = f (1 − ‖f‖²/(2F²) + …) for small f. C^∞, never NaN for finite
    inputs (F = +inf gives the identity).
    """
    ff = f[0] * f[0] + f[1] * f[1] + f[2] * f[2]
    fd = f[0] * fdot[0] + f[1] * fdot[1] + f[2] * fdot[2]
    dd = fdot[0] * fdot[0] + fdot[1] * fdot[1] + fdot[2] * fdot[2] + \
        f[0] * fddot[0] + f[1] * fddot[1] + f[2] * fddot[2]
    inv = 1.0 / (f_max * f_max)
    a = 1.0 + ff * inv
    s = 1.0 / math.sqrt(a)                  # (1 + r)^(-1/2)
    rd = 2.0 * fd * inv                     # ṙ
    rdd = 2.0 * dd * inv                    # r̈
    s3 = s / a                              # (1 + r)^(-3/2)
    sd = -0.5 * s3 * rd
    sdd = 0.75 * (s3 / a) * rd * rd - 0.5 * s3 * rdd
    g = (s * f[0], s * f[1], s * f[2])
    gd = (sd * f[0] + s * fdot[0], sd * f[1] + s * fdot[1], sd * f[2] + s * fdot[2])
    gdd = (sdd * f[0] + 2.0 * sd * fdot[0] + s * fddot[0],
           sdd * f[1] + 2.0 * sd * fdot[1] + s * fddot[1],
           sdd * f[2] + 2.0 * sd * fdot[2] + s * fddot[2])
    return g, gd, gdd


@jit(inline="always")
def limited_spring_potential(k_x, dx, f_max):
    """P(Δx) = (F²/k_x)(√(1 + k_x²‖Δx‖²/F²) − 1), J: the potential whose gradient is φ_F(k_x Δx).

    Replaces ½ k_x ‖Δx‖² in the Lyapunov functions (eqs. 9, 17) when the spring is bounded;
    equals it for small errors and grows like F ‖Δx‖ for large ones.
    """
    r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]
    q = k_x * k_x * r2 / (f_max * f_max)
    # √(1 + q) − 1 written without cancellation for small q
    return (f_max * f_max / k_x) * q / (math.sqrt(1.0 + q) + 1.0)


@jit(inline="always")
def bounded_goal_force(mass, k_x, k_v, f_max_x, f_max_v, dx, dv, dacc, djerk, ad, jd, sd):
    """Goal part of the bounded desired force, m ẍ_d − φ_{F_x}(k_x Δx) − φ_{F_v}(k_v Δẋ), N.

    mass kg; k_x N/m, k_v N s/m; f_max_x = F_x, f_max_v = F_v (N, > 0; +inf: the paper's linear
    law); dx, dv, dacc, djerk: Δx and its first three derivatives (m, m/s, m/s², m/s³; Δẍ
    enters ḟ and f̈, Δx⃛ only f̈: zeros are fine when only the value is used); ad, jd, sd:
    ẍ_d, x⃛_d, x⁗_d (the feed-forward m ẍ_d and its derivatives). Returns (f, ḟ, f̈) as
    3-tuples; the full f_d of Algorithm 2, line 1, is f − f_ext + Γẋ.
    """
    px, pxd, pxdd = smooth_limit((k_x * dx[0], k_x * dx[1], k_x * dx[2]),
                                 (k_x * dv[0], k_x * dv[1], k_x * dv[2]),
                                 (k_x * dacc[0], k_x * dacc[1], k_x * dacc[2]), f_max_x)
    pv, pvd, pvdd = smooth_limit((k_v * dv[0], k_v * dv[1], k_v * dv[2]),
                                 (k_v * dacc[0], k_v * dacc[1], k_v * dacc[2]),
                                 (k_v * djerk[0], k_v * djerk[1], k_v * djerk[2]), f_max_v)
    f = (mass * ad[0] - px[0] - pv[0], mass * ad[1] - px[1] - pv[1], mass * ad[2] - px[2] - pv[2])
    fd = (mass * jd[0] - pxd[0] - pvd[0], mass * jd[1] - pxd[1] - pvd[1], mass * jd[2] - pxd[2] - pvd[2])
    fdd = (mass * sd[0] - pxdd[0] - pvdd[0], mass * sd[1] - pxdd[1] - pvdd[1],
           mass * sd[2] - pxdd[2] - pvdd[2])
    return f, fd, fdd


@jit(inline="always")
def clamp_thrust_state(u, udot, u_lo, u_hi):
    """Anti-windup of Algorithm 2's dynamic extension: returns (u, u̇, clamped).

    u N, u̇ N/s, after lines 12–13; [u_lo, u_hi] from :func:`thrust_envelope` (u_lo ≥ the
    controller's u_floor > 0). Outside the envelope u is put on its edge and a u̇ pointing
    further out is zeroed, so the integrator does not wind up while the rotors cannot follow.
    A NaN u is put on u_lo with u̇ = 0.
    """
    if not (u >= u_lo):
        return u_lo, (udot if udot > 0.0 else 0.0), True
    if u > u_hi:
        return u_hi, (udot if udot < 0.0 else 0.0), True
    if not math.isfinite(udot):
        return u, 0.0, True
    return u, udot, False
