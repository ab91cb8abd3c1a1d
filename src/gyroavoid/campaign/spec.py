"""Campaign specification (TOML) → the list of runs, each identified by a content hash.

A campaign file::

    name = "small"
    description = "one line"
    model = "quadrotor"                    # a key of gyroavoid.scenarios.generators.MODEL_SETTINGS
    methods = ["gyroscopic", "apf", "cbf"] # ControllerConfig.type values ("none" too)
    seeds = 100                            # 0 … 99; or [3, 7, 11]; or { start = 1000, count = 100 }

    [run]                                  # optional, every scene: duration (s), dt (s)
    duration = 30.0

    [status]                               # optional thresholds of the status definitions
    stuck_speed = 0.02                     # m/s (runner.py)
    stuck_window = 0.2                     # fraction of the run, at its end

    [controller]                           # ControllerConfig overrides for every method
    detection_range = 1.0
    [controller.apf]                       # ... and for one method
    apf_gain = { grid = [0.01, 0.02] }

    [[scenes]]                             # one or more scene generators
    kind = "sphere-field"                  # a key of GENERATORS
    count = { grid = [4, 8, 12] }          # the generator's parameters
    radius = [0.2, 0.4]

A parameter value is fixed (a number, string, bool or array, e.g. a [min, max] range), a
grid axis ``{ grid = [v1, v2, ...] }`` (axes multiply), or random, drawn once per scene
seed: ``{ uniform = [lo, hi] }``, ``{ int_uniform = [lo, hi] }`` (inclusive) or
``{ choice = [v1, v2, ...] }``. Random draws come from a generator seeded by (seed, scene
entry, parameter), so every method sees the same scene. The runs are: for each scene
entry, each grid combination of its parameters, each seed, each method and each grid
combination of that method's controller overrides.

Vehicle tables (docs/control-bounds.md §7 has the fields; the scenario loader checks them):

    [params]                               # the model's parameter set, e.g. the thrust bound
    thrust_max = { grid = [0.1, 0.2, 0.5, 1.0] }

    [sensor]                               # absent: perfect sensing within detection_range
    noise_std = { grid = [[0.0, 0.0], [0.1, 0.0]] }   # fields of SensorConfig, and
    enabled = true                         # bool or { grid = [false, true] }: no sensor when false

    [guarantee]                            # guarantee-aware activation (control/guarantee.py)
    enabled = { grid = [false, true] }     # false: not applied (its other fields are dropped)
    a_max = { expr = "0.5 * params.thrust_max / params.mass" }
    d_safe = 0.1
    solve_for = "detection_range"          # or "gain"; "speed" with the approach generator

Each of ``[params]``, ``[sensor]``, ``[guarantee]`` and ``[controller]`` may also be given
inside a ``[[scenes]]`` entry (``[scenes.params]`` after that entry's ``[[scenes]]`` line):
the entry's values replace the top-level ones field by field, so one campaign holds several
one-factor-at-a-time sweeps, one per entry. An entry may have a ``label`` (a string, shown
by the report; part of the run identity, so a configuration shared by two labelled entries
runs once per entry and each sweep is complete on its own).

``{ expr = "..." }`` computes a value of ``[params]``, ``[controller]``, ``[sensor]`` or
``[guarantee]`` per run from numbers, ``+ - * / **``, ``min``, ``max``, ``sqrt``, ``abs``,
integer indexing (``scene.radius[1]``), ``seed`` and the run's resolved values of the groups
resolved before it, in the order scene, params, controller, sensor, guarantee: ``scene.X``
(the entry's generator parameters as given, after random draws), ``params.X`` (the model's
parameter set with the campaign's values, e.g. ``params.mass``, ``params.thrust_max``),
``controller.X`` (the model's default controller with the overrides), ``sensor.X``. So
``[params]`` expressions may use ``scene`` and ``seed`` only, and ``[guarantee]`` ones all
four. The resolved number (not the expression) enters the run's identity. A sensor's
``seed`` defaults to the scene seed, so every scene draws its own noise.

A run is identified by the SHA-256 of the canonical JSON of (model, scene kind and resolved
parameters, seed, method, resolved controller overrides, status thresholds, gyroavoid
version, a digest of the model's default gains (:func:`defaults_digest`: a database made
with other defaults is not resumed as if its runs were done), and — only when given — the
resolved vehicle tables and the entry's label): the same run always has the same hash, so a
resumed campaign skips it. Every run also carries
its grid coordinates (``RunSpec.axes``: ``"params.thrust_max"``, ``"guarantee.enabled"``,
``"controller.detection_range"``, ``"scene.count"``, ...), which the report groups by.
"""
from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .. import checks
from ..errors import ScenarioError

