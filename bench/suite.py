"""What the test suite costs, test by test: wall and CPU seconds, warm or cold caches, on a shared machine.

Runs the README's test command (``python -m pytest``, this checkout's ``src``) in a subprocess with the
plugin bench/_suite_cost.py, then prints the slowest tests and files by CPU (this process + the
subprocesses it waited for, e.g. `kinchain` processes and Chromium) beside their wall time, and the
load average before and after: on a loaded machine wall times grow with the load, CPU times much less.
``--cold`` points ``NUMBA_CACHE_DIR`` and ``KINCHAIN_CACHE_DIR`` at new empty folders (a clean clone's
first run: every Numba compile and sphere fit paid by the first test that needs it) and then counts the
compiled specialisations in that cache, and those that differ from another only in an array's read-only
flag (a frozen robot array passed where other calls pass a writable one: a second compile of the same
kernel). Run: ``.venv/bin/python bench/suite.py [--cold] [--top 30] [-- PYTEST ARGS]``.
"""

from __future__ import annotations

import argparse
import collections
import glob
import json
import os
import pickle
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from _util import machine_note, print_table  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _load() -> str:
    with open("/proc/loadavg") as fh:
        return " ".join(fh.read().split()[:3])


def specialisations(cache: str) -> tuple[int, int, int]:
    """(functions, compiled signatures, signatures equal to another but for read-only arrays) in a Numba cache."""
    funcs = sigs = readonly = 0
    for path in glob.glob(os.path.join(cache, "**", "*.nbi"), recursive=True):
        with open(path, "rb") as fh:
            pickle.load(fh)                       # Numba's version stamp
            _, overloads = pickle.loads(fh.read())
        keys = [str(k[0]) for k in overloads]
        same = {re.sub(r"'([CFA])', True, aligned", r"'\1', False, aligned", k) for k in keys}
        funcs, sigs, readonly = funcs + 1, sigs + len(keys), readonly + len(keys) - len(same)
    return funcs, sigs, readonly


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold", action="store_true", help="empty Numba and sphere-fit caches")
    ap.add_argument("--top", type=int, default=30)
    ap.add_argument("pytest_args", nargs="*", help="after --: passed to pytest (default: the whole suite)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, SUITE_COST_OUT=os.path.join(tmp, "cost.json"),
                   PYTHONPATH=os.pathsep.join([os.path.join(ROOT, "src"), os.path.dirname(__file__)]))
        if args.cold:
            env.update(NUMBA_CACHE_DIR=os.path.join(tmp, "numba"), KINCHAIN_CACHE_DIR=os.path.join(tmp, "kc"))
        before, t0 = _load(), time.perf_counter()
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "_suite_cost", *args.pytest_args]
        rc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL).returncode
        wall, after = time.perf_counter() - t0, _load()
        with open(env["SUITE_COST_OUT"]) as fh:
            cost = json.load(fh)
        counted = specialisations(env["NUMBA_CACHE_DIR"]) if args.cold else None
    tests = cost["tests"]
    rows = sorted(tests.items(), key=lambda kv: -(kv[1][1] + kv[1][2]))[:args.top]
    print_table(f"slowest {args.top} tests by CPU ({'cold' if args.cold else 'warm'} caches)",
                ["test", "CPU s (process + children)", "children s", "wall s"],
                [[k, v[1] + v[2], v[2], v[0]] for k, v in rows])
    files: dict = collections.defaultdict(lambda: [0.0, 0.0, 0.0, 0])
    for k, v in tests.items():
        f = files[k.split("::")[0]]
        f[0], f[1], f[2], f[3] = f[0] + v[0], f[1] + v[1], f[2] + v[2], f[3] + 1
    print_table("files by CPU", ["file", "tests", "CPU s", "children s", "wall s"],
                [[k, v[3], v[1] + v[2], v[2], v[0]]
                 for k, v in sorted(files.items(), key=lambda kv: -(kv[1][1] + kv[1][2]))[:args.top]])
    w, c, k = cost["total"]
    print(f"\npytest exit {rc}; {len(tests)} tests; wall {wall:.0f} s, CPU {c + k:.0f} s ({k:.0f} s in children); "
          f"load {before} -> {after}; {machine_note()}")
    if counted:
        print(f"Numba cache: {counted[1]} compiled signatures of {counted[0]} functions; {counted[2]} differ from "
              "another only in an array's read-only flag")


if __name__ == "__main__":
    main()
