"""Signed distances (prox of eq. 5): closed-form kernels vs coal, and coal vs geometry.

Two independent references are used:
1. coal (`gyroavoid.geometry.proximity.proximity`), an external library, for the closed-form
   kernels of `distance_kernels.py` over random poses of every analytic pair;
2. elementary geometry (point–box, point–segment, ... distances written out here) for every
   shape through coal, so that the coal path itself is validated.

Conventions checked: signed distance < 0 in penetration; the normal is unit and points
from A (the vehicle) towards B (the obstacle).

A finding recorded here (see test_sphere_inside_cylinder_near_a_cap): for a sphere whose
centre lies inside a cylinder, closer to a cap than to the side, coal 3.0.3 reports the
radial penetration depth (r_cyl − ρ + r) instead of the smaller, exact one through the cap
(h − |z| + r). The kernel is right there; coal is only compared outside that region.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gyroavoid.geometry.distance_kernels import is_analytic_pair, pair_signed_distance
from gyroavoid.geometry.proximity import Proximity, proximity
from gyroavoid.geometry.shapes import (SHAPE_BOX, SHAPE_CAPSULE, SHAPE_CONVEX, SHAPE_CYLINDER, SHAPE_ELLIPSOID,
                                       SHAPE_SPHERE, Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Pose, Sphere,
                                       hexagonal_prism)

KINDS = [SHAPE_SPHERE, SHAPE_BOX, SHAPE_CYLINDER, SHAPE_CAPSULE, SHAPE_ELLIPSOID, SHAPE_CONVEX]
ANALYTIC = [("sphere", "sphere"), ("sphere", "box"), ("sphere", "cylinder"), ("sphere", "capsule"),
            ("box", "sphere"), ("cylinder", "sphere"), ("capsule", "sphere"), ("capsule", "capsule")]

# Both the kernels and coal's specialised sphere/capsule routines are closed forms evaluated in
# double precision on O(1) data; measured disagreement ≤ 1.6e-15 in distance, ≤ 1e-11 in normals
# and points (box–sphere, via coal's rotation handling). Tolerance as asked: 1e-9.
TOL = 1e-9


def _random_shape(kind, rng):
    if kind == "sphere":
        return Sphere(rng.uniform(0.1, 1.0))
    if kind == "box":
        return Box(tuple(rng.uniform(0.2, 2.0, 3)))
    if kind == "cylinder":
        return Cylinder(rng.uniform(0.1, 1.0), rng.uniform(0.2, 2.0))
    if kind == "capsule":
        return Capsule(rng.uniform(0.1, 1.0), rng.uniform(0.2, 2.0))
    raise AssertionError(kind)


def _random_pose(rng, spread=1.0):
    return Pose(rng.uniform(-spread, spread, 3), Rotation.random(random_state=int(rng.integers(2**31))).as_matrix())


def _kernel(A, PA, B, PB):
    pa, pb, n = np.empty(3), np.empty(3), np.empty(3)
    d = pair_signed_distance(A.kind, A.params(), PA.position, PA.rotation,
                             B.kind, B.params(), PB.position, PB.rotation, pa, pb, n)
    return d, n, pa, pb


def _local(pose, p):
    return pose.rotation.T @ (np.asarray(p, float) - pose.position)


def _sphere_centre_inside_cylinder_cap_nearer(A, PA, B, PB):
    """True in the one region where coal 3.0.3's sphere–cylinder penetration is not exact."""
    if isinstance(A, Sphere) and isinstance(B, Cylinder):
        sph, sp, cyl, cp = A, PA, B, PB
    elif isinstance(B, Sphere) and isinstance(A, Cylinder):
        sph, sp, cyl, cp = B, PB, A, PA
    else:
        return False
    q = _local(cp, sp.position)
    rho, hl = math.hypot(q[0], q[1]), 0.5 * cyl.length
    return rho < cyl.radius and abs(q[2]) < hl and (hl - abs(q[2])) < (cyl.radius - rho) + 1e-9


# ----------------------------------------------------------------------------- the analytic set

def test_is_analytic_pair_is_exactly_the_documented_set():
    names = {SHAPE_SPHERE: "sphere", SHAPE_BOX: "box", SHAPE_CYLINDER: "cylinder", SHAPE_CAPSULE: "capsule",
             SHAPE_ELLIPSOID: "ellipsoid", SHAPE_CONVEX: "convex"}
    for ka in KINDS:
        for kb in KINDS:
            expected = (names[ka], names[kb]) in ANALYTIC
            assert bool(is_analytic_pair(ka, kb)) == expected, (names[ka], names[kb])


