"""Gymnasium environments: a quadrotor or a satellite reaching its goal among generated obstacles.

**Action** ``a`` (3,) float32 in [-1, 1]: a velocity command in the world frame,
v_cmd = speed_limit · a / max(1, ‖a‖) m/s (quadrotor 1 m/s, satellite 0.4 m/s). It becomes the
reference x_d(t) = x(t₀) + v_cmd (t − t₀), ẋ_d = v_cmd of the vehicle's stabilising law
(Algorithm 2 for the quadrotor: rotor speeds; Algorithm 1 for the satellite: ten thrusts, the goal
attitude held by eq. 14), run by the simulator's compiled loop at the controller period ``dt``.
The under-actuated quadrotor needs that law to turn any translational command into rotor speeds,
so it is part of the environment; the safety layer (:mod:`.safety`) adds the gyroscopic term.

**Observation** (18 + 4k,) float32, world frame unless stated:

======== ======================================================= ======
index    content                                                  unit
======== ======================================================= ======
0–2      goal − x                                                 m
3–5      velocity ẋ                                               m/s
6–14     attitude R (body → world), row-major                     –
15–17    angular velocity ω, body frame                            rad/s
18 + 4i  signed distance to the i-th nearest obstacle (i < k)     m
19–21+4i unit normal from the vehicle towards that obstacle       –
======== ======================================================= ======

Obstacle slots beyond the ``sensing_range`` (3 m) or beyond the scene's obstacles hold
(sensing_range, 0, 0, 0). k = ``nearest`` (4).

**Reward** per step: ``reward_progress`` × (‖goal − x‖ before − after) (1 per metre), + 10 on
reaching the goal, − 10 on a collision, − 10 on leaving the arena.

**Termination**: a collision (signed distance ≤ 0 at any controller period; the step stops at
the contact), success (‖goal − x‖ ≤ ``goal_radius``, 0.25 m / 0.3 m), or leaving the arena (the
scene's corridor box grown by ``arena_margin`` = 1 m). **Truncation**: ``max_episode_steps``
steps (quadrotor 3000 = 30 s, satellite 1200 = 120 s), applied by the environment itself.

**Info**: ``clearance`` (m), ``goal_distance`` (m), ``collision``, ``success``,
``out_of_bounds``, ``scene_seed`` (the generator seed of the episode's scene), ``safety_layer``
(on/off), ``safety_active`` (the gyroscopic term acted during the step), ``safety_weight`` (its
largest activation weight in the step, 0…1), ``safety_engagement`` (largest σ(w) of condition
(12) in the step, 0…1: the share of the part of the command against Γẋ that was removed), ``command_speed`` (‖v_cmd‖, m/s).

**Seeding**: ``reset(seed=s)`` seeds the environment's generator, which draws the scene (see
:mod:`.core`: a pool of generated scenes by default for the vector environments, a fresh one per
reset for the single ones); the dynamics are deterministic. The vector environment seeds world
i with s + i, as Gymnasium's ``SyncVectorEnv`` does, and gives the same episodes.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _kernel as K
from .core import QUADROTOR_TASK, SATELLITE_TASK, TaskSettings, Worlds, observation_size

__all__ = ["AvoidEnv", "AvoidVectorEnv", "QuadrotorAvoidEnv", "SatelliteAvoidEnv", "QuadrotorAvoidVectorEnv",
           "SatelliteAvoidVectorEnv"]

INFO_KEYS = ("clearance", "goal_distance", "collision", "success", "out_of_bounds", "scene_seed", "safety_layer",
             "safety_active", "safety_weight", "safety_engagement", "command_speed")


def _spaces(task: TaskSettings) -> tuple[spaces.Box, spaces.Box]:
    n = observation_size(task.nearest)
    low = np.full(n, -np.inf, np.float32)
    high = np.full(n, np.inf, np.float32)
    low[6:15], high[6:15] = -1.0, 1.0
    for i in range(task.nearest):
        high[18 + 4 * i] = task.sensing_range
        low[19 + 4 * i:22 + 4 * i], high[19 + 4 * i:22 + 4 * i] = -1.0, 1.0
    obs = spaces.Box(low, high, dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    return obs, act


def _action(name: str, a, shape) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name}: must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: must be finite")
    return arr


# the info fields, once for both kinds of environment: name → column of ``fout`` (floats), or
# outcome bit; then scene_seed, safety_layer and safety_active (weight > 0), in this order
_INFO_FLOATS = (("clearance", K.F_CLEARANCE), ("goal_distance", K.F_GOAL_DIST))
_INFO_BITS = (("collision", K.OUT_COLLISION), ("success", K.OUT_SUCCESS), ("out_of_bounds", K.OUT_BOUNDS))
_INFO_SAFETY = (("safety_weight", K.F_WEIGHT), ("safety_engagement", K.F_BRAKE), ("command_speed", K.F_SPEED_CMD))


def _infos(worlds: Worlds) -> dict[str, np.ndarray]:
    """The vector environment's infos: one array (W,) per field."""
    f = worlds.fout
    out = worlds.outcome
    info: dict[str, np.ndarray] = {k: f[:, c].copy() for k, c in _INFO_FLOATS}
    info.update((k, (out & b) != 0) for k, b in _INFO_BITS)
    info["scene_seed"] = worlds.scene_seed.copy()
    info["safety_layer"] = np.full(worlds.W, worlds.safety)
    info["safety_active"] = f[:, K.F_WEIGHT] > 0.0
    info.update((k, f[:, c].copy()) for k, c in _INFO_SAFETY)
    return info


