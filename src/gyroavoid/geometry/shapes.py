"""Convex shapes for vehicles and obstacles: the declared interface :class:`Shape` and the
built-in shapes.

A shape is described in its own frame (centred at the origin; cylinders and capsules
along local z). Where it sits is a separate :class:`Pose`. For the compiled kernels a
shape is packed as an integer ``kind`` and four floats ``params`` (see ``SHAPE_*``); a
convex hull's points go into the vertex table of the world it is packed in
(``simulation/world.py``, ``vertex_table``), and its params say where. A shape of kind
:data:`SHAPE_COAL` has no distance in the compiled loop: coal measures its pairs from
:meth:`Shape.to_coal`. Which shape types exist, and how files name them, is the registry's
(geometry/shape_registry.py). All lengths are metres.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from ..checks import positive, sized
from .surface import Mesh, capsule_profile, polytope_mesh, revolution_mesh, sphere_profile, wire_step

__all__ = [
    "SHAPE_SPHERE", "SHAPE_BOX", "SHAPE_CYLINDER", "SHAPE_CAPSULE", "SHAPE_ELLIPSOID", "SHAPE_CONVEX",
    "Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexHull", "Pose", "hexagonal_prism",
    "HalfSpace", "SHAPE_HALFSPACE", "SHAPE_COAL",
]

SHAPE_SPHERE = 0     # params: radius
SHAPE_BOX = 1        # params: half extents hx, hy, hz
SHAPE_CYLINDER = 2   # params: radius, half length (along z)
SHAPE_CAPSULE = 3    # params: radius, half length of the core segment (along z)
SHAPE_ELLIPSOID = 4  # params: semi-axes a, b, c
SHAPE_CONVEX = 5     # params: first row and number of rows of its points in the world's vertex table
                     # (set when a world is packed; ConvexHull.params() gives zeros), geometry/gjk.py
SHAPE_HALFSPACE = 6  # params: none; the half-space z <= 0 of its own frame (a ground plane)
SHAPE_COAL = -1      # params: unused; no distance in the compiled loop: coal measures it (to_coal())


@dataclass(frozen=True)
class Shape(ABC):
    """The declared interface of a shape (an obstacle or a vehicle's body), in its own frame, m.

    A shape is a frozen dataclass whose fields are its numbers; a new shape type subclasses
    this class and is registered once (:func:`gyroavoid.geometry.register_shape`). Contract:

    - ``type_name`` (class attribute): its ``type`` in scenario files and scene.json;
      ``table_fields``: its required table keys and their kinds (``"number"``, ``"vector3"``,
      ``"points"``, geometry/shape_registry.py), ``optional_fields`` the optional ones; the
      class is built with them as keyword arguments and checks them in ``__post_init__``
      (raising ValueError/ScenarioError whose message starts with the field name);
    - :meth:`to_dict`: ``{"type": type_name, field: value, ...}``, JSON-ready; building the
      class from it gives an equal shape (the TOML/JSON round trip);
    - distance: ``kind`` and :meth:`params` (4 floats) are what the compiled loop measures:
      a built-in ``SHAPE_*`` kind has closed forms or GJK/EPA there (geometry/distance_kernels.py,
      geometry/gjk.py); :data:`SHAPE_COAL` (the default) has none, and every pair with the
      shape is measured by coal from :meth:`to_coal` (a coal collision geometry of the same
      shape in the same frame), from Python between compiled periods;
    - :attr:`bounding_radius` (finite for an obstacle the broad phase sees; +inf only for the
      half-space) and :attr:`inner_radius`, m;
    - :meth:`contains`: inside test of points given in the shape's frame;
    - :meth:`surface_mesh`: the triangle mesh it is drawn with, in its own frame;
    - ``vehicle_body_error`` (class attribute): "" when a vehicle may have this shape, else the
      reason it may not (the half-space: unbounded).
    """

    kind: ClassVar[int] = SHAPE_COAL
    type_name: ClassVar[str] = "shape"
    table_fields: ClassVar[dict[str, str]] = {}
    optional_fields: ClassVar[dict[str, str]] = {}
    vehicle_body_error: ClassVar[str] = ""

    def params(self) -> np.ndarray:
        """Kernel parameters, shape (4,) (zeros for a shape of kind SHAPE_COAL)."""
        return np.zeros(4)

    @abstractmethod
    def to_coal(self) -> Any:
        """A new coal collision geometry of this shape, in the same frame."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius of the smallest origin-centred sphere containing the shape, m."""

    @property
    def inner_radius(self) -> float:
        """A lower bound of the support function over all directions, m: every plane through the
        origin has the shape on both sides at least this far (the inradius about the origin; 0
        when not known). Used with :attr:`bounding_radius` to bound a vehicle's reach
        (control/goal_release.py)."""
        return 0.0

    def vertices(self) -> np.ndarray | None:
        """Vertices for polytopes (box, convex hull), shape (V, 3); None for curved shapes."""
        return None

    @abstractmethod
    def contains(self, points: np.ndarray) -> np.ndarray:
        """(P,) bool: which of the points (P, 3), given in the shape's frame (m), lie inside or
        on the shape."""

    @abstractmethod
    def surface_mesh(self, resolution: int) -> Mesh:
        """The mesh the shape is drawn with, in its own frame (``resolution``: points around
        curved surfaces, at least 6; geometry/surface.py has the builders)."""

    def to_dict(self) -> dict[str, Any]:
        """``{"type": type_name, field: value, ...}`` with JSON values (arrays as lists)."""
        out: dict[str, Any] = {"type": self.type_name}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = np.asarray(v, float).tolist() if isinstance(v, (tuple, list, np.ndarray)) else v
        return out


@dataclass(frozen=True)
class Sphere(Shape):
    radius: float  # m
    kind: ClassVar[int] = SHAPE_SPHERE
    type_name: ClassVar[str] = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "radius", positive(self.radius, "radius"))

    table_fields: ClassVar[dict[str, str]] = {"radius": "number"}

    def params(self):
        return np.array([self.radius, 0.0, 0.0, 0.0])

    def to_coal(self):
        import coal
        return coal.Sphere(self.radius)

    @property
    def bounding_radius(self):
        return self.radius

    @property
    def inner_radius(self):
        return self.radius

    def contains(self, points):
        q = np.asarray(points, float)
        return np.einsum("ij,ij->i", q, q) <= self.radius ** 2

    def surface_mesh(self, resolution):
        return revolution_mesh(*sphere_profile(self.radius, resolution), resolution, wire_every=wire_step(resolution))


