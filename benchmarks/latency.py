"""Per-call latency from Python: the embeddable controller, and a whole `gyroavoid run`."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from gyroavoid.simulation import AvoidanceController, Environment, Goal, VehicleSpec
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams


def _median_call_us(call, args, kwargs, n=20000) -> float:
    for _ in range(200):
        call(*args, **kwargs)
    samples = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        call(*args, **kwargs)
        samples[k] = time.perf_counter() - t0
    return float(np.median(samples) * 1e6)


def run() -> list[tuple[str, float, str, str]]:
    obstacles = [(0.6, np.array([1.0, 0.0, 0.0])), (1.5, np.array([0.0, 1.0, 0.0]))]
    q = VehicleSpec(name="q", params=QuadrotorParams(), goal=Goal([3.0, 0.0, 1.0]))
    s = VehicleSpec(name="s", params=SatelliteParams(), goal=Goal([0.0, 0.0, 0.0], np.eye(3)))
    x, v, R, w = np.array([0.0, 0.1, 1.0]), np.array([0.8, 0.0, 0.0]), np.eye(3), np.zeros(3)
    rows = []
    for name, spec, env in (("Algorithm 2 (quadrotor)", q, Environment(gravity=[0, 0, -9.81])),
                            ("Algorithm 1 (satellite)", s, Environment(orbit_rate=0.0011))):
        ctrl = AvoidanceController(spec, 0.002, env)
        d = np.array([o[0] for o in obstacles])
        n = np.array([o[1] for o in obstacles])
        us = _median_call_us(ctrl.update_arrays, (0.0, x, v, R, w, d, n), {})
        rows.append((f"one controller call from Python, {name}, 2 obstacles (update_arrays): median", us, "us",
                     "<= 10"))
        us = _median_call_us(ctrl.update, (0.0, x, v, R, w), {"obstacles": obstacles})
        rows.append(("  the same through update(obstacles=[(d, n), ...]): median", us, "us", "-"))
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "gyroavoid.cli", "run", "paper-quadrotor", "--out", os.path.join(d, "q")]
        subprocess.run(cmd, check=True, capture_output=True)        # first run: compiles or loads caches
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        rows.append(("`gyroavoid run paper-quadrotor --out DIR`, second run, wall", time.perf_counter() - t0,
                     "s", "<= 3"))
    return rows
