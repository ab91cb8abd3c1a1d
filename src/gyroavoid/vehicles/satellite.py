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
  in Fig. 2 (docs/paper-notes.md, "The scale of k_g": the turn radius m‖ẋ‖d/(k_g v_max) must stay below
  d). In the Fig. 2 scene k_g = 2.5 grazes the sphere (9 cm), 5 passes at 23 cm, 10 at 63 cm
  and 25 at 1.27 m but takes twice as long to settle; detection range 2 m.
- baselines (docs/baselines.md): APF k_rep = 0.5 N m³ within d₀ = 1.5 m: the repulsion
  reaches k_x × 7 m (the Fig. 2 start distance) at d ≈ 0.4 m and stops a head-on approach
  at ≈ 1 m/s at 0.17 m; CBF α₀ = 0.25 1/s², α₁ = 1 1/s (double root at 0.5 1/s, about the
  position loop's 0.45 rad/s, so the barrier brakes no harder than the goal loop
  accelerates: ≈ 1 m/s² from 1 m/s), margin 0.1 m, no force bound (the default model has
  no thrust limits).

Thrust bounds (docs/control-bounds.md §1): by default the thrusts are unbounded and allocated
with the pseudo-inverse of eq. (13), as in the paper. ``thrust_max`` (N; one number for all
thrusters or one per thruster) bounds them to [thrust_min, thrust_max] (thrust_min default 0:
one-way thrusters) and selects the bounded allocation, which shares an unreachable wrench's
error by ``allocation_weights`` (6 weights on the rows τ_x, τ_y, τ_z, f_x, f_y, f_z; default
:func:`~gyroavoid.dynamics.bounded_allocation.force_priority_weights` (0.01): 1 N of force
error costs as much as 0.01 N m of torque error).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ..checks import ValidatedOnce, is_number, numbers, positive, sized
from ..control.config import DEFAULT_PROFILE, PROFILES, ControllerConfig
from ..dynamics.actuators import allocation_pseudo_inverse
from ..dynamics.bounded_allocation import bounded_allocation, force_priority_weights
from ..geometry.shapes import Box, Shape
from .model import SceneScale

SAFE_BANDWIDTH = 0.6   # rad/s: the safe profile's position-loop bandwidth ω (ζ = 1)

