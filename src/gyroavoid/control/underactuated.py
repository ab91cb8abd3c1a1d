"""Algorithm 2: backstepping position control of an under-actuated rigid body (§V, Appendix).

One thrust u along the body axis e and three torques. With the errata of docs/paper-notes.md:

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

Control bounds (docs/control-bounds.md §2.2, control/saturation.py): line 1 may use the
bounded goal force m ẍ_d − φ_{F_x}(k_x Δx) − φ_{F_v}(k_v Δẋ) (F = +inf: the linear law above;
V₂ then uses the potential P(Δx) of the bounded spring), and after lines 12–13 u is kept in the
thrust envelope [u_lo, u_hi] with a u̇ pointing out of it zeroed (anti-windup; u_lo ≥ u_floor).

Departures: the yaw rate about e, which Algorithm 2 leaves free, is damped by
ω̇ₑ = −k_yaw (eᵀω) (a component along e does not enter ω̇ × e, so the proof is untouched);
u is kept ≥ u_floor > 0 before dividing by it (line 10), and the clamp is reported.
The controller memory lives in ``cst`` (see the CS_* indices) and is initialised on the
first call consistently with the current state: u = eᵀRᵀf_d, u̇ = 0, ḟ_d = ċ = 0; at an
exact hover this returns exactly the hover thrust and zero torque.
"""
from __future__ import annotations

import math

from .._jit import hot
from ..geometry.vec3 import ZERO3, add, axpy, cross, dot, lin2, matTvec, matvec, mul, scale, sub
from .saturation import bounded_goal_force, clamp_thrust_state, limited_spring_potential

__all__ = ["CS_FD", "CS_C", "CS_U", "CS_UDOT", "CS_INIT", "CS_G", "CS_GDOT", "CS_FLAG", "CS_CLAMPED", "algorithm2",
           "DERIV_FINITE_DIFFERENCE", "DERIV_EXACT"]

# Layout of the controller memory cst (slots 0–15 and 17; 16 is the CBF baseline's)
CS_FD = 0     # previous f_d (3)
CS_C = 3      # previous c (3)
CS_U = 6      # thrust u, N
CS_UDOT = 7   # u̇, N/s
CS_INIT = 8   # 1 once initialised
CS_G = 9      # previous Γẋ (3), exact mode
CS_GDOT = 12  # previous d(Γẋ)/dt (3), exact mode
CS_FLAG = 15  # 1 when the last call clamped u to u_floor
CS_CLAMPED = 17  # 1 when the last call kept u in the thrust envelope (anti-windup acted)

DERIV_FINITE_DIFFERENCE = 0
DERIV_EXACT = 1


