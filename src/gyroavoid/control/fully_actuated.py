"""Algorithm 1: stabilisation of a fully actuated rigid body with gyroscopic avoidance (§IV).

    1  f_d = m ẍ_d − k_x Δx − k_v Δẋ − f_ext + Γ(s)ẋ          (eq. 6, eq. 19's feedforward)
    2  τ_d = attitude law (14)
    3  u   = B⁺ [τ_d; Rᵀ f_d]                                   (eq. 13)

Control bounds (docs/control-bounds.md §1): line 1 may bound its goal terms,
m ẍ_d − φ_{F_x}(k_x Δx) − φ_{F_v}(k_v Δẋ) (control/saturation.py; F = +inf: the linear law),
and line 3 may allocate within thrust bounds u_lo ≤ u ≤ u_hi instead of B⁺: the box-constrained
least-squares allocation of dynamics/bounded_allocation.py, exact whenever the wrench is
reachable, otherwise the weighted-error minimiser (weights favour the force, which carries Γẋ).

Departures from the printed algorithm, each for a reason:
- line 1 uses −k_v Δẋ (eq. 6); Algorithm 1 prints +k_v, which destabilises (docs/paper-notes.md, erratum 1).
- ẋ_d (and ẍ_d) obey condition (12) through :func:`admissible_desired_velocity`; the
  default rule brakes (ẋ_d = 0) while avoidance is active, as §III suggests.
- line 3 rotates f_d into the body frame with the *current* attitude R, not R_d as
  printed: the thrusters act in the body frame, so only Rᵀ makes the applied force equal
  f_d, which the no-work argument of eqs. (10)–(11) needs while the attitude converges.
- B⁺ is the Moore–Penrose inverse Bᵀ(BBᵀ)⁻¹ (see :mod:`gyroavoid.dynamics.actuators`).
"""
from __future__ import annotations

import math

from .._jit import hot, jit
from ..dynamics.actuators import allocate_pinv
from ..dynamics.bounded_allocation import allocate_bounded_ws
from ..geometry.vec3 import ZERO3, as_array, matTvec
from .attitude import _attitude
from .gyroscopic import VD_BRAKE, _admissible, engagement
from .saturation import bounded_goal_force

__all__ = ["desired_force", "algorithm1"]


@jit(inline="always")
def _desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule, F_x, F_v):
    """Eq. (6)/(19) as a 3-tuple, with ẋ_d made admissible for condition (12) and the goal
    terms bounded by F_x, F_v (N; +inf: the paper's linear terms)."""
    vd_eff = _admissible(vd, f_gyro, weight, vd_rule)
    ff = mass * (1.0 - engagement(weight)) if vd_rule == VD_BRAKE else mass
    dx = (x[0] - xd[0], x[1] - xd[1], x[2] - xd[2])
    dv = (v[0] - vd_eff[0], v[1] - vd_eff[1], v[2] - vd_eff[2])
    f, _, _ = bounded_goal_force(ff, k_x, k_v, F_x, F_v, dx, dv, ZERO3, ZERO3, ad, ZERO3, ZERO3)
    return (f[0] - f_ext[0] + f_gyro[0], f[1] - f_ext[1] + f_gyro[1], f[2] - f_ext[2] + f_gyro[2])


@jit
def desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule, F_x=math.inf, F_v=math.inf):
    """Eq. (6)/(19): f_d (3,) N, world frame, with ẋ_d made admissible for (12)."""
    return as_array(_desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule, F_x, F_v))


@hot
def algorithm1(mass, J, k_x, k_v, K_R, K_w, vd_rule, B_pinv, n_act,
               x, v, R, w, xd, vd, ad, Rd, wd, dwd, f_ext, f_gyro, weight, u,
               F_x, F_v, bounded, B, u_lo, u_hi, alloc_w, work):
    """Algorithm 1. Writes thruster commands into ``u`` (n_act,); returns (f_d, τ_d, err, n_bound).

    mass kg; J (3,) kg m²; gains k_x N/m, k_v N s/m, K_R (3,) N m, K_w (3,) N m s; vd_rule
    VD_*; B_pinv (c, 6) with c ≥ n_act; state x, v (3,), R (3, 3), w (3,) body; goal xd, vd,
    ad (3,), Rd (3, 3), wd, dwd (3,) body; f_ext, f_gyro (3,) N world; weight in [0, 1].
    Bounds: F_x, F_v (N, +inf: none) of line 1; ``bounded`` true: line 3 allocates within
    [u_lo, u_hi] (c,) N with wrench weights alloc_w (6,), B (6, c), ``u`` holding the previous
    thrusts as a warm start and ``work`` ≥ ALLOC_WORK_SIZE floats. f_d (world, N) and τ_d
    (N m) are 3-tuples; err: weighted wrench error ‖W(B u − [τ_d; Rᵀf_d])‖ (0 with B⁺ of
    full-rank B); n_bound: thrusters held at a bound that the wrench pushes against.
    """
    f_d = _desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule, F_x, F_v)  # line 1
    tau_d = _attitude(K_R, K_w, J, R, w, Rd, wd, dwd)                                                   # line 2
    f_body = matTvec(R, f_d)                                                                            # line 3
    if bounded:
        wrench = (tau_d[0], tau_d[1], tau_d[2], f_body[0], f_body[1], f_body[2])
        err, n_bound = allocate_bounded_ws(B, n_act, wrench, u_lo, u_hi, alloc_w, u, True, work)
        return f_d, tau_d, err, n_bound
    allocate_pinv(B_pinv, n_act, tau_d, f_body, u)
    return f_d, tau_d, 0.0, 0
