"""Speed of `robot.ik_all` (all closed-form solutions) against compiled closed-form solvers.

Run: ``.venv/bin/python bench/ik_analytic.py [--quick]``. Prints Markdown tables of
median times (same process, same targets):

1. 6R arms (UR5, Puma 560): kinchain `ik_all` (one call per pose, and one call on 10,000
   poses) against `eaik` (``DhRobot.IK`` / ``IK_batched``, one worker thread) and `ik-geo`
   (``get_ik``, no batch call). Every solution of every library is re-checked with
   kinchain's FK; a solution counts when its residual is at most 1e-9 of the arm's reach
   (eaik and ik-geo also return least-squares candidates for unreachable branches).
2. Franka Panda with q7 given: kinchain `ik_all(T, free=q7)` against `frankik`
   (``ik_full``: every solution of its closed form, and ``ik``: one solution) on the same
   2,000 random in-limit configurations (targets = their FK: the flange pose, which frankik's
   ``ik`` takes),
   with the share of poses where the generating configuration is found within limits.
3. roboticstoolbox-python's ``ikine_a`` (Puma 560), as before.

The anchors (roboticstoolbox-python, eaik, ik-geo, frankik) are bench-only dependencies
(``pip install -e ".[bench]"``); rows of missing ones are left out.

kinchain returns all 8 Puma solutions per call, FK-re-checked; `ikine_a` returns one
configuration ("lun") per call, so the table also shows 8 `ikine_a` calls (one per
configuration letter set) as the like-for-like "all solutions" figure. It also checks that
every `ikine_a` answer is among kinchain's 8 with the same branch label.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import median_time, print_table  # noqa: E402

from kinchain import models, se3  # noqa: E402
from kinchain.ik import analytic  # noqa: E402

CONFIGS = {"lun": "shoulder=left elbow=up wrist=noflip", "luf": "shoulder=left elbow=up wrist=flip",
           "ldn": "shoulder=left elbow=down wrist=noflip", "ldf": "shoulder=left elbow=down wrist=flip",
           "run": "shoulder=right elbow=up wrist=noflip", "ruf": "shoulder=right elbow=up wrist=flip",
           "rdn": "shoulder=right elbow=down wrist=noflip", "rdf": "shoulder=right elbow=down wrist=flip"}


def _rtb_puma():
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import roboticstoolbox as rtb
    except ImportError:
        return None
    return rtb.models.DH.Puma560()


def _check_labels(puma, rtb_puma, q):
    """Every ikine_a configuration answer is kinchain's solution with the same label."""
    shift = se3.transl([0.0, 0.0, rtb_puma.links[0].d])          # rtb's Puma has d1 = 0.67183 (base height)
    agree = total = 0
    for qi in q:
        sol = puma.ik_all(puma.fk(qi))
        for cfg, label in CONFIGS.items():
            ref = np.asarray(rtb_puma.ikine_a(shift @ puma.fk(qi), config=cfg).q, dtype=float)
            got = sol.q[sol.branch.index(label)]
            total += 1
            agree += bool(np.all(np.abs(np.angle(np.exp(1j * (got - ref)))) < 1e-6))
    return agree, total


def _loadavg() -> str:
    try:
        with open("/proc/loadavg") as fh:
            return " ".join(fh.read().split()[:3])
    except OSError:
        return "?"


def per_call_cpu(fn, *, number: int, repeat: int = 9) -> float:
    """Median CPU seconds per call of fn() (time.process_time over `number` calls, `repeat` runs).

    CPU time, not wall time: on a shared, loaded machine a process that is preempted
    loses wall time but not CPU time, so the medians of both libraries stay comparable."""
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        runs.append((time.process_time() - t0) / number)
    return float(np.median(runs))


def _residual(robot, q, T):
    """max(position error / reach, rotation angle) of q (..., n) against T (..., 4, 4), with kinchain's FK."""
    from kinchain.ik.analytic import _rotation_angle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # unfiltered solutions may lie outside the limits
        Tq = robot.fk(np.nan_to_num(q))
    pos = np.linalg.norm(Tq[..., :3, 3] - T[..., :3, 3], axis=-1)
    res = np.maximum(pos / robot.chain.length_scale, _rotation_angle(Tq[..., :3, :3], T[..., :3, :3]))
    return np.where(np.all(np.isfinite(q), axis=-1), res, np.inf)


