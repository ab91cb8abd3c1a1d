"""Triangle meshes of the convex shapes of :mod:`gyroavoid.geometry.shapes`, for drawing.

:func:`shape_mesh` places a shape with a position and a rotation (local → world) and returns
a :class:`Mesh`: vertices on the shape's surface, outward-oriented triangles, the sharp
edges (box and hull edges, cylinder rims) and a coarse wireframe. The same arrays feed
matplotlib (``Poly3DCollection(mesh.polygons())``) and plotly
(``go.Mesh3d(**mesh.plotly_kwargs())``).

Curved surfaces (sphere, ellipsoid, capsule, cylinder side) are surfaces of revolution
about local z sampled with ``resolution`` points around and about ``resolution / 2``
rings from pole to pole; every vertex lies exactly on the surface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, HalfSpace, Shape, Sphere

__all__ = ["Mesh", "shape_mesh", "sphere_wireframe", "silhouette_edges"]


@dataclass(frozen=True, eq=False)
class Mesh:
    """A closed triangle mesh in world coordinates (m).

    vertices (V, 3) float; triangles (F, 3) int, counter-clockwise seen from outside (normals
    point outwards); edges (E, 2) int vertex pairs of the sharp edges (empty for smooth
    shapes); wire (W, 2) int vertex pairs of a coarse wireframe (the sharp edges for
    polytopes, a few rings and meridians for curved shapes).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    wire: np.ndarray

    def polygons(self) -> np.ndarray:
        """(F, 3, 3) triangle corner coordinates, for matplotlib's Poly3DCollection."""
        return self.vertices[self.triangles]

    def edge_segments(self) -> np.ndarray:
        """(E, 2, 3) end points of the sharp edges, for Line3DCollection."""
        return self.vertices[self.edges]

    def wire_segments(self) -> np.ndarray:
        """(W, 2, 3) end points of the wireframe segments."""
        return self.vertices[self.wire]

    def normals(self) -> np.ndarray:
        """(F, 3) unit outward normals of the triangles."""
        p = self.polygons()
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

    def plotly_kwargs(self) -> dict:
        """``x, y, z, i, j, k`` for ``plotly.graph_objects.Mesh3d``."""
        v, f = self.vertices, self.triangles
        return {"x": v[:, 0], "y": v[:, 1], "z": v[:, 2], "i": f[:, 0], "j": f[:, 1], "k": f[:, 2]}

    def transformed(self, position, rotation) -> Mesh:
        """The same mesh moved by ``x ↦ R x + p``."""
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        p = np.asarray(position, dtype=float).reshape(3)
        return Mesh(self.vertices @ R.T + p, self.triangles, self.edges, self.wire)


def shape_mesh(shape: Shape, position=(0.0, 0.0, 0.0), rotation=None, resolution: int = 24) -> Mesh:
    """Mesh of ``shape`` placed at ``position`` (3,) with ``rotation`` (3, 3), local → world.

    ``resolution`` is the number of points around curved surfaces (at least 6); polytopes
    ignore it.
    """
    local = _local_mesh(shape, max(int(resolution), 6))
    R = np.eye(3) if rotation is None else rotation
    return local.transformed(position, R)


def sphere_wireframe(center, radius: float, n_rings: int = 3, n_meridians: int = 4,
                     resolution: int = 48) -> np.ndarray:
    """(S, 2, 3) segments of a latitude/longitude wireframe sphere (e.g. a detection range)."""
    c = np.asarray(center, dtype=float).reshape(3)
    phi = np.linspace(0.0, 2.0 * math.pi, resolution + 1)
    lines = []
    for k in range(1, n_rings + 1):                       # latitude circles
        th = math.pi * k / (n_rings + 1)
        z = radius * math.cos(th)
        rho = radius * math.sin(th)
        lines.append(np.stack([rho * np.cos(phi), rho * np.sin(phi), np.full_like(phi, z)], 1))
    for k in range(n_meridians):                          # great circles through the poles
        a = math.pi * k / n_meridians
        lines.append(np.stack([radius * np.sin(phi) * math.cos(a), radius * np.sin(phi) * math.sin(a),
                               radius * np.cos(phi)], 1))
    segs = [np.stack([ln[:-1], ln[1:]], 1) for ln in lines]
    return np.concatenate(segs) + c


