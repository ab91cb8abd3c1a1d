"""A simulated scanning range sensor (lidar pattern or depth camera) for the embeddable controller.

:class:`Lidar` casts a fixed pattern of rays from the vehicle against the true scene and returns
the hit points, which :meth:`AvoidanceController.update_points` groups into obstacles
(geometry/point_cloud.py). Rays: ``rays_h`` × ``rays_v`` directions spread evenly over a
horizontal field of view ``fov_h_deg`` (360: a full turn, no ray repeated) and a vertical one
``fov_v_deg`` about the body axis ``axis`` (body x by default, the heading), with body z up;
``range`` m; range noise ``noise_std`` m along each ray (Gaussian, seeded; a hit is kept only
if its noisy range is in (0, range)). The angular resolution is fov / rays, so on a surface at
distance r the point spacing is about r · fov / rays (rad).

Ray casts are closed forms in each shape's frame, vectorised over rays: sphere and ellipsoid
(quadratic), box (slabs), cylinder (side quadratic and caps), capsule (side and two spheres),
convex hull (its facets' half-spaces, scipy). This runs in Python with numpy, once per sensor
period (about a millisecond for a thousand rays and a few obstacles, ``python -m benchmarks
lidar``); it is not part of the compiled loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Shape, Sphere

__all__ = ["Lidar", "ray_cast", "fly_with_lidar"]


def _quadratic_hit(o, d, a_scale=None):
    """Smallest t ≥ 0 with |o + t d|² = 1 (unit sphere), per ray; inf where none. o, d (K, 3)."""
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - 1.0
    disc = b * b - 4.0 * a * c
    t = np.full(o.shape[0], np.inf)
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    t1 = (-b - sq) / (2.0 * a)
    t2 = (-b + sq) / (2.0 * a)
    first = np.where(t1 >= 0.0, t1, np.where(t2 >= 0.0, t2, np.inf))
    t[ok] = first[ok]
    return t


def _slabs(o, d, lo, hi):
    """Entry t of rays into the axis-aligned box [lo, hi] (exit if the origin is inside), inf if missed."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (lo - o) * inv
        t1 = (hi - o) * inv
    tmin = np.nanmax(np.minimum(t0, t1), axis=1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=1)
    hit = (tmax >= np.maximum(tmin, 0.0))
    return np.where(hit, np.where(tmin >= 0.0, tmin, tmax), np.inf)


def _cylinder_side(o, d, r, hl):
    """Hit t on the side x² + y² = r², |z| ≤ hl; inf where none."""
    o2 = o[:, :2] / r
    d2 = d[:, :2] / r
    a = np.einsum("ij,ij->i", d2, d2)
    b = 2.0 * np.einsum("ij,ij->i", o2, d2)
    c = np.einsum("ij,ij->i", o2, o2) - 1.0
    disc = b * b - 4.0 * a * c
    t = np.full(o.shape[0], np.inf)
    ok = (disc >= 0.0) & (a > 1e-300)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    for tt in ((-b - sq) / np.where(ok, 2.0 * a, 1.0), (-b + sq) / np.where(ok, 2.0 * a, 1.0)):
        z = o[:, 2] + tt * d[:, 2]
        good = ok & (tt >= 0.0) & (np.abs(z) <= hl) & (tt < t)
        t[good] = tt[good]
    return t


