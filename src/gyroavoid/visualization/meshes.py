"""Triangle meshes of shapes placed in the world, for drawing.

:func:`shape_mesh` asks a shape for its mesh in its own frame (``Shape.surface_mesh``, built
with :mod:`gyroavoid.geometry.surface`; every registered shape type has one, so a shape added
through :func:`gyroavoid.geometry.register_shape` is drawn like the built-in ones), places it
with a position and a rotation (local → world) and returns a :class:`Mesh`: vertices on the
shape's surface, outward-oriented triangles, the sharp edges (box and hull edges, cylinder
rims) and a coarse wireframe. The same arrays feed matplotlib
(``Poly3DCollection(mesh.polygons())``) and plotly (``go.Mesh3d(**mesh.plotly_kwargs())``).
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.shapes import Shape
from ..geometry.surface import Mesh

__all__ = ["Mesh", "shape_mesh", "sphere_wireframe", "silhouette_edges"]


def shape_mesh(shape: Shape, position=(0.0, 0.0, 0.0), rotation=None, resolution: int = 24) -> Mesh:
    """Mesh of ``shape`` placed at ``position`` (3,) with ``rotation`` (3, 3), local → world.

    ``resolution`` is the number of points around curved surfaces (at least 6); polytopes
    ignore it. TypeError for anything that is not a :class:`~gyroavoid.geometry.shapes.Shape`.
    """
    if not isinstance(shape, Shape):
        raise TypeError(f"shape_mesh: no mesh for {type(shape).__name__} (not a gyroavoid.geometry.Shape)")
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


# ----------------------------------------------------------------------------- cache


_CACHE: dict = {}
_CACHE_SIZE = 256


def _local_mesh(shape: Shape, resolution: int) -> Mesh:
    """The shape's own mesh, cached by (class, shape, resolution): shapes are frozen dataclasses
    that compare by their numbers (a shape that cannot be hashed is meshed every time)."""
    try:
        key = (type(shape), shape, resolution)
        m = _CACHE.get(key)
    except TypeError:
        return _frozen(shape.surface_mesh(resolution))
    if m is None:
        m = _frozen(shape.surface_mesh(resolution))
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = m
    return m


def _frozen(m: Mesh) -> Mesh:
    for a in (m.vertices, m.triangles, m.edges, m.wire):
        a.setflags(write=False)
    return m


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
