"""The ground plane (issue 13): a half-space obstacle, closed form against spheres, coal otherwise,
in scenario files and in the loop (convex, so the avoidance guarantee carries over)."""
from __future__ import annotations

import numpy as np
import pytest

from gyroavoid.geometry import Box, HalfSpace, Pose, proximity
from gyroavoid.geometry.distance_kernels import pair_signed_distance
from gyroavoid.geometry.so3 import expm_so3


def test_sphere_to_tilted_half_space_closed_form():
    R = expm_so3(np.array([0.3, -0.2, 0.1]))
    p0 = np.array([0.5, -1.0, 0.2])
    n = R[:, 2]
    c = np.array([1.0, 2.0, 3.0])
    pa, pb, nrm = np.zeros(3), np.zeros(3), np.zeros(3)
    d = pair_signed_distance(0, np.array([0.4, 0, 0, 0.0]), c, np.eye(3), HalfSpace.kind, np.zeros(4), p0, R,
                             pa, pb, nrm)
    assert d == pytest.approx(float(n @ (c - p0)) - 0.4, abs=1e-14)
    np.testing.assert_allclose(nrm, -n, atol=1e-14)                 # from the vehicle towards the ground
    assert float(n @ (pb - p0)) == pytest.approx(0.0, abs=1e-14)    # foot point on the plane


def test_box_vehicle_to_ground_through_coal():
    pytest.importorskip("coal")
    box = Box((0.4, 0.2, 0.1))
    R = expm_so3(np.array([0.0, 0.4, 0.0]))
    res = proximity(box, Pose(np.array([0.0, 0.0, 1.0]), R), HalfSpace(), Pose(np.zeros(3)))
    lowest = min(float((R @ v)[2]) for v in box.vertices()) + 1.0
    assert res.distance == pytest.approx(lowest, abs=1e-9)


TOML = """
name = "ground"
duration = 30.0
dt = 0.002
[environment]
gravity = [0.0, 0.0, -9.81]
[[vehicles]]
name = "quad"
model = "quadrotor"
position = [-3.0, 0.15, 1.0]
goal = { position = [3.0, 0.0, 1.0], tolerance = 0.02 }
[[obstacles]]
type = "cylinder"
radius = 0.3
length = 3.0
position = [0.0, 0.0, 1.5]
[[obstacles]]
type = "halfspace"
position = [0.0, 0.0, 0.0]
name = "ground"
"""


def test_ground_in_a_scenario_file_is_never_touched():
    """Fig. 4's scene with a ground 0.73 m below the vehicle's sphere: within the detection range
    all along, never touched, the goal reached (safe profile)."""
    from gyroavoid.scenarios import loads_scenario
    from gyroavoid.simulation import simulate

    sc = loads_scenario(TOML)
    assert isinstance(sc.obstacles[1].shape, HalfSpace)
    r = simulate(sc)
    m = r.metrics["vehicles"][0]
    assert not m["collided"] and m["final_position_error_m"] < 0.02
    radius = sc.vehicles[0].shape.bounding_radius
    assert r.position[:, 0, 2].min() - radius > 0.0          # clear of the ground all along


def test_a_vehicle_cannot_be_a_half_space():
    from gyroavoid.errors import ScenarioError
    from gyroavoid.scenarios import loads_scenario

    bad = TOML.replace('model = "quadrotor"', 'model = "quadrotor"\nshape = { type = "halfspace" }')
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.shape\.type: a vehicle cannot be a half-space"):
        loads_scenario(bad)
