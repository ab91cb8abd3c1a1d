"""Triangle meshes of shapes in their own frame, for drawing (m).

:class:`Mesh` holds vertices on the surface, outward-oriented triangles, the sharp edges and
a coarse wireframe; the builders make the meshes of the built-in shapes (each shape's
``surface_mesh``, geometry/shapes.py) and of new ones: :func:`revolution_mesh` for a surface of
revolution about local z (sphere, ellipsoid, capsule, cylinder, cone), :func:`polytope_mesh`
for the convex hull of points (box, convex hull). Curved surfaces are sampled with
``resolution`` points around and about ``resolution / 2`` rings from pole to pole; every vertex
lies exactly on the surface. Placing and caching them is visualization/meshes.py's job.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Mesh", "revolution_mesh", "polytope_mesh", "sphere_profile", "capsule_profile", "wire_step"]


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


def wire_step(resolution: int) -> int:
    return max(1, resolution // 8)


def sphere_profile(r: float, resolution: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(ring radii, ring heights, north pole z, south pole z) of a sphere of radius r, m."""
    n_lat = max(resolution // 2, 3)
    th = math.pi * np.arange(1, n_lat) / n_lat
    return r * np.sin(th), r * np.cos(th), r, -r


def capsule_profile(r: float, hl: float, resolution: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(ring radii, ring heights, north pole z, south pole z) of a capsule (radius r, half core hl), m."""
    n_half = max(resolution // 4, 2)
    th_top = 0.5 * math.pi * np.arange(1, n_half + 1) / n_half          # (0, π/2]
    th_bot = 0.5 * math.pi + 0.5 * math.pi * np.arange(0, n_half) / n_half  # [π/2, π)
    rho = np.concatenate([r * np.sin(th_top), r * np.sin(th_bot)])
    z = np.concatenate([hl + r * np.cos(th_top), -hl + r * np.cos(th_bot)])
    return rho, z, hl + r, -hl - r


def revolution_mesh(rho, z, z_north, z_south, n_lon, sharp_rings=(), wire_every=1) -> Mesh:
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
    tris = orient_outward(verts, np.concatenate(fans).astype(np.int64), np.zeros(3))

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


def polytope_mesh(points: np.ndarray) -> Mesh:
    from scipy.spatial import ConvexHull as _Hull

    hull = _Hull(points)
    used = np.unique(hull.simplices)
    remap = -np.ones(len(points), np.int64)
    remap[used] = np.arange(len(used))
    verts = points[used].astype(float)
    tris = remap[hull.simplices].astype(np.int64)
    tris = orient_outward(verts, tris, verts.mean(axis=0))
    edges = sharp_edges(verts, tris)
    return Mesh(verts, tris, edges, edges)


def orient_outward(verts, tris, interior) -> np.ndarray:
    """Flip triangles whose normal points towards ``interior`` (valid for convex meshes)."""
    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    inward = np.einsum("ij,ij->i", n, p.mean(axis=1) - interior) < 0
    tris = tris.copy()
    tris[inward] = tris[inward][:, ::-1]
    return tris


def sharp_edges(verts, tris, min_angle_deg: float = 1.0) -> np.ndarray:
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
