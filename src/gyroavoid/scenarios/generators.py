"""Seeded random scenes: sphere fields, cylinder forests, boxes, mixed convex shapes, pop-up
obstacles on a reference path, "trap" scenes where potential fields have a local minimum,
"approach" scenes: one vehicle already moving towards one obstacle (randomised approaches, for
the control-bounds and sensing campaigns), and "mesh-trap" scenes: a concave U or arch from a
triangle mesh (scenarios/mesh_traps.py).

>>> from gyroavoid.scenarios.generators import generate
>>> scene = generate("sphere-field", seed=3, model="quadrotor", count=10)
>>> scene.scenario, scene.density          # a Scenario, and its obstacle volume fraction

Every scene is a corridor along x: the vehicle starts near x = −L/2 and its goal is near
x = +L/2 (both jittered sideways), obstacles are placed in the corridor box
[−L/2 + end_gap, L/2 − end_gap] × [−W/2, W/2] × [z_c − H/2, z_c + H/2] (centres), a fraction
``on_path`` of them near the straight start–goal line. The assumptions each scene respects
(checked with the true signed distance through coal, tests/test_generators.py):

- obstacles are pairwise separated by at least ``separation`` m (default: the vehicle's
  diameter + 0.1 m, so a path always exists between any two of them);
- the vehicle at its start and at its goal is at least ``free_margin`` m from every obstacle;
- with ``detect_in_time = true``, the start is outside the detection range of every
  obstacle (clearance ≥ detection_range + free_margin), so avoidance begins in free flight;
- pop-up obstacles appear when the reference point is ``appear_distance`` m before them.

An obstacle that cannot be placed within ``max_tries`` attempts is left out;
``GeneratedScene.params["placed"]`` says how many were. The same (kind, seed, model,
parameters) always gives the same scene. The obstacle density of each scene is reported
as the obstacle volume fraction of the corridor box (Monte-Carlo estimate with 20,000
seeded points, ±1 % relative for fractions above 0.05) and as obstacles per m³.

Model settings (corridor size, durations, environment) are each model's choice, its
``scene_scale`` (vehicles/model.py ``SceneScale``), collected in :data:`MODEL_SETTINGS`.

Vehicle tables (every generator; the same fields as a scenario file's vehicle table, checked
by the same code, :mod:`gyroavoid.scenarios.loader`): ``vehicle_params`` (fields of the
model's parameter set, e.g. ``{"thrust_max": 0.5}``), ``sensor`` (``{range, fov_deg,
noise_std, rate_hz, memory_s, axis, seed}``; ``seed`` defaults to the scene seed, so every
scene draws its own noise), ``lidar`` (fields of :class:`~gyroavoid.simulation.lidar.Lidar`, the
vehicle flies on its points only; ``seed`` as the sensor's) and ``guarantee`` (``{a_max, d_safe, speed, solve_for,
obstacle_radius}``, applied with :func:`~gyroavoid.control.guarantee.guaranteed_config` after
the controller overrides, before any obstacle is placed). The ``approach`` generator also
takes ``solve_for = "speed"`` (the approach speed is capped at
:func:`~gyroavoid.control.guarantee.max_speed_for` of the detection range) and fills a missing
``guarantee.speed`` with its approach speed.
"""
from __future__ import annotations

import contextvars
import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from .. import checks
from ..control.config import DEFAULT_PROFILE
from ..geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Pose, Shape, Sphere
from ..geometry.so3 import quat_to_matrix
from ..simulation.spec import Environment, Goal, ObstacleSpec, Reference, Scenario, VehicleSpec
from ..vehicles import MODELS, QuadrotorParams, SatelliteParams
from ..vehicles.model import SceneScale

__all__ = ["MODEL_SETTINGS", "GENERATORS", "GeneratedScene", "Placements", "generate", "generator_names",
           "sphere_field", "cylinder_forest", "boxes", "mixed", "popup", "trap", "approach", "mesh_trap",
           "obstacle_volume_fraction"]


@dataclass(frozen=True)
class ModelSettings(SceneScale):
    """Per-model corridor and run settings (SI units): the model's :class:`SceneScale`
    (vehicles/model.py, where each model states its own and why) with its parameter set."""

    params: type[SatelliteParams] | type[QuadrotorParams] = SatelliteParams   # the model's parameter set

    def environment(self) -> Environment:
        """The scenes' external forces: gravity, or the orbital f_ext, or none."""
        g = self.gravity
        return Environment(gravity=np.array(g, float) if any(g) else None,
                           orbit_rate=self.orbit_rate if self.orbit_rate > 0.0 else None)

    @classmethod
    def of(cls, params: type[SatelliteParams] | type[QuadrotorParams]) -> ModelSettings:
        """The settings of a registered model, from its ``scene_scale``."""
        sc: SceneScale = params.scene_scale
        return cls(**{f.name: getattr(sc, f.name) for f in fields(SceneScale)}, params=params)


class _ModelSettingsView(Mapping[str, ModelSettings]):
    """name → ModelSettings of every model in gyroavoid.vehicles.MODELS, read at each access (so a
    model registered later with ``register_model`` is known)."""

    def __getitem__(self, name: str) -> ModelSettings:
        return ModelSettings.of(MODELS[name])

    def __iter__(self) -> Iterator[str]:
        return iter(MODELS)

    def __len__(self) -> int:
        return len(MODELS)