@dataclass(frozen=True)
class HalfSpace(Shape):
    """The half-space z ≤ 0 of the obstacle's frame: a ground plane through the obstacle's position,
    its outward normal the obstacle attitude's z axis. Convex, so the avoidance guarantee holds.

    ``extent`` (m) only sizes the square patch drawn for it in figures (the shape is unbounded;
    its bounding radius is +inf). Measured in the kernels against a sphere (closed form), by coal
    otherwise.
    """
    extent: float = 10.0
    kind: ClassVar[int] = SHAPE_HALFSPACE
    type_name: ClassVar[str] = "halfspace"
    optional_fields: ClassVar[dict[str, str]] = {"extent": "number"}
    vehicle_body_error: ClassVar[str] = "a vehicle cannot be a half-space (it is unbounded); use it as an obstacle"

    def __post_init__(self):
        object.__setattr__(self, "extent", positive(self.extent, "extent"))

    def params(self):
        return np.zeros(4)

    def to_coal(self):
        import coal
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)

    @property
    def bounding_radius(self):
        return math.inf

    def vertices(self):
        h = 0.5 * self.extent
        return np.array([[sx * h, sy * h, z] for sx in (-1, 1) for sy in (-1, 1) for z in (-0.01, 0.0)])

    def contains(self, points):
        return np.asarray(points, float)[:, 2] <= 0.0

    def surface_mesh(self, resolution):   # unbounded: a thin square patch of side ``extent``
        return polytope_mesh(self.vertices())


