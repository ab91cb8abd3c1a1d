"""The gyroscopic term for a *moving* obstacle (another vehicle of the fleet).

For vehicle i and an obstacle j moving with velocity ẋ_j, with n the unit vector from i
towards j and d their distance:

- **activation** uses the relative velocity r = ẋ_i − ẋ_j: the pair is approaching when
  nᵀr > 0 (the paper's |β| < π/2 with β measured between n and r), and the smooth weight of
  :mod:`gyroavoid.control.activation` takes cos β = nᵀr / ‖r‖;
- **the force** is still Γẋ_i = (k_g v_max / d) c × ẋ_i (eq. 7) with a unit axis c, so it is
  perpendicular to ẋ_i and does no work: ẋ_iᵀΓẋ_i = 0 exactly as for a static obstacle.

Two axes are offered (``AXIS_*``):

- ``AXIS_OWN``: c = n × ẋ_i / ‖n × ẋ_i‖, the paper's axis of eq. (8). The force is
  −(k_g v_max ‖ẋ_i‖ / d) n⊥ (n⊥: the part of n normal to ẋ_i), so it always lowers nᵀẋ_i,
  the vehicle's own speed towards j. When both vehicles run it, the gyroscopic part of
  d(nᵀr)/dt is −g_i ‖ẋ_i‖ ‖n⊥_i‖ − g_j ‖ẋ_j‖ ‖n⊥_j‖ ≤ 0: each vehicle removes its own
  share of the closing speed, and the two never work against each other.
- ``AXIS_RELATIVE`` (the simulator's default): the direction the *relative* velocity should turn, w = −m/‖m‖ with
  m = n − (nᵀr̂) r̂, is projected onto the plane normal to ẋ_i (p) and c = ẋ̂_i × p̂, so the
  force is along p. It rotates r away from n (d(r̂ᵀn)/dt ≤ 0 from each vehicle), but it may
  raise the closing speed nᵀr. In fleet swaps (docs/fleet.md) it keeps vehicles 2–8 times
  farther apart than ``AXIS_OWN`` and converges as fast or faster, so the simulator uses it.

Head-on: ``AXIS_OWN`` keeps the paper's deterministic rule of
:mod:`gyroavoid.control.gyroscopic` (n ∥ ẋ_i: c is the world vertical made normal to n, i.e.
"turn left" looking along ẋ_i with z up); ``AXIS_RELATIVE``, when r ∥ n, uses the same rule
written for r. Both rules are odd — swapping the roles of i and j flips n and the
velocities and so flips the turn — which is what makes a symmetric head-on pair separate
instead of turning into each other. When the obstacle is at rest (ẋ_j = 0) both axes are
the paper's term exactly.
"""
from __future__ import annotations

import math

from .._jit import jit
from ..geometry.vec3 import as_array
from .activation import activation_weight
from .gyroscopic import D_MIN, _gyro

__all__ = ["AXIS_OWN", "AXIS_RELATIVE", "moving_gyroscopic_term", "moving_gyroscopic_sum"]

AXIS_OWN = 0
AXIS_RELATIVE = 1

_EPS = 1e-9


@jit
def moving_gyroscopic_term(v, u, n, d, k_g, v_max, weight, axis):
    """Γẋ_i (3,) N for an obstacle moving at u (3,) m/s; v (3,) own velocity; n (3,) unit
    normal towards the obstacle; d (m); weight in [0, 1]; axis AXIS_*. Perpendicular to v."""
    return as_array(_moving_term(v, u, n, d, k_g, v_max, weight, axis))


