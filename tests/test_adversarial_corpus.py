"""Issue 14's adversarial corpus (tests/_corpus.py): every hostile input ends with exit 0, 2 or 3
(divergence), one error line at most and no traceback, changes nothing outside the command's
own outputs, and leaves no partial folder behind.

Bounds, stated and enforced (no wall-clock assertion): the whole corpus runs in one process
with its address space limited to ``_corpus.MEMORY_LIMIT`` (RLIMIT_AS, 6 GiB) and the work
limits of ``_corpus.ENV`` (at most 2e6 vehicle-substeps and 2e8 recorded bytes per run), so
no case can compute or allocate much; a watchdog reports a case still blocked after
``_corpus.WATCHDOG_S`` s as "hung" (a FIFO read would block forever).
"""
from __future__ import annotations

import json
import re
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import _corpus  # noqa: E402

CASES = _corpus.all_cases()


def test_the_corpus_is_large_and_covers_every_kind():
    kinds = {c.kind for c in CASES}
    assert len(CASES) >= 120 and kinds == {"scenario", "cli", "run-folder", "campaign"}
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("corpus")
    out = tmp / "results.json"

    def limits():
        resource.setrlimit(resource.RLIMIT_AS, (_corpus.MEMORY_LIMIT, _corpus.MEMORY_LIMIT))

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(Path(_corpus.__file__)), str(out), str(tmp / "work")],
                          capture_output=True, text=True, env=env, preexec_fn=limits)
    assert proc.returncode == 0, proc.stderr[-5000:]
    data = json.loads(out.read_text())
    return {r["id"]: r for r in data["results"]}, data["peak_rss_bytes"]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(results, case):
    r = results[0][case.id]
    assert r["code"] in case.expect, f"exit {r['code']}, expected {case.expect}: {r['stderr'][-1500:]}"
    assert "Traceback" not in r["stderr"] and "internal error" not in r["stderr"], r["stderr"]
    errors = [line for line in r["stderr"].splitlines() if re.match(r"^gyroavoid( \w+)?: error", line)]
    if r["code"] != 0:
        assert len(errors) == 1, r["stderr"]
        if r["code"] == 2 and case.kind != "cli":
            assert len(errors[0]) < 600
    else:
        assert not errors, r["stderr"]
    assert r["changed"] == [], f"changed outside the outputs: {r['changed']}"
    assert r["leftovers"] == [], f"partial folders left: {r['leftovers']}"


def test_the_corpus_stayed_within_its_memory_bound(results):
    assert results[1] < _corpus.MEMORY_LIMIT