# ----------------------------------------------------------------------------- builders


_CACHE: dict = {}
_CACHE_SIZE = 256


def _cache_key(shape: Shape, resolution: int):
    # keyed by type and numbers, not by the shape object: shapes' == is not reliable for
    # every subclass (ConvexHull compares equal to any other hull)
    if not isinstance(shape, (Sphere, Ellipsoid, Capsule, Cylinder, Box, ConvexHull, HalfSpace)):
        raise TypeError(f"shape_mesh: no mesh for {type(shape).__name__}")
    if isinstance(shape, ConvexHull):
        pts = np.ascontiguousarray(shape.points, dtype=float)
        return ("convex", pts.shape, pts.tobytes())
    return (type(shape).__name__, tuple(np.asarray(shape.params(), float).tolist()), resolution)


def _local_mesh(shape: Shape, resolution: int) -> Mesh:
    key = _cache_key(shape, resolution)
    m = _CACHE.get(key)
    if m is None:
        m = _build_local_mesh(shape, resolution)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = m
    return m


def _build_local_mesh(shape: Shape, resolution: int) -> Mesh:
    if isinstance(shape, Sphere):
        m = _revolution(*_sphere_profile(shape.radius, resolution), resolution, wire_every=_wire_step(resolution))
    elif isinstance(shape, Ellipsoid):
        m = _revolution(*_sphere_profile(1.0, resolution), resolution, wire_every=_wire_step(resolution))
        m = Mesh(m.vertices * np.asarray(shape.radii), m.triangles, m.edges, m.wire)
    elif isinstance(shape, Capsule):
        m = _revolution(*_capsule_profile(shape.radius, 0.5 * shape.length, resolution), resolution,
                        wire_every=_wire_step(resolution))
    elif isinstance(shape, Cylinder):
        r, hl = shape.radius, 0.5 * shape.length
        m = _revolution(np.array([r, r]), np.array([hl, -hl]), hl, -hl, resolution,
                        sharp_rings=(0, 1), wire_every=_wire_step(resolution))
    elif isinstance(shape, Box):
        m = _polytope(shape.vertices())
    elif isinstance(shape, ConvexHull):
        m = _polytope(np.asarray(shape.points, dtype=float))
    elif isinstance(shape, HalfSpace):       # unbounded: a thin square patch of side ``extent``
        m = _polytope(shape.vertices())
    else:
        raise TypeError(f"shape_mesh: no mesh for {type(shape).__name__}")
    for a in (m.vertices, m.triangles, m.edges, m.wire):
        a.setflags(write=False)
    return m


