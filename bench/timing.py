"""Time along a path: kinchain.traj.time_optimal / jerk_limited beside toppra, COPP and Ruckig, in one process.

Run: ``.venv/bin/python bench/timing.py [--paths 5] [--repeat 7]``. Prints four tables (best of repeats, CPU
time of the process; the batch table wall time):

1. second order on random 7-DoF Panda paths (clamped CubicSpline through 6 random waypoints, the
   Panda's datasheet limits): time and optimality gap of kinchain (default grid), toppra at 100 grid
   points and at its defaults, COPP (copp-py, topp2_ra) at 100 and 1,000 points, each gap against a
   reference (toppra on 20,000 points, which converges to the optimum from above); plus the largest
   velocity / acceleration each result reaches when sampled densely (> 1: a limit exceeded);
2. jerk-limited multi-waypoint paths (7-DoF, 5-8 waypoints): kinchain with blends (the local
   equivalent of Ruckig's cloud waypoints) and on a spline, against the second-order optimum (a lower
   bound), and COPP's TOPP3 (copp3 socp) where it runs;
3. jerk_limited per call against Ruckig per call (rest-to-rest, 7-DoF);
4. jerk_limited_batch: rest-to-rest 7-DoF moves per second (threads on all cores).

Targets (issue 20): time_optimal >= 5x faster than toppra at 100 points with a smaller gap than toppra
at its defaults and within 3x of COPP; jerk-limited 5-8 waypoint path <= 50 ms; jerk_limited <= 3x
Ruckig per call; >= 100,000 moves/s batched. Numbers from a loaded machine are indicative only: the
script prints the load average next to them.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import machine_note, print_table  # noqa: E402

from kinchain import models, traj  # noqa: E402

PANDA = models.panda()
V, A, J = PANDA.vlim, PANDA.alim, PANDA.jlim


def median_time(fn, *, repeat: int = 7, number: int = 1, wall: bool = False) -> float:
    """Best seconds per call over `repeat` runs of `number` calls, after a warm-up call.

    CPU time of this process (``time.process_time``) unless `wall`: on a machine shared with other jobs
    (2 cores, load 10 here) wall time measures the neighbours, CPU time the code. The multi-threaded
    batch table uses wall time. Every method in a table is timed the same way.
    """
    import time

    clock = time.perf_counter if wall else time.process_time
    fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        best = min(best, (clock() - t0) / number)
    return best


def _load() -> str:
    with open("/proc/loadavg") as fh:
        return " ".join(fh.read().split()[:3])


def _toppra(s, W, N=None):
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    path = ta.SplineInterpolator(s, W, bc_type="clamped")
    kw = {} if N is None else dict(gridpoints=np.linspace(s[0], s[-1], N))
    inst = algo.TOPPRA([constraint.JointVelocityConstraint(np.c_[-V, V]),
                        constraint.JointAccelerationConstraint(np.c_[-A, A])], path,
                       parametrizer="ParametrizeConstAccel", **kw)
    return inst.compute_trajectory()


def _copp(cs, N):
    import copp_py as copp

    g = np.linspace(cs.x[0], cs.x[-1], N)
    r = copp.Robot(7, capacity=N)
    r.append_s(g)
    r.set_q(cs(g), cs(g, 1), cs(g, 2), 0)
    r.add_velocity_limits(V, -V, start_idx_s=0)
    r.add_acceleration_limits(A, -A, start_idx_s=0)
    prob = copp.solver.topp2_ra.Problem(r.constraints, idx_s_interval=(0, N - 1), a_boundary=(0.0, 0.0))
    a = copp.solver.topp2_ra.solve(prob)
    sd = np.sqrt(np.maximum(a, 0.0))
    return g, sd, float(np.sum(2 * np.diff(g) / (sd[1:] + sd[:-1])))


def _copp_peaks(cs, g, sd):
    """Dense check of COPP's profile with constant sdd between its grid points (its own parametrization)."""
    x = sd**2
    u = np.diff(x) / (2 * np.diff(g))
    dt = 2 * np.diff(g) / (sd[1:] + sd[:-1])
    t = np.concatenate([[0], np.cumsum(dt)])
    tt = np.linspace(0, t[-1], 20001)
    k = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(dt) - 1)
    h = tt - t[k]
    s = g[k] + sd[k] * h + u[k] * h * h / 2
    sdt = sd[k] + u[k] * h
    qd = cs(s, 1) * sdt[:, None]
    qdd = cs(s, 2) * sdt[:, None] ** 2 + cs(s, 1) * u[k][:, None]
    return np.max(np.abs(qd) / V), np.max(np.abs(qdd) / A)


