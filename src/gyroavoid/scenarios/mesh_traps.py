"""Seeded concave scenes from the built-in triangle meshes: a U-shaped trap and an arch (issue 18).

``generate("mesh-trap", seed, "quadrotor", trap="u", pieces="mesh")`` places one of the two
meshes of ``scenarios/builtin/meshes`` (written by ``examples/make_meshes.py``) across the path,
scaled and turned at random, with a ground plate under it (where the model has gravity), the
vehicle 4 m in front of it and the goal 3 m behind it:

- ``trap = "u"``: the U opens towards the start, so the vehicle flies into it with its goal
  behind the U's bottom; the walls are ``wall_height`` m tall (uniform in [min, max], default
  [1.0, 1.5] m: the U of ``mesh-u-trap``, which is climbed out of; with 3 m walls it is not,
  docs/meshes.md) and the U is ``size`` times its file's 1.6 × 1.2 m inside (uniform, default
  [0.9, 1.2]); start and goal at 0.7 × the wall height;
- ``trap = "arch"``: the vehicle flies through the arch's opening (its convex hull would close
  it); the arch is ``size`` times the file (default [1.3, 1.7]: the 1.5 of ``mesh-arch``),
  start and goal at 0.9 × the scale, below the arch's spring line (1.2 × the scale).

Both are turned by a yaw uniform in ± ``yaw_deg`` (default 15°) about the vertical through the
mesh's origin, and start and goal are jittered sideways by ± ``jitter`` m (default 0.2).

``pieces`` says what the controller is given:

- ``"mesh"`` (default): the mesh's CoACD pieces (geometry/mesh.py, decomposed once per file and
  cached beside it; scaling a convex piece keeps it convex), what a user with an STL file gets;
- ``"exact"``: the same solid decomposed exactly by hand into convex pieces (the U: three boxes;
  the arch: two posts and one prism per facet of its round top), the perfect convex knowledge
  the mesh scenes are compared with (campaign ``mesh-traps``).

The same seed gives the same trap, pose and start with either ``pieces`` (the random draws do
not depend on it), so a campaign compares the two on the same scenes.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..geometry.shapes import Box, ConvexHull
from ..simulation.spec import ObstacleSpec, mesh_obstacles

__all__ = ["TRAPS", "PIECES", "mesh_trap", "exact_u", "exact_arch"]

TRAPS = ("u", "arch")
PIECES = ("mesh", "exact")
_MESHES = Path(__file__).resolve().parent / "builtin" / "meshes"
_U_FILE_HEIGHT = 3.0   # m, the U of examples/make_meshes.py (scaled along z to the wall height)


def exact_u(sx: float = 1.0, sy: float = 1.0, h: float = 3.0) -> list[ObstacleSpec]:
    """The U of ``meshes/u-trap.stl`` scaled by (sx, sy, h / 3) as three boxes, in its frame:
    bottom 0.2 × 2.0 m at x ∈ [0, 0.2], sides 1.2 × 0.2 m at y = ± 0.9 m, z ∈ [0, h]."""
    return [ObstacleSpec(Box((0.2 * sx, 2.0 * sy, h)), np.array([0.1 * sx, 0.0, 0.5 * h]), name="u bottom"),
            ObstacleSpec(Box((1.2 * sx, 0.2 * sy, h)), np.array([-0.6 * sx, 0.9 * sy, 0.5 * h]), name="u side +y"),
            ObstacleSpec(Box((1.2 * sx, 0.2 * sy, h)), np.array([-0.6 * sx, -0.9 * sy, 0.5 * h]), name="u side -y")]


def exact_arch(s: float = 1.0) -> list[ObstacleSpec]:
    """The arch of ``meshes/arch.stl`` scaled by s as convex pieces, in its frame: posts
    |y| ∈ [0.7, 1.1] s up to 2.4 s, and above the 16-facet arc (radius 0.7 s, spring line
    1.2 s) one prism per facet up to the top (2.4 s); 0.4 s deep along x."""
    out = [ObstacleSpec(Box((0.4 * s, 0.4 * s, 2.4 * s)), np.array([0.0, k * 0.9 * s, 1.2 * s]), name=f"post {k:+d}")
           for k in (-1, 1)]
    ang = np.linspace(0.0, np.pi, 17)
    arc = s * np.c_[0.7 * np.cos(ang), 1.2 + 0.7 * np.sin(ang)]
    for k in range(16):
        (y0, z0), (y1, z1) = arc[k], arc[k + 1]
        quad = [(y0, z0), (y1, z1), (y1, 2.4 * s), (y0, 2.4 * s)]
        pts = np.array([(x, y, z) for x in (-0.2 * s, 0.2 * s) for y, z in quad])
        c = pts.mean(axis=0)
        out.append(ObstacleSpec(ConvexHull(pts - c), c, name=f"top {k}"))
    return out


def _placed(obstacles: list[ObstacleSpec], R: np.ndarray, name: str) -> list[ObstacleSpec]:
    """Obstacles given in the trap's frame, turned by R about the origin (group ``name``)."""
    return [ObstacleSpec(o.shape, R @ np.asarray(o.position, float), R @ np.asarray(o.attitude, float),
                         name=f"{name}[{k}]", group=name) for k, o in enumerate(obstacles)]


