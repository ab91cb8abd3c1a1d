"""How a vehicle is drawn: its body from its geometry, with its attitude visible.

:func:`vehicle_glyph` turns a scene vehicle (:class:`~gyroavoid.simulation.scene_io.SceneVehicle`)
into a :class:`Glyph` in the body frame (lengths m):

- a **multirotor** (a vehicle with ``rotor_positions``): a hub, one arm from the hub to each
  rotor and a flat disc of ``rotor_radius`` per rotor; the first rotor's disc is coloured apart
  (for the "+" quadrotor it sits on body +x, the heading). Its collision sphere (the
  vehicle's ``shape``, a bounding sphere) is kept in :attr:`Glyph.collision` for an optional
  wireframe, never drawn as the body;
- any other vehicle (the satellite's cube, a mirror segment's hexagonal prism): its shape;
- for every vehicle its **body axes** (x red, y green, z blue), 1.35 bounding radii long, so
  the attitude is readable at every drawn instant even for round bodies.

:meth:`Glyph.place` gives the world coordinates at a pose ``x ↦ R x + p`` (R body → world).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.shapes import Box, Cylinder, Shape
from ..simulation.scene_io import plus_rotor_layout
from .meshes import Mesh, shape_mesh

__all__ = ["Glyph", "GlyphPart", "vehicle_glyph", "plus_layout", "AXIS_COLORS", "ROLE_COLORS"]

AXIS_COLORS = ("#d62728", "#2ca02c", "#1f4fd6")    # body x, y, z
ROLE_COLORS = {"rotor": "#4a4a4a", "front-rotor": "#d9480f", "arm": "#2b2b2b", "hub": None}   # None: vehicle colour


plus_layout = plus_rotor_layout   # rotor 1 on body +x, 2 on -y, 3 on -x, 4 on +y (eq. 15)


@dataclass(frozen=True, eq=False)
class GlyphPart:
    """One solid part of a glyph: a mesh in the body frame and its role
    (``body``, ``hub``, ``arm``, ``rotor``, ``front-rotor``)."""

    mesh: Mesh
    role: str


@dataclass(frozen=True, eq=False)
class Glyph:
    """A vehicle's drawing in its body frame.

    parts: the solid parts; axes: (3, 2, 3) body-axis segments (origin → L e_i), m;
    collision: the collision shape when it is not the drawn body (a multirotor's sphere), else None;
    kind: ``"multirotor"`` or ``"body"``.
    """

    parts: tuple[GlyphPart, ...]
    axes: np.ndarray
    collision: Shape | None
    kind: str
    axis_length: float

    def vertices(self) -> np.ndarray:
        """(V, 3) every part's vertices, concatenated in part order (body frame)."""
        return np.concatenate([p.mesh.vertices for p in self.parts])

    def triangles(self) -> np.ndarray:
        """(F, 3) triangles indexing :meth:`vertices`."""
        out, off = [], 0
        for p in self.parts:
            out.append(p.mesh.triangles + off)
            off += len(p.mesh.vertices)
        return np.concatenate(out)

    def part_of_triangle(self) -> np.ndarray:
        """(F,) index into :attr:`parts` of each triangle of :meth:`triangles`."""
        return np.concatenate([np.full(len(p.mesh.triangles), k) for k, p in enumerate(self.parts)])

    def place(self, position, rotation) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates at pose (position (3,) m, rotation (3, 3) body → world):
        (vertices (V, 3), axes (3, 2, 3))."""
        R = np.asarray(rotation, dtype=float).reshape(3, 3)
        p = np.asarray(position, dtype=float).reshape(3)
        return self.vertices() @ R.T + p, self.axes @ R.T + p


def _aligned(direction) -> np.ndarray:
    """A rotation taking local +x to ``direction`` (3,), keeping local z as close to +z as possible."""
    d = np.asarray(direction, dtype=float)
    d = d / max(np.linalg.norm(d), 1e-300)
    up = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.95 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, d)
    y /= np.linalg.norm(y)
    z = np.cross(d, y)
    return np.column_stack([d, y, z])


def vehicle_glyph(vehicle, resolution: int = 16) -> Glyph:
    """The glyph of ``vehicle`` (a SceneVehicle, or anything with ``shape`` and optional
    ``rotor_positions`` (n, 3) m and ``rotor_radius`` m). ``resolution``: points around
    curved parts (rotor discs, round bodies)."""
    shape = vehicle.shape
    r = float(shape.bounding_radius)
    L = 1.35 * r
    axes = np.stack([np.zeros((3, 3)), L * np.eye(3)], axis=1)           # (3, 2, 3)
    rotors = getattr(vehicle, "rotor_positions", None)
    if rotors is None or len(rotors) == 0:
        return Glyph((GlyphPart(shape_mesh(shape, resolution=resolution), "body"),), axes, None, "body", L)
    rotors = np.asarray(rotors, dtype=float).reshape(-1, 3)
    rr = float(getattr(vehicle, "rotor_radius", None) or 0.35 * r)
    arm = float(np.median(np.linalg.norm(rotors, axis=1)))
    hub = max(0.45 * arm, 0.6 * rr)
    parts = [GlyphPart(shape_mesh(Box((hub, hub, 0.35 * hub))), "hub")]
    w = max(0.09 * arm, 0.02 * r)
    for k, q in enumerate(rotors):
        n = float(np.linalg.norm(q))
        if n > 1e-9:
            R = _aligned(q)
            parts.append(GlyphPart(shape_mesh(Box((n, w, 0.6 * w)), 0.5 * q, R), "arm"))
    disc = Cylinder(rr, max(0.06 * rr, 0.004))
    for k, q in enumerate(rotors):
        parts.append(GlyphPart(shape_mesh(disc, q + np.array([0.0, 0.0, 0.5 * w]), resolution=max(resolution, 16)),
                               "front-rotor" if k == 0 else "rotor"))
    return Glyph(tuple(parts), axes, shape, "multirotor", L)


def part_rgba(role: str, body_rgba, alpha: float = 0.95) -> tuple:
    """The colour of a part of the given role (body and hub in the vehicle's colour)."""
    from matplotlib.colors import to_rgba

    c = ROLE_COLORS.get(role)
    return to_rgba(body_rgba if c is None else c, alpha)


def heading_deg(rotation) -> float:
    """Yaw of body +x in the world x-y plane, degrees (for labels)."""
    R = np.asarray(rotation, dtype=float)
    return math.degrees(math.atan2(R[1, 0], R[0, 0]))
