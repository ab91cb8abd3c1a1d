"""Algorithm 1: stabilisation of a fully actuated rigid body with gyroscopic avoidance (§IV).

    1  f_d = m ẍ_d − k_x Δx − k_v Δẋ − f_ext + Γ(s)ẋ          (eq. 6, eq. 19's feedforward)
    2  τ_d = attitude law (14)
    3  u   = B⁺ [τ_d; Rᵀ f_d]                                   (eq. 13)

Departures from the printed algorithm, each for a reason:
- line 1 uses −k_v Δẋ (eq. 6); Algorithm 1 prints +k_v, which destabilises (NOTES.md 1).
- ẋ_d (and ẍ_d) obey condition (12) through :func:`admissible_desired_velocity`; the
  default rule brakes (ẋ_d = 0) while avoidance is active, as §III suggests.
- line 3 rotates f_d into the body frame with the *current* attitude R, not R_d as
  printed: the thrusters act in the body frame, so only Rᵀ makes the applied force equal
  f_d, which the no-work argument of eqs. (10)–(11) needs while the attitude converges.
- B⁺ is the Moore–Penrose inverse Bᵀ(BBᵀ)⁻¹ (see :mod:`gyroavoid.dynamics.actuators`).
"""
from __future__ import annotations

from .._jit import jit
from ..dynamics.actuators import allocate_pinv
from ..geometry.vec3 import as_array, matTvec
from .attitude import _attitude
from .gyroscopic import VD_BRAKE, _admissible, engagement

__all__ = ["desired_force", "algorithm1"]


@jit(inline="always")
def _desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule):
    """Eq. (6)/(19) as a 3-tuple, with ẋ_d made admissible for condition (12)."""
    vd_eff = _admissible(vd, f_gyro, weight, vd_rule)
    ff = mass * (1.0 - engagement(weight)) if vd_rule == VD_BRAKE else mass
    return (ff * ad[0] - k_x * (x[0] - xd[0]) - k_v * (v[0] - vd_eff[0]) - f_ext[0] + f_gyro[0],
            ff * ad[1] - k_x * (x[1] - xd[1]) - k_v * (v[1] - vd_eff[1]) - f_ext[1] + f_gyro[1],
            ff * ad[2] - k_x * (x[2] - xd[2]) - k_v * (v[2] - vd_eff[2]) - f_ext[2] + f_gyro[2])


@jit
def desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule):
    """Eq. (6)/(19): f_d (3,) N, world frame, with ẋ_d made admissible for (12)."""
    return as_array(_desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule))


@jit
def algorithm1(mass, J, k_x, k_v, K_R, K_w, vd_rule, B_pinv, n_act,
               x, v, R, w, xd, vd, ad, Rd, wd, dwd, f_ext, f_gyro, weight, u):
    """Algorithm 1. Writes thruster commands into ``u`` (n_act,); returns (f_d, τ_d) as (3,) arrays.

    mass kg; J (3,) kg m²; gains k_x N/m, k_v N s/m, K_R (3,) N m, K_w (3,) N m s; vd_rule
    VD_*; B_pinv (c, 6) with c ≥ n_act; state x, v (3,), R (3, 3), w (3,) body; goal xd, vd,
    ad (3,), Rd (3, 3), wd, dwd (3,) body; f_ext, f_gyro (3,) N world; weight in [0, 1].
    """
    f_d = _desired_force(mass, k_x, k_v, x, v, xd, vd, ad, f_ext, f_gyro, weight, vd_rule)  # line 1
    tau_d = _attitude(K_R, K_w, J, R, w, Rd, wd, dwd)                                       # line 2
    f_body = matTvec(R, f_d)                                                                # line 3
    allocate_pinv(B_pinv, n_act, tau_d, f_body, u)
    return as_array(f_d), as_array(tau_d)