#: one entry per registered vehicle model (gyroavoid.vehicles.MODELS), from its scene_scale
MODEL_SETTINGS: Mapping[str, ModelSettings] = _ModelSettingsView()


@dataclass(frozen=True, eq=False)
class GeneratedScene:
    """A generated scenario and what the campaign reports about it."""

    scenario: Scenario
    kind: str
    seed: int | None
    params: dict                       # the generator parameters used (JSON-able), incl. "placed"
    corridor_lo: np.ndarray            # (3,) m, corner of the corridor box
    corridor_hi: np.ndarray            # (3,) m
    density: float                     # obstacle volume fraction of the corridor box
    obstacles_per_m3: float            # obstacles (present at any time) per m³ of corridor

    @property
    def start(self) -> np.ndarray:
        return self.scenario.vehicles[0].position

    @property
    def goal(self) -> np.ndarray:
        return self.scenario.vehicles[0].goal.position


# --------------------------------------------------------------------------- helpers

def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return quat_to_matrix(q / np.linalg.norm(q))


def _yaw(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(0, 2 * math.pi)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _closer_than(a: Shape, pa: Pose, b: Shape, pb: Pose, need: float) -> bool:
    """Whether the signed distance of the posed shapes is below ``need`` (m). The gap of their
    bounding spheres is a lower bound of it: a gap ≥ ``need`` says no without coal, and a gap
    over 1 m is taken for the distance (coal is called only when the spheres cannot decide)."""
    x, y = pa.position, pb.position
    dx, dy, dz = float(x[0] - y[0]), float(x[1] - y[1]), float(x[2] - y[2])
    gap = math.sqrt(dx * dx + dy * dy + dz * dz) - a.bounding_radius - b.bounding_radius
    if gap > 1.0 or (gap > 0.0 and gap >= need):
        return gap < need
    return _exact(a, pa, b, pb) < need


def _exact(a, pa, b, pb) -> float:
    from ..geometry.proximity import proximity
    return float(proximity(a, pa, b, pb).distance)


class _Builder:
    """Shared corridor, vehicle and placement logic of every generator."""

    def __init__(self, rng, model, kind, params, controller, vehicle=None, corridor=True):
        self.memo = _active.get()   # remembered placements of this scene (generate's placements), or None
        if model not in MODEL_SETTINGS:
            raise ValueError(f"model: must be one of {', '.join(MODEL_SETTINGS)}, got {model!r}")
        from .loader import _lidar, _params, _sensor
        vehicle = dict(vehicle or {})
        self.rng = rng
        self.kind = kind
        self.model = model
        ms = self.ms = MODEL_SETTINGS[model]
        vp = vehicle.get("params")
        self.vparams = _params(ms.params, dict(vp), None) if vp else ms.params()
        self.vshape = self.vparams.default_shape()
        overrides = dict(controller or {})
        base = self.vparams.default_controller(overrides.get("profile", DEFAULT_PROFILE))
        self.controller = base.with_overrides(**overrides)
        sensor = vehicle.get("sensor")
        if sensor is not None:
            sensor = dict(sensor)
            if "seed" not in sensor and vehicle.get("seed") is not None:
                sensor["seed"] = int(vehicle["seed"])
            sensor = _sensor(sensor, None)
        self.sensor = sensor
        lidar = vehicle.get("lidar")
        if lidar is not None:
            if sensor is not None:
                raise ValueError("lidar: a vehicle has either a sensor or a lidar table, not both")
            lidar = dict(lidar)
            if "seed" not in lidar and vehicle.get("seed") is not None:
                lidar["seed"] = int(vehicle["seed"])
            lidar = _lidar(lidar, None)
        self.lidar = lidar
        self.guarantee = dict(vehicle["guarantee"]) if vehicle.get("guarantee") is not None else None
        p = dict(params)
        vr = self.vshape.bounding_radius
        self.used: dict[str, Any] = {}
        if corridor:
            self.length = self._num(p, "length", ms.length)
            self.width = self._num(p, "width", ms.width)
            self.height = self._num(p, "height", ms.height)
        else:
            self.length, self.width, self.height = ms.length, ms.width, ms.height
        self.duration = self._num(p, "duration", ms.duration)
        self.dt = self._num(p, "dt", ms.dt)
        if corridor:
            self.separation = self._num(p, "separation", round(2 * vr + 0.1, 3), minimum=0.0)
        self.free_margin = self._num(p, "free_margin", 0.3, minimum=0.0)
        if corridor:
            self.detect_in_time = bool(p.pop("detect_in_time", False))
            self.used["detect_in_time"] = self.detect_in_time
            self.jitter = self._num(p, "jitter", 0.2, minimum=0.0)
            self.end_gap = self._num(p, "end_gap", 1.0, minimum=0.0)
        else:
            self.detect_in_time, self.jitter, self.end_gap, self.separation = False, 0.0, 0.0, 0.0
        self.tolerance = self._num(p, "tolerance", ms.tolerance)
        self.max_tries = int(self._num(p, "max_tries", 200))
        self.extra = p
        zc = ms.z_center
        self.lo = np.array([-0.5 * self.length, -0.5 * self.width, zc - 0.5 * self.height])
        self.hi = np.array([0.5 * self.length, 0.5 * self.width, zc + 0.5 * self.height])
        self.start = np.array([-0.5 * self.length, 0.0, zc])
        self.goal = np.array([0.5 * self.length, 0.0, zc])
        self.velocity = np.zeros(3)
        self.attitude = np.eye(3)
        self.goal_attitude = np.eye(3) if ms.attitude_goal else None
        self.obstacles: list[ObstacleSpec] = []
        self._placed: list[tuple[Shape, Pose]] = []   # (shape, pose) of self.obstacles so far, kept by fits()
        self.reference: Reference | None = None
        self.stop_on_collision = False
        if corridor:
            self.apply_guarantee()

    def apply_guarantee(self, speed: float | None = None) -> None:
        """Apply the ``guarantee`` table to the controller (``speed``: the generator's approach
        speed, used when the table gives none); then check the sensor range against it."""
        g = self.guarantee
        if g is not None:
            from .loader import _guarantee
            if g.get("solve_for") == "speed":
                raise ValueError(f"guarantee.solve_for: 'speed' needs a generator with an approach speed (approach), "
                                 f"not {self.kind!r}")
            g = dict(g)
            if speed is not None:
                g.setdefault("speed", speed)
            self.controller = _guarantee(g, None, self.controller, self.vparams, self.vshape, self.dt)
        self.check_sensor_range()

    def check_sensor_range(self) -> None:
        s = self.sensor
        if self.guarantee is not None and s is not None and s.range is not None \
                and s.range < self.controller.detection_range:
            raise ValueError(f"sensor.range: {s.range!r} m is below the detection range the guarantee needs "
                             f"({self.controller.detection_range:.4g} m)")

    @property
    def sensing_range(self) -> float:
        """How far the vehicle sees, m: the sensor's (lidar's) range, else the controller's detection range."""
        if self.lidar is not None:
            return max(float(self.lidar.range), float(self.controller.detection_range))
        if self.sensor is not None and self.sensor.range is not None:
            return max(float(self.sensor.range), float(self.controller.detection_range))
        return float(self.controller.detection_range)

    def _num(self, p, key, default, minimum=None):
        v = p.pop(key, default)
        x = checks.number(v, key)
        checks.above(x, key, 0.0) if minimum is None else checks.at_least(x, key, minimum)
        self.used[key] = v
        return x

    def param(self, key, default, minimum=None):
        return self._num(self.extra, key, default, minimum)

    def range_param(self, key, default):
        v = self.extra.pop(key, list(default))
        if (not isinstance(v, (list, tuple)) or len(v) != 2 or
                not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in v) or v[0] > v[1]):
            raise ValueError(f"{key}: must be [min, max] with 0 < min <= max, got {v!r}")
        self.used[key] = [float(v[0]), float(v[1])]
        return float(v[0]), float(v[1])

    def finish_params(self):
        if self.extra:
            raise ValueError(f"{sorted(self.extra)[0]}: unknown parameter of the {self.kind!r} generator")

    def jitter_ends(self, same=False):
        """Sideways jitter of start and goal (the same offset for both when ``same``)."""
        j = self.jitter
        off = self.rng.uniform(-j, j, size=2)
        self.start = self.start + [0.0, off[0], off[1]]
        if not same:
            off = self.rng.uniform(-j, j, size=2)
        self.goal = self.goal + [0.0, off[0], off[1]]

    def centre(self, on_path: bool) -> np.ndarray:
        lo, hi = self.lo.copy(), self.hi.copy()
        lo[0] += self.end_gap
        hi[0] -= self.end_gap
        if on_path:
            s = self.rng.uniform(0.0, 1.0)
            x = self.start + s * (self.goal - self.start)
            x[0] = self.rng.uniform(lo[0], hi[0])
            t = (x[0] - self.start[0]) / (self.goal[0] - self.start[0])
            x[1:] = self.start[1:] + t * (self.goal[1:] - self.start[1:]) + self.rng.normal(0.0, 0.15, size=2)
            return x
        return self.rng.uniform(lo, hi)

    def fits(self, shape, pose: Pose) -> bool:
        start_need = self.free_margin + (self.sensing_range if self.detect_in_time else 0.0)
        if _closer_than(self.vshape, Pose(self.start), shape, pose, start_need):
            return False
        if _closer_than(self.vshape, Pose(self.goal), shape, pose, self.free_margin):
            return False
        for o in self.obstacles[len(self._placed):]:   # poses of obstacles placed since (by place() or directly)
            self._placed.append((o.shape, Pose(o.position, o.attitude)))
        return not any(_closer_than(s, p, shape, pose, self.separation) for s, p in self._placed)

    def place(self, make: Callable[..., tuple[Shape, np.ndarray, np.ndarray]], appears_at: float = 0.0,
              name: str = "") -> bool:
        memo = self.memo
        key = None
        if memo is not None:
            # everything the draws and the decisions below depend on, besides the scene's own
            # inputs (in its key in Placements): the generator's state, what is placed, how far the start must be
            st = self.rng.bit_generator.state
            key = (repr(st), len(self.obstacles), appears_at, name,
                   self.free_margin + (self.sensing_range if self.detect_in_time else 0.0), self.free_margin,
                   self.separation, self.max_tries, self.start.tobytes(), self.goal.tobytes())
            hit = memo.get(key)
            if hit is not None:
                obstacle, after = hit
                self.rng.bit_generator.state = after
                if obstacle is not None:
                    self.obstacles.append(obstacle)
                return obstacle is not None
        placed = None
        for _ in range(self.max_tries):
            shape, pos, R = make()
            if self.fits(shape, Pose(pos, R)):
                placed = ObstacleSpec(shape, pos, R, appears_at=appears_at, name=name)
                self.obstacles.append(placed)
                break
        if memo is not None:
            memo[key] = (placed, self.rng.bit_generator.state)
        return placed is not None

    def build(self, seed, requested: int | None = None) -> GeneratedScene:
        self.finish_params()
        ms = self.ms
        goal = Goal(self.goal, self.goal_attitude, self.tolerance)
        v = VehicleSpec(name=self.model, params=self.vparams, goal=goal, position=self.start,
                        velocity=self.velocity, attitude=self.attitude, controller=self.controller,
                        shape=self.vshape, reference=self.reference, sensor=self.sensor,
                        lidar=self.lidar)
        name = f"{self.kind}-{self.model}" + (f"-{seed}" if seed is not None else "")
        sc = Scenario(name=name, vehicles=(v,), obstacles=tuple(self.obstacles), duration=self.duration, dt=self.dt,
                      environment=ms.environment(), description=f"generated {self.kind} scene ({self.model})",
                      stop_on_collision=self.stop_on_collision)
        vol = float(np.prod(self.hi - self.lo))
        memo = self.memo
        # the same obstacle objects (from remembered placements) in the same box, the same draw
        key = ("volume", repr(self.rng.bit_generator.state), tuple(id(o) for o in self.obstacles),
               self.lo.tobytes(), self.hi.tobytes()) if memo is not None else None
        hit = memo.get(key) if memo is not None else None
        if hit is not None and all(a is b for a, b in zip(hit[0], self.obstacles)):
            frac = hit[1]
            self.rng.bit_generator.state = hit[2]
        else:
            mc = np.random.default_rng(self.rng.integers(2**63))
            frac = obstacle_volume_fraction(self.obstacles, self.lo, self.hi, mc)
            if memo is not None:   # the obstacles kept with it: their ids stay theirs
                memo[key] = (tuple(self.obstacles), frac, self.rng.bit_generator.state)
        params = dict(self.used)
        params["placed"] = len(self.obstacles)
        if requested is not None:
            params["requested"] = requested
        return GeneratedScene(sc, self.kind, seed, params, self.lo, self.hi, frac, len(self.obstacles) / vol)


