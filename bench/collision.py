"""Speed and safety of `kinchain.collision` (issue 18) on the MotionBenchMaker Panda, side by side in one process.

Run: ``.venv/bin/python bench/collision.py [--samples N] [--quick]``. Prints Markdown tables with the load
average. Sections:

- build: a scene of the Panda (meshes, sphere fit, distance tables) with an empty cache directory,
  then again (cached on disk in ``$KINCHAIN_CACHE_DIR``, default ``~/.cache/kinchain/spheres``), each in a
  fresh process (median of 3; the trimesh and coal imports timed apart).
- speed: the sphere check (1 thread, 2 threads: wall rate, and CPU time per configuration from
  ``time.process_time`` so other processes' load does not hide the kernel's cost) and the exact check of
  kinchain, against a per-configuration loop of Pinocchio + coal (``computeCollisions``, stopping at the
  first collision, same meshes, obstacles and pairs) on the three MBM scenes; then ``check_motion`` (the
  planner's ``motion_free``) on 0.59 rad segments at resolution 0.05, per segment and per checked state.
- safety: per scene, N random configurations (default 10^6): the sphere model's verdicts against
  Pinocchio + coal (zero false "free" is the requirement; the reference is run on every configuration
  the spheres call free, and on a 20,000 sample of the others for the false-collision rate), for the
  fitted model and for VAMP's 59 reference spheres (``panda_spherized.urdf``, not covering).
- allowed: `allowed_collisions` with 10^6 samples (``--allowed N``).
- ``--diagnose N``: where the fitted model's false collisions come from (per flagged pair, kinchain's exact
  tier on N configurations per scene). ``--only build,safety`` runs some sections.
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


_BUILD = """
import os, sys, time
sys.path.insert(0, {tests!r})
from _collision_ref import MBM, mbm_problem, mbm_robot
from kinchain import collision
panda = mbm_robot()
t0, c0 = time.perf_counter(), time.process_time()
import coal, trimesh  # noqa: the build's heavy imports, timed on their own
t1, c1 = time.perf_counter(), time.process_time()
scene = collision.Scene.from_mbm(panda, mbm_problem("box"), srdf=MBM / "panda.srdf")
scene._kernel_model()
t2, c2 = time.perf_counter(), time.process_time()
scene = collision.Scene.from_mbm(panda, mbm_problem("box"), srdf=MBM / "panda.srdf")
scene._kernel_model()
t3, c3 = time.perf_counter(), time.process_time()
print(t1 - t0, c1 - c0, t2 - t1, c2 - c1, t3 - t2, c3 - c2)
"""


def build_rows(panda, repeat=3):
    """Median of `repeat` fresh processes: the build with an empty cache directory (cold) and with the
    cache filled (warm); in each, the heavy imports (trimesh, coal) timed apart, and a second build in the
    same process (what a session pays after its first scene)."""
    import statistics
    import subprocess

    tests = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests")
    code = _BUILD.format(tests=tests)
    runs: dict = {"cold": [], "warm": []}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, KINCHAIN_CACHE_DIR=tmp)
        for label in ["cold"] + ["warm"] * repeat:
            for _ in range(1 if label == "warm" else repeat):
                if label == "cold":
                    for f in os.listdir(os.path.join(tmp, "spheres")) if os.path.isdir(os.path.join(tmp, "spheres")) \
                            else ():
                        os.remove(os.path.join(tmp, "spheres", f))
                out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                     check=True).stdout.split()
                runs[label].append([float(x) for x in out])
    rows = []
    for label, what in (("cold (empty cache)", "cold"), ("warm (cached on disk)", "warm")):
        med = [statistics.median(r[i] for r in runs[what]) for i in range(6)]
        rows.append([label, f"{med[2]:.3f}", f"{med[3]:.3f}", f"{med[0]:.3f} / {med[1]:.3f}",
                     f"{med[4]:.3f} / {med[5]:.3f}", load()])
    return rows


def false_hit_rows(panda, scenario, count):
    """Where the sphere tier's false collisions come from: per flagged pair, how often it is flagged in an
    exactly free configuration (kinchain's exact tier on every flagged pair), and how often it is the only
    flagged pair there, as % of the exactly free configurations."""
    import collections

    scene = collision.Scene.from_mbm(panda, mbm_problem(scenario), srdf=SRDF)
    ex = scene._exact()
    Q = panda.random_q(count, rng=np.random.default_rng(7))
    H = scene._sphere_hits(Q)
    rows = np.flatnonzero(H.any(1))
    F = np.asarray(panda.fk_all(Q[rows])).reshape(len(rows), -1, 4, 4)
    falsely, sole = collections.Counter(), collections.Counter()
    colliding = 0
    for i, flagged in enumerate(scene._flagged(H[rows])):
        cache: dict = {}
        if any(ex.pair_collides(F[i], a, b, cache) for a, b in flagged):
            colliding += 1
            continue
        falsely.update(flagged)
        if len(flagged) == 1:
            sole[flagged[0]] += 1
    free = count - colliding
    tabled = {scene.self_pairs[p] for p, r in enumerate(scene._kernel_model()[11]) if r >= 0}
    kind = {p: "table" if p in tabled else "self" if p[1] in scene.links else "obstacle" for p in falsely}
    out = [[scenario, "all (false collisions)", "", f"{100 * (len(rows) - colliding) / free:.2f}", "", load()]]
    for k in ("table", "self", "obstacle"):
        flagged_k = sum(v for p, v in falsely.items() if kind[p] == k)
        sole_k = sum(v for p, v in sole.items() if kind[p] == k)
        out.append([scenario, f"({k} pairs)", k, f"{100 * flagged_k / free:.2f}", f"{100 * sole_k / free:.2f}", ""])
    for p, v in falsely.most_common(8):
        out.append([scenario, f"{p[0]} - {p[1]}", kind[p], f"{100 * v / free:.2f}", f"{100 * sole[p] / free:.2f}", ""])
    return out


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
    ap.add_argument("--allowed", type=int, default=1_000_000, help="allowed_collisions samples")
    ap.add_argument("--diagnose", type=int, default=0, help="configurations per scene for the false-collision "
                    "breakdown by pair (0: skip)")
    ap.add_argument("--only", default="build,speed,safety,allowed", help="comma-separated sections to run")
    ap.add_argument("--quick", action="store_true", help="one scene for safety, 10^5 allowed samples")
    args = ap.parse_args(argv)
    sections = set(args.only.split(","))
    panda = mbm_robot()
    print(f"MBM Panda, {os.cpu_count()} cores, {load()}")
    if "build" in sections:
        print_table("Building the Panda scene (meshes, sphere fit, distance tables), median of 3 fresh processes",
                    ["run", "build s (wall)", "build s (CPU)", "imports trimesh+coal s (wall / CPU)",
                     "2nd build same process s (wall / CPU)", "load"], build_rows(panda))
    if "speed" in sections:
        rows = []
        for scenario in SCENARIOS:
            rows += speed_rows(panda, scenario, args.speed)
        print_table("Collision checks per second (random configurations in the joint limits)",
                    ["scene", "method", "configs/s", "us/config (wall)", "us/config (CPU)", "x Pinocchio loop",
                     "note"], rows)
    if "safety" in sections:
        safety(panda, args)
    if args.diagnose:
        diagnose(panda, args)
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
    scene = collision.Scene(panda, srdf=SRDF)
    print_table("Fitted spheres per link", ["link", "spheres", "coverage", "volume excess", "protrusion (cm)"],
                [[k, v["count"], v["coverage"], v["volume_excess"], 100 * v["protrusion"]]
                 for k, v in scene.spheres.items()]
                + [["total", sum(v["count"] for v in scene.spheres.values()), "", "", ""]])


def diagnose(panda, args):
    rows = []
    for scenario in SCENARIOS:
        rows += false_hit_rows(panda, scenario, args.diagnose)
    print_table(f"Where the false collisions come from ({args.diagnose} configurations per scene; % of the "
                "exactly free ones)", ["scene", "pair", "kind", "flagged while free %", "only flagged pair %",
                                       "load"], rows)


def allowed(args, panda):
    n = 100_000 if args.quick else args.allowed
    t0, c0 = time.perf_counter(), time.process_time()
    ac = collision.allowed_collisions(panda, samples=n, default_q=[0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    counts = {r: sum(1 for v in ac.pairs.values() if v == r) for r in collision.REASONS}
    print_table("allowed_collisions (MBM Panda)", ["samples", "s (wall)", "s (CPU)", "Adjacent", "Default",
                                                    "Always", "Never", "Never bound", "load"],
                [[n, dt, dc, counts["Adjacent"], counts["Default"], counts["Always"], counts["Never"],
                  f"p < {ac.never_bound:.1g}", load()]])


if __name__ == "__main__":
    raise SystemExit(main())
