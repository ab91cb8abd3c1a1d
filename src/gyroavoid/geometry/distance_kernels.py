"""Closed-form signed distances for the common shape pairs (the fast path of eq. 5).

Pairs with a sphere on either side (sphere–sphere, –box, –cylinder, –capsule) and
capsule–capsule are computed here exactly, without a library call; every other pair of
convex shapes goes through the compiled GJK/EPA of :mod:`gyroavoid.geometry.gjk`
(``compiled_pair_distance`` picks; docs/distances.md), and coal
(:mod:`gyroavoid.geometry.proximity`) stays the reference. ``tests/test_distance_kernels.py``
checks each pair against coal.

Conventions (same as coal): the signed distance is negative in penetration (then its
magnitude is the penetration depth); ``normal`` is the unit vector from shape A towards
shape B; ``pa``/``pb`` are the nearest (or deepest) points on A and B, world frame, m.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from .shapes import SHAPE_BOX, SHAPE_CAPSULE, SHAPE_CYLINDER, SHAPE_HALFSPACE, SHAPE_SPHERE

__all__ = ["is_analytic_pair", "point_signed_distance", "pair_signed_distance"]


@jit(inline="always")
def is_analytic_pair(kind_a, kind_b):
    """True when :func:`pair_signed_distance` handles this pair of shape kinds."""
    simple = (kind_b == SHAPE_SPHERE or kind_b == SHAPE_BOX or kind_b == SHAPE_CYLINDER
              or kind_b == SHAPE_CAPSULE)
    simple_a = (kind_a == SHAPE_SPHERE or kind_a == SHAPE_BOX or kind_a == SHAPE_CYLINDER
                or kind_a == SHAPE_CAPSULE)
    if kind_a == SHAPE_SPHERE and (simple or kind_b == SHAPE_HALFSPACE):
        return True
    if kind_b == SHAPE_SPHERE and (simple_a or kind_a == SHAPE_HALFSPACE):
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
    if kind == SHAPE_HALFSPACE:      # z ≤ 0: the height, the foot point, the normal +z
        return q2, q0, q1, 0.0, 0.0, 0.0, 1.0
    if kind == SHAPE_CAPSULE:
        r = prm[0]
        hl = prm[1]
        sz = min(max(q2, -hl), hl)
        g0, g1, g2, n = _unit(q0, q1, q2 - sz, 1.0, 0.0, 0.0)
        return n - r, r * g0, r * g1, sz + r * g2, g0, g1, g2
    return np.nan, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0


@jit(inline="always")
def _field_at(kind, prm, pos, R, p):
    """Signed-distance field of a posed shape at world point p, all as scalars (no arrays):
    (d, nearest surface point c (3), outward unit normal g (3)), world frame. pos, p:
    3-sequences; R: 9-sequence (row-major rotation); prm: the shape's kernel parameters."""
    e0 = p[0] - pos[0]
    e1 = p[1] - pos[1]
    e2 = p[2] - pos[2]
    q0 = R[0] * e0 + R[3] * e1 + R[6] * e2
    q1 = R[1] * e0 + R[4] * e1 + R[7] * e2
    q2 = R[2] * e0 + R[5] * e1 + R[8] * e2
    d, c0, c1, c2, g0, g1, g2 = _local_point_distance(kind, prm, q0, q1, q2)
    return (d, pos[0] + R[0] * c0 + R[1] * c1 + R[2] * c2, pos[1] + R[3] * c0 + R[4] * c1 + R[5] * c2,
            pos[2] + R[6] * c0 + R[7] * c1 + R[8] * c2,
            R[0] * g0 + R[1] * g1 + R[2] * g2, R[3] * g0 + R[4] * g1 + R[5] * g2, R[6] * g0 + R[7] * g1 + R[8] * g2)


@jit(inline="always")
def _t3(a):
    return (a[0], a[1], a[2])


@jit(inline="always")
def _t4(a):
    return (a[0], a[1], a[2], a[3])


@jit(inline="always")
def _t9(R):
    return (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])


@jit(inline="always")
def point_signed_distance(kind, prm, pos, R, p, closest, grad):
    """Signed distance from world point p (3,) to a posed shape; world-frame outputs.

    ``closest`` (3,) receives the nearest surface point, ``grad`` (3,) the outward unit
    normal at p. Returns the signed distance, m (NaN for unsupported kinds).
    """
    d, c0, c1, c2, g0, g1, g2 = _field_at(kind, _t4(prm), _t3(pos), _t9(R), _t3(p))
    closest[0], closest[1], closest[2] = c0, c1, c2
    grad[0], grad[1], grad[2] = g0, g1, g2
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


