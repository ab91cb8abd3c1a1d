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


def test_blend_is_continuous_at_scans_and_brings_new_groups_in_from_the_range():
    from gyroavoid.simulation.lidar import _blend
    out_d, out_n, out_m = np.zeros(8), np.zeros((8, 3)), np.zeros(8, np.int64)
    x = np.zeros(3)
    n1 = np.array([[1.0, 0.0, 0.0]])
    # a group seen for the first time at 0.95 m, range 1 m: starts at 1 m (weight 0), ends at 0.95 m
    k = _blend(0.0, np.zeros(0), np.zeros((0, 3)), x, np.array([0.95]), n1, x, x, out_d, out_n, out_m, 1.0)
    assert k == 1 and out_d[0] == 1.0
    _blend(1.0, np.zeros(0), np.zeros((0, 3)), x, np.array([0.95]), n1, x, x, out_d, out_n, out_m, 1.0)
    assert out_d[0] == 0.95
    # matched groups: the end of one interval is the start of the next
    end = _blend(1.0, np.array([0.9]), n1, x, np.array([0.88]), n1, x, x, out_d, out_n, out_m, 1.0), out_d[0]
    start = _blend(0.0, np.array([0.88]), n1, x, np.array([0.85]), n1, x, x, out_d, out_n, out_m, 1.0), out_d[0]
    assert end == start == (1, 0.88)
    # a group that is no longer seen goes out to the range
    k = _blend(1.0, np.array([0.97]), n1, x, np.zeros(0), np.zeros((0, 3)), x, x, out_d, out_n, out_m, 1.0)
    assert k == 1 and out_d[0] == 1.0