# --------------------------------------------------------------------------- generators

def sphere_field(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """``count`` spheres (radius uniform in ``radius`` = [min, max], m), ``on_path`` near the line."""
    b = _Builder(rng, model, "sphere-field", params, controller, vehicle)
    count = int(b.param("count", 8))
    r_lo, r_hi = b.range_param("radius", b.ms.radius)
    on_path = b.param("on_path", 0.5, minimum=0.0)
    b.jitter_ends()
    for i in range(count):
        near = b.rng.random() < on_path
        b.place(lambda near=near: (Sphere(b.rng.uniform(r_lo, r_hi)), b.centre(near), np.eye(3)))
    return b.build(seed, count)


def cylinder_forest(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """``count`` cylinders: vertical, 1 m taller than the corridor, for the quadrotor (a forest);
    randomly oriented with length in ``cyl_length`` for the satellite."""
    b = _Builder(rng, model, "cylinder-forest", params, controller, vehicle)
    count = int(b.param("count", 8))
    r_lo, r_hi = b.range_param("radius", (0.5 * b.ms.radius[0], 0.5 * b.ms.radius[1] + 0.1))
    on_path = b.param("on_path", 0.5, minimum=0.0)
    vertical = model == "quadrotor"
    l_lo, l_hi = b.range_param("cyl_length", (1.0, 3.0))
    b.jitter_ends()

    def make(near):
        r = b.rng.uniform(r_lo, r_hi)
        c = b.centre(near)
        if vertical:
            c[2] = b.ms.z_center
            return Cylinder(r, b.height + 1.0), c, np.eye(3)
        return Cylinder(r, b.rng.uniform(l_lo, l_hi)), c, _random_rotation(b.rng)

    for i in range(count):
        near = b.rng.random() < on_path
        b.place(lambda near=near: make(near))
    return b.build(seed, count)


def boxes(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """``count`` boxes with half sizes uniform in ``radius`` = [min, max], m, randomly rotated."""
    b = _Builder(rng, model, "boxes", params, controller, vehicle)
    count = int(b.param("count", 6))
    r_lo, r_hi = b.range_param("radius", b.ms.radius)
    on_path = b.param("on_path", 0.5, minimum=0.0)
    b.jitter_ends()
    for i in range(count):
        near = b.rng.random() < on_path
        b.place(lambda near=near: (Box(2.0 * b.rng.uniform(r_lo, r_hi, size=3)), b.centre(near), _random_rotation(b.rng)))
    return b.build(seed, count)


def _random_convex(rng, r_lo, r_hi) -> Shape:
    """A convex hull of 8–20 points on a random ellipsoid of semi-axes in [r_lo, r_hi]."""
    n = int(rng.integers(8, 21))
    axes = rng.uniform(r_lo, r_hi, size=3)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    pts = u * axes
    return ConvexHull(pts - pts.mean(axis=0))


def mixed(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """``count`` convex obstacles of mixed kinds: convex hulls of random points (half of them),
    ellipsoids, capsules, boxes, cylinders, spheres; randomly rotated."""
    b = _Builder(rng, model, "mixed", params, controller, vehicle)
    count = int(b.param("count", 6))
    r_lo, r_hi = b.range_param("radius", b.ms.radius)
    on_path = b.param("on_path", 0.5, minimum=0.0)
    b.jitter_ends()

    def make(near):
        k = b.rng.integers(0, 10)
        c = b.centre(near)
        R = _random_rotation(b.rng)
        if k < 5:
            return _random_convex(b.rng, r_lo, r_hi), c, R
        if k == 5:
            return Ellipsoid(b.rng.uniform(r_lo, r_hi, size=3)), c, R
        if k == 6:
            return Capsule(b.rng.uniform(r_lo, r_hi) * 0.6, b.rng.uniform(2 * r_lo, 2 * r_hi)), c, R
        if k == 7:
            return Box(2.0 * b.rng.uniform(r_lo, r_hi, size=3)), c, R
        if k == 8:
            return Cylinder(b.rng.uniform(r_lo, r_hi) * 0.7, b.rng.uniform(2 * r_lo, 2 * r_hi)), c, R
        return Sphere(b.rng.uniform(r_lo, r_hi)), c, np.eye(3)

    for i in range(count):
        near = b.rng.random() < on_path
        b.place(lambda near=near: make(near))
    return b.build(seed, count)


def popup(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """The vehicle tracks a straight quintic reference start → goal (peak speed ``ref_speed``
    m/s); ``count`` obstacles (cylinders for the quadrotor, spheres for the satellite) pop up
    on the path, each when the reference point is ``appear_distance`` m before its surface.
    ẋ_d obeys condition (12) by projection (``desired_velocity = "project"``, as the built-in
    quadrotor-popup scenario), unless the controller overrides say otherwise."""
    ctrl = {"desired_velocity": "project"}
    ctrl.update(dict(controller or {}))
    b = _Builder(rng, model, "popup", params, ctrl, vehicle)
    count = int(b.param("count", 1))
    r_lo, r_hi = b.range_param("radius", b.ms.radius)
    ref_speed = b.param("ref_speed", b.ms.ref_speed)
    appear = b.param("appear_distance", round(b.controller.detection_range + 0.5, 3))
    lookahead = b.param("lookahead", 1.0, minimum=0.0)
    b.jitter_ends()
    L = float(np.linalg.norm(b.goal - b.start))
    T = 1.875 * L / ref_speed                  # quintic rest-to-rest: peak speed 1.875 L / T
    b.reference = Reference(kind="waypoints", times=np.array([0.0, T]), points=np.array([b.start, b.goal]),
                            lookahead=lookahead)
    direction = (b.goal - b.start) / L

    def s_of_t(t):
        u = min(max(t / T, 0.0), 1.0)
        return L * u**3 * (10 - 15 * u + 6 * u * u)

    def t_of_s(s):
        lo, hi = 0.0, T
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if s_of_t(mid) < s:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def make():
        r = b.rng.uniform(r_lo, r_hi)
        s = b.rng.uniform(0.3, 0.8) * L
        c = b.start + s * direction + np.concatenate([[0.0], b.rng.normal(0.0, 0.1, size=2)])
        if model == "quadrotor":
            c[2] = b.ms.z_center
            shape = Cylinder(r, b.height + 1.0)
        else:
            shape = Sphere(r)
        t_a = t_of_s(max(s - r - appear, 0.0))
        return shape, c, np.eye(3), t_a

    for i in range(count):
        for _ in range(b.max_tries):
            shape, c, R, t_a = make()
            if b.fits(shape, Pose(c, R)):
                b.obstacles.append(ObstacleSpec(shape, c, R, appears_at=t_a, name=f"pop-up {i}"))
                break
    b.used["reference_time"] = T
    return b.build(seed, count)


def trap(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """The goal straight behind a wide obstacle, start–obstacle–goal aligned.

    ``shape = "wall"`` (default): a thin box (``thickness`` m) of ``wall_width`` × ``wall_height``
    m across the corridor axis; start and goal have the same sideways offset (uniform within
    ``jitter``), so the line between them meets the flat face at a right angle. A potential
    field has a true local minimum in front of the face (the repulsion is along the normal and
    the attraction's tangential part vanishes at the foot of the goal). ``shape = "sphere"``: a
    sphere of radius ``trap_radius`` m centred on the line (a saddle for potential fields,
    stuck when exactly aligned: jitter 0 there)."""
    b = _Builder(rng, model, "trap", params, controller, vehicle)
    shape_kind = b.extra.pop("shape", "wall")
    if shape_kind not in ("wall", "sphere"):
        raise ValueError(f"shape: must be 'wall' or 'sphere', got {shape_kind!r}")
    b.used["shape"] = shape_kind
    big = model == "satellite"
    if shape_kind == "wall":
        thick = b.param("thickness", 0.2)
        w = b.param("wall_width", 2.5 if big else 1.6)
        h = b.param("wall_height", 2.5 if big else 1.6)
        b.jitter_ends(same=True)
        c = np.array([b.rng.uniform(-0.5, 0.5), 0.0, b.ms.z_center])
        shape: Shape = Box((thick, w, h))
    else:
        r = b.param("trap_radius", 1.2 if big else 0.7)
        b.jitter_ends(same=True)
        c = np.array([b.rng.uniform(-0.5, 0.5), b.start[1], b.start[2]])
        shape = Sphere(r)
    if not b.fits(shape, Pose(c)):
        raise ValueError("trap: the obstacle does not leave the start and goal free; shorten it or lengthen the corridor")
    b.obstacles.append(ObstacleSpec(shape, c, np.eye(3), name=f"trap {shape_kind}"))
    return b.build(seed, 1)


_APPROACH_OBSTACLES = ("sphere", "wall", "either")


def _cap_speed(b: _Builder, speed: float) -> float:
    """``guarantee.solve_for = "speed"``: the largest approach speed the detection range allows
    (:func:`~gyroavoid.control.guarantee.max_speed_for`, never above ``speed``), with ``k_g``
    raised to :func:`~gyroavoid.control.guarantee.gain_for` at that speed if lower."""
    from ..control.guarantee import backstepping_delay, gain_for, max_speed_for
    from .loader import _GUARANTEE_KEYS

    g = b.guarantee
    for k in g:
        if k not in _GUARANTEE_KEYS:
            raise ValueError(f"guarantee.{k}: unknown key; allowed keys: {', '.join(sorted(_GUARANTEE_KEYS))}")

    def num(key, required, strict, default=None):
        if key not in g:
            if required:
                raise ValueError(f"guarantee.{key}: missing")
            return default
        return (checks.positive if strict else checks.non_negative)(g[key], f"guarantee.{key}")

    a_max = num("a_max", True, True)
    d_safe = num("d_safe", True, False)
    radius = num("obstacle_radius", False, True, math.inf)
    v_cap = num("speed", False, True, speed)
    c = b.controller
    f = c.distance_band if c.activation == "smooth" else 0.0
    delay = b.dt if b.vparams.fully_actuated else backstepping_delay(c.k_eta, c.k_zeta, b.dt, c.activation == "smooth")
    rv = b.vshape.bounding_radius
    v_safe = max_speed_for(a_max, c.detection_range, d_safe, f, delay, radius, rv)
    if not v_safe > 0.0:
        raise ValueError(f"controller.detection_range: {c.detection_range:g} m leaves no room to turn with "
                         f"d_safe = {d_safe:g} m (guarantee.solve_for = 'speed')")
    v = min(speed, v_cap, v_safe)
    F_lim = c.gyro_force_limit if c.gyro_force_limit > 0 else None
    try:
        k_g = gain_for(b.vparams.mass, a_max, v, d_safe, c.v_max, F_lim, delay, radius, rv)
    except ValueError as err:
        msg = str(err)
        if msg.startswith("force_limit: "):
            raise ValueError("controller.gyro_force_limit: " + msg[len("force_limit: "):]) from None
        raise
    b.controller = c.with_overrides(k_g=max(c.k_g, k_g))
    b.used["guaranteed_speed"] = v
    return v


def approach(rng, model="satellite", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """A randomised approach: the vehicle starts moving at ``speed`` m/s straight at one obstacle,
    the goal behind it (the setting of docs/control-bounds.md §3: does the avoidance turn in time?).

    ``obstacle = "sphere"`` (default): radius uniform in ``radius`` = [min, max] m; the approach
    line passes the centre at an impact parameter uniform in [0, ``offset`` (ρ + r_v)]
    (``offset`` ∈ [0, 1], default 0.5; r_v the vehicle's bounding radius) in a random lateral
    direction, exactly head-on with probability ``head_on`` (default 0.2). ``obstacle = "wall"``:
    a ``wall_size`` × ``wall_size`` m box ``thickness`` m thick (a plane near the approach),
    met at an incidence uniform in [0, ``incidence_deg``] (default 60°; head-on with probability
    ``head_on``). ``obstacle = "either"``: a wall with probability ``wall_probability`` (default
    0.5), else a sphere, drawn from the scene seed (so every campaign entry with the same seed
    meets the same obstacle; ``params["obstacle"]`` of the scene says which). Satellite: the
    approach direction is uniform in 3-D; quadrotor: horizontal (random heading) at the corridor height, the wall vertical.

    Start: on the approach line, with a clearance of at least the sensing range (the larger of
    the detection range and the sensor's range, after the guarantee table) + ``free_margin``
    (default 0.3 m), so avoidance begins in free flight; velocity ``speed`` along the line;
    attitude with body +x along it (the default sensor axis looks ahead). Goal: on the line
    behind the obstacle with a clearance of at least ``goal_gap`` m (default 1 m); the
    satellite's goal attitude is its start attitude. Default duration: the start–goal distance /
    speed + the model's duration (time to pass, then to settle). The run stops at the first
    contact (``stop_on_collision``): a collision is the outcome, and what follows it (the
    bodies interpenetrating without contact dynamics) is not simulated. The geometry (direction, radius,
    offset, incidence) is drawn in the same order whatever the parameters, so a seed gives the
    same approach for every controller, thrust bound and detection range.
    """
    explicit_duration = "duration" in params
    b = _Builder(rng, model, "approach", params, controller, vehicle, corridor=False)
    sat = model == "satellite"
    speed = b.param("speed", 0.25 if sat else 1.0)
    obstacle = b.extra.pop("obstacle", "sphere")
    if obstacle not in _APPROACH_OBSTACLES:
        raise ValueError(f"obstacle: must be one of {', '.join(_APPROACH_OBSTACLES)}, got {obstacle!r}")
    b.used["obstacle"] = obstacle
    wall_p = b.param("wall_probability", 0.5, minimum=0.0)
    if wall_p > 1.0:
        raise ValueError(f"wall_probability: must be a probability in [0, 1], got {wall_p!r}")
    r_lo, r_hi = b.range_param("radius", (0.3, 1.0) if sat else (0.3, 0.8))
    offset = b.param("offset", 0.5, minimum=0.0)
    if offset > 1.0:
        raise ValueError(f"offset: must be in [0, 1] (a fraction of the effective radius), got {offset!r}")
    head_on_p = b.param("head_on", 0.2, minimum=0.0)
    if head_on_p > 1.0:
        raise ValueError(f"head_on: must be a probability in [0, 1], got {head_on_p!r}")
    inc_max = b.param("incidence_deg", 60.0, minimum=0.0)
    if inc_max >= 90.0:
        raise ValueError(f"incidence_deg: must be below 90, got {inc_max!r}")
    thick = b.param("thickness", 0.2)
    wall_size = b.param("wall_size", 4.0 if sat else 3.0)
    goal_gap = b.extra.pop("goal_gap", None)     # default: the start's clearance (after the guarantee)
    if goal_gap is not None:
        b.extra["goal_gap"] = goal_gap
        goal_gap = b.param("goal_gap", 1.0)
    b.finish_params()

    # the random geometry, always drawn in this order
    Q = _random_rotation(b.rng) if sat else _yaw(b.rng)
    rho = float(b.rng.uniform(r_lo, r_hi))
    head_on = bool(b.rng.random() < head_on_p)
    frac = float(b.rng.uniform(0.0, offset))
    phi = float(b.rng.uniform(0.0, 2.0 * math.pi))
    theta = math.radians(float(b.rng.uniform(0.0, inc_max)))
    wall_draw = float(b.rng.random())
    if obstacle == "either":
        obstacle = "wall" if wall_draw < wall_p else "sphere"

    if b.guarantee is not None and b.guarantee.get("solve_for") == "speed":
        speed = _cap_speed(b, speed)
        b.check_sensor_range()
    else:
        b.apply_guarantee(speed)
    rv = b.vshape.bounding_radius
    need = b.sensing_range + b.free_margin
    if goal_gap is None:
        goal_gap = need
        b.used["goal_gap"] = goal_gap
    centre = np.array([0.0, 0.0, b.ms.z_center])
    ex = np.array([1.0, 0.0, 0.0])
    if obstacle == "sphere":
        imp = 0.0 if head_on else frac * (rho + rv)
        lateral = imp * np.array([0.0, math.cos(phi), math.sin(phi)])
        s0 = -math.sqrt((rho + rv + need) ** 2 - imp * imp)
        s1 = rho + rv + goal_gap
        shape: Shape = Sphere(rho)
        R_obs = np.eye(3)
        b.used["impact_parameter"] = imp
        b.used["obstacle_radius"] = rho
    else:
        th = 0.0 if head_on else theta
        lateral = np.zeros(3)
        s0 = -(need + 0.5 * thick + rv) / math.cos(th)
        s1 = (goal_gap + 0.5 * thick + rv) / math.cos(th)
        shape = Box((thick, wall_size, wall_size))
        c, s = math.cos(th), math.sin(th)
        R_obs = Q @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        b.used["incidence_deg"] = math.degrees(th)
    b.used["head_on"] = head_on
    b.used["obstacle"] = obstacle
    b.used["speed"] = speed
    b.start = centre + Q @ (lateral + s0 * ex)
    b.goal = centre + Q @ (lateral + s1 * ex)
    b.velocity = speed * Q[:, 0]
    b.attitude = Q
    b.goal_attitude = Q.copy() if b.ms.attitude_goal else None
    b.obstacles.append(ObstacleSpec(shape, centre, R_obs, name=f"approach {obstacle}"))
    b.stop_on_collision = True
    if not explicit_duration:
        b.duration = (s1 - s0) / speed + b.ms.duration
        b.used["duration"] = b.duration
    pts = np.array([b.start, b.goal, centre])
    ext = max(rho, 0.5 * wall_size if obstacle == "wall" else 0.0, rv) + 0.5
    b.lo = pts.min(axis=0) - ext
    b.hi = pts.max(axis=0) + ext
    return b.build(seed, 1)


def mesh_trap(rng, model="quadrotor", controller=None, seed=None, vehicle=None, **params) -> GeneratedScene:
    """A concave trap from the built-in meshes, a U or an arch, given to the controller as its
    CoACD pieces or decomposed exactly (``pieces``): scenarios/mesh_traps.py."""
    from .mesh_traps import mesh_trap as fill
    b = _Builder(rng, model, "mesh-trap", params, controller, vehicle, corridor=False)
    fill(b, seed)
    return b.build(seed, 1)


GENERATORS: dict[str, Callable[..., GeneratedScene]] = {
    "sphere-field": sphere_field,
    "cylinder-forest": cylinder_forest,
    "boxes": boxes,
    "mixed": mixed,
    "popup": popup,
    "trap": trap,
    "approach": approach,
    "mesh-trap": mesh_trap,
}


def generator_names() -> list[str]:
    return list(GENERATORS)


# Placements remembered across calls of generate() (its ``placements`` argument): per scene,
# identified by every input of generate() but the controller, the obstacles place() chose and
# the generator's state after. A run of the same scene with another controller then skips the
# rejection sampling (most of a scene's generation time) and gets the same obstacles, because
# the controller enters the placement only through the start's clearance, which is in the key.
# the memo of the scene being generated, while generate() runs: a context variable, so that
# threads generating scenes at once (Dask workers run tasks in threads) each see their own
_active: contextvars.ContextVar[dict | None] = contextvars.ContextVar("gyroavoid_placements", default=None)


class Placements:
    """What :func:`generate` remembers of the scenes it built with this object, so that scenes
    differing only in their controller (a campaign's methods on one seed) are placed once.

    Every scene is still exactly what :func:`generate` gives without it
    (tests/test_campaign_groups.py); a scene whose seed is a Generator is not remembered.
    Keep one for a handful of scenes: it holds every obstacle it has seen.
    """

    def __init__(self) -> None:
        self.scenes: dict[str, dict] = {}


def _scene_key(kind, seed, model, vehicle, params) -> str | None:
    if seed is None:
        return None
    try:
        return json.dumps([kind, seed, model, vehicle, params], sort_keys=True, default=_key_default)
    except (TypeError, ValueError):   # an input that has no exact text: not remembered
        return None


def _key_default(x):
    if isinstance(x, np.ndarray):
        return {"array": x.tolist(), "dtype": str(x.dtype)}
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(type(x).__name__)


def generate(kind: str, seed: int | np.random.Generator, model: str = "quadrotor",
             controller: Mapping[str, Any] | None = None, *, vehicle_params: Mapping[str, Any] | None = None,
             sensor: Mapping[str, Any] | None = None, guarantee: Mapping[str, Any] | None = None,
             lidar: Mapping[str, Any] | None = None, placements: Placements | None = None,
             **params) -> GeneratedScene:
    """Build a scene of ``kind`` (a key of :data:`GENERATORS`) for ``model``.

    ``seed``: an int (→ ``numpy.random.default_rng(seed)``) or a Generator; ``controller``:
    ControllerConfig field overrides over the model's defaults (e.g. ``{"type": "apf"}``);
    ``params``: generator parameters (see each generator); ``vehicle_params``, ``sensor``,
    ``guarantee``, ``lidar``: the vehicle tables of a scenario file (module docstring; None: the
    model's defaults, perfect sensing, no guarantee, no lidar); ``placements``: a
    :class:`Placements` shared by calls for the same scene with other controllers (the scene is
    the same with or without it, only faster to build again). Raises ValueError naming the parameter (or the
    vehicle table's field, e.g. ``params.thrust_max``) on bad input.
    """
    if kind not in GENERATORS:
        raise ValueError(f"kind: must be one of {', '.join(GENERATORS)}, got {kind!r}")
    if isinstance(seed, np.random.Generator):
        rng, s = seed, None
    else:
        s = checks.integer(seed, "seed", minimum=0)
        rng = np.random.default_rng(s)
    vehicle = {"params": vehicle_params, "sensor": sensor, "guarantee": guarantee, "lidar": lidar, "seed": s}
    key = _scene_key(kind, s, model, vehicle, params) if placements is not None else None
    token = _active.set(placements.scenes.setdefault(key, {}) if placements is not None and key is not None else None)
    try:
        return GENERATORS[kind](rng, model=model, controller=controller, seed=s, vehicle=vehicle, **params)
    finally:
        _active.reset(token)


# --------------------------------------------------------------------------- density

def _inside(shape: Shape, pos: np.ndarray, R: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(P,) bool: which world points (P, 3) lie inside ``shape`` placed at ``pos`` with ``R``
    (the shape's own inside test, Shape.contains)."""
    q = (pts - pos) @ R          # local coordinates: Rᵀ(p − c) for each row
    return shape.contains(q)


def obstacle_volume_fraction(obstacles, lo, hi, rng: np.random.Generator, samples: int = 20000) -> float:
    """Fraction of the box [lo, hi] inside any obstacle (Monte Carlo, ``samples`` points)."""
    if not obstacles:
        return 0.0
    pts = rng.uniform(lo, hi, size=(samples, 3))
    hit = np.zeros(samples, bool)
    for o in obstacles:
        hit |= _inside(o.shape, np.asarray(o.position), np.asarray(o.attitude), pts)
    return float(hit.mean())
