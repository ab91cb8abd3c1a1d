"""One place that decides how hot-path kernels are compiled (numba, cached on disk).

Every per-step law in gyroavoid is a numba ``@njit`` function written once and called
from the single-run simulator, the batch simulator and the public numpy wrappers alike.
Set ``NUMBA_DISABLE_JIT=1`` to run the very same code as plain Python (tests use that
to check that compiled and uncompiled paths agree).
"""
from __future__ import annotations

import numba

__all__ = ["jit", "jit_parallel", "prange"]

prange = numba.prange


def jit(fn=None, **kwargs):
    """``numba.njit`` with on-disk caching; usable as ``@jit`` or ``@jit(...)``."""
    opts = dict(cache=True, nogil=True, error_model="numpy")
    opts.update(kwargs)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)


def jit_parallel(fn):
    """A parallel (``prange``) compilation of the same Python function."""
    return numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)(fn)
