"""Work and input limits, checked before anything runs; each one can be raised.

Every limit is refused with one line that gives the figure and the limit, e.g.
``duration: the run needs 1e+11 vehicle-substeps (steps x substeps x vehicles), limit 2e+09
(raise it with GYROAVOID_MAX_WORK=...)``. Set the environment variable named in the table
to raise (or lower) a limit; the value is a number (``2e10``).

====================  =====================  ==============================================
limit                 environment variable   what it bounds
====================  =====================  ==============================================
work  2e9             GYROAVOID_MAX_WORK     controller periods x substeps x vehicles of a run
record_bytes 2 GiB    GYROAVOID_MAX_RECORD   bytes of a run's recorded time series (memory, and
                                             the uncompressed arrays of a saved trajectory.npz)
vehicles 5000         GYROAVOID_MAX_VEHICLES vehicles of a scenario (a [fleet]'s count)
obstacles 20000       GYROAVOID_MAX_OBSTACLES obstacles of a scenario or of a saved scene.json
campaign_runs 2e5     GYROAVOID_MAX_RUNS     runs of a campaign (seeds x scenes x methods x grids)
input_bytes 16 MiB    GYROAVOID_MAX_INPUT    size of a scenario or campaign file, scene.json,
                                             metrics.json (regular files only)
====================  =====================  ==============================================

Values in scenario files are bounded too (:data:`MAX_MAGNITUDE`: every number's absolute
value at most 1e9, every integer at most 1e12); campaign expressions are limited to
:data:`MAX_EXPR_CHARS` characters and :data:`MAX_EXPR_NODES` syntax nodes, and are evaluated
in floating point (``9 ** 9 ** 10`` overflows at once instead of computing a huge integer).
"""
from __future__ import annotations

import math
import os
import stat
from pathlib import Path

__all__ = ["LimitError", "limit", "check", "read_input", "MAX_MAGNITUDE", "MAX_INTEGER",
           "MAX_EXPR_CHARS", "MAX_EXPR_NODES", "LIMITS"]

#: name → (default, environment variable, unit/what for the message)
LIMITS = {
    "work": (2e9, "GYROAVOID_MAX_WORK", "vehicle-substeps (controller periods x substeps x vehicles)"),
    "record_bytes": (2 * 1024**3, "GYROAVOID_MAX_RECORD", "bytes of recorded time series"),
    "vehicles": (5000, "GYROAVOID_MAX_VEHICLES", "vehicles"),
    "obstacles": (20000, "GYROAVOID_MAX_OBSTACLES", "obstacles"),
    "campaign_runs": (200_000, "GYROAVOID_MAX_RUNS", "runs (seeds x scene grid x methods x controller grid)"),
    "input_bytes": (16 * 1024**2, "GYROAVOID_MAX_INPUT", "bytes"),
}

MAX_MAGNITUDE = 1e9        # |x| of any number in a scenario file (m, s, kg, gains ...)
MAX_INTEGER = 10**12       # any integer in a scenario file (substeps, record_every, counts, seeds)
MAX_EXPR_CHARS = 1000
MAX_EXPR_NODES = 200


class LimitError(ValueError):
    """A work or input limit is exceeded; the message gives the figure, the limit and how to raise it."""


def limit(name: str) -> float:
    """The current value of limit ``name`` (its environment variable, else the default)."""
    default, env, _ = LIMITS[name]
    text = os.environ.get(env)
    if text:
        try:
            val = float(text)
        except ValueError:
            raise LimitError(f"{env}: must be a number, got {text!r}") from None
        if math.isfinite(val) and val > 0:
            return val
        raise LimitError(f"{env}: must be a finite number > 0, got {text!r}")
    return float(default)


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e12 else f"{x:.3g}"


def check(name: str, figure: float, what: str = "") -> None:
    """Raise :class:`LimitError` when ``figure`` exceeds limit ``name``."""
    lim = limit(name)
    if figure > lim:
        _, env, unit = LIMITS[name]
        head = f"{what} " if what.endswith("=") else f"{what}: " if what else ""
        raise LimitError(f"{head}{_fmt(figure)} {unit}, limit {_fmt(lim)} (raise it with {env}=...)")


def read_input(path: str | os.PathLike, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``input_bytes``; never blocks on a FIFO or device.

    Raises FileNotFoundError, IsADirectoryError, :class:`LimitError` (too big, or not a
    regular file) or OSError.
    """
    p = Path(path)
    st = os.stat(p)             # follows a symlink the user gave; a FIFO is not opened
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(f"{p} is a directory")
    if not stat.S_ISREG(st.st_mode):
        raise LimitError(f"{p}: not a regular file (a {what} must be a regular file, not a device, FIFO or socket)")
    lim = int(limit("input_bytes"))
    if st.st_size > lim:
        raise LimitError(f"{p}: {_fmt(st.st_size)} bytes, limit {_fmt(lim)} for a {what} "
                         f"(raise it with {LIMITS['input_bytes'][1]}=...)")
    fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):   # replaced between stat and open
            raise LimitError(f"{p}: not a regular file")
        chunks, total = [], 0
        while True:
            b = os.read(fd, 1 << 20)
            if not b:
                break
            total += len(b)
            if total > lim:
                raise LimitError(f"{p}: more than {_fmt(lim)} bytes, the limit for a {what} "
                                 f"(raise it with {LIMITS['input_bytes'][1]}=...)")
            chunks.append(b)
        return b"".join(chunks)
    finally:
        os.close(fd)
