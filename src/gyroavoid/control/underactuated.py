"""Algorithm 2: backstepping position control of an under-actuated rigid body (§V, Appendix).

One thrust u along the body axis e and three torques. With the errata of NOTES.md:

    1  f_d  = m ẍ_d − k_x Δx − k_v Δẋ − f_ext + Γ(s)ẋ        (eq. 19, −k_v: erratum 1)
    2  ḟ_d ≈ (f_d − f_d,prev)/h ;  store f_d                     (line 3 means "store": erratum 2)
    4  η   = R e u − f_d                                         (eq. 21)
    5  c   = Rᵀ(−k_η η + ḟ_d − Δẋ)                               (eq. 25)
    6  ċ  ≈ (c − c_prev)/h ;  store c
    8  ζ   = ω × e u + e u̇ − c                                   (eq. 26)
    9  d   = −k_ζ ζ − Rᵀη − ω × e u̇ + ċ                          (eq. 30 corrected: erratum 3)
   10  τ   = J(e × d / u) − Jω × ω − τ_ext                        (eq. 32)
   11  ü   = eᵀd                                                 (eq. 31)
  12-13 u̇ ← u̇ + h ü ;  u ← u + h u̇                               (dynamic extension)

Along the closed loop V₂ = ½k_x‖Δx‖² + ½m‖Δẋ‖² + ½‖η‖² + ½‖ζ‖² (eq. 26) satisfies
V̇₂ = −k_v‖Δẋ‖² − k_η‖η‖² − k_ζ‖ζ‖² − ẋ_dᵀΓẋ (eq. 28), up to the discretisation.

Two ways to get ḟ_d and ċ (``derivatives``):
- finite differences, as printed (lines 2 and 6);
- "exact": ḟ_d, f̈_d and ċ from the model (ẍ = (f_ext + R e u)/m, x⃛ from u̇ and ω), the
  reference's jerk and snap, and ċ = −ω × c + Rᵀ(−k_η η̇ + f̈_d − Δẍ); only the gyroscopic
  term Γẋ, whose derivative needs the obstacle's curvature, is still differenced.
  (For the orbital f_ext its second derivative is neglected: it is O(ω_c²) ≈ 1e-6 s⁻².)

Departures: the yaw rate about e, which Algorithm 2 leaves free, is damped by
ω̇ₑ = −k_yaw (eᵀω) (a component along e does not enter ω̇ × e, so the proof is untouched);
u is kept ≥ u_floor > 0 before dividing by it (line 10), and the clamp is reported.
The controller memory lives in ``cst`` (see the CS_* indices) and is initialised on the
first call consistently with the current state: u = eᵀRᵀf_d, u̇ = 0, ḟ_d = ċ = 0; at an
exact hover this returns exactly the hover thrust and zero torque.
"""
from __future__ import annotations

import numpy as np

from .._jit import jit
from ..geometry.so3 import cross3, matTvec3, matvec3

__all__ = ["CS_FD", "CS_C", "CS_U", "CS_UDOT", "CS_INIT", "CS_G", "CS_GDOT", "algorithm2",
           "DERIV_FINITE_DIFFERENCE", "DERIV_EXACT"]

# Layout of the controller memory cst (16 floats)
CS_FD = 0     # previous f_d (3)
CS_C = 3      # previous c (3)
CS_U = 6      # thrust u, N
CS_UDOT = 7   # u̇, N/s
CS_INIT = 8   # 1 once initialised
CS_G = 9      # previous Γẋ (3), exact mode
CS_GDOT = 12  # previous d(Γẋ)/dt (3), exact mode
CS_FLAG = 15  # 1 when the last call clamped u to u_floor

DERIV_FINITE_DIFFERENCE = 0
DERIV_EXACT = 1


