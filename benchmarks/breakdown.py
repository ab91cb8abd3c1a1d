"""Where a batch vehicle-step goes: the batch benchmark's quadrotor with parts removed.

``python -m benchmarks.breakdown`` (one thread: ``NUMBA_NUM_THREADS=1`` for per-core figures)
prints µs per vehicle-step of the compiled loop (packing excluded) for: the full step (5
obstacles, Algorithm 2 with gyroscopic avoidance); without obstacles; without obstacles and
with the "none" controller (integrator, bookkeeping and recording only).
"""
from __future__ import annotations

import dataclasses

from gyroavoid.simulation import simulate_batch

from . import batch


def _variant(sc, obstacles=True, controller=True):
    v = sc.vehicles[0]
    if not controller:
        v = dataclasses.replace(v, controller=dataclasses.replace(v.controller, type="none"))
    return dataclasses.replace(sc, vehicles=(v,), obstacles=sc.obstacles if obstacles else ())


def run(n: int = 1000, duration: float = 4.0) -> list[tuple[str, float, str, str]]:
    simulate_batch(batch.scenes(8, 0.1))   # compile / load caches
    base = batch.scenes(n, duration)
    rows = []
    for label, kw in (("full step: 5 obstacles, Algorithm 2 + gyroscopic term + mixer + RKMK4", {}),
                      ("  without obstacles", {"obstacles": False}),
                      ("  without obstacles, controller 'none' (RKMK4, bookkeeping, recording)",
                       {"obstacles": False, "controller": False})):
        scs = [_variant(s, **kw) for s in base]
        best = min(simulate_batch(scs).kernel_time_s for _ in range(3))
        rows.append((label, 1e6 * best * numba_threads() / (n * base[0].n_steps), "us/veh-step", "per core"))
    return rows


def numba_threads() -> int:
    import numba
    return numba.get_num_threads()


if __name__ == "__main__":
    from .__main__ import _print, machine
    print(f"machine: {machine()}; {numba_threads()} thread(s)")
    _print(run(), label="")
