"""pytest plugin for bench/suite.py: wall and CPU seconds of every test (this process and its reaped children).

Children are the subprocesses a test ran and waited for (a `kinchain` process, Chromium when its browser
closes): their CPU is counted where they end. Writes JSON to ``$SUITE_COST_OUT`` at the session's end.
"""

from __future__ import annotations

import json
import os
import time

import pytest

_ROWS: dict = {}


def _now():
    t = os.times()
    return time.perf_counter(), t.user + t.system, t.children_user + t.children_system


_START = _now()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    w0, c0, k0 = _now()
    yield
    w1, c1, k1 = _now()
    _ROWS[item.nodeid] = (w1 - w0, c1 - c0, k1 - k0)


def pytest_sessionfinish(session):
    out = os.environ.get("SUITE_COST_OUT")
    if out:
        now = _now()
        with open(out, "w") as fh:
            json.dump({"tests": _ROWS, "total": [a - b for a, b in zip(now, _START)]}, fh)
