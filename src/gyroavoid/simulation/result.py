"""The outcome of a run: time series (numpy arrays with documented shapes) and metrics."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..geometry.so3 import matrix_to_quat
from ..outputs import private_file
from .display import RichDisplay

__all__ = ["SimulationResult"]


@dataclass(eq=False, repr=False)
class SimulationResult(RichDisplay):
    """Recorded time series of T samples for N vehicles, and the run's metrics.

    Units: s, m, m/s, rad/s; forces N (world frame), torques N m (body frame); controls in
    the model's input units (thrusts N for thrusters). ``metrics`` is the same dictionary
    as ``metrics.json``.
    """

    scenario: Any                     # the Scenario that was run
    t: np.ndarray                     # (T,)
    position: np.ndarray              # (T, N, 3)
    velocity: np.ndarray              # (T, N, 3)
    rotation: np.ndarray              # (T, N, 3, 3)
    angular_velocity: np.ndarray      # (T, N, 3), body frame
    clearance: np.ndarray             # (T, N), true clearance to every obstacle and vehicle measured (see
                                      # docs/fleet.md: exact below the broad-phase margin; latching mates left out)
    controls: np.ndarray              # (T, N, C) actuator commands (padded with zeros)
    force: np.ndarray                 # (T, N, 3) applied control force, world frame
    torque: np.ndarray                # (T, N, 3) applied control torque, body frame
    avoidance_weight: np.ndarray      # (T, N) activation weight of the gyroscopic term, 0…1
    lyapunov: np.ndarray              # (T, N) V of eq. (9) (Algorithm 1) or V₂ of eq. (26)
    metrics: dict = field(default_factory=dict)
    latch_phase: np.ndarray | None = None  # (T, N) int8 latching phase (0 free, 1 latching, 2 latched); None without latching

    def __repr__(self) -> str:
        T, N = self.position.shape[:2] if np.ndim(self.position) == 3 else (0, 0)
        name = getattr(self.scenario, "name", "?")
        return f"<SimulationResult {name!r}: {N} vehicle(s), {T} samples>"

    @property
    def quaternion(self) -> np.ndarray:
        """(T, N, 4) unit quaternions, scalar first (w, x, y, z)."""
        return matrix_to_quat(self.rotation)

    @property
    def vehicle_names(self) -> list[str]:
        return [v.name for v in self.scenario.vehicles]

    def save(self, out_dir: str | os.PathLike) -> Path:
        """Write ``metrics.json``, ``trajectory.npz`` (no pickles) and ``scene.json`` (what
        drawing the run again needs, see :mod:`gyroavoid.simulation.scene_io`) into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        from .scene_io import _control_info  # one place says how many controls a model has
        n_act = np.array([_control_info(v.params)["n_controls"] for v in self.scenario.vehicles], dtype=np.int64)
        C = int(n_act.max()) if n_act.size else 0
        fd, tmp = private_file(out, ".trajectory-")  # O_EXCL: never a planted link
        with os.fdopen(fd, "wb") as fh:
            arrays: dict[str, Any] = dict(
                t=self.t, position=self.position, velocity=self.velocity,
                quaternion=self.quaternion, angular_velocity=self.angular_velocity,
                clearance=self.clearance, controls=self.controls[:, :, :C], controls_count=n_act,
                force=self.force, torque=self.torque, avoidance_weight=self.avoidance_weight,
                lyapunov=self.lyapunov, vehicle_names=np.array(self.vehicle_names, dtype=str),
                **({"latch_phase": self.latch_phase} if self.latch_phase is not None else {}))
            np.savez_compressed(fh, **arrays)
        os.replace(tmp, out / "trajectory.npz")
        fd, tmp = private_file(out, ".metrics-")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(_jsonable(self.metrics), indent=2) + "\n")
        os.replace(tmp, out / "metrics.json")
        from .scene_io import write_scene
        write_scene(self.scenario, out)
        return out


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x