def test_non_analytic_pair_returns_nan():
    pa, pb, n = np.empty(3), np.empty(3), np.empty(3)
    d = pair_signed_distance(SHAPE_BOX, np.array([1.0, 1, 1, 0]), np.zeros(3), np.eye(3),
                             SHAPE_BOX, np.array([1.0, 1, 1, 0]), np.ones(3) * 5, np.eye(3), pa, pb, n)
    assert math.isnan(d)
    d = pair_signed_distance(SHAPE_SPHERE, np.array([1.0, 0, 0, 0]), np.zeros(3), np.eye(3),
                             SHAPE_ELLIPSOID, np.array([1.0, 2, 3, 0]), np.ones(3) * 5, np.eye(3), pa, pb, n)
    assert math.isnan(d)


# ----------------------------------------------------------------------------- kernels vs coal

@pytest.mark.parametrize("ka,kb", ANALYTIC)
def test_kernel_matches_coal_for_random_poses(ka, kb):
    rng = np.random.default_rng(7 + ANALYTIC.index((ka, kb)))
    n_sep = n_pen = n_deep = 0
    for _ in range(600):
        A, B = _random_shape(ka, rng), _random_shape(kb, rng)
        PA, PB = _random_pose(rng), _random_pose(rng)
        d, n, pa, pb = _kernel(A, PA, B, PB)
        assert abs(np.linalg.norm(n) - 1.0) < 1e-12
        if _sphere_centre_inside_cylinder_cap_nearer(A, PA, B, PB):
            continue  # coal is not exact there: checked against the closed form below
        ref = proximity(A, PA, B, PB)
        assert abs(d - ref.distance) < TOL, (d, ref.distance)
        if abs(d) > 1e-6:
            # the normal is the unique gradient direction away from contact (for
            # capsule–capsule also the core segments must not cross, else it is arbitrary)
            assert np.linalg.norm(n - ref.normal) < TOL
        if d > 1e-6:
            n_sep += 1
            assert np.linalg.norm(pa - ref.point_a) < TOL
            assert np.linalg.norm(pb - ref.point_b) < TOL
            # and the nearest points realise the distance along the normal
            assert np.allclose(pb - pa, d * n, rtol=0, atol=1e-12)
        elif d < -1e-6:
            n_pen += 1
            # coal's witness points in penetration also agree (measured ≤ 7e-12)
            assert np.linalg.norm(pa - ref.point_a) < TOL
            assert np.linalg.norm(pb - ref.point_b) < TOL
            if d < -0.2:
                n_deep += 1
    # the random set really covers separated, penetrating and deeply penetrating cases
    assert n_sep > 100 and n_pen > 100 and n_deep > 20, (n_sep, n_pen, n_deep)


@pytest.mark.parametrize("ka,kb", ANALYTIC)
def test_penetration_depth_is_a_separating_translation(ka, kb):
    """In penetration (d < 0), moving A by d·n (i.e. |d| against the normal) makes the shapes
    touch: coal then reports distance 0 (to 1e-9). Independent of coal's EPA/penetration code."""
    rng = np.random.default_rng(40 + ANALYTIC.index((ka, kb)))
    checked = 0
    for _ in range(300):
        A, B = _random_shape(ka, rng), _random_shape(kb, rng)
        PA, PB = _random_pose(rng, 0.6), _random_pose(rng, 0.6)
        d, n, _, _ = _kernel(A, PA, B, PB)
        if d > -1e-3:
            continue
        moved = Pose(PA.position + d * n, PA.rotation)
        assert abs(proximity(A, moved, B, PB).distance) < TOL
        # and the kernel agrees that they now touch
        assert abs(_kernel(A, moved, B, PB)[0]) < 1e-12
        checked += 1
    assert checked > 50


