"""The NumPy tier of single-target ``robot.ik``: fresh processes that have not imported Numba.

Each row runs a fresh interpreter (``python -c``) that imports kinchain, builds the robot, makes
`--calls` seeded random reachable targets (FK of in-limit q) and times ``robot.ik(T, q0)``
per call (q0 = the generating q + 0.01 rad, so the nearest branch is the generating one), CPU
time (``time.process_time``) and wall time, says whether Numba got imported, and checks that
every answer is a success within 1e-9 of its target. The first call (plan detection, the
scalar module's load) is reported apart; the median and mean are over the calls made before
Numba was imported (kinchain loads its kernels once the NumPy tier has spent 0.25 s of wall
time, sooner on a loaded machine). Run: ``.venv/bin/python bench/ik_cold.py [--calls 300]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from _util import machine_note, print_table  # noqa: E402

CHILD = r"""
import json, sys, time
import numpy as np
from kinchain import models
robot = getattr(models, sys.argv[1])()
n_calls = int(sys.argv[2])
rng = np.random.default_rng(7)
Q = robot.random_q(n_calls + 1, rng=rng)
T = robot.fk(Q)
cpu, wall, qs, success, tier = [], [], [], [], []
for k in range(n_calls + 1):
    Tk, q0 = np.ascontiguousarray(T[k]), Q[k] + 0.01
    c0, w0 = time.process_time(), time.perf_counter()
    res = robot.ik(Tk, q0)
    cpu.append(time.process_time() - c0)
    wall.append(time.perf_counter() - w0)
    qs.append(res.q)
    success.append(bool(res.success))
    tier.append("numba" not in sys.modules)
numba = "numba" in sys.modules          # before the check below (a batched FK may load Numba)
cpu, wall = np.array(cpu), np.array(wall)
tier = np.array(tier)
tier[0] = False                         # the first call is reported apart
err = np.abs(robot.fk(np.array(qs)) - T).max(axis=(-2, -1))
ok = np.count_nonzero(np.array(success) & (err < 1e-9))
print(json.dumps(dict(first_cpu=cpu[0], first_wall=wall[0], cpu=float(np.median(cpu[tier])),
                      cpu_mean=float(np.mean(cpu[tier])), wall=float(np.median(wall[tier])),
                      ok=int(ok), n=n_calls + 1, numba=numba, on_numpy=int(tier.sum()))))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--arms", default="puma560,stanford,ur5,panda,iiwa14")
    args = ap.parse_args()
    rows = []
    for arm in args.arms.split(","):
        out = subprocess.run([sys.executable, "-c", CHILD, arm, str(args.calls)], capture_output=True, text=True,
                             check=True, env=dict(os.environ))
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append([arm, f"{r['first_cpu'] * 1e3:.2f}", f"{r['cpu'] * 1e3:.3f}", f"{r['cpu_mean'] * 1e3:.3f}",
                     f"{r['wall'] * 1e3:.3f}", f"{r['on_numpy']}", f"{r['ok']}/{r['n']}",
                     "yes" if r["numba"] else "no"])
    print_table("robot.ik, one target per call, fresh process, no Numba (NumPy tier)",
                ["arm", "first call CPU ms", "median CPU ms", "mean CPU ms", "median wall ms",
                 "calls timed (before Numba loaded)", "success", "numba imported at the end"], rows)
    print(machine_note())


if __name__ == "__main__":
    main()