@jit(inline="always")
def _moving_term(v, u, n, d, k_g, v_max, weight, axis):
    """:func:`moving_gyroscopic_term` as a 3-tuple (allocation-free)."""
    out = (0.0, 0.0, 0.0)
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed < _EPS or weight <= 0.0:
        return out
    if axis == AXIS_OWN or (u[0] == 0.0 and u[1] == 0.0 and u[2] == 0.0):
        return _gyro(v, n, d, k_g, v_max, weight)
    rx = v[0] - u[0]
    ry = v[1] - u[1]
    rz = v[2] - u[2]
    rs = math.sqrt(rx * rx + ry * ry + rz * rz)
    if rs < _EPS:
        return out
    rx /= rs
    ry /= rs
    rz /= rs
    nr = n[0] * rx + n[1] * ry + n[2] * rz
    # m: the part of n normal to r
    mx = n[0] - nr * rx
    my = n[1] - nr * ry
    mz = n[2] - nr * rz
    ms = math.sqrt(mx * mx + my * my + mz * mz)
    if ms > _EPS:
        wx, wy, wz = -mx / ms, -my / ms, -mz / ms
    else:
        # "turn left" about the world vertical made normal to r (world x if r is vertical)
        if abs(rz) < 0.9:
            ax, ay, az = -rz * rx, -rz * ry, 1.0 - rz * rz
        else:
            ax, ay, az = 1.0 - rx * rx, -rx * ry, -rx * rz
        am = math.sqrt(ax * ax + ay * ay + az * az)
        ax /= am
        ay /= am
        az /= am
        # w = a × r̂
        wx = ay * rz - az * ry
        wy = az * rx - ax * rz
        wz = ax * ry - ay * rx
    # p: w made normal to the own velocity (the force must be ⟂ ẋ_i)
    vx = v[0] / speed
    vy = v[1] / speed
    vz = v[2] / speed
    wv = wx * vx + wy * vy + wz * vz
    px = wx - wv * vx
    py = wy - wv * vy
    pz = wz - wv * vz
    ps = math.sqrt(px * px + py * py + pz * pz)
    if ps <= _EPS:
        # w is along ẋ_i: no perpendicular force helps; fall back on the paper's axis
        return _gyro(v, n, d, k_g, v_max, weight)
    px /= ps
    py /= ps
    pz /= ps
    # c = ẋ̂ × p̂ (unit, ⟂ ẋ), and Γẋ = gain · c × ẋ (= gain ‖ẋ‖ p̂)
    cx = vy * pz - vz * py
    cy = vz * px - vx * pz
    cz = vx * py - vy * px
    gain = weight * k_g * v_max / max(d, D_MIN)  # eq. (7)
    return (gain * (cy * v[2] - cz * v[1]), gain * (cz * v[0] - cx * v[2]), gain * (cx * v[1] - cy * v[0]))


@jit
def moving_gyroscopic_sum(v, normals, distances, velocities, visible, count, k_g, v_max, detection_range,
                          activation, distance_band, heading_band, axis):
    """Σ of :func:`moving_gyroscopic_term` over the first ``count`` entries (unbounded).

    normals (K, 3), distances (K,), velocities (K, 3) of the obstacles (m/s), visible (K,)
    bool. The activation weight of each entry uses cos β = nᵀr/‖r‖, r = v − u.
    Returns (force (3,) N, largest weight).
    """
    f, wmax = _moving_sum(v, normals, distances, velocities, visible, count, k_g, v_max, detection_range,
                          activation, distance_band, heading_band, axis)
    return as_array(f), wmax


@jit(inline="always")
def _moving_sum(v, normals, distances, velocities, visible, count, k_g, v_max, detection_range,
                activation, distance_band, heading_band, axis):
    """:func:`moving_gyroscopic_sum` as ((fx, fy, fz), weight), allocation-free."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    wmax = 0.0
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed < _EPS:
        return (fx, fy, fz), wmax
    for k in range(count):
        if not visible[k]:
            continue
        n = normals[k]
        u = velocities[k]
        rx = v[0] - u[0]
        ry = v[1] - u[1]
        rz = v[2] - u[2]
        rs = math.sqrt(rx * rx + ry * ry + rz * rz)
        if rs < _EPS:
            continue
        cosb = (n[0] * rx + n[1] * ry + n[2] * rz) / rs
        wk = activation_weight(activation, distances[k], cosb, detection_range, distance_band, heading_band)
        if wk > 0.0:
            gx, gy, gz = _moving_term(v, u, n, distances[k], k_g, v_max, wk, axis)
            fx += gx
            fy += gy
            fz += gz
            if wk > wmax:
                wmax = wk
    return (fx, fy, fz), wmax
