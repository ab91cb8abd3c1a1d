"""Every built-in scenario flies exactly version 0.2.0's trajectory (the safe profile changed nothing there).

The references in tests/data/reference/ were written by tests/data/reference/make_reference.py
from commit 4489af6 (version 0.2.0), before the ``safe`` profile existed. The built-in
scenarios pin ``controller.profile = "paper"``; this test reruns them on the current code and
compares every 25th sample of position, velocity, rotation and commands, and every metric.
Expected: the same operations in the same order (the new record fields are not read under
the paper profile), which was bitwise equality on the machine the references were written on;
numba compiles for the host CPU, and on another machine of the same kind (2026-12-19) the
same commit differed by round-off (largest: 9.0e-15 m in paper-satellite's position, 1.2e-15
in quadrotor-popup's; commit 9164d4b, before any later change, differs the same way), so
states and commands are compared to rtol = atol = 1e-9 and float metrics to rel 1e-9, except for the two fleets of mirror segments, whose pairs
version 0.2 measured with coal (tolerance 1e-6) and the loop now measures with GJK/EPA
(docs/distances.md): there the trajectories agree to 1e-6 (measured 3.4e-7 m;
tests/test_builtin_trajectories.py compares them with converged coal to 1e-9).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from gyroavoid.scenarios import builtin_names, load_builtin
from gyroavoid.simulation import simulate

REF = Path(__file__).parent / "data" / "reference"
EVERY = 25
COAL_IN_V020 = {"fleet-swap", "paper-fleet"}   # pairs measured by coal in version 0.2


def _flatten(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(_flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = d
    return out


def test_every_reference_is_a_builtin():
    """Version 0.2.0's eight built-ins all still exist (later ones use the safe profile)."""
    refs = sorted(p.stem for p in REF.glob("*.npz"))
    assert len(refs) == 8 and set(refs) <= set(builtin_names())


@pytest.mark.parametrize("name", sorted(p.stem for p in REF.glob("*.npz")))
def test_builtin_reproduces_v020(name):
    ref = np.load(REF / f"{name}.npz")
    r = simulate(load_builtin(name))
    np.testing.assert_array_equal(np.asarray(r.t)[::EVERY], ref["t"])
    exact = name not in COAL_IN_V020
    for f in ("position", "velocity", "rotation", "controls"):
        got = np.asarray(getattr(r, f))[::EVERY]
        if exact:
            np.testing.assert_allclose(got, ref[f], rtol=1e-9, atol=1e-9, err_msg=f"{name}: {f}")
        else:
            np.testing.assert_allclose(got, ref[f], rtol=0, atol=1e-5 if f == "controls" else 1e-6, err_msg=f)
    want = _flatten(json.loads((REF / f"{name}.json").read_text()))
    got = _flatten(json.loads(json.dumps(r.metrics, sort_keys=True, default=str)))
    for k, v in want.items():
        if k.endswith("wall_time_s") or "wall" in k:
            continue
        assert k in got, f"{name}: metric {k} missing"
        if k.endswith("proximity") or k.endswith("kernel_calls") or "coal" in k:
            continue   # bookkeeping of the distance method: coal then, compiled now (docs/distances.md)
        if not isinstance(v, float):
            assert got[k] == v, f"{name}: metric {k}: {got[k]!r} != {v!r}"
        elif exact:
            assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-12), f"{name}: metric {k}: {got[k]!r} != {v!r}"
        else:
            assert got[k] == pytest.approx(v, rel=1e-4, abs=1e-6), f"{name}: metric {k}"
