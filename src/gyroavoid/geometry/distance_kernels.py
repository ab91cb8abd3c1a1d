"""Closed-form signed distances for the common shape pairs (the fast path of eq. 5).

Pairs with a sphere on either side (sphere–sphere, –box, –cylinder, –capsule) and
capsule–capsule are computed here exactly, without a library call; every other pair goes
through coal (:mod:`gyroavoid.geometry.proximity`). ``tests/test_distance_kernels.py``
checks each pair against coal.

Conventions (same as coal): the signed distance is negative in penetration (then its
magnitude is the penetration depth); ``normal`` is the unit vector from shape A towards
shape B; ``pa``/``pb`` are the nearest (or deepest) points on A and B, world frame, m.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from .shapes import SHAPE_BOX, SHAPE_CAPSULE, SHAPE_CYLINDER, SHAPE_SPHERE

__all__ = ["is_analytic_pair", "point_signed_distance", "pair_signed_distance"]


@jit
def is_analytic_pair(kind_a, kind_b):
    """True when :func:`pair_signed_distance` handles this pair of shape kinds."""
    simple = (kind_b == SHAPE_SPHERE or kind_b == SHAPE_BOX or kind_b == SHAPE_CYLINDER
              or kind_b == SHAPE_CAPSULE)
    simple_a = (kind_a == SHAPE_SPHERE or kind_a == SHAPE_BOX or kind_a == SHAPE_CYLINDER
                or kind_a == SHAPE_CAPSULE)
    if kind_a == SHAPE_SPHERE and simple:
        return True
    if kind_b == SHAPE_SPHERE and simple_a:
        return True
    return kind_a == SHAPE_CAPSULE and kind_b == SHAPE_CAPSULE


@jit(inline="always")
def _unit(x, y, z, fx, fy, fz):
    """(x, y, z) normalised, or the fallback direction (fx, fy, fz) when it is ~zero."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > 1e-12:
        return x / n, y / n, z / n, n
    return fx, fy, fz, n


@jit(inline="always")
def _local_point_distance(kind, prm, q0, q1, q2):
    """Signed distance from the local point q to the shape's surface.

    Returns (d, c0, c1, c2, g0, g1, g2): the signed distance (m), the nearest surface point c,
    and the outward unit normal g of the signed-distance field at q (from the shape towards q
    outside, towards the nearest face inside). NaN distance for unsupported kinds.
    """
    if kind == SHAPE_SPHERE:
        g0, g1, g2, n = _unit(q0, q1, q2, 1.0, 0.0, 0.0)
        r = prm[0]
        return n - r, r * g0, r * g1, r * g2, g0, g1, g2
    if kind == SHAPE_BOX:
        c0 = min(max(q0, -prm[0]), prm[0])
        c1 = min(max(q1, -prm[1]), prm[1])
        c2 = min(max(q2, -prm[2]), prm[2])
        if c0 != q0 or c1 != q1 or c2 != q2:
            g0, g1, g2, d = _unit(q0 - c0, q1 - c1, q2 - c2, 1.0, 0.0, 0.0)
            return d, c0, c1, c2, g0, g1, g2
        # inside: the nearest face
        d0 = prm[0] - abs(q0)
        d1 = prm[1] - abs(q1)
        d2 = prm[2] - abs(q2)
        if d0 <= d1 and d0 <= d2:
            s = 1.0 if q0 >= 0.0 else -1.0
            return -d0, s * prm[0], q1, q2, s, 0.0, 0.0
        if d1 <= d2:
            s = 1.0 if q1 >= 0.0 else -1.0
            return -d1, q0, s * prm[1], q2, 0.0, s, 0.0
        s = 1.0 if q2 >= 0.0 else -1.0
        return -d2, q0, q1, s * prm[2], 0.0, 0.0, s
    if kind == SHAPE_CYLINDER:
        r = prm[0]
        hl = prm[1]
        ux, uy, _, rho = _unit(q0, q1, 0.0, 1.0, 0.0, 0.0)
        if rho <= r and abs(q2) <= hl:
            dr = r - rho
            dz = hl - abs(q2)
            if dr < dz:
                return -dr, r * ux, r * uy, q2, ux, uy, 0.0
            s = 1.0 if q2 >= 0.0 else -1.0
            return -dz, q0, q1, s * hl, 0.0, 0.0, s
        rc = min(rho, r)
        c0 = rc * ux
        c1 = rc * uy
        c2 = min(max(q2, -hl), hl)
        g0, g1, g2, d = _unit(q0 - c0, q1 - c1, q2 - c2, 1.0, 0.0, 0.0)
        return d, c0, c1, c2, g0, g1, g2
    if kind == SHAPE_CAPSULE:
        r = prm[0]
        hl = prm[1]
        sz = min(max(q2, -hl), hl)
        g0, g1, g2, n = _unit(q0, q1, q2 - sz, 1.0, 0.0, 0.0)
        return n - r, r * g0, r * g1, sz + r * g2, g0, g1, g2
    return np.nan, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0