@jit
def algorithm2(mass, J, e, k_x, k_v, k_eta, k_zeta, k_yaw, u_floor, derivatives, h,
               x, v, R, w, xd, vd, ad, jd, sd, f_ext, f_ext_dot, f_gyro, cst):
    """One call of Algorithm 2. Updates ``cst``; returns (u (N), τ (3,) N m, V₂).

    mass kg; J (3,) kg m²; e (3,) unit thrust axis, body; gains k_x N/m, k_v N s/m,
    k_eta 1/s, k_zeta 1/s, k_yaw 1/s; u_floor N; derivatives DERIV_*; h s (controller
    period); state x, v (3,), R (3, 3), w (3,) body; reference x_d, ẋ_d, ẍ_d, x⃛_d, x⁗_d
    (3,); f_ext, ḟ_ext, f_gyro = Γẋ (3,) N world; cst (16,) controller memory.
    """
    # line 1: desired force (eq. 19)
    dx = x - xd
    dv = v - vd
    f_d = mass * ad - k_x * dx - k_v * dv - f_ext + f_gyro
    Re = matvec3(R, e)
    if cst[CS_INIT] == 0.0:
        u0 = Re[0] * f_d[0] + Re[1] * f_d[1] + Re[2] * f_d[2]
        cst[CS_U] = max(u0, u_floor)
        cst[CS_UDOT] = 0.0
        for i in range(3):
            cst[CS_FD + i] = f_d[i]
            cst[CS_G + i] = f_gyro[i]
            cst[CS_GDOT + i] = 0.0
    u = cst[CS_U]
    udot = cst[CS_UDOT]
    eta = Re * u - f_d                                   # line 4 (eq. 21)
    if derivatives == DERIV_EXACT:
        acc = (f_ext + Re * u) / mass                    # ẍ from eq. (3)
        wxe = cross3(w, e)
        Rdot_e = matvec3(R, wxe)                         # d/dt (R e) = R (ω × e)
        jerk = (f_ext_dot + Rdot_e * u + Re * udot) / mass
        dacc = acc - ad
        djerk = jerk - jd
        if cst[CS_INIT] == 0.0:
            g_dot = np.zeros(3)
            g_ddot = np.zeros(3)
        else:
            g_dot = (f_gyro - cst[CS_G:CS_G + 3]) / h
            g_ddot = (g_dot - cst[CS_GDOT:CS_GDOT + 3]) / h
        fd_dot = mass * jd - k_x * dv - k_v * dacc - f_ext_dot + g_dot
        fd_ddot = mass * sd - k_x * dacc - k_v * djerk + g_ddot
        eta_dot = Rdot_e * u + Re * udot - fd_dot
        c = matTvec3(R, -k_eta * eta + fd_dot - dv)      # eq. (25)
        c_dot = -cross3(w, c) + matTvec3(R, -k_eta * eta_dot + fd_ddot - dacc)
        for i in range(3):
            cst[CS_G + i] = f_gyro[i]
            cst[CS_GDOT + i] = g_dot[i]
    else:
        if cst[CS_INIT] == 0.0:
            fd_dot = np.zeros(3)
        else:
            fd_dot = (f_d - cst[CS_FD:CS_FD + 3]) / h     # line 2
        c = matTvec3(R, -k_eta * eta + fd_dot - dv)      # line 5 (eq. 25)
        if cst[CS_INIT] == 0.0:
            c_dot = np.zeros(3)
        else:
            c_dot = (c - cst[CS_C:CS_C + 3]) / h         # line 6
    for i in range(3):
        cst[CS_FD + i] = f_d[i]                          # line 3: store f_d
        cst[CS_C + i] = c[i]                             # line 7: store c
    cst[CS_INIT] = 1.0
    # line 8: ζ = ω × e u + e u̇ − c
    wxe = cross3(w, e)
    zeta = wxe * u + e * udot - c
    # line 9 (eq. 30 with erratum 3)
    d = -k_zeta * zeta - matTvec3(R, eta) - wxe * udot + c_dot
    # line 10 (eq. 32): τ = J(e × d / u) − Jω × ω − τ_ext, with yaw-rate damping
    u_div = max(u, u_floor)
    cst[CS_FLAG] = 1.0 if u < u_floor else 0.0
    wdot = cross3(e, d) / u_div
    we = w[0] * e[0] + w[1] * e[1] + w[2] * e[2]
    wdot -= k_yaw * we * e
    Jw = J * w
    tau = J * wdot - cross3(Jw, w)
    # line 11–13: ü = eᵀd, then the discrete dynamic extension
    uddot = e[0] * d[0] + e[1] * d[1] + e[2] * d[2]
    udot = udot + h * uddot
    u = u + h * udot
    cst[CS_UDOT] = udot
    cst[CS_U] = u
    # V₂ (eq. 26), evaluated before the update
    V2 = 0.0
    for i in range(3):
        V2 += 0.5 * k_x * dx[i] ** 2 + 0.5 * mass * dv[i] ** 2 + 0.5 * eta[i] ** 2 + 0.5 * zeta[i] ** 2
    return u, tau, V2
