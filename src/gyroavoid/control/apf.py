"""Baseline: an artificial potential field (Khatib's FIRAS repulsion) as the avoidance force.

It replaces the gyroscopic term Γẋ of eq. (6)/(19) in the desired force f_d. Each visible
obstacle k at distance d_k < d₀ pushes the vehicle away along −n_k (n_k: unit vector from
the vehicle towards the obstacle, as everywhere in gyroavoid) with Khatib's FIRAS force

    f_rep,k = k_rep (1/d_k − 1/d₀) / d_k² · (−n_k),       d_k < d₀,   0 otherwise,   (A1)

the negative gradient of U_k = ½ k_rep (1/d_k − 1/d₀)² (∇d_k = −n_k for convex shapes, nearest
point gradient). Units: k_rep in N m³ (so that k_rep / m³ is a force), d₀ in m.

Unlike Γẋ, the repulsion is not perpendicular to ẋ: it stores energy in U, so the closed
loop of eq. (9) becomes V = ½k_x‖Δx‖² + Σ U_k + ½m‖Δẋ‖², whose minima need not be the goal —
the local minima of potential fields (docs/baselines.md).

The smooth variant (band b ∈ (0, 1]) multiplies (A1) by a quintic smoothstep of the
distance, S((d₀ − d)/(b d₀)): equal to (A1) for d ≤ (1 − b) d₀, and C² at d = d₀ (A1 itself is
only C⁰ there), which Algorithm 2 needs because it differentiates f_d twice (docs/paper-notes.md,
"Why Algorithm 2 needs a smooth activation"). The product is still a function of d times ∇d, hence still a gradient field.

At d ≤ D_MIN (contact or penetration) the distance is clamped to D_MIN = 1 mm, as the
gyroscopic term does: the force is then at its largest and finite, never NaN.
"""
from __future__ import annotations

import numpy as np

from .._jit import jit
from .activation import smoothstep5
from .gyroscopic import D_MIN

__all__ = ["apf_force", "apf_magnitude", "apf_potential"]


@jit
def apf_magnitude(d, k_rep, d0, band):
    """|f_rep| of eq. (A1) for one obstacle at distance d (m), N; smooth when band > 0.

    Returns (magnitude ≥ 0, weight in [0, 1]): weight is the smoothstep factor (1 for the
    classic law while d < d₀), 0 beyond d₀.
    """
    if d >= d0:
        return 0.0, 0.0
    dc = max(d, D_MIN)
    mag = k_rep * (1.0 / dc - 1.0 / d0) / (dc * dc)
    w = 1.0
    if band > 0.0:
        w = smoothstep5((d0 - d) / (band * d0))
    return mag * w, w


@jit
def apf_force(normals, distances, visible, count, k_rep, d0, band=0.0):
    """Sum of the repulsive forces (A1) over the visible obstacles, and the activity weight.

    normals (K, 3) unit vectors from the vehicle towards each obstacle; distances (K,) m
    (signed, ≤ 0 in contact); visible (K,) bool (within the detection range) — only the first
    ``count`` entries are read. k_rep N m³; d0 influence distance m; band ∈ [0, 1]: 0 for
    the classic FIRAS law, > 0 for the C² variant (see the module docstring).
    Returns (force (3,) N world frame, largest weight in [0, 1]; > 0 iff some obstacle acts).
    """
    f = np.zeros(3)
    wmax = 0.0
    for k in range(count):
        if not visible[k]:
            continue
        mag, w = apf_magnitude(distances[k], k_rep, d0, band)
        if w <= 0.0:
            continue
        for c in range(3):
            f[c] -= mag * normals[k, c]
        if w > wmax:
            wmax = w
    return f, wmax


def apf_potential(d, k_rep, d0):
    """U = ½ k_rep (1/d − 1/d₀)² for d < d₀ (J), 0 beyond; the classic law's potential (numpy)."""
    d = np.maximum(np.asarray(d, float), D_MIN)
    return np.where(d < d0, 0.5 * k_rep * (1.0 / d - 1.0 / d0) ** 2, 0.0)