@hot
def algorithm2(mass, J, e, k_x, k_v, k_eta, k_zeta, k_yaw, u_floor, derivatives, h,
               x, v, R, w, xd, vd, ad, jd, sd, f_ext, f_ext_dot, f_gyro, cst,
               F_x=math.inf, F_v=math.inf, u_lo=-math.inf, u_hi=math.inf, coupling=1.0):
    """One call of Algorithm 2. Updates ``cst``; returns (u (N), τ (3-tuple) N m, V₂).

    mass kg; J (3,) kg m²; e (3,) unit thrust axis, body; gains k_x N/m, k_v N s/m,
    k_eta 1/s, k_zeta 1/s, k_yaw 1/s; u_floor N; derivatives DERIV_*; h s (controller
    period); state x, v (3,), R (3, 3), w (3,) body; reference x_d, ẋ_d, ẍ_d, x⃛_d, x⁗_d
    (3,); f_ext, ḟ_ext, f_gyro = Γẋ (3,) N world; cst (≥ 18,) controller memory.
    Bounds (N; defaults: none, the paper): F_x, F_v of the bounded goal force (+inf: linear);
    [u_lo, u_hi] the thrust envelope of the anti-windup clamp. coupling k_c (kg/s², default 1:
    the paper) weights the backstepping errors in V₂ (see below).

    Coupling: with V₂ = ½k_x‖Δx‖² + ½m‖Δẋ‖² + (‖η‖² + ‖ζ‖²)/(2k_c) the cross term Δẋᵀη of
    V̇₂ is cancelled by c = Rᵀ(−k_η η + ḟ_d − k_c Δẋ) (line 5) and line 9 is unchanged, so
    eq. (28) holds as printed (k_c = 1 is the paper's unweighted V₂). The term k_c Δẋ (N/s) is
    mass-independent: in steady flight it leaves η = −k_c Δẋ/k_η, a force error that for a
    30 g vehicle at 1 m/s is as large as its whole goal force; vehicles.quadrotor sets
    k_c = 2 m s⁻² (1 for the paper's 0.5 kg) so the error is the same fraction of m at any mass.
    """
    first = cst[CS_INIT] == 0.0
    # line 1: desired force (eq. 19), goal part bounded by F_x, F_v (control/saturation.py)
    dx = sub(x, xd)
    dv = sub(v, vd)
    f_goal, _, _ = bounded_goal_force(mass, k_x, k_v, F_x, F_v, dx, dv, ZERO3, ZERO3, ad, jd, sd)
    f_d = add(sub(f_goal, f_ext), f_gyro)
    Re = matvec(R, e)
    if first:
        cst[CS_U] = min(max(dot(Re, f_d), u_floor, u_lo), u_hi)
        cst[CS_UDOT] = 0.0
        for i in range(3):
            cst[CS_FD + i] = f_d[i]
            cst[CS_G + i] = f_gyro[i]
            cst[CS_GDOT + i] = 0.0
    u = cst[CS_U]
    udot = cst[CS_UDOT]
    eta = sub(scale(Re, u), f_d)                                   # line 4 (eq. 21)
    wxe = cross(w, e)
    if derivatives == DERIV_EXACT:
        acc = scale(axpy(f_ext, u, Re), 1.0 / mass)                # ẍ from eq. (3)
        Rdot_e = matvec(R, wxe)                                    # d/dt (R e) = R (ω × e)
        jerk = scale(add(f_ext_dot, lin2(u, Rdot_e, udot, Re)), 1.0 / mass)
        dacc = sub(acc, ad)
        djerk = sub(jerk, jd)
        if first:
            g_dot = ZERO3
            g_ddot = ZERO3
        else:
            g_prev = (cst[CS_G], cst[CS_G + 1], cst[CS_G + 2])
            gdot_prev = (cst[CS_GDOT], cst[CS_GDOT + 1], cst[CS_GDOT + 2])
            g_dot = scale(sub(f_gyro, g_prev), 1.0 / h)
            g_ddot = scale(sub(g_dot, gdot_prev), 1.0 / h)
        # ḟ_d and f̈_d of eq. (19) along the model (ḟ_ext's derivative neglected, see above)
        _, fg_dot, fg_ddot = bounded_goal_force(mass, k_x, k_v, F_x, F_v, dx, dv, dacc, djerk, ad, jd, sd)
        fd_dot = add(sub(fg_dot, f_ext_dot), g_dot)
        fd_ddot = add(fg_ddot, g_ddot)
        eta_dot = sub(lin2(u, Rdot_e, udot, Re), fd_dot)
        c = matTvec(R, sub(lin2(-k_eta, eta, 1.0, fd_dot), scale(dv, coupling)))    # eq. (25)
        c_dot = sub(matTvec(R, sub(lin2(-k_eta, eta_dot, 1.0, fd_ddot), scale(dacc, coupling))), cross(w, c))
        for i in range(3):
            cst[CS_G + i] = f_gyro[i]
            cst[CS_GDOT + i] = g_dot[i]
    else:
        if first:
            fd_dot = ZERO3
        else:
            fd_dot = scale(sub(f_d, (cst[CS_FD], cst[CS_FD + 1], cst[CS_FD + 2])), 1.0 / h)   # line 2
        c = matTvec(R, sub(lin2(-k_eta, eta, 1.0, fd_dot), scale(dv, coupling)))    # line 5 (eq. 25)
        if first:
            c_dot = ZERO3
        else:
            c_dot = scale(sub(c, (cst[CS_C], cst[CS_C + 1], cst[CS_C + 2])), 1.0 / h)         # line 6
    for i in range(3):
        cst[CS_FD + i] = f_d[i]                                    # line 3: store f_d
        cst[CS_C + i] = c[i]                                       # line 7: store c
    cst[CS_INIT] = 1.0
    zeta = sub(lin2(u, wxe, udot, e), c)                           # line 8: ζ = ω × e u + e u̇ − c
    # line 9 (eq. 30 with erratum 3): d = −k_ζ ζ − Rᵀη − ω × e u̇ + ċ
    d = add(sub(scale(zeta, -k_zeta), add(matTvec(R, eta), scale(wxe, udot))), c_dot)
    # line 10 (eq. 32): τ = J(e × d / u) − Jω × ω − τ_ext, with yaw-rate damping along e
    u_div = max(u, u_floor)
    cst[CS_FLAG] = 1.0 if u < u_floor else 0.0
    wdot = axpy(scale(cross(e, d), 1.0 / u_div), -k_yaw * dot(w, e), e)
    tau = sub(mul(J, wdot), cross(mul(J, w), w))
    # lines 11–13: ü = eᵀd, then the discrete dynamic extension
    udot = udot + h * dot(e, d)
    u = u + h * udot
    # anti-windup: u stays in the thrust envelope the rotors can give (control/saturation.py)
    u, udot, clamped = clamp_thrust_state(u, udot, u_lo, u_hi)
    cst[CS_CLAMPED] = 1.0 if clamped else 0.0
    cst[CS_UDOT] = udot
    cst[CS_U] = u
    # V₂ (eq. 26), evaluated before the update; the bounded spring's potential when F_x < inf
    spring = 0.5 * k_x * dot(dx, dx) if F_x == math.inf else limited_spring_potential(k_x, dx, F_x)
    V2 = spring + 0.5 * (mass * dot(dv, dv) + (dot(eta, eta) + dot(zeta, zeta)) / coupling)
    return u, tau, V2
