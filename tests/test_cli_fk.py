"""`kinchain fk`, `kinchain show`, `kinchain robots`: output against the lecture and the API."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from kinchain import models
from kinchain.cli import main
from kinchain.cli._common import resolve_robot

NUMBER = r"-?\d+(?:\.\d+)?"


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def matrix_after(label, text):
    """The four rows printed after `label` as a (4, 4) array."""
    lines = text.splitlines()
    start = lines.index(label) + 1
    return np.array([[float(x) for x in line.split()] for line in lines[start:start + 4]])


def test_fk_reproduces_every_lecture_case(capsys, lecture):
    for case in lecture["toy_arm"]["cases"]:
        status, out, err = run(capsys, "fk", "lecture_arm", *[str(v) for v in case["q"]], "--deg")
        assert status == 0 and err == ""
        # the slide's 4-decimal printout, digit for digit
        np.testing.assert_allclose(matrix_after("T6 =", out), case["T"], rtol=0, atol=1e-9)


def test_fk_prints_the_end_point_like_the_matlab_session(capsys):
    status, out, _ = run(capsys, "fk", "lecture_arm", "15", "-75", "15", "15", "--deg")
    assert out.splitlines()[0] == "lecture_arm: q1 = 15, q2 = -75, q3 = 15, q4 = 15 (deg)"
    match = re.search(rf"end point in the base frame \(mm\): \[({NUMBER}) ({NUMBER}) ({NUMBER}) 1\]", out)
    assert match, out
    # "Punkt koordinaten (in K50): [-157 -13 380 1]"
    np.testing.assert_array_equal(np.round([float(g) for g in match.groups()]), [-157, -13, 380])


def test_fk_radians_and_configuration_names(capsys, lecture):
    shown = lecture["toy_arm"]["cases"][1]
    assert shown["q"] == [0, -90, 0, 0]
    _, by_name, _ = run(capsys, "fk", "lecture_arm", "shown")
    _, by_rad, _ = run(capsys, "fk", "lecture_arm", "0", str(-math.pi / 2), "0", "0")
    np.testing.assert_allclose(matrix_after("T6 =", by_name), shown["T"], atol=1e-9)
    np.testing.assert_allclose(matrix_after("T6 =", by_rad), shown["T"], atol=1e-9)


def test_fk_json(capsys, lecture):
    case = lecture["toy_arm"]["cases"][3]
    status, out, _ = run(capsys, "fk", "lecture_arm", *[str(v) for v in case["q"]], "--deg", "--json")
    data = json.loads(out)
    assert status == 0 and data["robot"] == "lecture_arm" and data["unit"] == "mm"
    np.testing.assert_allclose(data["q"], case["q"], atol=1e-12)    # --deg: degrees, and the JSON says so
    assert data["degrees"] is True
    np.testing.assert_allclose(data["T"], case["T"], atol=5.01e-5)
    np.testing.assert_allclose(data["point"], np.array(data["T"])[:3, 3], atol=0)
    assert "frames" not in data


def test_fk_all_prints_every_frame(capsys):
    arm = models.lecture_arm()
    q = arm.configs["shown"]
    _, out, _ = run(capsys, "fk", "lecture_arm", "shown", "--all")
    frames = arm.fk_all(q)
    np.testing.assert_allclose(matrix_after("T0 (base) =", out), frames[0], atol=5e-5)
    for i in (1, 2, 3):
        np.testing.assert_allclose(matrix_after(f"T{i} =", out), frames[i], atol=5e-5)
    np.testing.assert_allclose(matrix_after("T4 (T6) =", out), arm.fk(q), atol=5e-5)
    _, out, _ = run(capsys, "fk", "lecture_arm", "shown", "--all", "--json")
    np.testing.assert_allclose(json.loads(out)["frames"], frames, atol=1e-12)


def test_fk_outside_limits_warns_in_one_line(capsys):
    status, out, err = run(capsys, "fk", "lecture_arm", "200", "0", "0", "0", "--deg")
    assert status == 0 and "T6 =" in out
    assert err == ("kinchain fk: warning: `q` is outside the joint limits `qlim` of lecture_arm; "
                   "the pose is computed anyway (see `within_limits`).\n")


@pytest.mark.parametrize("argv, message", [
    (["fk", "lecture_arm", "1", "2", "3"], r"Q must be 4 joint values for lecture_arm \(q1, q2, q3, q4\); got 3\."),
    (["fk", "lecture_arm", "1", "2", "x", "4"], r"Q must be 4 numbers or a configuration name \(home, shown\); "
                                                r"got '1 2 x 4'\."),
    (["fk", "lecture_arm", "nan", "0", "0", "0"], r"Q must be finite numbers; got 'nan 0 0 0'\."),
    (["fk", "no_such_arm", "0"], r"unknown robot 'no_such_arm': give a model name \(lecture_arm, "),
    (["show", "missing.yaml"], r"robot file 'missing.yaml' does not exist\."),
])
def test_errors_are_one_line_without_traceback(capsys, argv, message):
    status, out, err = run(capsys, *argv)
    assert status == 1 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert re.match(rf"kinchain {argv[0]}: error: {message}", err), err


def test_show_lecture_arm(capsys):
    status, out, _ = run(capsys, "show", "lecture_arm")
    lines = out.splitlines()
    assert status == 0
    assert lines[0] == ("lecture_arm: 4 joints, standard DH (A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)), "
                        "lengths in mm")
    assert lines[1].split() == ["joint", "name", "type", "a", "[mm]", "alpha", "[deg]", "d", "[mm]", "theta",
                                "[deg]", "offset", "limits"]
    # the slide's DH table: a = 20, 160, 0, 0; alpha = -90, 0, 90, 0; d = 100, 0, 28, 250
    table = [line.split() for line in lines[2:6]]
    assert [row[3:6] for row in table] == [["20", "-90", "100"], ["160", "0", "0"], ["0", "90", "28"],
                                           ["0", "0", "250"]]
    assert all(row[2] == "revolute" and row[-4:] == ["-180", "..", "180", "deg"] for row in table)
    assert "  shown  [0 -90 0 0]" in lines and "base: identity" in lines


def test_show_and_fk_of_a_robot_file(capsys, tmp_path):
    path = tmp_path / "slider.yaml"
    path.write_text("name: slider\nconvention: modified\nunit: mm\nangles: deg\nlinks:\n"
                    "  - {a: 0, alpha: 0, d: 0, theta: 0, joint: revolute, qlim: [-90, 90]}\n"
                    "  - {a: 100, alpha: 90, d: 0, theta: 0, joint: prismatic, offset: 5, qlim: [0, 50]}\n"
                    "configs: {home: [0, 10]}\n")
    status, out, _ = run(capsys, "show", str(path))
    assert status == 0 and "slider: 2 joints, modified DH (A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d))" in out
    assert re.search(r"2\s+q2\s+prismatic\s+100\s+90\s+0\s+0\s+5 mm\s+0 \.\. 50 mm", out), out
    assert "  home  [0 10]" in out
    # q1 = 90 deg about z0, then Rx(90) Tx(100) and 10 + 5 mm along the new z: x = 0, y = 100, z = 0 ...
    _, out, _ = run(capsys, "fk", str(path), "90", "10", "--deg", "--json")
    T = np.array(json.loads(out)["T"])
    ca = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    np.testing.assert_allclose(T[:3, :3], ca, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0, 100, 0] + ca[:, 2] * 15, atol=1e-12)


def test_show_prints_theta_and_offset_in_degrees(capsys, tmp_path):
    # the file's own numbers (deg) must come back in the theta and offset columns
    path = tmp_path / "tilted.yaml"
    path.write_text("name: tilted\nconvention: standard\nunit: m\nangles: deg\nlinks:\n"
                    "  - {a: 0.5, alpha: 45, d: 0.1, theta: 30, joint: revolute, offset: -15}\n"
                    "  - {a: 0, alpha: 0, d: 0, theta: -60, joint: prismatic, qlim: [0, 1]}\n")
    status, out, _ = run(capsys, "show", str(path))
    assert status == 0
    assert re.search(r"1\s+q1\s+revolute\s+0\.5\s+45\s+0\.1\s+30\s+-15 deg\s+none", out), out
    assert re.search(r"2\s+q2\s+prismatic\s+0\s+0\s+0\s+-60\s+0 m\s+0 \.\. 1 m", out), out


def test_show_and_robots_json(capsys, lecture, urdf_dir):
    status, out, _ = run(capsys, "show", "lecture_arm", "--json")
    data = json.loads(out)
    assert status == 0 and data["name"] == "lecture_arm" and data["unit"] == "mm" and data["n"] == 4
    rows = lecture["toy_arm"]["dh"]   # the slide's table, alpha in deg
    np.testing.assert_allclose([[lk["a"], lk["alpha"], lk["d"]] for lk in data["links"]],
                               [[r["a"], math.radians(r["alpha"]), r["d"]] for r in rows], atol=1e-15)
    np.testing.assert_allclose(data["configs"]["shown"], np.radians([0, -90, 0, 0]), atol=1e-15)
    np.testing.assert_allclose(data["base"], np.eye(4), atol=0)
    status, out, _ = run(capsys, "show", str(urdf_dir / "double_pendulum.urdf"), "--json")
    data = json.loads(out)
    assert data["links"] is None and data["convention"] is None and data["qlim"] == [[None, None]] * 2
    status, out, _ = run(capsys, "robots", "--json")
    listed = json.loads(out)
    assert status == 0 and tuple(r["name"] for r in listed) == _listed_names()
    for row in listed:
        if row["joints"] is not None:
            assert row["joints"] == getattr(models, row["name"])().n


def _listed_names():
    """models.names() as ROBOT words: planar(n) is the word planarN (README, --help)."""
    return tuple(nm + "N" if nm == "planar" else nm for nm in models.names())


def test_show_urdf_chain(capsys, urdf_dir):
    status, out, _ = run(capsys, "show", str(urdf_dir / "double_pendulum.urdf"))
    assert status == 0 and "2 joints, general chain (no DH table), lengths in m" in out
    assert re.search(r"2\s+joint2\s+revolute\s+\[1 0 0\]\s+none", out), out


def test_robots_lists_the_zoo(capsys):
    status, out, _ = run(capsys, "robots")
    lines = out.splitlines()
    assert status == 0 and lines[0].split()[:4] == ["name", "joints", "convention", "unit"]
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert tuple(rows) == _listed_names()
    for name, row in rows.items():
        # every listed word is a ROBOT the commands accept (planarN with a number for N)
        robot = resolve_robot(name.replace("N", "5") if row[1] == "N" else name)
        assert row[1:4] == ["N" if name == "planarN" else str(robot.n), robot.convention, robot.unit]
        assert len(" ".join(row[4:])) > 10
        if row[1] == "N":
            assert robot.n == 5


def test_fk_command_does_not_load_numba():
    code = ("import sys; from kinchain.cli import main; "
            "main(['fk', 'lecture_arm', '15', '-75', '15', '15', '--deg']); print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "-157.0575" in out and out.splitlines()[-1] == "False"
