"""Run a :class:`Scenario`: pack it, advance the compiled loop, collect the result.

When every proximity pair has a closed form, the whole run is one call into the compiled
kernel. Otherwise (e.g. box–box, convex hulls, ellipsoids) coal answers those pairs before
each controller evaluation and the kernel is called once per evaluation.
"""
from __future__ import annotations

import time

import numpy as np

from ..dynamics.actuators import MAX_ACTUATORS
from ..geometry.proximity import Proximity
from .kernel import advance_world, new_accumulators
from .metrics import vehicle_metrics
from .result import SimulationResult
from .spec import Scenario
from .world import World, pack_world

__all__ = ["simulate"]


class _CoalPairs:
    """coal queries for the pairs the closed-form kernel does not handle."""

    def __init__(self, world: World):
        self.world = world
        self.idx = world.coal_pairs
        self.queries = []
        for p in self.idx:
            a = world.vehicle_shapes[world.pair_a[p]]
            b = (world.vehicle_shapes[world.pair_b[p]] if world.pair_bveh[p]
                 else world.obstacle_shapes[world.pair_b[p]])
            self.queries.append(Proximity(a, b))

    def update(self):
        w = self.world
        for q, p in zip(self.queries, self.idx):
            i, j = w.pair_a[p], w.pair_b[p]
            if w.pair_bveh[p]:
                d, n, _, _ = q.query_arrays(w.rot[i], w.pos[i], w.rot[j], w.pos[j])
            else:
                o = w.obs[j]
                d, n, _, _ = q.query_arrays(w.rot[i], w.pos[i], o["R"], o["pos"])
            w.pair_dist[p] = d
            w.pair_normal[p] = n


def simulate(scenario: Scenario) -> SimulationResult:
    """Simulate ``scenario`` and return its time series and metrics."""
    t_wall = time.perf_counter()
    w = pack_world(scenario)
    N = w.n_vehicles
    total = scenario.n_steps
    re = int(scenario.record_every)
    T = total // re + 2
    r_count = np.zeros(1, np.int64)
    r_t = np.zeros(T)
    r_pos = np.zeros((T, N, 3))
    r_vel = np.zeros((T, N, 3))
    r_rot = np.zeros((T, N, 3, 3))
    r_omg = np.zeros((T, N, 3))
    r_clear = np.zeros((T, N))
    r_u = np.zeros((T, N, MAX_ACTUATORS))
    r_force = np.zeros((T, N, 3))
    r_torque = np.zeros((T, N, 3))
    r_weight = np.zeros((T, N))
    r_lyap = np.zeros((T, N))
    acc = new_accumulators(N)
    u_prev = np.zeros((N, MAX_ACTUATORS))
    K = max(w.max_pairs_per_vehicle, 1)
    sc_n = np.zeros((N, K, 3))
    sc_d = np.zeros((N, K))
    sc_vis = np.zeros((N, K), np.bool_)

    def call(k0, n_eval):
        return advance_world(
            w.veh, w.obs, w.n_obs, w.pos, w.vel, w.rot, w.omg, w.cstate,
            w.pair_a, w.pair_b, w.pair_bveh, w.pair_analytic, w.pair_dist, w.pair_normal,
            w.vp_ptr, w.vp_idx, w.vp_sign, w.env_kind, w.gravity, w.orbit_rate,
            float(scenario.dt), int(scenario.substeps), k0, n_eval, total, re, bool(scenario.stop_on_collision),
            r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
            acc, u_prev, sc_n, sc_d, sc_vis)

    coal_pairs = _CoalPairs(w) if w.coal_pairs.size else None
    stopped = False
    if coal_pairs is None:
        stopped = call(0, total + 1) < 0
    else:
        for k in range(total + 1):
            coal_pairs.update()
            if call(k, 1) < 0:
                stopped = True
                break
    n = int(r_count[0])
    t_end = float(r_t[n - 1]) if n else 0.0
    vm = vehicle_metrics(scenario, acc, w.pos, w.vel, w.rot, t_end)
    metrics = {
        "scenario": scenario.name,
        "duration_s": t_end,
        "dt_s": float(scenario.dt),
        "steps": int(round(t_end / scenario.dt)),
        "wall_time_s": time.perf_counter() - t_wall,
        "proximity": "closed-form" if coal_pairs is None else f"closed-form + coal ({len(coal_pairs.idx)} pairs)",
        "stopped_at_collision": stopped,
        "collided": any(v["collided"] for v in vm),
        "vehicles": vm,
    }
    return SimulationResult(
        scenario=scenario, t=r_t[:n].copy(), position=r_pos[:n], velocity=r_vel[:n], rotation=r_rot[:n],
        angular_velocity=r_omg[:n], clearance=r_clear[:n], controls=r_u[:n], force=r_force[:n],
        torque=r_torque[:n], avoidance_weight=r_weight[:n], lyapunov=r_lyap[:n], metrics=metrics)