@jit(inline="always")
def point_signed_distance(kind, prm, pos, R, p, closest, grad):
    """Signed distance from world point p (3,) to a posed shape; world-frame outputs.

    ``closest`` (3,) receives the nearest surface point, ``grad`` (3,) the outward unit
    normal at p. Returns the signed distance, m (NaN for unsupported kinds).
    """
    e0 = p[0] - pos[0]
    e1 = p[1] - pos[1]
    e2 = p[2] - pos[2]
    q0 = R[0, 0] * e0 + R[1, 0] * e1 + R[2, 0] * e2
    q1 = R[0, 1] * e0 + R[1, 1] * e1 + R[2, 1] * e2
    q2 = R[0, 2] * e0 + R[1, 2] * e1 + R[2, 2] * e2
    d, c0, c1, c2, g0, g1, g2 = _local_point_distance(kind, prm, q0, q1, q2)
    for i in range(3):
        closest[i] = pos[i] + R[i, 0] * c0 + R[i, 1] * c1 + R[i, 2] * c2
        grad[i] = R[i, 0] * g0 + R[i, 1] * g1 + R[i, 2] * g2
    return d


@jit
def _segment_closest(p1, d1, p2, d2):
    """Parameters (s, t) in [0, 1]² of the closest points p1 + s d1 and p2 + t d2."""
    r0 = p1[0] - p2[0]
    r1 = p1[1] - p2[1]
    r2 = p1[2] - p2[2]
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r0 + d2[1] * r1 + d2[2] * r2
    c = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    den = a * e - b * b
    if den > 1e-14 * a * e:
        s = min(max((b * f - c * e) / den, 0.0), 1.0)
    else:
        s = 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t = 0.0
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t = 1.0
        s = min(max((b - c) / a, 0.0), 1.0)
    return s, t


@jit
def _capsule_capsule(prm_a, pos_a, R_a, prm_b, pos_b, R_b, pa, pb, normal):
    """Capsule–capsule: closest points of the core segments, minus both radii."""
    p1 = np.empty(3)
    d1 = np.empty(3)
    p2 = np.empty(3)
    d2 = np.empty(3)
    for i in range(3):
        p1[i] = pos_a[i] - prm_a[1] * R_a[i, 2]
        d1[i] = 2.0 * prm_a[1] * R_a[i, 2]
        p2[i] = pos_b[i] - prm_b[1] * R_b[i, 2]
        d2[i] = 2.0 * prm_b[1] * R_b[i, 2]
    s, t = _segment_closest(p1, d1, p2, d2)
    ca = np.empty(3)
    cb = np.empty(3)
    n2 = 0.0
    for i in range(3):
        ca[i] = p1[i] + s * d1[i]
        cb[i] = p2[i] + t * d2[i]
        normal[i] = cb[i] - ca[i]
        n2 += normal[i] * normal[i]
    n = math.sqrt(n2)
    if n > 1e-12:
        for i in range(3):
            normal[i] /= n
    else:
        # Core segments intersect: separate along their common perpendicular.
        normal[0] = d1[1] * d2[2] - d1[2] * d2[1]
        normal[1] = d1[2] * d2[0] - d1[0] * d2[2]
        normal[2] = d1[0] * d2[1] - d1[1] * d2[0]
        m = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
        if m < 1e-12:
            normal[0] = R_a[0, 0]
            normal[1] = R_a[1, 0]
            normal[2] = R_a[2, 0]
        else:
            for i in range(3):
                normal[i] /= m
    for i in range(3):
        pa[i] = ca[i] + prm_a[0] * normal[i]
        pb[i] = cb[i] - prm_b[0] * normal[i]
    return n - prm_a[0] - prm_b[0]


@jit
def pair_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, pa, pb, normal):
    """Signed distance between two posed shapes for the pairs of :func:`is_analytic_pair`.

    Writes nearest points ``pa``, ``pb`` (3,) and the unit ``normal`` from A to B (3,).
    Returns the signed distance, m, or NaN when the pair is not handled here.
    """
    if kind_a == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        d = point_signed_distance(kind_b, prm_b, pos_b, R_b, pos_a, pb, normal)
        for i in range(3):
            normal[i] = -normal[i]          # grad of B's field points away from B: flip to A → B
            pa[i] = pos_a[i] + prm_a[0] * normal[i]
        return d - prm_a[0]
    if kind_b == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        d = point_signed_distance(kind_a, prm_a, pos_a, R_a, pos_b, pa, normal)
        for i in range(3):
            pb[i] = pos_b[i] - prm_b[0] * normal[i]
        return d - prm_b[0]
    if kind_a == SHAPE_CAPSULE and kind_b == SHAPE_CAPSULE:
        return _capsule_capsule(prm_a, pos_a, R_a, prm_b, pos_b, R_b, pa, pb, normal)
    return np.nan
