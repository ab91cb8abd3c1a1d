"""Closed-loop steps per second of single runs (proximity + controller + dynamics + recording).

Each figure is the best of several repetitions after a warm-up run (which compiles or loads
the numba caches), for one core.
"""
from __future__ import annotations

import time

import numpy as np

from gyroavoid.geometry import Sphere
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec, simulate
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams


def _steps_per_second(scenario: Scenario, repeat: int = 5) -> float:
    simulate(scenario)  # warm-up: compile / load caches
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(scenario)
        best = min(best, time.perf_counter() - t0)
    return scenario.n_steps / best


def ten_sphere_scene(params, env: Environment, attitude_goal: bool) -> Scenario:
    """One vehicle crossing a field of 10 spheres (fixed seed), 20 s at 500 Hz."""
    rng = np.random.default_rng(1)
    obstacles = [ObstacleSpec(Sphere(0.3), [rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-1, 1) + 1.0])
                 for _ in range(10)]
    goal = Goal([4.0, 0.0, 1.0], np.eye(3) if attitude_goal else None, 0.02)
    v = VehicleSpec(name="v", params=params, goal=goal, position=[-4.0, 0.3, 1.0])
    return Scenario(name="ten-spheres", vehicles=[v], obstacles=obstacles, duration=20.0, dt=0.002, environment=env)


def run() -> list[tuple[str, float, str, str]]:
    """(what, measured, unit, target) rows."""
    rows = []
    for name in ("paper-satellite", "paper-quadrotor"):
        rows.append((f"{name}: closed-loop steps/s", _steps_per_second(load_scenario(name)), "steps/s", "-"))
    sat = ten_sphere_scene(SatelliteParams(), Environment(orbit_rate=0.0011), True)
    quad = ten_sphere_scene(QuadrotorParams(), Environment(gravity=[0, 0, -9.81]), False)
    rows.append(("satellite (Algorithm 1) among 10 obstacles: steps/s", _steps_per_second(sat), "steps/s", ">= 100000"))
    rows.append(("quadrotor (Algorithm 2) among 10 obstacles: steps/s", _steps_per_second(quad), "steps/s", ">= 100000"))
    return rows
