"""Motion planning and collision-free IK on MotionBenchMaker's Panda problems, side by side in one run.

    NUMBA_NUM_THREADS=1 python bench/plan.py [--scenarios box table_pick bookshelf_small] [--problems 100]
                                             [--baseline 5] [--ompl 20] [--ik 2000] [--seed 0]

Planners, all on the same problems (tests/data/mbm/panda, 3 scenarios x 100), one thread:

- kinchain ``plan.motion`` (RRT-Connect in compiled kernels on the sphere model), time limit 1 s;
- OMPL RRT-Connect on kinchain's space: batched motion validator vs. OMPL's per-state
  discrete validator calling kinchain's compiled state check (``--ompl`` problems per scenario;
  OMPL seeded alike for both, so they run the same search and the ratio is the validators' cost);
- OMPL RRT-Connect with a per-state Python checker over Pinocchio + coal (the meshes) as a
  user would write it (``--baseline`` problems per scenario: it is slow).

Every returned path is audited here with the exact geometry: Pinocchio + coal on the URDF's
meshes (a second, independent exact checker) at four times the planner's resolution; a
single colliding state counts the problem as failed. Collision-free IK: FK of collision-free
configurations of each scenario's first scene as targets, one at a time (mean per target) and
batched on every core. Load average beside every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "mbm" / "panda"
SCENARIOS = ("bookshelf_small", "box", "table_pick")


def load() -> float:
    return os.getloadavg()[0]


def problems(scenario: str) -> list[dict]:
    return json.loads((DATA / f"{scenario}.json").read_text())["problems"]


def pose(o) -> np.ndarray:
    from kinchain import se3, so3

    x, y, z, w = o["orientation_xyzw"]
    return se3.from_rt(so3.from_quat([w, x, y, z]), o["position"])


def kinchain_scene(robot, prob, spheres=None):
    from kinchain import collision

    return collision.Scene.from_mbm(robot, prob, srdf=str(DATA / "panda.srdf"), spheres=spheres)


class PinocchioChecker:
    """Exact per-state check over Pinocchio + coal (the URDF's meshes, SRDF pairs removed, obstacles)."""

    def __init__(self, prob):
        import coal
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(DATA / "panda.urdf"))
        gm = pin.buildGeomFromUrdf(self.model, str(DATA / "panda.urdf"), pin.GeometryType.COLLISION,
                                   package_dirs=[str(DATA)])
        gm.addAllCollisionPairs()
        pin.removeCollisionPairs(self.model, gm, str(DATA / "panda.srdf"))
        nrobot = gm.ngeoms
        for o in prob["obstacles"]:
            d = o["dimensions"]
            g = coal.Box(*d) if o["type"] == "box" else coal.Cylinder(d[1], d[0]) if o["type"] == "cylinder" \
                else coal.Sphere(d[0])
            T = pose(o)
            gid = gm.addGeometryObject(pin.GeometryObject(o["id"], 0, 0, pin.SE3(T[:3, :3], T[:3, 3]), g))
            for r in range(nrobot):
                gm.addCollisionPair(pin.CollisionPair(r, gid))
        self.gm, self.data, self.gd = gm, self.model.createData(), pin.GeometryData(gm)

    def free(self, q) -> bool:
        return not self.pin.computeCollisions(self.model, self.data, self.gm, self.gd, np.asarray(q, float), True)

    def audit(self, path: np.ndarray, step: float) -> int:
        """Colliding states along `path` checked at most `step` apart (0 = clean)."""
        bad = 0
        for a, b in zip(path[:-1], path[1:]):
            k = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
            for s in np.linspace(0.0, 1.0, k):
                bad += not self.free(a + s * (b - a))
        return bad


def stats(times_ms: list[float]) -> str:
    if not times_ms:
        return "-"
    t = np.asarray(times_ms)
    return f"{np.median(t):9.3f} {np.mean(t):9.3f} {np.percentile(t, 95):9.3f} {t.max():9.3f}"


def table(title: str, rows: list[tuple]) -> None:
    print(f"\n{title}")
    print(f"{'planner':<44} {'solved':>9} {'median':>9} {'mean':>9} {'p95':>9} {'max':>9}  (ms)  load")
    for name, solved, total, times, ld in rows:
        print(f"{name:<44} {solved:>4}/{total:<4} {stats(times)}  {ld:4.2f}")


CPU: dict = {}  # CPU time of this thread per plan.motion call (search + shortcutting), s


