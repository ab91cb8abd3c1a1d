"""The cost numba adds to a call per array argument, with and without its reference counting.

``python -m benchmarks.call_overhead``: a compiled loop calls a compiled function taking N
arrays (which it cannot inline), 2e6 times; ns per call for N = 1, 10, 28, compiled as
``gyroavoid._jit.jit`` (NRT on) and as ``hot`` (NRT off). This is why the per-step kernels
are ``hot`` (docs/architecture.md).
"""
from __future__ import annotations

import time

import numba
import numpy as np


@numba.njit(nogil=True)
def _opaque(x):
    s = 0.0
    for k in range(int(x[0])):                 # x[0] = 0: never runs, but keeps the callee a call
        s += np.sqrt(k + x[1]) * np.sin(k)
    return s


def _loop(nargs: int, nrt: bool):
    names = ", ".join(f"a{i}" for i in range(nargs))
    ns = {"_opaque": _opaque}
    exec(f"def f({names}):\n    a0[2] += 1.0\n    return _opaque(a0) + " + " + ".join(f"a{i}[1]" for i in range(nargs)), ns)
    f = numba.njit(nogil=True, _nrt=nrt)(ns["f"])
    ns2 = {"f": f}
    exec(f"def loop(n, {names}):\n    s = 0.0\n    for k in range(n):\n        s += f({names})\n    return s", ns2)
    return numba.njit(nogil=True)(ns2["loop"])


def run(n: int = 2_000_000) -> list[tuple[str, float, str, str]]:
    rows = []
    for nargs in (1, 10, 28):
        for nrt in (True, False):
            loop = _loop(nargs, nrt)
            arrs = [np.zeros(4) for _ in range(nargs)]
            loop(10, *arrs)
            t0 = time.perf_counter()
            loop(n, *arrs)
            rows.append((f"call with {nargs:2d} array arguments, NRT {'on ' if nrt else 'off'}",
                         (time.perf_counter() - t0) / n * 1e9, "ns/call", "-"))
    return rows


if __name__ == "__main__":
    from .__main__ import _print, machine
    print(f"machine: {machine()}")
    _print(run())
