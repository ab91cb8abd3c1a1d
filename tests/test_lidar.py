"""The simulated lidar (simulation/lidar.py): closed-form ray casts checked against coal's signed
distance (every hit on the surface, the ray clear of the shape before it), the scan pattern, noise and
range, and its points giving a primitive's distance through point_obstacles."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.geometry.point_cloud import point_obstacles
from gyroavoid.geometry.proximity import Proximity, proximity
from gyroavoid.geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Pose, Sphere, hexagonal_prism
from gyroavoid.simulation.lidar import Lidar, ray_cast

SHAPES = [Sphere(0.7), Box((1.0, 0.6, 1.4)), Cylinder(0.4, 1.2), Capsule(0.3, 0.8), Ellipsoid((0.9, 0.5, 0.3)),
          ConvexHull(np.random.default_rng(1).normal(size=(12, 3)) * 0.5), hexagonal_prism(0.6, 0.2)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.type_name)
def test_hits_lie_on_the_surface_and_the_ray_is_clear_before(shape):
    rng = np.random.default_rng(7)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    pos = np.array([0.3, -0.2, 0.1])
    origin = np.array([-3.0, 0.4, 0.2])
    aim = pos + rng.uniform(-1.0, 1.0, (400, 3))            # many hit, some miss
    dirs = (aim - origin) / np.linalg.norm(aim - origin, axis=1, keepdims=True)
    t = ray_cast(origin, dirs, [(shape, pos, R)])
    hit = np.isfinite(t)
    assert 20 < hit.sum() < 400
    probe = Proximity(Sphere(1e-9), shape)
    for k in np.flatnonzero(hit)[:60]:
        # 1 mm before the hit: outside and at most 1 mm away; 1 mm after: inside (the hit is the entry)
        before = probe.query_arrays(np.eye(3), origin + (t[k] - 1e-3) * dirs[k], R, pos)[0]
        after = probe.query_arrays(np.eye(3), origin + (t[k] + 1e-3) * dirs[k], R, pos)[0]
        assert 0.0 < before <= 1e-3 + 1e-6 and after < 0.0, (k, before, after)
    for k in np.flatnonzero(~hit)[:30]:   # a missed ray stays outside along its first 6 m
        for s in np.linspace(0.0, 6.0, 121):
            assert probe.query_arrays(np.eye(3), origin + s * dirs[k], R, pos)[0] > 0.0


def test_pattern_range_and_noise():
    lid = Lidar(rays_h=36, rays_v=5, fov_h_deg=360.0, fov_v_deg=40.0, range=3.0)
    dirs = lid.directions()
    assert dirs.shape == (180, 3) and np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    assert lid.resolution_rad == pytest.approx(math.radians(10.0))
    el = np.degrees(np.arcsin(dirs[:, 2]))
    assert el.min() == pytest.approx(-20.0) and el.max() == pytest.approx(20.0)
    wall = [(Box((0.2, 10.0, 10.0)), np.array([2.0, 0.0, 0.0]), np.eye(3))]
    pts = lid.scan(np.zeros(3), np.eye(3), wall)
    assert np.allclose(pts[:, 0], 1.9, atol=1e-12) and len(pts) > 0          # the wall's face, body frame
    far = [(Box((0.2, 10.0, 10.0)), np.array([4.0, 0.0, 0.0]), np.eye(3))]
    assert len(lid.scan(np.zeros(3), np.eye(3), far)) == 0                    # beyond the 3 m range
    noisy = Lidar(rays_h=36, rays_v=5, fov_h_deg=360.0, fov_v_deg=40.0, range=50.0, noise_std=0.01, seed=2)
    r0 = np.linalg.norm(Lidar(rays_h=36, rays_v=5, fov_h_deg=360.0, fov_v_deg=40.0, range=50.0).scan(
        np.zeros(3), np.eye(3), wall), axis=1)
    r1 = np.linalg.norm(noisy.scan(np.zeros(3), np.eye(3), wall), axis=1)
    assert 0.005 < np.std(r1 - r0) < 0.02
    with pytest.raises(ValueError, match="rays_h"):
        Lidar(rays_h=0)
    with pytest.raises(ValueError, match="fov_v_deg"):
        Lidar(fov_v_deg=200.0)


@pytest.mark.parametrize("rays", [(90, 16), (360, 64)])
def test_lidar_points_give_the_cylinder_distance(rays):
    """A quadrotor-sized sphere 1.2 m from a 0.3 m pole: d* ≤ d ≤ d* + spacing, spacing = r · resolution."""
    lid = Lidar(rays_h=rays[0], rays_v=rays[1], fov_v_deg=60.0, range=5.0)
    pole = (Cylinder(0.3, 3.0), np.array([1.5, 0.2, 1.5]), np.eye(3))
    x = np.array([0.0, 0.0, 1.0])
    pts = lid.scan(x, np.eye(3), [pole], frame="world")
    exact = proximity(Sphere(0.27), Pose(x), pole[0], Pose(pole[1]))
    spacing = (exact.distance + 0.27) * lid.resolution_rad
    d, n = point_obstacles(Sphere(0.27), x, np.eye(3), pts, link=2.5 * spacing + 0.05, softness=0.5 * spacing)
    assert d.shape == (1,)
    assert exact.distance - 1e-9 <= d[0] <= exact.distance + spacing
    assert math.acos(min(1.0, float(n[0] @ exact.normal))) <= 2.0 * lid.resolution_rad
