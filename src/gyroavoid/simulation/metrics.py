"""Run metrics: the numbers of ``metrics.json``, computed from the kernel's accumulators
(which see every controller period) and the final state."""
from __future__ import annotations

import numpy as np

from ..geometry.so3 import rotation_angle_deg
from .kernel import (A_ACTIVE, A_EFFORT, A_FIRST_COLL, A_LAST_OUT, A_MIN_CLEAR, A_PATH, A_SAT,
                     A_STEPS, A_TRACK_MAX, A_TRACK_SQ, A_PEAK_TORQUE, A_PEAK_DU, A_MAX_DV)

__all__ = ["vehicle_metrics"]


def vehicle_metrics(scenario, acc: np.ndarray, final_pos, final_vel, final_rot, t_end: float) -> list[dict]:
    """One dictionary per vehicle (see the core issue's list of fields)."""
    out = []
    for i, spec in enumerate(scenario.vehicles):
        a = acc[i]
        err = float(np.linalg.norm(final_pos[i] - spec.goal.position))
        if spec.goal.attitude is not None:
            att = float(rotation_angle_deg(final_rot[i], spec.goal.attitude))
        else:
            att = None
        reached = err < spec.goal.tolerance
        if reached:
            ttg = 0.0 if a[A_LAST_OUT] < 0 else float(a[A_LAST_OUT] + scenario.dt)
            ttg = min(ttg, t_end)
        else:
            ttg = None
        steps = max(a[A_STEPS], 1.0)
        out.append({
            "name": spec.name,
            "model": spec.params.model_name,
            "controller": spec.controller.type,
            "activation": spec.controller.activation,
            "derivatives": None if spec.params.fully_actuated else spec.controller.derivatives,
            "collided": bool(a[A_FIRST_COLL] >= 0.0),
            "first_collision_time_s": float(a[A_FIRST_COLL]) if a[A_FIRST_COLL] >= 0.0 else None,
            "min_clearance_m": float(a[A_MIN_CLEAR]) if np.isfinite(a[A_MIN_CLEAR]) else None,
            "final_position_error_m": err,
            "final_attitude_error_deg": att,
            "final_speed_m_s": float(np.linalg.norm(final_vel[i])),
            "time_to_goal_s": ttg,
            "path_length_m": float(a[A_PATH]),
            "control_effort": float(a[A_EFFORT]),
            "avoidance_active_fraction": float(a[A_ACTIVE] / steps),
            "saturated_fraction": float(a[A_SAT] / steps),
            "peak_torque_N_m": float(a[A_PEAK_TORQUE]),
            "peak_command_rate": float(a[A_PEAK_DU]),
            "max_lyapunov_increase": float(a[A_MAX_DV]) if np.isfinite(a[A_MAX_DV]) else None,
        })
        if spec.reference is not None:
            out[-1]["tracking_error_rms_m"] = float(np.sqrt(a[A_TRACK_SQ] / steps))
            out[-1]["tracking_error_max_m"] = float(a[A_TRACK_MAX])
    return out
