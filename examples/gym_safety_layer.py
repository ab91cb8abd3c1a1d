"""A random and a scripted policy, with and without the gyroscopic safety layer, over the same seeded scenes.

    python examples/gym_safety_layer.py                      # quadrotor, 1,024 episodes per row
    python examples/gym_safety_layer.py --episodes 10000 --envs 4096
    python examples/gym_safety_layer.py --model satellite --episodes 512
    python examples/gym_safety_layer.py --preset crazyflie --policies goal --episodes 512 --envs 256 --pool 256

Policies (both ignore the obstacles):
- ``random``: a uniformly random action in [-1, 1]³, held for ``--hold`` steps (default 50 = 0.5 s
  for the quadrotor) and then redrawn (a new action every 10 ms only jitters in place);
- ``goal``: full speed straight at the goal (the observation's goal − x).

Every row runs the vector environment with the same seed, so world i meets the same sequence of
scenes with and without the layer (the scenes and the policy's random draws depend on the seed
only; the episodes differ once the layer acts). Prints episodes, collisions, successes, arena
exits, truncations, and the share of steps in which the layer acted.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import gyroavoid.integrations.gymnasium as ga


def make(model: str, envs: int, pool: int, preset: str | None = None):
    """The vector environment (its scene pool is shared by every row that uses it); ``preset``:
    another multirotor (vehicles/multirotors.py), flown with its own gains."""
    cls = ga.QuadrotorAvoidVectorEnv if model == "quadrotor" else ga.SatelliteAvoidVectorEnv
    extra = {"vehicle_params": {"preset": preset}} if preset else {}
    return cls(num_envs=envs, scene_pool=pool, **extra)


def run(base, policy: str, safety: bool, episodes: int, seed: int, hold: int) -> dict:
    """Episodes of ``policy`` on ``base`` with the layer on or off; outcome counts."""
    venv = ga.GyroscopicSafetyLayerVector(base, enabled=safety)
    envs = venv.num_envs
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    action = rng.uniform(-1.0, 1.0, (envs, 3))
    done = np.zeros(0, bool)
    counts = dict(episodes=0, collision=0, success=0, out_of_bounds=0, truncated=0)
    steps = active = 0
    t0 = time.perf_counter()
    k = 0
    # each world counts its first `quota` episodes, so the total does not depend on which worlds are fast
    quota = -(-episodes // envs)
    finished = np.zeros(envs, np.int64)
    while finished.min() < quota:
        if policy == "random":
            if k % hold == 0:
                action = rng.uniform(-1.0, 1.0, (envs, 3))
        else:
            g = obs[:, 0:3].astype(float)
            action = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)
        obs, _, term, trunc, info = venv.step(action)
        k += 1
        live = finished < quota
        steps += int(live.sum())
        active += int((info["safety_active"] & live).sum())
        end = (term | trunc) & live
        if end.any():
            counts["episodes"] += int(end.sum())
            counts["collision"] += int((info["collision"] & end).sum())
            counts["success"] += int((info["success"] & end).sum())
            counts["out_of_bounds"] += int((info["out_of_bounds"] & end).sum())
            counts["truncated"] += int((trunc & end).sum())
            finished += end
    counts["steps"] = steps
    counts["active_share"] = active / max(steps, 1)
    counts["wall_s"] = time.perf_counter() - t0
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", choices=("quadrotor", "satellite"), default="quadrotor")
    ap.add_argument("--episodes", type=int, default=1024, help="episodes per row (at least)")
    ap.add_argument("--envs", type=int, default=1024, help="parallel worlds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hold", type=int, default=50, help="steps a random action is held")
    ap.add_argument("--pool", type=int, default=1024, help="scenes in the pool (generated on first use)")
    ap.add_argument("--policies", default="random,goal")
    ap.add_argument("--preset", default=None, help="a multirotor preset (quadrotor task), e.g. crazyflie")
    a = ap.parse_args(argv)
    print(f"{a.model}{' ' + a.preset if a.preset else ''}: {a.envs} worlds, seed {a.seed}, scene pool {a.pool}")
    print(f"{'policy':<7} {'layer':<5} {'episodes':>8} {'collided':>9} {'rate':>7} {'success':>8} {'left':>6} "
          f"{'truncated':>9} {'layer acted':>11} {'wall s':>7}")
    base = make(a.model, a.envs, a.pool, a.preset)
    for policy in a.policies.split(","):
        for safety in (False, True):
            c = run(base, policy, safety, a.episodes, a.seed, a.hold)
            print(f"{policy:<7} {'on' if safety else 'off':<5} {c['episodes']:>8} {c['collision']:>9} "
                  f"{c['collision'] / c['episodes']:>7.2%} {c['success']:>8} {c['out_of_bounds']:>6} "
                  f"{c['truncated']:>9} {c['active_share']:>11.2%} {c['wall_s']:>7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