__all__ = ["CampaignSpec", "RunSpec", "load_campaign", "loads_campaign", "builtin_campaigns", "method_available",
           "gyroavoid_version", "defaults_digest", "DEFAULT_STUCK_SPEED", "DEFAULT_STUCK_WINDOW", "VEHICLE_TABLES"]

DEFAULT_STUCK_SPEED = 0.02    # m/s
DEFAULT_STUCK_WINDOW = 0.2    # fraction of the run
#: the vehicle tables a campaign can set or sweep (same fields as a scenario's vehicle table)
VEHICLE_TABLES = ("params", "sensor", "lidar", "guarantee")
_TOP_KEYS = ("name", "description", "model", "methods", "seeds", "run", "status", "controller", "scenes") + VEHICLE_TABLES
_ENTRY_TABLES = VEHICLE_TABLES + ("controller",)
_RUN_KEYS = ("duration", "dt")
_STATUS_KEYS = ("stuck_speed", "stuck_window")
_RANDOM_KINDS = ("uniform", "int_uniform", "choice")
MAX_RUNS = 200_000   # default of the campaign_runs limit (GYROAVOID_MAX_RUNS, gyroavoid.limits)
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
# expressions: what each group may refer to (groups are resolved in this order)
_EXPR_SCOPE = {"scene": (), "params": ("scene",), "controller": ("scene", "params"),
               "sensor": ("scene", "params", "controller"), "lidar": ("scene", "params", "controller"),
               "guarantee": ("scene", "params", "controller", "sensor", "lidar")}
_EXPR_FUNCS = {"min": min, "max": max, "sqrt": math.sqrt, "abs": abs}


@functools.cache
def gyroavoid_version() -> str:
    """The installed distribution's version (read once per process: every row carries it)."""
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("gyroavoid")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


def _gains_of(cfg) -> dict:
    """A controller's fields as a dict, without ``gains`` while it is None (a built-in method's):
    the digest of the defaults stayed what it was before registered methods had gains."""
    d = dataclasses.asdict(cfg)
    if d.get("gains") is None:
        d.pop("gains", None)
    return d


@functools.cache
def defaults_digest(model: str) -> str:
    """16 hex digits of SHA-256 over the model's default controller for every profile (the
    default parameter set's): changes whenever a default gain does, so that a campaign
    database written with other defaults is run again rather than resumed. "" for a model
    whose parameters cannot be built without arguments."""
    from ..control.config import PROFILES
    from ..vehicles import MODELS
    cls = MODELS.get(model)
    try:
        params = cls()   # type: ignore[misc]
        data = {prof: _gains_of(params.default_controller(prof)) for prof in PROFILES}
    except Exception:   # noqa: BLE001 - a registered model without a default parameter set
        return ""
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def method_available(method: str) -> bool:
    """Whether ``method`` is an avoidance method (a ControllerConfig.type): a built-in one or one
    registered in this process (:mod:`gyroavoid.control.methods`)."""
    from ..control.methods import method_names
    return method in method_names()


