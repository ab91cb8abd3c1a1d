"""Obstacles from point clouds (issue 18): grouping, distance and normal against the exact
primitive, and the embeddable controller fed points converging to its output from the primitive."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.geometry.point_cloud import group_points, point_obstacles
from gyroavoid.geometry.proximity import proximity
from gyroavoid.geometry.shapes import Box, Pose, Sphere
from gyroavoid.simulation.spec import Environment, Goal, VehicleSpec
from gyroavoid.simulation.standalone import AvoidanceController
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams


def sphere_points(radius, center, n):
    """n points of a Fibonacci lattice on a sphere; mean spacing h = √(4π r² / n)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = math.pi * (1.0 + 5 ** 0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.asarray(center) + radius * np.c_[r * np.cos(phi), r * np.sin(phi), z], math.sqrt(4 * math.pi / n) * radius


def box_points(size, center, h):
    """Points on the six faces of an axis-aligned box on square grids of spacing ≤ h (covering radius h/√2)."""
    half = 0.5 * np.asarray(size, float)
    out = []
    for ax in range(3):
        a, b = [i for i in range(3) if i != ax]
        ga = np.linspace(-half[a], half[a], int(math.ceil(2 * half[a] / h)) + 1)
        gb = np.linspace(-half[b], half[b], int(math.ceil(2 * half[b] / h)) + 1)
        A, B = np.meshgrid(ga, gb)
        for s in (-1.0, 1.0):
            q = np.zeros((A.size, 3))
            q[:, a], q[:, b], q[:, ax] = A.ravel(), B.ravel(), s * half[ax]
            out.append(q)
    return np.vstack(out) + center


def angle(a, b):
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))


@pytest.mark.parametrize("n", [200, 800, 3200, 12800])
def test_sphere_cloud_distance_and_normal(n):
    """Sphere vehicle (0.2 m) and a sphere obstacle (0.5 m): d* ≤ d ≤ d* + h, angle(n, n*) ≤ h / d*."""
    pts, h = sphere_points(0.5, [0.0, 0.0, 0.0], n)
    x = np.array([1.1, 0.37, -0.21])
    vehicle = Sphere(0.2)
    d, nrm = point_obstacles(vehicle, x, np.eye(3), pts, link=2.5 * h, softness=0.5 * h)
    exact = proximity(vehicle, Pose(x), Sphere(0.5), Pose(np.zeros(3)))
    assert d.shape == (1,)
    assert exact.distance - 1e-12 <= d[0] <= exact.distance + h
    assert angle(nrm[0], exact.normal) <= h / exact.distance


@pytest.mark.parametrize("h", [0.2, 0.1, 0.05, 0.025])
def test_box_cloud_seen_from_a_box_vehicle(h):
    """A satellite-like box vehicle (GJK to each point) and a box obstacle: d* ≤ d ≤ d* + h/√2 and the
    normal within atan(h / d*) of the exact one; errors shrink with h."""
    pts = box_points([0.6, 2.0, 1.0], np.array([0.0, 0.0, 0.0]), h)
    vehicle = Box((0.4, 0.3, 0.2))
    x = np.array([-1.0, 0.23, 0.11])
    c, s = math.cos(0.3), math.sin(0.3)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    d, nrm = point_obstacles(vehicle, x, R, pts, link=2.5 * h, softness=0.5 * h)
    exact = proximity(vehicle, Pose(x, R), Box((0.6, 2.0, 1.0)), Pose(np.zeros(3)))
    assert exact.distance - 1e-9 <= d[0] <= exact.distance + h / math.sqrt(2) + 1e-9
    assert angle(nrm[0], exact.normal) <= math.atan(h / exact.distance)


def test_groups_split_at_gaps_wider_than_link():
    a, _ = sphere_points(0.3, [0.0, 0.0, 0.0], 400)
    b, _ = sphere_points(0.3, [1.0, 0.0, 0.0], 400)   # 0.4 m gap
    labels, G = group_points(np.vstack([a, b]), 0.1)
    assert G == 2 and len(set(labels[:400])) == 1 and len(set(labels[400:])) == 1
    _, G = group_points(np.vstack([a, b]), 0.5)
    assert G == 1
    d, n = point_obstacles(Sphere(0.1), [0.5, 1.0, 0.0], np.eye(3), np.vstack([a, b]), link=0.1, softness=0.01)
    expect = math.hypot(0.5, 1.0) - 0.4
    assert np.allclose(d, expect, atol=0.03)
    assert n[:, 1].min() < -0.85 and n[0, 0] * n[1, 0] < 0    # both below the vehicle, one each side


