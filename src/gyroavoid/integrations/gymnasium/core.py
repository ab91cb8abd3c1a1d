"""Task settings, the scene pool and the W packed worlds behind every environment of this package.

The single environments are this machinery with W = 1, the vector environments with
W = ``num_envs``: one implementation and one compiled step (``_kernel.step``).

Scenes come from :func:`gyroavoid.scenarios.generators.generate` (seeded). Generating one costs
tens of milliseconds (rejection sampling with exact distances), far more than an episode step,
so the environments draw their scenes from a *pool*: scene ``i`` of a pool is
``generate(scene, pool_seed + i, model, ...)``, generated the first time it is drawn and kept
packed in memory. ``scene_pool=None`` generates a fresh scene for every reset instead (its seed
drawn from the environment's random generator).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ... import checks
from ..._jit import records
from ...control.moving import AXIS_RELATIVE
from ...dynamics.actuators import MAX_ACTUATORS
from ...geometry.distance_kernels import is_analytic_pair
from ...geometry.gjk import new_workspace
from ...scenarios.generators import MODEL_SETTINGS, generate
from ...simulation.stepping import WORK_SIZE
from ...simulation.world import (
    CSTATE_SIZE,
    OBSTACLE_DTYPE,
    VEHICLE_DTYPE,
    _pack_vehicle,
    analytic_flags,
    broad_phase_margin,
    environment_arrays,
    pack_obstacles,
)
from . import _kernel as K

__all__ = ["TaskSettings", "QUADROTOR_TASK", "SATELLITE_TASK", "observation_size", "Worlds"]


@dataclass(frozen=True)
class TaskSettings:
    """Everything an environment needs besides the number of worlds (SI units).

    The defaults of each vehicle are :data:`QUADROTOR_TASK` and :data:`SATELLITE_TASK`; any
    field can be overridden by the environments' keyword arguments.
    """

    model: str                                  # "quadrotor" or "satellite"
    scene: str = "sphere-field"                 # generator kind (scenarios/generators.py); closed-form pairs only
    scene_params: Mapping[str, Any] = field(default_factory=lambda: {"count": 8, "max_tries": 30})
    controller: Mapping[str, Any] = field(default_factory=dict)   # ControllerConfig overrides
    # the vehicle's parameter table of a scenario file ([vehicles.params]), e.g. {"preset": "crazyflie"}
    # or {"motor_time_constant": 0.03}: {} is the model's defaults; motor lag and aerodynamics are flown.
    # Given as an environment keyword (with_overrides) with another mass or inertia than the model's,
    # it also selects controller.profile = "safe" (the vehicle's own gains) unless the same call's
    # controller keyword names a profile
    vehicle_params: Mapping[str, Any] = field(default_factory=dict)
    dt: float = 0.01                            # controller period h, s
    periods_per_step: int = 1                   # controller periods per environment step
    substeps: int = 1                           # integrator steps per controller period
    max_episode_steps: int = 3000               # truncation after this many steps
    speed_limit: float = 1.0                    # m/s: action a ∈ [-1, 1]³ → v_cmd = speed_limit a / max(1, ‖a‖)
    goal_radius: float = 0.25                   # m: success when ‖goal − x‖ ≤ goal_radius
    nearest: int = 4                            # k: obstacles in the observation
    sensing_range: float = 3.0                  # m: obstacles farther than this are reported as absent
    arena_margin: float = 1.0                   # m: leaving the corridor box grown by this ends the episode
    reward_progress: float = 1.0                # reward per metre of approach to the goal, 1/m
    reward_success: float = 10.0                # bonus on reaching the goal
    reward_collision: float = 10.0              # penalty on contact with an obstacle
    reward_bounds: float = 10.0                 # penalty on leaving the arena

    def validated(self) -> TaskSettings:
        checks.one_of(self.model, "model", MODEL_SETTINGS)
        for name in ("dt", "speed_limit", "goal_radius", "sensing_range"):
            checks.positive(getattr(self, name), name)
        for name in ("arena_margin", "reward_progress", "reward_success", "reward_collision", "reward_bounds"):
            checks.non_negative(getattr(self, name), name)
        for name in ("periods_per_step", "substeps", "max_episode_steps", "nearest"):
            checks.integer(getattr(self, name), name, minimum=1)
        if not isinstance(self.scene_params, Mapping):
            raise ValueError(f"scene_params: must be a mapping of generator parameters, got {self.scene_params!r}")
        if not isinstance(self.controller, Mapping):
            raise ValueError(f"controller: must be a mapping of ControllerConfig fields, got {self.controller!r}")
        if not isinstance(self.vehicle_params, Mapping):
            raise ValueError(f"vehicle_params: must be a mapping of the model's parameters, got {self.vehicle_params!r}")
        self.vehicle()
        if self.controller.get("type", "gyroscopic") != "gyroscopic":
            raise ValueError("controller.type: the environments run the gyroscopic controller (the safety layer "
                             f"switches its obstacle term), got {self.controller['type']!r}")
        why = {"sensor": "sensor models are not simulated by the environments' step",
               "dt": "set the task's dt instead", "vehicle_params": "set the task's vehicle_params instead"}
        for key, reason in why.items():
            if key in self.scene_params:
                raise ValueError(f"scene_params.{key}: {reason}")
        return self

    def with_overrides(self, **kwargs) -> TaskSettings:
        """A copy with ``kwargs`` set; ``scene_params``, ``controller`` and ``vehicle_params`` are
        merged into the current mappings (so ``scene_params={"count": 5}`` keeps the other
        generator settings). A ``vehicle_params`` that changes the vehicle's mass or inertia
        selects ``controller.profile = "safe"`` (the vehicle's own gains) unless ``controller``
        names a profile in the same call."""
        known = {f.name for f in fields(self)} - {"model"}
        for k in kwargs:
            if k not in known:
                raise ValueError(f"{k}: unknown setting; known: {', '.join(sorted(known))}")
        for k in ("scene_params", "controller", "vehicle_params"):
            if k in kwargs:
                if not isinstance(kwargs[k], Mapping):
                    raise ValueError(f"{k}: must be a mapping, got {kwargs[k]!r}")
        own_profile = "profile" in kwargs.get("controller", {})
        for k in ("scene_params", "controller", "vehicle_params"):
            if k in kwargs:
                kwargs[k] = {**getattr(self, k), **kwargs[k]}
        out = replace(self, **kwargs).validated()
        if "vehicle_params" in kwargs and not own_profile and out.other_vehicle():
            # another vehicle than the model's: its own gains (the safe profile's, scaled to its mass
            # and inertia, vehicles/quadrotor.py); the paper profile's are Fig. 4's 0.5 kg quadrotor's,
            # on which a 30 g Crazyflie sinks out of the arena
            out = replace(out, controller={**out.controller, "profile": "safe"}).validated()
        return out

    def vehicle(self):
        """The model's parameter set with ``vehicle_params`` applied (the loader's checks; an error
        names ``vehicle_params.FIELD``)."""
        from ...scenarios.loader import _params
        cls = MODEL_SETTINGS[self.model].params
        if not self.vehicle_params:
            return cls()
        try:
            return _params(cls, dict(self.vehicle_params), "")
        except ValueError as err:   # "params.mass: ..." of the scenario table → this setting's name
            msg = str(err)
            raise ValueError("vehicle_" + msg if msg.startswith("params") else f"vehicle_params: {msg}") from None

    def other_vehicle(self) -> bool:
        """Whether ``vehicle_params`` gives the vehicle another mass or inertia than the model's."""
        mine, base = self.vehicle(), MODEL_SETTINGS[self.model].params()
        return mine.mass != base.mass or tuple(mine.inertia) != tuple(base.inertia)


