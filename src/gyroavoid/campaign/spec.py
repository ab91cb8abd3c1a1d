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

A run is identified by the SHA-256 of the canonical JSON of (model, scene kind and resolved
parameters, seed, method, resolved controller overrides, status thresholds, gyroavoid
version): the same run always has the same hash, so a resumed campaign skips it.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import ScenarioError

__all__ = ["CampaignSpec", "RunSpec", "load_campaign", "loads_campaign", "builtin_campaigns", "method_available",
           "gyroavoid_version", "DEFAULT_STUCK_SPEED", "DEFAULT_STUCK_WINDOW"]

DEFAULT_STUCK_SPEED = 0.02    # m/s
DEFAULT_STUCK_WINDOW = 0.2    # fraction of the run
_TOP_KEYS = ("name", "description", "model", "methods", "seeds", "run", "status", "controller", "scenes")
_RUN_KEYS = ("duration", "dt")
_STATUS_KEYS = ("stuck_speed", "stuck_window")
_RANDOM_KINDS = ("uniform", "int_uniform", "choice")
MAX_RUNS = 5_000_000


def gyroavoid_version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("gyroavoid")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


def method_available(method: str) -> bool:
    """Whether the simulation kernel runs ``method`` (ControllerConfig.type).

    "none" and "gyroscopic" always; a baseline once the kernel has its controller code
    (``gyroavoid.simulation.world.CTRL_APF`` / ``CTRL_CBF``) — until then the packing would
    silently run it as "none".
    """
    if method in ("none", "gyroscopic"):
        return True
    from ..simulation import world
    return hasattr(world, f"CTRL_{method.upper()}")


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

    def identity(self) -> dict:
        return {"model": self.model, "scene": {"kind": self.kind, "params": dict(self.scene_params)},
                "seed": self.seed, "method": self.method, "controller": dict(self.controller),
                "status": {"stuck_speed": self.stuck_speed, "stuck_window": self.stuck_window},
                "version": self.version}

    @property
    def hash(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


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
    raise _err(f"must be a number, string, boolean or array, got {type(v).__name__}", path)


def _axis(v, path):
    """('fixed', value) | ('grid', [values]) | ('random', kind, args)."""
    if isinstance(v, dict):
        if len(v) != 1:
            raise _err("a table value must have exactly one key: grid, uniform, int_uniform or choice", path)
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
        raise _err(f"unknown value table {k!r}; use grid, uniform, int_uniform or choice", path)
    return ("fixed", _jsonable(v, path))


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
    out = {}
    for k in sorted(axes):
        a = axes[k]
        if a[0] == "fixed":
            out[k] = a[1]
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


def _seeds(v, path="seeds") -> list[int]:
    if isinstance(v, bool):
        raise _err("must be a count, an array of integers or { start, count }", path)
    if isinstance(v, int):
        if v < 1:
            raise _err(f"must be >= 1, got {v}", path)
        return list(range(v))
    if isinstance(v, list):
        if not v or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v):
            raise _err("must be a non-empty array of integers >= 0", path)
        if len(set(v)) != len(v):
            raise _err("has repeated seeds", path)
        return list(v)
    if isinstance(v, dict):
        _check_keys(v, ("start", "count"), path)
        start, count = v.get("start", 0), v.get("count")
        if not (isinstance(start, int) and not isinstance(start, bool) and start >= 0):
            raise _err("must be an integer >= 0", f"{path}.start")
        if not (isinstance(count, int) and not isinstance(count, bool) and count >= 1):
            raise _err("must be an integer >= 1", f"{path}.count")
        return list(range(start, start + count))
    raise _err("must be a count, an array of integers or { start = ..., count = ... }", path)


def _positive(v, path):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise _err(f"must be a finite number > 0, got {v!r}", path)
    return float(v)


# --------------------------------------------------------------------------- the spec

def campaign_from_dict(data: Mapping[str, Any], source: str | None = None) -> CampaignSpec:
    try:
        return _campaign(data, source)
    except ScenarioError as err:
        err.source = source
        raise