def test_sphere_inside_cylinder_near_a_cap():
    """Exact penetration depth for a sphere centre inside a cylinder: r + min(R − ρ, h − |z|).

    coal 3.0.3 returns r + R − ρ here even when the cap is nearer (a valid but not minimal
    separating translation); the kernel returns the minimum, as prox (eq. 5) requires.
    """
    cyl = Cylinder(0.5, 2.0)  # R = 0.5, half length h = 1
    rot = Rotation.from_rotvec([0.3, -0.7, 0.2]).as_matrix()
    pose = Pose(np.array([0.4, -0.1, 2.0]), rot)
    for q, r in [((0.0, 0.0, 0.8), 0.1), ((0.3, 0.2, 0.9), 0.3), ((0.1, -0.1, -0.75), 0.05)]:
        q = np.array(q)
        rho = math.hypot(q[0], q[1])
        exact = -(r + min(0.5 - rho, 1.0 - abs(q[2])))
        sp = Pose(pose.position + rot @ q)
        d, n, pa, pb = _kernel(Sphere(r), sp, cyl, pose)
        assert abs(d - exact) < 1e-14
        # the normal points from the sphere into the cylinder, along −(outward cap normal)
        assert np.allclose(n, -np.sign(q[2]) * rot[:, 2], atol=1e-14)
        d2, n2, _, _ = _kernel(cyl, pose, Sphere(r), sp)
        assert abs(d2 - exact) < 1e-14 and np.allclose(n2, -n, atol=1e-14)
        coal_d = proximity(Sphere(r), sp, cyl, pose).distance
        assert coal_d <= d + 1e-12  # coal's depth is never smaller than the exact minimum


def test_capsule_capsule_parallel_and_crossing_cores():
    # parallel capsules side by side: distance = axis gap − r1 − r2, any point of overlap
    A, B = Capsule(0.2, 2.0), Capsule(0.3, 1.0)
    PA = Pose(np.zeros(3))
    PB = Pose(np.array([1.0, 0.0, 0.4]))
    d, n, _, _ = _kernel(A, PA, B, PB)
    assert abs(d - 0.5) < 1e-15 and np.allclose(n, [1, 0, 0])
    # crossing cores (segments intersect): depth r1 + r2, normal ⟂ both axes, no NaN
    PB = Pose(np.zeros(3), Rotation.from_rotvec([math.pi / 2, 0, 0]).as_matrix())
    d, n, pa, pb = _kernel(A, PA, B, PB)
    assert abs(d + 0.5) < 1e-15
    assert np.all(np.isfinite(n)) and abs(np.linalg.norm(n) - 1) < 1e-15 and abs(n[2]) < 1e-15
    assert abs(n @ PB.rotation[:, 2]) < 1e-15
    assert abs(proximity(A, PA, B, PB).distance - d) < TOL


# ----------------------------------------------------------------------------- coal vs closed forms

ROT = Rotation.from_rotvec([0.5, -0.3, 0.8]).as_matrix()
CENTRE = np.array([0.3, -1.2, 0.7])
POSE_B = Pose(CENTRE, ROT)


def _sphere_at_local(q, r):
    return Sphere(r), Pose(CENTRE + ROT @ np.asarray(q, float))


def test_sphere_sphere_is_centre_distance_minus_radii():
    rng = np.random.default_rng(1)
    for _ in range(300):
        r1, r2 = rng.uniform(0.05, 1.0, 2)
        c1, c2 = rng.uniform(-1.5, 1.5, (2, 3))
        res = proximity(Sphere(r1), Pose(c1), Sphere(r2), Pose(c2))
        gap = np.linalg.norm(c2 - c1)
        assert abs(res.distance - (gap - r1 - r2)) < 1e-14
        assert np.allclose(res.normal, (c2 - c1) / gap, atol=1e-14)


R_PT = 1e-3  # a "point-like" probe sphere, m
HB = np.array([0.5, 1.0, 1.5])  # box half extents


