"""The gyroscopic safety layer as Gymnasium wrappers.

The policy's velocity command is the reference of the vehicle's stabilising law (eq. 6/19); with
the layer on, the same compiled controller adds the gyroscopic term Γ(s)ẋ of eqs. (7)–(8) for every
obstacle within its detection range and makes the commanded ẋ_d admissible for condition (12)
(the environments' default rule removes the part of the command against Γẋ, by the share σ(w) of
:func:`~gyroavoid.control.gyroscopic.engagement`).
Γẋ does no work (ẋᵀΓẋ = 0), so the layer turns the vehicle around obstacles without adding energy.

The layer has to act at every controller period, inside the compiled loop, not once per
environment step: the wrapper therefore switches the environment's controller (``enabled``) and
reports what it did. With it off the controller is given no obstacle and tracks the command as is.

Per step, ``info`` holds ``safety_layer`` (on/off), ``safety_active`` (Γẋ ≠ 0 during the step),
``safety_weight`` (largest activation weight, 0…1), ``safety_engagement`` (largest σ(w) of
condition (12), 0…1: the share of the conflicting part of the command removed) and
``command_speed`` (‖v_cmd‖, m/s); the wrapper adds ``safety_interventions``, the number of steps
of the episode so far in which the layer acted.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import VectorWrapper

__all__ = ["GyroscopicSafetyLayer", "GyroscopicSafetyLayerVector"]


class GyroscopicSafetyLayer(gymnasium.Wrapper, gymnasium.utils.RecordConstructorArgs):
    """Wrap an :class:`~.envs.AvoidEnv` (possibly inside other wrappers) with the safety layer.

    enabled: True (default) to filter the policy's commands through the gyroscopic term,
    False to pass them through unchanged (the same environment, for comparisons).
    """

    def __init__(self, env: gymnasium.Env, enabled: bool = True):
        gymnasium.utils.RecordConstructorArgs.__init__(self, enabled=enabled)
        gymnasium.Wrapper.__init__(self, env)
        base = env.unwrapped
        if not hasattr(base, "set_safety_layer"):
            raise ValueError(f"env: must be a gyroavoid environment (AvoidEnv), got {type(base).__name__}")
        if not isinstance(enabled, (bool, np.bool_)):
            raise ValueError(f"enabled: must be True or False, got {enabled!r}")
        self.enabled = bool(enabled)
        base.set_safety_layer(self.enabled)
        self._count = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._count = 0
        info["safety_interventions"] = 0
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._count += int(bool(info["safety_active"]))
        info["safety_interventions"] = self._count
        return obs, reward, terminated, truncated, info


class GyroscopicSafetyLayerVector(VectorWrapper):
    """The safety layer on an :class:`~.envs.AvoidVectorEnv` (every world); ``enabled`` as above.

    Adds ``safety_interventions`` (num_envs,): steps of each world's current episode in which the
    layer acted (0 on the step that auto-resets a world).
    """

    def __init__(self, env, enabled: bool = True):
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "set_safety_layer"):
            raise ValueError(f"env: must be a gyroavoid vector environment (AvoidVectorEnv), got {type(base).__name__}")
        if not isinstance(enabled, (bool, np.bool_)):
            raise ValueError(f"enabled: must be True or False, got {enabled!r}")
        self.enabled = bool(enabled)
        base.set_safety_layer(self.enabled)
        self._count = np.zeros(self.num_envs, np.int64)
        self._restart = np.zeros(self.num_envs, bool)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._count[:] = 0
        self._restart[:] = False
        info["safety_interventions"] = self._count.copy()
        info["_safety_interventions"] = np.ones(self.num_envs, bool)
        return obs, info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self._count[self._restart] = 0
        self._count += info["safety_active"]
        self._restart = terminated | truncated
        info["safety_interventions"] = self._count.copy()
        info["_safety_interventions"] = np.ones(self.num_envs, bool)
        return obs, reward, terminated, truncated, info