def _campaign(data, source):
    from ..control.config import CONTROLLER_TYPES, ControllerConfig
    from ..scenarios.generators import GENERATORS, MODEL_SETTINGS, generate

    _check_keys(data, _TOP_KEYS, None)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise _err("is required: a non-empty string", "name")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _err("must be a string", "description")
    model = data.get("model")
    if model not in MODEL_SETTINGS:
        raise _err(f"must be one of {', '.join(MODEL_SETTINGS)}, got {model!r}", "model")
    methods = data.get("methods")
    if not isinstance(methods, list) or not methods:
        raise _err("is required: a non-empty array of method names", "methods")
    for i, m in enumerate(methods):
        if m not in CONTROLLER_TYPES:
            raise _err(f"must be one of {', '.join(CONTROLLER_TYPES)}, got {m!r}", f"methods[{i}]")
        if not method_available(m):
            raise _err(f"{m!r} is not wired into the simulation kernel yet (gyroavoid.simulation.world has no "
                       f"CTRL_{m.upper()}), so it would run as 'none'", f"methods[{i}]")
    if len(set(methods)) != len(methods):
        raise _err("has a repeated method", "methods")
    seeds = _seeds(data.get("seeds", 1))
    run = data.get("run", {})
    if not isinstance(run, dict):
        raise _err("must be a table", "run")
    _check_keys(run, _RUN_KEYS, "run")
    run_params = {k: _positive(v, f"run.{k}") for k, v in run.items()}
    status = data.get("status", {})
    if not isinstance(status, dict):
        raise _err("must be a table", "status")
    _check_keys(status, _STATUS_KEYS, "status")
    stuck_speed = _positive(status.get("stuck_speed", DEFAULT_STUCK_SPEED), "status.stuck_speed")
    stuck_window = _positive(status.get("stuck_window", DEFAULT_STUCK_WINDOW), "status.stuck_window")
    if stuck_window > 1.0:
        raise _err(f"must be a fraction in (0, 1], got {stuck_window}", "status.stuck_window")

    # controller overrides: common, then per method
    ctrl = data.get("controller", {})
    if not isinstance(ctrl, dict):
        raise _err("must be a table", "controller")
    fields = [f for f in ControllerConfig.__dataclass_fields__ if f != "type"]
    common: dict[str, tuple] = {}
    per_method: dict[str, dict[str, tuple]] = {m: {} for m in methods}
    for k, v in ctrl.items():
        if k in CONTROLLER_TYPES:
            if not isinstance(v, dict):
                raise _err("must be a table of controller overrides for this method", f"controller.{k}")
            if k not in methods:
                raise _err(f"overrides a method that is not in methods ({', '.join(methods)})", f"controller.{k}")
            for k2, v2 in v.items():
                if k2 not in fields:
                    raise _err(f"unknown controller field; allowed: {', '.join(fields)}", f"controller.{k}.{k2}")
                per_method[k][k2] = _axis(v2, f"controller.{k}.{k2}")
        elif k in fields:
            common[k] = _axis(v, f"controller.{k}")
        else:
            raise _err(f"unknown controller field or method; allowed: {', '.join(fields)} or a method table",
                       f"controller.{k}")

    scenes = data.get("scenes")
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, dict) for s in scenes):
        raise _err("is required: an array of tables ([[scenes]]) with a kind each", "scenes")
    entries = []
    for i, s in enumerate(scenes):
        path = f"scenes[{i}]"
        kind = s.get("kind")
        if kind not in GENERATORS:
            raise _err(f"must be one of {', '.join(GENERATORS)}, got {kind!r}", f"{path}.kind")
        axes = {k: _axis(v, f"{path}.{k}") for k, v in s.items() if k != "kind"}
        for k, v in run_params.items():
            axes.setdefault(k, ("fixed", v))
        entries.append((i, kind, axes))

    version = gyroavoid_version()
    runs: dict[str, RunSpec] = {}
    method_combos = {m: _grid({**common, **per_method[m]}) for m in methods}
    total = len(seeds) * sum(len(_grid(a)) for _, _, a in entries) * sum(len(c) for c in method_combos.values())
    if total > MAX_RUNS:
        raise _err(f"the campaign has {total} runs, more than {MAX_RUNS}", "seeds")
    checked: set = set()
    for i, kind, axes in entries:
        for gi, combo in enumerate(_grid(axes)):
            for seed in seeds:
                sp = _resolve(combo, seed, f"scenes[{i}]")
                for m in methods:
                    for ci, cc in enumerate(method_combos[m]):
                        cp = _resolve(cc, seed, f"controller/{m}")
                        cp["type"] = m
                        key = (i, gi, m, ci)
                        if key not in checked:     # validate once per combination, on its first seed
                            checked.add(key)
                            _validate(generate, model, kind, sp, cp, seed, f"scenes[{i}]", m)
                        r = RunSpec(name, model, kind, sp, seed, m, cp, stuck_speed, stuck_window, version)
                        runs.setdefault(r.hash, r)
    return CampaignSpec(name, desc, model, tuple(methods), tuple(runs.values()), source)


def _validate(generate, model, kind, sp, cp, seed, path, method):
    """Build the scene once: bad generator parameters or controller values become ScenarioErrors."""
    ctrl = controller_overrides(cp)
    try:
        generate(kind, seed, model, controller=ctrl, **sp)
    except (ValueError, TypeError) as err:
        msg = " ".join(str(err).split())
        key, sep, problem = msg.partition(": ")
        if key.startswith("controller."):
            raise _err(problem, "controller." + method + key[len("controller"):]) from None
        if sep and key.replace("_", "").isalnum():
            raise _err(problem, f"{path}.{key}") from None
        raise _err(msg, path) from None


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
        raise ScenarioError(f"invalid TOML: {err}", None, source) from None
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
    if not p.is_file():
        raise ScenarioError(f"unknown campaign {s!r}: not a built-in campaign ({', '.join(builtins) or 'none'}) "
                            "and not an existing file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read {s}: {err}") from None
    return loads_campaign(text, str(p))