#: The quadrotor task: Fig. 4's vehicle (vehicles/quadrotor.py) at a 100 Hz controller period, one
#: period per step, ≤ 1 m/s commands, "exact" derivatives in Algorithm 2 (a step in the command
#: is a step in f_d; finite differences would turn it into a spike of ḟ_d and ċ, docs/paper-notes.md), and condition
#: (12) by projection (``desired_velocity = "project"``: only the part of the command against Γẋ is
#: removed; braking, the paper's rule, stops a goal-seeking command in front of the obstacle).
#: Both tasks use the paper profile's gains and rules (controller.profile = "paper"): the action is a
#: velocity command the vehicle tracks, so the safe profile's cruise bound and boundary following
#: (which acts on fixed goals only) do not apply, and the tasks were tuned and measured with the
#: paper's gains (with the safe profile's stiffer gains the go-to-goal success fell from ≥ 90 % to 81 %).
QUADROTOR_TASK = TaskSettings(model="quadrotor", controller={"profile": "paper", "derivatives": "exact",
                                                             "desired_velocity": "project"},
                              dt=0.01, periods_per_step=1,
                              max_episode_steps=3000, speed_limit=1.0, goal_radius=0.25)
#: The satellite task: Fig. 2's vehicle (vehicles/satellite.py), 100 Hz controller, one action
#: per 0.1 s (10 periods), ≤ 0.4 m/s commands, goal attitude the identity (held by eq. 14); condition
#: (12) by projection and the smooth activation: with the vehicle's on/off switch Γ stays at full
#: strength whenever the satellite heads towards an obstacle within 2 m, and a goal-seeking command
#: then circled 0.5–0.9 m short of goals that lie within 2 m of an obstacle (13 of 128 reached the
#: goal in 120 s; smooth: 60 of 64, no collision in either).
SATELLITE_TASK = TaskSettings(model="satellite", controller={"profile": "paper", "desired_velocity": "project",
                                                             "activation": "smooth"},
                              dt=0.01, periods_per_step=10, max_episode_steps=1200,
                              speed_limit=0.4, goal_radius=0.3)