@dataclass(frozen=True)
class RunSpec:
    """One simulation of a campaign: plain data (picklable, JSON-able)."""

    campaign: str
    model: str
    kind: str
    scene_params: Mapping[str, Any]     # generator parameters, resolved (no grids, no random draws)
    seed: int
    method: str
    controller: Mapping[str, Any]       # ControllerConfig overrides, resolved (type = method included)
    stuck_speed: float = DEFAULT_STUCK_SPEED
    stuck_window: float = DEFAULT_STUCK_WINDOW
    version: str = field(default_factory=gyroavoid_version)
    #: the vehicle tables, resolved: {"params": {...}, "sensor": {...} | None, "guarantee": {...} | None};
    #: only the tables the campaign gives (None: given but disabled)
    vehicle: Mapping[str, Any] = field(default_factory=dict)
    label: str | None = None            # the scene entry's label
    axes: Mapping[str, Any] = field(default_factory=dict)   # grid coordinates ("params.thrust_max": 0.5, ...)

    def identity(self) -> dict:
        out = {"model": self.model, "scene": {"kind": self.kind, "params": dict(self.scene_params)},
               "seed": self.seed, "method": self.method, "controller": dict(self.controller),
               "status": {"stuck_speed": self.stuck_speed, "stuck_window": self.stuck_window},
               "version": self.version, "defaults": defaults_digest(self.model)}
        if self.vehicle:       # only when given, so campaigns without vehicle tables keep their hashes
            out["vehicle"] = {k: (dict(v) if v is not None else None) for k, v in self.vehicle.items()}
        if self.label is not None:
            out["label"] = self.label
        return out

    @property
    def hash(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    def generator_kwargs(self) -> dict:
        """Keyword arguments of :func:`gyroavoid.scenarios.generators.generate` beyond kind, seed
        and model: controller overrides, vehicle tables and the generator parameters."""
        v = self.vehicle
        out = {"controller": controller_overrides(self.controller)}
        if v.get("params"):
            out["vehicle_params"] = dict(v["params"])
        if v.get("sensor") is not None:
            out["sensor"] = dict(v["sensor"])
        if v.get("lidar") is not None:
            out["lidar"] = dict(v["lidar"])
        if v.get("guarantee") is not None:
            out["guarantee"] = dict(v["guarantee"])
        out.update(dict(self.scene_params))
        return out


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    model: str
    methods: tuple[str, ...]
    runs: tuple[RunSpec, ...]
    source: str | None = None

    @property
    def n_scenes(self) -> int:
        """Distinct scenes (scene entry × scene parameters × seed)."""
        return len({(r.kind, json.dumps(dict(r.scene_params), sort_keys=True), r.seed) for r in self.runs})


# --------------------------------------------------------------------------- parsing helpers

def _err(problem, path):
    return ScenarioError(problem, path)


def _check_keys(tbl, allowed, path):
    for k in tbl:
        if k not in allowed:
            where = f"{path}.{k}" if path else k
            raise _err(f"unknown key; allowed: {', '.join(allowed)}", where)


def _jsonable(v, path):
    if isinstance(v, bool) or isinstance(v, str):
        return v
    if isinstance(v, int):
        return v
    if isinstance(v, float):
        if not math.isfinite(v):
            raise _err(f"must be finite, got {v!r}", path)
        return v
    if isinstance(v, list):
        return [_jsonable(x, f"{path}[{i}]") for i, x in enumerate(v)]
    if isinstance(v, dict):   # a table (a registered method's gains)
        return {str(k): _jsonable(x, f"{path}.{k}") for k, x in v.items()}
    raise _err(f"must be a number, string, boolean, array or table, got {type(v).__name__}", path)


def _axis(v, path, group=None):
    """('fixed', value) | ('grid', [values]) | ('random', kind, args) | ('expr', source, tree).

    ``group``: the table the value belongs to ("params", "controller", "sensor", "guarantee");
    expressions are allowed only there (None: a generator parameter)."""
    if isinstance(v, dict):
        if len(v) != 1:
            raise _err("a table value must have exactly one key: grid, uniform, int_uniform, choice or expr", path)
        (k, a), = v.items()
        if k == "grid":
            if not isinstance(a, list) or not a:
                raise _err("grid: must be a non-empty array of values", path)
            return ("grid", [_jsonable(x, f"{path}.grid[{i}]") for i, x in enumerate(a)])
        if k in ("uniform", "int_uniform"):
            ok = (isinstance(a, list) and len(a) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                               and math.isfinite(x) for x in a) and a[0] <= a[1])
            if k == "int_uniform":
                ok = ok and all(isinstance(x, int) for x in a)
            if not ok:
                raise _err(f"{k}: must be [low, high] with low <= high{' (integers)' if k == 'int_uniform' else ''}", path)
            return ("random", k, list(a))
        if k == "choice":
            if not isinstance(a, list) or not a:
                raise _err("choice: must be a non-empty array of values", path)
            return ("random", k, [_jsonable(x, f"{path}.choice[{i}]") for i, x in enumerate(a)])
        if k == "expr":
            if group is None:
                raise _err("expr: not allowed for a generator parameter (only in [params], [controller], [sensor] "
                           "and [guarantee])", path)
            if not isinstance(a, str) or not a.strip():
                raise _err("expr: must be a non-empty string", path)
            return ("expr", a, _compile_expr(a, group, path))
        raise _err(f"unknown value table {k!r}; use grid, uniform, int_uniform, choice or expr", path)
    return ("fixed", _jsonable(v, path))


