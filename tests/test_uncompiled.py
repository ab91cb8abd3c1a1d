"""The compiled kernels and the very same code run as plain Python (NUMBA_DISABLE_JIT=1) agree.

There is one implementation of every law; numba compiles it. Running it uncompiled (in a
subprocess, since the switch is read at import) checks that compilation changes nothing but
the speed: same trajectories and commands to 1e-9 for a short stretch of each kind of run.
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate

CASES = [
    ("paper-satellite", ["duration=2.0"]),
    ("paper-satellite-bounded", ["duration=2.0"]),
    ("paper-quadrotor", ["duration=0.4"]),
    ("paper-quadrotor-bounded", ["duration=0.4", "vehicles[0].position=[-0.8, 0.05, 1.0]"]),
    ("quadrotor-sensor", ["duration=0.4", "vehicles[0].position=[-0.8, 0.05, 1.0]"]),
    ("fleet-swap", ["duration=0.3"]),
]

_SCRIPT = """
import sys, numpy as np
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate
r = simulate(load_scenario(sys.argv[1], overrides=sys.argv[3:]))
np.savez(sys.argv[2], position=r.position, controls=r.controls, weight=r.avoidance_weight)
"""


@pytest.mark.parametrize("name, overrides", CASES, ids=[c[0] for c in CASES])
def test_uncompiled_run_equals_compiled(tmp_path, name, overrides):
    out = tmp_path / "plain.npz"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, "-c", _SCRIPT, name, str(out), *overrides], check=True, env=env,
                   capture_output=True, timeout=600)
    plain = np.load(out)
    compiled = simulate(load_scenario(name, overrides=overrides))
    assert plain["position"].shape == compiled.position.shape
    assert np.abs(plain["position"] - compiled.position).max() < 1e-9
    scale = max(1.0, np.abs(compiled.controls).max())
    assert np.abs(plain["controls"] - compiled.controls).max() < 1e-9 * scale
    assert np.abs(plain["weight"] - compiled.avoidance_weight).max() < 1e-9
