"""The one-line notice while the kernels compile on first use (issue 13)."""
from __future__ import annotations

import time

import pytest

import gyroavoid._jit as J


@pytest.mark.skipif(J.JIT_DISABLED, reason="nothing compiles with NUMBA_DISABLE_JIT=1")
def test_compile_notice_is_one_line_once_per_process(capfd, monkeypatch):
    monkeypatch.setattr(J, "COMPILE_NOTICE_DELAY", 0.01)
    monkeypatch.setitem(J._notice, "armed", True)
    with J.compile_notice():
        time.sleep(0.3)          # a first call still running after the delay
    with J.compile_notice():
        time.sleep(0.3)          # later calls stay silent
    err = capfd.readouterr().err
    assert err == J.COMPILE_NOTICE + "\n"


def test_fast_first_call_prints_nothing(capfd, monkeypatch):
    monkeypatch.setitem(J._notice, "armed", True)
    with J.compile_notice():
        pass
    time.sleep(0.05)
    assert capfd.readouterr().err == ""