__all__ = ["SatelliteParams", "satellite_allocation_matrix", "SAFE_BANDWIDTH"]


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
class SatelliteParams(ValidatedOnce):
    """Physical parameters of the satellite (SI units)."""

    mass: float = 5.0                                  # kg
    inertia: tuple[float, float, float] = (0.075, 0.075, 0.075)  # principal J_x, J_y, J_z, kg m²
    a: float = 0.1                                     # lateral thruster offset, m
    h: float = 0.1                                     # vertical thruster offset, m
    size: tuple[float, float, float] = (0.3, 0.3, 0.3)  # body box side lengths, m
    allocation: tuple[tuple[float, ...], ...] | None = None  # custom B (6 x c); None: §VI-A's B(a, h)
    thrust_max: float | tuple[float, ...] | None = None  # N, all thrusters or one each; None: unbounded (eq. 13's B⁺)
    thrust_min: float | tuple[float, ...] = 0.0          # N, all thrusters or one each (used only with thrust_max)
    allocation_weights: tuple[float, ...] | None = None  # 6 wrench weights [τ x, y, z; f x, y, z]; None: the default

    model_name: ClassVar[str] = "satellite"
    fully_actuated: ClassVar[Literal[True]] = True    # a ThrusterModel (vehicles/model.py): Algorithm 1
    #: generated scenes (scenarios/generators.py): the Fig. 2 scale, 8 m, orbital f_ext with
    #: ω_c = 0.0011 rad/s, attitude goal; 90 s because an obstacle within the 2 m detection range
    #: of the goal keeps the gyroscopic term on during the final approach, which then settles
    #: with a ≈ 25 s time constant
    scene_scale: ClassVar[SceneScale] = SceneScale(
        gravity=(0.0, 0.0, 0.0), orbit_rate=0.0011, dt=0.01, duration=90.0, length=8.0, width=4.0, height=4.0,
        z_center=0.0, tolerance=0.05, attitude_goal=True, radius=(0.3, 0.7), ref_speed=0.5)

    def __post_init__(self):
        # arrays and lists (from code) become tuples, so the parameter set stays hashable
        for name in ("thrust_max", "thrust_min", "allocation_weights"):
            v = getattr(self, name)
            if isinstance(v, (list, np.ndarray)):
                object.__setattr__(self, name, tuple(np.asarray(v).reshape(-1).tolist()))

    def _check(self) -> None:
        """Every field, then the allocation (B of rank 6: every wrench can be asked for) and the
        thrust box; :meth:`validated` runs this once (checks.ValidatedOnce)."""
        positive(self.mass, "params.mass")
        for i, j in enumerate(sized(self.inertia, "params.inertia", 3)):
            positive(j, f"params.inertia[{i}]")
        positive(self.a, "params.a")
        positive(self.h, "params.h")
        for i, x in enumerate(self.size):
            positive(x, f"params.size[{i}]")
        try:
            B = self.allocation_matrix()
        except (TypeError, ValueError):
            raise ValueError("params.allocation: must be a 6 x c matrix of numbers") from None
        allocation_pseudo_inverse(B, name="params.allocation")   # 6 x c, c <= MAX_ACTUATORS, finite, rank 6
        self._validate_thrust(B)

    def _validate_thrust(self, B: np.ndarray) -> None:
        if self.allocation_weights is not None:
            w = numbers(self.allocation_weights, "params.allocation_weights")
            if len(w) != 6:
                raise ValueError(f"params.allocation_weights: must have 6 numbers (torque x, y, z; force x, y, z), "
                                 f"got {len(w)}")
            for i, x in enumerate(w):
                positive(x, f"params.allocation_weights[{i}]")
        if self.thrust_max is None:
            if any(x != 0.0 for x in numbers(self.thrust_min, "params.thrust_min")):
                raise ValueError("params.thrust_min: needs thrust_max (without it the thrusts are unbounded, "
                                 "allocated with the pseudo-inverse of eq. 13)")
            return
        c = B.shape[1]
        hi = _bound("params.thrust_max", self.thrust_max, c)
        lo = _bound("params.thrust_min", self.thrust_min, c)
        for i in range(c):
            if not hi[i] > lo[i]:
                which = "" if c == 1 or (is_number(self.thrust_max) and is_number(self.thrust_min)) else f"[{i}]"
                raise ValueError(f"params.thrust_max{which}: must exceed thrust_min{which} ({float(lo[i])!r} N), "
                                 f"got {float(hi[i])!r}")
        if np.all(lo <= 0.0) and np.all(hi >= 0.0):
            return   # u = 0 is admissible: the zero wrench is reachable
        _, err, _ = bounded_allocation(B, np.zeros(6), lo, hi)
        scale = float(np.abs(B).sum(axis=0).max()) * float(max(np.abs(lo).max(), np.abs(hi).max()))
        if not err <= 1e-9 * max(1.0, scale):
            raise ValueError("params.thrust_min: the thrusters cannot produce a zero wrench within "
                             f"[thrust_min, thrust_max] (smallest wrench error {err:.3g}); the vehicle could "
                             "never hold still")

    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(lo (c,), hi (c,)) N of the bounded allocation, or None when the thrusts are unbounded.
        The values were checked by :meth:`validated` (asked again here: a no-op once done)."""
        if self.thrust_max is None:
            return None
        self.validated()
        c = self.allocation_matrix().shape[1]
        return _spread(self.thrust_min, c), _spread(self.thrust_max, c)

    def allocation_weight_vector(self) -> np.ndarray:
        """The (6,) wrench weights of the bounded allocation (the default when none are given)."""
        if self.allocation_weights is None:
            return force_priority_weights(0.01)
        return np.array(self.allocation_weights, dtype=float)

    def allocation_matrix(self) -> np.ndarray:
        if self.allocation is not None:
            return np.asarray(self.allocation, dtype=float)
        return satellite_allocation_matrix(self.a, self.h)

    def default_shape(self) -> Shape:
        return Box(self.size)

    def default_controller(self, profile: str = DEFAULT_PROFILE) -> ControllerConfig:
        """The default gains; ``profile`` "paper" (version 0.2, Fig. 2: the numbers above, the on/off
        switch) or "safe".

        Safe (control/config.py): speed bounded at the cruise speed v_max = 0.5 m/s, the smooth
        tangent activation, boundary following; position gains from the mass and a stated
        bandwidth, k_x = m ω², k_v = 2ζ m ω with ω = 0.6 rad/s, ζ = 1 (1.8 N/m, 6 N s/m for 5 kg);
        k_g = 2 m (k_g v_max = m v_max · 2: the turn radius m‖ẋ‖d/(k_g v_max) is d/2 at cruise,
        docs/paper-notes.md "The scale of k_g"). The CBF baseline's α₀ = 0.25, α₁ = 1 (double root
        p = 0.5 1/s) satisfy its own assumption ψ₁ = ḣ + p h ≥ 0 at first detection for approach
        speeds up to p (R − d_safe) = 0.95 m/s, above the cruise speed.
        """
        if profile not in PROFILES:
            raise ValueError(f"controller.profile: must be one of {', '.join(PROFILES)}, got {profile!r}")
        if profile == "paper":
            return ControllerConfig(
                type="gyroscopic", k_x=1.0, k_v=3.0, K_R=(0.2, 0.2, 0.2), K_omega=(0.3, 0.3, 0.3),
                k_g=10.0, v_max=0.5, detection_range=2.0, activation="on-off",
                apf_gain=0.5, apf_range=1.5, cbf_alpha0=0.25, cbf_alpha1=1.0, cbf_margin=0.1, cbf_force_limit=0.0,
                profile="paper")
        m = self.mass
        w, zeta = SAFE_BANDWIDTH, 1.0
        return ControllerConfig(
            type="gyroscopic", k_x=m * w * w, k_v=2.0 * zeta * m * w, K_R=(0.2, 0.2, 0.2), K_omega=(0.3, 0.3, 0.3),
            k_g=2.0 * m, v_max=0.5, detection_range=2.0, activation="smooth",
            apf_gain=0.1 * m, apf_range=1.5, cbf_alpha0=0.25, cbf_alpha1=1.0, cbf_margin=0.1, cbf_force_limit=0.0,
            profile="safe")


def _bound(name: str, x, c: int) -> np.ndarray:
    """A thrust bound: one number for all c thrusters, or c numbers → (c,) floats (checked)."""
    v = numbers(x, name)
    if not is_number(x) and len(v) != c:
        raise ValueError(f"{name}: must be one number or one per thruster ({c}), got {len(v)}")
    return _spread(x, c)


def _spread(x, c: int) -> np.ndarray:
    """A checked thrust bound as (c,) floats: one number repeated, or the c numbers."""
    return np.full(c, float(x)) if is_number(x) else np.asarray(x, dtype=float).reshape(c)
