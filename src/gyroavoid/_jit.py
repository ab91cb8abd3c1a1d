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
from typing import Any

import numba

__all__ = ["jit", "hot", "jit_parallel", "prange", "JIT_DISABLED", "records", "compile_notice", "COMPILE_NOTICE"]


#: the parts of the package compiled code cannot depend on: the layers above the simulation (CLI,
#: scenarios, campaign, visualisation, integrations) and the pure-Python file, limit and field-check
#: helpers. Everything else (geometry, dynamics, control, vehicles, simulation, _jit, errors) is hashed.
_KERNEL_SOURCES_EXCLUDED = ("scenarios", "campaign", "visualization", "integrations", "cli.py", "outputs.py",
                            "limits.py", "checks.py")


def source_digest(root: Path | None = None) -> str:
    """SHA-256 of every source file compiled code can depend on (names and contents, ~1 ms)."""
    root = Path(__file__).resolve().parent if root is None else root
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] in _KERNEL_SOURCES_EXCLUDED:
            continue
        digest.update(rel.as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _install_cache_key() -> None:
    """Key numba's on-disk cache of every gyroavoid function on :func:`source_digest`.

    numba invalidates a cached function only when its own file changes, not when a function
    it calls in another module does: a stale kernel would silently run old code. Each of
    numba's cache locators (the package's ``__pycache__``, ``NUMBA_CACHE_DIR``, the user-wide
    cache) is wrapped for the files of this package so that its source stamp also holds the
    digest of all the package sources: any change anywhere makes numba treat every cached
    gyroavoid function as stale and compile it again (tests/test_jit_cache.py).
    """
    from numba.core import caching

    root = Path(__file__).resolve().parent
    try:
        digest = source_digest(root)
    except OSError:   # pragma: no cover - unreadable sources: numba's own stamps only
        return
    prefix = str(root) + os.sep

    def keyed(base):
        class Keyed(base):
            @classmethod
            def from_function(cls, py_func, py_file):
                if not os.path.abspath(py_file).startswith(prefix):
                    return None
                return super().from_function(py_func, py_file)

            def get_source_stamp(self):
                return ("gyroavoid-sources", digest, super().get_source_stamp())

        Keyed.__name__ = Keyed.__qualname__ = f"Gyroavoid{base.__name__.lstrip('_')}"
        return Keyed

    impl: Any = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)   # numba >= 0.59 / older
    if impl is None:   # pragma: no cover - a numba without either: its own stamps only
        return
    if getattr(impl, "_gyroavoid_keyed", None) == digest:
        return
    bases = [c for c in impl._locator_classes if not c.__name__.startswith("Gyroavoid")]
    wrapped = [keyed(c) for c in bases
               if issubclass(c, getattr(caching, "_SourceFileBackedLocatorMixin", ()))]
    impl._locator_classes = wrapped + bases
    impl._gyroavoid_keyed = digest


JIT_DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

if not JIT_DISABLED:
    _install_cache_key()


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


#: the line printed (standard error) when the first compiled call of a process is still running
#: after ``COMPILE_NOTICE_DELAY`` s: on a cold cache numba compiles every kernel then
COMPILE_NOTICE = ("gyroavoid: compiling the numba kernels on first use (once per source version, then cached "
                  "on disk); this can take a few minutes...")
COMPILE_NOTICE_DELAY = 3.0   # s; loading a warm cache takes well under this
_notice = {"armed": True}


class compile_notice:
    """Context manager around a first compiled call: prints :data:`COMPILE_NOTICE` once per
    process to standard error if the call is still running after ``COMPILE_NOTICE_DELAY`` s
    (the library's simulate/simulate_batch/AvoidanceController and so the CLI use it)."""

    def __enter__(self):
        self._timer = None
        if _notice["armed"] and not JIT_DISABLED:
            import sys
            import threading

            _notice["armed"] = False
            self._timer = threading.Timer(COMPILE_NOTICE_DELAY,
                                          lambda: print(COMPILE_NOTICE, file=sys.stderr, flush=True))
            self._timer.daemon = True
            self._timer.start()
        return self

    def __exit__(self, *exc):
        if self._timer is not None:
            self._timer.cancel()
        return False