def _info_one(worlds: Worlds) -> dict[str, Any]:
    """The single environment's info: :func:`_infos` of world 0 as Python scalars (built from
    them directly: the arrays cost ~30 µs per step, the dominant share of a single step)."""
    f = worlds.fout[0].tolist()
    out = int(worlds.outcome[0])
    info: dict[str, Any] = {k: f[c] for k, c in _INFO_FLOATS}
    info.update((k, (out & b) != 0) for k, b in _INFO_BITS)
    info["scene_seed"] = int(worlds.scene_seed[0])
    info["safety_layer"] = bool(worlds.safety)
    info["safety_active"] = f[K.F_WEIGHT] > 0.0
    info.update((k, f[c]) for k, c in _INFO_SAFETY)
    return info


class AvoidEnv(gymnasium.Env):
    """One vehicle reaching its goal among generated obstacles (see the module docstring).

    task: the vehicle's :class:`~.core.TaskSettings`; any of its fields can be overridden by
    keyword (``speed_limit=0.5``, ``scene="cylinder-forest"``, ``scene_params={"count": 6}``,
    ``controller={"k_g": 8.0}``...). ``scene_pool``: None (a fresh scene per reset) or the size
    of a pool of scenes ``pool_seed`` … ``pool_seed + scene_pool − 1``. ``safety_layer``: start
    with the gyroscopic safety layer on (the :class:`~.safety.GyroscopicSafetyLayer` wrapper
    switches it).
    """

    metadata = {"render_modes": []}

    def __init__(self, task: TaskSettings, *, scene_pool: int | None = None, pool_seed: int = 0,
                 safety_layer: bool = False, render_mode: str | None = None, **overrides: Any):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")
        self.task = task.with_overrides(**overrides)
        self._worlds = Worlds(self.task, 1, scene_pool, pool_seed, safety=safety_layer)
        self.observation_space, self.action_space = _spaces(self.task)
        self._rngs: list[np.random.Generator | None] = [None]   # set by reset

    @property
    def safety_layer(self) -> bool:
        return self._worlds.safety

    def set_safety_layer(self, enabled: bool) -> None:
        """Switch the gyroscopic safety layer on or off (takes effect at the next step)."""
        self._worlds.set_safety(enabled)

    def _info(self) -> dict[str, Any]:
        return _info_one(self._worlds)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._rngs[0] = self.np_random
        self._worlds.reset_worlds([0], self._rngs)
        return self._worlds.obs_out[0].copy(), self._info()

    def step(self, action):
        w = self._worlds
        if self._rngs[0] is None:
            raise RuntimeError("step: call reset() first")
        a = _action("action", action, (3,)).reshape(1, 3)
        w.mode[0] = K.MODE_STEP
        w.run(a)
        w.steps[0] += 1
        out = int(w.outcome[0])
        terminated = out != 0
        truncated = (not terminated) and int(w.steps[0]) >= self.task.max_episode_steps
        return (w.obs_out[0].copy(), float(w.fout[0, K.F_REWARD]), bool(terminated), bool(truncated), self._info())


