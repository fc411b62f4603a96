"""`kinchain ik`: single poses, --all, --pose-file CSV in and out, errors as one stderr line."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from kinchain import so3
from kinchain.cli import main


def pose_args(T, degrees=False):
    rpy = so3.to_rpy(T[:3, :3], degrees=degrees)
    return ["--xyz", *map(repr, T[:3, 3].tolist()), "--rpy", *map(repr, rpy.tolist())]


def run_json(capsys, argv):
    status = main(argv + ["--json"])
    return status, json.loads(capsys.readouterr().out)


def test_single_pose_json_is_verified_by_fk(capsys, puma):
    q = np.array([0.2, 0.6, -0.3, 0.4, 0.5, 0.1])
    T = puma.fk(q)
    status, out = run_json(capsys, ["ik", "puma560", *pose_args(T)])
    assert status == 0 and out["success"] is True
    T_back = puma.fk(np.array(out["q"]))
    np.testing.assert_allclose(T_back, T, atol=1e-9)
    assert out["position_error"] < 1e-9 and out["rotation_error"] < 1e-9


def test_degrees_and_text_output(capsys, puma):
    q = np.array([0.2, 0.6, -0.3, 0.4, 0.5, 0.1])
    T = puma.fk(q)
    status = main(["ik", "puma560", *pose_args(T, degrees=True), "--deg", "--q0", *map(str, np.rad2deg(q) + 1)])
    text = capsys.readouterr().out
    assert status == 0 and "solved" in text and "deg" in text
    values = [float(line.split("=")[1].split()[0]) for line in text.splitlines() if "=" in line]
    np.testing.assert_allclose(puma.fk(np.deg2rad(values)), T, atol=1e-5)  # 6 printed decimals


@pytest.mark.filterwarnings("ignore::kinchain.robot.serial.JointLimitWarning")  # some branches lie outside
def test_all_solutions(capsys, puma):
    q = np.array([0.2, 0.6, -0.3, 0.4, 0.5, 0.1])
    T = puma.fk(q)
    status, out = run_json(capsys, ["ik", "puma560", *pose_args(T), "--all"])
    assert status == 0
    valid = [s for s in out["solutions"] if s["valid"]]
    assert len(valid) == 8
    for s in valid:
        np.testing.assert_allclose(puma.fk(np.array(s["q"])), T, atol=1e-9)
    assert any(np.allclose(s["q"], q, atol=1e-9) for s in valid)


def test_all_unsupported_chain_is_one_error_line(capsys):
    status = main(["ik", "lecture_arm", "--xyz", "150", "40", "200", "--all"])   # 4 joints: no closed form
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and "robot.ik" in err


def test_position_only_lecture_arm(capsys, lecture_arm):
    p = lecture_arm.fk(np.array([0.3, -0.8, 0.5, 0.2]))[:3, 3]
    status, out = run_json(capsys, ["ik", "lecture_arm", "--xyz", *map(repr, p.tolist()), "--position-only"])
    assert status == 0 and out["success"] is True
    np.testing.assert_allclose(lecture_arm.fk(np.array(out["q"]))[:3, 3], p, atol=1e-9)


def test_unreachable_reports_failure(capsys):
    status = main(["ik", "puma560", "--xyz", "5", "0", "0"])
    out = capsys.readouterr().out
    assert status == 1 and "NOT solved" in out


def test_pose_file_round_trip(tmp_path, capsys, ur5):
    rng = np.random.default_rng(0)
    q = ur5.random_q(6, rng=rng)
    T = ur5.fk(q)
    poses = tmp_path / "poses.csv"
    with open(poses, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["x", "y", "z", "roll", "pitch", "yaw", "note"])
        for Tk in T:
            w.writerow([*map(repr, Tk[:3, 3].tolist()), *map(repr, so3.to_rpy(Tk[:3, :3]).tolist()), "n"])
    out = tmp_path / "out.csv"
    assert main(["ik", "ur5", "--pose-file", str(poses), "-o", str(out)]) == 0
    assert capsys.readouterr().err == f"wrote {out}: 6 of 6 poses solved\n"
    with open(out, newline="") as fh:
        assert fh.readline().startswith("# angles: rad ")
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(ur5.joint_names) + ["success", "position_error", "rotation_error"]
    q_back = np.array([[float(r[nm]) for nm in ur5.joint_names] for r in rows])
    assert all(r["success"] == "1" for r in rows)
    np.testing.assert_allclose(ur5.fk(q_back), T, atol=1e-9)
    # the same file to stdout
    assert main(["ik", "ur5", "--pose-file", str(poses)]) == 0
    assert capsys.readouterr().out.count("\n") == 8   # the unit line, the header, 6 rows


@pytest.mark.parametrize("argv, message", [
    (["ik", "puma560"], "give a pose with --xyz"),
    (["ik", "puma560", "--xyz", "0.4", "0", "0.3", "--q0", "1", "2"], "--q0 needs 6 values; got 2"),
    (["ik", "puma560", "--xyz", "0.4", "0", "0.3", "-o", "x.csv"], "-o/--output applies to --pose-file only"),
    (["ik", "nosuchbot", "--xyz", "0", "0", "0"], "unknown robot 'nosuchbot'"),
])
def test_errors(capsys, argv, message):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_bad_pose_files(tmp_path, capsys):
    missing = tmp_path / "missing.csv"
    missing.write_text("x,y,z,roll,pitch\n1,2,3,4,5\n")
    assert main(["ik", "puma560", "--pose-file", str(missing)]) == 1
    assert "missing yaw" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z,roll,pitch,yaw\n0.1,0.2,0.3,0,0,zero\n")
    assert main(["ik", "puma560", "--pose-file", str(bad)]) == 1
    assert f"{bad} line 2: yaw = 'zero' is not a number." in capsys.readouterr().err
    assert main(["ik", "puma560", "--pose-file", str(bad), "--xyz", "0", "0", "0"]) == 1
    assert "cannot be combined" in capsys.readouterr().err
    assert main(["ik", "puma560", "--pose-file", str(tmp_path / "nope.csv")]) == 1
    assert "nope.csv" in capsys.readouterr().err