def _wire_step(resolution: int) -> int:
    return max(1, resolution // 8)


def _sphere_profile(r: float, resolution: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(ring radii, ring heights, north pole z, south pole z) of a sphere of radius r, m."""
    n_lat = max(resolution // 2, 3)
    th = math.pi * np.arange(1, n_lat) / n_lat
    return r * np.sin(th), r * np.cos(th), r, -r


def _capsule_profile(r: float, hl: float, resolution: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(ring radii, ring heights, north pole z, south pole z) of a capsule (radius r, half core hl), m."""
    n_half = max(resolution // 4, 2)
    th_top = 0.5 * math.pi * np.arange(1, n_half + 1) / n_half          # (0, π/2]
    th_bot = 0.5 * math.pi + 0.5 * math.pi * np.arange(0, n_half) / n_half  # [π/2, π)
    rho = np.concatenate([r * np.sin(th_top), r * np.sin(th_bot)])
    z = np.concatenate([hl + r * np.cos(th_top), -hl + r * np.cos(th_bot)])
    return rho, z, hl + r, -hl - r


def _revolution(rho, z, z_north, z_south, n_lon, sharp_rings=(), wire_every=1) -> Mesh:
    """Surface of revolution about z: rings (rho[k], z[k]) from top to bottom, closed by a
    vertex on the axis at z_north and one at z_south."""
    rho = np.asarray(rho, float)
    z = np.asarray(z, float)
    n_r = len(rho)
    phi = 2.0 * math.pi * np.arange(n_lon) / n_lon
    ring = np.stack([np.cos(phi), np.sin(phi)], 1)
    verts = np.empty((n_r * n_lon + 2, 3))
    for k in range(n_r):
        verts[k * n_lon:(k + 1) * n_lon, :2] = rho[k] * ring
        verts[k * n_lon:(k + 1) * n_lon, 2] = z[k]
    north, south = n_r * n_lon, n_r * n_lon + 1
    verts[north] = (0.0, 0.0, z_north)
    verts[south] = (0.0, 0.0, z_south)

    j = np.arange(n_lon)
    jn = (j + 1) % n_lon
    fans = [np.stack([np.full(n_lon, north), j, jn], 1)]                     # top fan
    for k in range(n_r - 1):
        a, b = k * n_lon + j, k * n_lon + jn
        c, d = (k + 1) * n_lon + j, (k + 1) * n_lon + jn
        fans.append(np.stack([a, c, d], 1))
        fans.append(np.stack([a, d, b], 1))
    last = (n_r - 1) * n_lon
    fans.append(np.stack([np.full(n_lon, south), last + jn, last + j], 1))  # bottom fan
    tris = _orient_outward(verts, np.concatenate(fans).astype(np.int64), np.zeros(3))

    rings = [np.stack([k * n_lon + j, k * n_lon + jn], 1) for k in sharp_rings]
    edges = np.concatenate(rings).astype(np.int64) if rings else np.zeros((0, 2), np.int64)
    lines = []
    for k in sorted(set(range(0, n_r, max(1, (n_r + 3) // 4))) | set(sharp_rings)):  # a few rings
        lines.append(np.stack([k * n_lon + j, k * n_lon + jn], 1))
    for m in range(0, n_lon, max(1, wire_every * 2)):                        # a few meridians
        col = [north] + [k * n_lon + m for k in range(n_r)] + [south]
        lines.append(np.stack([col[:-1], col[1:]], 1))
    wire = np.concatenate(lines).astype(np.int64)
    return Mesh(verts, tris, edges, wire)


def _polytope(points: np.ndarray) -> Mesh:
    from scipy.spatial import ConvexHull as _Hull

    hull = _Hull(points)
    used = np.unique(hull.simplices)
    remap = -np.ones(len(points), np.int64)
    remap[used] = np.arange(len(used))
    verts = points[used].astype(float)
    tris = remap[hull.simplices].astype(np.int64)
    tris = _orient_outward(verts, tris, verts.mean(axis=0))
    edges = _sharp_edges(verts, tris)
    return Mesh(verts, tris, edges, edges)


def _orient_outward(verts, tris, interior) -> np.ndarray:
    """Flip triangles whose normal points towards ``interior`` (valid for convex meshes)."""
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    inward = np.einsum("ij,ij->i", n, p.mean(axis=1) - interior) < 0
    tris = tris.copy()
    tris[inward] = tris[inward][:, ::-1]
    return tris


def _sharp_edges(verts, tris, min_angle_deg: float = 1.0) -> np.ndarray:
    """Vertex pairs shared by two triangles whose normals differ by more than min_angle_deg."""
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    face = np.tile(np.arange(len(tris)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, face = key[order], face[order]
    same = np.all(key[1:] == key[:-1], axis=1)
    i = np.nonzero(same)[0]
    cosang = np.einsum("ij,ij->i", n[face[i]], n[face[i + 1]])
    sharp = cosang < math.cos(math.radians(min_angle_deg))
    return key[i[sharp]].astype(np.int64).reshape(-1, 2)


def silhouette_edges(mesh: Mesh, view_dir) -> np.ndarray:
    """(S, 2) vertex pairs on the outline of the mesh seen along ``view_dir`` (towards the
    viewer): the edges between a triangle facing the viewer and one facing away."""
    v = np.asarray(view_dir, dtype=float).reshape(3)
    f = mesh.triangles
    p = mesh.vertices[f]
    front = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]) @ v > 0.0
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    face = np.tile(np.arange(len(f)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, face = key[order], face[order]
    i = np.nonzero(np.all(key[1:] == key[:-1], axis=1))[0]
    outline = front[face[i]] != front[face[i + 1]]
    return key[i[outline]].astype(np.int64).reshape(-1, 2)