def _found(robot, sols, q, tol=1e-6):
    """Per pose: is the generating q among the solutions (..., k, n) (revolute joints modulo 2 pi)?"""
    d = np.abs(np.angle(np.exp(1j * (sols - q[:, None, :]))))
    return np.any(np.all(d < tol, axis=-1), axis=-1)


def _eaik(robot):
    try:
        from eaik.IK_DH import DhRobot
    except ImportError:
        return None
    L = robot.links
    return DhRobot(np.array([lk.alpha for lk in L]), np.array([lk.a for lk in L]), np.array([lk.d for lk in L]))


def _ikgeo(robot, kind):
    try:
        import ik_geo
    except ImportError:
        return None, None
    from kinchain.ik._families import _geometry, _plan

    g = _geometry(robot.chain)
    r = g.r.copy()
    if kind == "puma560":   # IK-Geo's spherical wrist wants the three wrist points at the wrist centre
        r[3] = r[4] = r[5] = _plan(robot.chain).data["c"]
    pts = [np.zeros(3)] + list(r) + [g.M[:3, 3]]
    ctor = {"ur5": ik_geo.Robot.three_parallel_two_intersecting, "puma560": ik_geo.Robot.spherical_two_parallel}
    bot = ctor[kind]([list(x) for x in g.w], [list(pts[i + 1] - pts[i]) for i in range(7)])
    return bot, g


def _six_r(name, number, quick):
    """Rows for one 6R arm: kinchain, eaik, ik-geo; timings and solution-set checks."""
    robot = getattr(models, name)()
    rng = np.random.default_rng(1)
    q = robot.random_q(10_000, rng=rng)
    T = robot.fk(q)
    T1 = np.ascontiguousarray(T[0])
    rows, notes = [], []
    # the batch first: 10,000 poses load the compiled kernels (a fresh process solving a few poses
    # stays on NumPy, see kinchain.ik.analytic), so the single-pose timing below is the compiled path
    tb = per_call_cpu(lambda: robot.ik_all(T), number=1, repeat=3 if quick else 7) / len(T)
    t1 = per_call_cpu(lambda: robot.ik_all(T1), number=number)
    sol = robot.ik_all(T[:2000])
    res_k = _residual(robot, sol.q, T[:2000, None])
    rows.append([f"{name}: kinchain ik_all", t1 * 1e6, tb * 1e6, f"{np.mean(sol.count):.2f}",
                 f"{np.mean(_found(robot, sol.q, q[:2000])):.4f}",
                 f"{np.nanmax(np.where(sol.valid, res_k, np.nan)):.1e}"])
    bot = _eaik(robot)
    if bot is not None:
        te = per_call_cpu(lambda: bot.IK(T1), number=number)
        teb = per_call_cpu(lambda: bot.IK_batched(T, num_worker_threads=1), number=1, repeat=3 if quick else 7) / len(T)
        out = [bot.IK(Ti) for Ti in T[:2000]]
        Qe = np.full((2000, 8, 6), np.nan)
        for i, o in enumerate(out):
            Qo = np.asarray(o.Q).reshape(-1, 6)
            Qe[i, :len(Qo)] = np.where(np.asarray(o.is_LS)[:, None], np.nan, Qo)
        res_e = _residual(robot, Qe, T[:2000, None])
        ok_e = res_e <= 1e-9
        rows.append([f"{name}: eaik 1.2 DhRobot.IK", te * 1e6, teb * 1e6, f"{np.mean(ok_e.sum(-1)):.2f}",
                     f"{np.mean(_found(robot, np.where(ok_e[..., None], Qe, np.nan), q[:2000])):.4f}",
                     f"{np.nanmax(np.where(np.isfinite(res_e), res_e, np.nan)):.1e}"])
        same = np.mean(ok_e.sum(-1) == sol.count)
        notes.append(f"{name}: eaik and kinchain give the same number of exact solutions on {same:.4f} of the poses")
    gbot, g = _ikgeo(robot, name)
    if gbot is not None:
        def geo_ik(Ti):
            return gbot.get_ik((Ti[:3, :3] @ g.M[:3, :3].T).T.tolist(), Ti[:3, 3].tolist())
        tg = per_call_cpu(lambda: geo_ik(T1), number=number)
        Qg = np.full((2000, 8, 6), np.nan)
        for i, Ti in enumerate(T[:2000]):
            for k, (qs, ls) in enumerate(geo_ik(Ti)[:8]):
                if not ls:
                    Qg[i, k] = np.asarray(qs) - g.default
        res_g = _residual(robot, Qg, T[:2000, None])
        ok_g = res_g <= 1e-9
        rows.append([f"{name}: ik-geo 1.0 get_ik", tg * 1e6, "-", f"{np.mean(ok_g.sum(-1)):.2f}",
                     f"{np.mean(_found(robot, np.where(ok_g[..., None], Qg, np.nan), q[:2000])):.4f}",
                     f"{np.nanmax(np.where(np.isfinite(res_g), res_g, np.nan)):.1e}"])
    return rows, notes


