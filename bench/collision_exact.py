"""The exact collision tier of `kinchain.collision` (issue 18.8) on the MBM Panda, against Pinocchio + coal.

Run: ``.venv/bin/python bench/collision_exact.py [--count N]``. One batch of N random configurations
(default 5,000) per scene ("box", "table_pick"): ``scene.in_collision(Q, exact=True)`` (spheres, then
coal on what they flag) and a per-configuration loop of Pinocchio + coal (``computeCollisions``,
stopping at the first collision, same meshes, obstacles and pairs), best of 3 for the wall and the CPU
time (``time.process_time``: on a shared machine the CPU time says more than the wall time), the
verdicts compared. Kept apart from ``bench/collision.py`` (whose sections other work edits); its
``exact_rows`` can join that file's sections as they are.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _collision_ref import MBM, PinocchioScene, mbm_problem, mbm_robot, scene_pairs  # noqa: E402
from _util import print_table  # noqa: E402

from kinchain import collision  # noqa: E402

SRDF = MBM / "panda.srdf"


def load() -> str:
    return "load average " + " ".join(open("/proc/loadavg").read().split()[:3])


def exact_rows(panda, scenario, count, repeats=3):
    """The exact tier (``in_collision(q, exact=True)``) against a per-configuration Pinocchio + coal loop:
    one batch of `count` random configurations, best of `repeats` for wall and CPU time each."""
    scene = collision.Scene.from_mbm(panda, mbm_problem(scenario), srdf=SRDF)
    ref = PinocchioScene(mbm_problem(scenario), scene_pairs(scene))
    Q = panda.random_q(count, rng=np.random.default_rng(0))

    def timed(fn):
        fn(Q[:200])                                          # warm-up: JIT load, coal objects
        wall = cpu = np.inf
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            out = fn(Q)
            wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
        return np.asarray(out, dtype=bool), wall / count * 1e6, cpu / count * 1e6

    mine, kw, kc = timed(lambda X: scene.in_collision(X, exact=True))
    theirs, pw, pc = timed(ref.many)
    note = (f"spheres flag {scene.in_collision(Q).mean():.0%}, collide {theirs.mean():.0%}, "
            f"verdicts differ {int((mine != theirs).sum())}/{count}")
    return [[scenario, "kinchain exact (spheres + coal)", kw, kc, pw / kw, pc / kc, note, load()],
            [scenario, "Pinocchio + coal loop", pw, pc, 1.0, 1.0, "", load()]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=5000, help="configurations in the batch")
    args = ap.parse_args(argv)
    panda = mbm_robot()
    print(f"MBM Panda, {os.cpu_count()} cores, {load()}")
    rows = [r for scenario in ("box", "table_pick") for r in exact_rows(panda, scenario, args.count)]
    print_table("Exact tier: one batch of random configurations (best of 3)",
                ["scene", "method", "us/config (wall)", "us/config (CPU)", "x Pinocchio (wall)", "x Pinocchio (CPU)",
                 "note", "load"], rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
