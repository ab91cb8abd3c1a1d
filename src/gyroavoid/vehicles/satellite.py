"""The ten-thruster nanosatellite of §VI-A (Fig. 1, Fig. 2).

The paper gives the allocation matrix B but no numbers. The values below are this
project's choice for a conceptual 0.3 m cube nanosatellite (6U-class mass), kept here and
nowhere else:

- mass 5 kg; uniform-cube inertia m s²/6 = 0.075 kg m² about each axis;
- thruster offsets a = h = 0.1 m (lateral and vertical, see B);
- body shape: a 0.3 m cube;
- gains: k_x = 1.0 N/m, k_v = 3.0 N s/m (about 0.45 rad/s, damping 0.67 for 5 kg), attitude
  K_R = 0.2 N m, K_ω = 0.3 N m s (about 2.3 rad/s, damping 0.87 for 0.075 kg m²);
  k_g = 10 with v_max = 0.5 m/s, i.e. k_g v_max = 5 kg/s, about m‖ẋ‖ at the ≈ 1 m/s reached
  in Fig. 2 (NOTES.md, "The scale of k_g": the turn radius m‖ẋ‖d/(k_g v_max) must stay below
  d). In the Fig. 2 scene k_g = 2.5 grazes the sphere (9 cm), 5 passes at 23 cm, 10 at 63 cm
  and 25 at 1.27 m but takes twice as long to settle; detection range 2 m.
- baselines (docs/baselines.md): APF k_rep = 0.5 N m³ within d₀ = 1.5 m: the repulsion
  reaches k_x × 7 m (the Fig. 2 start distance) at d ≈ 0.4 m and stops a head-on approach
  at ≈ 1 m/s at 0.17 m; CBF α₀ = 0.25 1/s², α₁ = 1 1/s (double root at 0.5 1/s, about the
  position loop's 0.45 rad/s, so the barrier brakes no harder than the goal loop
  accelerates: ≈ 1 m/s² from 1 m/s), margin 0.1 m, no force bound (this model has no
  thrust limits).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.config import ControllerConfig
from ..geometry.shapes import Box, Shape

__all__ = ["SatelliteParams", "satellite_allocation_matrix"]


def satellite_allocation_matrix(a: float, h: float) -> np.ndarray:
    """B of §VI-A, shape (6, 10): rows τ_x, τ_y, τ_z, f_x, f_y, f_z (body frame)."""
    return np.array([
        [0, -h, 0, h, h, 0, -h, 0, 0, 0],
        [h, 0, -h, 0, 0, h, 0, -h, 0, 0],
        [a, a, a, a, -a, -a, -a, -a, 0, 0],
        [-1, 0, 1, 0, 0, 1, 0, -1, 0, 0],
        [0, -1, 0, 1, -1, 0, 1, 0, 0, 0],
        [0, 0, 0, 0, 0, 0, 0, 0, 1, -1],
    ], dtype=float)


@dataclass(frozen=True)
class SatelliteParams:
    """Physical parameters of the satellite (SI units)."""

    mass: float = 5.0                                  # kg
    inertia: tuple[float, float, float] = (0.075, 0.075, 0.075)  # principal J_x, J_y, J_z, kg m²
    a: float = 0.1                                     # lateral thruster offset, m
    h: float = 0.1                                     # vertical thruster offset, m
    size: tuple[float, float, float] = (0.3, 0.3, 0.3)  # body box side lengths, m
    allocation: tuple[tuple[float, ...], ...] | None = None  # custom B (6 x c); None: §VI-A's B(a, h)

    model_name = "satellite"
    fully_actuated = True

    def validated(self) -> "SatelliteParams":
        _pos("params.mass", self.mass)
        if len(self.inertia) != 3:
            raise ValueError(f"params.inertia: must have 3 numbers, got {len(self.inertia)}")
        for i, j in enumerate(self.inertia):
            _pos(f"params.inertia[{i}]", j)
        _pos("params.a", self.a)
        _pos("params.h", self.h)
        for i, s in enumerate(self.size):
            _pos(f"params.size[{i}]", s)
        return self

    def allocation_matrix(self) -> np.ndarray:
        if self.allocation is not None:
            return np.asarray(self.allocation, dtype=float)
        return satellite_allocation_matrix(self.a, self.h)

    def default_shape(self) -> Shape:
        return Box(self.size)

    @staticmethod
    def default_controller() -> ControllerConfig:
        return ControllerConfig(
            type="gyroscopic", k_x=1.0, k_v=3.0, K_R=(0.2, 0.2, 0.2), K_omega=(0.3, 0.3, 0.3),
            k_g=10.0, v_max=0.5, detection_range=2.0, activation="on-off",
            apf_gain=0.5, apf_range=1.5, cbf_alpha0=0.25, cbf_alpha1=1.0, cbf_margin=0.1, cbf_force_limit=0.0)


def _pos(name, x):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name}: must be a finite number > 0, got {x!r}")
