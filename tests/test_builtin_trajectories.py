"""Every built-in scenario flies the trajectory it flew before the kernel measured convex pairs itself.

``tests/data/builtin_trajectories.npz`` was written by ``tests/data/save_builtin_trajectories.py``
at commit 358645a, when box–box (``fleet-swap``) and hexagonal-prism (``paper-fleet``) pairs
were measured by coal from Python; they are now measured by the compiled GJK/EPA of
``geometry/gjk.py`` (issue 16). The other scenarios use closed forms only, before and after.
Positions, velocities, attitudes and body rates must agree to 1e-9 (m, m/s, –, rad/s) at
every saved sample; the largest difference measured is quoted in docs/distances.md.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from gyroavoid.scenarios.registry import builtin_names, load_builtin
from gyroavoid.simulation import simulate

DATA = Path(__file__).with_name("data")
sys.path.insert(0, str(DATA))
from save_builtin_trajectories import FIELDS, rows  # noqa: E402

TOL = 1e-9
SAVED = np.load(DATA / "builtin_trajectories.npz")


def test_every_builtin_scenario_was_saved():
    saved = {k.split("/")[0] for k in SAVED.files}
    assert saved == set(builtin_names())


@pytest.mark.parametrize("name", sorted(builtin_names()))
def test_builtin_trajectory_unchanged(name):
    res = simulate(load_builtin(name))
    keep = rows(len(res.t))
    assert res.metrics["proximity"] == "compiled"     # no pair left the kernel
    worst = {}
    for field in FIELDS:
        now = np.asarray(getattr(res, field))[keep]
        ref = SAVED[f"{name}/{field}"]
        assert now.shape == ref.shape, field
        worst[field] = float(np.max(np.abs(now - ref))) if now.size else 0.0
    print(name, worst)
    assert max(worst.values()) <= TOL, worst
