"""The declared interface of a vehicle model's parameter set: what the simulation, the packing
and the drawing read from ``VehicleSpec.params``.

A vehicle model is a frozen dataclass (one per model, registered in :data:`gyroavoid.vehicles.MODELS`
under its ``model_name``) that satisfies :class:`ThrusterModel` (fully actuated: Algorithm 1,
thrusters through an allocation matrix B) or :class:`RotorModel` (under-actuated: Algorithm 2,
one thrust along the body axis e and three torques from rotors). The simulation tells the two
apart by ``fully_actuated`` (a ``Literal`` in each protocol, so a type checker narrows
:data:`VehicleParams` on it) and reads nothing else: no ``hasattr`` probes.
:class:`~gyroavoid.vehicles.SatelliteParams` is a ThrusterModel and
:class:`~gyroavoid.vehicles.QuadrotorParams` a RotorModel, structurally (no base class): two
typed lines at the end of vehicles/__init__.py make mypy check both against their protocol
(``mypy`` runs in tests/test_lint.py).

Units are SI throughout. docs/extending.md says how to add a model.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol

import numpy as np

if TYPE_CHECKING:
    from typing import Self

    from ..control.config import ControllerConfig
    from ..geometry.shapes import Shape

__all__ = ["SceneScale", "VehicleModel", "ThrusterModel", "RotorModel", "VehicleParams"]


@dataclass(frozen=True)
class SceneScale:
    """The scale of the scenes generated for a model (scenarios/generators.py), SI units.

    A straight corridor along x from start to goal; obstacles are placed in it.
    """

    gravity: tuple[float, float, float]   # m/s², world frame ((0, 0, 0): none)
    orbit_rate: float                     # rad/s, HCW orbital forces about the target (0: none)
    dt: float                             # controller period, s
    duration: float                       # s
    length: float                         # corridor length along x (start to goal), m
    width: float                          # corridor width along y, m
    height: float                         # corridor height along z, m
    z_center: float                       # m
    tolerance: float                      # goal tolerance, m
    attitude_goal: bool                   # the goal includes an attitude (identity)
    radius: tuple[float, float]           # default obstacle size range (radius / half size), m
    ref_speed: float                      # peak speed of the pop-up scenes' reference, m/s


class VehicleModel(Protocol):
    """What every vehicle model's parameter set provides.

    - ``model_name``: the key of :data:`gyroavoid.vehicles.MODELS` (``"satellite"``), a class attribute;
    - ``fully_actuated``: True for a ThrusterModel, False for a RotorModel, a class attribute;
    - ``mass``: kg, > 0; ``inertia``: principal moments (J_x, J_y, J_z), kg m², each > 0;
    - ``validated()``: check every field (once per object, checks.ValidatedOnce) and return the
      object; raises ScenarioError / ValueError whose message starts with ``params.FIELD:``;
    - ``default_shape()``: the vehicle's body for distances (a geometry.shapes.Shape, m);
    - ``default_controller(profile)``: the model's gains for ``profile`` ("safe" or "paper");
    - ``scene_scale``: a :class:`SceneScale`, the model's generated scenes (class attribute).
    """

    scene_scale: ClassVar[SceneScale]

    @property
    def model_name(self) -> str: ...

    @property
    def fully_actuated(self) -> bool: ...

    @property
    def mass(self) -> float: ...

    @property
    def inertia(self) -> tuple[float, float, float]: ...

    def validated(self) -> Self: ...

    def default_shape(self) -> Shape: ...

    def default_controller(self, profile: str = ...) -> ControllerConfig: ...


class ThrusterModel(VehicleModel, Protocol):
    """A fully actuated vehicle (Algorithm 1): c thrusters whose thrusts u (N) give the body
    wrench [τ; f] = B u.

    - ``allocation_matrix()``: B, shape (6, c), rows τ_x, τ_y, τ_z (N m per N), f_x, f_y, f_z
      (body frame), rank 6, c ≤ dynamics.actuators.MAX_ACTUATORS;
    - ``thrust_bounds()``: None (unbounded: u = B⁺ w, eq. 13) or (lo (c,), hi (c,)) N with
      lo < hi, the box of the bounded allocation;
    - ``allocation_weight_vector()``: (6,) weights > 0 of the bounded allocation's wrench
      error rows (τ x, y, z; f x, y, z).
    """

    @property
    def fully_actuated(self) -> Literal[True]: ...

    def allocation_matrix(self) -> np.ndarray: ...

    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray] | None: ...

    def allocation_weight_vector(self) -> np.ndarray: ...


class RotorModel(VehicleModel, Protocol):
    """An under-actuated multirotor (Algorithm 2): n rotors at speeds ω_j (rad/s), thrust
    k_t ω² each along the body axis e = z.

    - ``layout()``: (rotor positions (n, 3) m in the body frame, spin signs (n,) ±1);
    - ``n_rotors``: n, the number of controls (one rotor speed each, as saved and plotted);
    - ``rotor_speed_min``, ``rotor_speed_max``: rad/s, 0 ≤ min < max; ``rotor_radius``: m;
      ``motor_time_constant``: s (0: instant motors);
    - ``thrust_envelope(torque_reserve)``: (lo, hi) N, the total-thrust range Algorithm 2 keeps
      u in with ``torque_reserve`` N m of roll/pitch torque left (ValueError naming
      ``controller.torque_reserve`` when it does not fit);
    - ``pack(rec)``: write the model's fields of one ``simulation.world.VEHICLE_DTYPE`` record
      (n_act, mixer, B, u_lo, u_hi, motor_tau, rotor_pos, aerodynamics, k_t, k_m, ...).
    """

    @property
    def fully_actuated(self) -> Literal[False]: ...

    @property
    def n_rotors(self) -> int: ...

    @property
    def rotor_speed_min(self) -> float: ...

    @property
    def rotor_speed_max(self) -> float: ...

    @property
    def rotor_radius(self) -> float: ...

    @property
    def motor_time_constant(self) -> float: ...

    def layout(self) -> tuple[np.ndarray, np.ndarray]: ...

    def thrust_envelope(self, torque_reserve: float = 0.0) -> tuple[float, float]: ...

    def pack(self, rec: Any) -> None: ...


#: the type of ``VehicleSpec.params``: a model of either kind, told apart by ``fully_actuated``
VehicleParams = ThrusterModel | RotorModel