def test_weighted_normal_is_continuous_across_the_nearest_point_switch():
    """Moving the vehicle by 1 mm across the bisector between two samples, the nearest-point normal
    jumps by the samples' angular spacing; the weighted normal moves by less than a tenth of it."""
    pts = np.array([[1.0, -0.05, 0.0], [1.0, 0.05, 0.0]])
    turns = []
    for soft in (1e-9, 0.05):
        n1 = point_obstacles(Sphere(0.1), [0.0, -0.0005, 0.0], np.eye(3), pts, link=0.2, softness=soft)[1][0]
        n2 = point_obstacles(Sphere(0.1), [0.0, 0.0005, 0.0], np.eye(3), pts, link=0.2, softness=soft)[1][0]
        turns.append(angle(n1, n2))
    assert turns[0] == pytest.approx(2 * math.atan(0.05), rel=0.02)
    assert turns[1] < 0.1 * turns[0]


def _controllers():
    quad = VehicleSpec(name="q", params=QuadrotorParams(), goal=Goal([3.0, 0.0, 1.0], None, 0.02),
                       position=[-1.2, 0.1, 1.0])
    sat = VehicleSpec(name="s", params=SatelliteParams(), goal=Goal([3.0, 0.0, 0.0], None, 0.02),
                      position=[-1.5, 0.1, 0.0])
    return [(quad, Environment(gravity=[0.0, 0.0, -9.81]), np.array([0.8, 0.05, 0.0])),
            (sat, Environment(), np.array([0.3, 0.01, 0.0]))]


@pytest.mark.parametrize("which", [0, 1], ids=["quadrotor", "satellite"])
def test_controller_output_from_points_converges_to_the_primitive(which):
    """A 0.5 m sphere at the origin, the vehicle within its detection range moving towards it:
    commands, force and torque from points approach those from the exact (d, n) as the spacing
    h halves (error at most ~ h, and 4x smaller at h/4), in the world and the body frame."""
    spec, env, v = _controllers()[which]
    x = np.asarray(spec.position, float) * np.array([1.0, 1.0, 1.0])
    x = x * (0.9 / np.linalg.norm(x - [0, 0, x[2]])) if which == 0 else x * (1.0 / np.linalg.norm(x))
    c, s = math.cos(0.2), math.sin(0.2)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    w = np.array([0.01, -0.02, 0.03])
    centre = np.array([0.0, 0.0, x[2]])
    exact = proximity(spec.shape, Pose(x, R), Sphere(0.5), Pose(centre))
    ref = AvoidanceController(spec, 0.01, env).update(0.0, x, v, R, w, [(exact.distance, exact.normal)])
    assert ref.avoidance_weight > 0.0   # the term is active: the test measures it
    errs = []
    for n in (200, 800, 3200, 12800):
        pts, h = sphere_points(0.5, centre, n)
        out = AvoidanceController(spec, 0.01, env).update_points(0.0, x, v, R, w, pts, resolution=h)
        body = AvoidanceController(spec, 0.01, env).update_points(0.0, x, v, R, w, (pts - x) @ R, frame="body",
                                                                  resolution=h)
        assert np.allclose(body.commands, out.commands, rtol=1e-9, atol=1e-9)
        scale = max(1.0, float(np.abs(ref.force_body).max()))
        errs.append(float(np.abs(out.force_body - ref.force_body).max()) / scale)
    assert errs[-1] < 0.25 * errs[0] + 1e-9
    assert errs[-1] < 0.02
    assert all(b <= a * 1.05 + 1e-12 for a, b in zip(errs, errs[1:]))


def test_update_points_rejects_bad_input():
    spec, env, v = _controllers()[0]
    ctrl = AvoidanceController(spec, 0.01, env)
    args = (0.0, np.array([-1.0, 0.0, 1.0]), v, np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="frame"):
        ctrl.update_points(*args, np.zeros((3, 3)), frame="camera", resolution=0.1)
    with pytest.raises(ValueError, match="resolution"):
        ctrl.update_points(*args, np.zeros((3, 3)), resolution=0.0)
    with pytest.raises(ValueError, match="points"):
        ctrl.update_points(*args, np.zeros((3, 2)), resolution=0.1)
    with pytest.raises(ValueError, match="finite"):
        ctrl.update_points(*args, np.full((3, 3), np.nan), resolution=0.1)
    out = ctrl.update_points(*args, np.zeros((0, 3)), resolution=0.1)   # nothing seen: goal law only
    assert out.avoidance_weight == 0.0