@pytest.mark.parametrize("q,expected", [
    ((0.5 + 0.3, 0.2, -0.4), 0.3),                                  # +x face
    ((0.1, -1.0 - 0.25, 1.2), 0.25),                                # −y face
    ((-0.2, 0.3, 1.5 + 2.0), 2.0),                                  # +z face
    ((0.5 + 0.3, 1.0 + 0.4, 0.0), 0.5),                             # edge x–y
    ((-0.5 - 0.1, 0.0, -1.5 - 0.2), math.hypot(0.1, 0.2)),          # edge x–z
    ((0.5 + 0.1, -1.0 - 0.2, 1.5 + 0.2), 0.3),                      # corner: √(.01+.04+.04)
    ((0.4, 0.0, 0.0), -0.1),                                        # inside, nearest +x face
    ((0.0, 0.0, -1.2), -0.3),                                       # inside, nearest −z face
])
def test_point_like_sphere_vs_box(q, expected):
    S, P = _sphere_at_local(q, R_PT)
    res = proximity(S, P, Box(tuple(2 * HB)), POSE_B)
    # coal's sphere–box routine is a closed form: round-off only (1e-14 on O(1) data)
    assert abs(res.distance - (expected - R_PT)) < 1e-14
    # the normal, from the probe towards the box: minus the outward direction at the foot point
    ql = np.asarray(q)
    foot = np.clip(ql, -HB, HB)
    if expected > 0:
        outward = (ql - foot) / np.linalg.norm(ql - foot)
    else:
        k = int(np.argmin(HB - np.abs(ql)))
        outward = np.zeros(3)
        outward[k] = np.sign(ql[k])
    assert np.allclose(res.normal, -(ROT @ outward), atol=1e-12)
    # the kernel gives the same closed form
    assert abs(_kernel(S, P, Box(tuple(2 * HB)), POSE_B)[0] - (expected - R_PT)) < 1e-14


@pytest.mark.parametrize("q,r,expected", [
    ((0.9, 0.0, 0.3), 0.1, 0.9 - 0.5 - 0.1),                                         # side
    ((0.6 * math.cos(2.0), 0.6 * math.sin(2.0), -0.7), 0.05, 0.1 - 0.05),             # side, other angle
    ((0.2, -0.1, 1.0 + 0.4), 0.2, 0.4 - 0.2),                                         # top cap
    ((0.0, 0.3, -1.0 - 0.6), 0.1, 0.5),                                               # bottom cap
    ((0.8, 0.0, 1.4), 0.1, math.hypot(0.3, 0.4) - 0.1),                               # rim
    ((0.45, 0.0, 0.0), 0.1, -0.15),                                                   # side penetration
])
def test_sphere_vs_cylinder_side_cap_rim(q, r, expected):
    cyl = Cylinder(0.5, 2.0)
    S, P = _sphere_at_local(q, r)
    res = proximity(S, P, cyl, POSE_B)
    assert abs(res.distance - expected) < 1e-12
    assert abs(_kernel(S, P, cyl, POSE_B)[0] - expected) < 1e-14


@pytest.mark.parametrize("q,r,expected", [
    ((1.0, 0.0, 0.2), 0.1, 1.0 - 0.3 - 0.1),                # beside the core segment
    ((0.0, 0.0, 0.75 + 1.0), 0.2, 1.0 - 0.3 - 0.2),          # beyond an end cap, on the axis
    ((0.6, 0.8, -0.75 - 0.5), 0.1, math.hypot(1.0, 0.5) - 0.4),  # off-axis, beyond the end
    ((0.2, 0.0, 0.0), 0.05, 0.2 - 0.35),                     # penetration
])
def test_sphere_vs_capsule_is_distance_to_the_core_segment(q, r, expected):
    cap = Capsule(0.3, 1.5)  # core segment z ∈ [−0.75, 0.75]
    S, P = _sphere_at_local(q, r)
    res = proximity(S, P, cap, POSE_B)
    assert abs(res.distance - expected) < 1e-12
    assert abs(_kernel(S, P, cap, POSE_B)[0] - expected) < 1e-14


# coal computes curved non-sphere pairs (ellipsoid, cylinder–X, ...) with GJK, default
# tolerance 1e-6: measured distance errors up to 3.4e-6 m for sizes of 1–3 m, so 1e-5 m is
# the honest tolerance. The normal is less accurate: near the optimum on a surface of
# curvature radius ρ a direction error δ changes the distance only by ~ρδ²/2, so GJK's
# stopping rule leaves δ ~ √(2·1e-6) ≈ 1.4e-3 (measured up to 1.4e-3): allow 5e-3.
GJK_TOL = 1e-5
GJK_NORMAL_TOL = 5e-3


@pytest.mark.parametrize("axis,sign", [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)])
@pytest.mark.parametrize("gap", [1.5, 0.3])
def test_sphere_vs_ellipsoid_along_a_principal_axis(axis, sign, gap):
    radii = np.array([1.0, 2.0, 3.0])
    r = 0.2
    q = np.zeros(3)
    q[axis] = sign * (radii[axis] + gap)
    S, P = _sphere_at_local(q, r)
    res = proximity(S, P, Ellipsoid(tuple(radii)), POSE_B)
    assert abs(res.distance - (gap - r)) < GJK_TOL
    e = np.zeros(3)
    e[axis] = -sign
    assert np.allclose(res.normal, ROT @ e, atol=GJK_NORMAL_TOL)


