"""Prioritised rotor mixer for the quadrotor of §VI-B: rotor speeds inside [ω_min, ω_max], always.

Eqs. (15)–(16), rotors 1 and 3 on the body ±x axis, 2 and 4 on ±y, are linear in the squared
speeds s_i = ω_i²:

    u = k_t (s₁ + s₂ + s₃ + s₄),   τ_x = l k_t (s₄ − s₂),   τ_y = l k_t (s₃ − s₁),
    τ_z = k_m (s₁ − s₂ + s₃ − s₄).

With A = u/k_t, X = τ_x/(l k_t), Y = τ_y/(l k_t), Z = τ_z/k_m and p = (A + Z)/4,
q = (A − Z)/4 = A/2 − p, the inverse is

    s₁ = p − Y/2,  s₃ = p + Y/2,  s₂ = q − X/2,  s₄ = q + X/2.

Every s_i must lie in [L, H] = [ω_min², ω_max²]. When the command (u, τ) cannot be met, it is
degraded in a fixed order of priority — the "airmode-less" priority of flight-controller mixers,
which keeps the thrust, then roll/pitch, and gives up yaw first:

1. **yaw** (Z) is moved to the nearest value that keeps thrust and roll/pitch exact: p is
   clamped to the interval allowed by the four bounds (exact roll, pitch and thrust);
2. when no yaw value works, **roll and pitch** (X, Y) are scaled together by the largest
   ρ ∈ [0, 1] for which some yaw works (the direction of the roll/pitch torque — where the
   thrust vector is being tilted to — is kept), and yaw is then the nearest admissible value:

       ρ_max = min(1, (H − L)/|X|, (H − L)/|Y|, (A − 4L)/(|X| + |Y|), (4H − A)/(|X| + |Y|));

3. when even ρ = 0 fails, the **thrust** is outside [4 k_t L, 4 k_t H] and is clamped to it
   (every rotor then at ω_min or at ω_max).

Each step is exact arithmetic on the closed-form inverse above, so a reachable command is met
to round-off, and the speeds are finally clamped to [ω_min, ω_max] so the limits hold exactly.
Non-finite inputs: a NaN/inf thrust is treated as the smallest thrust 4 k_t L and a non-finite
torque component as 0, with ``saturated`` set.
"""
from __future__ import annotations

import math

from .._jit import hot, jit
from .bounded_allocation import ALLOC_WORK_SIZE, allocate_bounded_ws

__all__ = ["MIX_EXACT", "MIX_YAW", "MIX_ROLL_PITCH", "MIX_THRUST", "mix_prioritised", "mix_prioritised_level",
           "rotor_wrench", "mix_rotors", "rotors_wrench"]

MIX_EXACT = 0        # the command is met
MIX_YAW = 1          # yaw was reduced (thrust, roll and pitch exact)
MIX_ROLL_PITCH = 2   # roll/pitch scaled, yaw reduced (thrust exact)
MIX_THRUST = 3       # thrust clamped to what four rotors can give


