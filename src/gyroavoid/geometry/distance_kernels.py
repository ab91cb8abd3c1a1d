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


@jit
def _local_point_distance(kind, prm, q, closest, grad):
    """Signed distance from local point q to the shape's surface.

    Writes the nearest surface point into ``closest`` and the outward unit normal of the
    signed-distance field at q (pointing from the shape towards q outside, towards the
    nearest face inside) into ``grad``. Returns the signed distance, m.
    """
    if kind == SHAPE_SPHERE:
        r = prm[0]
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
        if n > 1e-12:
            for i in range(3):
                grad[i] = q[i] / n
        else:
            grad[0] = 1.0
            grad[1] = 0.0
            grad[2] = 0.0
        for i in range(3):
            closest[i] = r * grad[i]
        return n - r
    if kind == SHAPE_BOX:
        outside = False
        for i in range(3):
            c = min(max(q[i], -prm[i]), prm[i])
            closest[i] = c
            if c != q[i]:
                outside = True
        if outside:
            d2 = 0.0
            for i in range(3):
                grad[i] = q[i] - closest[i]
                d2 += grad[i] * grad[i]
            d = math.sqrt(d2)
            for i in range(3):
                grad[i] /= d
            return d
        # inside: the nearest face
        best = 0
        depth = prm[0] - abs(q[0])
        for i in range(1, 3):
            di = prm[i] - abs(q[i])
            if di < depth:
                depth = di
                best = i
        for i in range(3):
            closest[i] = q[i]
            grad[i] = 0.0
        s = 1.0 if q[best] >= 0.0 else -1.0
        closest[best] = s * prm[best]
        grad[best] = s
        return -depth
    if kind == SHAPE_CYLINDER:
        r = prm[0]
        hl = prm[1]
        rho = math.sqrt(q[0] * q[0] + q[1] * q[1])
        if rho > 1e-12:
            ux = q[0] / rho
            uy = q[1] / rho
        else:
            ux = 1.0
            uy = 0.0
        if rho <= r and abs(q[2]) <= hl:
            dr = r - rho
            dz = hl - abs(q[2])
            if dr < dz:
                closest[0] = r * ux
                closest[1] = r * uy
                closest[2] = q[2]
                grad[0] = ux
                grad[1] = uy
                grad[2] = 0.0
                return -dr
            s = 1.0 if q[2] >= 0.0 else -1.0
            closest[0] = q[0]
            closest[1] = q[1]
            closest[2] = s * hl
            grad[0] = 0.0
            grad[1] = 0.0
            grad[2] = s
            return -dz
        rc = min(rho, r)
        closest[0] = rc * ux
        closest[1] = rc * uy
        closest[2] = min(max(q[2], -hl), hl)
        d2 = 0.0
        for i in range(3):
            grad[i] = q[i] - closest[i]
            d2 += grad[i] * grad[i]
        d = math.sqrt(d2)
        for i in range(3):
            grad[i] /= d
        return d
    if kind == SHAPE_CAPSULE:
        r = prm[0]
        hl = prm[1]
        sz = min(max(q[2], -hl), hl)
        vx = q[0]
        vy = q[1]
        vz = q[2] - sz
        n = math.sqrt(vx * vx + vy * vy + vz * vz)
        if n > 1e-12:
            grad[0] = vx / n
            grad[1] = vy / n
            grad[2] = vz / n
        else:
            grad[0] = 1.0
            grad[1] = 0.0
            grad[2] = 0.0
        closest[0] = r * grad[0]
        closest[1] = r * grad[1]
        closest[2] = sz + r * grad[2]
        return n - r
    return np.nan


@jit
def point_signed_distance(kind, prm, pos, R, p, closest, grad):
    """Signed distance from world point p (3,) to a posed shape; world-frame outputs.

    ``closest`` (3,) receives the nearest surface point, ``grad`` (3,) the outward unit
    normal at p. Returns the signed distance, m (NaN for unsupported kinds).
    """
    q = np.empty(3)
    for i in range(3):
        q[i] = R[0, i] * (p[0] - pos[0]) + R[1, i] * (p[1] - pos[1]) + R[2, i] * (p[2] - pos[2])
    cl = np.empty(3)
    gl = np.empty(3)
    d = _local_point_distance(kind, prm, q, cl, gl)
    for i in range(3):
        closest[i] = pos[i] + R[i, 0] * cl[0] + R[i, 1] * cl[1] + R[i, 2] * cl[2]
        grad[i] = R[i, 0] * gl[0] + R[i, 1] * gl[1] + R[i, 2] * gl[2]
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
def pair_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, pa, pb, normal):
    """Signed distance between two posed shapes for the pairs of :func:`is_analytic_pair`.

    Writes nearest points ``pa``, ``pb`` (3,) and the unit ``normal`` from A to B (3,).
    Returns the signed distance, m, or NaN when the pair is not handled here.
    """
    grad = np.empty(3)
    if kind_a == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        d = point_signed_distance(kind_b, prm_b, pos_b, R_b, pos_a, pb, grad)
        for i in range(3):
            normal[i] = -grad[i]
            pa[i] = pos_a[i] + prm_a[0] * normal[i]
        return d - prm_a[0]
    if kind_b == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        d = point_signed_distance(kind_a, prm_a, pos_a, R_a, pos_b, pa, grad)
        for i in range(3):
            normal[i] = grad[i]
            pb[i] = pos_b[i] - prm_b[0] * normal[i]
        return d - prm_b[0]
    if kind_a == SHAPE_CAPSULE and kind_b == SHAPE_CAPSULE:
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
    return np.nan
