"""Controller configuration: which law a vehicle runs and its gains, as a frozen dataclass.

Every field has a unit. Vehicle models (:mod:`gyroavoid.vehicles`) supply defaults for each
profile (``default_controller(profile)``); a scenario overrides any subset. The compiled
kernels read the packed record (``VEHICLE_DTYPE`` in :mod:`gyroavoid.simulation.world`).

Profiles (``profile``):

- ``"safe"`` (the default): the rules that keep the promise "never collide, always arrive"
  outside the paper's 10 m scenes (docs/paper-notes.md, "Never collide, always arrive"): the
  smooth activation stays whole until the velocity is tangent (control/activation.py,
  ``ACTIVATION_TANGENT``); the goal terms are bounded so that the speed settles at the cruise
  speed (``cruise_speed``, default v_max: what the detection range and k_g are sized for),
  see :meth:`ControllerConfig.goal_force_limits`; the turn axis is biased near head-on
  (``head_on_band``); and the goal pull follows the boundary of an obstacle it presses into
  (``boundary_follow``, control/boundary_follow.py, with its contact guard: within 0.2 of the range
  the part of the goal pull that presses into an obstacle the goal lies behind is turned along the
  slide); and obstacles that the goal's energy ball
  cannot reach are let go, so the vehicle arrives at a goal just in front of an obstacle at its
  free-space pace (``goal_release``, control/goal_release.py); and a tracked reference never
  commands a velocity towards an obstacle in range (``approach_free_velocity``,
  control/gyroscopic.py).
- ``"paper"``: version 0.2's rules, the paper's law as printed with this project's documented
  departures (errata, smooth activation for the quadrotor): linear goal terms unless
  ``force_limit_*`` are given, the paper's axis of eq. (8), no boundary following. The
  reproductions of Fig. 2, 3 and 4 use it.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from ..checks import ValidatedOnce, boolean, in_interval, is_number, non_negative, one_of, positive, sized
from ..errors import ScenarioError
from . import methods

__all__ = ["CONTROLLER_TYPES", "ACTIVATIONS", "DESIRED_VELOCITY_RULES", "DERIVATIVES", "PROFILES", "DEFAULT_PROFILE",
           "CRUISE_DAMPING_RATIO", "ControllerConfig"]

CONTROLLER_TYPES = tuple(m.name for m in methods.BUILTIN_METHODS)   # the built-in ones; more can be registered
ACTIVATIONS = ("on-off", "smooth")
DESIRED_VELOCITY_RULES = ("brake", "project")
DERIVATIVES = ("finite-difference", "exact")
PROFILES = ("safe", "paper")
DEFAULT_PROFILE = "safe"
CRUISE_DAMPING_RATIO = 3.0   # safe profile: F_v = 3 k_v v_c when force_limit_velocity is not given


#: fields that may be 0 (0: off or unbounded); every other number must be > 0
_ZERO_ALLOWED = ("k_g", "gyro_force_limit", "cbf_margin", "cbf_force_limit", "force_limit_position",
                 "force_limit_velocity", "torque_reserve", "cruise_speed", "head_on_band")
#: fractions in (0, 1] (head_on_band also 0)
_BANDS = ("distance_band", "heading_band", "follow_band", "head_on_band", "release_margin", "apf_band")


@dataclass(frozen=True)
class ControllerConfig(ValidatedOnce):
    """Gains and options of the avoidance controller (Algorithms 1 and 2)."""

    type: str = "gyroscopic"                  # "gyroscopic", "apf", "cbf" (baselines), "none", or a registered one (methods.py)
    k_x: float = 1.0                          # position gain, N/m (eq. 6)
    k_v: float = 1.0                          # velocity gain, N s/m (eq. 6)
    K_R: tuple[float, float, float] = (1.0, 1.0, 1.0)      # attitude gain, N m (eq. 14)
    K_omega: tuple[float, float, float] = (1.0, 1.0, 1.0)  # rate gain, N m s (eq. 14)
    k_eta: float = 1.0                        # backstepping gain on η, 1/s (eq. 22)
    k_zeta: float = 1.0                       # backstepping gain on ζ, 1/s (eq. 27)
    k_g: float = 1.0                          # gyroscopic gain (eq. 7), kg: Γ = k_g v_max / d is in kg/s
    v_max: float = 1.0                        # speed scale of eq. (7), m/s
    detection_range: float = 2.0              # obstacles farther than this are not seen, m
    gyro_force_limit: float = 0.0             # smooth bound on ‖Γẋ‖, N (0: unbounded, as in the paper)
    activation: str = "on-off"                # "on-off" (paper) or "smooth" (C², see activation.py)
    distance_band: float = 0.5                # smooth: fraction of the range over which w rises
    heading_band: float = 0.5                 # smooth: cos β at which w reaches 1
    desired_velocity: str = "brake"           # eq. (12) rule: "brake" (paper) or "project"
    derivatives: str = "finite-difference"    # Algorithm 2: "finite-difference" (paper) or "exact"
    # Baselines (docs/baselines.md); they replace Γẋ in f_d. Vehicle models set their own defaults.
    apf_gain: float = 0.5                     # APF: k_rep of the FIRAS repulsion (control/apf.py, A1), N m³
    apf_range: float = 1.5                    # APF: influence distance d₀, m (≤ detection_range)
    apf_band: float = 0.5                     # APF, smooth activation: band b of S((d₀ − d)/(b d₀)), in (0, 1]
    cbf_alpha0: float = 0.25                  # CBF: α₀ of ḧ + α₁ḣ + α₀h ≥ 0 (control/cbf.py, C1), 1/s²
    cbf_alpha1: float = 1.0                   # CBF: α₁, 1/s
    cbf_margin: float = 0.1                   # CBF: d_safe of the barrier h = d − d_safe, m (≥ 0)
    cbf_force_limit: float = 0.0              # CBF: bound ‖f‖ ≤ f_max on the filtered force, N (0: none)
    # Control bounds (docs/control-bounds.md §2.2): the goal terms through the smooth limiter
    # φ_F(y) = y / √(1 + ‖y‖²/F²); 0: unbounded, the paper's linear k_x Δx and k_v Δẋ
    force_limit_position: float = 0.0         # F_x: bound on the position term k_x Δx, N (0: unbounded)
    force_limit_velocity: float = 0.0         # F_v: bound on the velocity term k_v Δẋ, N (0: unbounded)
    torque_reserve: float = 0.0               # τ_r: quadrotor roll/pitch torque kept available at any thrust, N m
    # Profile (module docstring): "safe" (default) or "paper" (version 0.2's rules, Fig. 2–4)
    profile: str = DEFAULT_PROFILE
    cruise_speed: float = 0.0                 # safe: speed the bounded goal terms settle at, m/s (0: v_max)
    head_on_band: float = 0.1                 # safe: sin β below which the turn axis is biased (control/gyroscopic.py)
    boundary_follow: bool = True              # safe: follow the boundary of an obstacle the goal lies behind (+ contact guard)
    follow_band: float = 0.2                  # safe: band of h (goal beyond the plane), in detection ranges (boundary_follow.py)
    goal_release: bool = True                 # safe: let go of obstacles the goal's energy ball cannot reach (goal_release.py)
    release_margin: float = 0.1               # safe: clearance margin (and band) of the release, in detection ranges (at most)
    motor_compensation: bool = True           # multirotor: lead the rotor commands by the motor lag τ_m (kernel.py)
    chain_coupling: float = 1.0               # k_c, kg/s²: Algorithm 2's V₂ weight 1/k_c on ‖η‖², ‖ζ‖² (1: the paper)
    # A registered method's own gains (control/methods.py): an object of its gains dataclass, built
    # from a table (``gains = { ... }``) when one is given; None for the built-in methods
    gains: Any = None

    def __post_init__(self):
        m = _registered(self.type)
        if m is None or m.gains is None:
            return
        g = self.gains
        if g is None or isinstance(g, Mapping):
            names = {f.name for f in dataclasses.fields(m.gains) if f.init}
            for k in (g or {}):
                if k not in names:
                    raise ScenarioError(f"unknown field of the {m.name!r} method's gains; allowed: "
                                        f"{', '.join(sorted(names)) or 'none'}", f"controller.gains.{k}")
            try:
                g = m.gains(**dict(g or {}))
            except ScenarioError:
                raise
            except (TypeError, ValueError) as err:   # its own check: "field: problem"
                field, _, problem = str(err).partition(": ")
                if problem and field in names:
                    raise ScenarioError(problem, f"controller.gains.{field}") from None
                raise ScenarioError(str(err), "controller.gains") from None
            object.__setattr__(self, "gains", g)

    @property
    def safe(self) -> bool:
        return self.profile == "safe"

    def goal_force_limits(self) -> tuple[float, float]:
        """(F_x, F_v) N of the bounded goal terms the loop uses (0: unbounded, linear).

        Given ``force_limit_position``/``force_limit_velocity`` are used as they are. Under the
        safe profile a missing F_v is 3 k_v v_c and a missing F_x is φ_{F_v}(k_v v_c) =
        k_v v_c / √(1 + (k_v v_c / F_v)²), with v_c = ``cruise_speed`` (or v_max): far from
        the goal the position term is F_x and the speed settles where the velocity term
        balances it, at exactly v_c, from below (a first-order lag from rest).
        """
        F_x, F_v = float(self.force_limit_position), float(self.force_limit_velocity)
        if not self.safe:
            return F_x, F_v
        vc = self.cruise_speed if self.cruise_speed > 0.0 else self.v_max
        if F_v == 0.0:
            F_v = CRUISE_DAMPING_RATIO * self.k_v * vc
        if F_x == 0.0:
            F_x = self.k_v * vc / math.sqrt(1.0 + (self.k_v * vc / F_v) ** 2)
        return F_x, F_v

    def with_overrides(self, **kwargs) -> ControllerConfig:
        return replace(self, **kwargs).validated()

    def _check(self) -> None:
        """Every field (paths ``controller.FIELD``); :meth:`validated` runs this once per object
        and raises ScenarioError (a ValueError) on the first bad field."""
        one_of(self.type, "controller.type", methods.method_names())
        m = _registered(self.type)
        if m is None and self.gains is not None:
            raise ScenarioError(f"only a registered method has gains; {self.type!r} takes its own fields of the "
                                "controller table", "controller.gains")
        if m is not None and m.gains is None and self.gains is not None:
            raise ScenarioError(f"the {m.name!r} method has no gains", "controller.gains")
        if m is not None and m.gains is not None and not isinstance(self.gains, m.gains):
            raise ScenarioError(f"must be a table of the {m.name!r} method's gains, got {type(self.gains).__name__}",
                                "controller.gains")
        one_of(self.activation, "controller.activation", ACTIVATIONS)
        one_of(self.desired_velocity, "controller.desired_velocity", DESIRED_VELOCITY_RULES)
        one_of(self.profile, "controller.profile", PROFILES)
        for name in ("boundary_follow", "goal_release", "motor_compensation"):
            boolean(getattr(self, name), f"controller.{name}")
        one_of(self.derivatives, "controller.derivatives", DERIVATIVES)
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("K_R", "K_omega"):
                for x in sized(v, f"controller.{f.name}", 3):
                    positive(x, f"controller.{f.name}")
            elif is_number(f.default):   # a numeric field: a number, whatever was passed (a list, a string: no)
                (non_negative if f.name in _ZERO_ALLOWED else positive)(v, f"controller.{f.name}")
        for name in _BANDS:
            in_interval(getattr(self, name), f"controller.{name}", 0.0, 1.0, closed="(]" if name != "head_on_band" else "[]")
        if self.type == "apf" and self.apf_range > self.detection_range:
            raise ValueError(f"controller.apf_range: must not exceed detection_range ({self.detection_range!r} m): "
                             f"an obstacle is seen only within it, got {self.apf_range!r}")
        if self.type == "cbf" and self.cbf_margin >= self.detection_range:
            raise ValueError(f"controller.cbf_margin: must be below detection_range ({self.detection_range!r} m), "
                             f"got {self.cbf_margin!r}")


methods.reserve_names(f.name for f in fields(ControllerConfig))


def _registered(name: Any) -> methods.AvoidanceMethod | None:
    """The registered (not built-in) method of that name, else None."""
    try:
        m = methods.method(name)
    except (KeyError, TypeError):
        return None
    return None if m.builtin else m
