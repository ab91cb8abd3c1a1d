"""Head-on approach in closed loop (issue 14: a head-on turn to the right instead of the left was
caught by one unit test only). The documented rule (control/gyroscopic.py): head-on, the vehicle
turns in the horizontal plane to its left when looking along ẋ with z up."""
from __future__ import annotations

import numpy as np

from gyroavoid.geometry.shapes import Sphere
from gyroavoid.simulation import Goal, ObstacleSpec, Scenario, VehicleSpec, simulate
from gyroavoid.vehicles import SatelliteParams


def test_a_head_on_satellite_passes_the_sphere_on_its_left():
    p = SatelliteParams()
    v = VehicleSpec(name="sat", params=p, goal=Goal([6.0, 0.0, 0.0], np.eye(3), 0.05), position=[-6.0, 0.0, 0.0],
                    velocity=[0.3, 0.0, 0.0], attitude=np.eye(3))
    sc = Scenario(name="head-on", vehicles=[v], obstacles=[ObstacleSpec(Sphere(1.0), [0.0, 0.0, 0.0])],
                  duration=40.0, dt=0.01, record_every=10)
    res = simulate(sc)
    x, y, z = res.position[:, 0, 0], res.position[:, 0, 1], res.position[:, 0, 2]
    assert not res.metrics["collided"]
    passing = x <= 0.0                       # until abeam of the sphere
    assert y[passing].min() > -1e-6          # never to the right ...
    abeam = np.argmin(np.abs(x))
    assert y[abeam] > 1.0                    # ... round it on its left (+y for ẋ along +x, z up)
    assert np.abs(z).max() < 1e-6            # in the horizontal plane
