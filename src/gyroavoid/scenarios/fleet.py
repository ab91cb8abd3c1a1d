"""Fleet generator: the ``[fleet]`` table of a scenario file, expanded into vehicles.

::

    [fleet]
    count = 100
    model = "satellite"
    name = "sat"                       # vehicles sat00, sat01, … (default "v")
    seed = 7                           # every random choice below is drawn from it
    start = { kind = "random_box", center = [0, 0, 0], size = [20, 20, 20], min_gap = 0.5,
              attitude = "random" }
    formation = { kind = "hexagonal_mirror", center = [0, 0, 0] }   # or formation = "grid" …
    assignment = "optimal"             # or "index"
    tolerance = 0.01                   # goal tolerance, m
    shape = { type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }
    params = { … }                     # fields of the model's parameters
    controller = { … }                 # ControllerConfig fields
    sensor = { … }                     # SensorConfig fields (optional, docs/control-bounds.md §7)
    lidar = { … }                      # or Lidar fields: every vehicle flies on its own scans
                                       # (docs/meshes.md; the other vehicles it knows by position)
    guarantee = { … }                  # a_max, d_safe, speed, solve_for, obstacle_radius (optional)

Start distributions (``start.kind``): ``random_box`` (uniform in ``size`` around ``center``,
drawn one vehicle at a time and redrawn — deterministically, from ``seed`` — while its
bounding sphere is closer than ``min_gap`` to another vehicle's or to an obstacle's),
``sphere_shell`` (a Fibonacci lattice of ``radius`` around ``center``) and ``grid``
(``spacing``, optional ``dims`` [nx, ny, nz]). ``attitude`` is ``"random"`` (uniform on
SO(3), from ``seed``) or ``"identity"``.

Goal formations (``formation`` or ``formation.kind``):

- ``hexagonal_mirror``: the cells of a hexagonal tiling, filled ring by ring from the
  centre (7 = centre and one ring, 19 = two rings, …), in the plane normal to ``normal``
  (default z). ``spacing`` is the distance between neighbouring centres; for a
  ``hexagonal_prism`` shape it defaults to √3 × circumradius, the edge-to-edge contact of
  hexagons with their corners on ±x (gap 0). The goal attitude of a cell is the mirror
  frame turned about the normal by 60° × (the cell's sector, 0…5): each ring segment is
  clocked towards its own side, and since a hexagon maps onto itself under 60°, flat faces
  still meet.
- ``grid``: a lattice of ``spacing`` (and optional ``dims``) around ``center``.
- ``sphere_shell``: a Fibonacci lattice of ``radius`` around ``center``.
- ``antipodal``: each vehicle's goal is its start mirrored through ``center``: every path
  goes through the centre (the fleet swap).

``assignment = "optimal"`` (default except for ``antipodal``) pairs starts and goals so that
the sum of squared distances is least (scipy's linear_sum_assignment); ``"index"`` keeps the
generation order. Goal attitudes are set for fully actuated models only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError

__all__ = ["START_KINDS", "FORMATION_KINDS", "ASSIGNMENTS", "FleetStart", "FleetFormation",
           "start_positions", "start_attitudes", "formation_slots", "assign", "hexagonal_cells",
           "fibonacci_sphere", "grid_points", "mirror_frame"]

START_KINDS = ("random_box", "sphere_shell", "grid")
FORMATION_KINDS = ("hexagonal_mirror", "grid", "sphere_shell", "antipodal")
ASSIGNMENTS = ("optimal", "index")
MAX_DRAWS = 2000   # random_box: draws per vehicle before giving up


@dataclass(frozen=True)
class FleetStart:
    kind: str
    center: np.ndarray
    size: np.ndarray | None = None      # random_box, m
    radius: float | None = None         # sphere_shell, m
    spacing: float | None = None        # grid, m
    dims: tuple[int, int, int] | None = None  # grid
    min_gap: float = 0.2                # m between bounding spheres
    attitude: str = "random"


@dataclass(frozen=True)
class FleetFormation:
    kind: str
    center: np.ndarray
    spacing: float | None = None        # hexagonal_mirror, grid
    radius: float | None = None         # sphere_shell
    normal: np.ndarray | None = None    # hexagonal_mirror
    dims: tuple[int, int, int] | None = None  # grid


def fibonacci_sphere(count: int, radius: float, center) -> np.ndarray:
    """``count`` nearly uniform points on a sphere (golden-angle spiral), (count, 3)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    return np.asarray(center, float) + radius * np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def grid_points(count: int, spacing: float, center, dims=None) -> np.ndarray:
    """The first ``count`` points of a lattice of ``spacing`` centred on ``center``, (count, 3).

    dims [nx, ny, nz] (default: the smallest cube-like box that holds ``count``), filled
    x fastest, then y, then z.
    """
    if dims is None:
        n = max(1, math.ceil(count ** (1.0 / 3.0) - 1e-9))
        nx = ny = n
        nz = max(1, math.ceil(count / (n * n)))
        dims = (nx, ny, nz)
    nx, ny, nz = dims
    idx = np.arange(count)
    ijk = np.stack([idx % nx, (idx // nx) % ny, idx // (nx * ny)], axis=1).astype(float)
    ijk -= (np.array(dims, float) - 1.0) / 2.0
    return np.asarray(center, float) + spacing * ijk


def hexagonal_cells(count: int) -> np.ndarray:
    """Axial coordinates (q, r) of the first ``count`` hexagonal cells, ring by ring, (count, 2).

    Ring k holds 6k cells; within a ring, cells are ordered by angle from the first
    lattice direction.
    """
    cells: list[tuple[int, int]] = []
    k = 0
    while len(cells) < count:
        ring = []
        for q in range(-k, k + 1):
            for r in range(-k, k + 1):
                s = -q - r
                if max(abs(q), abs(r), abs(s)) == k:
                    ring.append((q, r))
        ring.sort(key=lambda c: _axial_angle(c))
        cells.extend(ring)
        k += 1
    return np.array(cells[:count], dtype=np.int64).reshape(-1, 2)


def _axial_to_plane(q, r, spacing):
    # lattice directions at 30° and 90°: flat-face neighbours of hexagons with corners on ±x
    a1 = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    a2 = np.array([0.0, 1.0])
    return spacing * (np.asarray(q, float)[..., None] * a1 + np.asarray(r, float)[..., None] * a2)


def _axial_angle(c):
    if c == (0, 0):
        return -1.0
    x, y = _axial_to_plane(c[0], c[1], 1.0)
    return (math.atan2(y, x) - math.pi / 6) % (2 * math.pi)


def mirror_frame(normal) -> np.ndarray:
    """Rotation whose z axis is ``normal`` (x: world x made normal to it, or world y)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ n) * n
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    return np.stack([x, y, n], axis=1)


def _given(value, kind: str, name: str):
    """``value``, which a ``kind`` start or formation needs (the loader always sets it)."""
    if value is None:
        raise ValueError(f"{name}: a {kind} needs {name}")
    return value


def _rz(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def start_positions(start: FleetStart, count: int, bound_r: float, obstacles, rng, path: str) -> np.ndarray:
    """Start positions (count, 3) whose bounding spheres are ``min_gap`` apart (and apart from
    the obstacles present at t = 0). Raises ScenarioError naming ``path`` when impossible."""
    obs = [(np.asarray(o.position, float), o.shape.bounding_radius) for o in obstacles if o.appears_at <= 0.0]
    need = 2.0 * bound_r + start.min_gap
    if start.kind == "random_box":
        size = _given(start.size, "random_box start", "size")
        placed = np.empty((count, 3))
        for k in range(count):
            for _ in range(MAX_DRAWS):
                p = start.center + (rng.random(3) - 0.5) * size
                if k and np.min(np.linalg.norm(placed[:k] - p, axis=1)) < need:
                    continue
                if any(np.linalg.norm(p - c) < bound_r + r + start.min_gap for c, r in obs):
                    continue
                placed[k] = p
                break
            else:
                raise ScenarioError(f"could not place vehicle {k + 1} of {count} in a box of size "
                                    f"{list(map(float, size))} with min_gap {start.min_gap} m after "
                                    f"{MAX_DRAWS} draws; enlarge size or lower count or min_gap", f"{path}.size")
        return placed
    if start.kind == "sphere_shell":
        pts = fibonacci_sphere(count, _given(start.radius, "sphere_shell start", "radius"), start.center)
        where = f"{path}.radius"
    else:
        pts = grid_points(count, _given(start.spacing, "grid start", "spacing"), start.center, start.dims)
        where = f"{path}.spacing"
    if count > 1:
        from ..simulation.broadphase import pairs_numpy
        close = pairs_numpy(pts, np.full(count, bound_r), start.min_gap)
        if close.size:
            a, b = close[0]
            gap = np.linalg.norm(pts[a] - pts[b]) - 2 * bound_r
            raise ScenarioError(f"start points {a} and {b} are only {gap:.3g} m apart between bounding spheres "
                                f"(radius {bound_r:.3g} m), less than min_gap {start.min_gap} m; "
                                f"enlarge it or lower count", where)
    for c, r in obs:
        gaps = np.linalg.norm(pts - c, axis=1) - bound_r - r
        if np.any(gaps < start.min_gap):
            k = int(np.argmin(gaps))
            raise ScenarioError(f"start point {k} is within min_gap of an obstacle (bounding-sphere gap "
                                f"{gaps[k]:.3g} m)", where)
    return pts


def start_attitudes(kind: str, count: int, rng) -> np.ndarray:
    """(count, 3, 3): uniform random rotations drawn from ``rng``, or identities."""
    if kind == "identity":
        return np.repeat(np.eye(3)[None], count, axis=0)
    from scipy.spatial.transform import Rotation
    q = rng.normal(size=(count, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Rotation.from_quat(q).as_matrix().reshape(count, 3, 3)


def formation_slots(form: FleetFormation, count: int, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Goal positions (count, 3) and goal attitudes (count, 3, 3) of a formation."""
    center = np.asarray(form.center, float)
    att = np.repeat(np.eye(3)[None], count, axis=0)
    if form.kind == "hexagonal_mirror":
        F = mirror_frame(form.normal if form.normal is not None else [0.0, 0.0, 1.0])
        cells = hexagonal_cells(count)
        xy = _axial_to_plane(cells[:, 0], cells[:, 1], form.spacing)
        pos = center + xy @ F[:, :2].T
        for k, (q, r) in enumerate(cells.tolist()):
            sector = 0
            if (q, r) != (0, 0):
                ang = math.atan2(xy[k, 1], xy[k, 0]) - math.pi / 6
                sector = int(math.floor((ang % (2 * math.pi)) / (math.pi / 3) + 0.5)) % 6
            att[k] = F @ _rz(sector * math.pi / 3)
        return pos, att
    if form.kind == "grid":
        return grid_points(count, _given(form.spacing, "grid formation", "spacing"), center, form.dims), att
    if form.kind == "sphere_shell":
        return fibonacci_sphere(count, _given(form.radius, "sphere_shell formation", "radius"), center), att
    if form.kind == "antipodal":
        return 2.0 * center - starts, att
    raise AssertionError(form.kind)  # pragma: no cover


def assign(starts: np.ndarray, goals: np.ndarray, how: str) -> np.ndarray:
    """perm with vehicle k (start k) going to goal perm[k]."""
    if how == "index" or len(starts) < 2:
        return np.arange(len(starts))
    from scipy.optimize import linear_sum_assignment
    cost = ((starts[:, None, :] - goals[None, :, :]) ** 2).sum(axis=2)
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty(len(starts), np.int64)
    perm[rows] = cols
    return perm
