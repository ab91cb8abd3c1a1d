"""What a simulation is made of: vehicles, obstacles, environment (typed, validated, SI units).

A :class:`Scenario` can be built in code or loaded from TOML (:mod:`gyroavoid.scenarios`).
Rotations are stored as 3 × 3 matrices; quaternions (w, x, y, z) are accepted by
:func:`gyroavoid.geometry.quat_to_matrix`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ..checks import finite_array, integer, non_negative, number, one_of, positive, rotation_matrix
from ..control.config import ControllerConfig
from ..geometry.shapes import Shape
from ..vehicles.model import VehicleParams
from .lidar import Lidar
from .reference import MAX_WAYPOINTS
from .sensing import SensorConfig

__all__ = ["Goal", "VehicleSpec", "ObstacleSpec", "Environment", "Scenario", "Reference", "MAX_WAYPOINTS",
           "mesh_obstacles"]


def _vec(name: str, v, n: int = 3) -> np.ndarray:
    return finite_array(v, name, n)


def _rot(name: str, R) -> np.ndarray:
    return rotation_matrix(R, name)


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
        positive(self.tolerance, "goal.tolerance")


@dataclass(frozen=True, eq=False)
class VehicleSpec:
    """One vehicle: model parameters, initial state, goal, controller and shape."""

    name: str
    params: VehicleParams                # a vehicle model's parameter set (vehicles/model.py), e.g. SatelliteParams
    goal: Goal
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))          # m
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))          # m/s
    attitude: np.ndarray = field(default_factory=lambda: np.eye(3))            # (3, 3)
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # rad/s, body
    # None (the default) means the model's default, filled in by __post_init__: the attribute
    # is never None after construction, hence its type (``cast`` types the None default as such)
    controller: ControllerConfig = cast(ControllerConfig, None)   # None: the model's default
    shape: Shape = cast(Shape, None)                              # None: the model's default
    reference: Reference | None = None         # track x_r(t) instead of resting at the goal
    sensor: SensorConfig | None = None           # None: perfect sensing within the detection range
    lidar: Lidar | None = None                   # fly on a lidar's points only (simulation/lidar.py); not with sensor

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
        if self.sensor is not None:
            if not isinstance(self.sensor, SensorConfig):
                raise ValueError(f"sensor: must be a SensorConfig or None, got {type(self.sensor).__name__}")
            self.sensor.validated()
        if self.lidar is not None:
            if not isinstance(self.lidar, Lidar):
                raise ValueError(f"lidar: must be a Lidar or None, got {type(self.lidar).__name__}")
            if self.sensor is not None:
                raise ValueError("lidar: a vehicle has either a sensor or a lidar, not both")
        if not self.params.fully_actuated:   # a multirotor: its thrust range must hold the torque reserve
            self.params.thrust_envelope(self.controller.torque_reserve)

    @property
    def sensing_range(self) -> float:
        """How far this vehicle sees obstacles, m: the sensor's or lidar's range, else the detection range."""
        if self.lidar is not None:
            return float(self.lidar.range)
        if self.sensor is not None and self.sensor.range is not None:
            return float(self.sensor.range)
        return float(self.controller.detection_range)


@dataclass(frozen=True, eq=False)
class ObstacleSpec:
    """A static convex obstacle; it exists for the controller and the clearance from ``appears_at`` on."""

    shape: Shape
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m
    attitude: np.ndarray = field(default_factory=lambda: np.eye(3))    # (3, 3)
    appears_at: float = 0.0                                            # s
    name: str = ""
    group: str = ""   # the mesh this is a convex piece of (mesh_obstacles); "" for a lone shape

    def __post_init__(self):
        object.__setattr__(self, "position", _vec("position", self.position))
        object.__setattr__(self, "attitude", _rot("attitude", self.attitude))
        non_negative(self.appears_at, "appears_at")


def mesh_obstacles(file, position=(0.0, 0.0, 0.0), attitude=None, scale=1.0, *, threshold: float | None = None,
                   max_pieces: int = -1, appears_at: float = 0.0, name: str = "") -> list[ObstacleSpec]:
    """The convex pieces of a triangle mesh file (STL/OBJ/PLY) as obstacles (docs/meshes.md).

    The mesh is placed by x_world = R (scale ⊙ x_file) + position (position (3,) m, attitude
    (3, 3) local → world, scale a number or (3,) > 0). Its CoACD decomposition
    (geometry/mesh.py, cached beside the file; ``threshold``: allowed concavity per piece as a
    fraction of the bounding-box diagonal, default 0.05) gives one
    :class:`~gyroavoid.geometry.shapes.ConvexHull` obstacle per piece, re-centred on the
    piece's vertex mean so its bounding sphere is tight, named ``name[k]`` and with
    ``group = name`` (the file's stem when ``name`` is empty). Raises ValueError
    (geometry.mesh.MeshError: a one-line message) for a bad file or parameters.
    """
    from ..geometry.mesh import DEFAULT_THRESHOLD, convex_pieces
    from ..geometry.shapes import ConvexHull

    pos = _vec("position", position)
    R = _rot("attitude", np.eye(3) if attitude is None else attitude)
    sc = np.asarray(scale, float).reshape(-1)
    if sc.size == 1:
        sc = np.repeat(sc, 3)
    if sc.shape != (3,) or not np.all(np.isfinite(sc)) or np.any(sc <= 0):
        raise ValueError(f"scale: must be a number or 3 numbers, finite and > 0, got {np.asarray(scale).tolist()}")
    dec = convex_pieces(file, DEFAULT_THRESHOLD if threshold is None else float(threshold), int(max_pieces))
    from pathlib import Path
    group = name or Path(file).stem
    out = []
    for k, pts in enumerate(dec.pieces):
        q = pts * sc
        c = q.mean(axis=0)
        out.append(ObstacleSpec(ConvexHull(q - c), pos + R @ c, R, appears_at=appears_at, name=f"{group}[{k}]",
                                group=group))
    return out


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
        if self.orbit_rate is not None:
            positive(self.orbit_rate, "environment.orbit_rate")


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
    latching: Any = None             # a simulation.latching.Latching: the vehicles latch into their slots

    def __post_init__(self):
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not self.vehicles:
            raise ValueError("vehicles: at least one vehicle is needed")
        names = [v.name for v in self.vehicles]
        if len(set(names)) != len(names):
            raise ValueError("vehicles: names must be unique")
        for key in ("duration", "dt"):
            positive(getattr(self, key), key)
        if self.dt > self.duration:
            raise ValueError(f"dt: must not exceed duration ({self.duration}), got {self.dt}")
        for key in ("substeps", "record_every"):
            integer(getattr(self, key), key, minimum=1)
        if self.latching is not None:
            self.latching.validated()

    @property
    def n_steps(self) -> int:
        """Number of controller periods."""
        return int(round(self.duration / self.dt))


REFERENCE_KINDS = ("line", "circle", "waypoints")


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference trajectory x_r(t) to track (§III), and the look-ahead used while avoiding.

    - ``line``: x_r(t) = start + velocity · t (m, m/s);
    - ``circle``: centre, radius (m), speed (m/s) along the circle, in the plane normal to
      ``axis`` (default z), starting at angle ``phase`` (rad) from the plane's first axis;
    - ``waypoints``: ``times`` (K,) s increasing and ``points`` (K, 3) m, joined by a quintic
      interpolating spline (C⁴) with zero velocity and acceleration at both ends, held at the
      first point before and the last point after.

    While the gyroscopic term is active with weight w the vehicle steers to
    x_d = x_r(t + w·lookahead) instead of x_r(t) (x_d = x_r(t_g) of §III with a smooth t_g),
    with ẋ_d made admissible for condition (12) by the controller's ``desired_velocity`` rule.
    """

    kind: str
    lookahead: float = 1.0                 # s
    start: np.ndarray | None = None        # line
    velocity: np.ndarray | None = None     # line
    center: np.ndarray | None = None       # circle
    radius: float = 1.0                    # circle
    speed: float = 1.0                     # circle
    axis: np.ndarray | None = None         # circle (default z)
    phase: float = 0.0                     # circle
    times: np.ndarray | None = None        # waypoints (K,)
    points: np.ndarray | None = None       # waypoints (K, 3)

    def __post_init__(self):
        one_of(self.kind, "reference.kind", REFERENCE_KINDS)
        non_negative(self.lookahead, "reference.lookahead")
        if self.kind == "line":
            object.__setattr__(self, "start", _vec("reference.start", self.start if self.start is not None else [0, 0, 0]))
            if self.velocity is None:
                raise ValueError("reference.velocity: is required for a line")
            object.__setattr__(self, "velocity", _vec("reference.velocity", self.velocity))
        elif self.kind == "circle":
            if self.center is None:
                raise ValueError("reference.center: is required for a circle")
            object.__setattr__(self, "center", _vec("reference.center", self.center))
            ax = _vec("reference.axis", self.axis if self.axis is not None else [0, 0, 1])
            if np.linalg.norm(ax) < 1e-9:
                raise ValueError("reference.axis: must be non-zero")
            object.__setattr__(self, "axis", ax / np.linalg.norm(ax))
            for key in ("radius", "speed"):
                positive(getattr(self, key), f"reference.{key}")
            number(self.phase, "reference.phase")
        else:
            if self.times is None or self.points is None:
                raise ValueError("reference.times: waypoints need times and points")
            t = np.asarray(self.times, float).reshape(-1)
            p = np.asarray(self.points, float)
            if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != t.size:
                raise ValueError(f"reference.points: need one [x, y, z] per time ({t.size}), got shape {p.shape}")
            if t.size < 2 or t.size > MAX_WAYPOINTS:
                raise ValueError(f"reference.times: need 2 to {MAX_WAYPOINTS} waypoints, got {t.size}")
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
                raise ValueError("reference.points: must be finite numbers")
            if np.any(np.diff(t) <= 0):
                raise ValueError("reference.times: must be strictly increasing")
            object.__setattr__(self, "times", t)
            object.__setattr__(self, "points", p)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """x_r(t) and ẋ_r(t) for times t (T,) → (T, 3), (T, 3). Uses the compiled evaluator."""
        from .reference import pack_reference, reference_state
        from .world import VEHICLE_DTYPE
        rec = np.zeros(1, VEHICLE_DTYPE)
        pack_reference(rec[0], self)
        t = np.atleast_1d(np.asarray(t, float))
        xs = np.zeros((t.size, 3))
        vs = np.zeros((t.size, 3))
        for k, tk in enumerate(t):
            x, v, _, _, _ = reference_state(rec[0], tk)
            xs[k], vs[k] = x, v
        return xs, vs
