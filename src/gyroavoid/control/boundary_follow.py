"""Boundary following: a sub-goal that turns the goal pull along an obstacle it presses into.

Why (docs/paper-notes.md, "Never collide, always arrive"): the gyroscopic term Γẋ does no work
and is proportional to the speed. Where the goal lies behind a convex obstacle, the goal pull
restricted to the obstacle's surface has a minimum (a saddle on a sphere, a true constrained
minimum on a wall, a box face or along a cylinder). Near it the tangential speed, and with it
Γẋ, go to zero while the pull keeps pressing: the vehicle creeps, stalls, or (on a wide flat
face) is pressed into the obstacle. A workless term cannot leave such a point; the goal term
must change. The paper's own remedy is re-targeting, x_d = x_r(t_g) (§III): a new desired
position. This module builds one every period.

The law. For each static obstacle j within the detection range, with distance d_j, unit normal
n_j (vehicle → obstacle) and goal offset g = x_g − x:

    h_j = n_jᵀg − max(d_j, 0)                  how far the goal lies beyond the obstacle's
                                               supporting plane, m (> 0: behind it)
    λ_j = S((R − d_j) / (R/10)) · S(h_j / (b R))  R the detection range, b = follow_band
    λ = ε · λ_j*,  j* = argmax_j λ_j (R − d_j),  ε = max over the encounter of S((v_r/2 − ‖ẋ‖) / (v_r/4)),
    v_r = min(max(v_peak, v_c/4), v_c),  v_peak the highest speed of the encounter

The weight is whole from 0.9 R inwards and for goals more than bR behind the plane: a partial
weight leaves part of the pull pressing in, and the vehicle settles where Γẋ balances it,
crawling (measured: a goal-angle band h/‖g‖ stalled the quadrotor 37 m along a 100 m wall,
where the goal is seen at a grazing angle; a ramp over the outer quarter of the range let the
tangent-activated Γẋ push it out to 0.87 R, into the ramp, where it crawled at 0.1 m/s).

(S the quintic smoothstep, C²). The obstacle followed is the one with the largest λ_j (R − d_j):
the nearest of those with whole weight. The stall latch ε (memory slot CS_ENGAGED) engages following only
once the vehicle has slowed below half its reference speed v_r while some obstacle has λ_j > 0 — the
sign of a constrained minimum ahead — and, being a running maximum, never lets go before no
obstacle is followed (then ε = 0): ε is continuous in time, so the sub-goal is too. Without it
every thin cylinder between the vehicle and its goal was followed at R/2, a detour into the
next one: in the quadrotor's cylinder forests 121 of 200 scenes arrived with following from the
first sight, 184 without following (gyroavoid campaign, 200 seeds each). v_r is the encounter's
highest speed (memory slot CS_PEAK), not the cruise speed v_c: a vehicle whose position loop is
slow (the Crazyflie reaches 0.66 m/s at RotorPy's block, v_c = 1 m/s) was taken for stalled as
it slowed a little, following engaged at once beside the block, its rotors saturated and it
lost 12.9 cm of altitude (1.7 cm with v_r; docs/multirotors.md §6); the clamp to v_c/4 lets a
vehicle that starts at rest against an obstacle engage below v_c/8. The goal
force f_g = φ_F(k_x g) of the bounded goal term (control/saturation.py) is replaced by

    f_b = (1 − λ) f_g + λ [(uᵀf_g) u + ‖f_g − (uᵀf_g) u‖ (t + σ n) / √(1 + σ²)],
    t = a × n / ‖a × n‖,   u = t × n,   σ = 2d/R − 1,

a force of the same size: the goal force's part along the axis u (a made normal to n) is
kept — it is tangent to the obstacle, and about ±e_z it is a multirotor's altitude hold; the
rest turns along the tangent t of a circulation around a fixed axis a, tilted
towards the obstacle beyond the follow distance R/2 and away from it inside (σ ∈ [−1, 1] on
[0, R]): the vehicle goes round at the cruise speed about half its detection range away. The
axis a, the direction the vehicle goes round, is chosen once when the obstacle starts being
followed (hysteresis) and kept while λ > 0:

- under gravity (multirotors) a = ±e_z: round the obstacle in the horizontal plane, on the side
  p points to (left when it points to neither);
- otherwise a = n × p̂, the plane that contains n and p; when ‖p‖ < 0.05 (goal almost
  straight behind) a is the head-on axis of control/gyroscopic.py (world z made normal to n);

p the direction the vehicle already goes round, the tangential part of ẋ, when it is at least a
tenth of the speed (following engages after the gyroscopic term has turned the vehicle: going
on keeps the turn, reversing it overshot the cruise speed by 15 %), else the goal's tangential
direction p = ĝ − (nᵀĝ)n.

f_b is delivered through a sub-goal x_s = x + y / k_x, y = f_b / √(1 − ‖f_b‖²/F²) (the inverse of
φ_F; ‖f_b‖ ≤ ‖f_g‖ < F), so Algorithms 1 and 2 run unchanged with x_d = x_s.

The contact guard (every period this module runs — safe profile, ``boundary_follow`` on, a fixed goal —
whether an obstacle is followed or not). Γẋ holds a vehicle off a wall only
while it slides: pressed by the goal pull and nearly at rest, it creeps in (a deep concave U-trap,
docs/meshes.md: the vehicle slid up and down a side wall for 40 s at 3–6 cm/s, the goal pull of
1.42 N balanced by Γẋ at its bound of 1.47 N, then broke in; 82 of 500 deep-U runs collided). So,
for each static obstacle j nearer than G R (G = CONTACT_GUARD = 0.2), the part c_j = n_jᵀf_b > 0
of the goal force that presses into it is taken out, by μ_j = S((G R − d_j)/(G R/2)) κ_j (whole
from G R/2 inwards), κ_j = λ + (1 − λ) S(h_j/(G R/2)): the plain pull (λ = 0) only where the goal
lies beyond j's supporting plane (h_j = n_jᵀg − d_j > 0, as above; a goal in front of it is
reached without entering it, and its pull is left whole), the circulation of following (λ = 1,
whose tangent may run into another piece at a concave corner) wherever it presses; and turned along the vehicle's sliding
velocity v_t = ẋ − (n_jᵀẋ) n_j, weighted by S(‖v_t‖/(0.1 v_c)) (zero at rest, so the direction is
never chosen from noise):

    f′ = f_b − μ_j c_j n_j + μ_j c_j S(‖v_t‖/(0.1 v_c)) v_t/‖v_t‖,

then the same for what presses into any of them after that (a second round: concave corners),
and f′ scaled to at most ‖f_b‖ (so ‖f′‖ < F and the speed bound of the bounded goal term holds).
Taking the pressing part out alone made the deep U safe but left a third of its runs at rest
in a corner (success 64 %, 0 collisions); turning it along the slide keeps the motion that
carries the vehicle over the wall (`gyroavoid campaign mesh-traps-quadrotor`: deep U 99.2 % /
100 % success with exact / mesh pieces, 0 collisions; safe-quadrotor-10k: 99.65 % success as
before or better, nearest approach 0.158 m instead of 0.052 m). What it gives, and what not:
within G R/2 of a single obstacle, while following or with the goal G R/2 or more behind its
plane, the commanded goal force has no component into it (tests/test_safe_profile.py, test_contact_guard_*); the
part turned along the slide is tangent to it but does work (it pushes the vehicle along), so
V = P + ½m‖ẋ‖² is not monotone where the guard acts, and the inward momentum the vehicle
brings, and a multirotor's attitude lag, are left to Γẋ as before: a measured remedy (0
collisions in the campaigns above), not a proof. Beyond G R, or with the goal in front of every
near obstacle, the goal is returned unchanged (bitwise the previous law).

What it guarantees, and what not (the argument is in docs/paper-notes.md): with λ = 1 the goal
force is tangent to the supporting plane, so it never presses into the followed obstacle, and
its constant size keeps the vehicle moving at the cruise speed, which keeps Γẋ, and its
1/d growth, alive. λ falls to 0 exactly when the goal is no longer beyond the supporting plane
(h ≤ 0): then the whole segment to the goal lies on the vehicle's side of that plane, so the
plain goal pull no longer presses into that (convex) obstacle; f_d stays continuous at the
switch (λ is C² in the state, and the axis is chosen where λ = 0). Going round a bounded convex
obstacle in a fixed plane, the supporting plane turns until the goal is in front of it, so
each obstacle is followed once per encounter. Not guaranteed: several obstacles that touch
(concave corners), and obstacles that move (fleets use the plain term).
"""
from __future__ import annotations

