"""Motion planning and collision-free IK on MotionBenchMaker's Panda problems, side by side in one run.

    NUMBA_NUM_THREADS=1 python bench/plan.py [--scenarios box table_pick bookshelf_small] [--problems 100]
                                             [--baseline 5] [--ompl 20] [--ik 2000] [--seed 0]

Planners, all on the same problems (tests/data/mbm/panda, 3 scenarios x 100), one thread:

- kinchain ``plan.motion`` (RRT-Connect in compiled kernels on the sphere model), time limit 1 s;
- OMPL RRT-Connect on kinchain's space: batched motion validator vs. OMPL's per-state
  discrete validator calling kinchain's compiled state check (``--ompl`` problems per scenario,
  planned by ``plan.motion`` here too when ``--problems`` is smaller; OMPL seeded alike for both,
  so they run the same search and the ratio is the validators' cost; wall and CPU time), and the
  batched runs' CPU time split by replaying their search (``--no-ompl-split`` skips it);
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
    ap.add_argument("--no-ompl-split", dest="ompl_split", action="store_false",
                    help="skip the time split of the batched OMPL runs (OMPL itself vs the compiled checks)")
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
    ompl_bench(robot, args, res, invalid, spheres)

    if args.ik:
        ik_bench(robot, args, spheres)
    return 0


def ompl_bench(robot, args, res, invalid, spheres) -> None:
    """OMPL RRT-Connect on kinchain's checks (batched vs per state, same seed: same search), the baseline.

    Problems beyond those of section 1 (``--problems`` smaller than ``--ompl``) are planned here by
    ``plan.motion`` as in section 1, so every row is on the same problems. Besides the planning time
    (wall), the CPU time of the thread per solve: the ratio on the problems both validators solved.
    """
    from kinchain import plan

    k_sub, b_sub, s_sub, p_sub, pairs, splits = [], [], [], [], [], []
    if args.ompl_split:  # its compiled batch entries loaded outside the timings
        warm = problems(args.scenarios[0])[0]
        ompl_split(kinchain_scene(robot, warm, spheres), warm, args.seed)
    ns = {"b": 0, "s": 0, "p": 0, "k": 0, "nb": 0, "ns": 0, "np": 0, "nk": 0}
    bad = {(s, j) for s, j, _ in invalid}
    extra: set = set()  # planned here by plan.motion (not in section 1)
    audit = [0, 0]  # paths planned here (plan.motion beyond section 1, both OMPL runs) audited, with a colliding state
    for sc in args.scenarios:
        for j, prob in enumerate(problems(sc)[:max(args.ompl, args.baseline)]):
            key = (sc, prob["index"])
            if key not in res and j < args.ompl:
                scene = kinchain_scene(robot, prob, spheres)
                if scene.in_collision(np.array([prob["start"], prob["goal"]]), exact=True).any():
                    bad.add(key)
                    continue
                scene.in_collision(np.zeros(robot.n), exact=True)  # the exact tier built untimed, as in section 1
                c0 = time.thread_time()
                res[key] = (scene, plan.motion(scene, prob["start"], prob["goal"], time_limit=1.0, seed=args.seed))
                CPU[key] = time.thread_time() - c0
                extra.add(key)
            if key in bad or key not in res:
                continue
            scene, r = res[key]
            if j < args.ompl:
                got, paths = {}, [r.path] if key in extra and r.success else []
                for k, mode, acc in (("b", "batched", b_sub), ("s", "per_state", s_sub)):
                    c0 = time.thread_time()
                    o = plan.ompl_space(scene, motion=mode).solve(prob["start"], prob["goal"], time_limit=1.0,
                                                                  simplify=False, seed=args.seed)  # same search
                    cpu = time.thread_time() - c0
                    ns["n" + k] += 1
                    if o.success:
                        ns[k] += 1
                        acc.append(1e3 * o.planning_time)
                        got[k] = (o.planning_time, cpu)
                        paths.append(o.path)
                if paths:
                    chk = PinocchioChecker(prob)
                    for path in paths:
                        audit[0] += 1
                        audit[1] += chk.audit(path, r.resolution / 4) > 0
                if len(got) == 2:
                    pairs.append((got["b"], got["s"]))
                    if args.ompl_split:
                        splits.append(ompl_split(scene, prob, args.seed) + (got["s"][1],))
                ns["nk"] += 1
                ns["k"] += r.success
                if r.success:
                    k_sub.append(1e3 * r.planning_time)
            if j < args.baseline:
                pc = PinocchioChecker(prob)
                sp = plan._ompl.build(7, *plan._motion.sample_box(robot), _PinChecker(pc), r.resolution, "per_state")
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
              for p in problems(sc)[:args.baseline] if (sc, p["index"]) in res and res[(sc, p["index"])][1].success]
    if p_sub and base_k and args.baseline:
        print(f"speed-up by median vs OMPL + Pinocchio/coal on its {len(p_sub)} problems: "
              f"{np.median(p_sub) / np.median(base_k):.0f}x (kinchain median {np.median(base_k):.3f} ms there)")
    print(f"audit (Pinocchio + coal meshes, resolution/4) of the {audit[0]} paths planned in this section "
          f"(OMPL's, and plan.motion's beyond section 1): {audit[1]} with a colliding state")
    if pairs:
        P = 1e3 * np.array(pairs)  # (k, 2 validators, wall / CPU)
        print(f"OMPL with the batched motion validator vs per-state checker on the {len(P)} problems both solved, "
              f"by median: planning time {np.median(P[:, 1, 0]) / np.median(P[:, 0, 0]):.1f}x "
              f"({np.median(P[:, 0, 0]):.3f} vs {np.median(P[:, 1, 0]):.3f} ms), CPU time of the thread "
              f"{np.median(P[:, 1, 1]) / np.median(P[:, 0, 1]):.1f}x ({np.median(P[:, 0, 1]):.3f} vs "
              f"{np.median(P[:, 1, 1]):.3f} ms); per problem (CPU) median {np.median(P[:, 1, 1] / P[:, 0, 1]):.1f}x")
    if splits:
        split_report(splits)


def ompl_split(scene, prob, seed) -> tuple:
    """Where a batched OMPL solve's CPU time goes, from the same search replayed.

    A recording solve notes every validity and motion query (inputs, answers); the same search is
    then run through the adapter with checks that return the recorded answers (OMPL itself, its
    Python callbacks and the state reading: no collision check); the recorded queries go one call
    each from Python to the compiled checks (dispatch included) and in one compiled call per kind
    (``free_batch``, ``motion_batch``: the sphere work alone). Every space here gets its validators
    set again after its set-up (which the recording needs: OMPL then draws one more generator), so
    all runs search alike. Returns CPU seconds (whole solve, replay, calls, compiled) and the number
    of queries, or NaNs when a run did not repeat the search.
    """
    from ompl import base as ob

    from kinchain import plan
    from kinchain.collision import _kernels as ck
    from kinchain.plan import _loader

    def reset(sp, valid, motion):
        sp.si.setStateValidityChecker(valid)
        sp.si.setMotionValidator(motion)
        return sp

    def timed(sp):
        c0 = time.thread_time()
        o = sp.solve(prob["start"], prob["goal"], time_limit=10.0, simplify=False, seed=seed)
        return time.thread_time() - c0, o.raw_path

    sp = plan.ompl_space(scene, motion="batched")
    t_whole, path = timed(reset(sp, sp._keep[0], sp.si.getMotionValidator()))
    sp = plan.ompl_space(scene, motion="batched")
    chk, mv = sp._keep[0], sp.si.getMotionValidator()
    V, M, av, am = [], [], [], []

    def rec_valid(s):
        V.append([s[i] for i in range(7)])
        av.append(chk(s))
        return av[-1]

    class Rec(ob.MotionValidator):
        def checkMotion(self, s1, s2, *last):
            M.append(([s1[i] for i in range(7)], [s2[i] for i in range(7)]))
            am.append(mv.checkMotion(s1, s2))
            return am[-1]

    rec = Rec(sp.si)
    _, first = timed(reset(sp, rec_valid, rec))
    iv, im, over = iter(av), iter(am), []

    def answer(it):
        x = next(it, None)
        if x is None:  # a query the recording has not seen: the search did not repeat
            over.append(1)
        return bool(x)

    replay = _Replay(lambda q: answer(iv), lambda a, b, step: answer(im))
    rp = plan._ompl.build(7, *plan._motion.sample_box(scene.robot), replay, sp.resolution, "batched")
    t_replay, again = timed(reset(rp, rp._keep[0], rp.si.getMotionValidator()))
    if over or next(iv, None) is not None or next(im, None) is not None or \
            not (np.array_equal(first, again) and np.array_equal(first, path)):
        return (np.nan,) * 5
    model, k = scene._kernel_model(), _loader.kernels()
    QV = np.array(V, dtype=np.float64).reshape(-1, 7)
    QA = np.array([a for a, _ in M], dtype=np.float64).reshape(-1, 7)
    QB = np.array([b for _, b in M], dtype=np.float64).reshape(-1, 7)
    c0 = time.thread_time()
    for q in QV:
        k.state_ok(model, q)
    for a, b in zip(QA, QB):
        k.segment_ok(model, a, b, sp.resolution)
    t_calls = time.thread_time() - c0
    ov, om = np.zeros(len(QV), dtype=np.bool_), np.zeros(len(QA), dtype=np.bool_)
    c0 = time.thread_time()
    ck.free_batch(model, QV, ov)
    ck.motion_batch(model, QA, QB, sp.resolution, om)
    t_comp = time.thread_time() - c0
    return t_whole, t_replay, t_calls, t_comp, len(QV) + len(QA)


class _Replay:
    """A `Checker` surface that answers from a recording (`ompl_split`)."""

    cf = mf = True

    def __init__(self, state_free, segment_free):
        self.state_free, self.segment_free = state_free, segment_free


def split_report(splits) -> None:
    S = np.array([x for x in splits if np.isfinite(x[0])])  # whole, replay, calls, compiled (s), queries, per state
    if not len(S):
        return
    S[:, [0, 1, 2, 3, 5]] *= 1e3
    med = np.median(S, axis=0)
    print(f"batched runs' CPU time split ({len(S)} problems, medians, ms): whole solve {med[0]:.3f}; the same search "
          f"with recorded answers (OMPL + the adapter's callbacks, no check) {med[1]:.3f}; its {med[4]:.0f} queries "
          f"one Python call each to the compiled checks {med[2]:.3f}, in one compiled call {med[3]:.3f} (the sphere "
          f"work alone). Per-state run {med[5]:.3f}: per-state / batched {np.median(S[:, 5] / S[:, 0]):.1f}x by "
          f"problem; if the batched run cost only OMPL + the compiled work: "
          f"{np.median(S[:, 5] / (S[:, 1] + S[:, 3])):.1f}x")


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
