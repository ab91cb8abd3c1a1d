"""Goal release: the gyroscopic term lets go of an obstacle the vehicle can no longer reach.

Why (docs/paper-notes.md, "Never collide, always arrive"): with an obstacle just beyond the
goal, the final approach heads at it, the term stays on (the tangent activation is whole
while the velocity points at the obstacle) and its skew coupling slows the approach to the
goal's slowest mode ~ k_x k_v / (k_v² + Γ²): measured, a quadrotor 13 cm from its goal and
0.57 m from a sphere behind it crept at 1.7 cm/s for 20 s. Nothing there needs avoiding: the
vehicle is about to stop at the goal, short of the obstacle.

The bound. For a fixed goal x_g the translational energy of the (bounded) goal law is

    E = ½ m ‖ẋ‖² + Φ(‖x − x_g‖),   Φ(r) = (F²/k_x)(√(1 + k_x² r² / F²) − 1)   (½ k_x r² if F = ∞)

(Φ the potential of φ_F(k_x Δx), control/saturation.py). Under Algorithm 1 with a fixed goal
Ė = −ẋᵀφ_{F_v}(k_v ẋ) ≤ 0 whatever workless term is added (eq. 11 with ẋ_d = 0), so the
vehicle's position stays, from now on, in the ball ‖x − x_g‖ ≤ r_E = Φ⁻¹(E) about the goal.
An obstacle j seen at distance d_j with unit normal n_j (vehicle → obstacle) lies beyond the
plane through its nearest point (convexity), so any vehicle position y in that ball keeps
from it a clearance of at least

    c_j − r_E,   c_j = d_j − n_jᵀ(x_g − x) − (r_v − r_in)

(r_v, r_in the bounding and inner radius of the vehicle's shape: a rotation may bring any
part of the vehicle to the front). The term's weight for obstacle j is multiplied by

    1 − ρ_j,   ρ_j = S((c_j − r_E − m_j) / m_j),   m_j ≤ m = release_margin · R

(S the quintic smoothstep, R the detection range): released only where that clearance is
more than the margin m_j, whole again (ρ = 0) below it.

The margin. m_j = m for a goal at least 4m clear of obstacle j's plane (c_j ≥ 4m: bitwise the
fixed margin of earlier versions). c_j is the goal's own worst-case clearance (at x = x_g only
r_E ≥ 0 is lost), so with the fixed margin a goal with c_j < m was never released and one with
c_j < 2m never wholly: its final approach, heading at the obstacle, kept the whole term and crept
(measured: a quadrotor whose goal is 13 cm clear of a wide wall was still 4.2 cm short after
40 s, one 18 cm clear took 32.4 s). Nearer goals get m_j = c_j/8 (c_j ≤ 2m, blended C² into m
over 2m ≤ c_j ≤ 4m): released wholly once r_E ≤ 3c_j/4, not at all from r_E ≥ 7c_j/8, never
where c_j ≤ 0. The price: the band is narrower, so ρ's slopes grow like 1/c_j (∂ρ/∂r_E up to
15/(8 m_j)), and the term is whole only within m_j ≥ min(m, c_j/8) of the obstacle, not m.

What it keeps. Γ stays skew (a weight in [0, 1] per obstacle), so the term still does no
work; ρ is C² in the state (E and c_j are, and m_j in c_j) except at the one point c_j = 0,
r_E = 0 (the vehicle at rest on a goal touching the obstacle), so Algorithm 2's derivatives
exist. Safety does not rest on Ė ≤ 0: ‖x − x_g‖ ≤ r_E by definition of E, hence
c_j − r_E ≤ d_j − slack and ρ_j > 0 only where d_j > m_j + slack — within m_j of any obstacle
the term is whole, as without release. Without Ė ≤ 0 (Algorithm 2) that is all: for a goal
13 cm clear the term is then whole only within 1.6 cm of the wall, not 10 cm. With Ė ≤ 0
(Algorithm 1, fixed goal, no sub-goal) more holds: once ρ_j > 0 the vehicle never comes within
m_j of obstacle j again (on a flat face, where c_j is constant). Under Algorithm 2 E may rise by
the backstepping error and under boundary following the sub-goal moves; then r_E grows and ρ
falls back smoothly. Not used with a moving reference, latching or for other vehicles (their
positions are not fixed).
"""
from __future__ import annotations

import math

from .._jit import jit
from .activation import smoothstep5

__all__ = ["release_radius", "release_factor"]


@jit(inline="always")
def release_radius(mass, k_x, F, x, v, goal):
    """r_E = Φ⁻¹(E) m: the radius about the goal the energy E allows (module docstring).

    mass kg; k_x N/m; F = F_x N (math.inf: the linear spring); x, v, goal 3-sequences (m, m/s, m).
    """
    r2 = (x[0] - goal[0]) ** 2 + (x[1] - goal[1]) ** 2 + (x[2] - goal[2]) ** 2
    kin = 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if F == math.inf:
        return math.sqrt(r2 + 2.0 * kin / k_x)
    q = k_x * k_x * r2 / (F * F)
    e = (F * F / k_x) * q / (math.sqrt(1.0 + q) + 1.0) + kin      # Φ(r) + ½ m ‖ẋ‖², J
    u = k_x * e / (F * F)                  # Φ⁻¹: r = (F/k_x) √((1 + u)² − 1), without cancellation
    return (F / k_x) * math.sqrt(u * (2.0 + u))


@jit(inline="always")
def release_factor(d, n, g, r_e, slack, margin):
    """ρ in [0, 1] for one obstacle: how much of the term is released (module docstring).

    d m (signed distance); n unit 3-sequence vehicle → obstacle; g = x_g − x (3-tuple, m);
    r_e m from :func:`release_radius` (< 0: release off, returns 0); slack = r_v − r_in m;
    margin m (> 0).
    """
    if r_e < 0.0:
        return 0.0
    c = d - (n[0] * g[0] + n[1] * g[1] + n[2] * g[2]) - slack
    if c <= 0.0:
        return 0.0                                  # the goal's own clearance is gone: never release
    m = margin
    if c < 4.0 * margin:
        # a goal nearer the obstacle than 4 m: the margin shrinks to c/8 (module docstring,
        # "The margin"), blended C² between c = 2 m and 4 m
        m = 0.125 * c + (margin - 0.125 * c) * smoothstep5((c - 2.0 * margin) / (2.0 * margin))
        if r_e >= c - m:
            return 0.0                              # (also where c/8 underflows to 0)
    return smoothstep5((c - r_e - m) / m)
