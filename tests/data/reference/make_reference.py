"""Write the reference trajectories of every built-in scenario (tests/test_reference_trajectories.py).

Run from a checkout: ``python tests/data/reference/make_reference.py OUT_DIR`` (with that
checkout's ``src`` first on sys.path). The files in this folder were written by version 0.2.0
(commit 4489af6), before the safe profile existed: the built-in scenarios now pin
``controller.profile = "paper"``, and the test checks that they still fly exactly these
trajectories. Every 25th recorded sample of position, velocity, rotation and commands is kept
(float64), with the run's metrics.
"""
import json
import sys
from pathlib import Path

import numpy as np

from gyroavoid.scenarios import builtin_names, load_builtin
from gyroavoid.simulation import simulate

EVERY = 25
FIELDS = ("position", "velocity", "rotation", "controls")


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name in builtin_names():
        r = simulate(load_builtin(name))
        arrays = {f: np.asarray(getattr(r, f))[::EVERY] for f in FIELDS}
        arrays["t"] = np.asarray(r.t)[::EVERY]
        np.savez_compressed(out / f"{name}.npz", **arrays)
        (out / f"{name}.json").write_text(json.dumps(r.metrics, sort_keys=True, default=str))
        print(name, arrays["position"].shape)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