def _caps(o, d, r, hl):
    """Hit t on the discs z = ±hl, x² + y² ≤ r²."""
    t = np.full(o.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for zc in (-hl, hl):
            tt = (zc - o[:, 2]) / d[:, 2]
            p = o[:, :2] + tt[:, None] * d[:, :2]
            good = np.isfinite(tt) & (tt >= 0.0) & (np.einsum("ij,ij->i", p, p) <= r * r) & (tt < t)
            t[good] = tt[good]
    return t


_HULL_EQ: dict = {}


def _local_cast(shape: Shape, o, d):
    """Ray parameter t (K,) of the first hit of rays o + t d (local frame, |d| = 1); inf where none."""
    if isinstance(shape, Sphere):
        return _quadratic_hit(o / shape.radius, d / shape.radius)
    if isinstance(shape, Ellipsoid):
        r = np.asarray(shape.radii)
        return _quadratic_hit(o / r, d / r)
    if isinstance(shape, Box):
        h = 0.5 * np.asarray(shape.size)
        return _slabs(o, d, -h, h)
    if isinstance(shape, Cylinder):
        hl = 0.5 * shape.length
        return np.minimum(_cylinder_side(o, d, shape.radius, hl), _caps(o, d, shape.radius, hl))
    if isinstance(shape, Capsule):
        hl = 0.5 * shape.length
        t = _cylinder_side(o, d, shape.radius, hl)
        for zc in (-hl, hl):
            c = np.array([0.0, 0.0, zc])
            t = np.minimum(t, _quadratic_hit((o - c) / shape.radius, d / shape.radius))
        return t
    if isinstance(shape, ConvexHull):
        key = hash(shape)
        eq = _HULL_EQ.get(key)
        if eq is None:
            from scipy.spatial import ConvexHull as _Hull
            eq = _Hull(np.asarray(shape.points)).equations
            _HULL_EQ[key] = eq
        nrm, off = eq[:, :3], eq[:, 3]     # n·x + off ≤ 0 inside
        num = -(o @ nrm.T + off)           # (K, F): n·(o + t d) + off = 0 → t = num / den
        den = d @ nrm.T
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = num / den
        enter = np.where(den < 0.0, tt, -np.inf).max(axis=1)
        leave = np.where(den > 0.0, tt, np.inf).min(axis=1)
        parallel_out = ((den == 0.0) & (num < 0.0)).any(axis=1)
        hit = (leave >= np.maximum(enter, 0.0)) & ~parallel_out
        return np.where(hit, np.where(enter >= 0.0, enter, leave), np.inf)
    raise TypeError(f"ray_cast: no ray cast for shape {type(shape).__name__}")


def ray_cast(origin, directions, obstacles) -> np.ndarray:
    """Range (K,) m to the first obstacle along each ray origin + t directions[k] (unit (K, 3),
    world); inf where no obstacle is hit. ``obstacles``: (shape, position (3,), rotation (3, 3)) triples."""
    o = np.asarray(origin, float).reshape(3)
    dirs = np.asarray(directions, float).reshape(-1, 3)
    t = np.full(dirs.shape[0], np.inf)
    for shape, pos, R in obstacles:
        R = np.asarray(R, float)
        ol = np.broadcast_to((o - np.asarray(pos, float)) @ R, dirs.shape)
        dl = dirs @ R
        t = np.minimum(t, _local_cast(shape, np.ascontiguousarray(ol), dl))
    return t


@dataclass(frozen=True)
class Lidar:
    """A scan pattern and its noise (see the module docstring). Angles in degrees, lengths in m."""

    rays_h: int = 90
    rays_v: int = 16
    fov_h_deg: float = 360.0
    fov_v_deg: float = 60.0
    range: float = 5.0
    noise_std: float = 0.0
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False, compare=False)   # the noise stream (from seed)

    def __post_init__(self):
        for name in ("rays_h", "rays_v"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {v!r}")
        for name, lo, hi in (("fov_h_deg", 0.0, 360.0), ("fov_v_deg", 0.0, 180.0)):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name}: must be in ({lo:g}, {hi:g}], got {v!r}")
        if not (math.isfinite(self.range) and self.range > 0):
            raise ValueError(f"range: must be a finite number > 0, got {self.range!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"noise_std: must be a finite number >= 0, got {self.noise_std!r}")
        a = np.asarray(self.axis, float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a[:2]) < 1e-9:
            raise ValueError(f"axis: must be 3 finite numbers, not vertical, got {self.axis!r}")
        object.__setattr__(self, "_rng", np.random.default_rng(self.seed))

    @property
    def resolution_rad(self) -> float:
        """The coarser of the two angular spacings, rad."""
        h = math.radians(self.fov_h_deg) / (self.rays_h if self.fov_h_deg >= 360.0 else max(self.rays_h - 1, 1))
        v = math.radians(self.fov_v_deg) / max(self.rays_v - 1, 1)
        return max(h, v)

    def directions(self) -> np.ndarray:
        """Unit ray directions (rays_h rays_v, 3), body frame."""
        fh, fv = math.radians(self.fov_h_deg), math.radians(self.fov_v_deg)
        if self.fov_h_deg >= 360.0:
            az = np.arange(self.rays_h) * (fh / self.rays_h) - math.pi
        else:
            az = np.linspace(-0.5 * fh, 0.5 * fh, self.rays_h)
        el = np.linspace(-0.5 * fv, 0.5 * fv, self.rays_v) if self.rays_v > 1 else np.zeros(1)
        A, E = np.meshgrid(az, el, indexing="ij")
        local = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1).reshape(-1, 3)
        ax = np.asarray(self.axis, float)
        yaw = math.atan2(ax[1], ax[0])
        pitch = math.atan2(ax[2], math.hypot(ax[0], ax[1]))
        cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
        Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        Ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
        return local @ (Rz @ Ry).T

    def scan(self, position, rotation, obstacles, frame: str = "body") -> np.ndarray:
        """Hit points (P, 3) m of one scan from pose (position (3,), rotation (3, 3) body → world)
        against ``obstacles`` ((shape, position, rotation) triples or ObstacleSpecs), in the
        body (default) or world frame."""
        x = np.asarray(position, float).reshape(3)
        R = np.asarray(rotation, float).reshape(3, 3)
        obs = [(o.shape, o.position, o.attitude) if hasattr(o, "shape") else o for o in obstacles]
        body = self.directions()
        t = ray_cast(x, body @ R.T, obs)
        if self.noise_std > 0.0:
            t = t + self._rng.normal(0.0, self.noise_std, t.shape)
        keep = np.isfinite(t) & (t > 0.0) & (t < self.range)
        pts = body[keep] * t[keep, None]
        return pts if frame == "body" else pts @ R.T + x


