"""Signed distance between any two convex shapes by GJK and EPA, compiled (the general path of eq. 5).

The closed-form kernels of :mod:`gyroavoid.geometry.distance_kernels` answer the pairs they
have a formula for (a sphere on either side, capsule–capsule); every other pair of convex
shapes — box–box, box–cylinder, hexagonal prisms and other convex hulls, cylinders,
ellipsoids — is answered here, inside the compiled loop, with no Python call. coal stays the
reference (``tests/test_gjk.py`` compares 100,000 random pose pairs per shape pair with it)
and the fallback for shapes that are not convex. Method and tolerances: ``docs/distances.md``.

Method:

- Each shape is a support mapping ``s(d) = argmax_{x ∈ S} d·x`` in its own frame (box,
  cylinder, ellipsoid, convex hull by its vertex table); a sphere is a point and a capsule a
  segment, each inflated by its radius, and their distance is the core's minus the radius
  (exact for convex sets; coal does the same).
- GJK (Gilbert, Johnson & Keerthi 1988, in van den Bergen's form, 1999) on the Minkowski
  difference D = A − B, written in A's frame, finds the point v of D nearest the origin:
  distance |v|, normal −v/|v| from A to B, nearest points from v's barycentric coordinates.
  It stops when the duality gap |v|² − v·w ≤ 1e-13 |v|² (w: the support point of D along
  −v; the distance is then exact to 5e-14 relative), when w repeats, or after 128 iterations.
- EPA (van den Bergen 2001) when the origin lies in D (penetration or contact): the polytope
  of GJK's final simplex is expanded towards the boundary of D until the face nearest the
  origin is on it (support gap ≤ 1e-12 m relative to the shapes' size): depth, normal
  (that face's outward normal, from A to B), witness points. Simplices that do not enclose
  the origin (touching: GJK stops on a point, segment or triangle through it) are blown up
  to a tetrahedron first.

For polytopes both stages terminate on the exact answer (to round-off). For curved shapes
(cylinder, ellipsoid) GJK converges linearly and EPA's polytope has at most ``EPA_MAX_VERTS``
vertices: the depth of a deep penetration of two curved shapes is then approximate
(docs/distances.md states the tolerance measured against coal).

Everything is allocation-free (``@hot``): the caller passes the workspaces ``work``
(:data:`WORK_ROWS`, 10) floats and ``iwork`` (:data:`IWORK_ROWS`, 3) ints
(:func:`new_workspace`). Convex hulls read their vertices from a table ``verts`` (V, 3), m,
in the shape's frame: the hull's ``prm`` holds (first row, number of rows, 0, 0).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import hot, jit
from .distance_kernels import is_analytic_pair, pair_signed_distance
from .shapes import SHAPE_BOX, SHAPE_CAPSULE, SHAPE_CONVEX, SHAPE_CYLINDER, SHAPE_ELLIPSOID, SHAPE_SPHERE

__all__ = ["EPA_MAX_VERTS", "EPA_MAX_FACES", "WORK_ROWS", "IWORK_ROWS", "new_workspace", "is_convex_kind",
           "is_compiled_pair", "support_local", "gjk_signed_distance", "compiled_pair_distance",
           "convex_signed_distance"]

GJK_MAX_ITER = 128       # GJK iterations (polytopes need a few; curved shapes converge linearly)
GJK_REL_GAP = 1e-13      # stop when |v|² − v·w ≤ GJK_REL_GAP |v|²
EPA_MAX_VERTS = 128      # EPA polytope vertices
EPA_MAX_FACES = 2 * EPA_MAX_VERTS
EPA_MAX_EDGES = 128      # horizon edges of one expansion
EPA_REL_GAP = 1e-12      # stop when the support point is within EPA_REL_GAP × size of the nearest face
TOUCH_REL = 1e-13        # |v| below TOUCH_REL × size: the shapes touch, EPA decides the sign
# work rows: [0, EPA_MAX_VERTS) vertices (w, a, b in A's frame, λ); then faces (n, distance)
WORK_ROWS = EPA_MAX_VERTS + EPA_MAX_FACES
# iwork rows: [0, EPA_MAX_FACES) faces (vertex rows); then horizon edges (from, to, -)
IWORK_ROWS = EPA_MAX_FACES + EPA_MAX_EDGES


def new_workspace() -> tuple[np.ndarray, np.ndarray]:
    """The workspaces of :func:`gjk_signed_distance`: ((WORK_ROWS, 10) float, (IWORK_ROWS, 3) int)."""
    return np.zeros((WORK_ROWS, 10)), np.zeros((IWORK_ROWS, 3), np.int64)


@jit(inline="always")
def is_convex_kind(kind):
    """True for the shape kinds this module measures (every built-in shape)."""
    return (kind == SHAPE_SPHERE or kind == SHAPE_BOX or kind == SHAPE_CYLINDER or kind == SHAPE_CAPSULE
            or kind == SHAPE_ELLIPSOID or kind == SHAPE_CONVEX)


@jit(inline="always")
def is_compiled_pair(kind_a, kind_b):
    """True when :func:`compiled_pair_distance` measures this pair of shape kinds (closed form
    or GJK/EPA); False means coal must measure it from Python (a half-space against a
    non-sphere: its support is unbounded)."""
    return (is_convex_kind(kind_a) and is_convex_kind(kind_b)) or is_analytic_pair(kind_a, kind_b)


@jit(inline="always")
def _core_radius(kind, prm):
    """Radius by which the support core is inflated: sphere and capsule radius, else 0, m."""
    if kind == SHAPE_SPHERE or kind == SHAPE_CAPSULE:
        return prm[0]
    return 0.0


@jit(inline="always")
def support_local(kind, prm, verts, dx, dy, dz):
    """A point of the shape's core extreme along local direction d (any length, may be zero), m.

    Sphere: its centre; capsule: an end of its core segment; box, cylinder, ellipsoid: the
    shape; convex hull: the vertex of rows prm[0] … prm[0] + prm[1] − 1 of ``verts`` with the
    largest d·x (the first one on ties).
    """
    if kind == SHAPE_BOX:
        return (prm[0] if dx >= 0.0 else -prm[0], prm[1] if dy >= 0.0 else -prm[1],
                prm[2] if dz >= 0.0 else -prm[2])
    if kind == SHAPE_CONVEX:
        v0 = int(prm[0])
        nv = int(prm[1])
        best = v0
        hb = verts[v0, 0] * dx + verts[v0, 1] * dy + verts[v0, 2] * dz
        for k in range(v0 + 1, v0 + nv):
            h = verts[k, 0] * dx + verts[k, 1] * dy + verts[k, 2] * dz
            if h > hb:
                hb = h
                best = k
        return verts[best, 0], verts[best, 1], verts[best, 2]
    if kind == SHAPE_CYLINDER:
        z = prm[1] if dz >= 0.0 else -prm[1]
        rho = math.sqrt(dx * dx + dy * dy)
        if rho > 0.0:
            return prm[0] * dx / rho, prm[0] * dy / rho, z
        return 0.0, 0.0, z
    if kind == SHAPE_ELLIPSOID:
        ax = prm[0] * dx
        ay = prm[1] * dy
        az = prm[2] * dz
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if n > 0.0:
            return prm[0] * ax / n, prm[1] * ay / n, prm[2] * az / n
        return prm[0], 0.0, 0.0
    if kind == SHAPE_CAPSULE:
        return 0.0, 0.0, prm[1] if dz >= 0.0 else -prm[1]
    return 0.0, 0.0, 0.0


@jit(inline="always")
def _support_d(ka, pa, kb, pb, verts, Q, p, dx, dy, dz, work, row):
    """Support point of D = A − B along d (A's frame): writes w, a, b into ``work[row]``.
    B sits at p with rotation Q (B's frame → A's frame)."""
    a0, a1, a2 = support_local(ka, pa, verts, dx, dy, dz)
    # B's support along −d, in B's frame: −Qᵀ d
    ex = -(Q[0] * dx + Q[3] * dy + Q[6] * dz)
    ey = -(Q[1] * dx + Q[4] * dy + Q[7] * dz)
    ez = -(Q[2] * dx + Q[5] * dy + Q[8] * dz)
    c0, c1, c2 = support_local(kb, pb, verts, ex, ey, ez)
    b0 = p[0] + Q[0] * c0 + Q[1] * c1 + Q[2] * c2
    b1 = p[1] + Q[3] * c0 + Q[4] * c1 + Q[5] * c2
    b2 = p[2] + Q[6] * c0 + Q[7] * c1 + Q[8] * c2
    work[row, 0] = a0 - b0
    work[row, 1] = a1 - b1
    work[row, 2] = a2 - b2
    work[row, 3] = a0
    work[row, 4] = a1
    work[row, 5] = a2
    work[row, 6] = b0
    work[row, 7] = b1
    work[row, 8] = b2


@jit(inline="always")
def _copy_row(work, dst, src):
    if dst != src:
        for c in range(10):
            work[dst, c] = work[src, c]


@jit(inline="always")
def _dot_rows(work, i, j):
    return work[i, 0] * work[j, 0] + work[i, 1] * work[j, 1] + work[i, 2] * work[j, 2]


@hot
def _closest_segment(work, ia, ib):
    """Nearest point to the origin on the segment of rows ia, ib: (t, v): λ = (1 − t, t)."""
    ex = work[ib, 0] - work[ia, 0]
    ey = work[ib, 1] - work[ia, 1]
    ez = work[ib, 2] - work[ia, 2]
    ee = ex * ex + ey * ey + ez * ez
    t = 0.0
    if ee > 0.0:
        t = -(work[ia, 0] * ex + work[ia, 1] * ey + work[ia, 2] * ez) / ee
        t = min(max(t, 0.0), 1.0)
    return t, (work[ia, 0] + t * ex, work[ia, 1] + t * ey, work[ia, 2] + t * ez)


@hot
def _closest_triangle(work, ia, ib, ic):
    """Nearest point to the origin on the triangle of rows ia, ib, ic (Ericson's Voronoi-region
    test, "Real-Time Collision Detection" §5.1.5). Returns (λa, λb, λc, v (3-tuple))."""
    a = (work[ia, 0], work[ia, 1], work[ia, 2])
    b = (work[ib, 0], work[ib, 1], work[ib, 2])
    c = (work[ic, 0], work[ic, 1], work[ic, 2])
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ac = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    d1 = -(ab[0] * a[0] + ab[1] * a[1] + ab[2] * a[2])
    d2 = -(ac[0] * a[0] + ac[1] * a[1] + ac[2] * a[2])
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0, a
    d3 = -(ab[0] * b[0] + ab[1] * b[1] + ab[2] * b[2])
    d4 = -(ac[0] * b[0] + ac[1] * b[1] + ac[2] * b[2])
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0, b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return 1.0 - t, t, 0.0, (a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2])
    d5 = -(ab[0] * c[0] + ab[1] * c[1] + ab[2] * c[2])
    d6 = -(ac[0] * c[0] + ac[1] * c[1] + ac[2] * c[2])
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0, c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return 1.0 - t, 0.0, t, (a[0] + t * ac[0], a[1] + t * ac[1], a[2] + t * ac[2])
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - t, t, (b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]), b[2] + t * (c[2] - b[2]))
    den = va + vb + vc
    if not den > 0.0:   # degenerate (collinear) triangle: the nearest of its edges
        t1, v1 = _closest_segment(work, ia, ib)
        t2, v2 = _closest_segment(work, ia, ic)
        t3, v3 = _closest_segment(work, ib, ic)
        n1 = v1[0] * v1[0] + v1[1] * v1[1] + v1[2] * v1[2]
        n2 = v2[0] * v2[0] + v2[1] * v2[1] + v2[2] * v2[2]
        n3 = v3[0] * v3[0] + v3[1] * v3[1] + v3[2] * v3[2]
        if n1 <= n2 and n1 <= n3:
            return 1.0 - t1, t1, 0.0, v1
        if n2 <= n3:
            return 1.0 - t2, 0.0, t2, v2
        return 0.0, 1.0 - t3, t3, v3
    lb = vb / den
    lc = vc / den
    # inside the face: the point from its barycentric coordinates (a point of the triangle, so
    # never nearer the origin than D allows; its direction, when |v| is round-off small, comes
    # from the plane's normal in _normal_of)
    return 1.0 - lb - lc, lb, lc, (a[0] + lb * ab[0] + lc * ac[0], a[1] + lb * ab[1] + lc * ac[1],
                                   a[2] + lb * ab[2] + lc * ac[2])


@jit(inline="always")
def _keep(work, n, la, lb, lc, ld):
    """Keep the rows of the simplex with λ > 0 (in order, compacted to the front); returns the count."""
    lam = (la, lb, lc, ld)
    m = 0
    for k in range(n):
        if lam[k] > 0.0:
            _copy_row(work, m, k)
            work[m, 9] = lam[k]
            m += 1
    if m == 0:   # all λ rounded to zero cannot happen for a point of the simplex; keep the first
        work[0, 9] = 1.0
        m = 1
    return m


@jit(inline="always")
def _det_rows(work, i, j, k, l):
    """det[w_j − w_i, w_k − w_i, w_l − w_i] (six times the signed volume)."""
    ax = work[j, 0] - work[i, 0]
    ay = work[j, 1] - work[i, 1]
    az = work[j, 2] - work[i, 2]
    bx = work[k, 0] - work[i, 0]
    by = work[k, 1] - work[i, 1]
    bz = work[k, 2] - work[i, 2]
    cx = work[l, 0] - work[i, 0]
    cy = work[l, 1] - work[i, 1]
    cz = work[l, 2] - work[i, 2]
    return ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)


@jit(inline="always")
def _det_origin(work, j, k, l):
    """det[w_k − w_j, w_l − w_j, 0 − w_j]: the volume with the origin as fourth point."""
    ax = work[k, 0] - work[j, 0]
    ay = work[k, 1] - work[j, 1]
    az = work[k, 2] - work[j, 2]
    bx = work[l, 0] - work[j, 0]
    by = work[l, 1] - work[j, 1]
    bz = work[l, 2] - work[j, 2]
    cx = -work[j, 0]
    cy = -work[j, 1]
    cz = -work[j, 2]
    return ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)


@hot
def _reduce(work, n):
    """The point of the simplex work[0:n] nearest the origin; the simplex is reduced to the
    smallest face holding it (λ in column 9). Returns (m, v (3-tuple), inside): inside when
    n = 4 and the origin lies in the tetrahedron (then the simplex is left whole)."""
    if n == 1:
        work[0, 9] = 1.0
        return 1, (work[0, 0], work[0, 1], work[0, 2]), False
    if n == 2:
        t, v = _closest_segment(work, 0, 1)
        return _keep(work, 2, 1.0 - t, t, 0.0, 0.0), v, False
    if n == 3:
        la, lb, lc, v = _closest_triangle(work, 0, 1, 2)
        return _keep(work, 3, la, lb, lc, 0.0), v, False
    # tetrahedron: inside when the origin's barycentric coordinates (signed volumes) all have the
    # sign of the volume; else the nearest of the four faces (the nearest point of a tetrahedron
    # to a point outside it lies on a face). All four faces are tried: selecting them by plane
    # tests (Ericson §5.1.6) misjudges the nearly flat tetrahedra of curved shapes.
    vol = _det_rows(work, 0, 1, 2, 3)
    if vol != 0.0:
        # the origin replacing vertex i, as V(w_0, …, O, …, w_3), moved to the last place
        s0 = -_det_origin(work, 1, 2, 3)
        s1 = _det_origin(work, 0, 2, 3)
        s2 = -_det_origin(work, 0, 1, 3)
        s3 = _det_origin(work, 0, 1, 2)
        if vol < 0.0:
            s0, s1, s2, s3 = -s0, -s1, -s2, -s3
        if s0 > 0.0 and s1 > 0.0 and s2 > 0.0 and s3 > 0.0:
            tot = s0 + s1 + s2 + s3
            work[0, 9] = s0 / tot
            work[1, 9] = s1 / tot
            work[2, 9] = s2 / tot
            work[3, 9] = s3 / tot
            return 4, (0.0, 0.0, 0.0), True
    best = math.inf
    bl = (1.0, 0.0, 0.0, 0.0)
    bv = (work[0, 0], work[0, 1], work[0, 2])
    faces = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))
    for f in range(4):
        i, j, k = faces[f]
        l1, l2, l3, v = _closest_triangle(work, i, j, k)
        d = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        if d < best:
            best = d
            bv = v
            bl = (l1 if i == 0 else 0.0,
                  l1 if i == 1 else (l2 if j == 1 else 0.0),
                  l2 if j == 2 else (l3 if k == 2 else 0.0),
                  l3 if k == 3 else 0.0)
    return _keep(work, 4, bl[0], bl[1], bl[2], bl[3]), bv, False


@hot
def _face(work, iwork, f, i, j, k):
    """Face f of the EPA polytope through vertex rows i, j, k (counter-clockwise seen from
    outside): stores its unit normal and distance to the origin (+inf if degenerate)."""
    iwork[f, 0] = i
    iwork[f, 1] = j
    iwork[f, 2] = k
    ex = work[j, 0] - work[i, 0]
    ey = work[j, 1] - work[i, 1]
    ez = work[j, 2] - work[i, 2]
    fx = work[k, 0] - work[i, 0]
    fy = work[k, 1] - work[i, 1]
    fz = work[k, 2] - work[i, 2]
    nx = ey * fz - ez * fy
    ny = ez * fx - ex * fz
    nz = ex * fy - ey * fx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    r = EPA_MAX_VERTS + f
    if nn > 0.0:
        nx /= nn
        ny /= nn
        nz /= nn
        work[r, 3] = nx * work[i, 0] + ny * work[i, 1] + nz * work[i, 2]
    else:
        work[r, 3] = math.inf
    work[r, 0] = nx
    work[r, 1] = ny
    work[r, 2] = nz


@hot
def _blow_up(ka, pa, kb, pb, verts, Q, p, work, n, tiny):
    """Extend a simplex of n < 4 vertices that holds the origin (touching) to a tetrahedron of
    non-zero volume, with support points of D. Returns the vertex count reached (4 on success)."""
    axes = ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0),
            (0.0, 0.0, -1.0))
    if n == 1:
        for a in range(6):
            d = axes[a]
            _support_d(ka, pa, kb, pb, verts, Q, p, d[0], d[1], d[2], work, 1)
            ex = work[1, 0] - work[0, 0]
            ey = work[1, 1] - work[0, 1]
            ez = work[1, 2] - work[0, 2]
            if ex * ex + ey * ey + ez * ez > tiny * tiny:
                n = 2
                break
    if n == 2:
        ex = work[1, 0] - work[0, 0]
        ey = work[1, 1] - work[0, 1]
        ez = work[1, 2] - work[0, 2]
        # a direction perpendicular to the segment, then three more at 90° steps around it
        ax = abs(ex)
        ay = abs(ey)
        az = abs(ez)
        if ax <= ay and ax <= az:
            u = (0.0, ez, -ey)
        elif ay <= az:
            u = (-ez, 0.0, ex)
        else:
            u = (ey, -ex, 0.0)
        w = (ey * u[2] - ez * u[1], ez * u[0] - ex * u[2], ex * u[1] - ey * u[0])
        ee = math.sqrt(ex * ex + ey * ey + ez * ez)
        dirs = (u, (-u[0], -u[1], -u[2]), w, (-w[0], -w[1], -w[2]))
        for a in range(4):
            d = dirs[a]
            _support_d(ka, pa, kb, pb, verts, Q, p, d[0], d[1], d[2], work, 2)
            fx = work[2, 0] - work[0, 0]
            fy = work[2, 1] - work[0, 1]
            fz = work[2, 2] - work[0, 2]
            cx = ey * fz - ez * fy
            cy = ez * fx - ex * fz
            cz = ex * fy - ey * fx
            if math.sqrt(cx * cx + cy * cy + cz * cz) > tiny * ee:
                n = 3
                break
    if n == 3:
        ex = work[1, 0] - work[0, 0]
        ey = work[1, 1] - work[0, 1]
        ez = work[1, 2] - work[0, 2]
        fx = work[2, 0] - work[0, 0]
        fy = work[2, 1] - work[0, 1]
        fz = work[2, 2] - work[0, 2]
        nx = ey * fz - ez * fy
        ny = ez * fx - ex * fz
        nz = ex * fy - ey * fx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        for s in (1.0, -1.0):
            _support_d(ka, pa, kb, pb, verts, Q, p, s * nx, s * ny, s * nz, work, 3)
            h = (nx * (work[3, 0] - work[0, 0]) + ny * (work[3, 1] - work[0, 1]) + nz * (work[3, 2] - work[0, 2]))
            if abs(h) > tiny * nn:
                n = 4
                break
    return n


@hot
def _epa(ka, pa, kb, pb, verts, Q, p, work, iwork, size):
    """Penetration of the cores: expands the tetrahedron work[0:4] (which holds the origin) over
    D. Returns (depth ≥ 0 m, outward normal n (3-tuple, A's frame, from A to B), face row f):
    the nearest face's vertex rows are iwork[f] with λ in work[., 9]."""
    # orient the four faces outwards
    cx = 0.25 * (work[0, 0] + work[1, 0] + work[2, 0] + work[3, 0])
    cy = 0.25 * (work[0, 1] + work[1, 1] + work[2, 1] + work[3, 1])
    cz = 0.25 * (work[0, 2] + work[1, 2] + work[2, 2] + work[3, 2])
    tri = ((0, 1, 2), (0, 3, 1), (0, 2, 3), (1, 3, 2))
    for f in range(4):
        i, j, k = tri[f]
        _face(work, iwork, f, i, j, k)
        r = EPA_MAX_VERTS + f
        if work[r, 0] * (cx - work[i, 0]) + work[r, 1] * (cy - work[i, 1]) + work[r, 2] * (cz - work[i, 2]) > 0.0:
            _face(work, iwork, f, i, k, j)
    nf = 4
    nv = 4
    tol = EPA_REL_GAP * size
    best = 0
    while True:
        best = 0
        bd = math.inf
        for f in range(nf):
            d = work[EPA_MAX_VERTS + f, 3]
            if d < bd:
                bd = d
                best = f
        rb = EPA_MAX_VERTS + best
        nx = work[rb, 0]
        ny = work[rb, 1]
        nz = work[rb, 2]
        if nv >= EPA_MAX_VERTS or bd == math.inf:
            break
        _support_d(ka, pa, kb, pb, verts, Q, p, nx, ny, nz, work, nv)
        h = nx * work[nv, 0] + ny * work[nv, 1] + nz * work[nv, 2]
        if h - bd <= tol:
            break
        repeat = False     # a vertex found again (flat parts of D: box faces, cylinder caps)
        for k in range(nv):
            dx = work[k, 0] - work[nv, 0]
            dy = work[k, 1] - work[nv, 1]
            dz = work[k, 2] - work[nv, 2]
            if dx * dx + dy * dy + dz * dz <= tol * tol:
                repeat = True
                break
        if repeat:
            break
        # remove the faces the new vertex sees (beyond their plane by more than the tolerance:
        # nearly coplanar faces stay, else round-off folds the polytope); their unshared edges
        # form the horizon
        keep_f = (iwork[best, 0], iwork[best, 1], iwork[best, 2])
        keep_n = (nx, ny, nz, bd)
        ne = 0
        overflow = False
        f = 0
        while f < nf:
            r = EPA_MAX_VERTS + f
            i0 = iwork[f, 0]
            if (work[r, 0] * (work[nv, 0] - work[i0, 0]) + work[r, 1] * (work[nv, 1] - work[i0, 1])
                    + work[r, 2] * (work[nv, 2] - work[i0, 2])) > tol:
                for e in range(3):
                    u = iwork[f, e]
                    v = iwork[f, (e + 1) % 3]
                    found = -1
                    for q in range(ne):
                        if iwork[EPA_MAX_FACES + q, 0] == v and iwork[EPA_MAX_FACES + q, 1] == u:
                            found = q
                            break
                    if found >= 0:
                        ne -= 1
                        iwork[EPA_MAX_FACES + found, 0] = iwork[EPA_MAX_FACES + ne, 0]
                        iwork[EPA_MAX_FACES + found, 1] = iwork[EPA_MAX_FACES + ne, 1]
                    elif ne < EPA_MAX_EDGES:
                        iwork[EPA_MAX_FACES + ne, 0] = u
                        iwork[EPA_MAX_FACES + ne, 1] = v
                        ne += 1
                    else:
                        overflow = True
                nf -= 1
                if f != nf:   # the last face takes this slot
                    for c in range(3):
                        iwork[f, c] = iwork[nf, c]
                    for c in range(4):
                        work[EPA_MAX_VERTS + f, c] = work[EPA_MAX_VERTS + nf, c]
            else:
                f += 1
        folded = overflow or nf + ne > EPA_MAX_FACES or ne < 3
        if not folded:
            for q in range(ne):
                _face(work, iwork, nf, iwork[EPA_MAX_FACES + q, 0], iwork[EPA_MAX_FACES + q, 1], nv)
                # the polytope only grows: a new face nearer the origin than the nearest one was
                # is a fold of round-off (nearly coplanar or repeated support points)
                if work[EPA_MAX_VERTS + nf, 3] < bd - tol:
                    folded = True
                nf += 1
        if folded:
            # keep the answer reached: the nearest face so far (a lower bound of the depth)
            best = 0
            for c in range(3):
                iwork[0, c] = keep_f[c]
            for c in range(4):
                work[EPA_MAX_VERTS, c] = keep_n[c]
            break
        nv += 1
    # nearest face: barycentric coordinates of the origin's projection on it
    i = iwork[best, 0]
    j = iwork[best, 1]
    k = iwork[best, 2]
    rb = EPA_MAX_VERTS + best
    depth = work[rb, 3]
    n = (work[rb, 0], work[rb, 1], work[rb, 2])
    if depth == math.inf:   # every face degenerate: no usable polytope
        return 0.0, (1.0, 0.0, 0.0), -1
    px = depth * n[0]
    py = depth * n[1]
    pz = depth * n[2]
    # λ by areas of the sub-triangles (projected point lies in the face's plane)
    ax = work[i, 0] - px
    ay = work[i, 1] - py
    az = work[i, 2] - pz
    bx = work[j, 0] - px
    by = work[j, 1] - py
    bz = work[j, 2] - pz
    qx = work[k, 0] - px
    qy = work[k, 1] - py
    qz = work[k, 2] - pz
    la = n[0] * (by * qz - bz * qy) + n[1] * (bz * qx - bx * qz) + n[2] * (bx * qy - by * qx)
    lb = n[0] * (qy * az - qz * ay) + n[1] * (qz * ax - qx * az) + n[2] * (qx * ay - qy * ax)
    lc = n[0] * (ay * bz - az * by) + n[1] * (az * bx - ax * bz) + n[2] * (ax * by - ay * bx)
    s = la + lb + lc
    if s > 0.0:
        work[i, 9] = la / s
        work[j, 9] = lb / s
        work[k, 9] = lc / s
    else:
        work[i, 9] = 1.0
        work[j, 9] = 0.0
        work[k, 9] = 0.0
    return max(depth, 0.0), n, best


@jit(inline="always")
def _normal_of(work, n, vx, vy, vz):
    """−v/|v| for the simplex point v: from the triangle's plane when the simplex is a triangle
    (v is then its projection: the plane's normal has the same direction and stays exact when
    |v| is round-off small, face contacts of touching polytopes), else from v."""
    r = math.sqrt(vx * vx + vy * vy + vz * vz)
    if n == 3:
        ex = work[1, 0] - work[0, 0]
        ey = work[1, 1] - work[0, 1]
        ez = work[1, 2] - work[0, 2]
        fx = work[2, 0] - work[0, 0]
        fy = work[2, 1] - work[0, 1]
        fz = work[2, 2] - work[0, 2]
        nx = ey * fz - ez * fy
        ny = ez * fx - ex * fz
        nz = ex * fy - ey * fx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nn > 0.0:
            # oriented away from the simplex's plane side holding D's side of the origin: −v
            s = -(nx * work[0, 0] + ny * work[0, 1] + nz * work[0, 2])
            if s < 0.0:
                nn = -nn
            return nx / nn, ny / nn, nz / nn
    if r > 0.0:
        return -vx / r, -vy / r, -vz / r
    return 1.0, 0.0, 0.0


@jit(inline="always")
def _rtr(R_a, R_b, r, c):
    """(R_aᵀ R_b)[r, c]."""
    return R_a[0, r] * R_b[0, c] + R_a[1, r] * R_b[1, c] + R_a[2, r] * R_b[2, c]


@hot
def gjk_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, verts, work, iwork):
    """Signed distance between two posed convex shapes (any kinds of :func:`is_convex_kind`).

    pos_*: (3,) m; R_*: (3, 3) body → world; prm_*: the shapes' kernel parameters (4,);
    verts: the vertex table of convex hulls (V, 3) m; work, iwork: :func:`new_workspace`.
    Returns (d, normal, point_a, point_b) as 3-tuples, world frame: d < 0 in penetration
    (−depth), normal the unit vector from A to B, point_* the nearest (or deepest) points.
    Never NaN for finite inputs.
    """
    ra = _core_radius(kind_a, prm_a)
    rb = _core_radius(kind_b, prm_b)
    # B in A's frame: p = R_aᵀ (pos_b − pos_a), Q = R_aᵀ R_b (row-major 9-tuple)
    e0 = pos_b[0] - pos_a[0]
    e1 = pos_b[1] - pos_a[1]
    e2 = pos_b[2] - pos_a[2]
    p = (R_a[0, 0] * e0 + R_a[1, 0] * e1 + R_a[2, 0] * e2, R_a[0, 1] * e0 + R_a[1, 1] * e1 + R_a[2, 1] * e2,
         R_a[0, 2] * e0 + R_a[1, 2] * e1 + R_a[2, 2] * e2)
    Q = (_rtr(R_a, R_b, 0, 0), _rtr(R_a, R_b, 0, 1), _rtr(R_a, R_b, 0, 2),
         _rtr(R_a, R_b, 1, 0), _rtr(R_a, R_b, 1, 1), _rtr(R_a, R_b, 1, 2),
         _rtr(R_a, R_b, 2, 0), _rtr(R_a, R_b, 2, 1), _rtr(R_a, R_b, 2, 2))
    # size of the problem (for the touching and EPA tolerances): extent of D along the axes
    size = 0.0
    for ax in range(3):
        dx = 1.0 if ax == 0 else 0.0
        dy = 1.0 if ax == 1 else 0.0
        dz = 1.0 if ax == 2 else 0.0
        _support_d(kind_a, prm_a, kind_b, prm_b, verts, Q, p, dx, dy, dz, work, 0)
        hi = work[0, ax]
        _support_d(kind_a, prm_a, kind_b, prm_b, verts, Q, p, -dx, -dy, -dz, work, 0)
        size = max(size, hi - work[0, ax])
    size = max(size, 1e-300)
    tiny = TOUCH_REL * size
    # GJK from the centres' difference (a point of D)
    vx = -p[0]
    vy = -p[1]
    vz = -p[2]
    if vx * vx + vy * vy + vz * vz == 0.0:
        vx = 1.0
    n = 0
    inside = False
    vv_prev = math.inf
    restarts = 0
    # the best simplex point so far and its witnesses (A's frame): GJK may restart (below)
    best_vv = math.inf
    bv = (1.0, 0.0, 0.0)
    ba = (0.0, 0.0, 0.0)
    bb = (0.0, 0.0, 0.0)
    bn = (1.0, 0.0, 0.0)
    for it in range(GJK_MAX_ITER):
        _support_d(kind_a, prm_a, kind_b, prm_b, verts, Q, p, -vx, -vy, -vz, work, n)
        if n == 0:
            vx = work[0, 0]
            vy = work[0, 1]
            vz = work[0, 2]
            work[0, 9] = 1.0
            n = 1
            vv_prev = vx * vx + vy * vy + vz * vz
            if vv_prev < best_vv:
                best_vv = vv_prev
                bv = (vx, vy, vz)
                r = math.sqrt(vv_prev)
                bn = (-vx / r, -vy / r, -vz / r) if r > 0.0 else (1.0, 0.0, 0.0)
                ba = (work[0, 3], work[0, 4], work[0, 5])
                bb = (work[0, 6], work[0, 7], work[0, 8])
            if vv_prev <= tiny * tiny:
                inside = True
                break
            continue
        vv = vx * vx + vy * vy + vz * vz
        gap = vv - (vx * work[n, 0] + vy * work[n, 1] + vz * work[n, 2])
        # relative gap, plus the round-off of v·w (a few ulp of |v| |w|) for nearly touching shapes
        if gap <= GJK_REL_GAP * vv + 1e-15 * math.sqrt(vv) * (size + math.sqrt(vv)):
            break
        repeat = False
        for k in range(n):
            if work[k, 0] == work[n, 0] and work[k, 1] == work[n, 1] and work[k, 2] == work[n, 2]:
                repeat = True
        if repeat:
            break
        m, v, inside = _reduce(work, n + 1)
        if inside:
            n = 4
            break
        wx, wy, wz = v
        ww = wx * wx + wy * wy + wz * wz
        if ww >= vv_prev:
            # no progress: round-off in an ill-conditioned simplex (long thin triangles of a curved
            # surface near contact). Restart from the new support point alone (still in row n),
            # keeping the best point found; give up after 4 restarts.
            if restarts == 4:
                break
            restarts += 1
            _copy_row(work, 0, n)
            work[0, 9] = 1.0
            n = 1
            vx = work[0, 0]
            vy = work[0, 1]
            vz = work[0, 2]
            vv_prev = vx * vx + vy * vy + vz * vz
            continue
        n = m
        vx, vy, vz = wx, wy, wz
        vv_prev = ww
        if ww < best_vv:
            best_vv = ww
            bv = (wx, wy, wz)
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            for k in range(n):
                lam = work[k, 9]
                a0 += lam * work[k, 3]
                a1 += lam * work[k, 4]
                a2 += lam * work[k, 5]
                b0 += lam * work[k, 6]
                b1 += lam * work[k, 7]
                b2 += lam * work[k, 8]
            ba = (a0, a1, a2)
            bb = (b0, b1, b2)
            bn = _normal_of(work, n, wx, wy, wz)
        if ww <= tiny * tiny:
            inside = True
            break
    if not inside:
        # the best point found (the last one unless a restart did not beat it)
        vx, vy, vz = bv
        for c in range(3):
            work[0, 3 + c] = ba[c]
            work[0, 6 + c] = bb[c]
        work[0, 9] = 1.0
        n = 1
    nl = (1.0, 0.0, 0.0)
    dcore = 0.0
    if not inside:
        dcore = math.sqrt(vx * vx + vy * vy + vz * vz)
        nl = bn
    if inside:
        if n < 4:
            n = _blow_up(kind_a, prm_a, kind_b, prm_b, verts, Q, p, work, n, tiny)
        if n < 4:   # cannot happen for shapes with volume; touching with an arbitrary normal
            dn = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
            nl = (p[0] / dn, p[1] / dn, p[2] / dn) if dn > 0.0 else (1.0, 0.0, 0.0)
            dcore = 0.0
            work[0, 9] = 1.0
            n = 1
        else:
            depth, nl, f = _epa(kind_a, prm_a, kind_b, prm_b, verts, Q, p, work, iwork, size)
            dcore = -depth
            if f >= 0:
                # witness rows: move the nearest face's three vertices to rows 0..2
                i = iwork[f, 0]
                j = iwork[f, 1]
                k = iwork[f, 2]
                li = work[i, 9]
                lj = work[j, 9]
                lk = work[k, 9]
                a0 = li * work[i, 3] + lj * work[j, 3] + lk * work[k, 3]
                a1 = li * work[i, 4] + lj * work[j, 4] + lk * work[k, 4]
                a2 = li * work[i, 5] + lj * work[j, 5] + lk * work[k, 5]
                b0 = li * work[i, 6] + lj * work[j, 6] + lk * work[k, 6]
                b1 = li * work[i, 7] + lj * work[j, 7] + lk * work[k, 7]
                b2 = li * work[i, 8] + lj * work[j, 8] + lk * work[k, 8]
                for c in range(3):
                    work[0, 3 + c] = (a0, a1, a2)[c]
                    work[0, 6 + c] = (b0, b1, b2)[c]
                work[0, 9] = 1.0
                n = 1
            else:
                n = 1
                work[0, 9] = 1.0
    # nearest points of the cores (A's frame), then of the shapes: out along the normal by the radii
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    b0 = 0.0
    b1 = 0.0
    b2 = 0.0
    for k in range(n):
        lam = work[k, 9]
        a0 += lam * work[k, 3]
        a1 += lam * work[k, 4]
        a2 += lam * work[k, 5]
        b0 += lam * work[k, 6]
        b1 += lam * work[k, 7]
        b2 += lam * work[k, 8]
    a0 += ra * nl[0]
    a1 += ra * nl[1]
    a2 += ra * nl[2]
    b0 -= rb * nl[0]
    b1 -= rb * nl[1]
    b2 -= rb * nl[2]
    nw = (R_a[0, 0] * nl[0] + R_a[0, 1] * nl[1] + R_a[0, 2] * nl[2],
          R_a[1, 0] * nl[0] + R_a[1, 1] * nl[1] + R_a[1, 2] * nl[2],
          R_a[2, 0] * nl[0] + R_a[2, 1] * nl[1] + R_a[2, 2] * nl[2])
    pa_w = (pos_a[0] + R_a[0, 0] * a0 + R_a[0, 1] * a1 + R_a[0, 2] * a2,
            pos_a[1] + R_a[1, 0] * a0 + R_a[1, 1] * a1 + R_a[1, 2] * a2,
            pos_a[2] + R_a[2, 0] * a0 + R_a[2, 1] * a1 + R_a[2, 2] * a2)
    pb_w = (pos_a[0] + R_a[0, 0] * b0 + R_a[0, 1] * b1 + R_a[0, 2] * b2,
            pos_a[1] + R_a[1, 0] * b0 + R_a[1, 1] * b1 + R_a[1, 2] * b2,
            pos_a[2] + R_a[2, 0] * b0 + R_a[2, 1] * b1 + R_a[2, 2] * b2)
    return dcore - ra - rb, nw, pa_w, pb_w


@hot(inline="always")
def compiled_pair_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, verts, pa, pb, normal,
                           work, iwork):
    """The signed distance of a pair of :func:`is_compiled_pair`, as the loop measures it: the
    closed form of :mod:`~gyroavoid.geometry.distance_kernels` where there is one (faster),
    else :func:`gjk_signed_distance`. Writes ``pa``, ``pb`` (3,) nearest points and the unit
    ``normal`` (3,) from A to B, world frame; returns the signed distance, m."""
    if is_analytic_pair(kind_a, kind_b):
        return pair_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, pa, pb, normal)
    d, n, a, b = gjk_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, verts, work, iwork)
    for c in range(3):
        normal[c] = n[c]
        pa[c] = a[c]
        pb[c] = b[c]
    return d


