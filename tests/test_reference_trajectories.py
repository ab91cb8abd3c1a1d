"""Every built-in scenario flies exactly version 0.2.0's trajectory (the safe profile changed nothing there).

The references in tests/data/reference/ were written by tests/data/reference/make_reference.py
from commit 4489af6 (version 0.2.0), before the ``safe`` profile existed. The built-in
scenarios pin ``controller.profile = "paper"``; this test reruns them on the current code and
compares every 25th sample of position, velocity, rotation and commands, and every metric.
Expected: bitwise equality (same operations in the same order; the new record fields are
not read under the paper profile).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from gyroavoid.scenarios import builtin_names, load_builtin
from gyroavoid.simulation import simulate

REF = Path(__file__).parent / "data" / "reference"
EVERY = 25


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
def test_builtin_reproduces_v020_bitwise(name):
    ref = np.load(REF / f"{name}.npz")
    r = simulate(load_builtin(name))
    np.testing.assert_array_equal(np.asarray(r.t)[::EVERY], ref["t"])
    for f in ("position", "velocity", "rotation", "controls"):
        np.testing.assert_array_equal(np.asarray(getattr(r, f))[::EVERY], ref[f], err_msg=f"{name}: {f}")
    want = _flatten(json.loads((REF / f"{name}.json").read_text()))
    got = _flatten(json.loads(json.dumps(r.metrics, sort_keys=True, default=str)))
    for k, v in want.items():
        if k.endswith("wall_time_s") or "wall" in k:
            continue
        assert k in got, f"{name}: metric {k} missing"
        assert got[k] == v, f"{name}: metric {k}: {got[k]!r} != {v!r}"
