"""The compiled-code cache never serves code older than a source it depends on (issue 14).

numba keys a cached function on its own file only. gyroavoid adds the digest of all the
package sources kernels can depend on (``_jit.source_digest``) to every stamp, so editing a
callee in another file recompiles its callers, whether the cache is in the package's
``__pycache__`` or in ``NUMBA_CACHE_DIR``. Each case runs a copy of the package in fresh
processes: compile and cache, edit the callee, run again.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import gyroavoid._jit

CALLEE = "from ..._jit import jit\n\n\n@jit\ndef callee():\n    return {value}\n"
CALLER = ("from ..._jit import jit\nfrom ...control._probe.callee import callee\n\n\n"
          "@jit\ndef caller():\n    return callee() + 0.5\n")
PROBE = ("import sys\nfrom gyroavoid.simulation._probe.caller import caller\n"
         "print(caller(), sum(caller.stats.cache_hits.values()))\n")


@pytest.fixture
def package_copy(tmp_path):
    src = Path(gyroavoid._jit.__file__).resolve().parent
    dst = tmp_path / "pkg" / "gyroavoid"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    for layer, name, text in (("control", "callee.py", CALLEE.format(value="1.0")),
                              ("simulation", "caller.py", CALLER)):
        d = dst / layer / "_probe"
        d.mkdir()
        (d / "__init__.py").write_text("")
        (d / name).write_text(text)
    return dst


def _run(pkg: Path, cache_dir: Path | None) -> tuple[float, int]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(pkg.parent)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True,
                         cwd=pkg.parent)
    value, hits = out.stdout.split()
    return float(value), int(hits)


@pytest.mark.parametrize("with_cache_dir", [False, True], ids=["pycache", "NUMBA_CACHE_DIR"])
def test_editing_a_callee_in_another_file_recompiles_the_caller(package_copy, tmp_path, with_cache_dir):
    cache_dir = tmp_path / "numba-cache" if with_cache_dir else None
    assert _run(package_copy, cache_dir) == (1.5, 0)           # compiled, and cached
    assert _run(package_copy, cache_dir) == (1.5, 1)           # served from the cache
    if with_cache_dir:
        assert any(cache_dir.rglob("*.nbi"))
        assert not any(package_copy.rglob("*.nbi"))
    (package_copy / "control" / "_probe" / "callee.py").write_text(CALLEE.format(value="2.0"))
    assert _run(package_copy, cache_dir) == (2.5, 0)           # the edit is seen: compiled again
    assert _run(package_copy, cache_dir) == (2.5, 1)           # and cached again


def test_an_edit_in_any_kernel_layer_changes_the_digest(package_copy):
    from gyroavoid._jit import source_digest
    before = source_digest(package_copy)
    (package_copy / "geometry" / "vec3.py").write_text((package_copy / "geometry" / "vec3.py").read_text() + "\n# x\n")
    after = source_digest(package_copy)
    assert before != after
    (package_copy / "cli.py").write_text((package_copy / "cli.py").read_text() + "\n# x\n")
    assert source_digest(package_copy) == after                # the CLI is never compiled
