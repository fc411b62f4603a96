"""Numerical IK and Jacobian speed, side by side in one process (bench-only cross-check libraries).

Every solver gets the same targets (FK of seeded random in-limit q) and the same strict check:
kinchain's `fk` of the returned q must be within 1e-6 m and 1e-6 rad of the target and q
within the joint limits. Rows: kinchain single target (a loop calling `robot.ik` on one T),
kinchain batched (10,000 targets in one call, both cores), roboticstoolbox-python's C++
`ETS.ik_LM` (tol 1e-14, its random restarts, joint_limits=True; once with its own random start
and once with the same start as kinchain, the middle of the limits) and Python `ikine_LM`,
`ikine_a` (Puma only, one solution), ikpy (chain from kinchain's URDF export) and a
Pinocchio Newton CLIK loop (URDF model, no limits). rtb robots are built from the same DH
tables. Run: ``.venv/bin/python bench/ik.py [--quick]``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _util import machine_note, median_time, print_table  # noqa: E402

from kinchain import models  # noqa: E402
from kinchain.ik.numerical import default_q0  # noqa: E402

TOL = 1e-6


def strict(robot, q, T):
    """Strict success per target: fk re-check 1e-6 m / 1e-6 rad and within limits."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    ok = np.all(np.isfinite(q), axis=-1)
    qs = np.where(ok[:, None], q, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        Tq = robot.fk(qs)
    dp = np.linalg.norm(Tq[:, :3, 3] - T[:, :3, 3], axis=-1)
    M = np.swapaxes(Tq[:, :3, :3], -1, -2) @ T[:, :3, :3]
    v = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], -1)
    ang = np.arctan2(np.linalg.norm(v, axis=-1) / 2, (np.trace(M, axis1=-2, axis2=-1) - 1) / 2)
    pose = ok & (dp < TOL) & (ang < TOL)
    strict.last = (pose, dp)  # pose reached ignoring limits, position errors: for the notes
    return pose & robot.within_limits(qs)


def timed_loop(solve, T):
    """Per-target seconds and returned q for solve(T_k) over the targets."""
    times, qs = [], []
    for Tk in T:
        t0 = time.perf_counter()
        q = solve(Tk)
        times.append(time.perf_counter() - t0)
        qs.append(q)
    return np.array(times), np.array(qs, dtype=float)


def rtb_robot(robot):
    import roboticstoolbox as rtb
    from spatialmath import SE3

    cls = rtb.RevoluteDH if robot.convention == "standard" else rtb.RevoluteMDH
    links = [cls(d=lk.d, a=lk.a, alpha=lk.alpha, offset=lk.theta + lk.offset, qlim=list(lk.qlim))
             for lk in robot.links]
    r = rtb.DHRobot(links, tool=SE3(robot.chain.tool, check=False), base=SE3(robot.chain.base, check=False))
    q = robot.random_q(5, rng=1)
    ets = r.ets()
    assert np.allclose(np.stack([ets.eval(x) for x in q]), robot.fk(q), atol=1e-12), "rtb model differs"
    return r, ets


def pin_model(urdf):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(urdf)
    return pin, model, model.createData(), model.getFrameId("tool0") if model.existFrame("tool0") else model.nframes - 1


def pin_clik(pin, model, data, fid, T, q0, it_max=200, eps=1e-12, damp=1e-9):
    oMdes = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
    q = q0.copy()
    for _ in range(it_max):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if err @ err < eps:
            break
        J = pin.computeFrameJacobian(model, data, q, fid)
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * np.eye(6), err)
        q = pin.integrate(model, q, v)
    return q


def ikpy_chain(urdf, n):
    import ikpy.chain

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chain = ikpy.chain.Chain.from_urdf_file(urdf, base_elements=["base_link"])
        mask = [link.joint_type == "revolute" for link in chain.links]
        chain = ikpy.chain.Chain.from_urdf_file(urdf, base_elements=["base_link"], active_links_mask=mask)
    assert sum(mask) == n
    return chain, np.array(mask)


def stats(name, t, ok, extra=""):
    pose, dp = strict.last
    note = f"pose {100 * pose.mean():.0f}% ignoring limits, median pos err {np.median(dp):.1e} m"
    return [name, len(t), float(np.median(t) * 1e3), float(np.percentile(t, 95) * 1e3),
            f"{100 * ok.mean():.1f}%", f"{extra}; {note}" if extra else note]


