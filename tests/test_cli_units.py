"""Units travel with the numbers (issue 17 item 4), through the command line's ``main`` (`kinchain_main`).

One rule for every command: angles in degrees exactly when --deg is given, and the JSON says
``"degrees": true``; CSV files start with a ``# angles: deg|rad`` line that `kinchain view --traj` reads.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinchain import models, se3, so3

Q_DEG = ["10", "-20", "30", "-40", "50", "-60"]


def _json(kinchain_main, *args):
    res = kinchain_main(*args, "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def _rad(*deg):
    return [repr(float(np.deg2rad(float(v)))) for v in deg]


RPY = ["170", "10", "20"]
CASES = {   # (argv with degrees, the same in radians, the JSON key holding angles)
    "fk": (["fk", "puma560", *Q_DEG], ["fk", "puma560", *_rad(*Q_DEG)], "q"),
    "euler": (["euler", "ZYX", "10", "20", "30"], ["euler", "ZYX", *_rad(10, 20, 30)], "angles"),
    "quat": (["quat", "0.9", "0.1", "0.3", "0.2"], ["quat", "0.9", "0.1", "0.3", "0.2"], "rpy"),
    "traj": (["traj", "puma560", "--from", *Q_DEG, "--to", "home", "--steps", "4"],
             ["traj", "puma560", "--from", *_rad(*Q_DEG), "--to", "home", "--steps", "4"], "q"),
    "ik": (["ik", "puma560", "--xyz", "0.5", "0.1", "0.3", "--rpy", *RPY],
           ["ik", "puma560", "--xyz", "0.5", "0.1", "0.3", "--rpy", *_rad(*RPY)], "q"),
}


@pytest.mark.parametrize("command", list(CASES))
def test_json_angles_in_degrees_exactly_with_deg(kinchain_main, command):
    """Radians without --deg, degrees with it (same motion), and "degrees" says which."""
    deg_argv, rad_argv, key = CASES[command]
    deg = _json(kinchain_main, *deg_argv, "--deg")
    rad = _json(kinchain_main, *rad_argv)
    assert deg["degrees"] is True and rad["degrees"] is False
    np.testing.assert_allclose(np.deg2rad(np.array(deg[key], dtype=float)), np.array(rad[key], dtype=float),
                               atol=1e-9)


def test_fk_json_deg_against_the_library(kinchain_main):
    puma = models.puma560()
    data = _json(kinchain_main, "fk", "puma560", *Q_DEG, "--deg")
    np.testing.assert_allclose(data["q"], [float(v) for v in Q_DEG], atol=1e-12)
    np.testing.assert_allclose(data["T"], puma.fk([float(v) for v in Q_DEG], degrees=True), atol=1e-12)


def test_traj_csv_records_its_unit_and_view_reads_it(kinchain_main, tmp_path):
    from kinchain import traj
    csv = tmp_path / "move.csv"
    res = kinchain_main("traj", "puma560", "--from", "home", "--to", *Q_DEG, "--deg", "--steps", "7", "-o", csv)
    assert res.returncode == 0, res.stderr
    first = csv.read_text().splitlines()[0]
    assert first.startswith("# angles: deg ")
    page = tmp_path / "p.html"
    # no --deg here: the file says degrees, and that is what counts
    res = kinchain_main("view", "puma560", "--traj", csv, "-o", page)
    assert res.returncode == 0, res.stderr
    want = traj.quintic(np.zeros(6), np.deg2rad([float(v) for v in Q_DEG]), 7)
    np.testing.assert_allclose(_blob(page)["trajectory"]["q"], want.q, atol=1e-12)
    # the same in rad, read back the same
    rad = tmp_path / "rad.csv"
    assert kinchain_main("traj", "puma560", "--from", "home", "--to",
                        *_rad(*Q_DEG), "--steps", "7", "-o", rad).returncode == 0
    assert rad.read_text().startswith("# angles: rad ")
    assert kinchain_main("view", "puma560", "--traj", rad, "--deg", "-o", page).returncode == 0
    np.testing.assert_allclose(_blob(page)["trajectory"]["q"], want.q, atol=1e-12)


def _blob(page):
    import re
    m = re.search(r'<script type="application/json" id="kc-data">(.*?)</script>', page.read_text(), re.DOTALL)
    assert m, "no data blob in the page"
    return json.loads(m.group(1))


def test_view_refuses_a_trajectory_far_outside_the_limits(kinchain_main, tmp_path):
    """A CSV in degrees without its unit line, read as radians: one line naming the file line and joint."""
    csv = tmp_path / "old.csv"
    rows = np.column_stack([[0.0, 0.5, 1.0], np.zeros((3, 6)), np.zeros((3, 12))])
    rows[1:, 2] = [-40.0, -20.0]                         # q2 in degrees
    header = "t," + ",".join(f"{k}{i + 1}" for k in ("q", "qd", "qdd") for i in range(6))
    np.savetxt(csv, rows, delimiter=",", header=header, comments="")
    res = kinchain_main("view", "puma560", "--traj", csv, "-o", tmp_path / "p.html")
    assert res.returncode == 1 and not (tmp_path / "p.html").exists()
    lo, hi = np.rad2deg(models.puma560().qlim[1])
    assert res.stderr.splitlines() == [
        f"kinchain view: error: --traj '{csv}' line 3: q2 = -2292 deg is far outside its limits "
        f"[{lo:.4g}, {hi:.4g}] deg (the file does not say its angle unit: pass --deg if it is in degrees, "
        "leave it out if in rad; 2 of 3 rows are)."]
    assert kinchain_main("view", "puma560", "--traj", csv, "--deg", "-o", tmp_path / "p.html").returncode == 0


def _pose_rows(robot, q):
    """x, y, z, roll, pitch, yaw (deg) of the tool poses at `q`."""
    T = robot.fk(q)
    return [[*map(float, Tk[:3, 3]), *map(float, so3.to_rpy(Tk[:3, :3], degrees=True))] for Tk in T]


def test_pose_file_errors_in_the_users_terms(kinchain_main, tmp_path):
    poses = tmp_path / "poses.csv"
    poses.write_text("x,y,z,roll,pitch,yaw\n0.5,0.1,0.3,3.1,0,0\n0.5,nan,0.3,0,0,0\n")
    res = kinchain_main("ik", "puma560", "--pose-file", "poses.csv", cwd=tmp_path)
    assert res.returncode == 1 and res.stdout == ""
    assert res.stderr.splitlines() == ["kinchain ik: error: poses.csv line 3: y = nan; poses must be finite "
                                       "numbers."]
    poses.write_text("x,y,z,roll,pitch,yaw\n0.5,0.1,0.3,3.1,0,0\n0.5,0.3\n")
    res = kinchain_main("ik", "puma560", "--pose-file", "poses.csv", cwd=tmp_path)
    assert res.stderr.splitlines() == ["kinchain ik: error: poses.csv line 3: no value for z (the header names "
                                       "6 columns)."]
    res = kinchain_main("ik", "puma560", "--pose-file", "nope.csv", cwd=tmp_path)
    assert res.returncode == 1
    assert res.stderr.splitlines() == ["kinchain ik: error: pose file 'nope.csv' does not exist."]


def test_pose_file_with_unreachable_rows_says_how_many(kinchain_main, tmp_path):
    puma = models.puma560()
    rows = _pose_rows(puma, puma.random_q(3, rng=4))
    rows[1][:3] = [3.0, 0.0, 0.0]                         # 3 m away: out of reach
    poses = tmp_path / "poses.csv"
    poses.write_text("x,y,z,roll,pitch,yaw\n" + "\n".join(",".join(map(repr, r)) for r in rows) + "\n")
    res = kinchain_main("ik", "puma560", "--pose-file", "poses.csv", "--deg", cwd=tmp_path)
    assert res.returncode == 0
    assert res.stderr.splitlines() == ["kinchain ik: 1 of 3 poses not solved (poses.csv line 3)"]
    lines = res.stdout.splitlines()
    assert lines[0].startswith("# angles: deg ") and lines[1].startswith(",".join(puma.joint_names))
    got = np.array([[float(v) for v in line.split(",")[:6]] for line in lines[2:]])
    ok = [line.split(",")[6] == "1" for line in lines[2:]]
    assert ok == [True, False, True]
    T = se3.from_rt(so3.from_rpy(np.array(rows)[:, 3:], degrees=True), np.array(rows)[:, :3])
    np.testing.assert_allclose(puma.fk(got[[0, 2]], degrees=True), T[[0, 2]], atol=1e-9)