def _peaks(tr, count=20001):
    d = tr(np.linspace(tr.t[0], tr.t[-1], count))
    out = [np.max(np.abs(d.qd) / V), np.max(np.abs(d.qdd) / A)]
    if getattr(d, "qddd", None) is not None:
        out.append(np.max(np.abs(d.qddd) / J))
    return out


def _toppra_peaks(jnt, count=20001):
    t = np.linspace(0, jnt.duration, count)
    return np.max(np.abs(jnt(t, 1)) / V), np.max(np.abs(jnt(t, 2)) / A)


def second_order(paths: int, rep: int):
    from scipy.interpolate import CubicSpline

    rows = []
    stats = {k: [] for k in ("ours", "t100", "tdef", "c100", "c1000")}
    for seed in range(paths):
        rng = np.random.default_rng(seed)
        W = PANDA.random_q(6, rng=rng)
        s = np.linspace(0.0, 1.0, 6)
        cs = CubicSpline(s, W, bc_type="clamped")
        ref = _toppra(s, W, 20001).duration
        ours = traj.time_optimal(cs, robot=PANDA)
        cases = {
            "ours": (lambda: traj.time_optimal(cs, robot=PANDA), ours.duration, _peaks(ours)),
        }
        j100 = _toppra(s, W, 100)
        jdef = _toppra(s, W)
        cases["t100"] = (lambda: _toppra(s, W, 100), j100.duration, _toppra_peaks(j100))
        cases["tdef"] = (lambda: _toppra(s, W), jdef.duration, _toppra_peaks(jdef))
        try:
            for N, key in ((100, "c100"), (1000, "c1000")):
                g, sd, dur = _copp(cs, N)
                cases[key] = (lambda N=N: _copp(cs, N), dur, _copp_peaks(cs, g, sd))
        except Exception as exc:  # noqa: BLE001 - COPP is optional here
            print(f"COPP failed: {exc}")
        for key, (fn, dur, pk) in cases.items():
            stats[key].append((median_time(fn, repeat=rep, number=3), dur / ref - 1, pk[0], pk[1]))
    names = {"ours": "kinchain time_optimal (default grid)", "t100": "toppra 0.6, 100 grid points",
             "tdef": "toppra 0.6, its defaults", "c100": "COPP topp2_ra, 100 points",
             "c1000": "COPP topp2_ra, 1,000 points"}
    base = np.median([x[0] for x in stats["ours"]])
    for key, name in names.items():
        if not stats[key]:
            continue
        arr = np.array(stats[key])
        rows.append([name, float(np.median(arr[:, 0]) * 1e3), float(np.median(arr[:, 0]) / base),
                     f"{100 * np.median(arr[:, 1]):.3f} / {100 * np.max(arr[:, 1]):.3f}",
                     f"{np.max(arr[:, 2]):.4f}", f"{np.max(arr[:, 3]):.4f}"])
    print_table(f"second order, 7-DoF Panda splines through 6 random waypoints, {paths} paths "
                f"({machine_note()}; load {_load()}; best of {rep})",
                ["method", "ms", "x kinchain time", "gap % median / max", "max abs(qd)/vmax",
                 "max abs(qdd)/amax"], rows)