import math

from .._jit import jit
from .activation import smoothstep5
from .gyroscopic import _head_on_axis

__all__ = ["CS_FOLLOW", "CS_AXIS", "CS_ENGAGED", "FOLLOW_DISTANCE_BAND", "CONTACT_GUARD", "follow_subgoal"]

# controller-memory slots (cst) of this law
CS_FOLLOW = 18   # 1 + index of the static obstacle being followed; 0: none
CS_AXIS = 19     # its circulation axis a (3), world frame
CS_ENGAGED = 48  # the stall latch ε in [0, 1] (module docstring)
CS_PEAK = 49     # the highest speed of the encounter, m/s (the latch's reference)

FOLLOW_DISTANCE_BAND = 0.1    # λ's distance factor rises over the outer tenth of the range
CONTACT_GUARD = 0.2           # the contact guard acts within this fraction of the range (whole within half of it)
_P_MIN = 0.05    # ‖p‖ below this: the goal is almost straight behind, use the head-on axis
_T_MIN = 0.3     # ‖a × n‖ below this (a within 17° of n): choose the axis again
_STALL_HI = 0.5  # the stall latch starts rising below this fraction of the reference speed v_r ...
_STALL_LO = 0.25  # ... and is whole below this one
_SLIDE_SPEED = 0.1   # the guard turns the pressing part along the sliding velocity, whole above this fraction of v_c


