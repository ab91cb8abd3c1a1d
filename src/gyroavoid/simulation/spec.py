"""What a simulation is made of: vehicles, obstacles, environment (typed, validated, SI units).

A :class:`Scenario` can be built in code or loaded from TOML (:mod:`gyroavoid.scenarios`).
Rotations are stored as 3 × 3 matrices; quaternions (w, x, y, z) are accepted by
:func:`gyroavoid.geometry.quat_to_matrix`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..control.config import ControllerConfig
from ..geometry.shapes import Shape

__all__ = ["Goal", "VehicleSpec", "ObstacleSpec", "Environment", "Scenario"]


def _vec(name: str, v, n: int = 3) -> np.ndarray:
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name}: must have {n} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite numbers, got {list(arr)}")
    arr.setflags(write=False)
    return arr


def _rot(name: str, R) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"{name}: must be a finite 3 x 3 rotation matrix")
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: is not a rotation matrix (RᵀR ≠ I or det < 0)")
    R = R.copy()
    R.setflags(write=False)
    return R


@dataclass(frozen=True, eq=False)
class Goal:
    """Where a vehicle should come to rest: position (m), optional attitude, tolerance (m)."""

    position: np.ndarray
    attitude: np.ndarray | None = None   # (3, 3) or None when attitude is not controlled
    tolerance: float = 0.05              # position error under which the goal counts as reached, m

    def __post_init__(self):
        object.__setattr__(self, "position", _vec("goal.position", self.position))
        if self.attitude is not None:
            object.__setattr__(self, "attitude", _rot("goal.attitude", self.attitude))
        if not math.isfinite(self.tolerance) or self.tolerance <= 0:
            raise ValueError(f"goal.tolerance: must be a finite number > 0, got {self.tolerance!r}")


@dataclass(frozen=True, eq=False)
class VehicleSpec:
    """One vehicle: model parameters, initial state, goal, controller and shape."""

    name: str
    params: Any                          # a vehicle parameter set, e.g. SatelliteParams
    goal: Goal
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))          # m
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))          # m/s
    attitude: np.ndarray = field(default_factory=lambda: np.eye(3))            # (3, 3)
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad/s, body
    controller: ControllerConfig | None = None   # None: the model's default
    shape: Shape | None = None                   # None: the model's default

    def __post_init__(self):
        object.__setattr__(self, "position", _vec("position", self.position))
        object.__setattr__(self, "velocity", _vec("velocity", self.velocity))
        object.__setattr__(self, "attitude", _rot("attitude", self.attitude))
        object.__setattr__(self, "angular_velocity", _vec("angular_velocity", self.angular_velocity))
        self.params.validated()
        if self.controller is None:
            object.__setattr__(self, "controller", self.params.default_controller())
        self.controller.validated()
        if self.shape is None:
            object.__setattr__(self, "shape", self.params.default_shape())


@dataclass(frozen=True, eq=False)
class ObstacleSpec:
    """A static convex obstacle; it exists for the controller and the clearance from ``appears_at`` on."""

    shape: Shape
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m
    attitude: np.ndarray = field(default_factory=lambda: np.eye(3))    # (3, 3)
    appears_at: float = 0.0                                            # s
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "position", _vec("position", self.position))
        object.__setattr__(self, "attitude", _rot("attitude", self.attitude))
        if not math.isfinite(self.appears_at) or self.appears_at < 0:
            raise ValueError(f"appears_at: must be a finite number >= 0, got {self.appears_at!r}")


@dataclass(frozen=True, eq=False)
class Environment:
    """External forces: none, constant gravity (m/s²), or the paper's orbital f_ext (rate rad/s)."""

    gravity: np.ndarray | None = None
    orbit_rate: float | None = None

    def __post_init__(self):
        if self.gravity is not None and self.orbit_rate is not None:
            raise ValueError("environment: give gravity or orbit_rate, not both")
        if self.gravity is not None:
            object.__setattr__(self, "gravity", _vec("environment.gravity", self.gravity))
        if self.orbit_rate is not None and (not math.isfinite(self.orbit_rate) or self.orbit_rate <= 0):
            raise ValueError(f"environment.orbit_rate: must be a finite number > 0, got {self.orbit_rate!r}")


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete simulation problem."""

    name: str
    vehicles: tuple[VehicleSpec, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    duration: float = 10.0          # s
    dt: float = 0.01                # controller period h, s (zero-order hold)
    substeps: int = 1               # integrator steps per controller period
    environment: Environment = field(default_factory=Environment)
    description: str = ""
    stop_on_collision: bool = False  # stop the run at the first collision instead of flagging it
    record_every: int = 1            # record one sample every this many controller periods

    def __post_init__(self):
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not self.vehicles:
            raise ValueError("vehicles: at least one vehicle is needed")
        names = [v.name for v in self.vehicles]
        if len(set(names)) != len(names):
            raise ValueError("vehicles: names must be unique")
        for key in ("duration", "dt"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise ValueError(f"{key}: must be a finite number > 0, got {val!r}")
        if self.dt > self.duration:
            raise ValueError(f"dt: must not exceed duration ({self.duration}), got {self.dt}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"substeps: must be an integer >= 1, got {self.substeps!r}")
        if int(self.record_every) != self.record_every or self.record_every < 1:
            raise ValueError(f"record_every: must be an integer >= 1, got {self.record_every!r}")

    @property
    def n_steps(self) -> int:
        """Number of controller periods."""
        return int(round(self.duration / self.dt))