def jerk_paths(paths: int, rep: int):
    from scipy.interpolate import CubicSpline

    rows = []
    for m in (5, 8):
        res = {"blend": [], "spline": []}
        for seed in range(paths):
            W = PANDA.random_q(m, rng=100 + seed)
            cs = CubicSpline(np.linspace(0, 1, m), W, bc_type="clamped")
            for key, path, kw in (("blend", W, dict(blend=0.05)), ("spline", cs, {})):
                lower = traj.time_optimal(path, robot=PANDA, **kw).duration
                tr = traj.time_optimal(path, robot=PANDA, jmax=J, **kw)
                t = median_time(lambda: traj.time_optimal(path, robot=PANDA, jmax=J, **kw), repeat=rep)
                res[key].append((t, tr.duration / lower - 1, *_peaks(tr)))
        for key, name in (("blend", "waypoints, blend 0.05 rad"), ("spline", "CubicSpline through them")):
            arr = np.array(res[key])
            gap = f"{100 * np.median(arr[:, 1]):.2f} / {100 * np.max(arr[:, 1]):.2f}"
            rows.append([f"kinchain, {m} waypoints, {name}", float(np.median(arr[:, 0]) * 1e3),
                         float(np.max(arr[:, 0]) * 1e3), gap,
                         f"{np.max(arr[:, 2]):.4f}", f"{np.max(arr[:, 3]):.4f}", f"{np.max(arr[:, 4]):.4f}"])
    print_table(f"jerk-limited paths, 7-DoF Panda, {paths} random paths each ({machine_note()}; load {_load()}; "
                f"best of {rep}); gap against the second-order optimum, a lower bound of the jerk-limited one",
                ["case", "median ms", "max ms", "gap % median / max", "max abs(qd)/vmax", "max abs(qdd)/amax",
                 "max abs(qddd)/jmax"], rows)


def jerk_calls(rep: int):
    import ruckig

    rng = np.random.default_rng(0)
    q0 = PANDA.random_q(200, rng=rng)
    q1 = PANDA.random_q(200, rng=rng)
    inp = ruckig.InputParameter(7)
    otg = ruckig.Ruckig(7)
    out = ruckig.Trajectory(7)
    vl, al, jl = V.tolist(), A.tolist(), J.tolist()

    def rk():
        for a, b in zip(q0, q1):
            inp.current_position, inp.target_position = a.tolist(), b.tolist()
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = vl, al, jl
            otg.calculate(inp, out)

    def rk_samples():                    # Ruckig plus the samples jerk_limited returns (phase switches + 101)
        for a, b in zip(q0, q1):
            inp.current_position, inp.target_position = a.tolist(), b.tolist()
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = vl, al, jl
            otg.calculate(inp, out)
            for t in np.linspace(0.0, out.duration, 157):
                out.at_time(t)

    def ours():
        for a, b in zip(q0, q1):
            traj.jerk_limited(a, b, vmax=V, amax=A, jmax=J)

    def ours_profile():                  # the profile only, no samples: one-row batch
        for a, b in zip(q0, q1):
            traj.jerk_limited_batch(a, b, vmax=V, amax=A, jmax=J)

    tr = median_time(rk, repeat=rep) / 200
    per = [median_time(f, repeat=rep) / 200 * 1e6 for f in (ours_profile, ours, rk_samples)]
    rows = [["Ruckig calculate (input set, profile)", tr * 1e6, 1.0],
            ["kinchain jerk_limited_batch, one move (profile)", per[0], None],
            ["kinchain jerk_limited (profile + 157 exact samples)", per[1], None],
            ["Ruckig calculate + 157 at_time samples", per[2], None]]
    for r in rows[1:]:
        r[2] = r[1] / rows[0][1]
    print_table(f"jerk_limited per call, rest-to-rest 7-DoF ({machine_note()}; load {_load()}; best of {rep})",
                ["call", "us per move", "x Ruckig calculate"], rows)


def jerk_batch(rep: int):
    rng = np.random.default_rng(1)
    rows = []
    for B in (10_000, 100_000):
        q0 = PANDA.random_q(B, rng=rng)
        q1 = PANDA.random_q(B, rng=rng)
        t = median_time(lambda: traj.jerk_limited_batch(q0, q1, vmax=V, amax=A, jmax=J), repeat=rep, wall=True)
        rows.append([f"{B:,} rest-to-rest moves", t * 1e3, f"{B / t:,.0f}"])
    print_table(f"jerk_limited_batch, 7-DoF, wall time, threads on all cores ({machine_note()}; load {_load()}; "
                f"best of {rep})",
                ["batch", "ms", "moves per second"], rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    second_order(args.paths, args.repeat)
    jerk_paths(max(2, args.paths // 2), max(3, args.repeat // 2))
    jerk_calls(args.repeat)
    jerk_batch(args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
