"""Run metrics: the numbers of ``metrics.json``, computed from the kernel's accumulators
(which see every controller period) and the final state.

Clearances come from the pairs the broad phase measured (docs/fleet.md): every value
below the broad-phase margin R_b (the largest detection range) is exact; a larger value
only says that nothing came closer than R_b.
"""
from __future__ import annotations

import numpy as np

from ..geometry.so3 import rotation_angle_deg
from .kernel import (
    A_ACTIVE,
    A_CAPTURE_T,
    A_CBF_INF,
    A_CONTACT,
    A_EFFORT,
    A_FIRST_COLL,
    A_FORCE_ERR,
    A_LAST_OUT,
    A_LATCH_SPEED,
    A_LATCH_T,
    A_MAX_DV,
    A_MAX_PAIRS,
    A_MIN_CLEAR,
    A_MIN_FREE,
    A_NET_IMPULSE,
    A_PATH,
    A_PEAK_DU,
    A_PEAK_TORQUE,
    A_RANGE_ERR,
    A_ROTOR_ENERGY,
    A_SAT,
    A_STEPS,
    A_TORQUE_ERR,
    A_TRACK_MAX,
    A_TRACK_SQ,
    A_U_MAX,
    A_U_MIN,
    A_UNSEEN,
    A_WRENCH_ERR,
)

__all__ = ["vehicle_metrics", "fleet_metrics", "summary_lines", "FLEET_LISTING_LIMIT"]

FLEET_LISTING_LIMIT = 12   # summaries list vehicles one per line up to this many


def _finite(x):
    return float(x) if np.isfinite(x) else None


def _time(x):
    return float(x) if x >= 0.0 else None


def vehicle_metrics(scenario, acc: np.ndarray, final_pos, final_vel, final_rot, t_end: float,
                    latching: bool = False) -> list[dict]:
    """One dictionary per vehicle, in the scenario's order.

    With ``latching``: ``collided`` and ``first_collision_time_s`` concern contact with
    anything the vehicle is not latching with; ``min_clearance_m`` is the smallest clearance
    to anything (latching contact included); ``min_clearance_before_latching_m`` leaves
    the latching mates out; ``latching_contact_min_clearance_m`` is the smallest clearance
    to a mate (≈ 0 at contact, negative: overlap depth); ``capture_time_s`` /
    ``latched_time_s`` (None if never) and ``latch_speed_m_s``.
    """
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
            "first_collision_time_s": _time(a[A_FIRST_COLL]),
            "min_clearance_m": _finite(a[A_MIN_CLEAR]),
            "final_position_error_m": err,
            "final_attitude_error_deg": att,
            "final_speed_m_s": float(np.linalg.norm(final_vel[i])),
            "time_to_goal_s": ttg,
            "path_length_m": float(a[A_PATH]),
            "control_effort": float(a[A_EFFORT]),
            "net_force_impulse_N_s": float(a[A_NET_IMPULSE]),
            "avoidance_active_fraction": float(a[A_ACTIVE] / steps),
            "saturated_fraction": float(a[A_SAT] / steps),
            "cbf_infeasible_fraction": float(a[A_CBF_INF] / steps) if spec.controller.type == "cbf" else None,
            "peak_torque_N_m": float(a[A_PEAK_TORQUE]),
            "peak_command_rate": float(a[A_PEAK_DU]),
            "max_lyapunov_increase": _finite(a[A_MAX_DV]),
            # applied against commanded wrench (weighted error for bounded thrusters, docs/control-bounds.md)
            "peak_wrench_error": float(a[A_WRENCH_ERR]),
            "peak_force_error_N": float(a[A_FORCE_ERR]),
            "peak_torque_error_N_m": float(a[A_TORQUE_ERR]),
        })
        if spec.controller.type != "none":
            if spec.params.fully_actuated:
                out[-1]["max_thrust_N"] = _finite(a[A_U_MAX])
                out[-1]["min_thrust_N"] = _finite(a[A_U_MIN])
            else:
                out[-1]["max_rotor_speed_rad_s"] = _finite(a[A_U_MAX])
                out[-1]["min_rotor_speed_rad_s"] = _finite(a[A_U_MIN])
                out[-1]["rotor_energy_J"] = float(a[A_ROTOR_ENERGY])
        if getattr(spec, "sensor", None) is not None or getattr(spec, "lidar", None) is not None:
            # periods with an obstacle inside the detection range that the sensor did not report,
            # and the largest |sensed − true| distance of a reported obstacle (a lidar: periods
            # with an obstacle within the range and no group known there; |nearest group − true
            # clearance|)
            out[-1]["unseen_fraction"] = float(a[A_UNSEEN] / steps)
            out[-1]["peak_range_error_m"] = float(a[A_RANGE_ERR])
        if spec.reference is not None:
            out[-1]["tracking_error_rms_m"] = float(np.sqrt(a[A_TRACK_SQ] / steps))
            out[-1]["tracking_error_max_m"] = float(a[A_TRACK_MAX])
        if latching:
            latched = a[A_LATCH_T] >= 0.0
            out[-1].update({
                "latched": bool(latched),
                "capture_time_s": _time(a[A_CAPTURE_T]),
                "latched_time_s": _time(a[A_LATCH_T]),
                "latch_speed_m_s": float(a[A_LATCH_SPEED]) if latched else None,
                "min_clearance_before_latching_m": _finite(a[A_MIN_FREE]),
                "latching_contact_min_clearance_m": _finite(a[A_CONTACT]),
            })
        if len(scenario.vehicles) > 1:
            out[-1]["max_vehicle_pairs"] = int(a[A_MAX_PAIRS])
    return out


