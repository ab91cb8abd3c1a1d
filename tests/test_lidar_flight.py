"""Flying on lidar points only (simulation/lidar.fly_with_lidar): Fig. 4's pole seen by a 180 x 32
lidar at 20 Hz, against the same scene with perfect sensing."""
from __future__ import annotations

import numpy as np

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate
from gyroavoid.simulation.lidar import Lidar, fly_with_lidar


def test_paper_quadrotor_on_lidar_points():
    sc = load_scenario("paper-quadrotor")
    out = fly_with_lidar(sc, Lidar(rays_h=180, rays_v=32, fov_v_deg=90.0, range=3.0), rate_hz=20.0)
    ref = simulate(sc).metrics["vehicles"][0]
    assert not out["collided"] and out["min_clearance_m"] > 0.5 * ref["min_clearance_m"]
    assert out["final_position_error_m"] < 0.05
    assert np.all(np.isfinite(out["commands"]))
