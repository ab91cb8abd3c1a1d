"""Desired states: the goal at rest, or a reference trajectory x_r(t) with its derivatives.

Evaluated in the compiled loop; returns x_r and its first four time derivatives (the
"exact" derivative mode of Algorithm 2 needs jerk and snap).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from .._jit import jit

__all__ = ["REF_NONE", "REF_LINE", "REF_CIRCLE", "REF_SPLINE", "pack_reference", "reference_state", "desired_state"]

REF_NONE = 0
REF_LINE = 1
REF_CIRCLE = 2
REF_SPLINE = 3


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
        cs = CubicSpline(ref.times, ref.points, bc_type="clamped")
        n = len(ref.times) - 1
        rec["ref_n"] = n
        rec["ref_t"][: n + 1] = ref.times
        rec["ref_c"][:n] = np.transpose(cs.c, (1, 0, 2))  # (segment, power 3..0, axis)
    rec["ref_prm"] = prm


@jit
def reference_state(rec, t):
    """x_r(t) and its derivatives up to the 4th, each (3,): (x, v, a, jerk, snap)."""
    x = np.zeros(3)
    v = np.zeros(3)
    a = np.zeros(3)
    j = np.zeros(3)
    s = np.zeros(3)
    p = rec.ref_prm
    kind = rec.ref_kind
    if kind == REF_LINE:
        for i in range(3):
            x[i] = p[i] + p[3 + i] * t
            v[i] = p[3 + i]
    elif kind == REF_CIRCLE:
        r = p[9]
        w = p[10]
        th = p[11] + w * t
        c = math.cos(th)
        sn = math.sin(th)
        for i in range(3):
            b1 = p[3 + i]
            b2 = p[6 + i]
            x[i] = p[i] + r * (c * b1 + sn * b2)
            v[i] = r * w * (-sn * b1 + c * b2)
            a[i] = -r * w * w * (c * b1 + sn * b2)
            j[i] = r * w ** 3 * (sn * b1 - c * b2)
            s[i] = r * w ** 4 * (c * b1 + sn * b2)
    elif kind == REF_SPLINE:
        n = rec.ref_n
        tt = rec.ref_t
        if t <= tt[0]:
            for i in range(3):
                x[i] = rec.ref_c[0, 3, i]
        elif t >= tt[n]:
            # hold the end point: evaluate the last segment at its end
            dt = tt[n] - tt[n - 1]
            for i in range(3):
                cc = rec.ref_c[n - 1]
                x[i] = ((cc[0, i] * dt + cc[1, i]) * dt + cc[2, i]) * dt + cc[3, i]
        else:
            k = 0
            while k < n - 1 and t >= tt[k + 1]:
                k += 1
            dt = t - tt[k]
            cc = rec.ref_c[k]
            for i in range(3):
                x[i] = ((cc[0, i] * dt + cc[1, i]) * dt + cc[2, i]) * dt + cc[3, i]
                v[i] = (3.0 * cc[0, i] * dt + 2.0 * cc[1, i]) * dt + cc[2, i]
                a[i] = 6.0 * cc[0, i] * dt + 2.0 * cc[1, i]
                j[i] = 6.0 * cc[0, i]
    return x, v, a, j, s


@jit
def desired_state(rec, t, weight):
    """(x_d, ẋ_d, ẍ_d, x⃛_d, x⁗_d) at time t for an avoidance weight w ∈ [0, 1].

    Without a reference: the goal at rest. With one: x_r(t + w · lookahead) (§III's
    x_d = x_r(t_g)); the caller applies condition (12) to ẋ_d.
    """
    if rec.ref_kind == REF_NONE:
        z = np.zeros(3)
        return rec.goal_pos.copy(), z, z.copy(), z.copy(), z.copy()
    return reference_state(rec, t + weight * rec.lookahead)
