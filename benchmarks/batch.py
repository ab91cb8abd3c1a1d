"""Batched Monte Carlo: 10,000 independent quadrotors, each with its own obstacles, on every core."""
from __future__ import annotations

import resource
import time

import numpy as np

from gyroavoid.geometry import Cylinder, Sphere
from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec, simulate_batch
from gyroavoid.vehicles import QuadrotorParams


def scenes(n: int, duration: float, seed: int = 0) -> list[Scenario]:
    """n quadrotors flying 6 m past 5 random spheres and cylinders of their own (dt 2 ms)."""
    rng = np.random.default_rng(seed)
    p = QuadrotorParams()
    env = Environment(gravity=[0.0, 0.0, -9.81])
    out = []
    for k in range(n):
        obs = []
        for j in range(5):
            c = [rng.uniform(-1.5, 1.5), rng.uniform(-1.0, 1.0), rng.uniform(0.5, 1.5)]
            obs.append(ObstacleSpec(Sphere(rng.uniform(0.15, 0.35)) if j % 2 else Cylinder(rng.uniform(0.1, 0.3), 3.0), c))
        v = VehicleSpec(name="quad", params=p, goal=Goal([3.0, 0.0, 1.0], None, 0.02), position=[-3.0, 0.0, 1.0])
        out.append(Scenario(name=f"mc{k}", vehicles=[v], obstacles=obs, duration=duration, dt=0.002,
                            environment=env, record_every=5))
    return out


def run(n: int = 10_000, duration: float = 4.0) -> list[tuple[str, float, str, str]]:
    simulate_batch(scenes(8, 0.1))   # warm-up: compile / load caches
    batch = scenes(n, duration)
    t0 = time.perf_counter()
    res = simulate_batch(batch)
    wall = time.perf_counter() - t0
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6   # KiB → GB
    rec_gb = sum(a.nbytes for a in res.records.values()) / 1e9
    return [
        (f"batch of {n:,} quadrotors, 5 obstacles each, {duration:g} s (packing included)",
         res.vehicle_steps / wall, "veh-steps/s", ">= 2000000"),
        (f"  recordings at 100 Hz ({', '.join(res.records)}), float32", rec_gb, "GB", "-"),
        ("  peak resident memory of the benchmark process", rss_gb, "GB", "<= 2"),
    ]
