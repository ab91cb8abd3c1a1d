"""Shared fixtures and helpers."""
from __future__ import annotations

import numpy as np
import pytest

from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams

GRAVITY = Environment(gravity=[0.0, 0.0, -9.81])


def quad_scenario(obstacles=(), start=(-3.0, 0.0, 1.0), goal=(3.0, 0.0, 1.0), duration=40.0, dt=0.002,
                  record_every=1, profile="paper", **controller):
    """A quadrotor scenario; ``profile`` "paper" (the law these tests were written for) or "safe"."""
    p = QuadrotorParams()
    ctrl = p.default_controller(profile).with_overrides(**controller)
    v = VehicleSpec(name="quad", params=p, goal=Goal(list(goal), None, 0.02), position=list(start), controller=ctrl)
    return Scenario(name="quad-test", vehicles=[v], obstacles=list(obstacles), duration=duration, dt=dt,
                    environment=GRAVITY, record_every=record_every)


def satellite_scenario(obstacles=(), start=(-7.0, 0.5, 0.0), attitude=None, duration=60.0, dt=0.01,
                       orbit_rate=0.0011, profile="paper", goal=(0.0, 0.0, 0.0), **controller):
    """A satellite scenario; ``profile`` "paper" (the law these tests were written for) or "safe"."""
    p = SatelliteParams()
    ctrl = p.default_controller(profile).with_overrides(**controller)
    v = VehicleSpec(name="sat", params=p, goal=Goal(list(goal), np.eye(3), 0.01), position=list(start),
                    attitude=np.eye(3) if attitude is None else attitude, controller=ctrl)
    env = Environment(orbit_rate=orbit_rate) if orbit_rate else Environment()
    return Scenario(name="sat-test", vehicles=[v], obstacles=list(obstacles), duration=duration, dt=dt,
                    environment=env)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def small_scenario_toml(duration: float = 2.0) -> str:
    """A short satellite run past one sphere, as TOML text (CLI and saved-run tests)."""
    return f"""
name = "small"
description = "a short test run"
duration = {duration}
dt = 0.01
[[vehicles]]
name = "sat"
model = "satellite"
position = [-3.0, 0.2, 0.0]
goal = {{ position = [0.0, 0.0, 0.0], attitude = [1.0, 0.0, 0.0, 0.0] }}
[[obstacles]]
type = "sphere"
radius = 0.5
position = [-1.5, 0.0, 0.0]
"""
