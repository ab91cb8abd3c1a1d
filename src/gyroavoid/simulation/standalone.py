"""A controller to embed in your own loop: state and proximity in, actuator commands out.

It runs exactly the compiled per-vehicle step of the simulator (same kernels, same
record), so what you embed is what the simulator tested. Gains live in the vehicle's
:class:`~gyroavoid.control.ControllerConfig`; the controller memory (Algorithm 2's previous
f_d and c, u and u̇) is the explicit array :attr:`AvoidanceController.memory`.

Example::

    ctrl = AvoidanceController(vehicle_spec, dt=0.01)
    out = ctrl.update(t, x, v, R, w, obstacles=[(distance, normal)])
    send(out.commands)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ..dynamics.actuators import MAX_ACTUATORS
from ..dynamics.external import ENV_GRAVITY, ENV_NONE, ENV_ORBIT
from ..geometry.proximity import ProximityResult
from ..control.underactuated import CS_INIT, CS_U, CS_UDOT
from .kernel import vehicle_control
from .spec import Environment, VehicleSpec
from .world import CSTATE_SIZE, VEHICLE_DTYPE, _pack_vehicle

__all__ = ["ControlOutput", "AvoidanceController"]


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
        self._rec = np.zeros(1, VEHICLE_DTYPE)
        _pack_vehicle(self._rec[0], vehicle)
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
        (3,) body, rad/s; obstacles: proximity results or (distance m, unit normal (3,) from
        the vehicle towards the obstacle) pairs; those beyond the detection range are ignored.
        """
        x = _arr("position", position, (3,))
        v = _arr("velocity", velocity, (3,))
        R = _arr("rotation", rotation, (3, 3))
        w = _arr("angular_velocity", angular_velocity, (3,))
        obs = [(o.distance, o.normal) if isinstance(o, ProximityResult) else o for o in obstacles]
        K = max(len(obs), 1)
        normals = np.zeros((K, 3))
        dists = np.zeros(K)
        vis = np.zeros(K, np.bool_)
        rng = self._rec[0]["detection_range"]
        for k, (d, n) in enumerate(obs):
            n = _arr(f"obstacles[{k}].normal", n, (3,))
            nn = np.linalg.norm(n)
            if nn < 1e-12 or not np.isfinite(d):
                raise ValueError(f"obstacles[{k}]: needs a finite distance and a non-zero normal")
            normals[k] = n / nn
            dists[k] = d
            vis[k] = d < rng
        env_kind, g, rate = self._env
        f_b, t_b, wgt, V, sat, _ = vehicle_control(self._rec[0], float(t), self.dt, x, v, R, w, self.memory,
                                                   normals, dists, vis, len(obs), env_kind, g, rate, self._u)
        return ControlOutput(self._u[: self.n_commands].copy(), f_b, t_b, float(wgt), float(V), bool(sat))


def _arr(name, x, shape):
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: must be finite with shape {shape}, got {np.shape(x)}")
    return a