def mesh_trap(b, seed=None) -> None:
    """Fill the builder ``b`` (generators._Builder, built with corridor=False: the corridor's
    parameters do not apply) with a trap scene (module docstring)."""
    trap = b.extra.pop("trap", "u")
    pieces = b.extra.pop("pieces", "mesh")
    if trap not in TRAPS:
        raise ValueError(f"trap: must be one of {', '.join(map(repr, TRAPS))}, got {trap!r}")
    if pieces not in PIECES:
        raise ValueError(f"pieces: must be one of {', '.join(map(repr, PIECES))}, got {pieces!r}")
    b.used.update(trap=trap, pieces=pieces)
    yaw_max = b.param("yaw_deg", 15.0, minimum=0.0)
    if yaw_max > 180.0:
        raise ValueError(f"yaw_deg: must be at most 180, got {yaw_max!r}")
    jitter = b.param("jitter", 0.2, minimum=0.0)
    if trap == "u":
        h_lo, h_hi = b.range_param("wall_height", (1.0, 1.5))
    s_lo, s_hi = b.range_param("size", (0.9, 1.2) if trap == "u" else (1.3, 1.7))
    rng = b.rng
    # the draws, in one order whatever ``pieces`` is (the same scene for both)
    size = rng.uniform(s_lo, s_hi)
    height = rng.uniform(h_lo, h_hi) if trap == "u" else 2.4 * size
    yaw = math.radians(rng.uniform(-yaw_max, yaw_max))
    off = rng.uniform(-jitter, jitter, size=2)
    c, s_ = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    z = 0.7 * height if trap == "u" else 0.9 * size
    b.start = np.array([-4.0, off[0], z])
    b.goal = np.array([3.0, off[1], z])
    name = "u-trap" if trap == "u" else "arch"
    if pieces == "exact":
        local = exact_u(size, size, height) if trap == "u" else exact_arch(size)
        obstacles = _placed(local, R, name)
    else:
        scale = (size, size, height / _U_FILE_HEIGHT) if trap == "u" else size
        obstacles = mesh_obstacles(_MESHES / f"{name}.stl", attitude=R, scale=scale, name=name)
    b.obstacles.extend(obstacles)
    if any(b.ms.gravity):
        b.obstacles.append(ObstacleSpec(Box((12.0, 8.0, 0.2)), np.array([0.0, 0.0, -0.1]), name="ground"))
    b.lo = np.array([-5.0, -3.0, 0.0])      # the box the density is reported for, m
    b.hi = np.array([4.0, 3.0, height + 1.0])
    b.apply_guarantee()