def _compile_expr(src: str, group: str, path: str):
    """Parse ``src`` and check it uses only numbers, arithmetic, the allowed functions, ``seed``
    and ``<group>.<field>`` references to groups resolved before ``group``."""
    from ..limits import MAX_EXPR_CHARS, MAX_EXPR_NODES
    if len(src) > MAX_EXPR_CHARS:
        raise _err(f"expr: {len(src)} characters, limit {MAX_EXPR_CHARS}", path)
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as err:
        raise _err(f"expr {src[:60]!r}: invalid syntax ({getattr(err, 'msg', None) or type(err).__name__})",
                   path) from None
    nodes = sum(1 for _ in ast.walk(tree))
    if nodes > MAX_EXPR_NODES:
        raise _err(f"expr: {nodes} syntax nodes, limit {MAX_EXPR_NODES}", path)
    scope = _EXPR_SCOPE[group]
    ops = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Load) + ops):
            continue
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise _err(f"expr {src!r}: only numbers are allowed as constants", path)
            continue
        if isinstance(node, ast.Call):
            if not (isinstance(node.func, ast.Name) and node.func.id in _EXPR_FUNCS) or node.keywords:
                raise _err(f"expr {src!r}: only {', '.join(_EXPR_FUNCS)} can be called (positional arguments)", path)
            continue
        if isinstance(node, ast.Attribute):
            if not isinstance(node.value, ast.Name):
                raise _err(f"expr {src!r}: references are group.field (e.g. params.mass)", path)
            if node.value.id not in scope:
                allowed = ", ".join(f"{g}.X" for g in scope) or "nothing but seed"
                raise _err(f"expr {src!r}: {group} can refer to {allowed} (groups resolve in the order "
                           "scene, params, controller, sensor, guarantee)", path)
            continue
        if isinstance(node, ast.Subscript):
            sl = node.slice
            if not (isinstance(sl, ast.Constant) and isinstance(sl.value, int) and not isinstance(sl.value, bool)):
                raise _err(f"expr {src!r}: an index must be an integer constant", path)
            continue
        if isinstance(node, ast.Name):
            if node.id == "seed" or node.id in _EXPR_FUNCS or node.id in scope:
                continue
            raise _err(f"expr {src!r}: unknown name {node.id!r}; use seed or "
                       f"{', '.join(f'{g}.X' for g in scope) or 'numbers'}", path)
        raise _err(f"expr {src!r}: {type(node).__name__} is not allowed", path)
    return tree


def _eval_expr(src: str, tree, ctx: Mapping[str, Any], path: str):
    def ev(n):
        if isinstance(n, ast.Expression):
            return ev(n.body)
        if isinstance(n, ast.Constant):
            return n.value
        if isinstance(n, ast.Name):
            if n.id == "seed":
                return ctx["seed"]
            raise _err(f"expr {src!r}: {n.id!r} needs a field ({n.id}.X)", path)
        if isinstance(n, ast.Attribute):
            grp = ctx[n.value.id]
            if n.attr not in grp:
                where = " (give it in the entry: only the parameters given are known)" if n.value.id == "scene" else ""
                raise _err(f"expr {src!r}: {n.value.id}.{n.attr} is not known{where}", path)
            val = grp[n.attr]
            if isinstance(val, _Pending):
                raise _err(f"expr {src!r}: {n.value.id}.{n.attr} is itself an expression", path)
            if val is None:
                raise _err(f"expr {src!r}: {n.value.id}.{n.attr} is not set", path)
            return val
        if isinstance(n, ast.Subscript):
            base = ev(n.value)
            if not isinstance(base, (list, tuple)) or not -len(base) <= n.slice.value < len(base):
                raise _err(f"expr {src!r}: index {n.slice.value} out of range", path)
            return base[n.slice.value]
        if isinstance(n, ast.Call):
            return _EXPR_FUNCS[n.func.id](*[num(ev(a)) for a in n.args])
        if isinstance(n, ast.UnaryOp):
            x = num(ev(n.operand))
            return -x if isinstance(n.op, ast.USub) else +x
        a, b = num(ev(n.left)), num(ev(n.right))
        op = n.op
        if isinstance(op, ast.Add):
            return a + b
        if isinstance(op, ast.Sub):
            return a - b
        if isinstance(op, ast.Mult):
            return a * b
        if isinstance(op, ast.Div):
            return a / b
        if isinstance(a, int) and isinstance(b, int) and 0 <= b <= 64:
            return a ** b
        return float(a) ** float(b)    # OverflowError (an error line) instead of a huge integer

    def num(x):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise _err(f"expr {src!r}: {x!r} is not a number", path)
        if isinstance(x, int) and abs(x) > 2**63:
            return float(x)            # bounded integers only; float() raises OverflowError beyond 1e308
        return x

    try:
        out = num(ev(tree))
    except ScenarioError:
        raise
    except (ArithmeticError, ValueError, TypeError, RecursionError) as err:
        raise _err(f"expr {src!r}: {type(err).__name__}: {err}", path) from None
    if isinstance(out, complex) or not math.isfinite(out):
        raise _err(f"expr {src!r}: gives {out!r}, not a finite number", path)
    return out


class _Pending:
    """Placeholder for a value still to be computed by an expression."""


def _grid(axes: dict[str, tuple]) -> list[dict]:
    """Every combination of the grid axes (fixed and random entries kept as they are)."""
    keys = [k for k, a in axes.items() if a[0] == "grid"]
    combos = itertools.product(*[axes[k][1] for k in keys]) if keys else [()]
    out = []
    for combo in combos:
        d = {}
        for k, a in axes.items():
            d[k] = a if a[0] != "grid" else ("fixed", combo[keys.index(k)])
        out.append(d)
    return out


