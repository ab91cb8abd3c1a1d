"""Scenario files: TOML → validated :class:`~gyroavoid.simulation.spec.Scenario`.

The format is described in :func:`scenario_from_dict` (and shown by the built-in files in
``gyroavoid/scenarios/builtin/``). Everything a scenario says is checked before anything
runs, and every problem is a :class:`~gyroavoid.errors.ScenarioError`
whose one-line message starts with the field path, e.g.
``vehicles[1].params.mass: must be a finite number > 0, got -1.0`` or
``obstacles[0].radius: must be a number, got a string ('1')``.

Checks made here, beyond those of the dataclasses themselves: unknown keys in every table
(with the allowed ones listed), TOML types, NaN and infinities, vector lengths, unit
quaternions (|q| within 1e-3 of 1), vehicle models and shape types, the rank of custom
allocation matrices, and that no vehicle starts inside or touching an obstacle present
at t = 0 or another vehicle (true signed distance through coal).
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import tomllib
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .. import checks
from ..control.config import DEFAULT_PROFILE, PROFILES
from ..errors import ScenarioError
from ..geometry.shape_registry import shape_type, shape_types
from ..limits import MAX_INTEGER, MAX_MAGNITUDE, LimitError, read_input
from ..limits import check as _check_limit
from ..limits import limit as _limit

__all__ = [
    "SHAPE_TYPES", "QUATERNION_TOLERANCE", "MAX_RECORD_BYTES",
    "scenario_from_dict", "loads_scenario", "load_scenario_file", "check_initial_clearance", "check_goals",
]

#: The built-in shape types of ``[[obstacles]]`` and ``vehicles[i].shape`` (``halfspace``: obstacles
#: only, z <= 0 of the obstacle's frame, a ground). The loader reads every type registered in
#: gyroavoid.geometry.shape_registry, with the keys each one declares; this tuple is the list at import.
SHAPE_TYPES = shape_types()

QUATERNION_TOLERANCE = 1e-3   # accepted | |q| - 1 |; the quaternion is then normalised
MAX_RECORD_BYTES = 2 * 1024**3  # default limit of the recorded time series (GYROAVOID_MAX_RECORD, limits.py)
TOUCH_TOLERANCE = 1e-9        # m; a signed distance at or below this counts as contact

_TOP_KEYS = ("name", "description", "duration", "dt", "substeps", "record_every", "stop_on_collision",
             "environment", "vehicles", "obstacles", "fleet", "latching")
_ENV_KEYS = ("gravity", "orbit_rate")
_VEHICLE_KEYS = ("name", "model", "position", "velocity", "attitude", "angular_velocity", "goal",
                 "controller", "params", "shape", "reference", "sensor", "lidar", "guarantee")
_GOAL_KEYS = ("position", "attitude", "tolerance")
_OBSTACLE_KEYS = ("type", "position", "attitude", "appears_at", "name")
_MESH_KEYS = ("file", "scale", "threshold", "max_pieces")   # type = "mesh" (docs/meshes.md)
_FLEET_KEYS = ("count", "model", "name", "seed", "start", "formation", "assignment", "tolerance",
               "controller", "params", "shape", "sensor", "lidar", "guarantee")
_GUARANTEE_KEYS = ("a_max", "d_safe", "speed", "solve_for", "obstacle_radius")
_GUARANTEE_SOLVE_FOR = ("detection_range", "gain")
_FLEET_START_KEYS = {"random_box": ("kind", "center", "size", "min_gap", "attitude"),
                     "sphere_shell": ("kind", "center", "radius", "min_gap", "attitude"),
                     "grid": ("kind", "center", "spacing", "dims", "min_gap", "attitude")}
_FLEET_FORMATION_KEYS = {"hexagonal_mirror": ("kind", "center", "spacing", "normal"),
                         "grid": ("kind", "center", "spacing", "dims"),
                         "sphere_shell": ("kind", "center", "radius"),
                         "antipodal": ("kind", "center")}
_BROADCAST_GAINS = ("K_R", "K_omega")   # controller gains that accept one number for all axes
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
# Floats recorded per vehicle and sample by the simulator (position, velocity, rotation,
# angular velocity, clearance, controls, force, torque, weight, Lyapunov).
_RECORDED_FLOATS = 3 + 3 + 9 + 3 + 1 + 12 + 3 + 3 + 1 + 1


# --------------------------------------------------------------------------- helpers

def _join(path: str | None, key: str) -> str:
    return f"{path}.{key}" if path else key


_describe = checks.describe   # how a TOML value looks in 'got …' messages


def _table(v: Any, path: str | None) -> dict:
    if not isinstance(v, dict):
        raise ScenarioError(f"must be a table, got {_describe(v)}", path or "scenario")
    return v


def _check_keys(tbl: Mapping, allowed: Iterable[str], path: str | None, what: str = "") -> None:
    allowed = list(allowed)
    for key in tbl:
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.7)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ScenarioError(f"unknown key{hint}; allowed keys{what}: {', '.join(sorted(allowed))}",
                                _join(path, key))


def _require(tbl: Mapping, key: str, path: str | None, hint: str = "") -> Any:
    if key not in tbl:
        raise ScenarioError(f"missing{hint}", _join(path, key))
    return tbl[key]


# The checks of gyroavoid.checks with the range a scenario file may give (limits.py)

def _number(v: Any, path: str) -> float:
    return checks.number(v, path, bound=MAX_MAGNITUDE)


def _positive(v: Any, path: str) -> float:
    return checks.positive(_number(v, path), path)


def _non_negative(v: Any, path: str) -> float:
    return checks.non_negative(_number(v, path), path)


def _integer(v: Any, path: str, minimum: int | None = None) -> int:
    return checks.integer(v, path, minimum, bound=MAX_INTEGER)


_boolean = checks.boolean
_string = checks.string


def _name(v: Any, path: str) -> str:
    s = _string(v, path)
    if not _NAME_RE.match(s):
        raise ScenarioError("must be a non-empty name made of letters, digits, '.', '_' and '-' "
                            f"(starting with a letter or digit), got {s!r}", path)
    return s


def _vector(v: Any, path: str, n: int = 3) -> np.ndarray:
    return checks.list_of_numbers(v, path, n, bound=MAX_MAGNITUDE)


def _rotation(v: Any, path: str) -> np.ndarray:
    """A unit quaternion (w, x, y, z) → rotation matrix."""
    from ..geometry.so3 import quat_to_matrix

    return quat_to_matrix(checks.unit_quaternion(v, path, QUATERNION_TOLERANCE, bound=MAX_MAGNITUDE))


def _prefixed(err: ValueError, base: str | None, section: str | None) -> ScenarioError:
    """A library error (``ScenarioError`` with a path relative to the object checked, or a
    ``ValueError('field: problem')``) as a ScenarioError with the full path."""
    if isinstance(err, ScenarioError):
        rel, problem = err.path, err.problem
    else:
        msg = " ".join(str(err).split())
        m = re.match(r"^([A-Za-z_][\w.\[\]]*): (.*)$", msg)
        rel, problem = (m.group(1), m.group(2)) if m else (None, msg)
    if rel is not None:
        if section and not (rel == section or rel.startswith(section + ".") or rel.startswith(section + "[")):
            rel = f"{section}.{rel}"
        return ScenarioError(problem, _join(base, rel))
    where = _join(base, section) if section else base
    return ScenarioError(problem, where or "scenario")


@contextmanager
def _reraise(base: str | None, section: str | None = None):
    """Turn an error of a library constructor or check called inside (its path relative to the
    object: ``params.mass``, ``radius``) into a ScenarioError under ``base[.section]``. The
    loader's own checks, whose paths are already full, are made outside these blocks."""
    try:
        yield
    except ValueError as err:   # ScenarioError of gyroavoid.checks, AllocationError, other ValueErrors
        raise _prefixed(err, base, section) from err


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _init_fields(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if f.init]