@jit(inline="always")
def _choose_axis(n, gx, gy, gz, vertical, v):
    """The circulation axis a for normal n, unit goal direction ĝ = (gx, gy, gz) and velocity v.

    The way round is the one the vehicle already goes (the tangential part of v, when it is at
    least a tenth of the speed: following engages after the gyroscopic term has turned it), else
    the goal's side."""
    ng = n[0] * gx + n[1] * gy + n[2] * gz
    px, py, pz = gx - ng * n[0], gy - ng * n[1], gz - ng * n[2]
    nv = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
    qx, qy, qz = v[0] - nv * n[0], v[1] - nv * n[1], v[2] - nv * n[2]
    qm = math.sqrt(qx * qx + qy * qy + qz * qz)
    if qm > 1e-6 and qm * qm > 0.01 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]):
        px, py, pz = qx / qm, qy / qm, qz / qm
    if vertical and abs(n[2]) < 0.9:
        # t = e_z × n = (−n_y, n_x, 0): going round to the left; the goal's side decides
        side = -n[1] * px + n[0] * py
        return (0.0, 0.0, -1.0) if side < -1e-3 else (0.0, 0.0, 1.0)
    pm = math.sqrt(px * px + py * py + pz * pz)
    if pm < _P_MIN:
        return _head_on_axis(n)
    ax = (n[1] * pz - n[2] * py) / pm
    ay = (n[2] * px - n[0] * pz) / pm
    az = (n[0] * py - n[1] * px) / pm
    m = math.sqrt(ax * ax + ay * ay + az * az)
    return ax / m, ay / m, az / m


