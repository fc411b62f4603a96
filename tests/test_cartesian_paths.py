"""Cartesian paths solve where `robot.ik` solves (issue 17.1): the first pose like robot.ik, then its branch.

Lines between random reachable poses, followed from the robot's default start (``configs["home"]``,
what ``kinchain traj --cartesian`` uses), are checked by FK (independent of the solver) and for
continuity; the CLI case from the issue runs through the command line's ``main`` (`kinchain_main`).
"""

from __future__ import annotations


import numpy as np
import pytest

from kinchain import models, se3, so3, traj

POSITION = [1, 1, 1, 0, 0, 0]


def _lines(robot, count, rng, spread=0.25):
    """`count` pairs (T0, T1): FK of a random configuration inside the middle 80 % of the limits and of a
    nearby one (each joint moved by at most `spread`), so each straight line between them is reachable."""
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    qa = lo + (hi - lo) * rng.uniform(0.1, 0.9, (count, robot.n))
    qb = np.clip(qa + rng.uniform(-spread, spread, qa.shape), lo, hi)
    return robot.fk(qa), robot.fk(qb)


@pytest.mark.parametrize("name, mask", [("puma560", None), ("ur5", None), ("panda", None),
                                        ("lecture_arm", POSITION)])
def test_lines_between_reachable_poses_are_followed_from_the_default_start(name, mask):
    robot = getattr(models, name)()
    rng = np.random.default_rng(17)
    T0, T1 = _lines(robot, 12, rng)
    home = robot.configs["home"]
    solved = 0
    for a, b in zip(T0, T1):
        path = traj.cartesian(a, b, 12)
        res = robot.ik_path(path.T, home, mask=mask, rng=0)
        first = robot.ik(path.T[0], home, mask=mask, rng=0)
        assert bool(res.success[0]) == bool(first.success) and res.success[0]   # the first pose as robot.ik
        ok = np.asarray(res.success)
        T = robot.fk(res.q[ok])
        pos = np.linalg.norm(T[:, :3, 3] - path.T[ok, :3, 3], axis=-1)
        assert pos.max() <= 1e-9 * robot.chain.length_scale
        if mask is None:
            R_err = np.swapaxes(T[:, :3, :3], -1, -2) @ path.T[ok, :3, :3]
            assert np.abs(R_err - np.eye(3)).max() < 1e-8
        assert np.all(robot.within_limits(res.q))
        if ok.all():
            solved += 1
            assert not np.any(res.status == "jump")        # one branch, no hops
            steps = np.abs(np.diff(res.q, axis=0)).max()
            assert steps < 0.5
        else:   # each lost sample says why, checked independently where a closed form exists
            lost = ~ok
            assert set(res.status[lost]) <= {"limit", "singular", "unreachable"}
            if "limit" in set(res.status[lost]):
                q = res.q[lost & (res.status == "limit")]
                near = np.isclose(q, robot.qlim[:, 0], atol=1e-6) | np.isclose(q, robot.qlim[:, 1], atol=1e-6)
                assert near.any(axis=-1).all()
            if mask is None and robot.n == 6:   # unreachable: the line leaves the workspace there
                for k in np.flatnonzero(lost & (res.status == "unreachable")):
                    assert not robot.ik_all(path.T[k]).within_limits.any()
    assert solved >= 10, f"{name}: only {solved} of 12 lines followed to the end"


def test_unreachable_and_limit_samples_are_named():
    arm = models.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.5, 0.3])
    T0 = arm.fk(q0)
    far = traj.cartesian(T0, se3.transl([2.0, 0, 0]) @ T0, 6)     # the last samples beyond the reach
    res = traj.follow(arm, far, q0)
    out = np.flatnonzero(~res.success)
    assert out.size and np.all(res.ik.status[out] == "unreachable")
    for k in out:        # independent: no closed-form solution at all there (limits ignored)
        assert not arm.ik_all(far.T[k]).valid.any()
    line = res.problems()[0]
    assert line.startswith("unreachable (no IK solution)") and f"{out[0]} (t={far.t[out[0]]:g})" in line


ISSUE = ["traj", "puma560", "--cartesian", "--from-pose", "0.5", "0.1", "0.3", "180", "0", "0",
         "--to-pose", "0.4", "-0.2", "0.5", "180", "0", "0", "--deg", "--steps", "5"]


def test_cli_case_from_the_issue(kinchain_main, tmp_path):
    """The issue's command: robot.ik solves the first pose, so the path starts there; the Puma's branch then
    reaches q5's limit at the last sample: one error line naming it, exit 1, no CSV unless --force."""
    puma = models.puma560()
    T = [se3.from_rt(so3.from_rpy([180, 0, 0], degrees=True), p) for p in ([0.5, 0.1, 0.3], [0.4, -0.2, 0.5])]
    path = traj.cartesian(T[0], T[1], 5)
    expected = puma.ik_path(path.T, puma.configs["home"])      # the Python API's verdict
    bad = np.flatnonzero(~expected.success)
    assert puma.ik(path.T[0], puma.configs["home"]).success and expected.success[0]

    out = kinchain_main(*ISSUE, "-o", "path.csv", cwd=tmp_path)
    assert out.returncode == 1 and out.stdout == "" and not (tmp_path / "path.csv").exists()
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("kinchain traj: error: ")
    assert "warning" not in out.stderr and "Traceback" not in out.stderr
    for k in bad:
        assert f"{k} (t={path.t[k]:g})" in out.stderr
    assert "joint limit" in out.stderr and "q5 at its limit" in out.stderr and "--force" in out.stderr

    forced = kinchain_main(*ISSUE, "-o", "path.csv", "--force", cwd=tmp_path)
    assert forced.returncode == 1 and "written anyway" in forced.stderr
    data = np.loadtxt([ln for ln in (tmp_path / "path.csv").read_text().splitlines() if not ln.startswith("#")][1:],
                      delimiter=",", ndmin=2)
    q = np.where(puma.revolute, np.deg2rad(data[:, 1:7]), data[:, 1:7])
    good = np.asarray(expected.success)
    np.testing.assert_allclose(puma.fk(q[good]), path.T[good], atol=1e-9)   # the solved rows reach their poses
    assert np.abs(np.diff(q, axis=0)).max() < 0.5                            # no 120-degree jumps between rows
