"""A controller to embed in your own loop: state and proximity in, actuator commands out.

It runs exactly the compiled per-vehicle step of the simulator (same kernels, same
record), so what you embed is what the simulator tested. Gains live in the vehicle's
:class:`~gyroavoid.control.ControllerConfig`; the controller memory (Algorithm 2's previous
f_d and c, u and u̇) is the explicit array :attr:`AvoidanceController.memory`.

Example::

    ctrl = AvoidanceController(vehicle_spec, dt=0.01)
    out = ctrl.update(t, x, v, R, w, obstacles=[(distance, normal)])
    send(out.commands)

From a depth sensor or lidar, pass its points instead of the obstacle list
(:meth:`AvoidanceController.update_points`, geometry/point_cloud.py)::

    out = ctrl.update_points(t, x, v, R, w, points_body, frame="body", resolution=0.05)
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .._jit import compile_notice, jit, records
from ..control.underactuated import CS_INIT, CS_U, CS_UDOT
from ..dynamics.actuators import MAX_ACTUATORS
from ..dynamics.external import ENV_GRAVITY, ENV_NONE, ENV_ORBIT
from ..geometry.proximity import ProximityResult
from .kernel import vehicle_control
from .spec import Environment, VehicleSpec
from .world import CSTATE_SIZE, VEHICLE_DTYPE, _pack_vehicle

__all__ = ["ControlOutput", "AvoidanceController", "ROTATION_TOLERANCE"]


@dataclass(frozen=True, eq=False)
class ControlOutput:
    """One controller evaluation."""

    commands: np.ndarray      # (C,) thrusts (N) for thrusters, rotor speeds (rad/s) for rotors
    force_body: np.ndarray    # (3,) control force the commands produce, body frame, N
    torque_body: np.ndarray   # (3,) control torque the commands produce, body frame, N m
    avoidance_weight: float   # largest activation weight of the gyroscopic term, 0…1
    lyapunov: float           # V of eq. (9) (fully actuated) or V₂ of eq. (26) (under-actuated)
    saturated: bool           # an actuator command was clipped (or u was floored)


class AvoidanceController:
    """Algorithm 1 or 2 (by the vehicle's model) with gyroscopic avoidance, at period ``dt`` s."""

    def __init__(self, vehicle: VehicleSpec, dt: float, environment: Environment | None = None):
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt: must be a finite number > 0, got {dt!r}")
        self.vehicle = vehicle
        self.dt = float(dt)
        self._rec = records(np.zeros(1, VEHICLE_DTYPE))
        _pack_vehicle(self._rec[0], vehicle, self.dt, 0)
        self.n_commands = int(self._rec[0]["n_act"])
        env = environment or Environment()
        if env.gravity is not None:
            self._env = (ENV_GRAVITY, np.array(env.gravity, float), 0.0)
        elif env.orbit_rate is not None:
            self._env = (ENV_ORBIT, np.zeros(3), float(env.orbit_rate))
        else:
            self._env = (ENV_NONE, np.zeros(3), 0.0)
        self.memory = np.zeros(CSTATE_SIZE)
        self._u = np.zeros(MAX_ACTUATORS)

    def reset(self) -> None:
        """Forget the controller memory; the next call re-initialises it from the state."""
        self.memory[:] = 0.0

    @property
    def thrust(self) -> float | None:
        """Algorithm 2's internal thrust u (N), or None before the first call / when fully actuated."""
        return float(self.memory[CS_U]) if self.memory[CS_INIT] else None

    @property
    def thrust_rate(self) -> float | None:
        """Algorithm 2's internal u̇ (N/s)."""
        return float(self.memory[CS_UDOT]) if self.memory[CS_INIT] else None

    def update(self, t: float, position, velocity, rotation, angular_velocity,
               obstacles: Iterable[ProximityResult | tuple[float, Sequence[float]]] = ()) -> ControlOutput:
        """One evaluation at time t (s).

        position, velocity (3,) world, m and m/s; rotation (3, 3) body→world; angular_velocity
        (3,) body, rad/s; obstacles: proximity results or (distance m, normal (3,) from the
        vehicle towards the obstacle) pairs; those beyond the detection range are ignored.
        For the lowest latency pass ``(distances (K,), normals (K, 3))`` numpy arrays instead
        (see :meth:`update_arrays`). Raises ValueError naming a non-finite or mis-shaped input,
        a rotation that is not one within :data:`ROTATION_TOLERANCE` (max |RᵀR − I| entry, and
        det R > 0) or a malformed obstacle entry.
        """
        if isinstance(obstacles, (str, bytes)) or not hasattr(obstacles, "__iter__"):
            raise ValueError(f"obstacles: must be a list of ProximityResult or (distance, normal) pairs, "
                             f"got {type(obstacles).__name__}")
        obs = []
        for k, o in enumerate(obstacles):
            pair = (o.distance, o.normal) if isinstance(o, ProximityResult) else o
            try:
                d, nrm = pair
                d = float(d)
                nrm = np.asarray(nrm, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"obstacles[{k}]: must be a ProximityResult or a (distance, normal) pair, "
                                 f"got {type(o).__name__} {str(o)[:40]}") from None
            if nrm.shape != (3,):
                raise ValueError(f"obstacles[{k}]: the normal must have 3 numbers, got shape {nrm.shape}")
            obs.append((d, nrm))
        if obs:
            dists = np.array([d for d, _ in obs], dtype=float)
            normals = np.array([n for _, n in obs], dtype=float).reshape(len(obs), 3)
        else:
            dists, normals = np.zeros(0), np.zeros((0, 3))
        return self.update_arrays(t, position, velocity, rotation, angular_velocity, dists, normals)

    def update_points(self, t: float, position, velocity, rotation, angular_velocity, points, *,
                      frame: str = "world", resolution: float, link: float | None = None,
                      softness: float | None = None) -> ControlOutput:
        """:meth:`update` from a point cloud (a depth camera's or lidar's returns) instead of obstacles.

        points (P, 3), m, in the world frame (``frame="world"``) or the body frame (``"body"``:
        x_world = R p + x); ``resolution`` (m): the point spacing on a surface. The points are
        grouped into obstacles, each with its nearest distance and a smoothly weighted normal
        (:func:`gyroavoid.geometry.point_cloud.point_obstacles`; ``link`` default 2.5 ×
        resolution, ``softness`` default resolution / 2). Raises ValueError for a bad frame,
        resolution or non-finite points.
        """
        from ..geometry.point_cloud import point_obstacles
        if frame not in ("world", "body"):
            raise ValueError(f"frame: must be 'world' or 'body', got {frame!r}")
        if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution: must be a finite number > 0 (m), got {resolution!r}")
        x = np.asarray(position, dtype=float).reshape(3)
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points: must be an (N, 3) array, got shape {p.shape}")
        if frame == "body":
            p = p @ R.T + x
        d, n = point_obstacles(self.vehicle.shape, x, R, p, link=2.5 * resolution if link is None else link,
                               softness=0.5 * resolution if softness is None else softness,
                               max_range=float(self._rec[0]["detection_range"]))
        return self.update_arrays(t, x, velocity, R, angular_velocity, d, n)

    def update_arrays(self, t: float, position, velocity, rotation, angular_velocity,
                      distances: np.ndarray, normals: np.ndarray) -> ControlOutput:
        """:meth:`update` with the obstacles as arrays: distances (K,) m, normals (K, 3)."""
        x, v, R, w = (np.asarray(position, dtype=float), np.asarray(velocity, dtype=float),
                      np.asarray(rotation, dtype=float), np.asarray(angular_velocity, dtype=float))
        d = np.asarray(distances, dtype=float)
        n = np.asarray(normals, dtype=float)
        if x.shape != (3,) or v.shape != (3,) or R.shape != (3, 3) or w.shape != (3,) or \
                n.ndim != 2 or n.shape[1:] != (3,) or d.shape != (n.shape[0],):
            raise ValueError("AvoidanceController.update: shapes must be position (3,), velocity (3,), "
                             "rotation (3, 3), angular_velocity (3,), distances (K,), normals (K, 3)")
        env_kind, g, rate = self._env
        with compile_notice():
            code, f_b, t_b, wgt, V, sat = _checked_step(self._rec, float(t), self.dt, x, v, R, w, self.memory,
                                                        d, n, env_kind, g, rate, self._u)
        if code:
            raise ValueError(_ERRORS[code] if code > 0 else f"obstacles[{-code - 1}]: needs a finite distance and a "
                             "finite, non-zero normal")
        return ControlOutput(self._u[: self.n_commands].copy(), f_b, t_b, wgt, V, sat)


#: largest |RᵀR − I| entry accepted for ``rotation`` (det R must also be > 0)
ROTATION_TOLERANCE = 1e-6

_ERRORS = {1: "position: must be finite", 2: "velocity: must be finite", 3: "rotation: must be finite",
           4: "angular_velocity: must be finite", 5: "t: must be finite",
           6: f"rotation: must be a rotation matrix (RᵀR = I within {ROTATION_TOLERANCE:g}, det R > 0)"}


@jit
def _finite(a):
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


@jit
def _checked_step(recs, t, dt, x, v, R, w, memory, d, n, env_kind, g, rate, u):
    """Validate (error code), normalise the normals, apply the detection range, run the step.
    ``recs``: the (1,) record array (passing the array, not the record, is 2 µs cheaper)."""
    rec = recs[0]
    z = np.zeros(3)
    if not math.isfinite(t):
        return 5, z, z, 0.0, 0.0, False
    for code, a in ((1, x), (2, v), (4, w)):
        if not _finite(a):
            return code, z, z, 0.0, 0.0, False
    if not _finite(R):
        return 3, z, z, 0.0, 0.0, False
    for a in range(3):
        for b in range(3):
            gram = R[0, a] * R[0, b] + R[1, a] * R[1, b] + R[2, a] * R[2, b] - (1.0 if a == b else 0.0)
            if abs(gram) > ROTATION_TOLERANCE:
                return 6, z, z, 0.0, 0.0, False
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    if not det > 0.0:
        return 6, z, z, 0.0, 0.0, False
    K = d.shape[0]
    normals = np.zeros((max(K, 1), 3))
    dists = np.zeros(max(K, 1))
    vis = np.zeros(max(K, 1), np.bool_)
    for k in range(K):
        nn = math.sqrt(n[k, 0] ** 2 + n[k, 1] ** 2 + n[k, 2] ** 2)
        if not (math.isfinite(d[k]) and math.isfinite(nn) and nn > 1e-12):
            return -(k + 1), z, z, 0.0, 0.0, False
        for c in range(3):
            normals[k, c] = n[k, c] / nn
        dists[k] = d[k]
        vis[k] = d[k] < rec.detection_range
    f_b, t_b, wgt, V, sat, _ = vehicle_control(rec, t, dt, x, v, R, w, memory, normals, dists, vis, K,
                                               env_kind, g, rate, u)
    return 0, f_b, t_b, wgt, V, sat
