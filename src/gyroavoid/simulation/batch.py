"""Many independent single-vehicle scenarios advanced together, in parallel (Monte Carlo).

Each scenario is packed exactly as :func:`~gyroavoid.simulation.simulate` packs it, the packed
arrays are concatenated, and one compiled ``prange`` loop advances every world with the same
:func:`~gyroavoid.simulation.kernel.advance_world` the single-run path uses: there is no
second implementation of any law, and the batch gives the single-run trajectories
(``tests/test_batch.py`` checks them to 1e-9). Python overhead is paid once per batch, not per
vehicle-step.

Limits, by design: one vehicle per scenario (fleets interact and use :func:`simulate`), every
proximity pair measured in the kernel (any pair of the built-in convex shapes: closed form or
GJK/EPA; coal is not called from parallel code), no lidar (its scans run in Python each period,
simulation/lidar.py), and one ``dt``, ``duration`` and ``substeps`` for the whole batch. Recordings are decimated
(``record_every``) and stored as float32 for the fields asked for, so 10,000 vehicles at
100 Hz fit in memory.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._jit import compile_notice, jit_parallel, prange, records
from ..control.moving import AXIS_RELATIVE
from ..dynamics.actuators import MAX_ACTUATORS
from .broadphase import BROAD_GRID
from .kernel import ST_DONE, advance_world, new_accumulators
from .metrics import vehicle_metrics
from .sensing import MEM_SIZE
from .spec import Scenario
from .world import (
    CSTATE_SIZE,
    OBSTACLE_DTYPE,
    VEHICLE_DTYPE,
    _pack_latching,
    _pack_vehicle,
    analytic_flags,
    broad_phase_margin,
    environment_arrays,
    pack_obstacles,
    vertex_table,
)

__all__ = ["BatchResult", "simulate_batch", "RECORD_FIELDS"]

RECORD_FIELDS = ("position", "velocity", "rotation", "angular_velocity", "clearance", "controls",
                 "force", "torque", "avoidance_weight", "lyapunov")
_DEFAULT_FIELDS = ("position", "velocity", "rotation", "clearance", "controls", "avoidance_weight")

# families of per-world array lengths (columns of the offset table)
_F_VEH, _F_OBS, _F_OB, _F_VV, _F_PTR, _F_VVIDX, _F_CNT, _F_ADJ = range(8)


@dataclass(eq=False)
class BatchResult:
    """W worlds of one vehicle each: recordings (W, T, …) float32 and per-world metrics."""

    scenarios: list
    t: np.ndarray                      # (T,) s
    records: dict                      # field → (W, T, N=1, …) arrays, see RECORD_FIELDS
    metrics: list = field(default_factory=list)   # one vehicle-metrics dict per world
    wall_time_s: float = 0.0          # packing, compiled loop and metrics
    kernel_time_s: float = 0.0        # the compiled loop alone
    vehicle_steps: int = 0

    def __getattr__(self, name):
        rec = self.__dict__.get("records", {})
        if name in rec:
            return rec[name]
        raise AttributeError(name)


def _world_loop(off, veh, obs, n_obs, verts, pos, vel, rot, omg, cstate, radii, margin, broad, axis,
                ob_analytic, ob_dist, ob_normal, ob_meas, vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx,
                vv_sign, adj_ptr, adj_idx, adj_n, adj_inner, coal_ob, coal_vv, counts, phase,
                env_kind, gravity, orbit_rate, dt, substeps, total, rec_every,
                r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
                r_phase, acc, u_prev, sense_mem, status):
    """Advance every world w (rows off[w] … off[w + 1] of each array family) to the end.
    ``verts``: one vertex table shared by every world (the hulls' prm hold global rows)."""
    W = off.shape[0] - 1
    for w in prange(W):
        a = off[w]
        b = off[w + 1]
        v0, v1 = a[_F_VEH], b[_F_VEH]
        k, st = advance_world(
            veh[v0:v1], obs[a[_F_OBS]:b[_F_OBS]], n_obs[w], verts, pos[v0:v1], vel[v0:v1], rot[v0:v1], omg[v0:v1],
            cstate[v0:v1], radii[v0:v1], margin[w], broad[w], axis[w],
            ob_analytic[a[_F_OB]:b[_F_OB]], ob_dist[a[_F_OB]:b[_F_OB]], ob_normal[a[_F_OB]:b[_F_OB]],
            ob_meas[a[_F_OB]:b[_F_OB]],
            vv_a[a[_F_VV]:b[_F_VV]], vv_b[a[_F_VV]:b[_F_VV]], vv_flag[a[_F_VV]:b[_F_VV]],
            vv_dist[a[_F_VV]:b[_F_VV]], vv_normal[a[_F_VV]:b[_F_VV]], vv_ptr[a[_F_PTR]:b[_F_PTR]],
            vv_idx[a[_F_VVIDX]:b[_F_VVIDX]], vv_sign[a[_F_VVIDX]:b[_F_VVIDX]],
            adj_ptr[a[_F_PTR]:b[_F_PTR]], adj_idx[a[_F_ADJ]:b[_F_ADJ]], adj_n[a[_F_ADJ]:b[_F_ADJ]],
            adj_inner[a[_F_ADJ]:b[_F_ADJ]], coal_ob[a[_F_OB]:b[_F_OB]], coal_vv[a[_F_VV]:b[_F_VV]],
            counts[a[_F_CNT]:b[_F_CNT]], phase[v0:v1],
            env_kind[w], gravity[w], orbit_rate[w], dt, substeps, 0, total + 1, total, rec_every, False, False,
            r_count[w:w + 1], r_t[w], r_pos[w], r_vel[w], r_rot[w], r_omg[w], r_clear[w], r_u[w], r_force[w],
            r_torque[w], r_weight[w], r_lyap[w], r_phase[w], acc[v0:v1], u_prev[v0:v1],
            sense_mem[a[_F_OB]:b[_F_OB]])
        status[w] = st


_world_loop_parallel = jit_parallel(_world_loop)


def _pack_batch(scenarios: list[Scenario]) -> dict:
    """The arrays of :func:`~gyroavoid.simulation.world.pack_world` for W one-vehicle scenarios,
    concatenated (the per-world offsets in ``off``), built in place: the same record packers
    (``_pack_vehicle``, ``pack_obstacles``), none of the fleet bookkeeping a lone vehicle
    does not use (its vehicle-pair arrays have room for one pair and are never touched)."""
    W = len(scenarios)
    M = np.array([len(sc.obstacles) for sc in scenarios], np.int64)
    Mo = np.maximum(M, 1)                      # obstacle records: a dummy row when M = 0
    sizes = np.zeros((W, 8), np.int64)
    sizes[:, _F_VEH] = 1
    sizes[:, _F_OBS] = Mo
    sizes[:, _F_OB] = M
    sizes[:, _F_VV] = 1
    sizes[:, _F_PTR] = 2
    sizes[:, _F_VVIDX] = 2
    sizes[:, _F_CNT] = 4
    sizes[:, _F_ADJ] = 0
    off = np.zeros((W + 1, 8), np.int64)
    off[1:] = np.cumsum(sizes, axis=0)
    nob = int(off[W, _F_OB])
    veh = np.zeros(W, VEHICLE_DTYPE)
    obs = np.zeros(int(off[W, _F_OBS]), OBSTACLE_DTYPE)
    ob_analytic = np.zeros(nob, np.int64)
    env_kind = np.zeros(W, np.int64)
    gravity = np.zeros((W, 3))
    orbit_rate = np.zeros(W)
    margin = np.zeros(W)
    for k, sc in enumerate(scenarios):
        spec = sc.vehicles[0]
        rec = veh[k]
        _pack_vehicle(rec, spec, sc.dt, 0)
        _pack_latching(rec, getattr(sc, "latching", None))
        rec["stage_pos"] = spec.goal.position          # a lone vehicle's staging point is its slot
        pack_obstacles(obs[off[k, _F_OBS]:], sc.obstacles)
        flags = analytic_flags(sc.vehicles, sc.obstacles)
        if (flags == 0).any():
            raise ValueError(f"scenarios[{k}]: a pair needs coal (a shape that is not convex); "
                             "use simulate() for it")
        ob_analytic[off[k, _F_OB]:off[k + 1, _F_OB]] = flags
        env_kind[k], gravity[k], orbit_rate[k] = environment_arrays(sc.environment)
        margin[k] = broad_phase_margin(sc.vehicles)
    vs = [sc.vehicles[0] for sc in scenarios]
    shapes, prms = [], []
    for k, sc in enumerate(scenarios):
        shapes.append(vs[k].shape)
        prms.append(veh["shape_prm"][k])
        for j, o in enumerate(sc.obstacles):
            shapes.append(o.shape)
            prms.append(obs["prm"][off[k, _F_OBS] + j])
    verts = vertex_table(shapes, prms)
    return {
        "off": off, "veh": records(veh), "obs": records(obs), "n_obs": M, "verts": verts,
        "pos": np.array([v.position for v in vs], float).reshape(W, 3),
        "vel": np.array([v.velocity for v in vs], float).reshape(W, 3),
        "rot": np.array([v.attitude for v in vs], float).reshape(W, 3, 3),
        "omg": np.array([v.angular_velocity for v in vs], float).reshape(W, 3),
        "cstate": np.zeros((W, CSTATE_SIZE)),
        "radii": np.array([v.shape.bounding_radius for v in vs], float),
        "margin": margin, "broad": np.full(W, BROAD_GRID, np.int64), "axis": np.full(W, AXIS_RELATIVE, np.int64),
        "ob_analytic": ob_analytic, "ob_dist": np.zeros(nob), "ob_normal": np.zeros((nob, 3)),
        "ob_meas": np.zeros(nob, np.int64), "vv_a": np.zeros(W, np.int64), "vv_b": np.zeros(W, np.int64),
        "vv_flag": np.zeros(W, np.int64), "vv_dist": np.zeros(W), "vv_normal": np.zeros((W, 3)),
        "vv_ptr": np.zeros(2 * W, np.int64), "vv_idx": np.zeros(2 * W, np.int64), "vv_sign": np.zeros(2 * W),
        "adj_ptr": np.zeros(2 * W, np.int64), "adj_idx": np.zeros(0, np.int64), "adj_n": np.zeros((0, 3)),
        "adj_inner": np.zeros(0, np.int64), "coal_ob": np.zeros(nob, np.int64), "coal_vv": np.zeros(W, np.int64),
        "counts": np.zeros(4 * W, np.int64), "phase": np.zeros(W, np.int64),
        "env_kind": env_kind, "gravity": gravity, "orbit_rate": orbit_rate,
        "sense_mem": np.zeros((nob, MEM_SIZE)),
    }


def simulate_batch(scenarios: list[Scenario], *, record_every: int | None = None,
                   record: tuple[str, ...] = _DEFAULT_FIELDS, dtype=np.float32) -> BatchResult:
    """Simulate independent single-vehicle scenarios together on every core.

    record_every: controller periods between samples (default: the first scenario's);
    record: the fields to keep (RECORD_FIELDS), as (W, T, …) arrays of ``dtype`` (float32 by
    default: half the memory; float64 gives the single-run recordings bit for bit). Raises
    ValueError for a batch outside the limits in the module docstring.
    """
    t0 = time.perf_counter()
    if not scenarios:
        raise ValueError("simulate_batch: no scenarios")
    unknown = set(record) - set(RECORD_FIELDS)
    if unknown:
        raise ValueError(f"record: unknown fields {sorted(unknown)}; known: {', '.join(RECORD_FIELDS)}")
    s0 = scenarios[0]
    for k, sc in enumerate(scenarios):
        if len(sc.vehicles) != 1:
            raise ValueError(f"scenarios[{k}]: a batch holds one vehicle per scenario, got {len(sc.vehicles)}")
        if sc.vehicles[0].lidar is not None:
            raise ValueError(f"scenarios[{k}]: a lidar vehicle is flown by simulate(), not simulate_batch() "
                             "(its points are scanned and grouped in Python every period)")
        if (sc.dt, sc.n_steps, sc.substeps) != (s0.dt, s0.n_steps, s0.substeps):
            raise ValueError(f"scenarios[{k}]: dt, duration and substeps must match scenarios[0]")
    W = len(scenarios)
    total = s0.n_steps
    re = int(record_every or s0.record_every)
    T = total // re + 2
    packed = _pack_batch(scenarios)
    off = packed.pop("off")
    n_act = int(packed["veh"]["n_act"].max())

    def buf(name, *shape):
        if name not in record:
            return np.zeros((W, T, 0) + shape[1:], dtype)
        return np.zeros((W, T) + shape, dtype)

    r_pos = buf("position", 1, 3)
    r_vel = buf("velocity", 1, 3)
    r_rot = buf("rotation", 1, 3, 3)
    r_omg = buf("angular_velocity", 1, 3)
    r_clear = buf("clearance", 1)
    r_u = buf("controls", 1, n_act)
    r_force = buf("force", 1, 3)
    r_torque = buf("torque", 1, 3)
    r_weight = buf("avoidance_weight", 1)
    r_lyap = buf("lyapunov", 1)
    r_phase = np.zeros((W, T, 0), np.int8)
    r_count = np.zeros(W, np.int64)
    r_t = np.zeros((W, T))
    acc = new_accumulators(W)
    u_prev = np.zeros((W, MAX_ACTUATORS))
    status = np.zeros(W, np.int64)
    P = packed
    pos, vel, rot, omg = P["pos"], P["vel"], P["rot"], P["omg"]
    args = (
        off, P["veh"], P["obs"], P["n_obs"], P["verts"], pos, vel, rot, omg, P["cstate"], P["radii"], P["margin"],
        P["broad"], P["axis"], P["ob_analytic"], P["ob_dist"], P["ob_normal"], P["ob_meas"], P["vv_a"], P["vv_b"],
        P["vv_flag"], P["vv_dist"], P["vv_normal"], P["vv_ptr"], P["vv_idx"], P["vv_sign"],
        P["adj_ptr"], P["adj_idx"], P["adj_n"], P["adj_inner"], P["coal_ob"], P["coal_vv"],
        P["counts"], P["phase"], P["env_kind"], P["gravity"], P["orbit_rate"],
        float(s0.dt), int(s0.substeps), total, re,
        r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap, r_phase,
        acc, u_prev, P["sense_mem"], status)
    t_kernel = time.perf_counter()
    with compile_notice():
        _world_loop_parallel(*args)
    t_kernel = time.perf_counter() - t_kernel
    if np.any(status != ST_DONE):
        raise RuntimeError("simulate_batch: a world stopped early (coal pairs or pair capacity): "
                           f"worlds {np.flatnonzero(status != ST_DONE)[:5].tolist()}")
    n = int(r_count[0])
    t_end = float(r_t[0, n - 1])
    metrics = [vehicle_metrics(sc, acc[k:k + 1], pos[k:k + 1], vel[k:k + 1], rot[k:k + 1], t_end)[0]
               for k, sc in enumerate(scenarios)]
    records = {"position": r_pos, "velocity": r_vel, "rotation": r_rot, "angular_velocity": r_omg,
               "clearance": r_clear, "controls": r_u, "force": r_force, "torque": r_torque,
               "avoidance_weight": r_weight, "lyapunov": r_lyap}
    records = {k: v[:, :n] for k, v in records.items() if k in record}
    return BatchResult(scenarios=list(scenarios), t=r_t[0, :n].copy(), records=records, metrics=metrics,
                       wall_time_s=time.perf_counter() - t0, kernel_time_s=t_kernel,
                       vehicle_steps=W * total)
