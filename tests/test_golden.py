"""Behaviour unchanged (issue 12): every built-in scenario and the small built-in campaigns give
what they gave before the refactor into declared extension points.

The fixture in ``tests/golden/`` was written by ``tests/golden/make_golden.py`` from the code
before the refactor (its docstring lists what it holds): 21 instants of every recorded series
of every built-in scenario, run whole, with its metrics, and the database rows of 310 campaign
runs (the small campaigns whole, seed 0 of the others). This test runs the same code paths
again (``simulate(load_builtin(name))``, ``campaign.runner.execute_run``) and compares.

Tolerance: ``|now - saved| <= 1e-9 + 1e-9 |saved|`` for every float (m, m/s, rad/s, N, N m,
s, and the metrics in their units); integers, booleans, strings, statuses, run hashes and
``None`` (a metric that does not exist, e.g. no time to goal) must be equal exactly.
Why not bitwise: on one machine a rerun is bit for bit (measured: maximum difference 0.0 when
the fixture was written), but CI runs on another machine of the same kind and numba/LLVM may
choose other instructions there (fused multiply-add, vector widths), which moves results by a
few ulps per step; over 6,000–20,000 steps of a closed loop such ulps stay far below 1e-9 m
for these stable runs (the uncompiled-vs-compiled agreement of tests/test_uncompiled.py and
the reference trajectories of tests/test_builtin_trajectories.py hold to the same 1e-9),
while any real change of a law, a gain, a default, an order of summation that matters or a
packed field moves them by many orders of magnitude more. The relative part keeps the bound
meaningful for large quantities (rotor speeds ~500 rad/s, Lyapunov values ~1e5).

Runtime: about 3 s for the 13 scenarios and 45 s for the campaign runs, on one core, once
the kernels are compiled.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).with_name("golden")
sys.path.insert(0, str(GOLDEN))
from make_golden import campaign_row, campaign_runs, scenario_fingerprint  # noqa: E402

ATOL = 1e-9
RTOL = 1e-9
SAVED_ARRAYS = np.load(GOLDEN / "scenarios.npz")
SAVED_METRICS = json.loads((GOLDEN / "scenarios.json").read_text())
SAVED_ROWS = json.loads((GOLDEN / "campaigns.json").read_text())


def _diffs(now, saved, path: str, out: list[str], worst: list[float]) -> None:
    """Append to ``out`` every place where ``now`` and ``saved`` (JSON values) differ beyond the
    tolerance; ``worst[0]`` keeps the largest float difference seen."""
    if isinstance(saved, bool) or saved is None or isinstance(saved, str):
        if now != saved or type(now) is not type(saved):
            out.append(f"{path}: {now!r} != saved {saved!r}")
    elif isinstance(saved, int):
        if type(now) is not int or now != saved:
            out.append(f"{path}: {now!r} != saved {saved!r}")
    elif isinstance(saved, float):
        if type(now) is not float:
            out.append(f"{path}: {now!r} != saved {saved!r}")
            return
        d = abs(now - saved)
        worst[0] = max(worst[0], d)
        if not d <= ATOL + RTOL * abs(saved) or math.isnan(d):
            out.append(f"{path}: {now!r} != saved {saved!r} (difference {d:.3g})")
    elif isinstance(saved, dict):
        if not isinstance(now, dict) or set(now) != set(saved):
            keys = set(now) if isinstance(now, dict) else now
            out.append(f"{path}: keys {sorted(keys)} != saved {sorted(saved)}")
            return
        for k in saved:
            _diffs(now[k], saved[k], f"{path}.{k}", out, worst)
    elif isinstance(saved, list):
        if not isinstance(now, list) or len(now) != len(saved):
            out.append(f"{path}: {now!r} != saved {saved!r}")
            return
        for i, (a, b) in enumerate(zip(now, saved)):
            _diffs(a, b, f"{path}[{i}]", out, worst)
    else:   # pragma: no cover - the fixture is JSON
        raise TypeError(f"{path}: unexpected {type(saved).__name__}")


@pytest.mark.parametrize("name", sorted(SAVED_METRICS))
def test_builtin_scenario_unchanged(name):
    arrays, metrics = scenario_fingerprint(name)
    saved_fields = {k.split("/", 1)[1] for k in SAVED_ARRAYS.files if k.split("/", 1)[0] == name}
    assert set(arrays) == saved_fields
    assert int(arrays["n_samples"]) == int(SAVED_ARRAYS[f"{name}/n_samples"])
    worst = {}
    for field, now in arrays.items():
        saved = SAVED_ARRAYS[f"{name}/{field}"]
        assert now.shape == saved.shape and now.dtype.kind == saved.dtype.kind, field
        if now.dtype.kind in "iub":
            assert np.array_equal(now, saved), field
            continue
        finite = np.isfinite(saved)
        # non-finite entries (an infinite clearance: nothing measured yet) must be the same
        assert np.array_equal(now[~finite], saved[~finite], equal_nan=True), field
        d = np.abs(now[finite] - saved[finite])
        worst[field] = float(d.max()) if d.size else 0.0
        assert np.all(d <= ATOL + RTOL * np.abs(saved[finite])), (field, worst[field])
    print(name, "largest differences:", worst)
    problems: list[str] = []
    _diffs(metrics, SAVED_METRICS[name], "metrics", problems, [0.0])
    assert not problems, problems[:20]


def test_every_builtin_scenario_and_campaign_is_in_the_fixture():
    from gyroavoid.campaign.spec import builtin_campaigns
    from gyroavoid.scenarios.registry import builtin_names

    assert sorted(SAVED_METRICS) == builtin_names()
    assert sorted(SAVED_ROWS) == sorted(builtin_campaigns())


@pytest.mark.parametrize("name", sorted(SAVED_ROWS))
def test_campaign_rows_unchanged(name):
    saved = {r["hash"]: r for r in SAVED_ROWS[name]}
    runs = campaign_runs(name)
    assert sorted(r.hash for r in runs) == sorted(saved)    # the same runs, the same identities
    problems: list[str] = []
    worst = [0.0]
    for run in runs:
        _diffs(campaign_row(run), saved[run.hash], f"{name}[{run.hash[:8]}]", problems, worst)
    print(name, len(runs), "runs, largest float difference", worst[0])
    assert not problems, problems[:20]
