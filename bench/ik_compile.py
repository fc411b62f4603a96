"""First call of each compiled IK entry from an empty Numba cache (the cold compile), fresh processes.

Each row runs a fresh interpreter with ``NUMBA_CACHE_DIR`` and ``KINCHAIN_CACHE_DIR`` set to new
empty temporary directories, builds the robot and its seeded targets, then times the first
call of one batch entry (Numba's import and every compile it triggers included): CPU time of
the process (``time.process_time``, all threads) and wall time, then a second call (warm, in
memory) for scale. The machine may be shared: compare CPU times, and read them next to the load
average printed at the start and the end. Run: ``.venv/bin/python bench/ik_compile.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from _util import machine_note, print_table  # noqa: E402

ENTRIES = {
    "puma ik_all (Pieper kernel)": ("puma560", "robot.ik_all(T)"),
    "ur5 ik_all (UR kernel)": ("ur5", "robot.ik_all(T)"),
    "panda ik_all free=q7 (kernel 3)": ("panda", "robot.ik_all(T, free=Q[:, 6])"),
    "puma robot.ik (closed form + pick)": ("puma560", "robot.ik(T, Q + 0.01)"),
    "panda robot.ik (7R sweep + pick)": ("panda", "robot.ik(T, Q0)"),
    "panda robot.ik numerical (LM)": ("panda", "robot.ik(T, method='numerical', rng=0)"),
    "puma robot.ik numerical (LM)": ("puma560", "robot.ik(T, method='numerical', rng=0)"),
}

CHILD = r"""
import json, sys, time
import numpy as np
from kinchain import models
robot = getattr(models, sys.argv[1])()
rng = np.random.default_rng(3)
Q = robot.random_q(20_000, rng=rng)
Q0 = robot.random_q(20_000, rng=rng)
T = robot.fk(Q)
c0, w0 = time.process_time(), time.perf_counter()
exec(sys.argv[2])
c1, w1 = time.process_time(), time.perf_counter()
exec(sys.argv[2])
c2 = time.process_time()
print(json.dumps(dict(cpu=c1 - c0, wall=w1 - w0, warm=c2 - c1)))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated substrings of entry names")
    args = ap.parse_args()
    rows = []
    with open("/proc/loadavg") as f:
        load0 = f.read().split()[:3]
    for name, (arm, call) in ENTRIES.items():
        if args.only and not any(s in name for s in args.only.split(",")):
            continue
        with tempfile.TemporaryDirectory() as numba_dir, tempfile.TemporaryDirectory() as kc_dir:
            env = dict(os.environ, NUMBA_CACHE_DIR=numba_dir, KINCHAIN_CACHE_DIR=kc_dir)
            out = subprocess.run([sys.executable, "-c", CHILD, arm, call], capture_output=True, text=True,
                                 check=True, env=env)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append([name, f"{r['cpu']:.2f}", f"{r['wall']:.2f}", f"{r['warm']:.3f}"])
    with open("/proc/loadavg") as f:
        load1 = f.read().split()[:3]
    print_table("first call from an empty Numba cache, 20,000 targets (fresh process per row)",
                ["entry", "CPU s (cold)", "wall s (cold)", "CPU s (second call)"], rows)
    print(f"load average before {' '.join(load0)}, after {' '.join(load1)}; {machine_note()}")


if __name__ == "__main__":
    main()
