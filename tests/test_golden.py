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

One fixture set per kind of machine (make_golden.py's docstring: the generated scenes' numbers
already differ in the last digit between CPUs, and the satellite campaigns' long loops grow such
a digit past 1e-9). The test compares against the set whose generated scenes this machine
reproduces string for string; on a machine that reproduces none of them, but only by round-off,
it is skipped with the reason (write a set there with make_golden.py --out before a refactor);
if the generated scenes differ by more than round-off from every set, the generators changed
and the test fails. A change of the law is written into its own machine's set; the rows it moved
in the other sets are listed in their ``dropped.json`` and left out there (see :func:`_dropped`).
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
from make_golden import campaign_row, campaign_runs, platform_matches, scenario_fingerprint  # noqa: E402

ATOL = 1e-9
RTOL = 1e-9
#: the fixture sets: the first in tests/golden/, the others in its sub-folders
SETS = [GOLDEN] + sorted(p.parent for p in GOLDEN.glob("*/campaigns.json"))
#: the names the tests are parametrised by: every scenario and campaign of any set (a set written
#: before a campaign existed lacks it: on its machine that campaign is skipped)
SAVED_METRICS = sorted({n for f in SETS for n in json.loads((f / "scenarios.json").read_text())})
SAVED_ROWS = sorted({n for f in SETS for n in json.loads((f / "campaigns.json").read_text())})


def _load(folder: Path):
    return (np.load(folder / "scenarios.npz"), json.loads((folder / "scenarios.json").read_text()),
            json.loads((folder / "campaigns.json").read_text()), _dropped(folder))


def _dropped(folder: Path) -> dict[str, list[str]]:
    """Campaign rows a change of the law made stale in a set written on another kind of machine
    (``dropped.json``: campaign → run hashes, with the change that moved them): the session that
    changed the law could rewrite only its own machine's set. Those rows are not compared; the
    others still are. ``make_golden.py --out`` on that kind of machine writes the set whole again."""
    f = folder / "dropped.json"
    return json.loads(f.read_text())["campaigns"] if f.exists() else {}


@pytest.fixture(scope="module")
def golden():
    """(arrays, metrics, rows) of the set this machine reproduces; skips or fails as the module says."""
    verdicts = []
    for folder in SETS:
        arrays, metrics, rows, dropped = _load(folder)
        v = platform_matches(rows)
        if v == "exact":
            return arrays, metrics, rows, dropped
        verdicts.append((folder, v))
    if all(v == "close" for _, v in verdicts):
        written = "; ".join(f"{f.name}: {(f / 'platform.json').read_text().strip()}" if (f / "platform.json").exists()
                            else f"{f.name}: the first machine" for f, _ in verdicts)
        pytest.skip(f"no golden set for this kind of machine (its generated scenes differ from every set's by "
                    f"round-off only); sets: {written}")
    pytest.fail("the generated scenes differ from every golden set's beyond round-off: "
                + ", ".join(f"{f.name}: {v}" for f, v in verdicts))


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
def test_builtin_scenario_unchanged(name, golden):
    SAVED_ARRAYS, SAVED_METRICS, _, _ = golden
    if name not in SAVED_METRICS:
        pytest.skip(f"{name}: not in the golden set of this kind of machine (written before it existed)")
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

    # the newest set holds everything built in; the others nothing that is no longer built in
    complete = [f for f in SETS if sorted(json.loads((f / "scenarios.json").read_text())) == builtin_names()
                and sorted(json.loads((f / "campaigns.json").read_text())) == sorted(builtin_campaigns())]
    assert complete, "no golden set holds every built-in scenario and campaign: write one with make_golden.py --out"
    assert set(SAVED_METRICS) <= set(builtin_names()) and set(SAVED_ROWS) <= set(builtin_campaigns())


@pytest.mark.parametrize("name", sorted(SAVED_ROWS))
def test_campaign_rows_unchanged(name, golden):
    if name not in golden[2]:
        pytest.skip(f"{name}: not in the golden set of this kind of machine (written before it existed)")
    saved = {r["hash"]: r for r in golden[2][name]}
    dropped = set(golden[3].get(name, ()))
    runs = campaign_runs(name)
    # the same runs, the same identities (the set's stale rows kept by hash)
    assert sorted(r.hash for r in runs) == sorted(set(saved) | dropped)
    if not set(saved) - dropped:
        pytest.skip(f"{name}: every row of this set is stale (dropped.json)")
    problems: list[str] = []
    worst = [0.0]
    for run in runs:
        if run.hash in saved and run.hash not in dropped:
            _diffs(campaign_row(run), saved[run.hash], f"{name}[{run.hash[:8]}]", problems, worst)
    print(name, len(runs), "runs, largest float difference", worst[0])
    assert not problems, problems[:20]


def test_platform_match_tells_round_off_from_a_changed_generator():
    from make_golden import platform_matches
    rows = json.loads((SETS[-1] / "campaigns.json").read_text())
    one = {"bounds-sensing-satellite-small": [dict(r) for r in rows["bounds-sensing-satellite-small"]]}
    verdict = platform_matches(one)
    assert verdict in ("exact", "close")
    gen = json.loads(one["bounds-sensing-satellite-small"][0]["generated"])
    for scale, expected in ((1.0 + 1e-14, "close"), (1.0 + 1e-3, "different")):
        g = dict(gen, speed=gen["speed"] * scale)
        bent = {k: [dict(r) for r in v] for k, v in one.items()}
        bent["bounds-sensing-satellite-small"][0]["generated"] = json.dumps(g, sort_keys=True)
        assert platform_matches(bent) == ("different" if expected == "different" else "close")