@dataclass(frozen=True)
class Box(Shape):
    size: tuple[float, float, float]  # full side lengths lx, ly, lz, m
    kind: ClassVar[int] = SHAPE_BOX
    type_name: ClassVar[str] = "box"
    table_fields: ClassVar[dict[str, str]] = {"size": "vector3"}

    def __post_init__(self):
        s = tuple(positive(v, f"size[{i}]") for i, v in enumerate(sized(self.size, "size", 3)))
        object.__setattr__(self, "size", s)

    def params(self):
        return np.array([0.5 * self.size[0], 0.5 * self.size[1], 0.5 * self.size[2], 0.0])

    def to_coal(self):
        import coal
        return coal.Box(*self.size)

    @property
    def bounding_radius(self):
        return 0.5 * float(np.linalg.norm(self.size))

    @property
    def inner_radius(self):
        return 0.5 * min(self.size)

    def vertices(self):
        h = 0.5 * np.asarray(self.size)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        return signs * h

    def contains(self, points):
        return np.all(np.abs(np.asarray(points, float)) <= 0.5 * np.asarray(self.size), axis=1)

    def surface_mesh(self, resolution):
        return polytope_mesh(self.vertices())


@dataclass(frozen=True)
class Cylinder(Shape):
    radius: float  # m
    length: float  # full length along local z, m
    kind: ClassVar[int] = SHAPE_CYLINDER
    type_name: ClassVar[str] = "cylinder"
    table_fields: ClassVar[dict[str, str]] = {"radius": "number", "length": "number"}

    def __post_init__(self):
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "length", positive(self.length, "length"))

    def params(self):
        return np.array([self.radius, 0.5 * self.length, 0.0, 0.0])

    def to_coal(self):
        import coal
        return coal.Cylinder(self.radius, self.length)

    @property
    def bounding_radius(self):
        return math.hypot(self.radius, 0.5 * self.length)

    @property
    def inner_radius(self):
        return min(self.radius, 0.5 * self.length)

    def contains(self, points):
        q = np.asarray(points, float)
        return (q[:, 0] ** 2 + q[:, 1] ** 2 <= self.radius ** 2) & (np.abs(q[:, 2]) <= 0.5 * self.length)

    def surface_mesh(self, resolution):
        r, hl = self.radius, 0.5 * self.length
        return revolution_mesh(np.array([r, r]), np.array([hl, -hl]), hl, -hl, resolution,
                               sharp_rings=(0, 1), wire_every=wire_step(resolution))


@dataclass(frozen=True)
class Capsule(Shape):
    radius: float  # m
    length: float  # length of the core segment along local z (total length = length + 2 radius), m
    kind: ClassVar[int] = SHAPE_CAPSULE
    type_name: ClassVar[str] = "capsule"
    table_fields: ClassVar[dict[str, str]] = {"radius": "number", "length": "number"}

    def __post_init__(self):
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "length", positive(self.length, "length"))

    def params(self):
        return np.array([self.radius, 0.5 * self.length, 0.0, 0.0])

    def to_coal(self):
        import coal
        return coal.Capsule(self.radius, self.length)

    @property
    def bounding_radius(self):
        return self.radius + 0.5 * self.length

    @property
    def inner_radius(self):
        return self.radius

    def contains(self, points):
        q = np.asarray(points, float)
        z = np.clip(q[:, 2], -0.5 * self.length, 0.5 * self.length)
        return q[:, 0] ** 2 + q[:, 1] ** 2 + (q[:, 2] - z) ** 2 <= self.radius ** 2

    def surface_mesh(self, resolution):
        return revolution_mesh(*capsule_profile(self.radius, 0.5 * self.length, resolution), resolution,
                               wire_every=wire_step(resolution))


