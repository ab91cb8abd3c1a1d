"""Attitude tracking law (14), following Lee, Leok & McClamroch (2010).

    τ_d = −(skew(K_R ΔR))ˇ − K_ω(ω − ΔRᵀω_d) + ω × J(ΔRᵀω_d) + J(ΔRᵀω̇_d),

with ΔR = R_dᵀR and skew(A) = A − Aᵀ (no factor ½: K_R acts twice as strongly as in Lee's
e_R = ½(ΔR − ΔRᵀ)ˇ). K_R and K_ω are diagonal here (3 gains each).
"""
from __future__ import annotations

from .._jit import jit
from ..geometry.vec3 import as_array, cross, mul

__all__ = ["attitude_torque"]


@jit(inline="always")
def _attitude(K_R, K_w, J, R, w, Rd, wd, dwd):
    """Eq. (14) as a 3-tuple."""
    # ΔR = R_dᵀ R
    d00 = Rd[0, 0] * R[0, 0] + Rd[1, 0] * R[1, 0] + Rd[2, 0] * R[2, 0]
    d01 = Rd[0, 0] * R[0, 1] + Rd[1, 0] * R[1, 1] + Rd[2, 0] * R[2, 1]
    d02 = Rd[0, 0] * R[0, 2] + Rd[1, 0] * R[1, 2] + Rd[2, 0] * R[2, 2]
    d10 = Rd[0, 1] * R[0, 0] + Rd[1, 1] * R[1, 0] + Rd[2, 1] * R[2, 0]
    d11 = Rd[0, 1] * R[0, 1] + Rd[1, 1] * R[1, 1] + Rd[2, 1] * R[2, 1]
    d12 = Rd[0, 1] * R[0, 2] + Rd[1, 1] * R[1, 2] + Rd[2, 1] * R[2, 2]
    d20 = Rd[0, 2] * R[0, 0] + Rd[1, 2] * R[1, 0] + Rd[2, 2] * R[2, 0]
    d21 = Rd[0, 2] * R[0, 1] + Rd[1, 2] * R[1, 1] + Rd[2, 2] * R[2, 1]
    d22 = Rd[0, 2] * R[0, 2] + Rd[1, 2] * R[1, 2] + Rd[2, 2] * R[2, 2]
    # (skew(K_R ΔR))ˇ with skew(A) = A − Aᵀ
    e = (K_R[2] * d21 - K_R[1] * d12, K_R[0] * d02 - K_R[2] * d20, K_R[1] * d10 - K_R[0] * d01)
    # ΔRᵀ ω_d and ΔRᵀ ω̇_d
    wr = (d00 * wd[0] + d10 * wd[1] + d20 * wd[2], d01 * wd[0] + d11 * wd[1] + d21 * wd[2],
          d02 * wd[0] + d12 * wd[1] + d22 * wd[2])
    ar = (d00 * dwd[0] + d10 * dwd[1] + d20 * dwd[2], d01 * dwd[0] + d11 * dwd[1] + d21 * dwd[2],
          d02 * dwd[0] + d12 * dwd[1] + d22 * dwd[2])
    g = cross(w, mul(J, wr))
    Ja = mul(J, ar)
    return (-e[0] - K_w[0] * (w[0] - wr[0]) + g[0] + Ja[0],
            -e[1] - K_w[1] * (w[1] - wr[1]) + g[1] + Ja[1],
            -e[2] - K_w[2] * (w[2] - wr[2]) + g[2] + Ja[2])


@jit
def attitude_torque(K_R, K_w, J, R, w, Rd, wd, dwd):
    """Eq. (14). K_R, K_w, J: (3,) diagonals; R, Rd: (3, 3); w, wd, dwd: (3,) body frame.

    Returns τ_d (3,), N m, body frame.
    """
    return as_array(_attitude(K_R, K_w, J, R, w, Rd, wd, dwd))