def _resolve(axes: dict[str, tuple], seed: int, salt: str) -> dict:
    """Fixed values and random draws; expressions are left as ``_Pending`` (see :func:`_finish`)."""
    out = {}
    for k in sorted(axes):
        a = axes[k]
        if a[0] == "fixed":
            out[k] = a[1]
            continue
        if a[0] == "expr":
            out[k] = _Pending()
            continue
        digest = hashlib.sha256(f"{salt}/{k}".encode()).digest()
        rng = np.random.default_rng([seed, int.from_bytes(digest[:8], "little")])
        kind, args = a[1], a[2]
        if kind == "uniform":
            out[k] = float(rng.uniform(args[0], args[1]))
        elif kind == "int_uniform":
            out[k] = int(rng.integers(args[0], args[1] + 1))
        else:
            out[k] = args[int(rng.integers(len(args)))]
    return out


def _finish(values: dict, axes: dict[str, tuple], ctx: dict, group: str, origins: Mapping[str, str]) -> dict:
    """Evaluate the expressions of one group (``ctx`` holds the earlier groups)."""
    for k in sorted(values):
        if isinstance(values[k], _Pending):
            _, src, tree = axes[k]
            values[k] = _eval_expr(src, tree, ctx, f"{origins[k]}.{k}")
    return values


def _seeds(v, path="seeds") -> list[int]:
    if isinstance(v, bool):
        raise _err("must be a count, an array of integers or { start, count }", path)
    from ..limits import LimitError, check
    if isinstance(v, int):
        checks.at_least(v, path, 1)
        try:
            check("campaign_runs", v)
        except LimitError as err:
            raise _err(f"{err} (one run per seed at least)", path) from None
        return list(range(v))
    if isinstance(v, list):
        if not v or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v):
            raise _err("must be a non-empty array of integers >= 0", path)
        if len(set(v)) != len(v):
            raise _err("has repeated seeds", path)
        return list(v)
    if isinstance(v, dict):
        _check_keys(v, ("start", "count"), path)
        start = checks.integer(v.get("start", 0), f"{path}.start", minimum=0)
        count = checks.integer(v.get("count"), f"{path}.count", minimum=1)
        try:
            check("campaign_runs", count)
        except LimitError as err:
            raise _err(f"{err} (one run per seed at least)", f"{path}.count") from None
        return list(range(start, start + count))
    raise _err("must be a count, an array of integers or { start = ..., count = ... }", path)


# --------------------------------------------------------------------------- vehicle and controller tables

def _table_fields(group: str, model: str) -> tuple[str, ...]:
    from ..scenarios.generators import MODEL_SETTINGS
    from ..scenarios.loader import _GUARANTEE_KEYS
    from ..simulation.sensing import SensorConfig
    if group == "params":
        cls = MODEL_SETTINGS[model].params
        extra = ("preset",) if hasattr(cls, "presets") else ()   # named parameter sets (vehicles/multirotors.py)
        return tuple(f.name for f in dataclasses.fields(cls) if f.init) + extra
    if group == "sensor":
        return tuple(f.name for f in dataclasses.fields(SensorConfig) if f.init) + ("enabled",)
    if group == "lidar":
        from ..simulation.lidar import Lidar
        return tuple(f.name for f in dataclasses.fields(Lidar) if f.init) + ("enabled",)
    return tuple(_GUARANTEE_KEYS) + ("enabled",)


def _vehicle_table(tbl, group: str, model: str, path: str) -> dict[str, tuple]:
    """Axes of one vehicle table (``[params]``, ``[sensor]``, ``[lidar]``, ``[guarantee]``)."""
    if not isinstance(tbl, dict):
        raise _err("must be a table", path)
    allowed = _table_fields(group, model)
    for k in tbl:
        if k not in allowed:
            what = f" for model {model!r}" if group == "params" else ""
            raise _err(f"unknown {group} field{what}; allowed: {', '.join(allowed)}", f"{path}.{k}")
    axes = {k: _axis(v, f"{path}.{k}", group) for k, v in tbl.items()}
    en = axes.get("enabled")
    if en is not None:
        vals = [en[1]] if en[0] == "fixed" else en[1] if en[0] == "grid" else None
        if vals is None or not all(isinstance(x, bool) for x in vals):
            raise _err("must be true, false or { grid = [false, true] }", f"{path}.enabled")
    return axes


