"""When the gyroscopic term acts: the paper's on/off switch, or a C² smooth weight.

The paper (eq. 8 and §VI-B) switches Γ on when an obstacle is detected and the vehicle
moves towards it (|β| < π/2). Algorithm 2 differentiates f_d twice, so a switch turns into
a spike (docs/paper-notes.md, "Why Algorithm 2 needs a smooth activation"). The smooth
weight w ∈ [0, 1] multiplies Γ; being a scalar factor of a skew map, it keeps ẋᵀ(wΓ)ẋ = 0.
It is a product of two quintic smoothsteps (C² in their arguments, hence along C²
trajectories):

    w = S((R − d) / (R − d_full)) · S(cos β / cos_full),

with R the detection range, d_full = (1 − distance_band) R the distance at which the weight
reaches 1, and cos_full = heading_band the value of cos β at which it reaches 1.

That heading factor (``ACTIVATION_SMOOTH``, version 0.2, kept for the ``paper`` profile) fades
the term while the vehicle still closes in (cos β → 0⁺), so the normal speed is never driven
to zero and a goal pull into a flat face presses the vehicle in (docs/paper-notes.md, "A
pitfall"; a 0.5 × 100 × 100 m wall is hit). ``ACTIVATION_TANGENT`` (the ``safe`` profile's
smooth weight) keeps the term whole until the velocity is tangent and fades it only on the
side where the vehicle already moves away:

    w = S((R − d) / (R − d_full)) · S((cos β + b) / b),   b = heading_band,

which is C², equals the on/off weight's distance-1 value for every cos β ≥ 0, and is zero
for cos β ≤ −b. While moving away the term still turns the velocity further from n, which
does no work and is harmless.
"""
from __future__ import annotations

from .._jit import jit

__all__ = ["ACTIVATION_ON_OFF", "ACTIVATION_SMOOTH", "ACTIVATION_TANGENT", "smoothstep5", "activation_weight", "distance_weight"]

ACTIVATION_ON_OFF = 0
ACTIVATION_SMOOTH = 1    # v0.2 heading factor S(cos β / b): the paper profile
ACTIVATION_TANGENT = 2   # full until tangency, S((cos β + b) / b): the safe profile


@jit(inline="always")
def smoothstep5(s):
    """Quintic smoothstep: 0 for s ≤ 0, 1 for s ≥ 1, 6s⁵ − 15s⁴ + 10s³ between (C²)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return min(1.0, s * s * s * (s * (6.0 * s - 15.0) + 10.0))   # the polynomial rounds to 1 + 1 ulp


@jit(inline="always")
def activation_weight(kind, distance, cos_beta, detection_range, distance_band, heading_band):
    """Weight of the gyroscopic term for one obstacle, in [0, 1].

    kind: ACTIVATION_*; distance d (m); cos_beta = nᵀẋ/‖ẋ‖ (cos of the angle β of eq. 8);
    detection_range R (m); distance_band, heading_band: see the module docstring.
    """
    if distance >= detection_range:
        return 0.0
    if kind == ACTIVATION_TANGENT:
        if cos_beta <= -heading_band:
            return 0.0
        wh = smoothstep5((cos_beta + heading_band) / heading_band)
    elif cos_beta <= 0.0:
        return 0.0
    elif kind == ACTIVATION_ON_OFF:
        return 1.0
    else:
        wh = smoothstep5(cos_beta / heading_band)
    return distance_weight(distance, detection_range, distance_band) * wh


@jit(inline="always")
def distance_weight(distance, detection_range, distance_band):
    """S((R − d) / (R − d_full)), d_full = (1 − distance_band) R: the distance factor, in [0, 1]."""
    d_full = (1.0 - distance_band) * detection_range
    return smoothstep5((detection_range - distance) / (detection_range - d_full))