@jit(inline="always")
def follow_subgoal(x, v, goal, normals, dists, visible, count, detection_range, distance_band, follow_band,
                   k_x, F, vertical, cruise_speed, cst):
    """The sub-goal of boundary following for one vehicle among static obstacles.

    x, goal (3,) m; v (3,) m/s; normals (K, 3) unit, vehicle → obstacle; dists (K,) m (signed); visible
    (K,) bool, the first ``count`` entries used; detection_range R m; distance_band (unused:
    the activation's, kept for the call's shape); follow_band b (h's band in units of R); k_x N/m; F = F_x N (finite, > 0) of the
    bounded goal term; vertical: circulate about ±e_z (under gravity); cruise_speed v_c m/s (> 0);
    cst: controller memory (slots CS_FOLLOW, CS_AXIS, CS_ENGAGED updated). Returns (x_s 3-tuple m, λ in [0, 1], axis a 3-tuple:
    the preferred turn axis for the gyroscopic term's head-on bias, zero when λ = 0).
    """
    gx = goal[0] - x[0]
    gy = goal[1] - x[1]
    gz = goal[2] - x[2]
    gn = math.sqrt(gx * gx + gy * gy + gz * gz)
    best = 0.0
    score = 0.0
    jb = -1
    if gn > 1e-9:
        for j in range(count):
            if not visible[j]:
                continue
            n = normals[j]
            h = _beyond_plane(n, gx, gy, gz, dists[j])
            if h <= 0.0:
                continue
            lam = smoothstep5((detection_range - dists[j]) / (FOLLOW_DISTANCE_BAND * detection_range)) * \
                smoothstep5(h / (follow_band * detection_range))
            # the obstacle pressed into is the near one: λ_j weighted by nearness picks it among
            # several whole weights (the first of them was followed, once a cylinder 0.55 m away
            # while the vehicle crept along one 0.11 m away)
            sc = lam * (detection_range - max(dists[j], 0.0))
            if sc > score:
                score = sc
                best = lam
                jb = j
    # the bounded goal force φ_F(k_x g) and its size
    q = k_x / math.sqrt(1.0 + (k_x * gn / F) ** 2)
    fgx, fgy, fgz = q * gx, q * gy, q * gz
    if jb < 0:
        cst[CS_FOLLOW] = 0.0
        cst[CS_ENGAGED] = 0.0
        cst[CS_PEAK] = 0.0
        return _guarded(x, v, goal, gx, gy, gz, fgx, fgy, fgz, cruise_speed, normals, dists, visible, count,
                        detection_range, k_x, F), 0.0, (0.0, 0.0, 0.0)
    # the stall latch: following engages only once the vehicle slows down (a constrained minimum
    # ahead), and stays engaged until no obstacle is followed
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    peak = max(cst[CS_PEAK], speed)
    cst[CS_PEAK] = peak
    vr = min(max(peak, _STALL_LO * cruise_speed), cruise_speed)
    eps = max(cst[CS_ENGAGED], smoothstep5((_STALL_HI * vr - speed) / ((_STALL_HI - _STALL_LO) * vr)))
    cst[CS_ENGAGED] = eps
    best *= eps
    if best <= 0.0:
        cst[CS_FOLLOW] = 0.0
        return _guarded(x, v, goal, gx, gy, gz, fgx, fgy, fgz, cruise_speed, normals, dists, visible, count,
                        detection_range, k_x, F), 0.0, (0.0, 0.0, 0.0)
    n = normals[jb]
    if cst[CS_FOLLOW] != jb + 1.0:
        a = _choose_axis(n, gx / gn, gy / gn, gz / gn, vertical, v)
        cst[CS_FOLLOW] = jb + 1.0
        for c in range(3):
            cst[CS_AXIS + c] = a[c]
    ax, ay, az = cst[CS_AXIS], cst[CS_AXIS + 1], cst[CS_AXIS + 2]
    tx, ty, tz = ay * n[2] - az * n[1], az * n[0] - ax * n[2], ax * n[1] - ay * n[0]
    tm = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tm < _T_MIN:
        # n turned (nearly) parallel to a: the vehicle went over a pole of the circulation, or
        # under gravity it is below or above a face whose normal is nearly vertical, where
        # going round about ±e_z never clears the face's plane: the axis of the plane of n and
        # the goal instead (a jump of the sub-goal, at most once per followed obstacle)
        ax, ay, az = _choose_axis(n, gx / gn, gy / gn, gz / gn, False, (0.0, 0.0, 0.0))
        cst[CS_AXIS], cst[CS_AXIS + 1], cst[CS_AXIS + 2] = ax, ay, az
        tx, ty, tz = ay * n[2] - az * n[1], az * n[0] - ax * n[2], ax * n[1] - ay * n[0]
        tm = math.sqrt(tx * tx + ty * ty + tz * tz)
    fg = q * gn
    # its part along the axis made normal to n, â⊥ = t × n (unit, ⟂ n and ⟂ t), is kept: it never
    # presses into the obstacle and, about ±e_z, it is the altitude hold of a multirotor
    ux, uy, uz = (ty * n[2] - tz * n[1]) / tm, (tz * n[0] - tx * n[2]) / tm, (tx * n[1] - ty * n[0]) / tm
    fa = ux * fgx + uy * fgy + uz * fgz
    fp = math.sqrt(max(fg * fg - fa * fa, 0.0))
    sig = min(max(2.0 * dists[jb] / detection_range - 1.0, -1.0), 1.0)   # towards the follow distance R/2
    s = best * fp / math.sqrt(1.0 + sig * sig)
    bx = (1.0 - best) * fgx + best * fa * ux + s * (tx / tm + sig * n[0])
    by = (1.0 - best) * fgy + best * fa * uy + s * (ty / tm + sig * n[1])
    bz = (1.0 - best) * fgz + best * fa * uz + s * (tz / tm + sig * n[2])
    bx, by, bz, _ = _contact_guard(bx, by, bz, best, v, gx, gy, gz, cruise_speed, normals, dists, visible, count,
                                   detection_range)
    return _subgoal(x, bx, by, bz, k_x, F), best, (ax, ay, az)