def _controller_tables(ctrl, methods, path: str):
    """(common axes, per-method axes) of a ``[controller]`` table."""
    from ..control.config import ControllerConfig
    from ..control.methods import method_names

    if not isinstance(ctrl, dict):
        raise _err("must be a table", path)
    fields = [f for f in ControllerConfig.__dataclass_fields__ if f != "type"]
    common: dict[str, tuple] = {}
    per_method: dict[str, dict[str, tuple]] = {m: {} for m in methods}
    for k, v in ctrl.items():
        if k in method_names():
            if not isinstance(v, dict):
                raise _err("must be a table of controller overrides for this method", f"{path}.{k}")
            if k not in methods:
                raise _err(f"overrides a method that is not in methods ({', '.join(methods)})", f"{path}.{k}")
            for k2, v2 in v.items():
                if k2 not in fields:
                    raise _err(f"unknown controller field; allowed: {', '.join(fields)}", f"{path}.{k}.{k2}")
                per_method[k][k2] = _axis(v2, f"{path}.{k}.{k2}", "controller")
        elif k in fields:
            common[k] = _axis(v, f"{path}.{k}", "controller")
        else:
            raise _err(f"unknown controller field or method; allowed: {', '.join(fields)} or a method table",
                       f"{path}.{k}")
    return common, per_method


def _defaults(model: str) -> tuple[dict, dict, dict, dict]:
    """The model's parameter set, default controller, the default sensor and lidar as JSON-like dicts."""
    from ..control.config import DEFAULT_PROFILE
    from ..scenarios.generators import MODEL_SETTINGS
    from ..simulation.sensing import SensorConfig

    def plain(obj):
        out = {}
        for f in dataclasses.fields(obj):
            if not f.init:
                continue
            v = getattr(obj, f.name)
            out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v] if isinstance(v, tuple) else v
        return out

    params = MODEL_SETTINGS[model].params()
    from ..simulation.lidar import Lidar
    return plain(params), plain(params.default_controller(DEFAULT_PROFILE)), plain(SensorConfig()), plain(Lidar())


# --------------------------------------------------------------------------- the spec

def campaign_from_dict(data: Mapping[str, Any], source: str | None = None) -> CampaignSpec:
    try:
        return _campaign(data, source)
    except ScenarioError as err:
        err.source = source
        raise


