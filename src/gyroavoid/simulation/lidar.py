"""A simulated scanning range sensor (lidar pattern or depth camera) for the embeddable controller.

:class:`Lidar` casts a fixed pattern of rays from the vehicle against the true scene and returns
the hit points, which :meth:`AvoidanceController.update_points` groups into obstacles
(geometry/point_cloud.py). Rays: ``rays_h`` × ``rays_v`` directions spread evenly over a
horizontal field of view ``fov_h_deg`` (360: a full turn, no ray repeated) and a vertical one
``fov_v_deg`` about the body axis ``axis`` (body x by default, the heading), with body z up;
``range`` m; range noise ``noise_std`` m along each ray (Gaussian, seeded; a hit is kept only
if its noisy range is in (0, range)). The angular resolution is fov / rays, so on a surface at
distance r the point spacing is about r · fov / rays (rad).

Noise and missing returns as real sensors have them: ``noise_model = "constant"`` (default) draws
each ray's error with standard deviation ``noise_std``; ``"quadratic"`` with ``noise_std · z²``
(z the true range in m, a pinhole's depth), the error of a stereo or structured-light depth camera,
which grows with the square of the depth (``noise_std`` is then its value at 1 m). ``dropout`` is
the probability that a ray returns nothing (independent per ray and scan, seeded): the holes a depth
camera leaves on dark, shiny or grazed surfaces, a lidar's lost returns. The noise is drawn before
the dropouts from the same stream, so a pattern without dropouts scans exactly as before they existed.
``down_rays`` = n adds a downward range sensor fixed to the body: n × n rays through an even grid
over a square field ``down_fov_deg`` wide about body −z (a multizone time-of-flight sensor, e.g.
8 × 8 zones over 45°), their range along each ray, with the pattern's ``range``, noise, dropouts and
``min_range``. It covers the blind cone a lidar with a limited vertical field leaves beneath the
vehicle; its points join the scan's (and the grouping's, whose default spacing stays the main
pattern's).
``min_range`` m: returns nearer than it are lost (a depth camera's minimum depth, ~0.1–0.3 m; a
pinhole's is a depth too). An obstacle inside it is unseen: the vehicle flies on what it
remembers (``memory_s``) or on nothing, so keep the detection range's reaction distance above it.

``projection = "pinhole"`` makes it a depth camera instead: ``rays_h`` × ``rays_v`` pixels whose
rays pass through the centres of an image plane's pixel grid (evenly spaced in the plane, not
in angle; the outermost rays on the edges of the field of view, ``fov_h_deg`` and ``fov_v_deg``
both below 180°), looking along ``axis``; ``range`` is then the largest *depth* (distance along
the optical axis) it reports, as a depth camera's is, so a corner pixel sees farther along its
ray than the centre one; the noise stays along each ray.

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
from .sensing import MEM_D, MEM_N, MEM_VALID

__all__ = ["Lidar", "LidarFeed", "ray_cast", "MAX_GROUPS", "PROJECTIONS", "NOISE_MODELS"]

PROJECTIONS = ("spherical", "pinhole")   # Lidar.projection: a lidar, or a depth camera
NOISE_MODELS = ("constant", "quadratic")   # Lidar.noise_model: σ = noise_std, or noise_std · z² (z in m)
MAX_GROUPS = 256   # the most groups a scan may keep (Lidar.groups)
MATCH_DOT = 0.8    # two groups of consecutive scans are one obstacle when their normals' dot exceeds this (37°)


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


def ray_cast(origin, directions, obstacles, max_range: float = math.inf) -> np.ndarray:
    """Range (K,) m to the first obstacle along each ray origin + t directions[k] (unit (K, 3),
    world); inf where no obstacle is hit. ``obstacles``: (shape, position (3,), rotation (3, 3))
    triples. ``max_range``: obstacles whose bounding sphere lies wholly beyond it are skipped
    (a hit there would be dropped anyway). Only the rays that meet an obstacle's bounding
    sphere are cast against it (inflated by 1e-9 relative: a ray that misses it misses the shape)."""
    o = np.asarray(origin, float).reshape(3)
    dirs = np.asarray(directions, float).reshape(-1, 3)
    t = np.full(dirs.shape[0], np.inf)
    for shape, pos, R in obstacles:
        R = np.asarray(R, float)
        c = np.asarray(pos, float) - o
        r = float(shape.bounding_radius) * (1.0 + 1e-9) + 1e-12
        c2 = float(c @ c)
        if math.sqrt(c2) - r > max_range:
            continue
        if c2 > r * r:    # the origin outside the bounding sphere: the rays that meet it
            tc = dirs @ c
            sel = np.flatnonzero((tc > 0.0) & (c2 - tc * tc <= r * r))
            if sel.size == 0:
                continue
            d_sel = dirs[sel]
        else:
            sel, d_sel = None, dirs
        ol = np.broadcast_to((-c) @ R, d_sel.shape)
        tl = _local_cast(shape, np.ascontiguousarray(ol), d_sel @ R)
        if sel is None:
            t = np.minimum(t, tl)
        else:
            t[sel] = np.minimum(t[sel], tl)
    return t


@dataclass(frozen=True)
class Lidar:
    """A scan pattern, its noise, and how a vehicle flies on it (the module docstring; the
    scenario table ``[vehicles.lidar]``). Angles in degrees, lengths in m.

    Flight fields (used by :class:`LidarFeed`, i.e. by ``simulate`` for a vehicle that has a
    lidar): ``rate_hz`` scans per s (rounded to a whole number of controller periods);
    ``smooth``: blend each scan's groups into the next over one scan interval (:func:`_blend`,
    C² in time, one scan late) instead of replacing them at each scan; ``link`` and
    ``softness`` (m) of the grouping (geometry/point_cloud.py; default 2.5 × and 0.5 × the point
    spacing at the detection range, resolution_rad · R); ``groups``: the most groups kept from
    one scan (the nearest first); ``memory_s``: how long a group that left the field of view is
    remembered (carried by the vehicle's motion), s; 0: forgotten at the next scan.

    ``projection``: ``"spherical"`` (a lidar: rays evenly spaced in azimuth and elevation) or
    ``"pinhole"`` (a depth camera: rays through an image plane's pixel grid, ``range`` the
    largest depth along the optical axis; both fields of view below 180°).

    ``noise_model``: ``"constant"`` (σ = ``noise_std`` m) or ``"quadratic"`` (σ = ``noise_std`` · z²,
    z the true range in m, a pinhole's depth; ``noise_std`` in m at 1 m); ``dropout``: the
    probability in [0, 1) that a ray returns nothing; ``min_range`` m: the nearest range (a
    pinhole's depth) it reports, below ``range``; ``down_rays`` (0: none) × ``down_rays`` rays of
    a downward sensor over ``down_fov_deg`` (< 180) about body −z (module docstring).
    """

    rays_h: int = 90
    rays_v: int = 16
    fov_h_deg: float = 360.0
    fov_v_deg: float = 60.0
    range: float = 5.0
    noise_std: float = 0.0
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    seed: int = 0
    rate_hz: float = 20.0
    smooth: bool = True
    link: float | None = None
    softness: float | None = None
    groups: int = 32
    memory_s: float = 0.0
    projection: str = "spherical"
    noise_model: str = "constant"
    dropout: float = 0.0
    min_range: float = 0.0
    down_rays: int = 0
    down_fov_deg: float = 45.0
    _rng: np.random.Generator = field(init=False, repr=False, compare=False)   # the noise stream (from seed)
    _dirs: np.ndarray = field(init=False, repr=False, compare=False)           # directions(), read-only
    _frame: np.ndarray = field(init=False, repr=False, compare=False)          # the pattern's frame in the body
    _depth_cos: np.ndarray | None = field(init=False, repr=False, compare=False)   # pinhole: rays' cos to the axis

    def __post_init__(self):
        from .. import checks
        for name in ("rays_h", "rays_v"):
            checks.integer(getattr(self, name), name, minimum=1)
        if checks.integer(self.groups, "groups", minimum=1) > MAX_GROUPS:
            raise ValueError(f"groups: must be at most {MAX_GROUPS}, got {self.groups!r}")
        checks.integer(self.seed, "seed", minimum=0)
        for name, lo, hi in (("fov_h_deg", 0.0, 360.0), ("fov_v_deg", 0.0, 180.0)):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name}: must be in ({lo:g}, {hi:g}], got {v!r}")
        checks.positive(self.range, "range")
        checks.non_negative(self.noise_std, "noise_std")
        checks.one_of(self.noise_model, "noise_model", NOISE_MODELS)
        checks.in_interval(checks.number(self.dropout, "dropout"), "dropout", 0.0, 1.0, closed="[)")
        checks.in_interval(checks.non_negative(self.min_range, "min_range"), "min_range", 0.0, float(self.range),
                           closed="[)")
        checks.positive(self.rate_hz, "rate_hz")
        checks.non_negative(self.memory_s, "memory_s")
        checks.boolean(self.smooth, "smooth")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"projection: must be one of {', '.join(map(repr, PROJECTIONS))}, got {self.projection!r}")
        if self.projection == "pinhole":
            for name in ("fov_h_deg", "fov_v_deg"):
                if float(getattr(self, name)) >= 180.0:
                    raise ValueError(f"{name}: a pinhole (depth camera) field of view must be below 180, "
                                     f"got {getattr(self, name)!r}")
        for name in ("link", "softness"):
            if getattr(self, name) is not None:
                checks.positive(getattr(self, name), name)
        checks.integer(self.down_rays, "down_rays", minimum=0)
        checks.in_interval(checks.positive(self.down_fov_deg, "down_fov_deg"), "down_fov_deg", 0.0, 180.0,
                           closed="()")
        a = np.asarray(self.axis, float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a[:2]) < 1e-9:
            raise ValueError(f"axis: must be 3 finite numbers, not vertical, got {self.axis!r}")
        object.__setattr__(self, "_rng", np.random.default_rng(self.seed))
        frame = self._frame_matrix()
        object.__setattr__(self, "_frame", frame)
        main = self._pattern(frame)
        # a pinhole's range is a depth: each ray's cosine to the optical axis, once per pattern
        # (the downward sensor's rays: 1, their range is along the ray)
        cos = main @ frame[:, 0] if self.projection == "pinhole" else None
        if self.down_rays:
            t = math.tan(0.5 * math.radians(self.down_fov_deg))
            down = _grid_directions(self.down_rays, self.down_rays, t, t, _DOWN_FRAME)
            main = np.concatenate([main, down])
            main.flags.writeable = False
            if cos is not None:
                cos = np.concatenate([cos, np.ones(len(down))])
        object.__setattr__(self, "_dirs", main)
        object.__setattr__(self, "_depth_cos", cos)

    @property
    def resolution_rad(self) -> float:
        """The coarser of the two angular spacings, rad (a pinhole's: between its central
        pixels, where its angular spacing is largest)."""
        if self.projection == "pinhole":
            th, tv = self._half_tangents()
            h = math.atan(2.0 * th / (self.rays_h - 1) if self.rays_h > 1 else 2.0 * th)
            v = math.atan(2.0 * tv / (self.rays_v - 1) if self.rays_v > 1 else 2.0 * tv)
            return max(h, v)
        h = math.radians(self.fov_h_deg) / (self.rays_h if self.fov_h_deg >= 360.0 else max(self.rays_h - 1, 1))
        v = math.radians(self.fov_v_deg) / max(self.rays_v - 1, 1)
        return max(h, v)

    def _half_tangents(self) -> tuple[float, float]:
        """tan of half the horizontal and vertical fields of view: a pinhole's image plane at unit
        distance spans ±tan(fov/2), its pixel centres spread evenly from edge to edge (one
        pixel: its whole field of view, its pitch 2 tan(fov/2))."""
        return math.tan(0.5 * math.radians(self.fov_h_deg)), math.tan(0.5 * math.radians(self.fov_v_deg))

    @property
    def max_ray_range(self) -> float:
        """The farthest a ray reaches, m: ``range``, or for a pinhole the range along its corner
        rays (range / cos of their angle to the optical axis)."""
        if self.projection != "pinhole":
            return float(self.range)
        th, tv = self._half_tangents()
        th = th if self.rays_h > 1 else 0.0
        tv = tv if self.rays_v > 1 else 0.0
        return float(self.range) * math.sqrt(1.0 + th * th + tv * tv)

    def directions(self) -> np.ndarray:
        """Unit ray directions (rays_h rays_v + down_rays², 3), body frame (a read-only array):
        the main pattern's, then the downward sensor's."""
        return self._dirs

    def _frame_matrix(self) -> np.ndarray:
        """(3, 3): the pattern's frame (x along ``axis``, no roll) → body."""
        ax = np.asarray(self.axis, float)
        yaw = math.atan2(ax[1], ax[0])
        pitch = math.atan2(ax[2], math.hypot(ax[0], ax[1]))
        cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
        Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        Ry = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
        return Rz @ Ry

    def _pattern(self, frame: np.ndarray) -> np.ndarray:
        if self.projection == "pinhole":
            return _grid_directions(self.rays_h, self.rays_v, *self._half_tangents(), frame)
        fh, fv = math.radians(self.fov_h_deg), math.radians(self.fov_v_deg)
        if self.fov_h_deg >= 360.0:
            az = np.arange(self.rays_h) * (fh / self.rays_h) - math.pi
        else:
            az = np.linspace(-0.5 * fh, 0.5 * fh, self.rays_h)
        el = np.linspace(-0.5 * fv, 0.5 * fv, self.rays_v) if self.rays_v > 1 else np.zeros(1)
        A, E = np.meshgrid(az, el, indexing="ij")
        local = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1).reshape(-1, 3)
        out = local @ frame.T
        out.flags.writeable = False
        return out

    def sees(self, direction_body) -> np.ndarray:
        """(K,) bool: which unit directions (K, 3), body frame, lie inside the field of view
        (the main pattern's, or the downward sensor's)."""
        d = np.asarray(direction_body, float).reshape(-1, 3)
        local = d @ self._frame   # body → pattern frame
        if self.projection == "pinhole":
            ok = _in_frustum(local, *self._half_tangents())
        else:
            az = np.arctan2(local[:, 1], local[:, 0])
            el = np.arcsin(np.clip(local[:, 2], -1.0, 1.0))
            ok = np.abs(el) <= 0.5 * math.radians(self.fov_v_deg) + 1e-12
            if self.fov_h_deg < 360.0:
                ok &= np.abs(az) <= 0.5 * math.radians(self.fov_h_deg) + 1e-12
        if self.down_rays:
            t = math.tan(0.5 * math.radians(self.down_fov_deg))
            ok |= _in_frustum(d @ _DOWN_FRAME, t, t)
        return ok

    def scan(self, position, rotation, obstacles, frame: str = "body",
             rng: np.random.Generator | None = None) -> np.ndarray:
        """Hit points (P, 3) m of one scan from pose (position (3,), rotation (3, 3) body → world)
        against ``obstacles`` ((shape, position, rotation) triples or ObstacleSpecs), in the
        body (default) or world frame. ``rng``: the noise stream (default: this Lidar's own,
        seeded by ``seed`` when it was made)."""
        x = np.asarray(position, float).reshape(3)
        R = np.asarray(rotation, float).reshape(3, 3)
        obs = [(o.shape, o.position, o.attitude) if hasattr(o, "shape") else o for o in obstacles]
        body = self.directions()
        t = ray_cast(x, body @ R.T, obs, max_range=self.max_ray_range)
        rng = self._rng if rng is None else rng
        if self.noise_std > 0.0:
            if self.noise_model == "quadratic":   # σ = noise_std · z², z the true range (depth), m
                z = t if self._depth_cos is None else t * self._depth_cos
                sigma = self.noise_std * np.where(np.isfinite(z), z * z, 0.0)
                t = t + sigma * rng.standard_normal(t.shape)
            else:
                t = t + rng.normal(0.0, self.noise_std, t.shape)
        reach = t if self._depth_cos is None else t * self._depth_cos   # a pinhole's range is a depth
        keep = np.isfinite(t) & (t > 0.0) & (reach < self.range) & (reach >= self.min_range)
        if self.dropout > 0.0:   # drawn after the noise: without dropouts the stream is as it was
            keep &= rng.random(t.shape) >= self.dropout
        pts = body[keep] * t[keep, None]
        return pts if frame == "body" else pts @ R.T + x


#: the downward sensor's frame in the body: optical axis body −z, its image y along body y
_DOWN_FRAME = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def _grid_directions(n_h: int, n_v: int, th: float, tv: float, frame: np.ndarray) -> np.ndarray:
    """Unit rays (n_h n_v, 3), body frame, through the pixel centres of an image plane x = 1 of
    ``frame`` (pattern → body, (3, 3)): n_h columns evenly from −th to th along its y, n_v rows
    from −tv to tv along its z (one column or row: the centre). Read-only."""
    ys = np.linspace(-th, th, n_h) if n_h > 1 else np.zeros(1)
    zs = np.linspace(-tv, tv, n_v) if n_v > 1 else np.zeros(1)
    Y, Z = np.meshgrid(ys, zs, indexing="ij")
    local = np.stack([np.ones_like(Y), Y, Z], axis=-1).reshape(-1, 3)
    local /= np.linalg.norm(local, axis=1)[:, None]
    out = local @ frame.T
    out.flags.writeable = False
    return out


def _in_frustum(local: np.ndarray, th: float, tv: float) -> np.ndarray:
    """(K,) bool: directions (K, 3) in a grid's frame in front of its plane and within both
    half-angles (tangents th, tv)."""
    x = local[:, 0]
    tol = 1e-12 * np.abs(x)
    return (x > 0.0) & (np.abs(local[:, 1]) <= th * x + tol) & (np.abs(local[:, 2]) <= tv * x + tol)


def _blend(t_rel, base_old, n_old, x_old, base_new, n_new, x_new, x, out_d, out_n, out_m, far, match_dot=MATCH_DOT):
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


class LidarFeed:
    """What the lidar vehicles of a packed world know, written into the world's sensor rows
    before each controller period (``simulate`` calls :meth:`before` with the evaluation index).

    For vehicle i (canonical index) with a :class:`Lidar`: every round(1 / (rate_hz dt)) periods
    it scans the true scene (the obstacles that exist at t, ``appears_at``) from its pose, the
    points are grouped into obstacles (geometry/point_cloud.py ``point_obstacles``, the nearest
    ``groups`` kept), and each period the groups it knows — blended (``smooth``) or the last
    scan's, each distance carried by the motion since its scan, d − nᵀ(x − x_scan) — fill rows
    i S … i S + S − 1 of ``World.sense_mem`` (S = its rows per vehicle, 2 × groups at least:
    a blend holds the new groups and the old ones going out): MEM_D, MEM_N … MEM_N + 2 and
    MEM_VALID. With ``memory_s`` > 0 a group of the previous scan that no group of the new one
    matches (normals within 37°) and that lies outside the field of view now is kept, carried by
    the motion, until memory_s after it was last seen. The compiled loop reads them for a
    vehicle with ``has_sensor = SENSOR_LIDAR`` in place of the true pairs (simulation/kernel.py);
    the true distances still give clearance and collisions. Noise: one stream per vehicle,
    seeded by (seed, i), so a run is repeatable.
    """

    def __init__(self, scenario, world):
        from ..geometry.point_cloud import point_obstacles
        self._group = point_obstacles
        N = world.n_vehicles
        self.mem = world.sense_mem
        self.S = self.mem.shape[0] // max(N, 1)
        self.pos, self.rot = world.pos, world.rot
        self.dt = float(scenario.dt)
        self.obstacles = [(o.shape, o.position, o.attitude, float(o.appears_at)) for o in scenario.obstacles]
        self.tracks = []
        for i, spec in enumerate(scenario.vehicles):
            lid = getattr(spec, "lidar", None)
            if lid is None:
                continue
            if 2 * lid.groups > self.S:   # pragma: no cover - pack_world sizes the rows
                raise ValueError(f"LidarFeed: {self.S} sensor rows per vehicle, {2 * lid.groups} needed")
            far = float(spec.controller.detection_range)
            spacing = lid.resolution_rad * far
            self.tracks.append({
                "i": i, "lidar": lid, "shape": spec.shape, "far": far,
                "every": max(1, int(round(1.0 / (lid.rate_hz * self.dt)))),
                "link": 2.5 * spacing if lid.link is None else float(lid.link),
                "softness": 0.5 * spacing if lid.softness is None else float(lid.softness),
                "rng": np.random.default_rng((int(lid.seed), i)),
                "prev": None, "new": None, "t_scan": 0.0})
        self._d = np.zeros(self.S)
        self._n = np.zeros((self.S, 3))
        self._m = np.zeros(self.S, np.int64)
        self._last = -1

    def before(self, k: int) -> None:
        """Fill the lidar vehicles' rows for evaluation k (t = k dt); a repeated k does nothing
        (the loop may stop before an evaluation and resume it)."""
        if k == self._last:
            return
        self._last = k
        t = k * self.dt
        S = self.S
        for tr in self.tracks:
            i = tr["i"]
            x = self.pos[i].copy()
            R = self.rot[i]
            if k % tr["every"] == 0 or tr["new"] is None:
                obs = [(s, p, Ro) for s, p, Ro, ta in self.obstacles if t >= ta]
                pts = tr["lidar"].scan(x, R, obs, frame="world", rng=tr["rng"])
                d, n = self._group(tr["shape"], x, R, pts, link=tr["link"], softness=tr["softness"],
                                   max_range=tr["far"])
                seen = np.full(len(d), t)
                if tr["lidar"].memory_s > 0.0 and tr["new"] is not None:
                    d, n, seen = self._remember(tr, t, x, R, d, n, seen)
                order = np.argsort(d, kind="stable")[: tr["lidar"].groups]
                tr["prev"] = tr["new"] if tr["new"] is not None else (np.zeros(0), np.zeros((0, 3)), x, np.zeros(0))
                tr["new"] = (d[order].copy(), n[order].copy(), x, seen[order].copy())
                tr["t_scan"] = t
            d_new, n_new, x_new, _ = tr["new"]
            if tr["lidar"].smooth:
                d_old, n_old, x_old, _ = tr["prev"]
                _blend((t - tr["t_scan"]) / (tr["every"] * self.dt), d_old, n_old, x_old, d_new, n_new, x_new,
                       x, self._d, self._n, self._m, tr["far"])
            else:
                g = len(d_new)
                self._m[:] = 0
                self._m[:g] = 1
                self._d[:g] = d_new - n_new @ (x - x_new)
                self._n[:g] = n_new
            rows = self.mem[i * S:(i + 1) * S]
            rows[:, MEM_D] = np.where(self._m != 0, self._d, 0.0)
            rows[:, MEM_N:MEM_N + 3] = np.where(self._m[:, None] != 0, self._n, 0.0)
            rows[:, MEM_VALID] = self._m

    @staticmethod
    def _remember(tr, t, x, R, d, n, seen):
        """The new scan's groups (d, n, seen) with the last scan's unmatched, out-of-view groups
        younger than memory_s appended, their distances carried to x."""
        d_old, n_old, x_old, seen_old = tr["new"]
        if len(d_old) == 0:
            return d, n, seen
        young = t - seen_old <= tr["lidar"].memory_s
        matched = (n_old @ n.T > MATCH_DOT).any(axis=1) if len(d) else np.zeros(len(d_old), bool)
        hidden = ~tr["lidar"].sees(n_old @ np.asarray(R))      # world → body: Rᵀ n, row-wise n R
        keep = young & ~matched & hidden
        if not keep.any():
            return d, n, seen
        carried = d_old[keep] - n_old[keep] @ (x - x_old)
        return (np.concatenate([d, carried]), np.concatenate([n, n_old[keep]]),
                np.concatenate([seen, seen_old[keep]]))
