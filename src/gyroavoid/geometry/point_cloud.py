"""Obstacles from a point cloud: group the points, give each group a distance and a normal.

A depth camera or a lidar returns points on the surfaces it sees, not shapes. The controller
(eqs. 5–8) needs, per obstacle, the distance d from the vehicle and the unit normal n from the
vehicle towards the obstacle. :func:`point_obstacles` makes them from points:

1. **distance to each point** — d_i = signed distance from the vehicle's convex shape (at its
   pose) to point p_i, and u_i the unit direction from the shape's nearest point to p_i
   (GJK against a point, geometry/gjk.py; closed form for a sphere vehicle). Points farther
   than ``max_range`` are dropped.
2. **groups** — points closer than ``link`` to each other are one obstacle (connected
   components of the ``link``-neighbour graph, scipy cKDTree). ``link`` must exceed the
   sensor's point spacing on a surface, and should stay below the gaps the vehicle must fly
   through (a gap narrower than ``link`` joins its two sides into one obstacle).
3. **distance and normal of a group** — d = min_i d_i (the nearest point), and
   n = Σ w_i u_i / ‖Σ w_i u_i‖ with w_i = exp(−(d_i − d)/τ), τ = ``softness``. The plain
   nearest-point normal jumps where the nearest point changes; the weighted one is a
   continuous function of the vehicle's position, and both tend to the surface normal as the
   spacing h → 0 with τ ∝ h.

Accuracy for a surface sampled with covering radius h (every surface point within h of a
sample): the true distance d* satisfies d* ≤ d ≤ d* + h (the sample nearest to the true
nearest point is at most h farther), and for a flat patch the nearest-point direction is within
atan(h / d*) of the true normal. tests/test_point_cloud.py checks d and n against the exact
primitive at decreasing h. A group is one obstacle: a concave group (an L or U of points) gives
one term whose normal turns smoothly between its walls, not two terms that can cancel (see
docs/meshes.md, concave corners).
"""
from __future__ import annotations

import math

import numpy as np

from .shapes import SHAPE_SPHERE, ConvexHull, Shape, Sphere

__all__ = ["point_distances", "group_points", "point_obstacles"]

_POINT_RADIUS = 1e-6   # m, the point is measured as a sphere this small (its radius is added back)


def point_distances(shape: Shape, position, rotation, points, verts=None) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (P,) m from ``shape`` at (position (3,), rotation (3, 3)) to each of
    ``points`` (P, 3) world, and the unit directions (P, 3) from the shape's nearest point to
    each point (the normal of eq. 8 for that point)."""
    p = np.ascontiguousarray(np.asarray(points, float).reshape(-1, 3))
    x = np.asarray(position, float).reshape(3)
    if p.shape[0] == 0:
        return np.zeros(0), np.zeros((0, 3))
    if isinstance(shape, Sphere):
        rel = p - x
        r = np.linalg.norm(rel, axis=1)
        u = rel / np.maximum(r, 1e-300)[:, None]
        u[r < 1e-300] = (1.0, 0.0, 0.0)
        return r - shape.radius, u
    from .gjk import convex_signed_distance
    prm = shape.params()
    if isinstance(shape, ConvexHull):   # SHAPE_CONVEX: its own vertex table, rows 0…P−1
        verts = np.asarray(shape.points, float)
        prm = np.array([0.0, float(len(verts)), 0.0, 0.0])
    d, n, _, _ = convex_signed_distance(shape.kind, prm, x, np.asarray(rotation, float),
                                        SHAPE_SPHERE, np.array([_POINT_RADIUS, 0.0, 0.0, 0.0]), p, np.eye(3),
                                        verts)
    return d + _POINT_RADIUS, n


def group_points(points, link: float) -> tuple[np.ndarray, int]:
    """Connected components of the graph joining points closer than ``link`` (m).
    Returns (labels (P,) int in 0…G−1, G)."""
    p = np.asarray(points, float).reshape(-1, 3)
    if p.shape[0] == 0:
        return np.zeros(0, np.int64), 0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pairs = cKDTree(p).query_pairs(float(link), output_type="ndarray")
    n = p.shape[0]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else \
        coo_matrix((n, n))
    count, labels = connected_components(g, directed=False)
    return labels.astype(np.int64), int(count)


def point_obstacles(shape: Shape, position, rotation, points, *, link: float, softness: float,
                    max_range: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """(distances (G,) m, normals (G, 3)) of the groups of ``points`` (P, 3) world, seen from
    ``shape`` at (position, rotation): the module's steps 1–3. ``link`` m > 0 groups points;
    ``softness`` τ m > 0 weights the normal; points with d_i ≥ ``max_range`` are dropped.
    Raises ValueError for non-finite points or parameters."""
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points: must be an (N, 3) array, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points: must be finite numbers")
    for name, val in (("link", link), ("softness", softness)):
        if not (math.isfinite(val) and val > 0):
            raise ValueError(f"{name}: must be a finite number > 0, got {val!r}")
    d, u = point_distances(shape, position, rotation, p)
    keep = d < max_range
    p, d, u = p[keep], d[keep], u[keep]
    labels, G = group_points(p, link)
    dist = np.zeros(G)
    normals = np.zeros((G, 3))
    for g in range(G):
        m = labels == g
        dg, ug = d[m], u[m]
        dmin = float(dg.min())
        w = np.exp(-(dg - dmin) / softness)
        n = w @ ug
        nn = float(np.linalg.norm(n))
        dist[g] = dmin
        normals[g] = n / nn if nn > 1e-12 else ug[int(np.argmin(dg))]
    return dist, normals