def _campaign(data, source):
    from ..scenarios.generators import GENERATORS, MODEL_SETTINGS, generate

    _check_keys(data, _TOP_KEYS, None)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _err("is required: a non-empty string", "name")
    if not _NAME_RE.match(name):   # it names the default database file campaigns/<name>.sqlite
        raise _err("must be a name made of letters, digits, '.', '_' and '-' (starting with a letter or digit), "
                   f"got {name[:60]!r}", "name")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _err("must be a string", "description")
    model = data.get("model")
    if model not in MODEL_SETTINGS:
        raise _err(f"must be one of {', '.join(MODEL_SETTINGS)}, got {model!r}", "model")
    methods = data.get("methods")
    if not isinstance(methods, list) or not methods:
        raise _err("is required: a non-empty array of method names", "methods")
    from ..control.methods import method_names
    for i, m in enumerate(methods):
        if not method_available(m):
            raise _err(f"must be one of {', '.join(method_names())}, got {m!r}", f"methods[{i}]")
    if len(set(methods)) != len(methods):
        raise _err("has a repeated method", "methods")
    seeds = _seeds(data.get("seeds", 1))
    run = data.get("run", {})
    if not isinstance(run, dict):
        raise _err("must be a table", "run")
    _check_keys(run, _RUN_KEYS, "run")
    run_params = {k: checks.positive(v, f"run.{k}") for k, v in run.items()}
    status = data.get("status", {})
    if not isinstance(status, dict):
        raise _err("must be a table", "status")
    _check_keys(status, _STATUS_KEYS, "status")
    stuck_speed = checks.positive(status.get("stuck_speed", DEFAULT_STUCK_SPEED), "status.stuck_speed")
    stuck_window = checks.positive(status.get("stuck_window", DEFAULT_STUCK_WINDOW), "status.stuck_window")
    if stuck_window > 1.0:
        raise _err(f"must be a fraction in (0, 1], got {stuck_window}", "status.stuck_window")

    # controller overrides: common, then per method; vehicle tables
    top_common, top_method = _controller_tables(data.get("controller", {}), methods, "controller")
    top_vehicle = {g: _vehicle_table(data[g], g, model, g) for g in VEHICLE_TABLES if g in data}

    scenes = data.get("scenes")
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, dict) for s in scenes):
        raise _err("is required: an array of tables ([[scenes]]) with a kind each", "scenes")
    entries = []
    for i, s in enumerate(scenes):
        path = f"scenes[{i}]"
        kind = s.get("kind")
        if kind not in GENERATORS:
            raise _err(f"must be one of {', '.join(GENERATORS)}, got {kind!r}", f"{path}.kind")
        label = s.get("label")
        if label is not None and (not isinstance(label, str) or not label.strip()):
            raise _err("must be a non-empty string", f"{path}.label")
        axes = {k: _axis(v, f"{path}.{k}") for k, v in s.items() if k not in ("kind", "label") + _ENTRY_TABLES}
        for k, v in run_params.items():
            axes.setdefault(k, ("fixed", v))
        # vehicle tables: the entry's fields over the top-level ones; where each field was given
        vehicle: dict[str, dict[str, tuple]] = {}
        origins: dict[str, dict[str, str]] = {}
        for g in VEHICLE_TABLES:
            if g in top_vehicle or g in s:
                mine = _vehicle_table(s[g], g, model, f"{path}.{g}") if g in s else {}
                vehicle[g] = {**top_vehicle.get(g, {}), **mine}
                origins[g] = {**{k: g for k in top_vehicle.get(g, {})}, **{k: f"{path}.{g}" for k in mine}}
        e_common, e_method = _controller_tables(s.get("controller", {}), methods, f"{path}.controller")
        method_axes, method_origins = {}, {}
        for m in methods:
            layers = [(top_common, "controller"), (top_method[m], f"controller.{m}"),
                      (e_common, f"{path}.controller"), (e_method[m], f"{path}.controller.{m}")]
            method_axes[m] = {k: a for tbl, _ in layers for k, a in tbl.items()}
            method_origins[m] = {k: where for tbl, where in layers for k in tbl}
        entries.append((i, kind, label, axes, vehicle, origins, method_axes, method_origins))

    version = gyroavoid_version()
    d_params, d_ctrl, d_sensor, d_lidar = _defaults(model)
    runs: dict[str, RunSpec] = {}

    def entry_grid(axes, vehicle):
        flat = {f"scene.{k}": a for k, a in axes.items()}
        for g, tbl in vehicle.items():
            flat.update({f"{g}.{k}": a for k, a in tbl.items()})
        return flat, _grid(flat)

    def n_combos(axes) -> int:     # the size of _grid(axes), without building it
        return math.prod(len(a[1]) for a in axes.values() if a[0] == "grid")

    total = 0
    for i, kind, label, axes, vehicle, origins, method_axes, _ in entries:
        flat = {f"scene.{k}": a for k, a in axes.items()}
        for g, tbl in vehicle.items():
            flat.update({f"{g}.{k}": a for k, a in tbl.items()})
        total += len(seeds) * n_combos(flat) * sum(n_combos(method_axes[m]) for m in methods)
    from ..limits import LimitError, check
    try:
        check("campaign_runs", total)
    except LimitError as err:
        raise _err(str(err), "seeds") from None
    checked: set = set()
    for i, kind, label, axes, vehicle, origins, method_axes, method_origins in entries:
        flat, combos = entry_grid(axes, vehicle)
        grid_names = [k for k, a in flat.items() if a[0] == "grid"]
        method_combos = {m: _grid(method_axes[m]) for m in methods}
        ctrl_grid = {m: [k for k, a in method_axes[m].items() if a[0] == "grid"] for m in methods}
        for gi, combo in enumerate(combos):
            scene_axes = {k[6:]: a for k, a in combo.items() if k.startswith("scene.")}
            veh_axes = {g: {k[len(g) + 1:]: a for k, a in combo.items() if k.startswith(g + ".")} for g in vehicle}
            coords = {k: combo[k][1] for k in grid_names}
            for seed in seeds:
                sp = _resolve(scene_axes, seed, f"scenes[{i}]")
                ctx: dict[str, Any] = {"seed": seed, "scene": sp}
                vres = {g: _resolve(veh_axes[g], seed, f"scenes[{i}]/{g}") for g in vehicle}
                if "params" in vres:
                    _finish(vres["params"], veh_axes["params"], ctx, "params", origins["params"])
                ctx["params"] = {**d_params, **vres.get("params", {})}
                for m in methods:
                    for ci, cc in enumerate(method_combos[m]):
                        cp = _resolve(cc, seed, f"controller/{m}")
                        mctx = dict(ctx)
                        mctx["controller"] = {**d_ctrl, **cp}
                        _finish(cp, cc, mctx, "controller", method_origins[m])
                        mctx["controller"] = {**d_ctrl, **cp}
                        cp["type"] = m
                        veh: dict[str, Any] = {}
                        if "params" in vres:
                            veh["params"] = dict(vres["params"])
                        for g in ("sensor", "lidar", "guarantee"):
                            if g not in vres:
                                continue
                            vals = dict(vres[g])
                            enabled = vals.pop("enabled", True)
                            if not enabled:
                                veh[g] = None
                                mctx[g] = {}
                                continue
                            _finish(vals, veh_axes[g], mctx, g, origins[g])
                            veh[g] = vals
                            mctx[g] = {**d_sensor, **vals} if g == "sensor" else {**d_lidar, **vals} if g == "lidar" \
                                else vals
                        axes_m = {**coords, **{f"controller.{k}": cc[k][1] for k in ctrl_grid[m]}}
                        r = RunSpec(name, model, kind, sp, seed, m, cp, stuck_speed, stuck_window, version,
                                    veh, label, axes_m)
                        key = (i, gi, m, ci)
                        if key not in checked:     # validate once per combination, on its first seed
                            checked.add(key)
                            _validate(generate, r, f"scenes[{i}]", origins, method_origins[m])
                        runs.setdefault(r.hash, r)
    return CampaignSpec(name, desc, model, tuple(methods), tuple(runs.values()), source)


