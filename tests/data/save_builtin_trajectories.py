"""Save the trajectories of every built-in scenario (tests/test_builtin_trajectories.py compares against them).

Run once before a change that must not move trajectories (issue 16: the compiled GJK/EPA
distances replaced coal's from Python): ``python tests/data/save_builtin_trajectories.py``.
The file holds, per scenario NAME, every ``EVERY``-th recorded sample and the last one:
``NAME/t`` (T,) s, ``NAME/position`` (T, N, 3) m, ``NAME/velocity`` (T, N, 3) m/s,
``NAME/rotation`` (T, N, 3, 3), ``NAME/angular_velocity`` (T, N, 3) rad/s, and the proximity
path that produced them (``NAME/proximity``). A difference anywhere in a run propagates, so
the subsampling hides none (it keeps the file at ~0.6 MB).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from gyroavoid.scenarios.registry import builtin_names, load_builtin
from gyroavoid.simulation import simulate

OUT = Path(__file__).with_name("builtin_trajectories.npz")
EVERY = 50
FIELDS = ("t", "position", "velocity", "rotation", "angular_velocity")


def rows(n: int) -> np.ndarray:
    """The recorded samples kept out of n."""
    return np.unique(np.r_[np.arange(0, n, EVERY), n - 1])


def main() -> int:
    data = {}
    for name in builtin_names():
        res = simulate(load_builtin(name))
        keep = rows(len(res.t))
        for field in FIELDS:
            data[f"{name}/{field}"] = np.asarray(getattr(res, field))[keep]
        data[f"{name}/proximity"] = np.array(res.metrics["proximity"])
        print(name, res.position.shape, res.metrics["proximity"], flush=True)
    np.savez_compressed(OUT, **data)
    print("wrote", OUT, OUT.stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