def test_convex_hull_of_cube_corners_equals_the_box():
    box = Box((1.0, 2.0, 3.0))
    hull = ConvexHull(box.vertices())
    rng = np.random.default_rng(2)
    n_pen = 0
    for _ in range(200):
        S = Sphere(rng.uniform(0.05, 0.5))
        P = Pose(CENTRE + ROT @ rng.uniform(-3, 3, 3))
        rb, rh = proximity(S, P, box, POSE_B), proximity(S, P, hull, POSE_B)
        # GJK on a polytope terminates exactly (finite vertex set): measured 4e-16 separated;
        # in penetration coal uses EPA, tolerance 1e-6 by default: allow GJK_TOL there
        tol = 1e-12 if rb.distance > 0 else GJK_TOL
        n_pen += rb.distance < 0
        assert abs(rb.distance - rh.distance) < tol, (rb.distance, rh.distance)
        if rb.distance > 1e-3:
            assert np.allclose(rb.normal, rh.normal, atol=1e-9)
    assert n_pen > 0


@pytest.mark.parametrize("direction,support", [
    ((1, 0, 0), 1.0), ((-1, 0, 0), 1.0),                         # corners on ±x: circumradius
    ((0, 1, 0), math.sqrt(3) / 2), ((0, -1, 0), math.sqrt(3) / 2),  # flat sides: apothem
    ((math.cos(math.pi / 6), math.sin(math.pi / 6), 0), math.sqrt(3) / 2),  # face normal at 30°
    ((0, 0, 1), 0.1), ((0, 0, -1), 0.1),                          # flat faces: half thickness
])
def test_hexagonal_prism_distances_along_its_axes(direction, support):
    prism = hexagonal_prism(1.0, 0.2)
    u = np.asarray(direction, float)
    r = 0.15
    for dist in (2.0, 0.5):
        S, P = _sphere_at_local(u * (support + dist), r)
        res = proximity(S, P, prism, POSE_B)
        assert abs(res.distance - (dist - r)) < 1e-12
        assert np.allclose(res.normal, -(ROT @ u), atol=1e-9)


# ----------------------------------------------------------------------------- conventions

ALL_SHAPES = [Sphere(0.4), Box((0.6, 0.8, 1.0)), Cylinder(0.3, 1.2), Capsule(0.25, 0.8),
              Ellipsoid((0.3, 0.5, 0.7)), hexagonal_prism(0.6, 0.2),
              ConvexHull(np.random.default_rng(3).normal(size=(20, 3)) * 0.4)]


@pytest.mark.parametrize("A", ALL_SHAPES, ids=lambda s: s.type_name)
@pytest.mark.parametrize("B", ALL_SHAPES, ids=lambda s: s.type_name)
def test_normal_is_unit_and_points_from_a_to_b(A, B):
    rng = np.random.default_rng(4)
    prox = Proximity(A, B)
    for _ in range(20):
        PA = _random_pose(rng, 0.1)
        # B far along a random direction: separated; the normal must point towards B
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        PB = Pose(PA.position + 4.0 * u, Rotation.random(random_state=int(rng.integers(2**31))).as_matrix())
        res = prox.query(PA, PB)
        assert res.distance > 0
        assert abs(np.linalg.norm(res.normal) - 1.0) < 1e-12
        assert res.normal @ u > 0.5  # both shapes fit in a ball of radius ~1 around their centres
        # for separated shapes the normal is the direction of the nearest-point segment
        seg = res.point_b - res.point_a
        assert abs(np.linalg.norm(seg) - res.distance) < GJK_TOL
        assert np.allclose(res.normal, seg / np.linalg.norm(seg), atol=GJK_NORMAL_TOL)
        # swapping A and B: same distance, opposite normal
        rev = proximity(B, PB, A, PA)
        assert abs(rev.distance - res.distance) < GJK_TOL
        assert np.allclose(rev.normal, -res.normal, atol=2 * GJK_NORMAL_TOL)
    # concentric: penetration, negative distance
    res = prox.query(Pose(np.zeros(3)), Pose(np.array([0.01, -0.02, 0.015])))
    assert res.distance < 0
    assert abs(np.linalg.norm(res.normal) - 1.0) < 1e-12