@jit(inline="always")
def _mix(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds):
    L = speed_min * speed_min
    H = speed_max * speed_max
    level = MIX_EXACT
    bad = False
    A = thrust / k_t
    if not math.isfinite(A):
        A = 4.0 * L
        bad = True
    X = tau[0] / (arm * k_t)
    Y = tau[1] / (arm * k_t)
    Z = tau[2] / k_m
    if not math.isfinite(X):
        X = 0.0
        bad = True
    if not math.isfinite(Y):
        Y = 0.0
        bad = True
    if not math.isfinite(Z):
        Z = 0.0
        bad = True
    # 3. thrust: only beyond what four rotors can give
    if A > 4.0 * H:
        A = 4.0 * H
        level = MIX_THRUST
    elif A < 4.0 * L:
        A = 4.0 * L
        level = MIX_THRUST
    # 2. roll/pitch scaling ρ
    ax = abs(X)
    ay = abs(Y)
    rho = 1.0
    span = H - L
    if ax * rho > span:
        rho = span / ax
    if ay * rho > span:
        rho = span / ay
    sxy = ax + ay
    if sxy * rho > A - 4.0 * L:
        rho = max(A - 4.0 * L, 0.0) / sxy
    if sxy * rho > 4.0 * H - A:
        rho = max(4.0 * H - A, 0.0) / sxy
    if rho < 1.0:
        X *= rho
        Y *= rho
        if level < MIX_ROLL_PITCH:
            level = MIX_ROLL_PITCH
    # 1. yaw: p = (A + Z)/4 clamped to the interval that keeps every s_i in [L, H]
    p_lo = max(L + 0.5 * abs(Y), 0.5 * A - H + 0.5 * abs(X))
    p_hi = min(H - 0.5 * abs(Y), 0.5 * A - L - 0.5 * abs(X))
    p = 0.25 * (A + Z)
    if p < p_lo:
        p = p_lo
        if level < MIX_YAW:
            level = MIX_YAW
    elif p > p_hi:
        p = p_hi
        if level < MIX_YAW:
            level = MIX_YAW
    if p_lo > p_hi:                 # round-off at the edge of the envelope
        p = 0.5 * (p_lo + p_hi)
    q = 0.5 * A - p
    s1 = p - 0.5 * Y
    s3 = p + 0.5 * Y
    s2 = q - 0.5 * X
    s4 = q + 0.5 * X
    s1 = min(max(s1, L), H)
    s2 = min(max(s2, L), H)
    s3 = min(max(s3, L), H)
    s4 = min(max(s4, L), H)
    speeds[0] = min(max(math.sqrt(s1), speed_min), speed_max)
    speeds[1] = min(max(math.sqrt(s2), speed_min), speed_max)
    speeds[2] = min(max(math.sqrt(s3), speed_min), speed_max)
    speeds[3] = min(max(math.sqrt(s4), speed_min), speed_max)
    if bad and level == MIX_EXACT:
        level = MIX_YAW
    thrust_app = k_t * (s1 + s2 + s3 + s4)
    tau_app = (arm * k_t * (s4 - s2), arm * k_t * (s3 - s1), k_m * (s1 - s2 + s3 - s4))
    return level, thrust_app, tau_app


@hot
def mix_prioritised_level(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds):
    """:func:`mix_prioritised` returning the priority level reached (MIX_*) instead of a flag."""
    return _mix(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds)


@hot
def mix_prioritised(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds):
    """Rotor speeds for the command (u, τ) with priority thrust > roll/pitch > yaw.

    k_t N/(rad/s)², k_m N m/(rad/s)², arm l (m); thrust u (N); tau (3,) array or tuple (N m,
    body); speed_min ≥ 0, speed_max > speed_min (rad/s). Writes ω₁…ω₄ (rad/s) into
    ``speeds`` (4,), each within [speed_min, speed_max] exactly. Returns (saturated,
    thrust applied (N), torque applied (3-tuple, N m)): ``saturated`` is true when the
    command could not be met (see the module text for what gives way first); the applied
    wrench is what the rotors produce through eqs. (15)–(16).
    """
    level, thrust_app, tau_app = _mix(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds)
    return level != MIX_EXACT, thrust_app, tau_app


@hot
def rotor_wrench(k_t, k_m, arm, speeds):
    """Eqs. (15)–(16): (thrust N, torque 3-tuple N m) produced by rotor speeds (4,) rad/s."""
    s1 = speeds[0] * speeds[0]
    s2 = speeds[1] * speeds[1]
    s3 = speeds[2] * speeds[2]
    s4 = speeds[3] * speeds[3]
    return k_t * (s1 + s2 + s3 + s4), (arm * k_t * (s4 - s2), arm * k_t * (s3 - s1), k_m * (s1 - s2 + s3 - s4))


# ---------------------------------------------------------------------------------------------
# Any multirotor: N rotors as data (vehicles/quadrotor.py builds B), same priorities by bisection

_MIX_TOL = 1e-9     # a wrench is reachable when the weighted allocation error ≤ _MIX_TOL (1 + ‖w‖)
_MIX_BISECT = 24    # halvings per priority level (scale resolved to 6e-8)


@jit(inline="always")
def _reach(B, n, tx, ty, tz, fz, y_lo, y_hi, weights, y, work, wv):
    """Allocate the body wrench (τ = (tx, ty, tz), f = (0, 0, fz)) in the box; True if met."""
    wv[0] = tx
    wv[1] = ty
    wv[2] = tz
    wv[3] = 0.0
    wv[4] = 0.0
    wv[5] = fz
    err, _ = allocate_bounded_ws(B, n, wv, y_lo, y_hi, weights, y, False, work)
    return err <= _MIX_TOL * (1.0 + math.sqrt(tx * tx + ty * ty + tz * tz + fz * fz))


