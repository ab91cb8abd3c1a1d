"""Attitude tracking law (14), following Lee, Leok & McClamroch (2010).

    τ_d = −(skew(K_R ΔR))ˇ − K_ω(ω − ΔRᵀω_d) + ω × J(ΔRᵀω_d) + J(ΔRᵀω̇_d),

with ΔR = R_dᵀR and skew(A) = A − Aᵀ (no factor ½: K_R acts twice as strongly as in Lee's
e_R = ½(ΔR − ΔRᵀ)ˇ). K_R and K_ω are diagonal here (3 gains each).
"""
from __future__ import annotations

import numpy as np

from .._jit import jit
from ..geometry.so3 import cross3, matTvec3

__all__ = ["attitude_torque"]


@jit
def attitude_torque(K_R, K_w, J, R, w, Rd, wd, dwd):
    """Eq. (14). K_R, K_w, J: (3,) diagonals; R, Rd: (3, 3); w, wd, dwd: (3,) body frame.

    Returns τ_d (3,), N m, body frame.
    """
    dR = Rd.T @ R
    # (skew(K_R ΔR))ˇ with skew(A) = A − Aᵀ
    e = np.empty(3)
    e[0] = K_R[2] * dR[2, 1] - K_R[1] * dR[1, 2]
    e[1] = K_R[0] * dR[0, 2] - K_R[2] * dR[2, 0]
    e[2] = K_R[1] * dR[1, 0] - K_R[0] * dR[0, 1]
    wr = matTvec3(dR, wd)
    ar = matTvec3(dR, dwd)
    Jwr = np.empty(3)
    for i in range(3):
        Jwr[i] = J[i] * wr[i]
    g = cross3(w, Jwr)
    tau = np.empty(3)
    for i in range(3):
        tau[i] = -e[i] - K_w[i] * (w[i] - wr[i]) + g[i] + J[i] * ar[i]
    return tau