def observation_size(nearest: int) -> int:
    """Length of an observation: 18 own-state entries + 4 per obstacle slot."""
    return 18 + 4 * int(nearest)


class ScenePool:
    """Packed scenes, generated on first use: scene i = ``generate(kind, pool_seed + i, ...)``.

    ``size=None``: unbounded — every draw is a fresh scene with a seed drawn from the caller's
    generator, kept only while in use (slot reuse is by the caller).
    """

    def __init__(self, task: TaskSettings, size: int | None, pool_seed: int, capacity: int):
        if size is not None and (isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1):
            raise ValueError(f"scene_pool: must be None or an integer >= 1, got {size!r}")
        checks.integer(pool_seed, "pool_seed", minimum=0)
        self.task = task
        self.size = None if size is None else int(size)
        self.pool_seed = int(pool_seed)
        self.capacity = capacity                     # obstacle rows per scene
        self._packed: dict[int, dict] = {}

    def draw(self, rng: np.random.Generator) -> tuple[int, dict]:
        """(scene seed, packed scene) for one reset, drawn with ``rng``."""
        if self.size is None:
            seed = int(rng.integers(0, 2**31 - 1))
            return seed, self.pack(seed)
        i = int(rng.integers(0, self.size))
        seed = self.pool_seed + i
        if seed not in self._packed:
            self._packed[seed] = self.pack(seed)
        return seed, self._packed[seed]

    def warm(self) -> None:
        """Generate every scene of a finite pool now (for benchmarks)."""
        for i in range(self.size or 0):
            s = self.pool_seed + i
            if s not in self._packed:
                self._packed[s] = self.pack(s)

    def scenario(self, seed: int):
        t = self.task
        params = dict(t.scene_params)
        params["dt"] = t.dt          # the controller period is the task's
        return generate(t.scene, seed, t.model, dict(t.controller), vehicle_params=dict(t.vehicle_params) or None,
                        **params)

    def pack(self, seed: int) -> dict:
        """One scene as the arrays the worlds copy from on reset."""
        gs = self.scenario(seed)
        sc = gs.scenario
        spec = sc.vehicles[0]
        M = len(sc.obstacles)
        if M > self.capacity:
            raise ValueError(f"scene_params: the generator placed {M} obstacles, more than count = {self.capacity}")
        veh = np.zeros(1, VEHICLE_DTYPE)
        _pack_vehicle(veh[0], spec, sc.dt, 0)
        obs = np.zeros(self.capacity, OBSTACLE_DTYPE)
        pack_obstacles(obs, sc.obstacles)
        flags = analytic_flags(sc.vehicles, sc.obstacles)
        closed = all(bool(is_analytic_pair(v.shape.kind, o.shape.kind)) for v in sc.vehicles for o in sc.obstacles)
        if (flags == 0).any() or not closed:
            # the vector step shares one GJK/EPA workspace between worlds (self.geo): closed forms only
            raise ValueError(f"scene: {self.task.scene!r} gives obstacles without a closed-form distance to the "
                             f"{self.task.model} (the environments' parallel step measures closed forms only); "
                             "use 'sphere-field' (either vehicle) or 'cylinder-forest' / 'boxes' (quadrotor)")
        an = np.zeros(self.capacity, np.int64)
        an[:M] = flags
        kind, grav, rate = environment_arrays(sc.environment)
        m = self.task.arena_margin
        return {"veh": veh[0], "obs": obs, "n_obs": M, "analytic": an, "pos": spec.position, "vel": spec.velocity,
                "rot": spec.attitude, "omg": spec.angular_velocity, "goal": spec.goal.position,
                "lo": gs.corridor_lo - m, "hi": gs.corridor_hi + m, "env_kind": kind, "gravity": grav,
                "orbit_rate": rate, "margin": broad_phase_margin(sc.vehicles),
                "radius": spec.shape.bounding_radius, "detection_range": float(spec.controller.detection_range)}