def _coerce(v: Any, hint: Any, path: str) -> Any:
    """Check a TOML value against a dataclass field's type hint and convert it (arrays → tuples)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(options) == 1:
            return _coerce(v, options[0], path)
        # e.g. ``float | tuple[float, ...]``: one number or an array, each checked as such
        seqs = [a for a in options if typing.get_origin(a) in (tuple, list)]
        nums = [a for a in options if a in (float, int)]
        if isinstance(v, list) and seqs:
            return _coerce(v, seqs[0], path)
        if nums and isinstance(v, (int, float)) and not isinstance(v, bool):
            return _coerce(v, float if float in nums else int, path)
        if seqs or nums:
            kinds = (["a number" if float in nums else "an integer"] if nums else []) + \
                (["an array of numbers" if typing.get_args(seqs[0])[:1] in ((float,), (int,)) else "an array"]
                 if seqs else [])
            raise ScenarioError(f"must be {' or '.join(kinds)}, got {_describe(v)}", path)
        return v
    if hint is bool:
        return _boolean(v, path)
    if hint is int:
        return _integer(v, path)
    if hint is float:
        return _number(v, path)
    if hint is str:
        return _string(v, path)
    if origin in (tuple, list):
        args = typing.get_args(hint)
        variadic = len(args) == 2 and args[1] is Ellipsis
        item_hint = args[0] if args else Any
        noun = "numbers" if item_hint in (float, int) else "arrays" if typing.get_origin(item_hint) in (tuple, list) \
            else "items"
        if not isinstance(v, list):
            what = f"{len(args)} {noun}" if args and not variadic else noun
            raise ScenarioError(f"must be an array of {what}, got {_describe(v)}", path)
        if args and not variadic and len(v) != len(args):
            raise ScenarioError(f"must be an array of {len(args)} {noun}, got {len(v)}", path)
        items = [_coerce(x, args[i] if args and not variadic else item_hint, f"{path}[{i}]")
                 for i, x in enumerate(v)]
        if items and all(isinstance(x, (tuple, list)) for x in items):
            lengths = [len(x) for x in items]
            if len(set(lengths)) > 1:
                k = next(i for i, n in enumerate(lengths) if n != lengths[0])
                raise ScenarioError(f"rows must all have the same length: {path}[0] has {lengths[0]}, "
                                    f"{path}[{k}] has {lengths[k]}", path)
        return tuple(items) if origin is tuple else items
    return v   # a type the loader does not know: left to the dataclass' own validation


# --------------------------------------------------------------------------- sections

def _environment(v: Any, path: str = "environment"):
    from ..simulation.spec import Environment

    tbl = _table(v, path)
    _check_keys(tbl, _ENV_KEYS, path)
    if "gravity" in tbl and "orbit_rate" in tbl:
        raise ScenarioError("give gravity or orbit_rate, not both", path)
    gravity = _vector(tbl["gravity"], _join(path, "gravity")) if "gravity" in tbl else None
    rate = _number(tbl["orbit_rate"], _join(path, "orbit_rate")) if "orbit_rate" in tbl else None
    with _reraise(None):
        return Environment(gravity=gravity, orbit_rate=rate)


def _choice(tbl: Mapping, key: str, choices: Iterable[str], path: str, what: str, plural: str) -> str:
    """The string ``tbl[key]``, which must be one of ``choices`` (with a did-you-mean hint)."""
    choices = tuple(choices)
    kp = _join(path, key)
    return _known(_string(_require(tbl, key, path, f"; one of {', '.join(choices)}"), kp), choices, kp, what, plural)


def _known(value: str, choices: tuple[str, ...], path: str, what: str, plural: str) -> str:
    """``value`` if it is one of ``choices``, else ``unknown <what> 'x' (did you mean 'y'?); known <plural>: …``."""
    if value not in choices:
        close = difflib.get_close_matches(value, choices, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"unknown {what} {value!r}{hint}; known {plural}: {', '.join(choices)}", path)
    return value


def _shape_type(tbl: Mapping, path: str, *also: str) -> str:
    """The ``type`` of a shape table: a registered shape type (or one of ``also``)."""
    return _choice(tbl, "type", shape_types() + also, path, "shape type", "types")


def _shape(tbl: Mapping, t: str, path: str):
    """The shape of registered type ``t`` described by the keys of ``tbl`` (already checked for
    unknown keys): the file's values converted by their field kinds (paths full), then the
    shape's own checks (its paths relative: ``radius``)."""
    entry = shape_type(t)
    for key in entry.fields:
        _require(tbl, key, path, f" (a {t} needs {' and '.join(entry.fields)})")
    kinds = {**entry.fields, **entry.optional}
    values = {key: _field_value(tbl[key], kind, _join(path, key)) for key, kind in kinds.items() if key in tbl}
    with _reraise(path):
        return entry.build(**values)


def _field_value(v: Any, kind: str, path: str) -> Any:
    """A shape table's value of field kind ``kind`` (geometry/shape_registry.py): a number, a
    3-tuple of numbers, or an (N, 3) array of points."""
    if kind == "number":
        return _number(v, path)
    if kind == "vector3":
        return tuple(_vector(v, path))
    if not isinstance(v, list):
        raise ScenarioError(f"must be an array of [x, y, z] points, got {_describe(v)}", path)
    return np.array([_vector(q, f"{path}[{i}]") for i, q in enumerate(v)])