@hot
def mix_rotors(B, n, y_lo, y_hi, speed_min, speed_max, weights, thrust, tau, speeds, work):
    """Rotor speeds of an N-rotor vehicle for (u, τ), priority thrust > roll/pitch > yaw.

    The general form of :func:`mix_prioritised`. B (6, ≥ n): column j is the body wrench
    [τ (N m); f (N)] of rotor j at y_j = ω_j²/ω_max² = 1 (eqs. 15–16 for any layout:
    τ_j = r_j × e k_t ω_max² + σ_j k_m ω_max² e, f_j = e k_t ω_max², e = body z); y_lo, y_hi
    (≥ n,): the box [ω_min²/ω_max², 1]; weights (6,) the allocation's row weights; thrust N;
    tau (3,) N m; speeds (≥ n,) output rad/s; work ≥ ALLOC_WORK_SIZE + 6 floats.

    The command is met exactly when the box allows (:func:`~gyroavoid.dynamics.bounded_allocation.
    allocate_bounded_ws`, to round-off); else, as in the closed form: the yaw torque is scaled
    by the largest s ∈ [0, 1] that can be met; when even s = 0 cannot, roll/pitch are scaled
    together by the largest ρ met with zero yaw, then yaw by the largest s at that ρ; when
    even ρ = 0 cannot, the thrust is the nearest one (least-squares). Each scale by bisection
    (the reachable set is convex and holds the lower level). Returns (MIX_* level, thrust
    applied N, torque applied 3-tuple N m), the applied wrench being B y of the speeds
    written (ω_j = ω_max √y_j, clamped to [speed_min, speed_max]).
    """
    ws = work[:ALLOC_WORK_SIZE]
    wv = work[ALLOC_WORK_SIZE:ALLOC_WORK_SIZE + 6]
    bad = False
    u = thrust
    if not math.isfinite(u):
        u = 0.0
        bad = True
    tx = tau[0]
    ty = tau[1]
    tz = tau[2]
    if not math.isfinite(tx):
        tx = 0.0
        bad = True
    if not math.isfinite(ty):
        ty = 0.0
        bad = True
    if not math.isfinite(tz):
        tz = 0.0
        bad = True
    level = MIX_EXACT
    if not _reach(B, n, tx, ty, tz, u, y_lo, y_hi, weights, speeds, ws, wv):
        if _reach(B, n, tx, ty, 0.0, u, y_lo, y_hi, weights, speeds, ws, wv):
            level = MIX_YAW
            rho = 1.0
        elif _reach(B, n, 0.0, 0.0, 0.0, u, y_lo, y_hi, weights, speeds, ws, wv):
            level = MIX_ROLL_PITCH
            lo = 0.0
            hi = 1.0
            for _ in range(_MIX_BISECT):
                mid = 0.5 * (lo + hi)
                if _reach(B, n, mid * tx, mid * ty, 0.0, u, y_lo, y_hi, weights, speeds, ws, wv):
                    lo = mid
                else:
                    hi = mid
            rho = lo
        else:
            level = MIX_THRUST
            rho = 0.0
        s = 0.0
        if level != MIX_THRUST and tz != 0.0:
            lo = 0.0
            hi = 1.0
            for _ in range(_MIX_BISECT):
                mid = 0.5 * (lo + hi)
                if _reach(B, n, rho * tx, rho * ty, mid * tz, u, y_lo, y_hi, weights, speeds, ws, wv):
                    lo = mid
                else:
                    hi = mid
            s = lo
        # final allocation of the degraded command (least squares in the box for MIX_THRUST)
        _reach(B, n, rho * tx, rho * ty, s * tz, u, y_lo, y_hi, weights, speeds, ws, wv)
    if bad and level == MIX_EXACT:
        level = MIX_YAW
    f = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for j in range(n):
        yj = min(max(speeds[j], y_lo[j]), y_hi[j])
        w = min(max(speed_max * math.sqrt(max(yj, 0.0)), speed_min), speed_max)
        speeds[j] = w
        yj = (w / speed_max) ** 2
        t0 += B[0, j] * yj
        t1 += B[1, j] * yj
        t2 += B[2, j] * yj
        f += B[5, j] * yj
    return level, f, (t0, t1, t2)


@hot
def rotors_wrench(B, n, speed_max, speeds):
    """(thrust N, torque 3-tuple N m) of rotor speeds (≥ n,) rad/s through the B of :func:`mix_rotors`."""
    f = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for j in range(n):
        yj = (speeds[j] / speed_max) ** 2
        t0 += B[0, j] * yj
        t1 += B[1, j] * yj
        t2 += B[2, j] * yj
        f += B[5, j] * yj
    return f, (t0, t1, t2)
