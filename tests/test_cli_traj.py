"""`kinchain traj`: CSV/JSON output against the public API and closed forms; errors."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from kinchain import models, se3, so3, traj
from kinchain.cli import main


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def parse_csv(text):
    lines = [line for line in text.strip().splitlines() if not line.startswith("#")]
    return lines[0].split(","), np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)


def test_joint_quintic_csv_on_stdout(capsys):
    status, out, err = run(capsys, "traj", "--from", "0", "1", "--to", "2", "-1", "--steps", "5")
    assert status == 0 and err == ""
    header, data = parse_csv(out)
    assert header == ["t", "q1", "q2", "qd1", "qd2", "qdd1", "qdd2"]
    np.testing.assert_allclose(data[:, 0], np.linspace(0, 1, 5))
    s = 10 * data[:, 0] ** 3 - 15 * data[:, 0] ** 4 + 6 * data[:, 0] ** 5      # jtraj's scaling
    np.testing.assert_allclose(data[:, 1:3], np.outer(1 - s, [0, 1]) + np.outer(s, [2, -1]), atol=1e-15)


def test_deg_converts_revolute_joints_only(capsys):
    robot = models.stanford()
    q0 = np.array([10.0, 20.0, 0.5, 0.0, 30.0, -40.0])
    q1 = np.array([-10.0, 0.0, 0.9, 45.0, 0.0, 0.0])
    status, out, _ = run(capsys, "traj", "stanford", "--from", *map(str, q0), "--to", *map(str, q1),
                         "--deg", "--steps", "7", "--kind", "cubic", "--duration", "2")
    assert status == 0
    mask = robot.revolute
    ref = traj.cubic(np.where(mask, np.deg2rad(q0), q0), np.where(mask, np.deg2rad(q1), q1), 7, duration=2.0)
    _, data = parse_csv(out)
    scale = np.where(mask, 180 / np.pi, 1.0)
    np.testing.assert_allclose(data[:, 1:7], ref.q * scale, atol=1e-12)
    np.testing.assert_allclose(data[:, 7:13], ref.qd * scale, atol=1e-12)
    np.testing.assert_allclose(data[[0, -1], 1:7], [q0, q1], atol=1e-12)


def test_trapezoidal_with_limits_to_json_file(capsys, tmp_path):
    path = tmp_path / "move.json"
    status, out, _ = run(capsys, "traj", "lecture_arm", "--from", "home", "--to", "shown", "--kind", "trapezoidal",
                         "--vmax", "1.0", "--amax", "2.0", "--steps", "11", "-o", str(path))
    assert status == 0 and out == ""
    doc = json.loads(path.read_text())
    D = np.pi / 2                                     # joint 2 moves 90 degrees
    assert doc["t"][-1] == pytest.approx(D / 1.0 + 1.0 / 2.0)
    assert doc["joint_names"] == list(models.lecture_arm().joint_names) and doc["units"] == "rad"
    assert np.max(np.abs(doc["qd"])) <= 1.0 and np.max(np.abs(doc["qdd"])) <= 2.0
    # only joint 2 moves (0 -> -90 deg): blends of tb = V / A = 0.5 s at 2 rad/s^2, cruise at 1 rad/s
    t, q2, T = np.array(doc["t"]), np.array(doc["q"])[:, 1], D / 1.0 + 1.0 / 2.0
    want = -np.where(t < 0.5, t ** 2, np.where(t > T - 0.5, D - (T - t) ** 2, t - 0.25))
    np.testing.assert_allclose(q2, want, atol=1e-9)
    np.testing.assert_allclose(np.array(doc["q"])[:, [0, 2, 3]], 0.0, atol=0)


def test_csv_file_and_json_stdout_agree(capsys, tmp_path):
    argv = ["traj", "--from", "0", "--to", "1", "--kind", "trapezoidal", "--steps", "9", "--duration", "3"]
    assert run(capsys, *argv, "-o", str(tmp_path / "a.csv"))[0] == 0
    _, data = parse_csv((tmp_path / "a.csv").read_text())
    status, out, _ = run(capsys, *argv, "--json")
    doc = json.loads(out)
    np.testing.assert_allclose(data[:, 1], np.array(doc["q"])[:, 0], atol=0)
    np.testing.assert_allclose(data[:, 0], doc["t"], atol=0)


def test_cartesian_without_robot(capsys):
    status, out, _ = run(capsys, "traj", "--cartesian", "--from-pose", "0", "0", "0", "0", "0", "0",
                         "--to-pose", "1", "2", "3", "10", "20", "30", "--deg", "--steps", "6", "--scaling", "quintic")
    assert status == 0
    header, data = parse_csv(out)
    assert header[:4] == ["t", "x", "y", "z"] and header[-1] == "wz" and len(header) == 19
    T1 = se3.from_rt(so3.from_rpy([10, 20, 30], degrees=True), [1, 2, 3])
    np.testing.assert_allclose(data[-1, 4:13].reshape(3, 3), T1[:3, :3], atol=1e-15)
    np.testing.assert_allclose(data[:, 1:4], np.outer(data[:, 1], [1, 2, 3]), atol=1e-12)   # straight line
    ref = traj.cartesian(np.eye(4), T1, 6, scaling="quintic")
    np.testing.assert_allclose(data[:, 16:19], np.rad2deg(ref.w), atol=1e-10)   # --deg: w in deg/s
    assert out.startswith("# angles: deg (w in deg/s)\n")


def test_cartesian_with_robot_follows_by_ik(capsys):
    robot = models.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.5, 0.3])
    T0 = robot.fk(q0)
    xyz0, rpy = T0[:3, 3], so3.to_rpy(T0[:3, :3])
    T1 = se3.transl([0.0, 0.05, 0.0]) @ T0
    argv = ["traj", "puma560", "--cartesian", "--from-pose", *(repr(float(x)) for x in [*xyz0, *rpy]),
            "--to-pose", *(repr(float(x)) for x in [*T1[:3, 3], *rpy]), "--steps", "11",
            "--q0", *(repr(float(x)) for x in q0)]
    status, out, err = run(capsys, *argv)
    assert status == 0, err
    _, data = parse_csv(out)
    want = traj.cartesian(T0, T1, 11).T
    np.testing.assert_allclose(robot.fk(data[:, 1:7]), want, atol=1e-6)


@pytest.mark.parametrize("argv, match", [
    (["--from", "0", "1", "--to", "1"], "`--to` must have 2 values like `--from`"),
    (["lecture_arm", "--from", "0", "0", "--to", "1", "1"], "`--from` must be 4 joint values for lecture_arm"),
    (["lecture_arm", "--from", "home", "--to", "0", "0", "0", "4"], "`--to` is outside the joint limits"),
    (["lecture_arm", "--from", "nowhere", "--to", "home"], "configuration name \\(home, shown\\)"),
    (["--to", "1"], "`--from` and `--to` are required"),
    (["--from", "0", "--to", "1", "--vmax", "1"], "apply to --kind trapezoidal only"),
    (["--from", "0", "0", "--to", "1", "1", "--kind", "trapezoidal", "--vmax", "1", "2", "3"], "`--vmax` takes 1 or 2"),
    (["--from", "0", "--to", "1", "-o", "x.txt"], "`-o` must end in .csv or .json"),
    (["--from", "0", "--to", "1", "--duration", "-1"], "`duration` must be finite and > 0"),
    (["--from", "0", "--to", "1", "--steps", "1"], "number of steps must be >= 2"),
    (["--from", "0", "--to", "5", "--kind", "trapezoidal", "--duration", "1", "--vmax", "1"], "`vmax` is too small"),
    (["--cartesian", "--from-pose", "0", "0", "0", "0", "0", "0"], "needs `--from-pose X Y Z R P Y` and `--to-pose"),
    (["nosuchbot", "--from", "0", "--to", "1"], "unknown robot 'nosuchbot'"),
])
def test_errors_are_one_line(capsys, argv, match):
    status, out, err = run(capsys, "traj", *argv)
    assert status == 1 and out == ""
    assert len(err.strip().splitlines()) == 1
    import re
    assert re.search(match, err), err
