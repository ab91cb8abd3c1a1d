"""One place that decides how hot-path kernels are compiled (numba, cached on disk).

Every per-step law in gyroavoid is a numba ``@njit`` function written once and called
from the single-run simulator, the batch simulator and the public numpy wrappers alike.
Set ``NUMBA_DISABLE_JIT=1`` to run the very same code as plain Python (tests use that
to check that compiled and uncompiled paths agree).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

__all__ = ["jit", "hot", "jit_parallel", "prange", "JIT_DISABLED", "records"]


def _drop_stale_caches() -> None:
    """Delete numba's on-disk caches when any source file of the package changed.

    numba invalidates a cached function only when its own file changes, not when a function
    it calls (in another module) does; a stale kernel would silently run old code. A hash of
    every source file of the layers kernels live in (geometry, dynamics, control, simulation:
    kernels and the constants they compile in), kept beside the caches, catches that (~1 ms).
    """
    root = Path(__file__).resolve().parent
    try:
        digest = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root).parts
            if rel[0] not in ("geometry", "dynamics", "control", "simulation", "_jit.py"):
                continue
            text = path.read_bytes()
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(text)
        stamp = root / "__pycache__" / "numba-source.sha256"
        current = digest.hexdigest()
        if stamp.exists() and stamp.read_text() == current:
            return
        for cache in root.rglob("__pycache__/*.nb[ic]"):
            cache.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(current)
    except OSError:  # read-only install: numba then caches in its user directory
        pass


JIT_DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

if not JIT_DISABLED:
    _drop_stale_caches()


def records(a):
    """A structured array as the kernels read it: unchanged when compiled; as a ``np.recarray``
    view when NUMBA_DISABLE_JIT=1, so that ``rec.field`` works in plain Python too."""
    if JIT_DISABLED:
        import numpy as np
        return a.view(np.recarray)
    return a

prange = numba.prange


def jit(fn=None, **kwargs):
    """``numba.njit`` with on-disk caching; usable as ``@jit`` or ``@jit(...)``."""
    opts = dict(cache=True, nogil=True, error_model="numpy")
    opts.update(kwargs)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)


def hot(fn=None, **kwargs):
    """``jit`` for the per-step kernels: compiled without numba's reference counting (NRT).

    A numba function that takes arrays increfs and decrefs each of them on every call
    (≈ 13 ns per array argument on this project's machine; 28 arrays: 378 ns per call, 9 ns
    without NRT — ``python -m benchmarks.call_overhead``). The per-step kernels take many arrays and
    run millions of times, so they are compiled without NRT. The price is a rule the
    compiler enforces: a ``hot`` function, and everything it calls, never allocates or
    returns an array (scratch space is passed in; small vectors travel as tuples).
    """
    kwargs.setdefault("_nrt", False)
    return jit(fn, **kwargs)


def jit_parallel(fn):
    """A parallel (``prange``) compilation of the same Python function."""
    return numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)(fn)