@dataclass(frozen=True)
class Ellipsoid(Shape):
    radii: tuple[float, float, float]  # semi-axes along local x, y, z, m
    kind: ClassVar[int] = SHAPE_ELLIPSOID
    type_name: ClassVar[str] = "ellipsoid"
    table_fields: ClassVar[dict[str, str]] = {"radii": "vector3"}

    def __post_init__(self):
        r = tuple(positive(v, f"radii[{i}]") for i, v in enumerate(sized(self.radii, "radii", 3)))
        object.__setattr__(self, "radii", r)

    def params(self):
        return np.array([self.radii[0], self.radii[1], self.radii[2], 0.0])

    def to_coal(self):
        import coal
        return coal.Ellipsoid(*self.radii)

    @property
    def bounding_radius(self):
        return max(self.radii)

    @property
    def inner_radius(self):
        return min(self.radii)

    def contains(self, points):
        return np.sum((np.asarray(points, float) / np.asarray(self.radii)) ** 2, axis=1) <= 1.0

    def surface_mesh(self, resolution):
        m = revolution_mesh(*sphere_profile(1.0, resolution), resolution, wire_every=wire_step(resolution))
        return Mesh(m.vertices * np.asarray(self.radii), m.triangles, m.edges, m.wire)


@dataclass(frozen=True, eq=False)
class ConvexHull(Shape):
    """Convex hull of a point set, given in the shape's own frame (not re-centred)."""

    points: np.ndarray  # (P, 3), m
    kind: ClassVar[int] = SHAPE_CONVEX
    type_name: ClassVar[str] = "convex"
    table_fields: ClassVar[dict[str, str]] = {"points": "points"}

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 4:
            raise ValueError(f"points: need at least 4 points of 3 coordinates, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points: must be finite numbers")
        centred = pts - pts.mean(axis=0)
        if np.linalg.matrix_rank(centred, tol=1e-9 * max(1.0, np.abs(pts).max())) < 3:
            raise ValueError("points: are coplanar or collinear, the hull has no volume")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)

    def __eq__(self, other):
        return isinstance(other, ConvexHull) and np.array_equal(self.points, other.points)

    def __hash__(self):
        return hash((self.type_name, self.points.shape, self.points.tobytes()))

    def params(self):
        return np.zeros(4)

    def to_coal(self):
        import coal
        vec = coal.StdVec_Vec3s()
        for p in self.points:
            vec.append(np.array(p, dtype=float))
        # keepTriangles=True needs qhull option "Qt"; None lets coal pass its default ("Qt").
        return coal.Convex.convexHull(vec, True, None)

    @property
    def bounding_radius(self):
        return float(np.linalg.norm(self.points, axis=1).max())

    def vertices(self):
        return np.array(self.points)

    def contains(self, points):
        from scipy.spatial import ConvexHull as QHull
        eq = QHull(self.points).equations
        return np.all(np.asarray(points, float) @ eq[:, :3].T + eq[:, 3] <= 1e-12, axis=1)

    def surface_mesh(self, resolution):
        return polytope_mesh(np.asarray(self.points, dtype=float))


def hexagonal_prism(circumradius: float, thickness: float) -> ConvexHull:
    """A regular hexagonal prism (a mirror segment): flat faces ⟂ local z, corners on ±x. m."""
    positive(circumradius, "circumradius")
    positive(thickness, "thickness")
    ang = np.arange(6) * (math.pi / 3.0)
    ring = np.stack([circumradius * np.cos(ang), circumradius * np.sin(ang), np.zeros(6)], axis=1)
    top = ring + [0.0, 0.0, 0.5 * thickness]
    bottom = ring - [0.0, 0.0, 0.5 * thickness]
    return ConvexHull(np.vstack([top, bottom]))


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid placement: position (3,), m, and rotation matrix (3, 3) mapping local to world."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        object.__setattr__(self, "position", np.asarray(self.position, float).reshape(3))
        object.__setattr__(self, "rotation", np.asarray(self.rotation, float).reshape(3, 3))