@jit(inline="always")
def _subgoal(x, bx, by, bz, k_x, F):
    """x_s with φ_F(k_x (x_s − x)) = f_b = (bx, by, bz) N (‖f_b‖ < F), m."""
    r = 1.0 / (k_x * math.sqrt(max(1.0 - (bx * bx + by * by + bz * bz) / (F * F), 1e-12)))
    return (x[0] + r * bx, x[1] + r * by, x[2] + r * bz)


@jit(inline="always")
def _beyond_plane(n, gx, gy, gz, d):
    """h = nᵀg − max(d, 0), m: how far the goal (offset g from the vehicle) lies beyond the
    supporting plane of an obstacle at distance d with normal n (> 0: behind it)."""
    return n[0] * gx + n[1] * gy + n[2] * gz - max(d, 0.0)


@jit(inline="always")
def _guarded(x, v, goal, gx, gy, gz, fgx, fgy, fgz, cruise_speed, normals, dists, visible, count, detection_range,
             k_x, F):
    """The goal itself when the contact guard leaves the goal force f_g alone, else the
    sub-goal of the guarded force (no following). (gx, gy, gz) = goal − x, m."""
    bx, by, bz, acted = _contact_guard(fgx, fgy, fgz, 0.0, v, gx, gy, gz,
                                       cruise_speed, normals, dists, visible, count, detection_range)
    if not acted:
        return (goal[0], goal[1], goal[2])
    return _subgoal(x, bx, by, bz, k_x, F)


@jit(inline="always")
def _contact_guard(bx, by, bz, lam, v, gx, gy, gz, cruise_speed, normals, dists, visible, count, detection_range):
    """The contact guard (module docstring): the part c_j = n_jᵀf > 0 of the goal force
    f = (bx, by, bz) N that presses into a static obstacle j nearer than G R (G = CONTACT_GUARD)
    is taken out by μ_j = S((G R − d_j) / (G R / 2)) κ_j, κ_j = λ + (1 − λ) S(h_j / (G R / 2)), λ the
    boundary-following weight of f and h_j = n_jᵀg − d_j how far the goal g = (gx, gy, gz) m
    (offset from the vehicle) lies beyond j's supporting plane (whole from G R / 2 inwards; for the
    plain pull, λ = 0, only where the goal is G R / 2 or more behind the plane), and turned
    along the vehicle's sliding velocity v_t = v − (n_jᵀv) n_j, weighted by S(‖v_t‖ / (0.1 v_c));
    a second round does the same for what presses into any of them after that (concave corners:
    two or three pieces near at once), and the result is scaled to at most ‖f‖.
    v (3,) m/s; cruise_speed v_c m/s (> 0). Returns (f′ (3 floats) N, whether f was changed)."""
    g = CONTACT_GUARD * detection_range
    f0 = math.sqrt(bx * bx + by * by + bz * bz)
    acted = False
    for _ in range(2):
        for j in range(count):
            if not visible[j] or dists[j] >= g:
                continue
            n = normals[j]
            c = n[0] * bx + n[1] * by + n[2] * bz
            if c <= 0.0:
                continue
            # the goal pull ((1 − λ) of f) only where the goal lies beyond the obstacle's supporting
            # plane (h_j > 0): a goal in front of it is reached without entering it, and its pull
            # stays whole; the circulation of boundary following (λ of f) has no such end point
            h = _beyond_plane(n, gx, gy, gz, dists[j])
            # (the test h > 0 is not redundant: it keeps a NaN h out, smoothstep5(NaN) being 1)
            k = lam + (1.0 - lam) * (smoothstep5(h / (0.5 * g)) if h > 0.0 else 0.0)
            if k <= 0.0:
                continue
            mu = smoothstep5((g - dists[j]) / (0.5 * g)) * k * c
            nv = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
            px, py, pz = v[0] - nv * n[0], v[1] - nv * n[1], v[2] - nv * n[2]
            pm = math.sqrt(px * px + py * py + pz * pz)
            r = mu * smoothstep5(pm / (_SLIDE_SPEED * cruise_speed)) / pm if pm > 1e-9 else 0.0
            bx += r * px - mu * n[0]
            by += r * py - mu * n[1]
            bz += r * pz - mu * n[2]
            acted = True
    if acted:
        fm = math.sqrt(bx * bx + by * by + bz * bz)
        if fm > f0:
            r = f0 / fm
            bx *= r
            by *= r
            bz *= r
    return bx, by, bz, acted
