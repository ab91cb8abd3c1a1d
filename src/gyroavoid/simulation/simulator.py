"""Run a :class:`Scenario`: pack it, advance the compiled loop, collect the result.

The compiled loop (:func:`gyroavoid.simulation.kernel.advance_world`) runs the broad phase
and measures every pair of convex shapes itself (closed forms, and GJK/EPA for box–box,
convex hulls such as the hexagonal mirror segments, cylinders, ellipsoids …;
docs/distances.md), so a run with the built-in shapes is a single call. coal remains the
fallback for a pair the kernel cannot measure (a shape that is not convex): the loop then
stops before that period, coal measures exactly those pairs (:class:`_CoalPairs`), and the
loop resumes. A registered avoidance method (control/methods.py) is called the same way: the
loop stops before each period once its pairs are measured, :class:`_RegisteredMethods` computes
the method's force from them, and the loop resumes with it.

Vehicles are simulated in a canonical order (sorted by name) and reported in the order
the scenario lists them, so the listing order cannot change any number of the result.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from .._jit import compile_notice
from ..control.moving import AXIS_RELATIVE
from ..dynamics.actuators import MAX_ACTUATORS
from ..geometry.shapes import Shape
from .broadphase import BROAD_GRID
from .kernel import CS_METHOD, ST_COAL, ST_DONE, ST_GROW, ST_METHOD, ST_STOPPED, advance_world, new_accumulators
from .lidar import LidarFeed
from .metrics import fleet_metrics, vehicle_metrics
from .result import SimulationResult
from .spec import Scenario
from .world import CTRL_REGISTERED, World, pack_world

__all__ = ["simulate"]


class _CoalPairs:
    """coal signed-distance queries for the pairs listed by the kernel (about 3 µs each).

    One ``coal.ComputeDistance`` per pair of distinct shapes (coal geometries are in their
    own frames, so all vehicles with the same shape share one), one ``Transform3s`` per
    vehicle and obstacle, updated only for the vehicles involved in a period.
    """

    def __init__(self, world: World):
        import coal
        self.world = world
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        self._res = coal.DistanceResult()
        self._geom: dict[int, tuple[Shape, Any]] = {}   # id → (shape, its coal geometry)
        self._shape_id: list[int] = []
        for s in world.vehicle_shapes:
            self._shape_id.append(self._geometry_of(s))
        self._obs_id = [self._geometry_of(s) for s in world.obstacle_shapes]
        self._cd: dict[tuple[int, int], object] = {}
        self._tv = [coal.Transform3s() for _ in world.vehicle_shapes]
        self._to = []
        for j in range(world.n_obs):
            o = world.obs[j]
            self._to.append(coal.Transform3s(np.array(o["R"]), np.array(o["pos"])))
        self._req_fine = coal.DistanceRequest()
        self._req_fine.enable_signed_distance = True
        self._req_fine.gjk_tolerance = 1e-9
        self.queries = 0
        self.retries = 0

    def _geometry_of(self, shape) -> int:
        key = id(shape)
        for k, (s, g) in self._geom.items():
            if s == shape:
                return k
        self._geom[key] = (shape, shape.to_coal())
        return key

    def _distance(self, ka: int, kb: int):
        cd = self._cd.get((ka, kb))
        if cd is None:
            import coal
            cd = self._cd[(ka, kb)] = coal.ComputeDistance(self._geom[ka][1], self._geom[kb][1])
        return cd

    def _retry(self, cd, Ta, Tb, bound):
        """coal 3 sometimes fails on shapes a micrometre apart (touching hexagons): the distance
        comes back as −DBL_MAX with a NaN normal. Query again with a tighter GJK tolerance,
        then with B nudged by 0.1 µm; returns (distance, normal) or (0, NaN) if all fail."""
        import coal
        res = self._res
        self.retries += 1
        res.clear()
        d = cd(Ta, Tb, self._req_fine, res)
        n = np.array(res.normal, float)
        if np.isfinite(d) and d > -bound and np.all(np.isfinite(n)):
            return d, n
        t = np.array(Tb.getTranslation(), float)
        for nudge in ((1e-7, 0.0, 0.0), (0.0, 1e-7, 0.0), (0.0, 0.0, 1e-7)):
            res.clear()
            d = cd(Ta, coal.Transform3s(np.array(Tb.getRotation()), t + nudge), self._req_fine, res)
            n = np.array(res.normal, float)
            if np.isfinite(d) and d > -bound and np.all(np.isfinite(n)):
                return d, n
        return 0.0, np.full(3, np.nan)

    def update(self):
        w = self.world
        n_ob, n_vv = int(w.counts[1]), int(w.counts[2])
        if n_ob == 0 and n_vv == 0:
            return
        M = w.n_obs
        ob = w.coal_ob[:n_ob]
        vv = w.coal_vv[:n_vv]
        va = w.vv_a[vv]
        vb = w.vv_b[vv]
        involved = np.unique(np.concatenate([ob // max(M, 1), va, vb]))
        pos, rot = w.pos, w.rot
        for i in involved.tolist():
            T = self._tv[i]
            T.setRotation(rot[i])
            T.setTranslation(pos[i])
        req, res = self._req, self._res
        dist = np.empty(n_ob + n_vv)
        nrm = np.empty((n_ob + n_vv, 3))
        k = 0
        radii, obs = w.radii, w.obs
        for p in ob.tolist():
            i, j = divmod(p, M)
            cd = self._distance(self._shape_id[i], self._obs_id[j])
            res.clear()   # a DistanceResult keeps the smallest distance of every query since its last clear
            d = cd(self._tv[i], self._to[j], req, res)
            bound = radii[i] + obs[j]["bound_r"]
            if not d > -bound:
                d, nrm[k] = self._retry(cd, self._tv[i], self._to[j], bound)
            else:
                nrm[k] = res.normal
            dist[k] = d
            k += 1
        for a, b in zip(va.tolist(), vb.tolist()):
            cd = self._distance(self._shape_id[a], self._shape_id[b])
            res.clear()
            d = cd(self._tv[a], self._tv[b], req, res)
            bound = radii[a] + radii[b]
            if not d > -bound:   # no penetration can be deeper than the bounding spheres allow
                d, nrm[k] = self._retry(cd, self._tv[a], self._tv[b], bound)
            else:
                nrm[k] = res.normal
            dist[k] = d
            k += 1
        # coal's normal points from object 1 (the vehicle, side A) to object 2; normalise it
        nn = np.linalg.norm(nrm, axis=1)
        bad = ~(np.isfinite(nn) & (nn > 1e-12))
        if bad.any():
            # coincident centres of smooth shapes, or a failed query: use the line of centres
            side_a = np.concatenate([ob // max(M, 1), va])
            centre_b = np.concatenate([w.obs["pos"][ob % max(M, 1)], pos[vb]]) if n_ob else pos[vb]
            for k in np.flatnonzero(bad):
                c = centre_b[k] - pos[side_a[k]]
                cn = float(np.linalg.norm(c))
                nrm[k] = c / cn if cn > 1e-12 else (1.0, 0.0, 0.0)
                nn[k] = 1.0
        nrm /= nn[:, None]
        w.ob_dist[ob] = dist[:n_ob]
        w.ob_normal[ob] = nrm[:n_ob]
        w.vv_dist[vv] = dist[n_ob:]
        w.vv_normal[vv] = nrm[n_ob:]
        self.queries += n_ob + n_vv


class _RegisteredMethods:
    """The registered avoidance methods' forces, between two calls of the compiled loop.

    For each vehicle whose ``controller.type`` is a registered method: its static obstacles
    the loop measured for this period within the detection range (normals (K, 3) towards them,
    signed distances (K,) m), the method's ``force`` called on them, and its force and weight
    written into ``cstate[i, CS_METHOD:CS_METHOD + 4]``, where the loop reads them.
    """

    def __init__(self, scenario: Scenario, world: World):
        from ..control.methods import method
        self.world = world
        self.rows = [(i, method(v.controller.type), v.controller) for i, v in enumerate(scenario.vehicles)
                     if world.veh[i]["controller"] == CTRL_REGISTERED]
        self.calls = 0

    def update(self, t: float) -> None:
        w = self.world
        M = w.n_obs
        for i, m, cfg in self.rows:
            assert m.force is not None   # a registered method has one (register_method checks)
            sl = slice(i * M, (i + 1) * M)
            d = w.ob_dist[sl]
            seen = (w.ob_meas[sl] != 0) & (d < cfg.detection_range)
            out = m.force(cfg.gains, t, w.pos[i].copy(), w.vel[i].copy(), w.rot[i].copy(),
                          w.ob_normal[sl][seen].copy(), d[seen].copy())
            try:
                f, weight = out
                f = np.asarray(f, dtype=float).reshape(3)
                weight = float(weight)
            except (TypeError, ValueError):
                raise ValueError(f"controller.type {m.name!r}: force must return (f, weight), f 3 numbers, "
                                 f"got {out!r}") from None
            if not (np.isfinite(f).all() and 0.0 <= weight <= 1.0):
                raise ValueError(f"controller.type {m.name!r}: force returned f = {f.tolist()}, weight = {weight!r} "
                                 f"at t = {t:g} s (f must be finite, weight in [0, 1])")
            w.cstate[i, CS_METHOD:CS_METHOD + 3] = f
            w.cstate[i, CS_METHOD + 3] = weight
            self.calls += 1


def _canonical(scenario: Scenario) -> tuple[Scenario, np.ndarray]:
    """The scenario with its vehicles sorted by name, and the permutation (sorted → listed)."""
    names = [v.name for v in scenario.vehicles]
    order = np.array(sorted(range(len(names)), key=lambda i: names[i]), dtype=np.int64)
    if np.array_equal(order, np.arange(len(names))):
        return scenario, order
    return dataclasses.replace(scenario, vehicles=tuple(scenario.vehicles[i] for i in order)), order


def _first_non_finite(n, r_t, recorded, final, names, dt, maybe_infinite=()):
    """(samples to keep, None) when every recorded state is finite; else (the samples before the
    first non-finite one, {"vehicle", "time_s", "samples_kept"}). ``recorded``: (T, N, ...) arrays
    that must be finite; ``maybe_infinite``: arrays that may hold ±inf (clearance with nothing
    measured) but not NaN; ``final``: the (N, ...) final state."""
    bad = np.zeros((n, len(names)), bool)
    for a in recorded:
        bad |= ~np.isfinite(a[:n].reshape(n, len(names), -1)).all(axis=2)
    for a in maybe_infinite:
        bad |= np.isnan(a[:n].reshape(n, len(names), -1)).any(axis=2)
    rows = np.flatnonzero(bad.any(axis=1))
    if rows.size:
        b = int(rows[0])
        i = int(np.flatnonzero(bad[b])[0])
        return b, {"vehicle": names[i], "time_s": float(r_t[b]), "samples_kept": b}
    fin = np.ones(len(names), bool)
    for a in final:
        fin &= np.isfinite(a.reshape(len(names), -1)).all(axis=1)
    if not fin.all():
        i = int(np.flatnonzero(~fin)[0])
        t = float(r_t[n - 1]) + dt if n else 0.0
        return n, {"vehicle": names[i], "time_s": t, "samples_kept": n}
    return n, None


def simulate(scenario: Scenario, *, broad_phase: int = BROAD_GRID, moving_axis: int = AXIS_RELATIVE) -> SimulationResult:
    """Simulate ``scenario`` and return its time series and metrics.

    ``broad_phase``: :data:`~gyroavoid.simulation.broadphase.BROAD_GRID` (default) or
    ``BROAD_ALL`` (test every vehicle pair; same result, O(N²)); ``moving_axis``: the
    rotation axis of the gyroscopic term for other vehicles (:mod:`gyroavoid.control.moving`).
    """
    t_wall = time.perf_counter()
    listed = scenario
    scenario, order = _canonical(scenario)
    w = pack_world(scenario, broad=broad_phase, axis=moving_axis)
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
    r_phase = np.zeros((T, N), np.int8)
    acc = new_accumulators(N)
    u_prev = np.zeros((N, MAX_ACTUATORS))

    def call(k0, n_eval, ready):
        return advance_world(
            w.veh, w.obs, w.n_obs, w.verts, w.pos, w.vel, w.rot, w.omg, w.cstate, w.radii, float(w.margin), w.broad, w.axis,
            w.ob_analytic, w.ob_dist, w.ob_normal, w.ob_meas,
            w.vv_a, w.vv_b, w.vv_flag, w.vv_dist, w.vv_normal, w.vv_ptr, w.vv_idx, w.vv_sign,
            w.adj_ptr, w.adj_idx, w.adj_n, w.adj_inner, w.coal_ob, w.coal_vv, w.counts, w.phase,
            w.env_kind, w.gravity, w.orbit_rate,
            float(scenario.dt), int(scenario.substeps), k0, n_eval, total, re, bool(scenario.stop_on_collision),
            ready, r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
            r_phase, acc, u_prev, w.sense_mem)

    coal_pairs = _CoalPairs(w) if w.needs_coal else None
    registered = _RegisteredMethods(scenario, w) if (w.veh["controller"] == CTRL_REGISTERED).any() else None
    # lidar vehicles: Python scans and groups their points before every period (one period a call)
    feed = LidarFeed(scenario, w) if any(v.lidar is not None for v in scenario.vehicles) else None
    stopped = False
    k, ready, calls = 0, False, 0
    while k <= total:
        if feed is not None:
            feed.before(k)
        with compile_notice():
            k, status = call(k, 1 if feed is not None else total + 1 - k, ready)
        calls += 1
        ready = False
        if status == ST_COAL:
            assert coal_pairs is not None   # the kernel asks for coal only when the world needs it
            coal_pairs.update()
            if registered is not None:
                registered.update(k * float(scenario.dt))
            ready = True
        elif status == ST_METHOD:
            assert registered is not None   # the kernel asks only when a vehicle runs a registered method
            registered.update(k * float(scenario.dt))
            ready = True
        elif status == ST_GROW:
            w.grow(int(w.counts[3]))
        elif status == ST_STOPPED:
            stopped = True
            break
        elif status != ST_DONE:  # pragma: no cover
            raise RuntimeError(f"advance_world: unknown status {status}")
    n = int(r_count[0])
    n, diverged = _first_non_finite(n, r_t, (r_pos, r_vel, r_rot, r_omg, r_u, r_force, r_torque, r_weight),
                                    (w.pos, w.vel, w.rot, w.omg), [v.name for v in scenario.vehicles],
                                    float(scenario.dt), maybe_infinite=(r_clear, r_lyap))
    t_end = float(r_t[n - 1]) if n else 0.0
    # back to the listed order
    inv = np.empty_like(order)
    inv[order] = np.arange(N)
    acc = acc[inv]
    if diverged is None:
        fpos, fvel, frot = w.pos[inv], w.vel[inv], w.rot[inv]
    else:   # the last finite sample stands for the final state
        k = max(n - 1, 0)
        fpos, fvel, frot = r_pos[k][inv], r_vel[k][inv], r_rot[k][inv]
        if n == 0:
            fpos = np.array([v.position for v in listed.vehicles], float)
            fvel = np.array([v.velocity for v in listed.vehicles], float)
            frot = np.array([v.attitude for v in listed.vehicles], float)
    vm = vehicle_metrics(listed, acc, fpos, fvel, frot, t_end, latching=w.latching is not None)
    if coal_pairs is None:
        prox = "compiled"
    else:
        prox = f"compiled + coal ({coal_pairs.queries} queries" + (
            f", {coal_pairs.retries} retried)" if coal_pairs.retries else ")")
    metrics = {
        "scenario": listed.name,
        "duration_s": t_end,
        "dt_s": float(scenario.dt),
        "steps": int(round(t_end / scenario.dt)),
        "wall_time_s": time.perf_counter() - t_wall,
        "proximity": prox,
        "stopped_at_collision": stopped,
        "collided": any(v["collided"] for v in vm),
        "vehicles": vm,
    }
    if diverged is not None:
        metrics["diverged"] = diverged
    if registered is not None:
        metrics["registered_method_calls"] = registered.calls   # the Python calls of its force, one per period
    if N > 1 or w.latching is not None:
        metrics["fleet"] = fleet_metrics(vm, w, latching=w.latching, kernel_calls=calls)
    sel = (slice(None, n), inv)
    return SimulationResult(
        scenario=listed, t=r_t[:n].copy(), position=r_pos[sel], velocity=r_vel[sel], rotation=r_rot[sel],
        angular_velocity=r_omg[sel], clearance=r_clear[sel], controls=r_u[sel], force=r_force[sel],
        torque=r_torque[sel], avoidance_weight=r_weight[sel], lyapunov=r_lyap[sel], metrics=metrics,
        latch_phase=r_phase[sel] if w.latching is not None else None)