def run_kinchain(robot, scenarios, count, seed, spheres):
    from kinchain import plan

    out = {}
    for sc in scenarios:
        for prob in problems(sc)[:count]:
            scene = kinchain_scene(robot, prob, spheres)
            scene.in_collision(np.zeros(robot.n), exact=True)  # build the exact tier (coal objects) untimed
            c0 = time.thread_time()
            res = plan.motion(scene, prob["start"], prob["goal"], time_limit=1.0, seed=seed)
            CPU[(sc, prob["index"])] = time.thread_time() - c0
            out[(sc, prob["index"])] = (scene, res)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--baseline", type=int, default=5, help="problems per scenario for OMPL + Pinocchio/coal")
    ap.add_argument("--ompl", type=int, default=20, help="problems per scenario for OMPL on kinchain's checks")
    ap.add_argument("--ik", type=int, default=2000, help="IK targets per scenario (batched); 200 one at a time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--spheres", default="fitted", help="sphere model: 'fitted' (default: kinchain's conservative "
                    "fit) or 'mbm' (MotionBenchMaker's panda_spherized.urdf, 59 spheres, what VAMP plans with)")
    args = ap.parse_args(argv)
    from ompl import util as ou

    from kinchain import load_robot, plan

    ou.setLogLevel(ou.LOG_WARN)
    spheres = str(DATA / "panda_spherized.urdf") if args.spheres == "mbm" else None if args.spheres == "fitted" \
        else args.spheres
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the visual meshes are not shipped
        robot = load_robot(str(DATA / "panda.urdf"), package_dirs=[str(DATA)], tip="panda_hand")
    print(f"MotionBenchMaker Panda, sphere model {args.spheres}, scenarios {', '.join(args.scenarios)}; "
          f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}; load average {load():.2f}")

    # warm-up: compile / load every kernel outside the timings
    warm = problems(args.scenarios[0])[0]
    ws = kinchain_scene(robot, warm, spheres)
    plan.motion(ws, warm["start"], warm["goal"], time_limit=60.0)
    plan.ompl_space(ws).solve(warm["start"], warm["goal"], time_limit=5.0)

    # 1. kinchain on every problem
    t_all = time.perf_counter()
    res = run_kinchain(robot, args.scenarios, args.problems, args.seed, spheres)
    wall = time.perf_counter() - t_all
    ld_k = load()
    audits, invalid, per_sc = {}, [], {}
    for (sc, idx), (scene, r) in res.items():
        if not r.success and ("start in collision" in r.message or "goal in collision" in r.message):
            invalid.append((sc, idx, r.message))
            continue
        per_sc.setdefault(sc, []).append(r)
    rows = []
    for sc in args.scenarios:
        rs = per_sc.get(sc, [])
        rows.append((f"kinchain plan.motion  {sc}", sum(r.success for r in rs), len(rs),
                     [1e3 * r.planning_time for r in rs if r.success], ld_k))
    allr = [r for rs in per_sc.values() for r in rs]
    rows.append(("kinchain plan.motion  all", sum(r.success for r in allr), len(allr),
                 [1e3 * r.planning_time for r in allr if r.success], ld_k))
    table(f"Planning time, time limit 1 s, one thread (wall {wall:.1f} s for {len(res)} problems; VAMP published "
          "on a Ryzen 9 7950X: median 0.035, mean 0.076, p95 0.343, max 1.1 ms: the ceiling)", rows)
    cpu = [1e3 * CPU[k] for k, (_, r) in res.items() if r.success]
    print(f"CPU time of the planning thread per solved call (search + shortcutting; what the neighbours on this "
          f"shared machine do not distort): median {np.median(cpu):.3f} ms, mean {np.mean(cpu):.3f}, "
          f"p95 {np.percentile(cpu, 95):.3f}, max {np.max(cpu):.3f}")
    if invalid:
        print(f"not valid for this model (exact start/goal check): {len(invalid)}: "
              + "; ".join(f"{s}#{i}" for s, i, _ in invalid[:10]))
    simp = [1e3 * r.simplify_time for r in allr if r.success]
    li = [r.initial_length for r in allr if r.success]
    ls = [r.length for r in allr if r.success]
    wp = [r.path.shape[0] for r in allr if r.success]
    print(f"\nsimplification: median {np.median(simp):.3f} ms, p95 {np.percentile(simp, 95):.3f} ms; path length "
          f"(rad) initial median {np.median(li):.3f} -> simplified {np.median(ls):.3f} (mean {np.mean(li):.3f} -> "
          f"{np.mean(ls):.3f}); waypoints median {np.median(wp):.0f}; iterations median "
          f"{np.median([r.iterations for r in allr if r.success]):.0f}")

    # audit: independent exact checker at 4x finer resolution
    t_a = time.perf_counter()
    colliding, checked = 0, 0
    for (sc, idx), (scene, r) in res.items():
        if r.success:
            chk = PinocchioChecker(next(p for p in problems(sc) if p["index"] == idx))
            bad = chk.audit(r.path, r.resolution / 4)
            audits[(sc, idx)] = bad
            colliding += bad > 0
            checked += 1
    print(f"audit (Pinocchio + coal meshes, resolution/4): {checked} paths, {colliding} with a colliding state "
          f"({time.perf_counter() - t_a:.1f} s)")

    # 2. OMPL RRT-Connect on kinchain's checks, batched vs per state; 3. the Pinocchio + coal baseline
    rows, sub = [], []
    for sc in args.scenarios:
        sub += [(sc, p) for p in problems(sc)[:max(args.ompl, args.baseline)]]
    k_sub, b_sub, s_sub, p_sub = [], [], [], []
    ns = {"b": 0, "s": 0, "p": 0, "k": 0, "nb": 0, "ns": 0, "np": 0, "nk": 0}
    for i, (sc, prob) in enumerate(sub):
        r = res.get((sc, prob["index"]))
        if r is None or (sc, prob["index"]) in [(s, j) for s, j, _ in invalid]:
            continue
        scene = r[0]
        if i % max(args.ompl, args.baseline) < args.ompl:
            for key, mode, acc in (("b", "batched", b_sub), ("s", "per_state", s_sub)):
                o = plan.ompl_space(scene, motion=mode).solve(prob["start"], prob["goal"], time_limit=1.0,
                                                              simplify=False, seed=args.seed)  # same search
                ns["n" + key] += 1
                if o.success:
                    ns[key] += 1
                    acc.append(1e3 * o.planning_time)
            ns["nk"] += 1
            ns["k"] += r[1].success
            if r[1].success:
                k_sub.append(1e3 * r[1].planning_time)
        if i % max(args.ompl, args.baseline) < args.baseline:
            pc = PinocchioChecker(prob)
            sp = plan._ompl.build(7, *plan._motion.sample_box(robot), _PinChecker(pc), r[1].resolution, "per_state")
            o = sp.solve(prob["start"], prob["goal"], time_limit=10.0, simplify=False, seed=args.seed)
            ns["np"] += 1
            if o.success:
                ns["p"] += 1
                p_sub.append(1e3 * o.planning_time)
    ld = load()
    rows = [("kinchain plan.motion (same problems)", ns["k"], ns["nk"], k_sub, ld),
            ("OMPL RRTConnect + kinchain batched motion", ns["b"], ns["nb"], b_sub, ld),
            ("OMPL RRTConnect + kinchain per-state check", ns["s"], ns["ns"], s_sub, ld),
            ("OMPL RRTConnect + Python Pinocchio+coal (10 s)", ns["p"], ns["np"], p_sub, ld)]
    table(f"OMPL side by side ({args.ompl} problems per scenario for kinchain's checks, {args.baseline} for the "
          "Pinocchio + coal checker; time limit 1 s, 10 s for the baseline)", rows)
    base_k = [1e3 * res[(sc, p["index"])][1].planning_time for sc in args.scenarios
              for p in problems(sc)[:args.baseline] if res[(sc, p["index"])][1].success]
    if p_sub and base_k and args.baseline:
        print(f"speed-up by median vs OMPL + Pinocchio/coal on its {len(p_sub)} problems: "
              f"{np.median(p_sub) / np.median(base_k):.0f}x (kinchain median {np.median(base_k):.3f} ms there)")
    if b_sub and s_sub:
        print(f"OMPL with the batched motion validator vs per-state checker, by median: "
              f"{np.median(s_sub) / np.median(b_sub):.1f}x")

    if args.ik:
        ik_bench(robot, args, spheres)
    return 0


