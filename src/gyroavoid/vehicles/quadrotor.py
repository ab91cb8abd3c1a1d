"""The quadrotor of §VI-B: four rotors, eqs. (15)–(16), gravity as f_ext (Fig. 4).

Physical parameters are those of the AscTec Hummingbird as published in RotorPy's
parameter set (S. Folk et al., "RotorPy: A Python-based Multirotor Simulator with
Aerodynamics for Education and Research", 2023; file ``vehicles/hummingbird_params.py``):
mass 0.5 kg, J = diag(3.65, 3.68, 7.03)·10⁻³ kg m², arm 0.17 m, rotor radius 0.10 m,
thrust coefficient k_t = 5.57·10⁻⁶ N/(rad/s)², drag-moment coefficient
k_m = 1.36·10⁻⁷ N m/(rad/s)², rotor speeds 0–1500 rad/s. Hover needs ≈ 469 rad/s per rotor.

This project's choices: the rotors in the "+" layout of eq. (15); the vehicle's region
A(R, x) is its bounding sphere of radius arm + rotor radius = 0.27 m (conservative, and a
closed-form distance to every simple obstacle); smooth activation (the paper's on/off
switch makes Algorithm 2's finite differences spike, see control/activation.py); and the
gains below, chosen in the Fig. 4 scene: a slow position loop (k_x = 0.15 N/m,
k_v = 0.5 N s/m: 0.55 rad/s, damping 0.91 for 0.5 kg) so the vehicle meets the obstacle at
about 1 m/s ("at low speeds", §VI-B), a faster backstepping chain (k_η = 6, k_ζ = 12 1/s),
and a strong but bounded gyroscopic term: k_g v_max = 5 kg/s, about 10 m‖ẋ‖ there, with the
smooth bound gyro_force_limit = 1.5 N (≈ 0.3 m g, see control/gyroscopic.py) so the lateral
force never asks the rotors for more than they have. Measured over 180 randomised cylinder
and sphere placements (tests/test_quadrotor.py has the set): without the bound, k_g = 0.7
was the largest gain that never saturated a rotor, and a head-on approach to a tall cylinder
then slid into it (−3 cm); with the bound and k_g = 5 every placement cleared by ≥ 0.37 m,
every head-on case by ≥ 0.10 m, rotors stayed within 349–565 rad/s in Fig. 4. With k_x = 1
the vehicle reaches ≈ 3 m/s and the run diverges.

Baselines (docs/baselines.md): APF k_rep = 0.02 N m³ within d₀ = 0.8 m (below the 1 m
detection range; smooth fade over the outer half, as the activation): it balances the
≈ 0.9 N goal pull of a 6 m approach at d ≈ 0.2 m and stops a 1 m/s head-on approach at
≈ 0.13 m in a point-mass check; CBF α₀ = 1 1/s², α₁ = 2 1/s (double root 1 1/s, braking
≈ 2 m/s² ≈ 1 N from 1 m/s, within the gyroscopic bound's scale), margin 0.1 m, and
‖f_d‖ ≤ 9.81 N = 2 m g (total thrust, since ‖f‖ = u for this model; the rotors give up to
≈ 50 N but the mixer needs headroom for torques).

Rotor limits: ``rotor_speed_min``/``rotor_speed_max`` (rad/s), or both at once as
``rotor_speed_limits = (min, max)``. The backstepping chain keeps its thrust inside
:meth:`QuadrotorParams.thrust_envelope`, the range that leaves the controller's
``torque_reserve`` of roll/pitch torque available (docs/control-bounds.md §2.2).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ..checks import ValidatedOnce, non_negative, positive, sized
from ..control.config import DEFAULT_PROFILE, PROFILES, ControllerConfig
from ..dynamics.actuators import MAX_ACTUATORS
from ..geometry.shapes import Shape, Sphere
from .model import SceneScale

__all__ = ["QuadrotorParams", "SAFE_BANDWIDTH", "PRESETS"]

SAFE_BANDWIDTH = 1.5   # rad/s: the safe profile's position-loop bandwidth ω (ζ = 1)


@dataclass(frozen=True)
class QuadrotorParams(ValidatedOnce):
    """Physical parameters of the quadrotor (SI units)."""

    mass: float = 0.5                                       # kg
    inertia: tuple[float, float, float] = (3.65e-3, 3.68e-3, 7.03e-3)  # kg m²
    arm: float = 0.17                                       # rotor distance from the centre, m
    rotor_radius: float = 0.10                              # m
    k_t: float = 5.57e-6                                    # thrust coefficient, N/(rad/s)²
    k_m: float = 1.36e-7                                    # drag moment coefficient, N m/(rad/s)²
    rotor_speed_min: float = 0.0                            # rad/s
    rotor_speed_max: float = 1500.0                         # rad/s
    yaw_damping: float = 2.0                                # k_yaw of Algorithm 2's yaw-rate damping, 1/s
    thrust_floor: float = 0.05                              # u is kept above this before dividing, N
    rotor_speed_limits: tuple[float, float] | None = None   # (min, max) rad/s: sets rotor_speed_min/max
    # Multirotor as data (docs/multirotors.md). None: the paper's "+" quadrotor of eq. (15) at ``arm``.
    rotor_positions: tuple[tuple[float, float, float], ...] | None = None   # (n, 3) body frame, m
    rotor_directions: tuple[float, ...] | None = None   # (n,) +1: drag moment +k_m ω² e on the body, −1: −
    motor_time_constant: float = 0.0                    # τ_m s of ω̇ = (ω_cmd − ω)/τ_m; 0: instant motors
    # RotorPy's aerodynamics for the simulated plant (dynamics/aero.py; all 0: none, the paper)
    drag_coefficients: tuple[float, float, float] = (0.0, 0.0, 0.0)   # c_Dx, c_Dy, c_Dz parasitic, N/(m/s)²
    rotor_drag: float = 0.0                             # k_d, rotor (H-force) drag, kg/rad
    induced_inflow: float = 0.0                         # k_z, kg/rad
    translational_lift: float = 0.0                     # k_h, kg/m
    flapping: float = 0.0                               # k_flap, kg m/rad

    model_name: ClassVar[str] = "quadrotor"
    fully_actuated: ClassVar[Literal[False]] = False   # a RotorModel (vehicles/model.py): Algorithm 2
    #: generated scenes (scenarios/generators.py): the Fig. 4 scale, 6 m at ≈ 1 m/s, goal 1.5 m up, gravity
    scene_scale: ClassVar[SceneScale] = SceneScale(
        gravity=(0.0, 0.0, -9.81), orbit_rate=0.0, dt=0.002, duration=40.0, length=6.0, width=3.0, height=2.0,
        z_center=1.5, tolerance=0.05, attitude_goal=False, radius=(0.15, 0.4), ref_speed=1.0)

    def __post_init__(self):
        lim = self.rotor_speed_limits
        if lim is None or (isinstance(lim, tuple) and len(lim) == 2 and lim == (self.rotor_speed_min,
                                                                              self.rotor_speed_max)):
            return
        if isinstance(lim, (str, bytes)) or not hasattr(lim, "__len__") or len(lim) != 2:
            raise ValueError(f"params.rotor_speed_limits: must be [min, max] (rad/s), got {lim!r}")
        lo, hi = (non_negative(x, f"params.rotor_speed_limits[{i}]") for i, x in enumerate(lim))
        if not lo < hi:
            raise ValueError(f"params.rotor_speed_limits: min must be below max, got [{lo!r}, {hi!r}]")
        # an explicit rotor_speed_min/max that disagrees (a value other than the class default)
        for name, v in (("rotor_speed_min", lo), ("rotor_speed_max", hi)):
            given = getattr(self, name)
            if given != v and given != getattr(type(self), name):
                raise ValueError(f"params.rotor_speed_limits: give rotor_speed_limits or {name}, not both "
                                 f"({name} = {given!r}, rotor_speed_limits = [{lo!r}, {hi!r}])")
        object.__setattr__(self, "rotor_speed_limits", (lo, hi))
        object.__setattr__(self, "rotor_speed_min", lo)
        object.__setattr__(self, "rotor_speed_max", hi)

    @staticmethod
    def presets() -> dict[str, Callable[[], QuadrotorParams]]:
        """Named parameter sets, name → factory (:data:`PRESETS`, filled by vehicles/multirotors.py)."""
        return PRESETS

    def _check(self) -> None:
        """Every field, then the rotor layout (4 to MAX_ACTUATORS rotors, ±1 spins, a mixing
        matrix of rank 4); :meth:`validated` runs this once (checks.ValidatedOnce)."""
        for name in ("mass", "arm", "rotor_radius", "k_t", "k_m", "rotor_speed_max", "yaw_damping",
                     "thrust_floor"):
            positive(getattr(self, name), f"params.{name}")
        for i, j in enumerate(sized(self.inertia, "params.inertia", 3)):
            positive(j, f"params.inertia[{i}]")
        non_negative(self.rotor_speed_min, "params.rotor_speed_min")
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise ValueError("params.rotor_speed_min: must be below rotor_speed_max")
        non_negative(self.motor_time_constant, "params.motor_time_constant")
        for i, x in enumerate(sized(self.drag_coefficients, "params.drag_coefficients", 3)):
            non_negative(x, f"params.drag_coefficients[{i}]")
        for name in ("rotor_drag", "induced_inflow", "translational_lift", "flapping"):
            non_negative(getattr(self, name), f"params.{name}")
        pos, dirs = self.layout()
        n = pos.shape[0]
        if not 4 <= n <= MAX_ACTUATORS:
            raise ValueError(f"params.rotor_positions: needs 4 to {MAX_ACTUATORS} rotors, got {n}")
        if not np.all(np.isfinite(pos)):
            raise ValueError("params.rotor_positions: must be finite numbers (m)")
        if dirs.shape != (n,):
            raise ValueError(f"params.rotor_directions: needs one entry per rotor ({n}), got {dirs.size}")
        if not np.all(np.abs(np.abs(dirs) - 1.0) == 0.0):
            raise ValueError(f"params.rotor_directions: each must be +1 or -1, got {tuple(dirs.tolist())}")
        M = self.mixing_matrix()
        row = np.abs(M).max(axis=1, keepdims=True)
        rank = int(np.linalg.matrix_rank(M / np.where(row > 0.0, row, 1.0), tol=1e-9))
        if rank < 4:
            raise ValueError(f"params.rotor_positions: this layout cannot produce thrust and three independent "
                             f"torques (mixing matrix rank {rank} < 4; e.g. all rotors on one line)")

    # ------------------------------------------------------------------ the rotors as data
    def layout(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions (n, 3) m, body; spin signs σ (n,)) of the rotors.

        Default: eq. (15)'s "+" quadrotor, rotor 1 at (l, 0, 0), 2 at (0, −l, 0), 3 at (−l, 0, 0),
        4 at (0, l, 0), σ = (+1, −1, +1, −1), so that τ_x = l k_t (s₄ − s₂), τ_y = l k_t (s₃ − s₁),
        τ_z = k_m (s₁ − s₂ + s₃ − s₄) exactly as printed.
        """
        if self.rotor_positions is None:
            l = self.arm
            pos = np.array([[l, 0.0, 0.0], [0.0, -l, 0.0], [-l, 0.0, 0.0], [0.0, l, 0.0]])
        else:
            pos = np.array(self.rotor_positions, dtype=float).reshape(-1, 3)
        if self.rotor_directions is None:
            dirs = np.array([1.0 if j % 2 == 0 else -1.0 for j in range(pos.shape[0])])
        else:
            dirs = np.array(self.rotor_directions, dtype=float).reshape(-1)
        return pos, dirs

    @property
    def has_aero(self) -> bool:
        """True when any aerodynamic coefficient is non-zero (the simulator then models them)."""
        return any(float(c) != 0.0 for c in self.drag_coefficients) or any(
            float(c) != 0.0 for c in (self.rotor_drag, self.induced_inflow, self.translational_lift, self.flapping))

    @property
    def n_rotors(self) -> int:
        return self.layout()[0].shape[0]

    @property
    def is_paper_layout(self) -> bool:
        """True for eq. (15)'s "+" quadrotor: the closed-form mixer (rotor_mixer.mix_prioritised)."""
        return self.rotor_positions is None and self.rotor_directions is None

    def mixing_matrix(self) -> np.ndarray:
        """(4, n): [u; τ_x; τ_y; τ_z] = M s for squared speeds s = ω² (eqs. 15–16 for any layout).

        Column j: k_t (1, y_j, −x_j) and σ_j k_m (the thrust k_t ω² along the body z axis e
        at r_j = (x_j, y_j, z_j) gives the moment r_j × e k_t ω² = k_t ω² (y_j, −x_j, 0); z_j
        does not enter, so non-planar layouts work as well).
        """
        pos, dirs = self.layout()
        return np.vstack([np.full(pos.shape[0], self.k_t), self.k_t * pos[:, 1], -self.k_t * pos[:, 0],
                          self.k_m * dirs])

    @property
    def torque_arm(self) -> float:
        """Smallest rotor distance from the thrust axis, m (``arm`` for the paper's layout)."""
        if self.rotor_positions is None:
            return self.arm
        pos, _ = self.layout()
        return float(np.min(np.hypot(pos[:, 0], pos[:, 1])))

    def thrust_envelope(self, torque_reserve: float = 0.0) -> tuple[float, float]:
        """(lo, hi) N: the total-thrust range of Algorithm 2's chain (docs/control-bounds.md §2.2).

        [4k_tω_min² + τ_r/l, 4k_tω_max² − τ_r/l] (control.saturation.thrust_envelope), with lo
        raised to ``thrust_floor``. ValueError naming ``controller.torque_reserve`` (or
        ``params.thrust_floor``) when the range is empty.
        """
        tr = float(torque_reserve)
        n = float(self.n_rotors)
        lo = n * self.k_t * self.rotor_speed_min * self.rotor_speed_min
        hi = n * self.k_t * self.rotor_speed_max * self.rotor_speed_max
        m = tr / self.torque_arm
        if lo + m >= hi - m:
            raise ValueError(f"controller.torque_reserve: {tr:g} N m does not fit the rotors' thrust range "
                             f"[{lo:.4g}, {hi:.4g}] N (it needs torque_reserve / arm = {m:.4g} N at each end; "
                             f"at most {0.5 * (hi - lo) * self.arm:.4g} N m)")
        lo, hi = max(lo + m, self.thrust_floor), hi - m
        if lo >= hi:
            raise ValueError(f"params.thrust_floor: {self.thrust_floor:g} N leaves no thrust range below "
                             f"{hi:.4g} N (4 k_t rotor_speed_max² − torque_reserve / arm)")
        return lo, hi

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed that holds the vehicle against 9.81 m/s² gravity, rad/s."""
        return math.sqrt(self.mass * 9.81 / (self.n_rotors * self.k_t))

    def default_shape(self) -> Shape:
        """Bounding sphere: the farthest rotor hub plus the rotor radius (arm + radius for eq. 15)."""
        if self.rotor_positions is None:
            return Sphere(self.arm + self.rotor_radius)
        pos, _ = self.layout()
        return Sphere(float(np.max(np.linalg.norm(pos, axis=1))) + self.rotor_radius)

    def default_controller(self, profile: str = DEFAULT_PROFILE) -> ControllerConfig:
        """The default gains; ``profile`` "paper" (version 0.2, Fig. 4: the numbers above) or "safe".

        Safe (control/config.py): the speed is bounded at the cruise speed v_max = 1 m/s, so the
        position loop need not be slow to meet obstacles gently; its gains come from the mass and
        a stated bandwidth, k_x = m ω², k_v = 2ζ m ω with ω = 1.5 rad/s, ζ = 1 (1.125 N/m and
        1.5 N s/m for 0.5 kg), four times below the backstepping chain (k_η = 6 1/s; chosen in the
        head-on cylinder scene with the then k_g = 10 m: ω = 1.2 reached 2 cm at 16.5 s, 1.5 at
        14.4 s, 1.8 at 13.0 s; with the gentle turn below, 1.5 takes 13.5 s to the goal); the
        avoidance term a gentle turn: k_g = 2.5 m (k_g v_max = 2.5 m‖ẋ‖ at cruise; the turn radius
        m‖ẋ‖d/(k_g v_max) is 0.4 d) rising over the outer 80 % of the range (distance_band 0.8),
        with the bound gyro_force_limit = 0.3 m g. Before 2026-12-20 (version 0.3 development) it
        was k_g = 10 m (as in Fig. 4) over the outer half: a hard turn at first detection and
        longer paths, 15.4 s median time to goal on the comparison campaign's common scenes
        against APF's 13.5 s; the gentle turn takes 13.2 s, with the same success and no collision
        (0 also over the 10,000 scenes of ``safe-quadrotor-10k``), at a smaller least clearance
        (0.098 m against 0.178 m; README, the quadrotor comparison; the study was
        docs/studies/gentle-turn-quadrotor.toml). The APF baseline keeps its own
        band (``apf_band`` 0.5). The CBF baseline uses a double root p = 1.5 1/s (α₀ = 2.25 1/s²,
        α₁ = 3 1/s) so that its own assumption ψ₁ = ḣ + p h ≥ 0 holds at first detection
        (h = R − d_safe = 0.9 m) up to 1.35 m/s, above the cruise speed (the paper profile's p = 1
        fails it from 0.9 m/s); its force bound is 2 m g.
        """
        if profile not in PROFILES:
            raise ValueError(f"controller.profile: must be one of {', '.join(PROFILES)}, got {profile!r}")
        if profile == "paper":
            return ControllerConfig(
                type="gyroscopic", k_x=0.15, k_v=0.5, k_eta=6.0, k_zeta=12.0,
                k_g=5.0, v_max=1.0, gyro_force_limit=1.5, detection_range=1.0, activation="smooth",
                apf_gain=0.02, apf_range=0.8, cbf_alpha0=1.0, cbf_alpha1=2.0, cbf_margin=0.1, cbf_force_limit=9.81,
                profile="paper")
        m = self.mass
        k_zeta, k_eta, w = self.chain_bandwidths()
        zeta = 1.0
        return ControllerConfig(
            type="gyroscopic", k_x=m * w * w, k_v=2.0 * zeta * m * w, k_eta=k_eta, k_zeta=k_zeta,
            k_g=2.5 * m, v_max=1.0, gyro_force_limit=0.3 * m * 9.81, detection_range=1.0, activation="smooth",
            distance_band=0.8, apf_gain=0.04 * m, apf_range=0.8, apf_band=0.5, cbf_alpha0=2.25, cbf_alpha1=3.0, cbf_margin=0.1,
            cbf_force_limit=2.0 * m * 9.81, chain_coupling=2.0 * m, profile="safe")

    def chain_bandwidths(self) -> tuple[float, float, float]:
        """(k_ζ, k_η, ω) 1/s of the safe profile's defaults, from the vehicle (docs/multirotors.md §2).

        Algorithm 2 assumes the commanded thrust and torques act at once; a motor of time
        constant τ_m passes them up to ω_m = 1/τ_m. The stages are kept a factor 2 apart,
        fastest first: k_ζ = min(12, ω_m/2) (the paper vehicle's 12 1/s where the motors are
        instant), k_η = k_ζ/2, and the position loop ω = min(1.5, k_η/4) rad/s (ζ = 1), so each
        stage sees the one below it as settled, as the backstepping argument does.
        """
        tau_m = float(self.motor_time_constant)
        k_zeta = 12.0 if tau_m <= 0.0 else min(12.0, 0.5 / tau_m)
        k_eta = 0.5 * k_zeta
        return k_zeta, k_eta, min(SAFE_BANDWIDTH, 0.25 * k_eta)

    def pack(self, rec) -> None:
        """Fill the quadrotor fields of a VEHICLE_DTYPE record."""
        pos, _ = self.layout()
        n = pos.shape[0]
        H = self.rotor_speed_max * self.rotor_speed_max
        M = self.mixing_matrix() * H          # per unit y = ω²/ω_max² (rotor_mixer.mix_rotors)
        rec["n_act"] = n
        rec["mixer"] = 0 if self.is_paper_layout else 1
        rec["B"][:, :] = 0.0
        rec["B"][0:3, :n] = M[1:4]
        rec["B"][5, :n] = M[0]
        rec["u_lo"][:] = 0.0
        rec["u_hi"][:] = 0.0
        rec["u_lo"][:n] = (self.rotor_speed_min / self.rotor_speed_max) ** 2
        rec["u_hi"][:n] = 1.0
        rec["motor_tau"] = self.motor_time_constant
        rec["rotor_pos"][:, :] = 0.0
        rec["rotor_pos"][:n] = pos
        rec["c_drag"] = self.drag_coefficients
        rec["k_d"], rec["k_z"] = self.rotor_drag, self.induced_inflow
        rec["k_h"], rec["k_flap"] = self.translational_lift, self.flapping
        rec["aero"] = 1 if self.has_aero else 0
        rec["arm"] = self.arm
        rec["k_t"] = self.k_t
        rec["k_m"] = self.k_m
        rec["rotor_min"] = self.rotor_speed_min
        rec["rotor_max"] = self.rotor_speed_max
        rec["e"] = np.array([0.0, 0.0, 1.0])
        rec["k_yaw"] = self.yaw_damping
        rec["u_floor"] = self.thrust_floor


#: preset name → factory of its parameter set (scenario files: ``params.preset = "crazyflie"``). The
#: presets are defined in vehicles/multirotors.py, which adds them here when the package is imported
#: (so this module does not import it back).
PRESETS: dict[str, Callable[[], QuadrotorParams]] = {}