def bench_robot(name, n_single, n_slow, n_batch):
    robot = getattr(models, name)()
    rng = np.random.default_rng(2026)
    T = robot.fk(robot.random_q(max(n_single, n_batch), rng=rng))
    Ts, Tslow = T[:n_single], T[:n_slow]
    rows = []
    Tb = T[:n_batch]
    robot.ik(Ts[0])  # load / compile kernels
    t, q = timed_loop(lambda Tk: robot.ik(Tk).q, Tb)  # the same targets as the batch below
    kc_med = np.median(t)
    kc_p95 = np.percentile(t, 95)
    rows.append(stats("kinchain ik (single target, loop)", t, strict(robot, q, Tb)))
    robot.ik(T[:64], rng=0)  # load the parallel kernel
    t0 = time.perf_counter()
    res = robot.ik(Tb, rng=0)
    per = (time.perf_counter() - t0) / n_batch
    ok = strict(robot, res.q, Tb)
    rows.append([f"kinchain ik batched ({n_batch} in one call)", n_batch, per * 1e3, float("nan"),
                 f"{100 * ok.mean():.1f}%", f"{np.mean(t) / per:.1f}x faster/target than the single loop (mean)"])
    r, ets = rtb_robot(robot)
    lim = np.asarray(r.qlim)  # noqa: F841 (kept for interactive use)
    t, q = timed_loop(lambda Tk: ets.ik_LM(Tk, tol=1e-14, slimit=100, joint_limits=True).q, Ts)
    ok = strict(robot, q, Ts)
    rows.append(stats("rtb ETS.ik_LM C++ (tol 1e-14, restarts)", t, ok,
                      f"kinchain median {np.median(t) / kc_med:.1f}x faster, p95 {np.percentile(t, 95) / kc_p95:.1f}x; "
                      f"batched {np.mean(t) / per:.0f}x faster/target"))
    # the same start for both (mid-limits), as the latency target is stated: median ratio
    q0 = default_q0(robot)
    t_kc, q = timed_loop(lambda Tk: robot.ik(Tk, q0).q, Ts)
    rows.append(stats("kinchain ik, q0 = mid-limits (single target, loop; method='auto')", t_kc,
                      strict(robot, q, Ts)))
    t_num, q = timed_loop(lambda Tk: robot.ik(Tk, q0, method="numerical").q, Ts)
    rows.append(stats("kinchain ik, q0 = mid-limits, method='numerical'", t_num, strict(robot, q, Ts)))
    t_rtb, q = timed_loop(lambda Tk: ets.ik_LM(Tk, q0=q0, tol=1e-14, slimit=100, joint_limits=True).q, Ts)
    rows.append(stats("rtb ETS.ik_LM C++, q0 = mid-limits (tol 1e-14, restarts)", t_rtb, strict(robot, q, Ts),
                      f"kinchain/rtb median auto {np.median(t_kc) / np.median(t_rtb):.2f}, numerical "
                      f"{np.median(t_num) / np.median(t_rtb):.2f} (target <= 0.25)"))
    claims = []

    def default_tol(Tk):
        sol = ets.ik_LM(Tk, joint_limits=True)
        claims.append(bool(sol.success))
        return sol.q
    t, q = timed_loop(default_tol, Ts)
    rows.append(stats("rtb ETS.ik_LM C++ (default tol 1e-6)", t, strict(robot, q, Ts),
                      f"it reports success for {100 * np.mean(claims):.0f}%"))
    from spatialmath import SE3

    t, q = timed_loop(lambda Tk: r.ikine_LM(SE3(Tk, check=False), tol=1e-14, joint_limits=True).q, Tslow)
    rows.append(stats("rtb ikine_LM (Python)", t, strict(robot, q, Tslow)))
    if name == "puma560":
        import roboticstoolbox as rtb

        # Puma560.ikine_a on our DHRobot (rtb's own Puma560 adds d1 = 0.672 m, a different FK)
        ikine_a = rtb.models.DH.Puma560.ikine_a
        t, q = timed_loop(lambda Tk: ikine_a(r, SE3(Tk, check=False), config="lun").q, Tslow)
        rows.append(stats("rtb ikine_a (one analytic solution, 'lun')", t, strict(robot, q, Tslow)))
        sol = robot.ik_all(Tslow[0])
        t_all = median_time(lambda: robot.ik_all(Tslow[0]), repeat=7, number=50)
        rows.append(["kinchain ik_all (all 8)", 50, t_all * 1e3, float("nan"), "", f"{sol.valid.sum()} valid"])
    with tempfile.TemporaryDirectory() as tmp:
        urdf = os.path.join(tmp, f"{name}.urdf")
        robot.to_urdf(urdf)
        rows.append(_pinocchio(robot, urdf, Tslow))
        rows.append(_ikpy(robot, urdf, T[: max(10, n_slow // 2)]))
    return robot, r, ets, rows, lim


def _pinocchio(robot, urdf, T):
    try:
        pin, model, data, fid = pin_model(urdf)
        q0 = np.clip(np.zeros(robot.n), robot.qlim[:, 0], robot.qlim[:, 1])
        assert np.allclose(pin_clik(pin, model, data, fid, robot.fk(q0), q0, it_max=1), q0)
        t, q = timed_loop(lambda Tk: pin_clik(pin, model, data, fid, Tk, q0), T)
        return stats("Pinocchio CLIK (Newton, Python loop, no limits)", t, strict(robot, q, T))
    except Exception as exc:  # a bench-only library may be missing or differ: say so
        return ["Pinocchio CLIK", 0, float("nan"), float("nan"), "", f"failed: {exc!r}"[:80]]


def _ikpy(robot, urdf, T):
    try:
        chain, mask = ikpy_chain(urdf, robot.n)

        def solve(Tk):
            return chain.inverse_kinematics_frame(Tk, orientation_mode="all")[mask]
        t, q = timed_loop(solve, T)
        return stats("ikpy inverse_kinematics_frame", t, strict(robot, q, T))
    except Exception as exc:
        return ["ikpy", 0, float("nan"), float("nan"), "", f"failed: {exc!r}"[:80]]


def bench_jacobian(robot, r, ets, name):
    q = robot.random_q(1, rng=3)[0]
    robot.jacobian(q)
    rows = []
    t_kc = median_time(lambda: robot.jacobian(q), repeat=9, number=2000)
    t_rtb = median_time(lambda: ets.jacob0(q), repeat=9, number=2000)
    assert np.allclose(ets.jacob0(q), robot.jacobian(q), atol=1e-12), "Jacobians differ"
    rows.append([f"{name} kinchain jacobian(q)", t_kc * 1e6, 1.0])
    rows.append([f"{name} rtb ETS.jacob0(q) C++", t_rtb * 1e6, t_rtb / t_kc])
    try:
        with tempfile.TemporaryDirectory() as tmp:
            urdf = os.path.join(tmp, "r.urdf")
            robot.to_urdf(urdf)
            pin, model, data, fid = pin_model(urdf)
        t_pin = median_time(lambda: pin.computeJointJacobians(model, data, q), repeat=9, number=2000)
        rows.append([f"{name} Pinocchio computeJointJacobians", t_pin * 1e6, t_pin / t_kc])
    except Exception as exc:
        rows.append([f"{name} Pinocchio", float("nan"), f"failed: {exc!r}"[:60]])
    return rows


def main(argv=None):
    quick = "--quick" in (argv or sys.argv[1:])
    n_single, n_slow, n_batch = (60, 10, 1000) if quick else (300, 50, 10_000)
    print(f"# bench/ik.py ({machine_note()}, numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'all')})")
    print("strict success: kinchain fk re-check < 1e-6 m and < 1e-6 rad, q within limits")
    jac_rows = []
    for name in ("puma560", "panda"):
        robot, r, ets, rows, _ = bench_robot(name, n_single, n_slow, n_batch)
        print_table(f"{name}: IK solve time per target (ms)",
                    ["solver", "targets", "median ms", "p95 ms", "strict success", "note"], rows)
        jac_rows += bench_jacobian(robot, r, ets, name)
    print_table("Jacobian single-call latency (us)", ["call", "median us", "x kinchain time"], jac_rows)


if __name__ == "__main__":
    main()