class AvoidVectorEnv(VectorEnv):
    """``num_envs`` environments of :class:`AvoidEnv`, advanced together by one compiled
    ``prange`` call per step (the batch kernel's loop over worlds), with next-step auto-reset.

    Auto-reset (``AutoresetMode.NEXT_STEP``, Gymnasium's default): the step after a world
    terminates or truncates resets it (its action is ignored) and returns its first observation
    with reward 0, as ``SyncVectorEnv`` does. ``scene_pool`` defaults to 1,024 scenes (generated
    on first use). Infos: every key of :class:`AvoidEnv` as an (num_envs,) array, with the
    ``_key`` masks Gymnasium's vector API uses (all true).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, task: TaskSettings, num_envs: int = 1, *, scene_pool: int | None = 1024, pool_seed: int = 0,
                 safety_layer: bool = False, render_mode: str | None = None, **overrides: Any):
        if render_mode is not None:
            raise ValueError(f"render_mode: this environment does not render, got {render_mode!r}")
        self.task = task.with_overrides(**overrides)
        self._worlds = Worlds(self.task, num_envs, scene_pool, pool_seed, safety=safety_layer)
        self.num_envs = self._worlds.W
        self.single_observation_space, self.single_action_space = _spaces(self.task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._needs_reset = np.zeros(self.num_envs, bool)

    @property
    def safety_layer(self) -> bool:
        return self._worlds.safety

    def set_safety_layer(self, enabled: bool) -> None:
        """Switch the gyroscopic safety layer on or off for every world (next step)."""
        self._worlds.set_safety(enabled)

    def _with_masks(self, info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        ones = np.ones(self.num_envs, bool)
        out = {}
        for k, v in info.items():
            out[k] = v
            out["_" + k] = ones.copy()
        return out

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) or seed is None else None)
        W = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * W
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(W)]
        else:
            if len(seed) != W:
                raise ValueError(f"seed: a list must have num_envs = {W} entries, got {len(seed)}")
            seeds = list(seed)
        if self._rngs is None or seed is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]   # world i: seed + i, as SyncVectorEnv
        self._worlds.reset_worlds(range(W), self._rngs)
        self._needs_reset[:] = False
        return self._worlds.obs_out.copy(), self._with_masks(_infos(self._worlds))

    def step(self, actions):
        w = self._worlds
        if self._rngs is None:
            raise RuntimeError("step: call reset() first")
        a = _action("actions", actions, (self.num_envs, 3))
        done = np.flatnonzero(self._needs_reset)
        for i in done:
            seed, packed = w.pool.draw(self._rngs[i])
            w.load(int(i), packed, seed)
        w.mode[:] = K.MODE_STEP
        w.mode[done] = K.MODE_OBSERVE
        w.run(a)
        stepped = ~self._needs_reset
        w.steps[stepped] += 1
        terminated = (w.outcome != 0) & stepped
        truncated = (~terminated) & stepped & (w.steps >= self.task.max_episode_steps)
        self._needs_reset = terminated | truncated
        reward = np.where(stepped, w.fout[:, K.F_REWARD], 0.0)
        return (w.obs_out.copy(), reward, terminated, truncated, self._with_masks(_infos(w)))


class QuadrotorAvoidEnv(AvoidEnv):
    """The quadrotor task (``gyroavoid/Quadrotor-v0``): :data:`~.core.QUADROTOR_TASK`."""

    def __init__(self, **kwargs: Any):
        super().__init__(QUADROTOR_TASK, **kwargs)


class SatelliteAvoidEnv(AvoidEnv):
    """The satellite task (``gyroavoid/Satellite-v0``): :data:`~.core.SATELLITE_TASK`."""

    def __init__(self, **kwargs: Any):
        super().__init__(SATELLITE_TASK, **kwargs)


class QuadrotorAvoidVectorEnv(AvoidVectorEnv):
    """``num_envs`` quadrotor tasks on the batch kernel (``make_vec("gyroavoid/Quadrotor-v0", ...)``)."""

    def __init__(self, num_envs: int = 1, **kwargs: Any):
        super().__init__(QUADROTOR_TASK, num_envs, **kwargs)


class SatelliteAvoidVectorEnv(AvoidVectorEnv):
    """``num_envs`` satellite tasks on the batch kernel (``make_vec("gyroavoid/Satellite-v0", ...)``)."""

    def __init__(self, num_envs: int = 1, **kwargs: Any):
        super().__init__(SATELLITE_TASK, num_envs, **kwargs)
