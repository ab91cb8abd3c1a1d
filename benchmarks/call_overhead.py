"""The cost numba adds to a call per array argument, with and without its reference counting.

``python -m benchmarks.call_overhead``: a compiled loop calls a compiled function taking N
arrays (which it cannot inline), 2e6 times; ns per call for N = 1, 10, 28, compiled as
``gyroavoid._jit.jit`` (NRT on) and as ``hot`` (NRT off). This is why the per-step kernels
are ``hot`` (docs/architecture.md).

:func:`run_wide` measures what splitting the compiled loop into stage functions would cost: a
callee LLVM does not inline (it has loops), taking 30 two-dimensional arrays, called from a
loop with NRT on (as ``advance_world`` is) or off, and the same 30 arrays as the fields of one
numba ``StructRef`` passed as a single argument.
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


_WIDE = 30


def _wide_body(get):
    """Source of a callee reading row i of 30 (4, 3) arrays, with two loops that never run
    (x[0, 0] = 0) so that LLVM keeps it a call; ``get(k)`` spells array k."""
    terms = " + ".join(f"{get(k)}[i, 1]" for k in range(_WIDE))
    return (f"    s = 0.0\n"
            f"    for k in range(int({get(0)}[0, 0])):\n"
            f"        s += np.sqrt(k + {get(1)}[0, 1]) * np.sin(k) + {get(10)}[k, 0] + {get(29)}[k, 1]\n"
            f"    s += {terms}\n"
            f"    for k in range(int({get(2)}[0, 0])):\n"
            f"        for j in range(3):\n"
            f"            s += np.cos(k * j + {get(3)}[0, 1]) * {get(14)}[j, 0] + {get(25)}[k, j]\n"
            f"    return s\n")


def run_wide(n: int = 2_000_000) -> list[tuple[str, float, str, str]]:
    from numba import types
    from numba.experimental import structref

    names = [f"a{k}" for k in range(_WIDE)]
    arrs = [np.zeros((4, 3)) for _ in range(_WIDE)]
    rows = []
    for caller_nrt in (True, False):
        ns = {"np": np}
        exec(f"def big(i, {', '.join(names)}):\n" + _wide_body(lambda k: f"a{k}"), ns)
        big = numba.njit(nogil=True, _nrt=False)(ns["big"])
        ns2 = {"big": big}
        exec(f"def loop(n, {', '.join(names)}):\n    s = 0.0\n    for k in range(n):\n"
             f"        s += big(k % 2, {', '.join(names)})\n    return s", ns2)
        loop = numba.njit(nogil=True, _nrt=caller_nrt)(ns2["loop"])
        loop(10, *arrs)
        t0 = time.perf_counter()
        loop(n, *arrs)
        rows.append((f"call with {_WIDE} 2-D arrays, not inlined, hot callee, caller NRT {'on ' if caller_nrt else 'off'}",
                     (time.perf_counter() - t0) / n * 1e9, "ns/call", "-"))

    @structref.register
    class _BagType(types.StructRef):
        def preprocess_fields(self, fields):
            return tuple((name, types.unliteral(t)) for name, t in fields)

    class _Bag(structref.StructRefProxy):
        pass

    structref.define_proxy(_Bag, _BagType, names)
    ns = {"np": np}
    exec("def big(i, w):\n" + _wide_body(lambda k: f"w.a{k}"), ns)
    big = numba.njit(nogil=True)(ns["big"])   # a StructRef needs NRT

    @numba.njit(nogil=True)
    def loop(n, w):
        s = 0.0
        for k in range(n):
            s += big(k % 2, w)
        return s

    bag = _Bag(*arrs)
    loop(10, bag)
    t0 = time.perf_counter()
    loop(n, bag)
    rows.append((f"call with the {_WIDE} arrays as one StructRef, NRT on", (time.perf_counter() - t0) / n * 1e9,
                 "ns/call", "-"))
    return rows


if __name__ == "__main__":
    from .__main__ import _print, machine
    print(f"machine: {machine()}")
    _print(run())
    _print(run_wide())
