"""Desired states: the goal at rest, or a reference trajectory x_r(t) with its derivatives.

Evaluated in the compiled loop; returns x_r and its first four time derivatives (the
"exact" derivative mode of Algorithm 2 needs jerk and snap).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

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
        # quintic interpolating spline (C⁴), zero velocity and acceleration at both ends
        zero = [(1, 0.0), (2, 0.0)]
        n = len(ref.times) - 1
        rec["ref_n"] = n
        rec["ref_t"][: n + 1] = ref.times
        for axis in range(3):
            spl = make_interp_spline(ref.times, ref.points[:, axis], k=5, bc_type=(zero, zero))
            pp = PPoly.from_spline(spl)
            keep = np.flatnonzero(np.diff(pp.x) > 0.0)
            if keep.size != n or not np.allclose(pp.x[keep], ref.times[:-1]):
                raise ValueError("reference.times: could not build the waypoint spline")
            rec["ref_c"][:n, :, axis] = pp.c[:, keep].T  # (segment, power 5..0)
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
        for i in range(3):
            c5 = cc[0, i]
            c4 = cc[1, i]
            c3 = cc[2, i]
            c2 = cc[3, i]
            c1 = cc[4, i]
            c0 = cc[5, i]
            x[i] = ((((c5 * dt + c4) * dt + c3) * dt + c2) * dt + c1) * dt + c0
            if not hold:
                v[i] = (((5.0 * c5 * dt + 4.0 * c4) * dt + 3.0 * c3) * dt + 2.0 * c2) * dt + c1
                a[i] = ((20.0 * c5 * dt + 12.0 * c4) * dt + 6.0 * c3) * dt + 2.0 * c2
                j[i] = (60.0 * c5 * dt + 24.0 * c4) * dt + 6.0 * c3
                s[i] = 120.0 * c5 * dt + 24.0 * c4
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
