"""Every built-in scenario flies the trajectory it flew before the kernel measured convex pairs itself.

The reference trajectories were written by ``tests/data/save_builtin_trajectories.py`` at
commit 4489af6, before issue 16's change, when box–box (``fleet-swap``) and hexagonal-prism
(``paper-fleet``) pairs were measured by coal from Python; they are now measured by the
compiled GJK/EPA of ``geometry/gjk.py``. The other six scenarios use closed forms only.

- ``builtin_trajectories.npz``: every built-in scenario as the simulator ran it (coal's default
  request: GJK tolerance 1e-6). The six closed-form scenarios must be unchanged to 1e-9 (they
  are bit for bit). The two coal scenarios moved by coal's own tolerance: 4.9e-8 m
  (fleet-swap) and 3.4e-7 m (paper-fleet), which is also how far those runs move when only
  coal's tolerance goes from 1e-6 to 1e-12 (measured at 4489af6); asserted ≤ 1e-6.
- ``builtin_trajectories_coal_1e-12.npz``: the two coal scenarios with coal's GJK and EPA
  tolerances at 1e-12 (converged coal). The compiled distances must give those trajectories
  to 1e-9 (measured: 9.4e-10 m fleet-swap, 1e-15 m paper-fleet).

Positions, velocities, attitudes and body rates (m, m/s, –, rad/s) at every saved sample.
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
TOL_COAL_DEFAULT = 1e-6
COAL_SCENARIOS = ("fleet-swap", "paper-fleet")
SAVED = np.load(DATA / "builtin_trajectories.npz")
CONVERGED = np.load(DATA / "builtin_trajectories_coal_1e-12.npz")
SAVED_NAMES = sorted({k.split("/")[0] for k in SAVED.files})


def _worst(res, ref_file, name):
    keep = rows(len(res.t))
    worst = {}
    for field in FIELDS:
        now = np.asarray(getattr(res, field))[keep]
        ref = ref_file[f"{name}/{field}"]
        assert now.shape == ref.shape, field
        worst[field] = float(np.max(np.abs(now - ref))) if now.size else 0.0
    return max(worst.values()), worst


def test_every_builtin_scenario_was_saved():
    # version 0.2.0's built-ins (later ones, e.g. the safe-profile cases, are newer than the save)
    assert {k.split("/")[0] for k in SAVED.files} <= set(builtin_names())
    assert {k.split("/")[0] for k in CONVERGED.files} == set(COAL_SCENARIOS)
    for name in SAVED_NAMES:
        assert ("coal" in str(SAVED[f"{name}/proximity"])) == (name in COAL_SCENARIOS)


@pytest.mark.parametrize("name", SAVED_NAMES)
def test_builtin_trajectory_unchanged(name):
    res = simulate(load_builtin(name))
    assert res.metrics["proximity"] == "compiled"     # no pair left the kernel
    worst, fields = _worst(res, SAVED, name)
    print(name, "vs the saved run:", fields)
    if name in COAL_SCENARIOS:
        assert worst <= TOL_COAL_DEFAULT, fields
        worst, fields = _worst(res, CONVERGED, name)
        print(name, "vs converged coal:", fields)
    assert worst <= TOL, fields
