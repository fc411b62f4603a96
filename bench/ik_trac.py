"""TRAC-IK's own benchmark protocol, kinchain's numerical `ik` and pytracik side by side on the same targets.

Protocol (TRAC-IK's README): random in-limit joint configurations, targets = their FK, every
solve starts at the midpoint of the joint limits, success = error below 1e-5 on each
position axis (m) and below 1e-5 rad in rotation (here: the angle of R(q)^T R_target, which is
stricter than a per-component check), q within the limits, single targets solved in a loop,
time per solve including failures (wall clock per call; "mean CPU ms" is the process CPU time
over the loop divided by the targets, less disturbed by a loaded machine), 5 ms budget (pytracik: its timeout;
kinchain has no clock,
its budget is iterations, and the worst time is printed so a reader sees whether it stayed
inside 5 ms). Both solvers' answers are checked with the same kinchain FK, which is first
checked against pytracik's KDL FK on every arm.

Arms, all from the URDF files in tests/data/urdf: UR5 (base_link -> tool0), Franka Panda
(panda_link0 -> panda_link8), KUKA LBR iiwa (lbr_iiwa_link_0 -> lbr_iiwa_link_7), UFactory
xArm7 (link_base -> link7). TRAC-IK's published figures (other hardware, its README) are
printed beside them, labelled as published.

kinchain is timed with ``method="auto"`` (the default: the closed form first on the arms that have one,
UR5, Panda with q7 free, iiwa with q3 free; the xArm7 has none) and ``method="numerical"``.

Run: ``.venv/bin/python bench/ik_trac.py [--n 10000] [--arms ur5,panda] [--methods auto,numerical] [--no-tracik]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import machine_note, print_table  # noqa: E402

from kinchain import load_robot  # noqa: E402

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "urdf")
ARMS = {  # name: (file, base link, tip link, TRAC-IK published (success %, mean ms) or None)
    "ur5": ("ur5_robot.urdf", "base_link", "tool0", (99.17, 0.37)),
    "panda": ("panda.urdf", "panda_link0", "panda_link8", (99.88, 0.37)),
    "iiwa": ("kuka_iiwa.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7", (99.92, 0.28)),
    "xarm7": ("xarm7.urdf", "link_base", "link7", None),
}
TOL = 1e-5
BUDGET = 0.005


def success(robot, Q, T):
    """Protocol check per target: |dp_i| < 1e-5 on every axis, rotation angle < 1e-5 rad, within limits."""
    Q = np.asarray(Q, dtype=float)
    finite = np.all(np.isfinite(Q), axis=-1)
    Qs = np.where(finite[:, None], Q, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Tq = robot.fk(Qs)
    dp = np.abs(Tq[:, :3, 3] - T[:, :3, 3]).max(axis=-1)
    M = np.swapaxes(Tq[:, :3, :3], -1, -2) @ T[:, :3, :3]
    v = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], -1)
    ang = np.arctan2(np.linalg.norm(v, axis=-1) / 2, (np.trace(M, axis1=-2, axis2=-1) - 1) / 2)
    return finite & (dp < TOL) & (ang < TOL) & robot.within_limits(Qs)


def summary(name, t, ok, cpu):
    t = np.asarray(t) * 1e3
    return [name, len(t), f"{100 * ok.mean():.2f}%", int((~ok).sum()), float(t.mean()), cpu * 1e3 / len(t),
            float(np.median(t)), float(np.percentile(t, 99)), float(t.max())]


def run_kinchain(robot, T, mid, method):
    # load the compiled kernels outside the timing: the numerical ones first ("auto" loads them only when a
    # target first needs its fallback, which would land inside the loop), then with Numba imported the
    # closed-form ones
    robot.ik(T[0], q0=mid, method="numerical")
    robot.ik(T[0], q0=mid, method=method)
    robot.ik(T[:2], q0=mid, method=method)
    times, Q = np.empty(len(T)), np.empty((len(T), robot.n))
    ik = robot.ik
    c0 = time.process_time()
    for k, Tk in enumerate(T):
        t0 = time.perf_counter()
        Q[k] = ik(Tk, q0=mid, rng=k, method=method).q
        times[k] = time.perf_counter() - t0
    return times, Q, time.process_time() - c0


def tail_rows(name, robot, T, mid, t):
    """7-joint arms: which stage of robot.ik answered each target (the fixed joint at q0's value, the sweep
    of its coarse values, of its fine values, the numerical solver) and what each stage's targets cost in the
    timed loop."""
    from kinchain import ik

    j = ik.default_free_joint(robot.chain)
    if j is None:
        return []
    from kinchain.ik import _sweep
    from kinchain.ik._families import _plan

    first = robot.ik_all(T, free=mid[j]).within_limits.any(axis=-1)
    coarse = robot.ik_all(T[:, None], free=_sweep._sweep_grid(_plan(robot.chain), robot.qlim, j))
    coarse = coarse.within_limits.any(axis=(-1, -2))
    closed = np.asarray(robot.ik(T, q0=mid, method="analytic").success)
    stage = np.where(first, 0, np.where(coarse, 1, np.where(closed, 2, 3)))
    t = np.asarray(t) * 1e3
    rows = []
    for k, label in enumerate((f"q{j + 1} at q0's value", f"q{j + 1} swept, {_sweep.SWEEP} values",
                               f"q{j + 1} swept, {getattr(_sweep, 'FINE', 0)} finer values", "numerical")):
        sel = stage == k
        if sel.any():
            rows.append([f"{name}: {label}", int(sel.sum()), f"{sel.mean():.4f}", float(t[sel].mean()),
                         float(np.percentile(t[sel], 99)), float(t[sel].max()), f"{t[sel].sum() / t.sum():.3f}"])
    return rows


def tracik_solver(path, base, tip, robot):
    import pytracik

    with open(path) as fh:
        urdf = fh.read()
    solver = pytracik.TRAC_IK(base, tip, urdf, BUDGET, TOL, pytracik.SolveType.Speed)
    # pytracik 0.0.3 reads garbage limits from the URDF (all lower bounds 0): set them explicitly
    pytracik.set_joint_limits(solver, [float(x) for x in robot.qlim[:, 0]], [float(x) for x in robot.qlim[:, 1]])
    q = robot.random_q(5, rng=7)
    for x in q:
        assert np.allclose(pytracik.fk(solver, x), robot.fk(x), atol=1e-9), "KDL and kinchain FK differ"
    return pytracik, solver


def run_tracik(pytracik, solver, robot, T, mid):
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(T[:, :3, :3]).as_quat()  # x y z w, converted outside the timing
    times, Q = np.empty(len(T)), np.full((len(T), robot.n), np.nan)
    c0 = time.process_time()
    for k in range(len(T)):
        x, y, z = T[k, :3, 3]
        qx, qy, qz, qw = quat[k]
        t0 = time.perf_counter()
        sol = pytracik.ik(solver, mid, x, y, z, qx, qy, qz, qw)
        times[k] = time.perf_counter() - t0
        if sol[0] >= 0:
            Q[k] = sol[1:]
    return times, Q, time.process_time() - c0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10_000)
    parser.add_argument("--arms", default=",".join(ARMS))
    parser.add_argument("--no-tracik", action="store_true")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--methods", default="auto,numerical",
                        help="robot.ik methods to time (auto: the default, closed form first where there is one)")
    args = parser.parse_args(argv)
    print(f"# bench/ik_trac.py: TRAC-IK protocol, {args.n} targets per arm ({machine_note()}, "
          f"load {open('/proc/loadavg').read().split()[:3]})")
    print("success: |dp_i| < 1e-5 m on each axis, rotation angle < 1e-5 rad, within limits; "
          "start at mid-limits; times per solve (ms) include failures")
    header = ["solver", "targets", "success", "failures", "mean ms", "mean CPU ms", "median ms", "p99 ms", "worst ms"]
    rows, tails = [], []
    for name in args.arms.split(","):
        fname, base, tip, published = ARMS[name]
        path = os.path.join(DATA, fname)
        robot = load_robot(path, base=base, tip=tip)
        mid = robot.qlim.mean(axis=1)
        T = robot.fk(robot.random_q(args.n, rng=np.random.default_rng(args.seed)))
        for method in args.methods.split(","):
            t, Q, cpu = run_kinchain(robot, T, mid, method)
            rows.append(summary(f"{name} kinchain ik method={method}", t, success(robot, Q, T), cpu))
            if method == "auto":
                tails += tail_rows(name, robot, T, mid, t)
        if not args.no_tracik:
            try:
                pytracik, solver = tracik_solver(path, base, tip, robot)
            except Exception as exc:  # bench-only library: say why it is missing
                rows.append([f"{name} pytracik", 0, "", "", float("nan"), float("nan"), float("nan"), float("nan"),
                             float("nan")])
                print(f"pytracik failed on {name}: {exc!r}")
            else:
                t, Q, cpu = run_tracik(pytracik, solver, robot, T, mid)
                rows.append(summary(f"{name} pytracik 0.0.3 (Speed, 5 ms)", t, success(robot, Q, T), cpu))
        if published:
            rows.append([f"{name} TRAC-IK published (README, other hardware)", 10000, f"{published[0]}%", "",
                         published[1], "", "", "", ""])
        print(f"  {name} done", file=sys.stderr)
    print_table("TRAC-IK protocol", header, rows)
    if tails:
        print_table("method=auto on 7-joint arms, by the stage that answered (times from the loop above)",
                    ["arm: stage", "targets", "share", "mean ms", "p99 ms", "worst ms", "share of total time"], tails)
    print("\nTRAC-IK published, Jaco2 (not measured here): 99.92% at 0.35 ms")


if __name__ == "__main__":
    main()