class Worlds:
    """W packed one-vehicle worlds, their episode bookkeeping, and the compiled step over them."""

    def __init__(self, task: TaskSettings, num_worlds: int, scene_pool: int | None, pool_seed: int,
                 safety: bool = False):
        checks.integer(num_worlds, "num_envs", minimum=1)
        self.task = task.validated()
        W = self.W = int(num_worlds)
        cap = int(task.scene_params.get("count", 8))
        self.Mo = Mo = max(cap, 1)
        self.pool = ScenePool(self.task, scene_pool, pool_seed, Mo)
        self._kernel = K.step
        self.safety = bool(safety)
        self.P = int(task.periods_per_step)
        U = MAX_ACTUATORS
        self.veh = records(np.zeros(W, VEHICLE_DTYPE))
        self.obs = records(np.zeros(W * Mo, OBSTACLE_DTYPE))
        self.n_obs = np.zeros(W, np.int64)
        self.pos = np.zeros((W, 3))
        self.vel = np.zeros((W, 3))
        self.rot = np.tile(np.eye(3), (W, 1, 1))
        self.omg = np.zeros((W, 3))
        self.cstate = np.zeros((W, CSTATE_SIZE))
        self.radii = np.zeros(W)
        self.margin = np.zeros(W)
        self.axis = np.full(W, AXIS_RELATIVE, np.int64)
        self.ob_analytic = np.zeros(W * Mo, np.int64)
        self.ob_dist = np.zeros(W * Mo)
        self.ob_normal = np.zeros((W * Mo, 3))
        self.ob_meas = np.zeros(W * Mo, np.int64)
        self.coal_ob = np.zeros(W * Mo, np.int64)
        self.env_kind = np.zeros(W, np.int64)
        self.gravity = np.zeros((W, 3))
        self.orbit_rate = np.zeros(W)
        # scratch of simulation.stepping.period_world
        self.sc_n = np.zeros((W * Mo, 3))
        self.sc_d = np.zeros(W * Mo)
        self.sc_vis = np.zeros(W * Mo, np.bool_)
        self.sc_u = np.zeros((W * Mo, 3))
        self.u = np.zeros((W, U))
        self.fb = np.zeros((W, 3))
        self.tb = np.zeros((W, 3))
        self.work = np.zeros((W, WORK_SIZE))
        self.scratch = np.zeros((W, 3, 3))
        # measure_world's geometry: no convex-hull vertices, and one GJK/EPA workspace that is
        # never written, since the environments accept closed-form scenes only (see _scene)
        self.geo = (np.zeros((1, 3)), *new_workspace())
        self.goal = np.zeros((W, 3))
        self.lo = np.full((W, 3), -np.inf)
        self.hi = np.full((W, 3), np.inf)
        self.det_range = np.zeros(W)
        self.k = np.zeros(W, np.int64)
        self.steps = np.zeros(W, np.int64)
        self.scene_seed = np.full(W, -1, np.int64)
        self.obs_out = np.zeros((W, observation_size(task.nearest)), np.float32)
        self.fout = np.zeros((W, K.N_FOUT))
        self.outcome = np.zeros(W, np.int64)
        self.mode = np.zeros(W, np.int64)

    # ------------------------------------------------------------------ safety layer switch
    def set_safety(self, enabled: bool) -> None:
        """On: the controller sees the obstacles within its detection range (Γẋ and condition
        (12) act); off: it is given none (detection range −∞), the command is tracked as is."""
        self.safety = bool(enabled)
        self.veh["detection_range"] = self.det_range if self.safety else -np.inf

    # ------------------------------------------------------------------ resets
    def load(self, w: int, packed: dict, seed: int) -> None:
        """Put a packed scene into world w at t = 0 (controller memory and accumulators cleared)."""
        Mo = self.Mo
        self.veh[w] = packed["veh"]
        self.obs[w * Mo:(w + 1) * Mo] = packed["obs"]
        self.n_obs[w] = packed["n_obs"]
        self.ob_analytic[w * Mo:(w + 1) * Mo] = packed["analytic"]
        self.pos[w] = packed["pos"]
        self.vel[w] = packed["vel"]
        self.rot[w] = packed["rot"]
        self.omg[w] = packed["omg"]
        self.goal[w] = packed["goal"]
        self.lo[w] = packed["lo"]
        self.hi[w] = packed["hi"]
        self.env_kind[w] = packed["env_kind"]
        self.gravity[w] = packed["gravity"]
        self.orbit_rate[w] = packed["orbit_rate"]
        self.margin[w] = packed["margin"]
        self.radii[w] = packed["radius"]
        self.det_range[w] = packed["detection_range"]
        self.veh["detection_range"][w] = packed["detection_range"] if self.safety else -np.inf
        self.cstate[w] = 0.0
        self.u[w] = 0.0
        self.k[w] = 0
        self.steps[w] = 0
        self.scene_seed[w] = seed

    def reset_worlds(self, idx, rngs) -> None:
        """Draw a scene for each world in ``idx`` with its generator ``rngs[w]`` and observe it."""
        for w in idx:
            seed, packed = self.pool.draw(rngs[w])
            self.load(int(w), packed, seed)
        self.mode[:] = K.MODE_IDLE
        self.mode[np.asarray(idx, np.int64)] = K.MODE_OBSERVE
        self.run(np.zeros((self.W, 3)))

    # ------------------------------------------------------------------ the compiled step
    def run(self, action: np.ndarray) -> None:
        """One compiled call over every world, by ``self.mode`` (see _kernel.MODE_*)."""
        t = self.task
        self._kernel(self.mode, action, float(t.speed_limit), self.k, self.veh, self.obs, self.n_obs, self.pos,
                     self.vel, self.rot, self.omg, self.cstate, self.radii, self.margin, self.axis, self.ob_analytic,
                     self.ob_dist, self.ob_normal, self.ob_meas, self.coal_ob, self.env_kind, self.gravity,
                     self.orbit_rate, float(t.dt), int(t.substeps), self.P, self.sc_n, self.sc_d, self.sc_vis,
                     self.sc_u, self.u, self.fb, self.tb, self.work, self.scratch, self.geo, self.goal, self.lo, self.hi,
                     float(t.goal_radius), int(t.nearest), float(t.sensing_range), float(t.reward_progress),
                     float(t.reward_success), float(t.reward_collision), float(t.reward_bounds), self.obs_out,
                     self.fout, self.outcome)
