"""robot/_jit.py: a compiled caller in one file never runs a stale cached copy of a callee in another."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"

CALLER = textwrap.dedent("""
    import callee
    from kinchain.robot._jit import jit_into

    jit_into(vars(callee), internal=("g",))
    g = callee.g


    def f(x):
        return g(x) * 2


    def f_unguarded(x):
        return g(x) * 2


    jit_into(globals(), plain=("f",), depends=(callee.__file__,))
    jit_into(globals(), plain=("f_unguarded",))
""")


def _run(folder, cache):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=f"{folder}{os.pathsep}{SRC}")
    code = "import caller; print(caller.f(1.0), caller.f_unguarded(1.0))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=folder)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_editing_a_callee_file_recompiles_its_callers_in_other_files(tmp_path):
    pytest.importorskip("numba")
    (tmp_path / "caller.py").write_text(CALLER)
    callee = tmp_path / "callee.py"
    callee.write_text("def g(x):\n    return x + 1.0\n")
    cache = tmp_path / "cache"
    assert _run(tmp_path, cache) == ["4.0", "4.0"]
    callee.write_text("def g(x):\n    return x + 2.0\n")   # same size: Numba's own stamp could miss it too
    fresh, stale = _run(tmp_path, cache)
    assert fresh == "6.0"            # `depends` folded the callee's hash into the caller's cache stamp
    assert stale == "4.0"            # without it Numba loads the caller's stale machine code (what we guard)
