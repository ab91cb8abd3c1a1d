"""The avoidance methods: one registry for the built-in ones and for those registered by users.

An avoidance method replaces the gyroscopic term Γẋ in f_d of eq. (6)/(19): the stabilising
law (Algorithm 1 or 2, the goal terms, the actuator model) stays the vehicle's, and the method
adds a force f_avoid. A scenario chooses it by ``controller.type``.

Built-in methods (compiled into the simulation loop; their gains are fields of
:class:`~gyroavoid.control.config.ControllerConfig`, listed in :attr:`AvoidanceMethod.fields`):
``"gyroscopic"`` (eqs. 7–8), the baselines ``"apf"`` and ``"cbf"`` (docs/baselines.md) and
``"none"`` (no controller at all: zero commands).

A method of your own is an :class:`AvoidanceMethod` with a Python ``force`` function and, if it
has gains, a frozen dataclass of them (its own gains only), registered once with
:func:`register_method`::

    @dataclass(frozen=True)
    class PushGains:
        gain: float = 0.5          # N m²
        def __post_init__(self):   # raise ValueError("field: problem")
            ...

    def push(gains, t, x, v, R, normals, distances):
        f = -(gains.gain / distances[:, None] ** 2 * normals).sum(axis=0)
        return f, (1.0 if len(distances) else 0.0)

    register_method(AvoidanceMethod("push", force=push, gains=PushGains))

and then ``[controller] type = "push"``, ``gains = { gain = 0.8 }`` in a scenario file
(docs/extending.md has the complete example; tests/test_extending_method.py flies it).

The contract of ``force(gains, t, x, v, R, normals, distances) -> (f, weight)``:

- ``gains``: the method's gains object (``controller.gains``; None for a method without);
- ``t`` s; ``x`` (3,) m, ``v`` (3,) m/s world frame; ``R`` (3, 3) body → world;
- ``normals`` (K, 3) unit vectors from the vehicle towards each obstacle's nearest point and
  ``distances`` (K,) m (signed: < 0 in contact) of the K static obstacles within the
  controller's ``detection_range``, exactly as measured for the built-in methods (K may be 0);
- returns ``f`` (3,) N world frame, the force added to f_d, and ``weight`` in [0, 1], how
  active the method is (the avoidance weight of the recordings and metrics).

It is called once per controller period, between two calls of the compiled loop (as coal is
for shapes without a compiled distance), so a run costs a Python call per period; the vehicle
knows the true static obstacles (no sensor, lidar or other vehicles: such a scenario is refused
with a one-line error), and the batch simulator and the embeddable controller run the built-in
methods only. A method registered in your own code exists in your process only: campaigns of it
run with ``workers = 1``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["AvoidanceMethod", "BUILTIN_METHODS", "register_method", "unregister_method", "method", "method_names",
           "is_builtin", "reserve_names"]


@dataclass(frozen=True)
class AvoidanceMethod:
    """One avoidance method (module docstring): ``name`` is its ``controller.type``."""

    name: str
    force: Callable | None = None     # a registered method's force(gains, t, x, v, R, normals, distances)
    gains: type | None = None         # a registered method's gains dataclass (None: no gains)
    fields: tuple[str, ...] = ()      # a built-in method's own ControllerConfig fields
    description: str = ""

    @property
    def builtin(self) -> bool:
        return self.force is None


BUILTIN_METHODS: tuple[AvoidanceMethod, ...] = (
    AvoidanceMethod("none", description="no controller: zero commands"),
    AvoidanceMethod("gyroscopic", fields=(
        "k_g", "v_max", "gyro_force_limit", "activation", "distance_band", "heading_band", "head_on_band",
        "boundary_follow", "follow_band", "goal_release", "release_margin"),
        description="gyroscopic steering, eqs. (7)-(8)"),
    AvoidanceMethod("apf", fields=("apf_gain", "apf_range", "apf_band"),
                    description="artificial potential field baseline (control/apf.py)"),
    AvoidanceMethod("cbf", fields=("cbf_alpha0", "cbf_alpha1", "cbf_margin", "cbf_force_limit"),
                    description="control barrier function safety filter baseline (control/cbf.py)"),
)

_REGISTRY: dict[str, AvoidanceMethod] = {m.name: m for m in BUILTIN_METHODS}
# names a method may not take: ControllerConfig's fields (control/config.py reserves them when it is
# imported; a campaign's [controller] table would read such a method's table as the field)
_RESERVED: set[str] = set()


def reserve_names(names) -> None:
    """Names that are not method names (ControllerConfig's fields)."""
    _RESERVED.update(names)


def register_method(m: AvoidanceMethod) -> AvoidanceMethod:
    """Make ``m`` available as ``controller.type = m.name``; returns it. Raises ValueError for
    a name already taken (by a method or a controller field), a missing ``force`` or a ``gains``
    that is not a frozen dataclass."""
    import dataclasses

    if not isinstance(m, AvoidanceMethod):
        raise ValueError(f"register_method: expected an AvoidanceMethod, got {type(m).__name__}")
    if not isinstance(m.name, str) or not m.name.strip():
        raise ValueError(f"register_method: name must be a non-empty string, got {m.name!r}")
    if m.name in _REGISTRY:
        raise ValueError(f"register_method: a method named {m.name!r} exists already")
    if m.name in _RESERVED:
        raise ValueError(f"register_method: {m.name!r} is a controller field; a method needs another name")
    if not callable(m.force):
        raise ValueError(f"register_method: {m.name!r} needs a force function")
    if m.gains is not None and not (isinstance(m.gains, type) and dataclasses.is_dataclass(m.gains)
                                    and m.gains.__dataclass_params__.frozen):   # type: ignore[attr-defined]
        raise ValueError(f"register_method: gains of {m.name!r} must be a frozen dataclass (its own gains), "
                         f"got {m.gains!r}")
    _REGISTRY[m.name] = m
    return m


def unregister_method(name: str) -> None:
    """Remove a registered method (the built-in ones stay)."""
    if name in _REGISTRY and not _REGISTRY[name].builtin:
        del _REGISTRY[name]


def method(name: str) -> AvoidanceMethod:
    """The method named ``name``; KeyError if there is none."""
    return _REGISTRY[name]


def method_names() -> tuple[str, ...]:
    """Every ``controller.type`` there is: the built-in methods first, then the registered ones."""
    return tuple(_REGISTRY)


def is_builtin(name: str) -> bool:
    m = _REGISTRY.get(name)
    return m is not None and m.builtin