def _validate(generate, run: RunSpec, path: str, origins: Mapping[str, Mapping[str, str]],
              ctrl_origins: Mapping[str, str]):
    """Build the scene once: bad generator parameters or values become ScenarioErrors at the field
    where the campaign gives them."""
    from ..limits import LimitError, check
    try:
        sc = generate(run.kind, run.seed, run.model, **run.generator_kwargs()).scenario
    except (ValueError, TypeError) as err:
        raise _remap(err, run, path, origins, ctrl_origins) from None
    try:
        check("work", float(sc.n_steps) * sc.substeps * len(sc.vehicles),
              f"each run needs {sc.n_steps} controller periods x {sc.substeps} substeps x {len(sc.vehicles)} "
              "vehicle(s) =")
    except LimitError as err:
        raise _err(str(err), f"{path}.duration") from None


def _remap(err, run: RunSpec, path: str, origins, ctrl_origins) -> ScenarioError:
    """A generator's error as a ScenarioError at the field where the campaign gives the value."""
    msg = " ".join(str(err).split())
    key, sep, problem = msg.partition(": ")
    if isinstance(err, ScenarioError) and err.path:
        key, sep, problem = err.path, ": ", err.problem
    head, dot, rest = key.partition(".")
    fld = rest.split(".")[0].split("[")[0] if dot else ""
    if sep and head == "controller":
        where = ctrl_origins.get(fld, f"controller.{run.method}")
        return _err(problem, f"{where}.{rest}")
    if sep and head in VEHICLE_TABLES:
        where = origins.get(head, {}).get(fld)
        if where is None:        # a field the campaign does not give (a default, or the guarantee's result)
            where = next(iter(origins.get(head, {}).values()), head) if head in origins else head
        return _err(problem, f"{where}.{rest}")
    if sep and key.replace("_", "").isalnum():
        return _err(problem, f"{path}.{key}")
    return _err(msg, path)


def controller_overrides(cp: Mapping[str, Any]) -> dict:
    """RunSpec.controller → keyword arguments of ControllerConfig.with_overrides."""
    out = {}
    for k, v in cp.items():
        if k in ("K_R", "K_omega") and isinstance(v, (int, float)):
            out[k] = (float(v),) * 3
        elif isinstance(v, list):
            out[k] = tuple(v)
        else:
            out[k] = v
    return out


def loads_campaign(text: str, source: str | None = None) -> CampaignSpec:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"invalid TOML: {' '.join(str(err).split())}", None, source) from None
    except RecursionError:
        raise ScenarioError("invalid TOML: nested too deeply", None, source) from None
    return campaign_from_dict(data, source)


def builtin_campaigns() -> dict[str, Any]:
    """name → file (importlib traversable) of the built-in campaigns (``campaign/builtin/*.toml``)."""
    root = resources.files("gyroavoid.campaign").joinpath("builtin")
    out = {}
    for f in sorted(root.iterdir(), key=lambda p: p.name):
        if f.name.endswith(".toml"):
            out[f.name[:-5]] = f
    return out


def load_campaign(name_or_path: str | os.PathLike) -> CampaignSpec:
    """A built-in campaign by name (file stem) or a campaign TOML file."""
    s = os.fspath(name_or_path)
    builtins = builtin_campaigns()
    if s in builtins and not s.endswith(".toml"):
        f = builtins[s]
        return loads_campaign(f.read_text(encoding="utf-8"), f"builtin/{f.name}")
    p = Path(s)
    if not p.exists():
        raise ScenarioError(f"unknown campaign {s!r}: not a built-in campaign ({', '.join(builtins) or 'none'}) "
                            "and not an existing file")
    from ..limits import LimitError, read_input
    try:
        text = read_input(p, "campaign file").decode("utf-8")
    except LimitError as err:
        raise ScenarioError(str(err)) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read {s}: {' '.join(str(err).split())}") from None
    return loads_campaign(text, str(p))