@jit
def _many(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, verts, d, normal, pa, pb):
    work = np.zeros((WORK_ROWS, 10))
    iwork = np.zeros((IWORK_ROWS, 3), np.int64)
    for s in range(pos_a.shape[0]):
        dist, n, a, b = gjk_signed_distance(kind_a, prm_a, pos_a[s], R_a[s], kind_b, prm_b, pos_b[s], R_b[s],
                                            verts, work, iwork)
        d[s] = dist
        for c in range(3):
            normal[s, c] = n[c]
            pa[s, c] = a[c]
            pb[s, c] = b[c]


def convex_signed_distance(kind_a, prm_a, pos_a, R_a, kind_b, prm_b, pos_b, R_b, verts=None):
    """:func:`gjk_signed_distance` over S pose pairs from numpy (tests, tools).

    pos_*: (S, 3) or (3,) m; R_*: (S, 3, 3) or (3, 3); prm_*: (4,); verts: (V, 3) m or None.
    Returns (d (S,), normal (S, 3), point_a (S, 3), point_b (S, 3)), world frame.
    """
    pos_a = np.ascontiguousarray(np.asarray(pos_a, float).reshape(-1, 3))
    pos_b = np.ascontiguousarray(np.asarray(pos_b, float).reshape(-1, 3))
    R_a = np.ascontiguousarray(np.asarray(R_a, float).reshape(-1, 3, 3))
    R_b = np.ascontiguousarray(np.asarray(R_b, float).reshape(-1, 3, 3))
    S = max(pos_a.shape[0], pos_b.shape[0], R_a.shape[0], R_b.shape[0])
    pos_a, pos_b = (np.ascontiguousarray(np.broadcast_to(x, (S, 3))) for x in (pos_a, pos_b))
    R_a, R_b = (np.ascontiguousarray(np.broadcast_to(x, (S, 3, 3))) for x in (R_a, R_b))
    verts = np.zeros((1, 3)) if verts is None else np.ascontiguousarray(np.asarray(verts, float).reshape(-1, 3))
    d = np.empty(S)
    normal = np.empty((S, 3))
    pa = np.empty((S, 3))
    pb = np.empty((S, 3))
    _many(int(kind_a), np.asarray(prm_a, float), pos_a, R_a, int(kind_b), np.asarray(prm_b, float), pos_b, R_b,
          verts, d, normal, pa, pb)
    return d, normal, pa, pb
