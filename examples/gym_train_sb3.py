"""A short PPO run (stable-baselines3, CPU) on the quadrotor task, with and without the safety layer.

    pip install "gyroavoid[gym]" stable-baselines3      # pulls torch (CPU wheel)
    python examples/gym_train_sb3.py --steps 100000

Trains one PPO policy per setting (layer on / off during training) on 8 single environments
(SB3's DummyVecEnv; decisions every 50 ms: ``periods_per_step=5``), then evaluates each policy
over the same seeded scenes with the layer it was trained with. Prints training time, collisions
during training, and the evaluation's success and collision counts. A demonstration of the
interface, not a tuned agent: 100,000 steps is a few minutes on two cores.
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    import gyroavoid.integrations.gymnasium as ga

    torch.set_num_threads(1)
    kw = dict(periods_per_step=5, max_episode_steps=600, scene_pool=256)
    print(f"{'layer':<6} {'train steps':>11} {'train s':>8} {'train episodes':>14} {'train collisions':>16} "
          f"{'eval success':>12} {'eval collisions':>15}")
    for safety in (False, True):
        def make():
            return ga.GyroscopicSafetyLayer(ga.QuadrotorAvoidEnv(**kw), enabled=safety)

        venv = make_vec_env(make, n_envs=8, seed=a.seed)
        model = PPO("MlpPolicy", venv, n_steps=256, batch_size=512, learning_rate=3e-4, gamma=0.99, seed=a.seed,
                    verbose=0, device="cpu")
        episodes = collisions = 0

        from stable_baselines3.common.callbacks import BaseCallback

        class Count(BaseCallback):
            def _on_step(self) -> bool:
                nonlocal episodes, collisions
                for done, info in zip(self.locals["dones"], self.locals["infos"]):
                    if done:
                        episodes += 1
                        collisions += int(info["collision"])
                return True

        t0 = time.perf_counter()
        model.learn(total_timesteps=a.steps, callback=Count())
        wall = time.perf_counter() - t0
        env = make()
        succ = coll = 0
        for ep in range(a.eval_episodes):
            obs, info = env.reset(seed=10_000 + ep)
            while True:
                act, _ = model.predict(obs, deterministic=True)
                obs, r, term, trunc, info = env.step(np.asarray(act, np.float32))
                if term or trunc:
                    succ += int(info["success"])
                    coll += int(info["collision"])
                    break
        print(f"{'on' if safety else 'off':<6} {a.steps:>11,} {wall:>8.0f} {episodes:>14} {collisions:>16} "
              f"{succ:>12} {coll:>15}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
