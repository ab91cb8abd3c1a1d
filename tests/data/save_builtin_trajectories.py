"""Save the trajectories of every built-in scenario (tests/test_builtin_trajectories.py compares against them).

Run before a change that must not move trajectories (issue 16: the compiled GJK/EPA distances
replaced coal's from Python). Written at commit 4489af6 (before the change) with

- ``python tests/data/save_builtin_trajectories.py``: ``builtin_trajectories.npz``, coal with
  its default request (GJK tolerance 1e-6, the simulator's setting then);
- ``python tests/data/save_builtin_trajectories.py --coal-tolerance 1e-12 --only fleet-swap,paper-fleet
  --out builtin_trajectories_coal_1e-12.npz``: the two scenarios that used coal, with coal's GJK
  and EPA tolerances at 1e-12 (coal converged: the reference the compiled distances must meet).

A file holds, per scenario NAME, every ``EVERY``-th recorded sample and the last one:
``NAME/t`` (T,) s, ``NAME/position`` (T, N, 3) m, ``NAME/velocity`` (T, N, 3) m/s,
``NAME/rotation`` (T, N, 3, 3), ``NAME/angular_velocity`` (T, N, 3) rad/s, and the proximity
path that produced them (``NAME/proximity``). A difference anywhere in a run propagates, so
the subsampling hides none (it keeps the file at ~0.6 MB).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

EVERY = 50
FIELDS = ("t", "position", "velocity", "rotation", "angular_velocity")


def rows(n: int) -> np.ndarray:
    """The recorded samples kept out of n."""
    return np.unique(np.r_[np.arange(0, n, EVERY), n - 1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--coal-tolerance", type=float, default=None,
                    help="set coal's gjk_tolerance and epa_tolerance in the simulator's coal queries")
    ap.add_argument("--only", default="", help="comma-separated scenario names (default: every built-in)")
    ap.add_argument("--out", default="builtin_trajectories.npz", help="file name, beside this script")
    args = ap.parse_args(argv)
    from gyroavoid.scenarios.registry import builtin_names, load_builtin
    from gyroavoid.simulation import simulate
    if args.coal_tolerance is not None:
        import gyroavoid.simulation.simulator as sim
        init = sim._CoalPairs.__init__

        def tight(self, world):
            init(self, world)
            self._req.gjk_tolerance = args.coal_tolerance
            self._req.epa_tolerance = args.coal_tolerance
        sim._CoalPairs.__init__ = tight
    names = args.only.split(",") if args.only else builtin_names()
    data = {}
    for name in names:
        res = simulate(load_builtin(name))
        keep = rows(len(res.t))
        for field in FIELDS:
            data[f"{name}/{field}"] = np.asarray(getattr(res, field))[keep]
        data[f"{name}/proximity"] = np.array(res.metrics["proximity"])
        print(name, res.position.shape, res.metrics["proximity"], flush=True)
    out = Path(__file__).with_name(args.out)
    np.savez_compressed(out, **data)
    print("wrote", out, out.stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