class _PinChecker:
    """`plan._search.Checker`'s Python surface over a `PinocchioChecker` (per-state use in OMPL only)."""

    cf = mf = True

    def __init__(self, pc):
        self.pc = pc

    def state_free(self, q):
        return self.pc.free(q)

    def segment_free(self, q0, q1, step):  # not used with motion="per_state"
        raise NotImplementedError


def ik_bench(robot, args, spheres) -> None:
    from kinchain import plan

    print(f"\nCollision-free IK (plan.ik), targets = FK of exact-free random configurations in each scenario's first "
          f"scene; load {load():.2f}")
    print(f"{'scenario':<18} {'one at a time (wall, CPU of the thread)':>42} {'batched (all cores)':>32}")
    for sc in args.scenarios:
        scene = kinchain_scene(robot, problems(sc)[0], spheres)
        rng = np.random.default_rng(args.seed)
        q = robot.random_q(4 * args.ik, rng=rng)
        q = q[~np.asarray(scene.in_collision(q, exact=True))][:args.ik]
        T = robot.fk(q)
        plan.ik(scene, T[:2])  # warm-up
        n1 = min(200, len(T))
        c0 = time.thread_time()
        t0 = time.perf_counter()
        one = [bool(plan.ik(scene, T[i]).success) for i in range(n1)]
        t1 = time.perf_counter()
        cpu1 = time.thread_time() - c0
        os.environ.pop("NUMBA_NUM_THREADS", None)
        res = plan.ik(scene, T)
        t2 = time.perf_counter()
        ok = np.asarray(res.success)
        ok_exact = ok & ~np.asarray(scene.in_collision(res.q, exact=True)) & np.asarray(robot.within_limits(res.q))
        print(f"{sc:<18} {np.mean(one) * 100:6.2f} % {1e3 * (t1 - t0) / n1:7.3f} ms/target "
              f"(CPU {1e3 * cpu1 / n1:6.3f}) "
              f"{ok_exact.mean() * 100:8.2f} % of {len(T)} {len(T) / (t2 - t1):9.0f} targets/s  load {load():.2f}")


if __name__ == "__main__":
    sys.exit(main())
