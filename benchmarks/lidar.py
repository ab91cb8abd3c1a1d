"""Per-period cost of the simulated lidar and of grouping its points (issue 18).

``python -m benchmarks.lidar``: one scan (simulation/lidar.py, numpy closed-form ray casts) of a
forest of six cylinders and a ground box, then :func:`gyroavoid.geometry.point_cloud.point_obstacles`
(grouping and each group's distance and normal), for three lidar patterns and two depth-camera
(pinhole) resolutions. Median of 50 periods.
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

    def measure(label, sensor):
        pts = sensor.scan(x, R, obs, frame="world")
        res = 3.0 * sensor.resolution_rad   # point spacing at 3 m, m
        scan_ms = _median_ms(lambda: sensor.scan(x, R, obs, frame="world"))
        group_ms = _median_ms(lambda: point_obstacles(vehicle, x, R, pts, link=2.5 * res, softness=0.5 * res,
                                                      max_range=1.5))
        rows.append((f"{label}, {len(obs)} obstacles: one scan ({len(pts)} points)", scan_ms, "ms", ""))
        rows.append((f"{label}: grouping + distances + normals of the points within 1.5 m", group_ms, "ms", ""))

    for rays_h, rays_v in ((90, 16), (180, 32), (360, 64)):
        measure(f"lidar {rays_h}x{rays_v} rays",
                Lidar(rays_h=rays_h, rays_v=rays_v, fov_v_deg=60.0, range=5.0, noise_std=0.01))
    # a depth camera (pinhole, 90 x 60 deg) looking along x at the same forest
    for w, h in ((64, 48), (160, 120)):
        measure(f"depth camera {w}x{h} pixels, 90x60 deg",
                Lidar(projection="pinhole", rays_h=w, rays_v=h, fov_h_deg=90.0, fov_v_deg=60.0, range=5.0,
                      noise_std=0.01))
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
