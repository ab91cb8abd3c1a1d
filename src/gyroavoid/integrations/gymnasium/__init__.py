"""Gymnasium environments on gyroavoid's compiled simulator, and the gyroscopic safety layer.

>>> import gymnasium
>>> import gyroavoid.integrations.gymnasium as ga        # registers the environments
>>> env = ga.GyroscopicSafetyLayer(gymnasium.make("gyroavoid/Quadrotor-v0"))
>>> envs = gymnasium.make_vec("gyroavoid/Quadrotor-v0", num_envs=1024, vectorization_mode="vector_entry_point")

Environment ids: ``gyroavoid/Quadrotor-v0`` and ``gyroavoid/Satellite-v0`` (single:
:class:`QuadrotorAvoidEnv`, :class:`SatelliteAvoidEnv`; vector: :class:`QuadrotorAvoidVectorEnv`,
:class:`SatelliteAvoidVectorEnv`). Observation, action, reward, termination: :mod:`.envs`;
the safety layer: :mod:`.safety`; docs/gymnasium.md. Needs the ``gym`` extra (``pip install
"gyroavoid[gym]"``).
"""
from __future__ import annotations

try:
    import gymnasium as _gymnasium
except ImportError as err:   # pragma: no cover - depends on the install
    raise ImportError('gyroavoid.integrations.gymnasium needs Gymnasium: pip install "gyroavoid[gym]"') from err

from .core import QUADROTOR_TASK, SATELLITE_TASK, TaskSettings
from .envs import (
    AvoidEnv,
    AvoidVectorEnv,
    QuadrotorAvoidEnv,
    QuadrotorAvoidVectorEnv,
    SatelliteAvoidEnv,
    SatelliteAvoidVectorEnv,
)
from .safety import GyroscopicSafetyLayer, GyroscopicSafetyLayerVector

__all__ = ["ENV_IDS", "register_envs", "TaskSettings", "QUADROTOR_TASK", "SATELLITE_TASK", "AvoidEnv",
           "AvoidVectorEnv", "QuadrotorAvoidEnv", "SatelliteAvoidEnv", "QuadrotorAvoidVectorEnv",
           "SatelliteAvoidVectorEnv", "GyroscopicSafetyLayer", "GyroscopicSafetyLayerVector"]

ENV_IDS = ("gyroavoid/Quadrotor-v0", "gyroavoid/Satellite-v0")
_MOD = __name__ + ".envs"


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent).

    This is the function of the package's ``gymnasium.envs`` entry point (pyproject.toml),
    which Gymnasium 0.26–0.29 calls on ``import gymnasium``; Gymnasium 1.x no longer loads
    entry points, and importing this module (or ``make("gyroavoid.integrations.gymnasium:
    gyroavoid/Quadrotor-v0")``) registers them. Episodes truncate themselves
    (``max_episode_steps`` of the task), so no TimeLimit wrapper is registered.
    """
    reg = _gymnasium.envs.registry
    for env_id, name in zip(ENV_IDS, ("Quadrotor", "Satellite")):
        if env_id in reg:
            continue
        _gymnasium.register(id=env_id, entry_point=f"{_MOD}:{name}AvoidEnv",
                            vector_entry_point=f"{_MOD}:{name}AvoidVectorEnv")


register_envs()
