"""One campaign run: generate the scene, simulate it, classify the outcome, return the row.

Status of a run (first match wins):

- ``error``: the scene could not be built or the simulation raised (message in ``error``);
- ``collision``: the true clearance reached 0 at some time (``collided`` of metrics.json);
- ``success``: no collision and the goal reached: the final position error is below the
  goal tolerance and ``time_to_goal_s`` (the time after which it stays below) is set;
- ``stuck``: no collision, goal not reached, and the speed stayed below ``stuck_speed``
  (default 0.02 m/s) over the last ``stuck_window`` (default 20 %) of the run: at rest away
  from the goal — a potential field's local minimum, a CBF deadlock;
- ``timeout``: no collision, goal not reached, still moving at the end (slow convergence,
  orbiting, oscillation).

This function runs in worker processes (local pool or Dask); it never touches the database.
"""
from __future__ import annotations

import dataclasses
import json
import time
import traceback
from collections.abc import Iterable, Iterator

import numpy as np

from .spec import RunSpec, gyroavoid_version

__all__ = ["STATUSES", "execute_run", "execute_runs", "iter_runs", "scene_group_key", "classify", "METRIC_COLUMNS",
           "run_scenario", "run_from_row"]

STATUSES = ("success", "collision", "stuck", "timeout", "error")

#: metrics.json fields of the (first) vehicle copied into their own columns (None if absent)
METRIC_COLUMNS = ("collided", "first_collision_time_s", "min_clearance_m", "final_position_error_m",
                  "final_attitude_error_deg", "final_speed_m_s", "time_to_goal_s", "path_length_m",
                  "control_effort", "avoidance_active_fraction", "saturated_fraction", "peak_torque_N_m",
                  "peak_command_rate", "max_lyapunov_increase", "tracking_error_rms_m", "cbf_infeasible_fraction",
                  "peak_wrench_error", "unseen_fraction", "peak_range_error_m",
                  # effort that tells methods apart for every model (issue 13): ∫ m‖ẍ‖ dt, N s, and the
                  # rotors' mechanical energy ∫ Σ k_m ω³ dt, J (multirotors; None otherwise)
                  "net_force_impulse_N_s", "rotor_energy_J")

_RECORD_HZ = 20.0   # the runner only needs the recorded velocity for the stuck test


def classify(metrics: dict, end_speed_max: float, stuck_speed: float) -> str:
    if metrics["collided"]:
        return "collision"
    if metrics["time_to_goal_s"] is not None:
        return "success"
    if end_speed_max < stuck_speed:
        return "stuck"
    return "timeout"


def run_scenario(run: RunSpec, placements=None):
    """(the generated scene, the Scenario as simulated) of ``run``: what :func:`execute_run`
    simulates, so a row of the database can be simulated again exactly (``gyroavoid report
    DB --rerun HASH``). ``placements``: a :class:`gyroavoid.scenarios.generators.Placements`
    shared by the runs of one scene (the same scene, built faster)."""
    from ..scenarios.generators import generate

    scene = generate(run.kind, run.seed, run.model, placements=placements, **run.generator_kwargs())
    sc = scene.scenario
    every = max(1, int(round(1.0 / (_RECORD_HZ * sc.dt))))
    return scene, dataclasses.replace(sc, record_every=every)


def run_from_row(row: dict) -> RunSpec:
    """The RunSpec a database row was computed from (its identity columns)."""
    return RunSpec(campaign=row["campaign"], model=row["model"], kind=row["scene_kind"],
                   scene_params=json.loads(row.get("scene_params") or "{}"), seed=int(row["seed"]),
                   method=row["method"], controller=json.loads(row.get("params") or "{}"),
                   vehicle=json.loads(row.get("vehicle") or "{}"), label=row.get("label"),
                   axes=json.loads(row.get("axes") or "{}"))


def execute_run(run: RunSpec, placements=None) -> dict:
    """Simulate ``run`` and return its database row (see storage.COLUMNS); ``placements`` as
    :func:`run_scenario`'s."""
    t0 = time.perf_counter()
    row = {"hash": run.hash, "campaign": run.campaign, "version": gyroavoid_version(), "model": run.model,
           "method": run.method, "scene_kind": run.kind, "seed": run.seed,
           "scene_params": json.dumps(dict(run.scene_params), sort_keys=True),
           "params": json.dumps(dict(run.controller), sort_keys=True),
           "label": run.label, "axes": json.dumps(dict(run.axes), sort_keys=True),
           "vehicle": _vehicle_text(run)}
    try:
        from ..simulation import simulate

        scene, sc = run_scenario(run, placements)
        result = simulate(sc)
        m = result.metrics["vehicles"][0]
        v0 = sc.vehicles[0]
        t = result.t
        speed = np.linalg.norm(result.velocity[:, 0, :], axis=1)
        t_end = float(t[-1]) if t.size else 0.0
        window = speed[t >= t_end - run.stuck_window * sc.duration] if t.size else np.zeros(1)
        end_speed_max = float(window.max()) if window.size else float("nan")
        row.update({
            "density": scene.density, "obstacles_per_m3": scene.obstacles_per_m3,
            "obstacle_count": len(sc.obstacles), "status": classify(m, end_speed_max, run.stuck_speed),
            "end_speed_max_m_s": end_speed_max, "duration_s": float(result.metrics["duration_s"]),
            "steps": int(result.metrics["steps"]), "metrics": json.dumps(_plain(m), sort_keys=True),
            "error": None, "detection_range_m": float(v0.controller.detection_range), "k_g": float(v0.controller.k_g),
            "start_speed_m_s": float(np.linalg.norm(v0.velocity)),
            "generated": json.dumps(_plain(scene.params), sort_keys=True),
        })
        for k in METRIC_COLUMNS:
            v = m.get(k)
            row[k] = (int(v) if isinstance(v, bool) else v)
    except Exception as err:   # a failed run is a result too (status "error"), not a crash of the campaign
        row.update({"status": "error", "error": f"{type(err).__name__}: {' '.join(str(err).split())}"[:2000],
                    "metrics": None})
        row.setdefault("traceback", traceback.format_exc())
    row.pop("traceback", None)
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def scene_group_key(run: RunSpec) -> tuple:
    """What makes two runs fly the same generated scene up to the controller: runs with equal
    keys (a campaign's methods, or a grid of controller values, on one seed) are executed
    together by :func:`execute_runs`, which generates their scene's obstacles once."""
    return (run.model, run.kind, run.seed, json.dumps(dict(run.scene_params), sort_keys=True), _vehicle_text(run))


def _vehicle_text(run: RunSpec) -> str:
    """The run's vehicle tables as JSON (its row's ``vehicle`` column)."""
    return json.dumps({k: (dict(v) if v is not None else None) for k, v in run.vehicle.items()}, sort_keys=True)


def execute_runs(runs: list[RunSpec]) -> list[dict]:
    """The rows of ``runs`` (:func:`iter_runs`), as one task for a worker process."""
    return list(iter_runs(runs))


def iter_runs(runs: Iterable[RunSpec]) -> Iterator[dict]:
    """The row of each run as it completes, each exactly :func:`execute_run`'s (wall times
    apart): runs of the same scene (:func:`scene_group_key`) share its obstacle placements
    (:class:`gyroavoid.scenarios.generators.Placements`), so it is placed once."""
    from ..scenarios.generators import Placements

    placements = Placements()
    key = None
    for r in runs:
        k = scene_group_key(r)
        if k != key:   # a new scene: forget the previous one's
            placements, key = Placements(), k
        yield execute_run(r, placements)


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
