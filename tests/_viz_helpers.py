"""Made-up runs (no simulation) for the animation, replay and show tests."""
from __future__ import annotations

import numpy as np

from gyroavoid.geometry import Box, Cylinder, Sphere, hexagonal_prism, quat_to_matrix
from gyroavoid.simulation import Goal, ObstacleSpec, Scenario, SimulationResult, VehicleSpec
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams


def synthetic_run(duration: float = 4.0, dt: float = 0.01, n_vehicles: int = 2) -> SimulationResult:
    """Vehicles flying past three obstacles (one appears at t = duration/2) while spinning."""
    T = int(round(duration / dt)) + 1
    t = np.arange(T) * dt
    s = t / t[-1]
    obstacles = [
        ObstacleSpec(Sphere(0.5), [0.0, 0.0, 0.0], name="ball"),
        ObstacleSpec(Cylinder(0.2, 2.0), [1.5, 1.0, 0.0], name="post"),
        ObstacleSpec(hexagonal_prism(0.4, 0.1), [-1.2, 1.2, 0.5], appears_at=duration / 2, name="mirror"),
    ]
    vehicles, pos, rot = [], [], []
    for i in range(n_vehicles):
        params = SatelliteParams() if i % 2 == 0 else QuadrotorParams()
        y0 = -1.0 + 0.8 * i
        p = np.stack([-3.0 + 6.0 * s, y0 + 0.6 * np.sin(np.pi * s), 0.2 * i + 0 * s], axis=1)
        ang = 2.0 * np.pi * s
        R = quat_to_matrix(np.stack([np.cos(ang / 2), 0 * ang, 0 * ang, np.sin(ang / 2)], axis=1))
        vehicles.append(VehicleSpec(name=f"v{i}", params=params, goal=Goal(p[-1], None), position=p[0]))
        pos.append(p)
        rot.append(R)
    pos = np.stack(pos, axis=1)
    rot = np.stack(rot, axis=1)
    N = n_vehicles
    sc = Scenario(name="synthetic replay", vehicles=vehicles, obstacles=obstacles, duration=duration, dt=dt,
                  description="made-up motion for the visualisation tests")
    clearance = np.linalg.norm(pos, axis=2) - 0.5 - 0.25
    weight = (clearance < 1.0).astype(float)
    return SimulationResult(
        scenario=sc, t=t, position=pos, velocity=np.gradient(pos, t, axis=0), rotation=rot,
        angular_velocity=np.zeros((T, N, 3)), clearance=clearance,
        controls=np.sin(t[:, None, None] * np.arange(1, 11)) * np.ones((1, N, 1)),
        force=np.zeros((T, N, 3)), torque=np.zeros((T, N, 3)), avoidance_weight=weight,
        lyapunov=np.exp(-t)[:, None] * np.ones((1, N)),
        metrics={"scenario": sc.name, "duration_s": duration, "vehicles": []})


def box_scene_run() -> SimulationResult:
    """One satellite, no obstacle, short."""
    T = 101
    t = np.linspace(0.0, 1.0, T)
    pos = np.stack([t, 0 * t, 0 * t], axis=1)[:, None]
    sc = Scenario(name="lonely", vehicles=[VehicleSpec(name="sat", params=SatelliteParams(),
                                                       goal=Goal([1.0, 0.0, 0.0], np.eye(3)))],
                  obstacles=[ObstacleSpec(Box((0.4, 0.4, 0.4)), [0.5, 1.0, 0.0])], duration=1.0, dt=0.01)
    return SimulationResult(
        scenario=sc, t=t, position=pos, velocity=np.gradient(pos, t, axis=0),
        rotation=np.broadcast_to(np.eye(3), (T, 1, 3, 3)).copy(), angular_velocity=np.zeros((T, 1, 3)),
        clearance=np.full((T, 1), 0.8), controls=np.zeros((T, 1, 10)), force=np.zeros((T, 1, 3)),
        torque=np.zeros((T, 1, 3)), avoidance_weight=np.zeros((T, 1)), lyapunov=np.exp(-t)[:, None], metrics={})
