"""`kinchain ik ... --all` on 7-joint arms (issue 17.3), through the command line's ``main`` (`kinchain_main`).

The free joint's held value is said in the header and taken from --free, else from --q0 (else the
middle of its limits, the single-pose command's start); each printed row is checked by FK, its named
out-of-limit joints against `qlim`, and the columns for alignment.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinchain import models, so3

pytestmark = pytest.mark.filterwarnings("ignore::kinchain.robot.serial.JointLimitWarning")   # FK of out-of-limit rows


def pose_args(T):
    return ["--xyz", *map(repr, T[:3, 3].tolist()), "--rpy", *map(repr, so3.to_rpy(T[:3, :3], degrees=True).tolist()),
            "--deg"]


@pytest.fixture(scope="module")
def panda_pose():
    panda = models.panda()
    q = np.deg2rad([10.0, -30.0, 15.0, -120.0, 20.0, 100.0, 45.0])
    return panda, q, panda.fk(q)


def _table(text):
    lines = text.rstrip("\n").splitlines()
    return lines[0], lines[1], lines[2:]


def test_free_joint_defaults_to_q0s_value_and_rows_are_checked(kinchain_main, panda_pose):
    panda, q, T = panda_pose
    out = kinchain_main("ik", "panda", *pose_args(T), "--all", "--q0", *map(repr, np.rad2deg(q).tolist()))
    assert out.returncode == 0, out.stderr
    header, columns, rows = _table(out.stdout)
    assert "q7 = 45 deg held" in header and "within the joint limits" in header
    assert "pos err [m]" in columns and "rot err [rad]" in columns
    names = list(panda.joint_names)
    starts = [columns.index(f" {nm} ") + len(nm) + 1 for nm in names]     # right edges of the joint columns
    found = False
    for row in rows:
        assert len(row) >= len(columns) - len("limits")
        for nm, end in zip(names, starts):           # every value ends where its column name ends
            assert row[end - 1] != " " and row[end] == " ", (nm, row)
        fields = row.split()
        branch = " ".join(fields[:3])
        qd = np.array([float(v) for v in fields[3:10]])
        assert qd[6] == pytest.approx(45.0)
        qr = np.deg2rad(qd)
        np.testing.assert_allclose(panda.fk(qr), T, atol=1e-6)              # 5 printed decimals of a degree
        outside = {panda.joint_names[i] for i in np.flatnonzero((qr < panda.qlim[:, 0] - 1e-6)
                                                                 | (qr > panda.qlim[:, 1] + 1e-6))}
        verdict = row.split("  ")[-1].strip()
        assert (verdict == "ok") == (not outside), row
        if outside:
            assert verdict.startswith("outside: ") and set(verdict[9:].split(", ")) == outside
        found |= bool(np.allclose(qr, q, atol=1e-6))
        assert "=" in branch
    assert found                                       # the generating configuration is among them


def test_free_value_and_joint_given(kinchain_main, panda_pose):
    panda, q, T = panda_pose
    out = kinchain_main("ik", "panda", *pose_args(T), "--all", "--free", "30", "--free-joint", "q7", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["free_joint"] == "q7" and doc["free"] == pytest.approx(30.0)
    sols = [s for s in doc["solutions"] if s["valid"]]
    assert sols
    for s in sols:
        qr = np.deg2rad(s["q"])
        assert s["q"][6] == pytest.approx(30.0)
        np.testing.assert_allclose(panda.fk(qr), T, atol=1e-9)
        assert s["within_limits"] == (not s["outside_limits"]) == bool(panda.within_limits(qr))
    numbered = kinchain_main("ik", "panda", *pose_args(T), "--all", "--free", "30", "--free-joint", "7", "--json")
    assert json.loads(numbered.stdout) == doc


def test_without_q0_the_middle_of_the_limits_is_held(kinchain_main, panda_pose):
    panda, q, _ = panda_pose
    mid = panda.qlim[6].mean()
    T = panda.fk(np.r_[q[:6], mid])
    out = kinchain_main("ik", "panda", *pose_args(T), "--all")
    assert out.returncode == 0 and f"q7 = {np.rad2deg(mid):.6g} deg held" in out.stdout.splitlines()[0]
    away = kinchain_main("ik", "panda", *pose_args(panda_pose[2]), "--all")   # q7 = 45 deg generated it, 0 is held
    assert away.returncode == 1 and "0 closed-form solution(s)" in away.stdout and "--free" in away.stdout


@pytest.mark.parametrize("argv, message", [
    (["ik", "puma560", "--xyz", "0.5", "0.1", "0.3", "--all", "--free", "1"], "--free and --free-joint are for 7"),
    (["ik", "panda", "--xyz", "0.4", "0.1", "0.5", "--all", "--free-joint", "q9"], "--free-joint must be a joint"),
    (["ik", "panda", "--xyz", "0.4", "0.1", "0.5", "--all", "--free-joint", "3"], "no closed form with q3"),
])
def test_errors_are_one_line(kinchain_main, argv, message):
    out = kinchain_main(*argv)
    assert out.returncode == 1 and message in out.stderr and out.stderr.count("\n") == 1
