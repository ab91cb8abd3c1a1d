"""RotorPy integration: gyroavoid's controller inside RotorPy's own simulation loop.

RotorPy (S. Folk et al., 2023; ``pip install gyroavoid[rotorpy]``) simulates multirotors with
motor dynamics and aerodynamics. :class:`GyroavoidController` is a controller its
``rotorpy.environments.Environment`` accepts as it is::

    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.environments import Environment
    from rotorpy.trajectories.hover_traj import HoverTraj
    from gyroavoid.integrations.rotorpy import GyroavoidController

    ctrl = GyroavoidController(quad_params, goal=(3, 0, 1), world=world, dt=0.01)
    env = Environment(vehicle=Multirotor(quad_params, initial_state=...), controller=ctrl,
                      trajectory=HoverTraj(x0=(3, 0, 1)), world=world, sim_rate=100)
    env.run(t_final=20)

Each ``update(t, state, flat_output)`` converts RotorPy's state (position, velocity,
quaternion **x-y-z-w**, body rates) to gyroavoid's (rotation matrix body → world), measures the
signed distance from the vehicle's bounding sphere to every obstacle (RotorPy ``World``
blocks → axis-aligned boxes, :func:`obstacles_from_world`), runs :class:`~gyroavoid.simulation.
standalone.AvoidanceController` (Algorithm 2 with the gyroscopic term, the vehicle's default
gains from :func:`~gyroavoid.vehicles.from_rotorpy`) and returns RotorPy's control dict with
``cmd_motor_speeds`` (rad/s, RotorPy's rotor order). The flat output (RotorPy's reference) is
not used: gyroavoid steers to ``goal`` itself (pass ``goal=None`` to take the reference's
position at the first call).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..geometry.gjk import convex_signed_distance
from ..geometry.shapes import Box, Shape
from ..simulation.spec import Environment, Goal, ObstacleSpec, VehicleSpec
from ..simulation.standalone import AvoidanceController, ControlOutput
from ..vehicles.multirotors import from_rotorpy

__all__ = ["GyroavoidController", "obstacles_from_world", "rotation_from_quaternion", "quaternion_from_rotation"]

GRAVITY = (0.0, 0.0, -9.81)


def rotation_from_quaternion(q) -> np.ndarray:
    """(3, 3) body → world rotation of RotorPy's unit quaternion q = (x, y, z, w) (scalar last)."""
    x, y, z, w = (float(c) for c in np.asarray(q, float).reshape(4))
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"state['q']: must be a non-zero finite quaternion (x, y, z, w), got {q!r}")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_from_rotation(R) -> np.ndarray:
    """RotorPy's (x, y, z, w) quaternion of a rotation matrix (3, 3), w ≥ 0."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    return q if q[3] >= 0 else -q


def obstacles_from_world(world) -> list[ObstacleSpec]:
    """gyroavoid obstacles of a RotorPy ``World`` (or its ``world_data`` dict): each block of
    extents [xmin, xmax, ymin, ymax, zmin, zmax] (m) becomes an axis-aligned :class:`Box`."""
    data = getattr(world, "world", world)
    blocks = data.get("blocks", []) if isinstance(data, Mapping) else []
    out = []
    for k, b in enumerate(blocks):
        e = np.asarray(b["extents"], float).reshape(6)
        lo, hi = e[0::2], e[1::2]
        if not np.all(hi > lo):
            raise ValueError(f"world.blocks[{k}].extents: each max must exceed its min, got {e.tolist()}")
        out.append(ObstacleSpec(shape=Box(tuple((hi - lo).tolist())), position=0.5 * (lo + hi), name=f"block{k}"))
    return out


class GyroavoidController:
    """A RotorPy controller: ``update(t, state, flat_output)`` → ``{'cmd_motor_speeds': (n,), ...}``.

    quad_params: RotorPy's parameter dict (read by :func:`~gyroavoid.vehicles.from_rotorpy`,
    or pass ``params``, a :class:`~gyroavoid.vehicles.QuadrotorParams` with the same rotor
    order); goal (3,) m or None (the reference's position at the first call); world: a RotorPy
    ``World`` whose blocks are the obstacles, and/or ``obstacles`` (gyroavoid ObstacleSpecs);
    dt: the period RotorPy calls ``update`` at (1/sim_rate, s); controller: a ControllerConfig
    (default: the vehicle's safe-profile gains, ``params.default_controller()``); shape: the
    vehicle's shape for the distances (default: its bounding sphere); tolerance: goal
    tolerance, m (metrics only).
    """

    def __init__(self, quad_params: Mapping[str, Any] | None = None, goal: Sequence[float] | None = None,
                 world=None, dt: float = 0.01, obstacles: Sequence[ObstacleSpec] = (), params=None,
                 controller=None, shape: Shape | None = None, tolerance: float = 0.02, ground: float | None = None):
        if params is None:
            if quad_params is None:
                raise ValueError("GyroavoidController: give quad_params (a RotorPy dict) or params")
            params = from_rotorpy(quad_params)
        self.params = params
        self.shape = shape if shape is not None else params.default_shape()
        self.controller_config = controller if controller is not None else params.default_controller()
        self.obstacles = list(obstacles) + (obstacles_from_world(world) if world is not None else [])
        self.dt = float(dt)
        self.tolerance = float(tolerance)
        self._goal = None if goal is None else np.asarray(goal, float).reshape(3)
        self._ctrl: AvoidanceController | None = None
        self._kind = int(self.shape.kind)
        self._prm = np.asarray(self.shape.params(), float)
        self.last: ControlOutput | None = None      # the last ControlOutput
        if ground is not None and not np.isfinite(ground):
            raise ValueError(f"ground: must be a finite height (m) or None, got {ground!r}")
        self.ground = None if ground is None else float(ground)
        if self._goal is not None:
            self._build()

    def _build(self) -> AvoidanceController:
        assert self._goal is not None
        spec = VehicleSpec(name="rotorpy", params=self.params, goal=Goal(self._goal, None, self.tolerance),
                           position=self._goal.copy(), controller=self.controller_config, shape=self.shape)
        self._ctrl = AvoidanceController(spec, self.dt, Environment(gravity=np.array(GRAVITY)))
        return self._ctrl

    @property
    def goal(self) -> np.ndarray | None:
        return None if self._goal is None else self._goal.copy()

    def reset(self) -> None:
        if self._ctrl is not None:
            self._ctrl.reset()

    def distances(self, x, R) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances (K,) m and unit normals (K, 3) from the vehicle at (x, R) to the obstacles
        (and, with ``ground``, last, to the half-space z ≤ ground: distance z − ground − r with r the
        shape's bounding radius, exact for the default sphere; normal (0, 0, −1), towards it)."""
        K = len(self.obstacles)
        d = np.zeros(K + (self.ground is not None))
        n = np.zeros((d.shape[0], 3))
        if self.ground is not None:
            d[K] = float(x[2]) - self.ground - self.shape.bounding_radius
            n[K] = (0.0, 0.0, -1.0)
        for k, o in enumerate(self.obstacles):
            dk, nk, _, _ = convex_signed_distance(self._kind, self._prm, x, R, o.shape.kind,
                                                  np.asarray(o.shape.params(), float), o.position, o.attitude)
            d[k] = dk[0]
            n[k] = nk[0]
        return d, n

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any] | None = None) -> dict:
        """RotorPy's controller call: state {'x', 'v', 'q' (x, y, z, w), 'w' (body rad/s), ...}."""
        ctrl = self._ctrl
        if ctrl is None:
            if flat_output is None or "x" not in flat_output:
                raise ValueError("GyroavoidController: no goal given and the flat output has no 'x'")
            self._goal = np.asarray(flat_output["x"], float).reshape(3).copy()
            ctrl = self._build()
        x = np.asarray(state["x"], float).reshape(3)
        v = np.asarray(state["v"], float).reshape(3)
        R = rotation_from_quaternion(state["q"])
        w = np.asarray(state["w"], float).reshape(3)
        d, n = self.distances(x, R)
        out = ctrl.update_arrays(float(t), x, v, R, w, d, n)
        self.last = out
        speeds = out.commands.copy()
        thrust = float(out.force_body[2])
        return {"cmd_motor_speeds": speeds, "cmd_motor_thrusts": self.params.k_t * speeds ** 2,
                "cmd_thrust": thrust, "cmd_moment": out.torque_body.copy(), "cmd_q": np.asarray(state["q"], float),
                "cmd_w": np.zeros(3), "cmd_v": np.zeros(3), "cmd_acc": np.zeros(3)}