@jit(inline="always")
def _capsule_capsule(prm_a, pos_a, R_a, prm_b, pos_b, R_b):
    """Capsule–capsule: closest points of the core segments, minus both radii.
    Returns (d, normal A → B (3-tuple), nearest point on A, nearest point on B)."""
    ha = prm_a[1]
    hb = prm_b[1]
    p1 = (pos_a[0] - ha * R_a[2], pos_a[1] - ha * R_a[5], pos_a[2] - ha * R_a[8])
    d1 = (2.0 * ha * R_a[2], 2.0 * ha * R_a[5], 2.0 * ha * R_a[8])
    p2 = (pos_b[0] - hb * R_b[2], pos_b[1] - hb * R_b[5], pos_b[2] - hb * R_b[8])
    d2 = (2.0 * hb * R_b[2], 2.0 * hb * R_b[5], 2.0 * hb * R_b[8])
    s, t = _segment_closest(p1, d1, p2, d2)
    ca = (p1[0] + s * d1[0], p1[1] + s * d1[1], p1[2] + s * d1[2])
    cb = (p2[0] + t * d2[0], p2[1] + t * d2[1], p2[2] + t * d2[2])
    nx = cb[0] - ca[0]
    ny = cb[1] - ca[1]
    nz = cb[2] - ca[2]
    n = math.sqrt(nx * nx + ny * ny + nz * nz)
    if n > 1e-12:
        nx /= n
        ny /= n
        nz /= n
    else:
        # Core segments intersect: separate along their common perpendicular.
        nx = d1[1] * d2[2] - d1[2] * d2[1]
        ny = d1[2] * d2[0] - d1[0] * d2[2]
        nz = d1[0] * d2[1] - d1[1] * d2[0]
        m = math.sqrt(nx * nx + ny * ny + nz * nz)
        if m < 1e-12:
            nx = R_a[0]
            ny = R_a[3]
            nz = R_a[6]
        else:
            nx /= m
            ny /= m
            nz /= m
    ra = prm_a[0]
    rb = prm_b[0]
    return (n - ra - rb, (nx, ny, nz), (ca[0] + ra * nx, ca[1] + ra * ny, ca[2] + ra * nz),
            (cb[0] - rb * nx, cb[1] - rb * ny, cb[2] - rb * nz))


@jit(inline="always")
def _sphere_field_pair(kind, field_prm, field_pos, field_R, centre, r, a_sphere, pa, pb, normal):
    """A sphere (centre, radius r, m) against the posed shape ``kind`` of the other side: that
    shape's field at the sphere's centre, less the radius. ``a_sphere``: the sphere is side A.
    Writes pa, pb, normal (A → B) as :func:`pair_signed_distance`; returns the distance, m."""
    d, c0, c1, c2, g0, g1, g2 = _field_at(kind, field_prm, field_pos, field_R, centre)
    s0 = centre[0] - r * g0   # nearest point on the sphere
    s1 = centre[1] - r * g1
    s2 = centre[2] - r * g2
    if a_sphere:   # the gradient points away from the field's shape: flip it to A → B
        normal[0], normal[1], normal[2] = -g0, -g1, -g2
        pa[0], pa[1], pa[2] = s0, s1, s2
        pb[0], pb[1], pb[2] = c0, c1, c2
    else:
        normal[0], normal[1], normal[2] = g0, g1, g2
        pa[0], pa[1], pa[2] = c0, c1, c2
        pb[0], pb[1], pb[2] = s0, s1, s2
    return d - r


@jit(inline="always")
def pair_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, pa, pb, normal):
    """Signed distance between two posed shapes for the pairs of :func:`is_analytic_pair`.

    Writes nearest points ``pa``, ``pb`` (3,) and the unit ``normal`` from A to B (3,).
    Returns the signed distance, m, or NaN when the pair is not handled here.

    With a sphere on one side the answer is the other shape's distance field at the sphere's
    centre, less the radius: one field evaluation. Written as scalar code with one branch per
    side the sphere is on (a sphere–sphere pair, the commonest, with the kind a constant, so
    that the compiler drops the other shapes' kernels), and inlined into the loop: each of
    these measurably cut its cost there (``python -m benchmarks.breakdown``, the obstacle
    part; a sphere–sphere pair 93 → 23 ns in the loop of ``measure_vehicle_obstacles``).
    """
    if kind_a == SHAPE_SPHERE and kind_b == SHAPE_SPHERE:
        return _sphere_field_pair(SHAPE_SPHERE, _t4(prm_b), _t3(pos_b), _t9(R_b), _t3(pos_a), prm_a[0], True,
                                  pa, pb, normal)
    if kind_a == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        return _sphere_field_pair(kind_b, _t4(prm_b), _t3(pos_b), _t9(R_b), _t3(pos_a), prm_a[0], True,
                                  pa, pb, normal)
    if kind_b == SHAPE_SPHERE and is_analytic_pair(kind_a, kind_b):
        return _sphere_field_pair(kind_a, _t4(prm_a), _t3(pos_a), _t9(R_a), _t3(pos_b), prm_b[0], False,
                                  pa, pb, normal)
    if kind_a == SHAPE_CAPSULE and kind_b == SHAPE_CAPSULE:
        dist, n, p_a, p_b = _capsule_capsule(_t4(prm_a), _t3(pos_a), _t9(R_a), _t4(prm_b), _t3(pos_b), _t9(R_b))
    else:
        dist, n, p_a, p_b = np.nan, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for i in range(3):
        normal[i] = n[i]
        pa[i] = p_a[i]
        pb[i] = p_b[i]
    return dist
