"""Gymnasium environments: single-environment steps/s and vector-environment env-steps/s.

    python -m benchmarks.gym_env                  # quadrotor and satellite, 1,024 and 16,384 worlds
    python -m benchmarks.gym_env --envs 1024      # one size

An env-step is one ``step`` of one environment (quadrotor: one 10 ms controller period; satellite:
ten). Random actions, safety layer on, auto-reset included (scenes drawn from a pool that is
generated before the clock starts; its generation time is printed apart). The first line is
simulate_batch measured in the same run: the machine's speed at the time (the machine is shared).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def single(model: str, seconds: float = 3.0) -> float:
    import gyroavoid.integrations.gymnasium as ga
    cls = ga.QuadrotorAvoidEnv if model == "quadrotor" else ga.SatelliteAvoidEnv
    env = ga.GyroscopicSafetyLayer(cls(scene_pool=64))
    env.unwrapped._worlds.pool.warm()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (1000, 3)).astype(np.float32)
    for i in range(200):   # warm-up (compiled code loaded)
        env.step(acts[i])
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for i in range(1000):
            _, _, term, trunc, _ = env.step(acts[i])
            if term or trunc:
                env.reset()
        n += 1000
    return n / (time.perf_counter() - t0)


_PACKED: dict[str, dict] = {}   # model → the pool's packed scenes, shared by the sizes (same task, same scenes)
POOL = 256


def vector(model: str, num_envs: int, seconds: float = 5.0) -> tuple[float, float]:
    import gyroavoid.integrations.gymnasium as ga
    cls = ga.QuadrotorAvoidVectorEnv if model == "quadrotor" else ga.SatelliteAvoidVectorEnv
    venv = ga.GyroscopicSafetyLayerVector(cls(num_envs=num_envs, scene_pool=POOL))
    pool = venv.unwrapped._worlds.pool
    pool._packed = _PACKED.setdefault(model, {})
    t0 = time.perf_counter()
    pool.warm()
    t_pool = time.perf_counter() - t0
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (16, num_envs, 3))
    for i in range(5):
        venv.step(acts[i])
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for i in range(16):
            venv.step(acts[i])
        steps += 16
    return steps * num_envs / (time.perf_counter() - t0), t_pool


def batch_reference(n: int = 1024) -> float:
    """simulate_batch's vehicle-steps/s in the same run (benchmarks/batch.py's scenes, 1 s): the
    machine's state at the time, to read the figures above against the README's speed table."""
    from gyroavoid.simulation import simulate_batch

    from .batch import scenes
    simulate_batch(scenes(8, 0.1))
    res = simulate_batch(scenes(n, 1.0), record=("position",))
    return res.vehicle_steps / res.kernel_time_s


def run(sizes=(1024, 16384), models=("quadrotor", "satellite")) -> list[tuple[str, float, str, str]]:
    rows = [("reference: simulate_batch, 1,024 quadrotors x 5 obstacles (compiled loop only)", batch_reference(),
             "veh-steps/s", "(the machine's speed at the time)")]
    for model in models:
        s = single(model)
        rows.append((f"{model} single env (GyroscopicSafetyLayer, auto reset by hand)", s, "steps/s", "-"))
        for n in sizes:
            v, tp = vector(model, n)
            target = ">= 1000000" if model == "quadrotor" else "-"
            rows.append((f"{model} vector env, {n:,} envs, 2 cores", v, "env-steps/s", target))
            rows.append((f"  = x single env (pool of {POOL} scenes, generated in {tp:.0f} s, not timed)", v / s,
                         "x", "-"))
    return rows


def main(argv=None) -> int:
    from .__main__ import _print, machine
    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", type=int, action="append")
    ap.add_argument("--model", action="append", choices=("quadrotor", "satellite"))
    a = ap.parse_args(argv)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at start", flush=True)
    _print(run(tuple(a.envs or (1024, 16384)), tuple(a.model or ("quadrotor", "satellite"))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
