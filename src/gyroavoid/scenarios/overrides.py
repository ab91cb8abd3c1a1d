"""``KEY=VALUE`` overrides of scenario fields, as given on the command line (``--set``).

KEY is a dotted path into the scenario's TOML tables. A path that starts with a vehicle
table (``controller``, ``params``, ``goal``, ``shape``, ``reference``, ``sensor``, ``guarantee``,
``position``, ...) and no index applies to every vehicle, and to the ``[fleet]`` table when
the scenario has one and the fleet table takes that key (``controller``, ``params``, ``shape``,
``sensor``, ``guarantee``, ``model``); ``vehicles[1].controller.k_g`` to one vehicle;
``obstacles[0].radius`` to one obstacle; top-level keys (``name``, ``dt``, ``duration``, ...)
as they are (``name=X`` renames the scenario; ``vehicles[0].name=X`` a vehicle). An override
that matches nothing is an error. VALUE is read as a TOML value (``0.5``, ``"smooth"``,
``[1, 2, 3]``, ``true``); a bare word is taken as a string.
"""
from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from ..errors import ScenarioError

__all__ = ["parse_value", "apply_overrides"]

_VEHICLE_KEYS = {"model", "position", "velocity", "attitude", "angular_velocity", "goal",
                 "controller", "params", "shape", "reference", "sensor", "guarantee"}
_FLEET_KEYS = {"model", "controller", "params", "shape", "sensor", "guarantee"}   # vehicle keys a [fleet] takes
_INDEXED = re.compile(r"^(vehicles|obstacles)\[(\d+)\]$")


def parse_value(text: str) -> Any:
    """A TOML value from text; a bare word that is not TOML is returned as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        return text


def _set(tbl: dict, parts: list[str], value: Any, path: str) -> None:
    for p in parts[:-1]:
        nxt = tbl.get(p)
        if nxt is None:
            nxt = tbl[p] = {}
        if not isinstance(nxt, dict):
            raise ScenarioError(f"cannot set a field inside {p!r}, which is not a table", path)
        tbl = nxt
    tbl[parts[-1]] = value


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict:
    """A copy of the scenario table ``data`` with each ``KEY=VALUE`` applied."""
    out = copy.deepcopy(dict(data))
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"expected KEY=VALUE, got {item!r}", "--set")
        key, text = item.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not key or any(not p for p in parts):
            raise ScenarioError(f"empty field name in {item!r}", "--set")
        value = parse_value(text.strip())
        m = _INDEXED.match(parts[0])
        if m:
            arr = out.get(m.group(1), [])
            idx = int(m.group(2))
            if not isinstance(arr, list) or idx >= len(arr):
                raise ScenarioError(f"there is no {parts[0]} in this scenario", key)
            if len(parts) == 1:
                raise ScenarioError("name a field of the table", key)
            _set(arr[idx], parts[1:], value, key)
        elif parts[0] in _VEHICLE_KEYS:
            targets = [v for v in out.get("vehicles", []) if isinstance(v, dict)] \
                if isinstance(out.get("vehicles"), list) else []
            fleet = out.get("fleet")
            if isinstance(fleet, dict) and parts[0] in _FLEET_KEYS:
                targets.append(fleet)
            if not targets:
                where = (f"the scenario's [fleet] has no {parts[0]!r} (a fleet takes "
                         f"{', '.join(sorted(_FLEET_KEYS))})") if isinstance(fleet, dict) else "it has no vehicles"
                raise ScenarioError(f"matches nothing in this scenario: {where}", key)
            for target in targets:
                _set(target, parts, value, key)
        else:
            _set(out, parts, value, key)
    return out