def _wrist_row(n=2000):
    """UR5 near its wrist singularity: q5 = +-10^u, u uniform in [-7, -2] (2,000 configurations, all else random).

    Returns the share of poses whose generating configuration is among the valid solutions (the same test as
    the tables' "generating q found") and the number of valid solutions per pose."""
    ur5 = models.ur5()
    rng = np.random.default_rng(5)
    q = ur5.random_q(n, rng=rng)
    q[:, 4] = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-7.0, -2.0, n)
    sol = ur5.ik_all(ur5.fk(q))
    return float(np.mean(_found(ur5, sol.q, q))), float(np.mean(sol.count))


def _panda(number, quick):
    """kinchain ik_all(T, free=q7) against frankik on the same poses and EE frame."""
    try:
        import frankik
    except ImportError:
        frankik = None
    panda = models.panda()   # frankik's ik takes the flange pose (its fk adds a hand offset; not used here)
    rng = np.random.default_rng(2)
    N = 2000
    q = panda.random_q(N, rng=rng)
    T = panda.fk(q)
    T1, f1 = np.ascontiguousarray(T[0]), float(q[0, 6])
    analytic.ik_all(panda.chain, T1, qlim=panda.qlim, free=f1, backend="numba")   # load the kernels (as above)
    tb = per_call_cpu(lambda: panda.ik_all(T, free=q[:, 6]), number=1, repeat=3 if quick else 7) / N
    t1 = per_call_cpu(lambda: panda.ik_all(T1, free=f1), number=number)
    sol = panda.ik_all(T, free=q[:, 6])
    res = _residual(panda, sol.q, T[:, None])
    inlim = np.where(sol.within_limits[..., None], sol.q, np.nan)
    rows = [["panda q7 given: kinchain ik_all(T, free=q7), every solution", t1 * 1e6, tb * 1e6,
             f"{np.mean(sol.within_limits.sum(-1)):.2f}", f"{np.mean(_found(panda, inlim, q)):.4f}",
             f"{np.nanmax(np.where(sol.valid, res, np.nan)):.1e}", int(np.sum(sol.within_limits.sum(-1) == 0))]]
    if frankik is not None:
        tf = per_call_cpu(lambda: frankik.ik_full(T1, q7=f1), number=number)
        tf1 = per_call_cpu(lambda: frankik.ik(T1, q7=f1), number=number)
        Qf = np.stack([np.asarray(frankik.ik_full(Ti, q7=float(qi[6]))) for Ti, qi in zip(T, q)])
        res_f = _residual(panda, Qf, T[:, None])
        finite = np.all(np.isfinite(Qf), axis=-1)
        rows.append(["panda q7 given: frankik 1.0 ik_full (up to 4)", tf * 1e6, "-", f"{np.mean(finite.sum(-1)):.2f}",
                     f"{np.mean(_found(panda, Qf, q)):.4f}", f"{np.nanmax(np.where(finite, res_f, np.nan)):.1e}",
                     int(np.sum(finite.sum(-1) == 0))])
        rows.append(["panda q7 given: frankik 1.0 ik (one solution)", tf1 * 1e6, "-", "-", "-", "-", "-"])
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args(argv)
    number = 500 if args.quick else 5000
    load = _loadavg()
    rows, notes = [], []
    for name in ("ur5", "puma560"):
        r, nt = _six_r(name, number, args.quick)
        rows += r
        notes += nt
    print_table("6R closed forms, all solutions per pose (FK re-checked by kinchain; exact = residual <= 1e-9 "
                "of the reach)", ["what", "1 pose, median CPU us", "batch of 10,000, CPU us per pose",
                                   "exact solutions per pose", "generating q found", "max residual"], rows)
    for nt in notes:
        print(f"- {nt}")
    found, count = _wrist_row()
    print(f"- ur5 near-singular wrist (|q5| = 10^u, u in [-7, -2], 2,000 poses): generating q found {found:.4f}, "
          f"{count:.2f} valid solutions per pose")
    print_table("Franka Panda with q7 given (flange pose; 2,000 random in-limit configurations)",
                ["what", "1 pose, median CPU us", "batch, CPU us per pose", "in-limit solutions per pose",
                 "generating q found (in limits)", "max residual", "poses with none"], _panda(number, args.quick))
    print(f"\nload average before: {load}; after: {_loadavg()}")
    number = 20 if args.quick else 200
    rng = np.random.default_rng(0)
    puma = models.puma560()
    lo, hi = puma.qlim[:, 0], puma.qlim[:, 1]
    q = rng.uniform(lo, hi, size=(10_000, 6))
    T = puma.fk(q)
    T1 = T[0]
    rows = []
    t_single = median_time(lambda: puma.ik_all(T1), number=number)
    t_batch = median_time(lambda: puma.ik_all(T), repeat=3 if args.quick else 5)
    rtb_puma = _rtb_puma()
    t_rtb = t_rtb8 = None
    if rtb_puma is not None:
        T1_rtb = se3.transl([0.0, 0.0, rtb_puma.links[0].d]) @ T1
        t_rtb = median_time(lambda: rtb_puma.ikine_a(T1_rtb, config="lun"), number=max(number // 4, 5))
        t_rtb8 = median_time(lambda: [rtb_puma.ikine_a(T1_rtb, config=c) for c in CONFIGS],
                             number=max(number // 20, 3))
    ur5 = models.ur5()
    Tu = ur5.fk(rng.uniform(-np.pi, np.pi, size=(10_000, 6)))
    t_ur1 = median_time(lambda: ur5.ik_all(Tu[0]), number=number)
    t_urb = median_time(lambda: ur5.ik_all(Tu), repeat=3 if args.quick else 5)

    def ratio(t_ref, t):
        return f"{t_ref / t:.1f}x" if t_ref is not None else "-"

    rows.append(["puma560 ik_all, 1 pose (8 solutions)", t_single * 1e6, ratio(t_rtb, t_single)])
    rows.append(["puma560 ik_all, 10,000 poses, per pose", t_batch / len(T) * 1e6, ratio(t_rtb, t_batch / len(T))])
    rows.append(["ur5 ik_all, 1 pose (8 solutions)", t_ur1 * 1e6, "-"])
    rows.append(["ur5 ik_all, 10,000 poses, per pose", t_urb / len(Tu) * 1e6, "-"])
    if t_rtb is not None:
        rows.append(["rtb Puma560.ikine_a, 1 pose, config 'lun' (1 solution)", t_rtb * 1e6, "1.0x"])
        rows.append(["rtb Puma560.ikine_a, 8 calls (all 8 configs)", t_rtb8 * 1e6, ratio(t_rtb, t_rtb8)])
    print_table("ik_all (closed form, all solutions, FK-rechecked) vs roboticstoolbox-python ikine_a",
                ["what", "median us", "rtb ikine_a (1 call) / this"], rows)
    sol = puma.ik_all(T)
    print(f"\npuma560, 10,000 random in-limit poses: {np.mean(sol.count == 8):.4f} have 8 valid solutions; "
          f"max residual {np.nanmax(sol.residual[sol.valid]):.2e}")
    if rtb_puma is not None:
        agree, total = _check_labels(puma, rtb_puma, q[:20])
        print(f"branch labels vs ikine_a configuration letters: {agree}/{total} agree")
    print(f"({os.cpu_count()} cores, {sys.version.split()[0]}, numpy {np.__version__})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
