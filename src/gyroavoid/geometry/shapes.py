"""Convex shapes for vehicles and obstacles, each convertible to a coal geometry.

A shape is described in its own frame (centred at the origin; cylinders and capsules
along local z). Where it sits is a separate :class:`Pose`. For the compiled kernels a
shape is packed as an integer ``kind`` and four floats ``params`` (see ``SHAPE_*``); a
convex hull's points go into the vertex table of the world it is packed in
(``simulation/world.py``, ``vertex_table``), and its params say where. All lengths are metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..checks import positive, sized

__all__ = [
    "SHAPE_SPHERE", "SHAPE_BOX", "SHAPE_CYLINDER", "SHAPE_CAPSULE", "SHAPE_ELLIPSOID", "SHAPE_CONVEX",
    "Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexHull", "Pose", "hexagonal_prism",
    "HalfSpace", "SHAPE_HALFSPACE",
]

SHAPE_SPHERE = 0     # params: radius
SHAPE_BOX = 1        # params: half extents hx, hy, hz
SHAPE_CYLINDER = 2   # params: radius, half length (along z)
SHAPE_CAPSULE = 3    # params: radius, half length of the core segment (along z)
SHAPE_ELLIPSOID = 4  # params: semi-axes a, b, c
SHAPE_CONVEX = 5     # params: first row and number of rows of its points in the world's vertex table
SHAPE_HALFSPACE = 6  # params: none; the half-space z <= 0 of its own frame (a ground plane)
                     # (set when a world is packed; ConvexHull.params() gives zeros), geometry/gjk.py


@dataclass(frozen=True)
class Shape:
    """Base class. Subclasses define ``kind``, ``params()``, ``to_coal()`` and ``bounding_radius``."""

    kind: ClassVar[int] = -1
    type_name: ClassVar[str] = "shape"

    def params(self) -> np.ndarray:
        """Kernel parameters, shape (4,)."""
        raise NotImplementedError

    def to_coal(self):
        """A new coal collision geometry of this shape."""
        raise NotImplementedError

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest origin-centred sphere containing the shape, m."""
        raise NotImplementedError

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


@dataclass(frozen=True)
class Sphere(Shape):
    radius: float  # m
    kind: ClassVar[int] = SHAPE_SPHERE
    type_name: ClassVar[str] = "sphere"

    def __post_init__(self):
        object.__setattr__(self, "radius", positive(self.radius, "radius"))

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


@dataclass(frozen=True)
class Box(Shape):
    size: tuple[float, float, float]  # full side lengths lx, ly, lz, m
    kind: ClassVar[int] = SHAPE_BOX
    type_name: ClassVar[str] = "box"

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


@dataclass(frozen=True)
class Cylinder(Shape):
    radius: float  # m
    length: float  # full length along local z, m
    kind: ClassVar[int] = SHAPE_CYLINDER
    type_name: ClassVar[str] = "cylinder"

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


@dataclass(frozen=True)
class Capsule(Shape):
    radius: float  # m
    length: float  # length of the core segment along local z (total length = length + 2 radius), m
    kind: ClassVar[int] = SHAPE_CAPSULE
    type_name: ClassVar[str] = "capsule"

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


@dataclass(frozen=True)
class Ellipsoid(Shape):
    radii: tuple[float, float, float]  # semi-axes along local x, y, z, m
    kind: ClassVar[int] = SHAPE_ELLIPSOID
    type_name: ClassVar[str] = "ellipsoid"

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


@dataclass(frozen=True, eq=False)
class ConvexHull(Shape):
    """Convex hull of a point set, given in the shape's own frame (not re-centred)."""

    points: np.ndarray  # (P, 3), m
    kind: ClassVar[int] = SHAPE_CONVEX
    type_name: ClassVar[str] = "convex"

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
