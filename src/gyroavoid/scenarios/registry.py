"""Built-in scenarios: every ``*.toml`` file in ``gyroavoid/scenarios/builtin/``, looked up by
the ``name`` it declares (not by its file name)."""
from __future__ import annotations

import os
import tomllib
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from ..errors import ScenarioError
from .loader import load_scenario_file, loads_scenario

__all__ = ["builtin_files", "list_builtin", "builtin_names", "load_builtin", "load_scenario", "scenario_source"]


def builtin_files() -> list[Traversable]:
    """The built-in scenario files (importlib.resources traversables), sorted by file name."""
    root = resources.files("gyroavoid.scenarios").joinpath("builtin")
    if not root.is_dir():
        return []
    return sorted((p for p in root.iterdir() if p.name.endswith(".toml") and p.is_file()), key=lambda p: p.name)


def _index() -> dict[str, tuple[Traversable, str]]:
    """name → (file, description), read from each file's top-level ``name`` and ``description``."""
    out: dict[str, tuple[Traversable, str]] = {}
    for f in builtin_files():
        src = f"builtin/{f.name}"
        try:
            data = tomllib.loads(f.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as err:
            raise ScenarioError(f"built-in scenario file {src} is not valid TOML: {err}") from None
        name = data.get("name")
        if not isinstance(name, str) or not name:
            raise ScenarioError(f"built-in scenario file {src} has no name", "name", src)
        if name in out:
            raise ScenarioError(f"built-in scenarios builtin/{out[name][0].name} and {src} "
                                f"both declare the name {name!r}", "name", src)
        desc = data.get("description", "")
        out[name] = (f, desc if isinstance(desc, str) else "")
    return out


def list_builtin() -> list[tuple[str, str]]:
    """(name, description) of every built-in scenario, sorted by name."""
    return sorted((name, desc) for name, (_, desc) in _index().items())


def builtin_names() -> list[str]:
    return [name for name, _ in list_builtin()]


def load_builtin(name: str):
    """The built-in scenario called ``name``. Raises ScenarioError for an unknown name."""
    index = _index()
    if name not in index:
        known = ", ".join(sorted(index)) or "none"
        raise ScenarioError(f"unknown built-in scenario {name!r}; built-in scenarios: {known}")
    f = index[name][0]
    return loads_scenario(f.read_text(encoding="utf-8"), source=f"builtin/{f.name}", base_dir=Path(str(f)).parent)


def source_dir(source: str) -> Path:
    """The folder a scenario's relative mesh files are read from, given its source label
    (``builtin/NAME.toml`` or a file path) as returned by :func:`scenario_source`."""
    if source.startswith("builtin/"):
        return Path(str(resources.files("gyroavoid.scenarios").joinpath("builtin")))
    return Path(source).resolve().parent


def _looks_like_path(s: str) -> bool:
    return s.endswith(".toml") or "/" in s or os.sep in s or (os.altsep is not None and os.altsep in s)


def scenario_source(name_or_path: str | os.PathLike) -> tuple[str, str]:
    """(TOML text, source label) of a built-in name or a file path, resolved as load_scenario does."""
    s = os.fspath(name_or_path)
    index = _index()
    if not _looks_like_path(s) and s in index:
        f = index[s][0]
        return f.read_text(encoding="utf-8"), f"builtin/{f.name}"
    path = Path(s)
    if not path.exists():
        known = ", ".join(sorted(index)) or "none"
        raise ScenarioError(f"unknown scenario {s!r}: not a built-in scenario ({known}) and not an existing file")
    from ..limits import LimitError, read_input
    try:
        return read_input(path, "scenario file").decode("utf-8"), str(path)
    except LimitError as err:
        raise ScenarioError(str(err)) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read {s}: {' '.join(str(err).split())}") from None


def load_scenario(name_or_path: str | os.PathLike, overrides=()):
    """A scenario from a built-in name (``"paper-satellite"``) or a path to a ``.toml`` file.

    A bare word is looked up among the built-ins first, then as a file; anything that looks
    like a path (ends with ``.toml`` or contains a separator) is read as a file.
    ``overrides``: ``KEY=VALUE`` strings (see :mod:`gyroavoid.scenarios.overrides`).
    Raises :class:`~gyroavoid.errors.ScenarioError` on every problem.
    """
    if overrides:
        from .loader import _toml_error, scenario_from_dict
        from .overrides import apply_overrides
        text, source = scenario_source(name_or_path)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ScenarioError(_toml_error(err), None, source) from None
        except RecursionError:
            raise ScenarioError("invalid TOML: nested too deeply", None, source) from None
        return scenario_from_dict(apply_overrides(data, overrides), source=source, base_dir=source_dir(source))
    if isinstance(name_or_path, os.PathLike):
        return load_scenario_file(name_or_path)
    if not isinstance(name_or_path, str):
        raise TypeError(f"load_scenario: expected a name or a path, got {type(name_or_path).__name__}")
    s = name_or_path
    if _looks_like_path(s):
        return load_scenario_file(s)
    index = _index()
    if s in index:
        return load_builtin(s)
    if Path(s).is_file():
        return load_scenario_file(s)
    known = ", ".join(sorted(index)) or "none"
    raise ScenarioError(f"unknown scenario {s!r}: not a built-in scenario ({known}) and not an existing file")
