"""Per-period cost of the simulated lidar and of grouping its points (issue 18).

``python -m benchmarks.lidar``: one scan (simulation/lidar.py, numpy closed-form ray casts) of a
forest of six cylinders and a ground box, then :func:`gyroavoid.geometry.point_cloud.point_obstacles`
(grouping and each group's distance and normal), for three scan patterns. Median of 50 periods.
"""
from __future__ import annotations

import time

import numpy as np

from gyroavoid.geometry.point_cloud import point_obstacles
from gyroavoid.geometry.shapes import Box, Cylinder, Sphere
from gyroavoid.simulation.lidar import Lidar


def _forest():
    rng = np.random.default_rng(3)
    trees = [(Cylinder(0.2, 3.0), np.array([x, y, 1.5]), np.eye(3))
             for x, y in rng.uniform([-3.0, -3.0], [3.0, 3.0], (6, 2)) if np.hypot(x, y) > 0.8]
    return trees + [(Box((20.0, 20.0, 0.2)), np.array([0.0, 0.0, -0.1]), np.eye(3))]


def _median_ms(fn, n=50) -> float:
    fn()
    s = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        fn()
        s[k] = time.perf_counter() - t0
    return float(np.median(s) * 1e3)


def run() -> list[tuple[str, float, str, str]]:
    obs = _forest()
    x, R = np.array([0.0, 0.0, 1.0]), np.eye(3)
    vehicle = Sphere(0.27)
    rows = []
    for rays_h, rays_v in ((90, 16), (180, 32), (360, 64)):
        lidar = Lidar(rays_h=rays_h, rays_v=rays_v, fov_v_deg=60.0, range=5.0, noise_std=0.01)
        pts = lidar.scan(x, R, obs, frame="world")
        res = 3.0 * lidar.resolution_rad   # point spacing at 3 m, m
        scan_ms = _median_ms(lambda: lidar.scan(x, R, obs, frame="world"))
        group_ms = _median_ms(lambda: point_obstacles(vehicle, x, R, pts, link=2.5 * res, softness=0.5 * res,
                                                      max_range=1.5))
        rows.append((f"lidar {rays_h}x{rays_v} rays, {len(obs)} obstacles: one scan ({len(pts)} points)", scan_ms,
                     "ms", ""))
        rows.append((f"lidar {rays_h}x{rays_v}: grouping + distances + normals of the points within 1.5 m",
                     group_ms, "ms", ""))
    return rows


if __name__ == "__main__":
    from .__main__ import _print
    _print(run(), label="")
