"""The registry of shape types: how a shape is named and described in scenario files (TOML)
and saved scenes (JSON). The one place the loader, the saved scenes, the drawing and the scene
generators learn which shapes exist.

A shape type is a subclass of :class:`~gyroavoid.geometry.shapes.Shape` (the declared
interface, whose docstring gives the contract: table fields, closed-form distance or coal,
inside test, surface mesh for drawing) registered with :func:`register_shape`::

    register_shape(Cone)                       # type name and fields from the class

A type can also be a factory of another class's shapes (``hexagonal_prism`` builds a
:class:`~gyroavoid.geometry.shapes.ConvexHull` from two numbers; such shapes save themselves
as their class does). docs/extending.md has a complete example.

Field kinds (what a table value must be; the loader checks them with gyroavoid.checks and
names the field on error): ``"number"`` a finite number; ``"vector3"`` an array of 3 numbers;
``"points"`` an array of [x, y, z] arrays (an (N, 3) array).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, HalfSpace, Shape, Sphere, hexagonal_prism

__all__ = ["FIELD_KINDS", "ShapeType", "register_shape", "unregister_shape", "shape_type", "shape_types",
           "shape_to_dict", "shape_from_dict", "convert"]

FIELD_KINDS = ("number", "vector3", "points")


@dataclass(frozen=True)
class ShapeType:
    """One registered shape type.

    name: the ``type`` of its TOML table and of scene.json; build: called with the table's
    values as keyword arguments (numbers as floats, ``vector3`` as 3-tuples of floats,
    ``points`` as float arrays, (N, 3) when well formed), returns the shape and raises ValueError (or
    ScenarioError) whose message starts with the field name on a bad value; fields: the
    required keys and their kinds, in the order the table documents them; optional: keys that
    may be left out (the build function's default is used); vehicle_body_error: "" when a
    vehicle may have this shape, else why not (the unbounded half-space); cls: the class of the
    shapes it builds.
    """

    name: str
    build: Callable[..., Shape]
    fields: Mapping[str, str]
    optional: Mapping[str, str] = field(default_factory=dict)
    vehicle_body_error: str = ""
    cls: type[Shape] | None = None

    def __post_init__(self):
        for key, kind in {**self.fields, **self.optional}.items():
            if kind not in FIELD_KINDS:
                raise ValueError(f"shape type {self.name!r}: field {key!r} has kind {kind!r}, "
                                 f"not one of {', '.join(FIELD_KINDS)}")

    @property
    def keys(self) -> tuple[str, ...]:
        """Every key its table may have (required first), ``type`` excluded."""
        return tuple(self.fields) + tuple(self.optional)


_REGISTRY: dict[str, ShapeType] = {}


def register_shape(cls: type[Shape], *, name: str | None = None, build: Callable[..., Shape] | None = None,
                   fields: Mapping[str, str] | None = None, optional: Mapping[str, str] | None = None) -> ShapeType:
    """Register a shape type; returns its entry. By default everything comes from the class:
    ``name = cls.type_name``, ``build = cls``, ``fields = cls.table_fields``, ``optional =
    cls.optional_fields``, and ``cls.vehicle_body_error``. Raises ValueError if the name is
    taken (unregister it first)."""
    entry = ShapeType(name=name or cls.type_name, build=build or cls,
                      fields=dict(cls.table_fields if fields is None else fields),
                      optional=dict(cls.optional_fields if optional is None else optional),
                      vehicle_body_error=cls.vehicle_body_error, cls=cls)
    if entry.name in _REGISTRY:
        raise ValueError(f"shape type {entry.name!r} is already registered")
    if entry.name == "mesh":
        raise ValueError("shape type 'mesh' is reserved: a mesh obstacle becomes its convex pieces")
    _REGISTRY[entry.name] = entry
    return entry


def unregister_shape(name: str) -> None:
    """Remove a registered shape type (a test's toy shape, say). KeyError if unknown."""
    del _REGISTRY[name]


def shape_type(name: str) -> ShapeType:
    """The entry registered under ``name``; KeyError when there is none."""
    return _REGISTRY[name]


def shape_types() -> tuple[str, ...]:
    """The registered type names, in registration order (the built-ins first)."""
    return tuple(_REGISTRY)


def shape_to_dict(shape: Shape) -> dict[str, Any]:
    """``{"type": ..., field: value, ...}`` of a shape, JSON-ready (its :meth:`Shape.to_dict`)."""
    return shape.to_dict()


def shape_from_dict(d: Mapping[str, Any]) -> Shape:
    """The shape a :func:`shape_to_dict` dictionary describes (values converted by their field
    kinds; the class checks them). Raises ValueError (unknown type, missing or bad field)."""
    t = d.get("type")
    if not isinstance(t, str) or t not in _REGISTRY:
        raise ValueError(f"unknown shape type {t!r}")
    entry = _REGISTRY[t]
    kinds = {**entry.fields, **entry.optional}
    for key in d:
        if key != "type" and key not in kinds:
            raise ValueError(f"shape.{key}: not a field of a {t}")
    missing = [k for k in entry.fields if k not in d]
    if missing:
        raise ValueError(f"shape.{missing[0]}: missing (a {t} needs {', '.join(entry.fields)})")
    return entry.build(**{k: convert(d[k], kinds[k]) for k in d if k != "type"})


def convert(value: Any, kind: str) -> Any:
    """A JSON/TOML value as its field kind wants it: float, 3-tuple of floats, (N, 3) array."""
    if kind == "number":
        return float(value)
    if kind == "vector3":
        a, b, c = (float(x) for x in value)
        return a, b, c
    return np.asarray(value, dtype=float)


for _cls in (Sphere, Box, Cylinder, Capsule, Ellipsoid, ConvexHull):
    register_shape(_cls)
register_shape(ConvexHull, name="hexagonal_prism", build=hexagonal_prism,
               fields={"circumradius": "number", "thickness": "number"})
register_shape(HalfSpace)