def _blend(t_rel, base_old, n_old, x_old, base_new, n_new, x_new, x, out_d, out_n, out_m, far, match_dot=0.8):
    """What the controller is told between scans when ``smooth``: the previous scan's groups
    blended into the latest scan's over one scan interval, s = S(t_rel) (quintic smoothstep, C²).

    Each new group is matched to the old group with the closest normal (nᵀn_old > match_dot):
    d = (1 − s) d_old + s d_new, n ∝ (1 − s) n_old + s n_new, each d carried by the motion from
    its own scan (d − nᵀ(x − x_scan)). A new group without a match comes in from ``far`` (the
    detection range, where its weight is zero): d = (1 − s) max(far, d_new) + s d_new; an old one
    left unmatched goes out to it: d = (1 − s) d_old + s max(far, d_old). (Fading in as d_new / s
    instead swept d through the detection range at 15 m/s on Fig. 4 and saturated the rotors.)
    At a scan the inputs are
    those the previous interval ended on, with equal first and second time derivatives (S' = S''
    = 0 at both ends): what the controller knows is C² in time, one scan late. Returns the count.
    """
    from ..control.activation import smoothstep5
    sgm = float(smoothstep5(min(max(t_rel, 0.0), 1.0)))
    d_old = base_old - n_old @ (x - x_old)
    d_new = base_new - n_new @ (x - x_new)
    used = np.zeros(len(d_old), bool)
    k = 0
    for g in range(len(d_new)):
        dots = n_old @ n_new[g] if len(d_old) else np.zeros(0)
        m = int(np.argmax(dots)) if len(dots) else -1
        if m >= 0 and dots[m] > match_dot and not used[m]:
            used[m] = True
            n = (1.0 - sgm) * n_old[m] + sgm * n_new[g]
            out_d[k] = (1.0 - sgm) * d_old[m] + sgm * d_new[g]
            out_n[k] = n / np.linalg.norm(n)
        else:
            out_d[k] = (1.0 - sgm) * max(far, d_new[g]) + sgm * d_new[g]
            out_n[k] = n_new[g]
        k += 1
    for m in np.flatnonzero(~used):
        if k >= len(out_d):
            break
        out_d[k] = (1.0 - sgm) * d_old[m] + sgm * max(far, d_old[m])
        out_n[k] = n_old[m]
        k += 1
    out_m[:] = 0
    out_m[:k] = 1
    return k