def _params(model_cls, v: Any, vpath: str):
    path = _join(vpath, "params")
    tbl = dict(_table(v, path))
    presets: Callable[[], dict[str, Callable[[], Any]]] | None = getattr(model_cls, "presets", None)
    # (a model with named parameter sets, vehicles/multirotors.py)
    preset_name = None
    if presets is not None and "preset" in tbl:
        preset_name = _string(tbl.pop("preset"), _join(path, "preset"))
        if preset_name not in presets():
            close = difflib.get_close_matches(preset_name, list(presets()), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ScenarioError(f"unknown preset {preset_name!r}{hint}; known presets: {', '.join(presets())}",
                                _join(path, "preset"))
    names = _init_fields(model_cls)
    _check_keys(tbl, names + (["preset"] if presets is not None else []), path,
                f" for model {getattr(model_cls, 'model_name', model_cls.__name__)!r}")
    hints = _hints(model_cls)
    kwargs = {k: _coerce(val, hints.get(k, Any), _join(path, k)) for k, val in tbl.items()}
    with _reraise(vpath, "params"):   # the parameter set checks its own fields (rank of B included)
        if preset_name is None:
            params = model_cls(**kwargs)
        else:
            assert presets is not None   # a preset name is read only for a model with presets
            params = dataclasses.replace(presets()[preset_name](), **kwargs)
        return params.validated()


def _controller(default, v: Any, vpath: str):
    from ..control.config import ControllerConfig

    path = _join(vpath, "controller")
    tbl = _table(v, path)
    _check_keys(tbl, _init_fields(ControllerConfig), path)
    hints = _hints(ControllerConfig)
    kwargs = {}
    for k, val in tbl.items():
        kp = _join(path, k)
        if k in _BROADCAST_GAINS:
            if isinstance(val, list):
                kwargs[k] = tuple(_vector(val, kp, 3))
            elif isinstance(val, (int, float)) and not isinstance(val, bool):
                x = _number(val, kp)
                kwargs[k] = (x, x, x)
            else:
                raise ScenarioError(f"must be a number or an array of 3 numbers, got {_describe(val)}", kp)
        else:
            kwargs[k] = _coerce(val, hints.get(k, Any), kp)
    with _reraise(vpath, "controller"):
        return dataclasses.replace(default, **kwargs).validated()


def _goal(v: Any, vpath: str):
    from ..simulation.spec import Goal

    path = _join(vpath, "goal")
    tbl = _table(v, path)
    _check_keys(tbl, _GOAL_KEYS, path)
    pos = _vector(_require(tbl, "position", path), _join(path, "position"))
    att = _rotation(tbl["attitude"], _join(path, "attitude")) if "attitude" in tbl else None
    kwargs = {}
    if "tolerance" in tbl:
        kwargs["tolerance"] = _number(tbl["tolerance"], _join(path, "tolerance"))
    with _reraise(vpath, "goal"):
        return Goal(position=pos, attitude=att, **kwargs)


def _reference(v: Any, vpath: str):
    """``reference = { kind = "line" | "circle" | "waypoints", ... }`` (see spec.Reference)."""
    from ..simulation import spec as S

    Reference = getattr(S, "Reference", None)
    path = _join(vpath, "reference")
    if Reference is None:   # pragma: no cover - older simulation layer without references
        raise ScenarioError("reference trajectories are not supported by this version", path)
    tbl = _table(v, path)
    names = _init_fields(Reference)
    _check_keys(tbl, names, path)
    hints = _hints(Reference)
    kwargs: dict[str, Any] = {}
    for k, val in tbl.items():
        kp = _join(path, k)
        if k == "times":
            if not isinstance(val, list):
                raise ScenarioError(f"must be an array of numbers, got {_describe(val)}", kp)
            kwargs[k] = np.array([_number(x, f"{kp}[{i}]") for i, x in enumerate(val)])
        elif k == "points":
            if not isinstance(val, list):
                raise ScenarioError(f"must be an array of [x, y, z] points, got {_describe(val)}", kp)
            kwargs[k] = np.array([_vector(x, f"{kp}[{i}]") for i, x in enumerate(val)]).reshape(-1, 3)
        elif "ndarray" in str(hints.get(k, "")):
            kwargs[k] = _vector(val, kp)
        else:
            kwargs[k] = _coerce(val, hints.get(k, Any), kp)
    _require(tbl, "kind", path, f"; one of {', '.join(getattr(S, 'REFERENCE_KINDS', ()))}")
    with _reraise(vpath, "reference"):
        return Reference(**kwargs)


def _config_table(v: Any, vpath: str, name: str, cls, minimum: Mapping[str, int]):
    """The dataclass ``cls`` from the table ``name`` of a vehicle: keys its init fields, values
    checked against their type hints (integers at least ``minimum[key]``), then its own checks."""
    path = _join(vpath, name)
    tbl = _table(v, path)
    _check_keys(tbl, _init_fields(cls), path)
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for k, val in tbl.items():
        kp = _join(path, k)
        kwargs[k] = _integer(val, kp, minimum=minimum[k]) if k in minimum else _coerce(val, hints.get(k, Any), kp)
    with _reraise(vpath, name):
        obj = cls(**kwargs)
        return obj.validated() if hasattr(obj, "validated") else obj


def _sensor(v: Any, vpath: str):
    """``sensor = { range, fov_deg, noise_std = [m, rad], rate_hz, memory_s, axis, seed }``."""
    from ..simulation.sensing import SensorConfig
    return _config_table(v, vpath, "sensor", SensorConfig, {"seed": 0})


def _lidar(v: Any, vpath: str):
    """``lidar = { rays_h, rays_v, fov_h_deg, fov_v_deg, range, noise_std, axis, seed, rate_hz,
    smooth, link, softness, groups, memory_s, projection }`` (simulation/lidar.py)."""
    from ..simulation.lidar import Lidar
    return _config_table(v, vpath, "lidar", Lidar, {})   # Lidar checks its own integers' ranges


# guaranteed_config's argument names → the scenario field each one comes from
_GUARANTEE_SOURCES = {"a_max": "guarantee.a_max", "speed": "guarantee.speed", "d_safe": "guarantee.d_safe",
                      "solve_for": "guarantee.solve_for", "radius": "guarantee.obstacle_radius",
                      "k_g": "controller.k_g", "force_limit": "controller.gyro_force_limit", "v_max": "controller.v_max",
                      "mass": "params.mass", "vehicle_radius": "shape", "k_eta": "controller.k_eta",
                      "k_zeta": "controller.k_zeta", "detection_range": "controller.detection_range"}


def _guarantee(v: Any, vpath: str | None, controller, params, shape, dt: float):
    """``guarantee = { a_max, d_safe, speed, solve_for, obstacle_radius }``: the controller with
    ``detection_range`` (or ``k_g``) set by :func:`~gyroavoid.control.guarantee.guaranteed_config`."""
    from ..control.guarantee import guaranteed_config

    path = _join(vpath, "guarantee")
    tbl = _table(v, path)
    _check_keys(tbl, _GUARANTEE_KEYS, path)
    a_max = _positive(_require(tbl, "a_max", path, " (the lateral acceleration the avoidance can deliver, m/s²)"),
                      _join(path, "a_max"))
    speed = _positive(_require(tbl, "speed", path, " (the largest approach speed, m/s)"), _join(path, "speed"))
    d_safe = _non_negative(_require(tbl, "d_safe", path, " (the clearance to keep, m)"), _join(path, "d_safe"))
    radius = _positive(tbl["obstacle_radius"], _join(path, "obstacle_radius")) if "obstacle_radius" in tbl \
        else math.inf
    solve_for = _choice(tbl, "solve_for", _GUARANTEE_SOLVE_FOR, path, "solve_for", "values") \
        if "solve_for" in tbl else "detection_range"
    try:
        return guaranteed_config(controller, mass=params.mass, a_max=a_max, speed=speed, d_safe=d_safe, dt=dt,
                                 solve_for=solve_for, fully_actuated=bool(params.fully_actuated), radius=radius,
                                 vehicle_radius=shape.bounding_radius)
    except ValueError as err:   # guaranteed_config's and ControllerConfig's checks: paths of their own
        msg = " ".join(str(err).split())
        m = re.match(r"^([A-Za-z_][\w.\[\]]*): (.*)$", msg)
        if m and (m.group(1) in _GUARANTEE_SOURCES or m.group(1).startswith("controller.")):
            field = _GUARANTEE_SOURCES.get(m.group(1), m.group(1))
            where = _join(vpath, field)
            suffix = "" if field.startswith("guarantee.") else " (with the guarantee table applied)"
            raise ScenarioError(m.group(2) + suffix, where) from err
        raise ScenarioError(msg, path) from err


def _model_parts(tbl: Mapping, model: str, path: str, dt: float):
    """(params, controller, shape or None, shape table or None, sensor or None, lidar or None) of a
    vehicle or fleet table (a sensor and a lidar together: an error).

    The ``guarantee`` table, if any, is applied to the controller here (it needs the
    scenario's controller period ``dt`` and the vehicle's shape).
    """
    from ..vehicles import MODELS
    params = _params(MODELS[model], tbl.get("params", {}), path)
    ctbl = tbl.get("controller", {})
    profile = ctbl.get("profile", DEFAULT_PROFILE) if isinstance(ctbl, dict) else DEFAULT_PROFILE
    if profile not in PROFILES:
        raise ScenarioError(f"must be one of {', '.join(PROFILES)}, got {_describe(profile)}",
                            _join(path, "controller.profile"))
    with _reraise(path, "controller"):
        default_ctrl = params.default_controller(profile)
    controller = _controller(default_ctrl, tbl.get("controller", {}), path)
    shape = shape_tbl = None
    if "shape" in tbl:
        sp = _join(path, "shape")
        shape_tbl = _table(tbl["shape"], sp)
        t = _shape_type(shape_tbl, sp)
        refusal = shape_type(t).vehicle_body_error
        if refusal:
            raise ScenarioError(refusal, _join(sp, "type"))
        _check_keys(shape_tbl, ("type",) + shape_type(t).keys, sp, f" for a {t}")
        shape = _shape(shape_tbl, t, sp)
    sensor = _sensor(tbl["sensor"], path) if "sensor" in tbl else None
    lidar = None
    if "lidar" in tbl:
        if sensor is not None:
            raise ScenarioError("a vehicle has either a sensor or a lidar table, not both", _join(path, "lidar"))
        lidar = _lidar(tbl["lidar"], path)
    if "guarantee" in tbl:
        controller = _guarantee(tbl["guarantee"], path, controller, params,
                                shape if shape is not None else params.default_shape(), dt)
        if sensor is not None and sensor.range is not None and sensor.range < controller.detection_range:
            raise ScenarioError(f"{sensor.range!r} m is below the detection range the guarantee needs "
                                f"({controller.detection_range:.4g} m)", _join(path, "sensor.range"))
    return params, controller, shape, shape_tbl, sensor, lidar


def _vehicle(v: Any, i: int, dt: float):
    from ..simulation.spec import VehicleSpec
    from ..vehicles import MODELS

    path = f"vehicles[{i}]"
    tbl = _table(v, path)
    _check_keys(tbl, _VEHICLE_KEYS, path)
    name = _name(tbl["name"], _join(path, "name")) if "name" in tbl else f"vehicle{i}"
    mp = _join(path, "model")
    model = _string(_require(tbl, "model", path, f"; one of {', '.join(sorted(MODELS))}"), mp)
    if model not in MODELS:
        raise ScenarioError(f"unknown model {model!r}; known models: {', '.join(sorted(MODELS))}", mp)
    params, controller, shape, _, sensor, lidar = _model_parts(tbl, model, path, dt)
    goal = _goal(_require(tbl, "goal", path, "; every vehicle needs a goal, e.g. "
                                             "goal = { position = [0.0, 0.0, 0.0] }"), path)
    kwargs: dict[str, Any] = {}
    for key in ("position", "velocity", "angular_velocity"):
        if key in tbl:
            kwargs[key] = _vector(tbl[key], _join(path, key))
    if "attitude" in tbl:
        kwargs["attitude"] = _rotation(tbl["attitude"], _join(path, "attitude"))
    if "reference" in tbl:
        kwargs["reference"] = _reference(tbl["reference"], path)
    with _reraise(path):
        return VehicleSpec(name=name, params=params, goal=goal, controller=controller, shape=shape, sensor=sensor,
                           lidar=lidar, **kwargs)


def _obstacle(v: Any, j: int, base_dir: Path | None = None) -> list:
    """The obstacles of ``[[obstacles]]`` entry j: one for a shape, the convex pieces for a mesh."""
    from ..simulation.spec import ObstacleSpec

    path = f"obstacles[{j}]"
    tbl = _table(v, path)
    is_mesh = tbl.get("type") == "mesh"
    t = "mesh" if is_mesh else _shape_type(tbl, path, "mesh")
    _check_keys(tbl, _OBSTACLE_KEYS + (_MESH_KEYS if is_mesh else shape_type(t).keys), path, f" for a {t} obstacle")
    kwargs: dict[str, Any] = {}
    if "position" in tbl:
        kwargs["position"] = _vector(tbl["position"], _join(path, "position"))
    if "attitude" in tbl:
        kwargs["attitude"] = _rotation(tbl["attitude"], _join(path, "attitude"))
    if "appears_at" in tbl:
        kwargs["appears_at"] = _number(tbl["appears_at"], _join(path, "appears_at"))
    if "name" in tbl:
        kwargs["name"] = _string(tbl["name"], _join(path, "name"))
    if is_mesh:
        return _mesh_obstacle(tbl, path, base_dir, kwargs)
    shape = _shape(tbl, t, path)
    with _reraise(path):
        return [ObstacleSpec(shape=shape, **kwargs)]


def _mesh_obstacle(tbl: Mapping, path: str, base_dir: Path | None, kwargs: dict) -> list:
    """``type = "mesh"``: ``file`` (relative to the scenario file's folder), ``scale`` (a number
    or 3), ``threshold``, ``max_pieces``; the convex pieces (simulation.spec.mesh_obstacles)."""
    from ..simulation.spec import mesh_obstacles

    fp = _join(path, "file")
    name = _string(_require(tbl, "file", path, " (a mesh needs file = \"...stl|obj|ply\")"), fp)
    f = Path(name)
    if not f.is_absolute():
        f = (base_dir or Path.cwd()) / f
    if "scale" in tbl:
        sc = tbl["scale"]
        scale = _vector(sc, _join(path, "scale")) if isinstance(sc, list) else _positive(sc, _join(path, "scale"))
    else:
        scale = 1.0
    threshold = _positive(tbl["threshold"], _join(path, "threshold")) if "threshold" in tbl else None
    max_pieces = _integer(tbl["max_pieces"], _join(path, "max_pieces"), minimum=1) if "max_pieces" in tbl else -1
    from ..geometry.mesh import MeshError
    try:
        return mesh_obstacles(f, scale=scale, threshold=threshold, max_pieces=max_pieces, **kwargs)
    except MeshError as err:
        raise ScenarioError(str(err), fp) from None
    except ValueError as err:
        raise _prefixed(err, path, None) from None


def _latching(v: Any, path: str = "latching"):
    """``[latching]``: fields of :class:`~gyroavoid.simulation.latching.Latching`."""
    from ..simulation.latching import Latching

    tbl = _table(v, path)
    names = _init_fields(Latching)
    _check_keys(tbl, names, path)
    kwargs = {k: _number(val, _join(path, k)) for k, val in tbl.items()}
    with _reraise(None):
        return Latching(**kwargs).validated()


def _kind(tbl: Mapping, kinds: Iterable[str], path: str) -> str:
    return _choice(tbl, "kind", kinds, path, "kind", "kinds")


def _dims(v: Any, path: str) -> tuple[int, int, int]:
    if not isinstance(v, list) or len(v) != 3:
        raise ScenarioError(f"must be an array of 3 integers [nx, ny, nz], got {_describe(v)}", path)
    nx, ny, nz = (_integer(x, f"{path}[{i}]", minimum=1) for i, x in enumerate(v))
    return nx, ny, nz


def _fleet_start(v: Any, count: int, path: str):
    from .fleet import START_KINDS, FleetStart

    tbl = _table(v, path)
    kind = _kind(tbl, START_KINDS, path)
    _check_keys(tbl, _FLEET_START_KEYS[kind], path, f" for a {kind} start")
    kw: dict[str, Any] = {"kind": kind, "center": _vector(tbl.get("center", [0.0, 0.0, 0.0]), _join(path, "center"))}
    if kind == "random_box":
        size = _vector(_require(tbl, "size", path, " (a random_box needs size = [lx, ly, lz])"), _join(path, "size"))
        kw["size"] = np.array([checks.positive(x, f"{path}.size[{i}]") for i, x in enumerate(size)])
    elif kind == "sphere_shell":
        kw["radius"] = _positive(_require(tbl, "radius", path, " (a sphere_shell needs radius)"), _join(path, "radius"))
    else:
        kw["spacing"] = _positive(_require(tbl, "spacing", path, " (a grid needs spacing)"), _join(path, "spacing"))
        if "dims" in tbl:
            dims = _dims(tbl["dims"], _join(path, "dims"))
            if dims[0] * dims[1] * dims[2] < count:
                raise ScenarioError(f"holds {dims[0] * dims[1] * dims[2]} points, fewer than count ({count})",
                                    _join(path, "dims"))
            kw["dims"] = dims
    if "min_gap" in tbl:
        kw["min_gap"] = _non_negative(tbl["min_gap"], _join(path, "min_gap"))
    if "attitude" in tbl:
        att = _string(tbl["attitude"], _join(path, "attitude"))
        if att not in ("random", "identity"):
            raise ScenarioError(f"must be \"random\" or \"identity\", got {att!r}", _join(path, "attitude"))
        kw["attitude"] = att
    return FleetStart(**kw)


def _fleet_formation(v: Any, count: int, shape_tbl: Mapping | None, path: str):
    from .fleet import FORMATION_KINDS, FleetFormation

    tbl = {"kind": v} if isinstance(v, str) else _table(v, path)
    kind = _kind(tbl, FORMATION_KINDS, path) if not isinstance(v, str) else None
    if kind is None:
        if v not in FORMATION_KINDS:
            close = difflib.get_close_matches(v, FORMATION_KINDS, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ScenarioError(f"unknown formation {v!r}{hint}; known formations: {', '.join(FORMATION_KINDS)}", path)
        kind = v
    _check_keys(tbl, _FLEET_FORMATION_KEYS[kind], path, f" for a {kind} formation")
    kw: dict[str, Any] = {"kind": kind, "center": _vector(tbl.get("center", [0.0, 0.0, 0.0]), _join(path, "center"))}
    if kind in ("hexagonal_mirror", "grid"):
        if "spacing" in tbl:
            kw["spacing"] = _positive(tbl["spacing"], _join(path, "spacing"))
        elif kind == "hexagonal_mirror" and shape_tbl is not None and shape_tbl.get("type") == "hexagonal_prism":
            kw["spacing"] = math.sqrt(3.0) * float(shape_tbl["circumradius"])
        else:
            hint = (" (needed unless the fleet's shape is a hexagonal_prism, whose edge-to-edge spacing is "
                    "√3 × circumradius)") if kind == "hexagonal_mirror" else " (a grid formation needs spacing)"
            raise ScenarioError(f"missing{hint}", _join(path, "spacing"))
    if kind == "sphere_shell":
        kw["radius"] = _positive(_require(tbl, "radius", path, " (a sphere_shell formation needs radius)"),
                                 _join(path, "radius"))
    if "normal" in tbl:
        n = _vector(tbl["normal"], _join(path, "normal"))
        if np.linalg.norm(n) < 1e-9:
            raise ScenarioError("must be a non-zero vector", _join(path, "normal"))
        kw["normal"] = n / np.linalg.norm(n)
    if "dims" in tbl:
        dims = _dims(tbl["dims"], _join(path, "dims"))
        if dims[0] * dims[1] * dims[2] < count:
            raise ScenarioError(f"holds {dims[0] * dims[1] * dims[2]} points, fewer than count ({count})",
                                _join(path, "dims"))
        kw["dims"] = dims
    return FleetFormation(**kw)


def _fleet(v: Any, obstacles, dt: float, path: str = "fleet") -> list:
    """``[fleet]``: a generated fleet of identical vehicles (see :mod:`gyroavoid.scenarios.fleet`)."""
    from ..simulation.spec import Goal, VehicleSpec
    from ..vehicles import MODELS
    from . import fleet as F

    tbl = _table(v, path)
    _check_keys(tbl, _FLEET_KEYS, path)
    count = _integer(_require(tbl, "count", path, " (how many vehicles to generate)"), _join(path, "count"), minimum=1)
    mp = _join(path, "model")
    model = _string(_require(tbl, "model", path, f"; one of {', '.join(sorted(MODELS))}"), mp)
    if model not in MODELS:
        raise ScenarioError(f"unknown model {model!r}; known models: {', '.join(sorted(MODELS))}", mp)
    prefix = _name(tbl["name"], _join(path, "name")) if "name" in tbl else "v"
    seed = _integer(tbl.get("seed", 0), _join(path, "seed"), minimum=0)
    # one lidar pattern for every vehicle; its noise is one stream per vehicle (LidarFeed)
    params, controller, shape, shape_tbl, sensor, lidar = _model_parts(tbl, model, path, dt)
    if shape is None:
        shape = params.default_shape()
    tolerance = _positive(tbl["tolerance"], _join(path, "tolerance")) if "tolerance" in tbl else None
    start = _fleet_start(_require(tbl, "start", path, ", e.g. start = { kind = \"random_box\", size = [10, 10, 10] }"),
                         count, _join(path, "start"))
    formation = _fleet_formation(_require(tbl, "formation", path, ", e.g. formation = \"grid\""), count, shape_tbl,
                                 _join(path, "formation"))
    how = _string(tbl.get("assignment", "index" if formation.kind == "antipodal" else "optimal"),
                  _join(path, "assignment"))
    if how not in F.ASSIGNMENTS:
        raise ScenarioError(f"must be one of {', '.join(F.ASSIGNMENTS)}, got {how!r}", _join(path, "assignment"))
    rng = np.random.default_rng(seed)
    r_b = shape.bounding_radius
    starts = F.start_positions(start, count, r_b, obstacles, rng, _join(path, "start"))
    atts = F.start_attitudes(start.attitude, count, rng)
    goals, goal_atts = F.formation_slots(formation, count, starts)
    _check_slots(shape, goals, goal_atts, _join(path, "formation"))
    perm = F.assign(starts, goals, how)
    width = len(str(count - 1))
    out = []
    with _reraise(path):
        for k in range(count):
            g = perm[k]
            goal_kw = {"tolerance": tolerance} if tolerance is not None else {}
            goal = Goal(position=goals[g], attitude=goal_atts[g] if params.fully_actuated else None, **goal_kw)
            out.append(VehicleSpec(name=f"{prefix}{k:0{width}d}", params=params, goal=goal, position=starts[k],
                                   attitude=atts[k], controller=controller, shape=shape, sensor=sensor,
                                   lidar=lidar))
    return out


def _check_latching_slots(vehicles, n_explicit: int) -> None:
    """With latching, goal slots (shapes at their goal poses) may touch but not overlap."""
    from ..geometry.proximity import Proximity
    from ..simulation.broadphase import pairs_numpy

    if len(vehicles) < 2:
        return
    pos = np.array([v.goal.position for v in vehicles], float)
    att = [v.goal.attitude if v.goal.attitude is not None else v.attitude for v in vehicles]
    rad = np.array([v.shape.bounding_radius for v in vehicles], float)
    queries: dict = {}
    for a, b in pairs_numpy(pos, rad, 1e-6).tolist():
        key = (id(vehicles[a].shape), id(vehicles[b].shape))
        if key not in queries:
            queries[key] = Proximity(vehicles[a].shape, vehicles[b].shape)
        d = queries[key].query_arrays(att[a], pos[a], att[b], pos[b])[0]
        if d < -1e-6:
            raise ScenarioError(f"the slot of {vehicles[b].name!r} overlaps the slot of {vehicles[a].name!r} by "
                                f"{-d:.3g} m; latching slots may touch but not overlap",
                                f"vehicles[{b}].goal.position" if b < n_explicit else "fleet.formation")


def _check_slots(shape, goals, atts, path: str) -> None:
    """Goal slots must not overlap (touching is fine: that is what latching is for)."""
    if len(goals) < 2:
        return
    from ..geometry.proximity import Proximity
    from ..simulation.broadphase import pairs_numpy

    q = None
    for a, b in pairs_numpy(goals, np.full(len(goals), shape.bounding_radius), 1e-6):
        q = q or Proximity(shape, shape)
        d, _, _, _ = q.query_arrays(atts[a], goals[a], atts[b], goals[b])
        if d < -1e-6:
            raise ScenarioError(f"goal slots {a} and {b} overlap by {-d:.3g} m; increase spacing or radius", path)


def _array_of_tables(v: Any, key: str) -> list:
    if isinstance(v, dict):
        raise ScenarioError(f"must be an array of tables (write [[{key}]], not [{key}]), got a table", key)
    if not isinstance(v, list):
        raise ScenarioError(f"must be an array of tables ([[{key}]]), got {_describe(v)}", key)
    return v


# --------------------------------------------------------------------------- public API

def check_goals(scenario, n_explicit: int | None = None) -> None:
    """Raise ScenarioError if a vehicle's shape at its goal overlaps an obstacle (at any time:
    an obstacle that appears later still occupies the goal). Touching is allowed."""
    from ..geometry.proximity import proximity
    from ..geometry.shapes import Pose

    n_explicit = len(scenario.vehicles) if n_explicit is None else n_explicit
    obs = scenario.obstacles
    if not obs:
        return
    centres = np.array([o.position for o in obs], float).reshape(-1, 3)
    radii = np.array([o.shape.bounding_radius for o in obs], float)
    for i, v in enumerate(scenario.vehicles):
        gp = np.asarray(v.goal.position, float)
        att = v.goal.attitude if v.goal.attitude is not None else v.attitude
        near = np.flatnonzero(np.linalg.norm(centres - gp, axis=1) <= radii + v.shape.bounding_radius + 1e-6)
        for j in near.tolist():
            o = obs[j]
            d = proximity(v.shape, Pose(gp, att), o.shape, Pose(o.position, o.attitude)).distance
            if d < -TOUCH_TOLERANCE:
                label = f" ({o.name!r})" if o.name else ""
                where = f"vehicles[{i}].goal.position" if i < n_explicit else "fleet.formation"
                raise ScenarioError(f"the goal of {v.name!r} lies inside obstacle obstacles[{j}]{label} "
                                    f"(signed distance {d:.3g} m): it cannot be reached", where)


def check_initial_clearance(scenario) -> None:
    """Raise ScenarioError if a vehicle starts inside or touching an obstacle present at t = 0
    or another vehicle (signed distance ≤ :data:`TOUCH_TOLERANCE`, through coal)."""
    from ..geometry.proximity import proximity
    from ..geometry.shapes import Pose

    vs = scenario.vehicles
    poses = [Pose(v.position, v.attitude) for v in vs]

    def contact(d: float) -> str:
        return "touching" if d >= -TOUCH_TOLERANCE else "inside"

    from ..simulation.broadphase import pairs_numpy

    earlier: list[list[int]] = [[] for _ in vs]   # vehicles k < i whose bounding spheres touch i's
    if len(vs) > 1:
        centres = np.array([v.position for v in vs], float)
        radii = np.array([v.shape.bounding_radius for v in vs], float)
        for a, b in pairs_numpy(centres, radii, 1e-6).tolist():
            earlier[b].append(a)
    for i, v in enumerate(vs):
        for j, o in enumerate(scenario.obstacles):
            if o.appears_at > 0.0:
                continue
            gap = float(np.linalg.norm(v.position - o.position))
            if gap > v.shape.bounding_radius + o.shape.bounding_radius + 1e-6:
                continue
            d = proximity(v.shape, poses[i], o.shape, Pose(o.position, o.attitude)).distance
            if d <= TOUCH_TOLERANCE:
                label = f" ({o.name!r})" if o.name else ""
                raise ScenarioError(f"the vehicle starts {contact(d)} obstacle obstacles[{j}]{label} "
                                    f"(signed distance {d:.3g} m)", f"vehicles[{i}].position")
        for k in earlier[i]:
            w = vs[k]
            d = proximity(v.shape, poses[i], w.shape, poses[k]).distance
            if d <= TOUCH_TOLERANCE:
                what = "overlapping" if d < -TOUCH_TOLERANCE else "touching"
                raise ScenarioError(f"the vehicle starts {what} vehicle vehicles[{k}] ({w.name!r}) "
                                    f"(signed distance {d:.3g} m)", f"vehicles[{i}].position")


def scenario_from_dict(data: Mapping[str, Any], *, source: str | None = None, base_dir=None):
    """Build and validate a Scenario from the parsed TOML tables (see the module docstring).

    Top-level keys: ``name`` (required), ``description``, ``duration`` (s), ``dt`` (s),
    ``substeps``, ``record_every``, ``stop_on_collision``, ``[environment]`` (``gravity``
    or ``orbit_rate``), ``[[vehicles]]`` and ``[[obstacles]]``, ``[fleet]`` (a generated
    fleet, see :mod:`gyroavoid.scenarios.fleet`; at least one vehicle in all) and
    ``[latching]`` (fields of :class:`~gyroavoid.simulation.latching.Latching`: every vehicle
    latches into its goal slot, see docs/fleet.md).

    A vehicle: ``name``, ``model`` (a key of :data:`gyroavoid.vehicles.MODELS`), ``position``,
    ``velocity``, ``attitude`` (unit quaternion w, x, y, z), ``angular_velocity`` (body),
    ``goal = { position, attitude?, tolerance? }``, ``controller`` (ControllerConfig fields,
    merged over the model's default; ``K_R``/``K_omega`` take a number or 3), ``params``
    (fields of the model's parameter dataclass), ``shape`` (``{ type = ..., ... }``),
    ``reference`` (fields of :class:`~gyroavoid.simulation.spec.Reference`), ``sensor``
    (fields of :class:`~gyroavoid.simulation.sensing.SensorConfig`: ``range``, ``fov_deg``,
    ``noise_std = [m, rad]``, ``rate_hz``, ``memory_s``, ``axis``, ``seed``) or ``lidar`` (fields
    of :class:`~gyroavoid.simulation.lidar.Lidar`: the controller flies on its points only,
    docs/meshes.md) and ``guarantee``
    (``a_max``, ``d_safe``, ``speed``, ``solve_for``, ``obstacle_radius``: the controller's
    ``detection_range`` or ``k_g`` set by :func:`~gyroavoid.control.guarantee.guaranteed_config`
    with the scenario's ``dt``; docs/control-bounds.md §7). A ``[fleet]`` table takes
    ``params``, ``controller``, ``shape``, ``sensor`` and ``guarantee`` as well.
    An obstacle: ``type`` (a registered shape type, :func:`gyroavoid.geometry.shape_types`)
    with the keys that type declares (the built-ins, :data:`SHAPE_TYPES`: sphere: ``radius``;
    box: ``size``; cylinder, capsule: ``radius``, ``length``; ellipsoid: ``radii``; convex:
    ``points``; hexagonal_prism: ``circumradius``, ``thickness``; halfspace: ``extent``,
    optional, the size of its drawn patch), and
    ``position``, ``attitude``, ``appears_at``, ``name``. A mesh obstacle, ``type = "mesh"``:
    ``file`` (STL/OBJ/PLY, relative to ``base_dir``, the scenario file's folder; the current
    folder when None), ``scale`` (a number or 3), ``threshold`` and ``max_pieces`` of the convex
    decomposition, and the pose keys; it becomes its convex pieces (docs/meshes.md).
    Raises :class:`ScenarioError` (``source`` attached) on the first problem found.
    """
    try:
        return _scenario(data, None if base_dir is None else Path(base_dir))
    except ScenarioError as err:
        err.source = source
        raise


def _scenario(data: Mapping[str, Any], base_dir: Path | None = None):
    from ..simulation.spec import Environment, Scenario

    tbl = _table(dict(data) if isinstance(data, Mapping) else data, None)
    _check_keys(tbl, _TOP_KEYS, None)
    name = _name(_require(tbl, "name", None), "name")
    description = _string(tbl["description"], "description") if "description" in tbl else ""
    kwargs: dict[str, Any] = {}
    for key in ("duration", "dt"):
        if key in tbl:
            kwargs[key] = _positive(tbl[key], key)
    duration = kwargs.get("duration", Scenario.duration)
    dt = kwargs.get("dt", Scenario.dt)
    if dt > duration:
        raise ScenarioError(f"must not exceed duration ({duration!r} s), got {dt!r}", "dt")
    periods = duration / dt
    if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
        raise ScenarioError(f"duration ({duration!r} s) must be a whole number of controller periods, "
                            f"got {periods:.6g} periods of {dt!r} s", "dt")
    for key in ("substeps", "record_every"):
        if key in tbl:
            kwargs[key] = _integer(tbl[key], key, minimum=1)
    if "stop_on_collision" in tbl:
        kwargs["stop_on_collision"] = _boolean(tbl["stop_on_collision"], "stop_on_collision")
    env = _environment(tbl["environment"]) if "environment" in tbl else Environment()

    _check_budget(tbl, duration, dt, kwargs.get("substeps", 1), kwargs.get("record_every", 1))

    if "vehicles" in tbl or "fleet" not in tbl:
        raw_vehicles = _array_of_tables(_require(tbl, "vehicles", None, "; add at least one [[vehicles]] table "
                                                 "(or a [fleet] table)"), "vehicles")
        if not raw_vehicles and "fleet" not in tbl:
            raise ScenarioError("at least one vehicle is needed", "vehicles")
    else:
        raw_vehicles = []
    vehicles = []
    seen: dict[str, int] = {}
    for i, rv in enumerate(raw_vehicles):
        spec = _vehicle(rv, i, dt)
        if spec.name in seen:
            raise ScenarioError(f"duplicate vehicle name {spec.name!r} (also vehicles[{seen[spec.name]}].name)",
                                f"vehicles[{i}].name")
        seen[spec.name] = i
        vehicles.append(spec)
    raw_obstacles = _array_of_tables(tbl["obstacles"], "obstacles") if "obstacles" in tbl else []
    obstacles = [o for j, ro in enumerate(raw_obstacles) for o in _obstacle(ro, j, base_dir)]
    if len(obstacles) > _limit("obstacles"):
        try:
            _check_limit("obstacles", len(obstacles), "obstacles (with the convex pieces of meshes) =")
        except LimitError as err:
            raise ScenarioError(f"{err}; use fewer obstacles or a larger mesh threshold", "obstacles") from None
    for j, o in enumerate(obstacles):
        if o.appears_at > duration:
            raise ScenarioError(f"must not exceed duration ({duration!r} s): the obstacle would never appear, "
                                f"got {o.appears_at!r}", f"obstacles[{j}].appears_at")
    if "fleet" in tbl:
        for spec in _fleet(tbl["fleet"], obstacles, dt):
            if spec.name in seen:
                raise ScenarioError(f"generated vehicle name {spec.name!r} is also vehicles[{seen[spec.name]}].name; "
                                    "choose another fleet name prefix", "fleet.name")
            vehicles.append(spec)
    if "latching" in tbl:
        kwargs["latching"] = _latching(tbl["latching"])
        _check_latching_slots(vehicles, len(raw_vehicles))

    with _reraise(None):
        scenario = Scenario(name=name, description=description, vehicles=tuple(vehicles),
                            obstacles=tuple(obstacles), environment=env, **kwargs)
    check_initial_clearance(scenario)
    check_goals(scenario, len(raw_vehicles))
    return scenario


def _planned_vehicles(tbl: Mapping) -> int:
    """How many vehicles the scenario table asks for (explicit ones and a [fleet]'s count)."""
    n = len(tbl["vehicles"]) if isinstance(tbl.get("vehicles"), list) else 0
    fleet = tbl.get("fleet")
    if isinstance(fleet, dict) and isinstance(fleet.get("count"), int) and not isinstance(fleet.get("count"), bool):
        n += max(0, fleet["count"])
    return n


def _check_budget(tbl: Mapping, duration: float, dt: float, substeps: int, record_every: int) -> None:
    """The work budget (limits.py), before any vehicle or obstacle is built."""
    n_veh = _planned_vehicles(tbl)
    steps = int(round(duration / dt))
    where = "fleet.count" if "fleet" in tbl else "vehicles"
    try:
        _check_limit("vehicles", n_veh)
        n_obs = len(tbl["obstacles"]) if isinstance(tbl.get("obstacles"), list) else 0
        if n_obs > _limit("obstacles"):
            where = "obstacles"
            _check_limit("obstacles", n_obs)
        where = "substeps" if substeps > 1 else "duration"
        _check_limit("work", float(steps) * substeps * max(n_veh, 1),
                     f"{steps} controller periods x {substeps} substeps x {max(n_veh, 1)} vehicle(s) =")
        where = "record_every"
        samples = steps // record_every + 2
        _check_limit("record_bytes", float(samples) * max(n_veh, 1) * _RECORDED_FLOATS * 8,
                     f"{samples} samples of {max(n_veh, 1)} vehicle(s) =")
    except LimitError as err:
        hint = {"record_every": "raise record_every or dt, or shorten duration",
                "duration": "shorten duration or raise dt", "substeps": "lower substeps, shorten duration or raise dt",
                "obstacles": "use fewer obstacles"}.get(where, "use fewer vehicles")
        raise ScenarioError(f"{err}; {hint}", where) from None


def _toml_error(err: tomllib.TOMLDecodeError) -> str:
    msg = " ".join(str(err).split())
    m = re.match(r"^(.*?)\s*\(at line (\d+), column (\d+)\)$", msg)
    if m:
        return f"invalid TOML at line {m.group(2)}, column {m.group(3)}: {m.group(1)}"
    m = re.match(r"^(.*?)\s*\(at end of document\)$", msg)
    if m:
        return f"invalid TOML at the end of the document: {m.group(1)}"
    return f"invalid TOML: {msg}"


def loads_scenario(text: str, *, source: str | None = None, base_dir=None):
    """Parse TOML text and build the validated Scenario (mesh files relative to ``base_dir``).
    Raises :class:`ScenarioError`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(_toml_error(err), source=source) from None
    except RecursionError:
        raise ScenarioError("invalid TOML: nested too deeply", source=source) from None
    return scenario_from_dict(data, source=source, base_dir=base_dir)


def load_scenario_file(path: str | os.PathLike):
    """Read a scenario ``.toml`` file. Raises :class:`ScenarioError` (missing file, bad TOML, bad field)."""
    p = Path(path)
    src = str(p)
    try:
        raw = read_input(p, "scenario file")
    except LimitError as err:
        raise ScenarioError(str(err)) from None
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {src}") from None
    except IsADirectoryError:
        raise ScenarioError(f"scenario path is a directory, not a .toml file: {src}") from None
    except OSError as err:
        raise ScenarioError(f"cannot read scenario file {src}: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ScenarioError(f"invalid TOML at line {line}: the file is not UTF-8 text", source=src) from None
    return loads_scenario(text, source=src, base_dir=p.resolve().parent)
