"""Per-period cost of the simulated lidar and of grouping its points (issue 18).

``python -m benchmarks.lidar``: one scan (simulation/lidar.py, numpy closed-form ray casts) of a
forest of six cylinders and a ground box, then :func:`gyroavoid.geometry.point_cloud.point_obstacles`
(grouping and each group's distance and normal), for three scan patterns. Median of 50 periods.
Then a whole flight on lidar points (``simulate`` of Fig. 4 with a 180 x 32 lidar at 20 Hz): wall
time per simulated second, against the same scene with perfect knowledge.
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
    import dataclasses

    from gyroavoid.scenarios import load_scenario
    from gyroavoid.simulation import simulate
    sc = load_scenario("paper-quadrotor")
    simulate(sc)   # compiled
    lid = Lidar(rays_h=180, rays_v=32, fov_v_deg=90.0, range=3.0, noise_std=0.01, rate_hz=20.0)
    flown = dataclasses.replace(sc, vehicles=(dataclasses.replace(sc.vehicles[0], lidar=lid),))
    for tag, scene in (("perfect knowledge", sc), ("lidar 180x32 at 20 Hz", flown)):
        t0 = time.perf_counter()
        simulate(scene)
        rows.append((f"Fig. 4 flown with {tag} ({sc.n_steps} periods of {sc.dt * 1e3:g} ms): wall time per "
                     f"simulated s", (time.perf_counter() - t0) / sc.duration * 1e3, "ms", ""))
    return rows


if __name__ == "__main__":
    from .__main__ import _print
    _print(run(), label="")
