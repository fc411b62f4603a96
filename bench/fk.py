"""Forward-kinematics speed: kinchain beside roboticstoolbox-python, Pinocchio and a Numba reference.

Run: ``.venv/bin/python bench/fk.py [--n 100000] [--repeats 7]``. One process,
medians of repeats, ratio columns (kinchain / other cost: < 1 means kinchain
is faster). The robot is the Puma 560 of Corke's standard DH table, built for
every library from roboticstoolbox-python's ``models.DH.Puma560()`` (so all
compute the same poses; the script checks they agree). Numbers from a loaded
machine are indicative only.

Sections: batch FK of N configurations; single-configuration latency; fk_all
vs fk on a batch; the whole ``kinchain fk lecture_arm 15 -75 15 15 --deg``
process (best of 5, warm caches).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import warnings

import numpy as np

warnings.filterwarnings("ignore")  # rtb/spatialmath import chatter

import numba  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import best_process_time, median_time, per_call, print_table  # noqa: E402

from kinchain import Link, SerialRobot  # noqa: E402
from kinchain.robot import fk as kfk  # noqa: E402
from kinchain.robot.chain import fk_chain_numpy  # noqa: E402


# -- the Numba reference: a straight prange loop over standard DH rows -------------
@numba.njit(parallel=True, cache=True)
def numba_reference(dh, Q, out):
    """T = prod Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i), scalars only.

    Rows (d, a, cos alpha, sin alpha, offset).
    """
    for k in numba.prange(Q.shape[0]):
        r00, r01, r02, px = 1.0, 0.0, 0.0, 0.0
        r10, r11, r12, py = 0.0, 1.0, 0.0, 0.0
        r20, r21, r22, pz = 0.0, 0.0, 1.0, 0.0
        for i in range(dh.shape[0]):
            d, a, ca, sa = dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3]
            ct, st = math.cos(Q[k, i] + dh[i, 4]), math.sin(Q[k, i] + dh[i, 4])
            n00, n01 = ct * r00 + st * r01, ct * r01 - st * r00
            n10, n11 = ct * r10 + st * r11, ct * r11 - st * r10
            n20, n21 = ct * r20 + st * r21, ct * r21 - st * r20
            px, py, pz = px + d * r02 + a * n00, py + d * r12 + a * n10, pz + d * r22 + a * n20
            r01, r02 = ca * n01 + sa * r02, ca * r02 - sa * n01
            r11, r12 = ca * n11 + sa * r12, ca * r12 - sa * n11
            r21, r22 = ca * n21 + sa * r22, ca * r22 - sa * n21
            r00, r10, r20 = n00, n10, n20
        o = out[k]
        o[0, 0], o[0, 1], o[0, 2], o[0, 3] = r00, r01, r02, px
        o[1, 0], o[1, 1], o[1, 2], o[1, 3] = r10, r11, r12, py
        o[2, 0], o[2, 1], o[2, 2], o[2, 3] = r20, r21, r22, pz
        o[3, 0], o[3, 1], o[3, 2], o[3, 3] = 0.0, 0.0, 0.0, 1.0


# -- the same Puma in every library ----------------------------------------------
def build():
    import roboticstoolbox as rtb

    dh = rtb.models.DH.Puma560()
    links = [Link(a=L.a, alpha=L.alpha, d=L.d, offset=L.offset) for L in dh.links]
    robot = SerialRobot(links, name="puma560 (Corke)", unit="m")
    return robot, dh, dh.ets(), pinocchio_model(robot)


def pinocchio_model(robot):
    """Pinocchio model of the same chain: joint placement_i = post_{i-1} @ pre_i, RZ joints, tool frame."""
    import pinocchio as pin

    ch = robot.chain
    model = pin.Model()
    parent, prev = 0, ch.base
    for i in range(ch.n_motions):
        place = prev @ ch.pre[i]
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(place[:3, :3], place[:3, 3]), f"j{i + 1}")
        prev = ch.post[i]
    tip = prev @ ch.tool
    fid = model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(tip[:3, :3], tip[:3, 3]), pin.FrameType.OP_FRAME))
    return pin, model, model.createData(), fid, parent


def check_agreement(robot, dh, ets, pino, Q):
    pin, model, data, fid, _ = pino
    T = robot.fk(Q[:50])
    assert np.abs(ets.eval(Q[:50]) - T).max() < 1e-12
    assert np.abs(dh.fkine(Q[0]).A - T[0]).max() < 1e-12
    pin.framesForwardKinematics(model, data, Q[0])
    assert np.abs(data.oMf[fid].homogeneous - T[0]).max() < 1e-12


def bench_batch(robot, ets, Q, repeats):
    dh = np.array([[L.d, L.a, math.cos(L.alpha), math.sin(L.alpha), L.offset] for L in robot.links])
    out = np.empty((len(Q), 4, 4))
    numba_reference(dh, Q, out)
    assert np.abs(out - robot.fk(Q)).max() < 1e-12
    rows = [("kinchain fk (Numba)", lambda: robot.fk(Q)),
            ("kinchain NumPy backend (no Numba)", lambda: kfk.evaluate(robot._packed, robot.chain, Q,
                                                                       backend="numpy")),
            ("plain NumPy 4x4 products (fk_chain_numpy)", lambda: fk_chain_numpy(robot.chain, Q)),
            ("rtb ETS.eval (C++) on the array", lambda: ets.eval(Q)),
            ("Numba prange reference (bench/)", lambda: numba_reference(dh, Q, out))]
    times = {name: median_time(fn, repeat=repeats) for name, fn in rows}
    ours = times["kinchain fk (Numba)"]
    print_table(f"Batch FK, {len(Q):,} Puma 560 configurations ({numba.get_num_threads()} threads)",
                ["method", "ms", "M configs/s", "kinchain / this (cost)"],
                [[name, t * 1e3, len(Q) / t / 1e6, ours / t] for name, t in times.items()])
    return times


def bench_single(robot, dh, ets, pino, q):
    pin, model, data, fid, last = pino
    ours = per_call(lambda: robot.fk(q))

    def pin_fk():
        pin.forwardKinematics(model, data, q)
        return data.oMi[last]

    def pin_frame():
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].homogeneous

    rows = [("kinchain robot.fk(q) (Numba)", ours),
            ("kinchain robot.fk(q), fresh process without Numba (interpreted kernel)", no_numba_single(robot, q)),
            ("rtb ETS.eval(q) (C++)", per_call(lambda: ets.eval(q))),
            ("rtb DHRobot.fkine(q)", per_call(lambda: dh.fkine(q), number=1000)),
            ("Pinocchio forwardKinematics + oMi[6]", per_call(pin_fk)),
            ("Pinocchio framesForwardKinematics + oMf.homogeneous", per_call(pin_frame))]
    print_table("Single-configuration FK latency (Puma 560)", ["method", "us per call", "kinchain / this (cost)"],
                [[name, t * 1e6, ours / t] for name, t in rows])
    return dict(rows)


def no_numba_single(robot, q) -> float:
    """Seconds per robot.fk(q) in a subprocess that never imports Numba (the CLI's situation)."""
    rows = [(lk.a, lk.alpha, lk.d, lk.offset) for lk in robot.links]
    code = ("import sys, timeit, statistics, numpy as np; from kinchain import Link, SerialRobot; "
            f"r = SerialRobot([Link(a=a, alpha=al, d=d, offset=o) for a, al, d, o in {rows!r}]); "
            f"q = np.array({q.tolist()!r}); "
            "t = statistics.median(timeit.repeat(lambda: r.fk(q), number=200, repeat=7)) / 200; "
            "assert 'numba' not in sys.modules; print(t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout.split()[-1])


def bench_all(robot, Q, repeats):
    rows = []
    for N in (len(Q), 20_000, 10_000, 1_000):
        t_fk = median_time(lambda: robot.fk(Q[:N]), repeat=repeats)
        t_all = median_time(lambda: robot.fk_all(Q[:N]), repeat=repeats)
        rows.append([f"{N:,}", t_fk * 1e3, t_all * 1e3, t_all / t_fk])
    print_table("fk_all (base + 6 frames) vs fk on a batch",
                ["configurations", "fk ms", "fk_all ms", "fk_all / fk"], rows)
    return rows


def bench_cli():
    exe = os.path.join(os.path.dirname(sys.executable), "kinchain")
    cmd = [exe, "fk", "lecture_arm", "15", "-75", "15", "15", "--deg"]
    t_cli = best_process_time(cmd, best_of=5, warmup=True)
    t_py = best_process_time([sys.executable, "-c", "import numpy"], best_of=5)
    print_table("Whole process", ["command", "best of 5 (s)"],
                [[" ".join(["kinchain"] + cmd[1:]), t_cli], ["python -c 'import numpy' (floor)", t_py]])
    return t_cli


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="batch size (default 100000)")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    robot, dh, ets, pino = build()
    kfk.use_numba()
    Q = rng.uniform(-np.pi, np.pi, size=(args.n, 6))
    check_agreement(robot, dh, ets, pino, Q)
    print(f"kinchain FK bench: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}, numba "
          f"{numba.__version__}, threading layer {numba.config.THREADING_LAYER}")
    batch = bench_batch(robot, ets, Q, args.repeats)
    single = bench_single(robot, dh, ets, pino, np.ascontiguousarray(Q[0]))
    fk_all = bench_all(robot, Q, args.repeats)
    cli = bench_cli()
    ours, ours1 = batch["kinchain fk (Numba)"], single["kinchain robot.fk(q) (Numba)"]
    targets = [
        ("batch throughput >= 4x rtb ETS.eval", batch["rtb ETS.eval (C++) on the array"] / ours, ">= 4"),
        ("batch throughput >= 0.5x Numba reference", batch["Numba prange reference (bench/)"] / ours, ">= 0.5"),
        ("single fk <= 1/4 rtb ETS.eval(q)", ours1 / single["rtb ETS.eval(q) (C++)"], "<= 0.25"),
        ("single fk <= 3x Pinocchio", ours1 / single["Pinocchio forwardKinematics + oMi[6]"], "<= 3"),
        (f"fk_all <= 1.5x fk ({fk_all[0][0]} configurations; output {fk_all[0][0]} x 7 x 128 B)", fk_all[0][3],
         "<= 1.5"),
        (f"fk_all <= 1.5x fk ({fk_all[1][0]} configurations)", fk_all[1][3], "<= 1.5"),
        (f"fk_all <= 1.5x fk ({fk_all[2][0]} configurations)", fk_all[2][3], "<= 1.5"),
        ("CLI process < 0.5 s", cli, "< 0.5"),
    ]
    print_table("Targets (issue 4, item 9)", ["target", "measured ratio / value", "wanted"], targets)


if __name__ == "__main__":
    main()
