"""Speed and safety of `kinchain.collision` (issue 18) on the MotionBenchMaker Panda, side by side in one process.

Run: ``.venv/bin/python bench/collision.py [--samples N] [--quick]``. Prints Markdown tables with the load
average. Sections:

- build: a scene of the Panda (meshes, sphere fit, distance tables) with an empty cache directory,
  then again (cached on disk in ``$KINCHAIN_CACHE_DIR``, default ``~/.cache/kinchain/spheres``).
- speed: the sphere check (1 thread, 2 threads: wall rate, and CPU time per configuration from
  ``time.process_time`` so other processes' load does not hide the kernel's cost) and the exact check of
  kinchain, against a per-configuration loop of Pinocchio + coal (``computeCollisions``, stopping at the
  first collision, same meshes, obstacles and pairs) on the three MBM scenes; then ``check_motion`` (the
  planner's ``motion_free``) on 0.59 rad segments at resolution 0.05, per segment and per checked state.
- safety: per scene, N random configurations (default 10^6): the sphere model's verdicts against
  Pinocchio + coal (zero false "free" is the requirement; the reference is run on every configuration
  the spheres call free, and on a 20,000 sample of the others for the false-collision rate), for the
  fitted model and for VAMP's 59 reference spheres (``panda_spherized.urdf``, not covering).
- allowed: `allowed_collisions` with 10^6 samples.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _collision_ref import MBM, SCENARIOS, PinocchioScene, mbm_problem, mbm_robot, scene_pairs  # noqa: E402
from _util import print_table  # noqa: E402

from kinchain import collision  # noqa: E402

SRDF = MBM / "panda.srdf"


def load() -> str:
    return "load average " + " ".join(open("/proc/loadavg").read().split()[:3])


def build_rows(panda):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get("KINCHAIN_CACHE_DIR")
        os.environ["KINCHAIN_CACHE_DIR"] = tmp
        try:
            for label in ("cold (empty cache)", "warm (cached)"):
                t0 = time.perf_counter()
                scene = collision.Scene.from_mbm(panda, mbm_problem("box"), srdf=SRDF)
                scene._kernel_model()
                rows.append([label, time.perf_counter() - t0, load()])
        finally:
            if old is None:
                del os.environ["KINCHAIN_CACHE_DIR"]
            else:
                os.environ["KINCHAIN_CACHE_DIR"] = old
    return rows


def rate(fn, count, cpu=False):
    """Calls per second (wall); with `cpu`, also the CPU microseconds per call (all threads)."""
    fn(min(count, 2000))                     # warm-up (JIT load)
    c0, t0 = time.process_time(), time.perf_counter()
    fn(count)
    wall = count / (time.perf_counter() - t0)
    return (wall, (time.process_time() - c0) / count * 1e6) if cpu else wall


def checked_states(scene, A, B, step):
    """States `check_motion` checks per segment: both ends, then bisection order up to the first collision."""
    total = 0
    for a, b in zip(A, B):
        pieces = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        order, stride = [0, pieces], 1
        while stride * 2 < pieces:
            stride *= 2
        while stride >= 1:
            order += list(range(stride, pieces, 2 * stride))
            stride //= 2
        hit = scene.in_collision(a + (np.array(order) / pieces)[:, None] * (b - a))
        total += int(np.argmax(hit)) + 1 if hit.any() else len(order)
    return total


def speed_rows(panda, scenario, count):
    scene = collision.Scene.from_mbm(panda, mbm_problem(scenario), srdf=SRDF)
    ref = PinocchioScene(mbm_problem(scenario), scene_pairs(scene))
    Q = panda.random_q(count, rng=np.random.default_rng(0))
    rows = []
    os.environ["NUMBA_NUM_THREADS"] = "1"
    one, one_cpu = rate(lambda k: scene.in_collision(Q[:k]), count, cpu=True)
    M = max(count // 50, 200)
    A = Q[:M]
    D = Q[M:2 * M] - A
    B = A + 0.59 * D / np.linalg.norm(D, axis=1, keepdims=True)      # 12 pieces of <= 0.05 rad each
    mot, mot_cpu = rate(lambda k: scene.check_motion(A[:k], B[:k], resolution=0.05), M, cpu=True)
    states = checked_states(scene, A[:1000], B[:1000], 0.05) / min(M, 1000)
    os.environ["NUMBA_NUM_THREADS"] = "2"
    two, two_cpu = rate(lambda k: scene.in_collision(Q[:k]), count, cpu=True)
    del os.environ["NUMBA_NUM_THREADS"]
    m = min(count, 5000)
    pin = rate(lambda k: ref.many(Q[:k]), m)
    exact = rate(lambda k: scene.in_collision(Q[:k], exact=True), m)
    frac = float(scene.in_collision(Q).mean())
    rows.append([scenario, "kinchain spheres, 1 thread", one, 1e6 / one, one_cpu, one / pin, load()])
    rows.append([scenario, "kinchain spheres, 2 threads", two, 1e6 / two, two_cpu, two / pin, load()])
    rows.append([scenario, "kinchain exact (spheres + coal)", exact, 1e6 / exact, "", exact / pin, load()])
    rows.append([scenario, "Pinocchio + coal loop", pin, 1e6 / pin, "", 1.0, f"spheres flag {frac:.0%}"])
    rows.append([scenario, f"check_motion 1 thread, per state ({states:.2f} states/segment)", mot * states,
                 1e6 / (mot * states), mot_cpu / states, "", load()])
    return rows


def safety_rows(panda, scenario, count, spheres=None, label="fitted"):
    scene = collision.Scene.from_mbm(panda, mbm_problem(scenario), srdf=SRDF, spheres=spheres,
                                     tables=spheres is None)
    ref = PinocchioScene(mbm_problem(scenario), scene_pairs(scene))
    rng = np.random.default_rng(1)
    false_free = free = checked = coll_sample = false_coll = 0
    t0 = time.perf_counter()
    for start in range(0, count, 100_000):
        Q = panda.random_q(min(100_000, count - start), rng=rng)
        s = scene.in_collision(Q)
        F = Q[~s]
        free += len(F)
        false_free += int(ref.many(F).sum())
        C = Q[s][: max(0, 20_000 * len(Q) // count)]
        coll_sample += len(C)
        false_coll += int((~ref.many(C)).sum())
        checked += len(Q)
    exact_free_est = free + (checked - free) * (false_coll / max(coll_sample, 1))
    return [scenario, label, checked, free, false_free, f"{false_coll}/{coll_sample}",
            (checked - free) * (false_coll / max(coll_sample, 1)) / max(exact_free_est, 1) * 100,
            time.perf_counter() - t0, load()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--speed", type=int, default=200_000)
    ap.add_argument("--quick", action="store_true", help="one scene for safety, 10^5 allowed samples")
    ap.add_argument("--only", default="build,speed,safety,allowed", help="comma-separated sections to run")
    args = ap.parse_args(argv)
    sections = set(args.only.split(","))
    panda = mbm_robot()
    print(f"MBM Panda, {os.cpu_count()} cores, {load()}")
    if "build" in sections:
        print_table("Building the Panda scene (meshes, sphere fit, distance tables)", ["run", "s", "load"],
                    build_rows(panda))
    if "speed" in sections:
        rows = []
        for scenario in SCENARIOS:
            rows += speed_rows(panda, scenario, args.speed)
        print_table("Collision checks per second (random configurations in the joint limits)",
                    ["scene", "method", "configs/s", "us/config (wall)", "us/config (CPU)", "x Pinocchio loop",
                     "note"], rows)
    if "safety" in sections:
        safety(panda, args)
    if "allowed" in sections:
        allowed(args, panda)
    return 0


def safety(panda, args):
    rows = []
    for scenario in SCENARIOS[:1] if args.quick else SCENARIOS:
        rows.append(safety_rows(panda, scenario, args.samples))
        rows.append(safety_rows(panda, scenario, max(args.samples // 10, 10_000), spheres=MBM / "panda_spherized.urdf",
                                label="VAMP's 59 spheres"))
    print_table("Sphere model vs Pinocchio + coal (false free must be 0)",
                ["scene", "spheres", "configs", "sphere-free", "false free", "false coll. (sample)",
                 "false coll. % of exact-free", "s", "load"], rows)


def allowed(args, panda):
    n = 100_000 if args.quick else 1_000_000
    t0 = time.perf_counter()
    ac = collision.allowed_collisions(panda, samples=n, default_q=[0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    dt = time.perf_counter() - t0
    counts = {r: sum(1 for v in ac.pairs.values() if v == r) for r in collision.REASONS}
    print_table("allowed_collisions (MBM Panda)", ["samples", "s", "Adjacent", "Default", "Always", "Never",
                                                    "Never bound", "load"],
                [[n, dt, counts["Adjacent"], counts["Default"], counts["Always"], counts["Never"],
                  f"p < {ac.never_bound:.1g}", load()]])


if __name__ == "__main__":
    raise SystemExit(main())
