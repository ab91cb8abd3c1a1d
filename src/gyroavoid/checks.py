"""Field checks: one function per kind of value, each raising :class:`~gyroavoid.errors.ScenarioError`
with the field's path and the problem (``str(err)`` = ``"<path>: <problem>"``, e.g.
``params.mass: must be a finite number > 0, got -1.0``).

Every check of a scenario, campaign, vehicle, shape or controller value is one of these, made
once where the value enters: the scenario loader checks what a file gives (types, array
lengths, the ±1e9 range), the dataclasses (shapes, vehicle parameter sets, ControllerConfig,
SensorConfig, ...) check what their fields mean (signs, ranges, counts) when they are built or
validated. A library caller who builds a dataclass gets the same checks and messages as a
scenario file. The paths here are relative to the object being checked; the loader prefixes
the vehicle or obstacle they belong to (``vehicles[1].params.mass``).

This module imports nothing of gyroavoid but :mod:`gyroavoid.errors`, so every layer can use it.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any, Self

import numpy as np

from .errors import ScenarioError

__all__ = ["describe", "is_number", "number", "positive", "non_negative", "above", "at_least", "in_interval",
           "integer", "boolean", "string", "one_of", "list_of_numbers", "sized", "finite_array", "numbers",
           "unit_quaternion", "rotation_matrix", "ValidatedOnce"]


def describe(v: Any) -> str:
    """How a value looks to the user, for 'got …' messages: ``a string ('1')``, ``the number 2``."""
    if isinstance(v, (bool, np.bool_)):
        return f"a boolean ({str(bool(v)).lower()})"
    if is_number(v):
        return f"the number {v!r}"
    if isinstance(v, str):
        s = v if len(v) <= 40 else v[:37] + "..."
        return f"a string ({s!r})"
    if isinstance(v, list):
        return f"an array of {len(v)} item{'s' if len(v) != 1 else ''}"
    if isinstance(v, dict):
        return "a table"
    return f"a {type(v).__name__} ({v})"   # TOML dates and times, other objects


def is_number(v: Any) -> bool:
    """A real number: int or float (numpy's included), not a boolean."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def number(v: Any, path: str | None, *, bound: float | None = None, allow_inf: bool = False) -> float:
    """A finite real number as a float. ``bound``: largest accepted magnitude (the loader's
    ±1e9); ``allow_inf``: +inf is accepted (e.g. an obstacle radius "unbounded")."""
    if not is_number(v):
        raise ScenarioError(f"must be a number, got {describe(v)}", path)
    try:
        x = float(v)
    except OverflowError:
        raise ScenarioError("must be a finite number, got an integer too large for a float", path) from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ScenarioError(f"must be a finite number, got {x!r}", path)
    if bound is not None and abs(x) > bound and not (allow_inf and math.isinf(x)):
        raise ScenarioError(f"must be a number within ±{bound:g} (the range gyroavoid simulates), got {x!r}", path)
    return x


def positive(v: Any, path: str | None, **kw: Any) -> float:
    """A finite number > 0 (``number``'s keywords apply)."""
    x = number(v, path, **kw) if is_number(v) else _not_number(v, path, "> 0")
    if not x > 0.0:
        raise ScenarioError(f"must be a finite number > 0, got {x!r}", path)
    return x


def non_negative(v: Any, path: str | None, **kw: Any) -> float:
    """A finite number >= 0 (``number``'s keywords apply)."""
    x = number(v, path, **kw) if is_number(v) else _not_number(v, path, ">= 0")
    if x < 0.0:
        raise ScenarioError(f"must be a finite number >= 0, got {x!r}", path)
    return x


def _not_number(v: Any, path: str | None, what: str) -> float:
    """The message of a value that is no number where a signed one is wanted (its repr, as
    library callers pass objects, not TOML values)."""
    raise ScenarioError(f"must be a finite number {what}, got {v!r}", path)


def above(x: float, path: str | None, low: float) -> float:
    """``x`` (already a number) strictly above ``low``: ``must be > 0, got -1.0``."""
    if not x > low:
        raise ScenarioError(f"must be > {low:g}, got {x!r}", path)
    return x


def at_least(x: float, path: str | None, low: float) -> float:
    """``x`` (already a number) at or above ``low``: ``must be >= 0, got -1.0``."""
    if not x >= low:
        raise ScenarioError(f"must be >= {low:g}, got {x!r}", path)
    return x


def in_interval(x: float, path: str | None, lo: float, hi: float, *, closed: str = "[]") -> float:
    """``x`` within the interval lo … hi; ``closed``: which ends belong to it, as written in
    the message: ``"[]"``, ``"(]"``, ``"[)"`` or ``"()"`` (``must be in (0, 1], got 1.5``)."""
    left, right = closed[0], closed[1]
    ok_lo = x >= lo if left == "[" else x > lo
    ok_hi = x <= hi if right == "]" else x < hi
    if not (ok_lo and ok_hi):
        raise ScenarioError(f"must be in {left}{lo:g}, {hi:g}{right}, got {x!r}", path)
    return x


def integer(v: Any, path: str | None, minimum: int | None = None, *, bound: int | None = None) -> int:
    """An integer (numpy's included, not a boolean), at least ``minimum``; ``bound``: largest
    accepted magnitude."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise ScenarioError(f"must be an integer, got {describe(v)}", path)
    n = int(v)
    if minimum is not None and n < minimum:
        raise ScenarioError(f"must be an integer >= {minimum}, got {v!r}", path)
    if bound is not None and abs(n) > bound:
        raise ScenarioError(f"must be an integer within ±{bound:.0e}, got {v!r}", path)
    return n


def boolean(v: Any, path: str | None) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise ScenarioError(f"must be true or false, got {describe(v)}", path)
    return bool(v)


def string(v: Any, path: str | None) -> str:
    if not isinstance(v, str):
        raise ScenarioError(f"must be a string, got {describe(v)}", path)
    return v


def one_of(v: Any, path: str | None, choices: Iterable[str]) -> str:
    """``v`` is one of ``choices``: ``must be one of on-off, smooth, got 'soft'``."""
    choices = tuple(choices)
    if not isinstance(v, str) or v not in choices:
        raise ScenarioError(f"must be one of {', '.join(choices)}, got {v!r}", path)
    return v


def list_of_numbers(v: Any, path: str, n: int, **kw: Any) -> np.ndarray:
    """A list of exactly ``n`` numbers (a TOML array) as a float array (n,); each item is
    checked by :func:`number` under ``path[i]`` (``number``'s keywords apply)."""
    if not isinstance(v, list):
        raise ScenarioError(f"must be an array of {n} numbers, got {describe(v)}", path)
    if len(v) != n:
        raise ScenarioError(f"must be an array of {n} numbers, got {len(v)}", path)
    return np.array([number(x, f"{path}[{i}]", **kw) for i, x in enumerate(v)], dtype=float)


def sized(v: Any, path: str | None, n: int) -> tuple:
    """A sequence of exactly ``n`` items, as a tuple (``must have 3 numbers, got 2``); the items
    are checked by the caller."""
    items = tuple(np.asarray(v, dtype=object).reshape(-1)) if isinstance(v, np.ndarray) else tuple(v)
    if len(items) != n:
        raise ScenarioError(f"must have {n} numbers, got {len(items)}", path)
    return items


def finite_array(v: Any, path: str | None, n: int) -> np.ndarray:
    """Any array-like of ``n`` finite numbers as a read-only float array (n,) (library input:
    ``must have 3 numbers, got 2``, ``must be finite numbers, got [nan, 0.0, 0.0]``)."""
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ScenarioError(f"must have {n} numbers, got {arr.size}", path)
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"must be finite numbers, got {list(arr)}", path)
    arr.setflags(write=False)
    return arr


def numbers(v: Any, path: str) -> tuple[float, ...]:
    """One number or a sequence of numbers as a tuple of finite floats; an item's path is
    ``path[i]`` (``must be a finite number, got nan``)."""
    scalar = is_number(v)
    if scalar:
        items = [v]
    elif isinstance(v, (tuple, list, np.ndarray)):
        items = list(np.asarray(v, dtype=object).reshape(-1)) if isinstance(v, np.ndarray) else list(v)
    else:
        raise ScenarioError(f"must be a number or an array of numbers, got {v!r}", path)
    out = []
    for i, x in enumerate(items):
        where = path if scalar else f"{path}[{i}]"
        if not is_number(x) or not math.isfinite(float(x)):
            raise ScenarioError(f"must be a finite number, got {x!r}", where)
        out.append(float(x))
    return tuple(out)


def unit_quaternion(v: Any, path: str, tolerance: float, **kw: Any) -> np.ndarray:
    """A list of 4 numbers (w, x, y, z) whose norm is 1 within ``tolerance``, normalised, (4,)."""
    q = list_of_numbers(v, path, 4, **kw)
    n = float(np.linalg.norm(q))
    if n == 0.0:
        raise ScenarioError("must be a unit quaternion (w, x, y, z), got the zero quaternion", path)
    if abs(n - 1.0) > tolerance:
        raise ScenarioError(f"must be a unit quaternion (w, x, y, z) with norm 1 within {tolerance:g}, "
                            f"got norm {n:.6g} (divide each number by {n:.6g})", path)
    return q / n


def rotation_matrix(R: Any, path: str | None, tolerance: float = 1e-6) -> np.ndarray:
    """A finite 3 × 3 rotation matrix (RᵀR = I within ``tolerance``, det > 0), read-only copy."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ScenarioError("must be a finite 3 x 3 rotation matrix", path)
    if np.abs(R.T @ R - np.eye(3)).max() > tolerance or np.linalg.det(R) < 0:
        raise ScenarioError("is not a rotation matrix (RᵀR ≠ I or det < 0)", path)
    R = R.copy()
    R.setflags(write=False)
    return R


class ValidatedOnce:
    """Mixin for frozen dataclasses whose :meth:`validated` checks every field.

    The subclass writes its checks in ``_check()``; :meth:`validated` runs them the first time
    and remembers that they passed (the object is frozen, so they cannot stop holding), so the
    places that must know an object is valid (the loader, ``VehicleSpec``, the packing) can
    all ask without checking a value twice.
    """

    def _check(self) -> None:   # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def validated(self) -> Self:
        """Check every field (once per object); return the object. Raises ScenarioError (a
        ValueError) naming the first bad field."""
        if not self.__dict__.get("_checks_passed", False):
            self._check()
            object.__setattr__(self, "_checks_passed", True)
        return self
