"""Vehicle parameter sets: the §VI-A satellite and the §VI-B quadrotor, each a vehicle model of
:mod:`gyroavoid.vehicles.model` (ThrusterModel, RotorModel), registered in :data:`MODELS`."""
from typing import TYPE_CHECKING, Any

from .model import RotorModel, SceneScale, ThrusterModel, VehicleModel, VehicleParams
from .multirotors import PRESETS, from_rotorpy, preset, ring_layout, x_layout
from .quadrotor import QuadrotorParams
from .satellite import SatelliteParams, satellite_allocation_matrix

#: model name (a scenario's ``model``) → parameter-set class; the one registry of vehicle models
#: (scenario files, the scene generators and campaigns read it; :func:`register_model` adds one)
MODELS: dict[str, type[SatelliteParams] | type[QuadrotorParams]] = {"satellite": SatelliteParams,
                                                                    "quadrotor": QuadrotorParams}
_BUILTIN_MODELS = tuple(MODELS)

__all__ = ["SatelliteParams", "QuadrotorParams", "satellite_allocation_matrix", "MODELS", "PRESETS", "preset",
           "from_rotorpy", "ring_layout", "x_layout", "VehicleModel", "ThrusterModel", "RotorModel", "VehicleParams",
           "SceneScale", "register_model", "unregister_model", "builtin_model_names"]


def register_model(cls: Any) -> Any:
    """Register a vehicle-model class (a frozen dataclass satisfying ThrusterModel or RotorModel,
    vehicles/model.py) under its ``model_name``: scenario files (``model = "..."``), the scene
    generators, campaigns and saved runs then know it. Returns the class (usable as a decorator).

    ValueError when ``model_name`` is not a non-empty string or is taken by another class, when
    ``fully_actuated`` is not a bool or ``scene_scale`` not a SceneScale (the class attributes
    every model declares), or when the class lacks a member of its protocol.
    """
    name = getattr(cls, "model_name", None)
    if not isinstance(name, str) or not name:
        raise ValueError(f"register_model: {cls!r} needs a class attribute model_name (a non-empty string)")
    fa = getattr(cls, "fully_actuated", None)
    if not isinstance(fa, bool):
        raise ValueError(f"register_model: {name!r} needs a class attribute fully_actuated (True or False)")
    if not isinstance(getattr(cls, "scene_scale", None), SceneScale):
        raise ValueError(f"register_model: {name!r} needs a class attribute scene_scale (a vehicles.SceneScale)")
    protocol = ThrusterModel if fa else RotorModel
    missing = [m for m in _members(protocol) if not hasattr(cls, m) and m not in getattr(cls, "__dataclass_fields__", {})]
    if missing:
        raise ValueError(f"register_model: {name!r} lacks {', '.join(missing)} of {protocol.__name__} (vehicles/model.py)")
    if MODELS.get(name, cls) is not cls:
        raise ValueError(f"register_model: the model name {name!r} is taken by {MODELS[name].__name__}")
    MODELS[name] = cls
    return cls


def builtin_model_names() -> tuple[str, ...]:
    """The models registered by gyroavoid itself (every process that imports it knows them)."""
    return _BUILTIN_MODELS


def unregister_model(name: str) -> None:
    """Remove a model registered with :func:`register_model` (the built-in ones stay)."""
    if name in _BUILTIN_MODELS:
        raise ValueError(f"unregister_model: {name!r} is a built-in model")
    MODELS.pop(name, None)


def _members(protocol: type) -> list[str]:
    names: set[str] = set()
    for base in protocol.__mro__:
        if base.__name__ in ("Protocol", "Generic", "object"):
            continue
        names.update(k for k in vars(base) if not k.startswith("_"))
        names.update(k for k in getattr(base, "__annotations__", {}) if not k.startswith("_"))
    return sorted(names)

if TYPE_CHECKING:   # each model satisfies its protocol (mypy checks these two lines; ``mypy`` in tests/test_lint.py)
    _satellite_is_a_thruster_model: ThrusterModel = SatelliteParams()
    _quadrotor_is_a_rotor_model: RotorModel = QuadrotorParams()