def _extreme(values, fn):
    vals = [v for v in values if v is not None]
    return fn(vals) if vals else None


def fleet_metrics(vm: list[dict], world, latching=None, kernel_calls: int = 0) -> dict:
    """Fleet-wide figures: counts, worst errors and clearances, broad-phase margin."""
    n = len(vm)
    out = {
        "count": n,
        "collided_count": sum(1 for v in vm if v["collided"]),
        "reached_count": sum(1 for v in vm if v["time_to_goal_s"] is not None),
        "max_final_position_error_m": _extreme([v["final_position_error_m"] for v in vm], max),
        "max_final_attitude_error_deg": _extreme([v["final_attitude_error_deg"] for v in vm], max),
        "min_clearance_m": _extreme([v["min_clearance_m"] for v in vm], min),
        "last_time_to_goal_s": _extreme([v["time_to_goal_s"] for v in vm], max),
        "broad_phase_margin_m": float(world.margin),
        "max_vehicle_pairs": _extreme([v.get("max_vehicle_pairs") for v in vm], max),
        "kernel_calls": int(kernel_calls),
    }
    if latching is not None:
        out.update({
            "latched_count": sum(1 for v in vm if v["latched"]),
            "last_latched_time_s": _extreme([v["latched_time_s"] for v in vm], max),
            "min_clearance_before_latching_m": _extreme([v["min_clearance_before_latching_m"] for v in vm], min),
            "latching_contact_min_clearance_m": _extreme([v["latching_contact_min_clearance_m"] for v in vm], min),
            "latching": {k: getattr(latching, k) for k in latching.__dataclass_fields__},
        })
    return out


def _fmt(x, unit: str = "", spec: str = ".3g") -> str:
    return "n/a" if x is None else f"{x:{spec}}{unit}"


def summary_lines(metrics: dict, limit: int = FLEET_LISTING_LIMIT) -> list[str]:
    """Lines describing the vehicles of a run: one per vehicle up to ``limit`` vehicles,
    a fleet summary (with the worst vehicles named) beyond."""
    vs = metrics["vehicles"]
    fleet = metrics.get("fleet")
    lines = []
    if len(vs) <= limit:
        for v in vs:
            coll = (f"collided yes (t = {_fmt(v['first_collision_time_s'], ' s')})" if v["collided"]
                    else "collided no")
            ttg = _fmt(v["time_to_goal_s"], " s") if v["time_to_goal_s"] is not None else "not reached"
            clear = v.get("min_clearance_before_latching_m", v["min_clearance_m"])
            label = "min clearance before latching" if "latched" in v else "min clearance"
            line = (f"  {v['name']}: {coll}, {label} {_fmt(clear, ' m')}, "
                    f"position error {_fmt(v['final_position_error_m'], ' m')}, "
                    f"attitude error {_fmt(v['final_attitude_error_deg'], ' deg')}, time to goal {ttg}")
            if "latched" in v:
                line += f", latched {_fmt(v['latched_time_s'], ' s', '.4g') if v['latched'] else 'no'}"
            lines.append(line)
    if fleet is not None and len(vs) > limit:
        lines.append(f"  fleet of {fleet['count']}: {fleet['collided_count']} collided, "
                     f"{fleet['reached_count']} reached their goals"
                     + (f", {fleet['latched_count']} latched (last at {_fmt(fleet['last_latched_time_s'], ' s', '.4g')})"
                        if "latched_count" in fleet else ""))
        worst_err = max(vs, key=lambda v: v["final_position_error_m"])
        lines.append(f"  largest position error {_fmt(worst_err['final_position_error_m'], ' m')} "
                     f"({worst_err['name']}), largest attitude error "
                     f"{_fmt(fleet['max_final_attitude_error_deg'], ' deg')}, last time to goal "
                     f"{_fmt(fleet['last_time_to_goal_s'], ' s')}")
        key = "min_clearance_before_latching_m" if "latched_count" in fleet else "min_clearance_m"
        clears = [(v.get(key), v["name"]) for v in vs if v.get(key) is not None]
        if clears:
            c, name = min(clears)
            lines.append(f"  smallest clearance{' before latching' if key != 'min_clearance_m' else ''} "
                         f"{_fmt(c, ' m')} ({name})")
        collided = [v["name"] for v in vs if v["collided"]]
        if collided:
            shown = ", ".join(collided[:limit]) + (f" and {len(collided) - limit} more" if len(collided) > limit else "")
            lines.append(f"  collided: {shown}")
    elif fleet is not None and "latched_count" in fleet:
        lines.append(f"  fleet: {fleet['latched_count']} of {fleet['count']} latched, smallest clearance before "
                     f"latching {_fmt(fleet['min_clearance_before_latching_m'], ' m')}, latching contact "
                     f"{_fmt(fleet['latching_contact_min_clearance_m'], ' m')}")
    return lines
