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
from dataclasses import dataclass

import numpy as np

from ..geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Shape, Sphere

__all__ = ["Lidar", "ray_cast"]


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
