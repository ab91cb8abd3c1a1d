"""Desired states: the goal at rest, or a reference trajectory x_r(t) with its derivatives.

Evaluated in the compiled loop; returns x_r and its first four time derivatives (the
"exact" derivative mode of Algorithm 2 needs jerk and snap).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ..geometry.vec3 import ZERO3, as_array

__all__ = ["REF_NONE", "REF_LINE", "REF_CIRCLE", "REF_SPLINE", "MAX_WAYPOINTS", "pack_reference", "reference_state",
           "desired_state"]

REF_NONE = 0
REF_LINE = 1
REF_CIRCLE = 2
REF_SPLINE = 3
MAX_WAYPOINTS = 33   # a waypoint reference holds at most this many points (32 spline segments)


def pack_reference(rec, ref) -> None:
    """Fill the reference fields of a VEHICLE_DTYPE record from a spec.Reference (or None)."""
    if ref is None:
        rec["ref_kind"] = REF_NONE
        return
    rec["lookahead"] = ref.lookahead
    prm = np.zeros(rec["ref_prm"].shape)
    if ref.kind == "line":
        rec["ref_kind"] = REF_LINE
        prm[0:3] = ref.start
        prm[3:6] = ref.velocity
    elif ref.kind == "circle":
        rec["ref_kind"] = REF_CIRCLE
        a = ref.axis
        b1 = np.cross(a, [1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.cross(a, [0.0, 1.0, 0.0])
        b1 = np.cross(b1, a)
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(a, b1)
        prm[0:3] = ref.center
        prm[3:6] = b1
        prm[6:9] = b2
        prm[9] = ref.radius
        prm[10] = ref.speed / ref.radius
        prm[11] = ref.phase
    else:
        rec["ref_kind"] = REF_SPLINE
        # quintic interpolating spline (C⁴), zero velocity and acceleration at both ends
        zero = [(1, 0.0), (2, 0.0)]
        n = len(ref.times) - 1
        rec["ref_n"] = n
        rec["ref_t"][: n + 1] = ref.times
        for axis in range(3):
            from scipy.interpolate import PPoly, make_interp_spline  # only waypoint references need it
            spl = make_interp_spline(ref.times, ref.points[:, axis], k=5, bc_type=(zero, zero))
            pp = PPoly.from_spline(spl)
            keep = np.flatnonzero(np.diff(pp.x) > 0.0)
            if keep.size != n or not np.allclose(pp.x[keep], ref.times[:-1]):
                raise ValueError("reference.times: could not build the waypoint spline")
            rec["ref_c"][:n, :, axis] = pp.c[:, keep].T  # (segment, power 5..0)
    rec["ref_prm"] = prm


@jit(inline="always")
def _reference_state(rec, t):
    """x_r(t) and its derivatives up to the 4th as five 3-tuples (x, v, a, jerk, snap); the
    zero reference (REF_NONE) gives zeros. Allocation-free: the per-step form."""
    x0 = x1 = x2 = v0 = v1 = v2 = a0 = a1 = a2 = j0 = j1 = j2 = s0 = s1 = s2 = 0.0
    p = rec.ref_prm
    kind = rec.ref_kind
    if kind == REF_LINE:
        x0, x1, x2 = p[0] + p[3] * t, p[1] + p[4] * t, p[2] + p[5] * t
        v0, v1, v2 = p[3], p[4], p[5]
    elif kind == REF_CIRCLE:
        r = p[9]
        w = p[10]
        th = p[11] + w * t
        c = math.cos(th)
        sn = math.sin(th)
        # x = centre + r (cos θ b₁ + sin θ b₂) and its derivatives, component by component
        u0, u1, u2 = c * p[3] + sn * p[6], c * p[4] + sn * p[7], c * p[5] + sn * p[8]   # radial
        q0, q1, q2 = -sn * p[3] + c * p[6], -sn * p[4] + c * p[7], -sn * p[5] + c * p[8]  # tangential
        x0, x1, x2 = p[0] + r * u0, p[1] + r * u1, p[2] + r * u2
        v0, v1, v2 = r * w * q0, r * w * q1, r * w * q2
        a0, a1, a2 = -r * w * w * u0, -r * w * w * u1, -r * w * w * u2
        j0, j1, j2 = -r * w ** 3 * q0, -r * w ** 3 * q1, -r * w ** 3 * q2
        s0, s1, s2 = r * w ** 4 * u0, r * w ** 4 * u1, r * w ** 4 * u2
    elif kind == REF_SPLINE:
        n = rec.ref_n
        tt = rec.ref_t
        if t <= tt[0]:
            k = 0
            dt = 0.0
            hold = True
        elif t >= tt[n]:
            k = n - 1
            dt = tt[n] - tt[n - 1]
            hold = True
        else:
            k = 0
            while k < n - 1 and t >= tt[k + 1]:
                k += 1
            dt = t - tt[k]
            hold = False
        cc = rec.ref_c[k]
        x0, v0, a0, j0, s0 = _quintic(cc, 0, dt, hold)
        x1, v1, a1, j1, s1 = _quintic(cc, 1, dt, hold)
        x2, v2, a2, j2, s2 = _quintic(cc, 2, dt, hold)
    return (x0, x1, x2), (v0, v1, v2), (a0, a1, a2), (j0, j1, j2), (s0, s1, s2)


@jit(inline="always")
def _quintic(cc, i, dt, hold):
    """Value and four derivatives of segment polynomial column i (powers 5..0) at dt."""
    c5 = cc[0, i]
    c4 = cc[1, i]
    c3 = cc[2, i]
    c2 = cc[3, i]
    c1 = cc[4, i]
    c0 = cc[5, i]
    x = ((((c5 * dt + c4) * dt + c3) * dt + c2) * dt + c1) * dt + c0
    if hold:
        return x, 0.0, 0.0, 0.0, 0.0
    return (x, (((5.0 * c5 * dt + 4.0 * c4) * dt + 3.0 * c3) * dt + 2.0 * c2) * dt + c1,
            ((20.0 * c5 * dt + 12.0 * c4) * dt + 6.0 * c3) * dt + 2.0 * c2,
            (60.0 * c5 * dt + 24.0 * c4) * dt + 6.0 * c3, 120.0 * c5 * dt + 24.0 * c4)


@jit
def reference_state(rec, t):
    """x_r(t) and its derivatives up to the 4th, each (3,) array: (x, v, a, jerk, snap)."""
    x, v, a, j, s = _reference_state(rec, t)
    return as_array(x), as_array(v), as_array(a), as_array(j), as_array(s)


@jit(inline="always")
def desired_state(rec, t, weight):
    """(x_d, ẋ_d, ẍ_d, x⃛_d, x⁗_d) at time t for an avoidance weight w ∈ [0, 1], as 3-tuples.

    Without a reference: the goal at rest. With one: x_r(t + w · lookahead) (§III's
    x_d = x_r(t_g)); the caller applies condition (12) to ẋ_d.
    """
    if rec.ref_kind == REF_NONE:
        g = rec.goal_pos
        return (g[0], g[1], g[2]), ZERO3, ZERO3, ZERO3, ZERO3
    return _reference_state(rec, t + weight * rec.lookahead)