def fly_with_lidar(scenario, lidar: Lidar, rate_hz: float = 20.0, link: float | None = None,
                   softness: float | None = None, smooth: bool = True) -> dict:
    """Fly the scenario's single vehicle on lidar points only (issue 18), with the compiled period.

    Every 1/rate_hz s the lidar scans the true scene; the points are grouped into obstacles
    (geometry/point_cloud.py; ``link`` default 2.5 ×, ``softness`` 0.5 × the point spacing at
    the detection range, resolution_rad · R); between scans each group's distance is carried
    by the vehicle's motion, d − nᵀ(x − x_scan) (as simulation/sensing.py does). The controller
    period is :func:`~gyroavoid.simulation.stepping.period_world` — the simulator's laws — fed
    these groups instead of the true pairs; the true clearance is measured every period
    (:func:`~gyroavoid.simulation.stepping.measure_world`). ``smooth``: blend each scan's
    groups into the next over one scan interval (:func:`_blend`, C² in time, one scan late)
    instead of replacing them at each scan. Returns a dict: collided,
    min_clearance_m, final_position_error_m, time_to_goal_s, peak_command_rate (max |Δu|/h,
    commands per s), max_lyapunov_increase (largest one-period rise of V / V₂), positions (T, 3),
    commands (T, C) and lyapunov (T,) per period. Python drives the periods (≈ 20 µs each plus a scan per
    sensor period); one vehicle, static obstacles present from t = 0.
    """
    from ..dynamics.actuators import MAX_ACTUATORS
    from ..geometry.gjk import new_workspace
    from ..geometry.point_cloud import point_obstacles
    from .stepping import WORK_SIZE, measure_world, period_world
    from .world import pack_world

    if len(scenario.vehicles) != 1:
        raise ValueError("fly_with_lidar: one vehicle only")
    wt = pack_world(scenario)
    M = max(wt.n_obs, 1)
    spec = scenario.vehicles[0]
    R_det = float(spec.controller.detection_range)
    spacing = lidar.resolution_rad * R_det
    link = 2.5 * spacing if link is None else float(link)
    softness = 0.5 * spacing if softness is None else float(softness)
    G = 64   # group slots
    veh = wt.veh
    pos, vel, rot, omg, cstate = wt.pos, wt.vel, wt.rot, wt.omg, wt.cstate
    g_d = np.zeros(G)
    g_n = np.zeros((G, 3))
    g_meas = np.zeros(G, np.int64)
    n_g = np.zeros(1, np.int64)
    axis = np.array([wt.axis], np.int64)
    env_kind = np.array([wt.env_kind], np.int64)
    gravity = wt.gravity.reshape(1, 3)
    orbit = np.array([wt.orbit_rate])
    sc_n, sc_u = np.zeros((G, 3)), np.zeros((G, 3))
    sc_d, sc_vis = np.zeros(G), np.zeros(G, np.bool_)
    u = np.zeros((1, MAX_ACTUATORS))
    fb, tb = np.zeros((1, 3)), np.zeros((1, 3))
    work = np.zeros((1, WORK_SIZE))
    scratch = np.zeros((1, 3, 3))
    geo = (wt.verts, *new_workspace())
    n_true = np.array([wt.n_obs], np.int64)
    margin = np.array([max(wt.margin, lidar.range)])
    obstacles = [(o.shape, o.position, o.attitude) for o in scenario.obstacles]
    every = max(1, int(round(1.0 / (rate_hz * scenario.dt))))
    base_d = np.zeros(G)
    x_scan = np.zeros(3)
    steps = scenario.n_steps
    xs = np.zeros((steps + 1, 3))
    cmds = np.zeros((steps + 1, int(veh[0]["n_act"])))
    lyap = np.zeros(steps + 1)
    clear_min = math.inf
    collided = False
    goal = np.asarray(spec.goal.position, float)
    t_goal = None
    new = None   # the last scan's groups (distances, normals, position)
    for k in range(steps + 1):
        t = k * scenario.dt
        clear = measure_world(0, M, veh, wt.obs, n_true, pos, rot, wt.radii, margin, wt.ob_analytic, wt.ob_dist,
                              wt.ob_normal, wt.ob_meas, wt.coal_ob, t, scratch, geo)
        clear_min = min(clear_min, clear)
        collided = collided or clear <= 0.0
        xs[k] = pos[0]
        err = float(np.linalg.norm(pos[0] - goal))
        if t_goal is None and err < spec.goal.tolerance:
            t_goal = t
        elif t_goal is not None and err >= spec.goal.tolerance:
            t_goal = None
        if k == steps:
            break
        if k % every == 0:
            pts = lidar.scan(pos[0], rot[0], obstacles, frame="world")
            d, n = point_obstacles(spec.shape, pos[0], rot[0], pts, link=link, softness=softness, max_range=R_det)
            ng = min(len(d), G // 2)
            prev = new if new is not None else (np.zeros(0), np.zeros((0, 3)), pos[0].copy())
            new = (d[:ng].copy(), n[:ng].copy(), pos[0].copy())
            t_scan = t
            if not smooth:
                base_d[:ng], g_n[:ng] = new[0], new[1]
                g_meas[:] = 0
                g_meas[:ng] = 1
                n_g[0] = ng
                x_scan = pos[0].copy()
        if smooth:
            assert new is not None   # the first period (k = 0) scans
            n_g[0] = _blend((t - t_scan) / (every * scenario.dt), prev[0], prev[1], prev[2], new[0], new[1], new[2],
                            pos[0], g_d, g_n, g_meas, R_det)
        else:
            dx = pos[0] - x_scan
            g_d[: n_g[0]] = base_d[: n_g[0]] - g_n[: n_g[0]] @ dx
        _, _, lyap[k] = period_world(0, G, veh, n_g, pos, vel, rot, omg, cstate, g_d, g_n, g_meas, axis, env_kind,
                                     gravity, orbit, t, scenario.dt, scenario.substeps, sc_n, sc_d, sc_vis, sc_u, u,
                                     fb, tb, work)
        cmds[k] = u[0, : cmds.shape[1]]
    return {"collided": bool(collided), "min_clearance_m": float(clear_min),
            "final_position_error_m": float(np.linalg.norm(pos[0] - goal)), "time_to_goal_s": t_goal,
            "peak_command_rate": float(np.abs(np.diff(cmds[:steps], axis=0)).max() / scenario.dt) if steps > 1 else 0.0,
            "max_lyapunov_increase": float(max(np.diff(lyap[:steps]).max(), 0.0)) if steps > 1 else 0.0,
            "positions": xs, "commands": cmds, "lyapunov": lyap}
