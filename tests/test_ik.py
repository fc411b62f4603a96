"""Numerical IK: success only when FK agrees, limits always respected, batches, masks, errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from kinchain import IKResult, Link, SerialRobot, models, se3, so3

ZOO = ["puma560", "ur5", "panda"]


def pose_errors(robot, q, T_target):
    """Independent re-check: position distance and rotation angle of R(q)^T R_target."""
    T = robot.fk(q)
    dp = np.linalg.norm(T[..., :3, 3] - T_target[..., :3, 3], axis=-1)
    M = np.swapaxes(T[..., :3, :3], -1, -2) @ T_target[..., :3, :3]
    v = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    angle = np.arctan2(np.linalg.norm(v, axis=-1) / 2, (np.trace(M, axis1=-2, axis2=-1) - 1) / 2)
    return dp, angle


def check_honest(robot, res, T, tol_pos=1e-9, tol_rot=1e-9):
    """Every reported success is verified by fk here; every q is within limits."""
    assert np.all(robot.within_limits(res.q))
    dp, angle = pose_errors(robot, res.q, T)
    assert np.all(dp[res.success] < tol_pos)
    assert np.all(angle[res.success] < tol_rot)
    np.testing.assert_allclose(res.position_error, dp, atol=1e-12)
    np.testing.assert_allclose(res.rotation_error, angle, atol=1e-12)
    return dp, angle


@pytest.mark.parametrize("name", ZOO)
def test_random_reachable_targets(name):
    robot = getattr(models, name)()
    rng = np.random.default_rng(5)
    q_true = robot.random_q(500, rng=rng)
    T = robot.fk(q_true)
    res = robot.ik(T, rng=rng)
    assert isinstance(res, IKResult)
    assert res.q.shape == (500, robot.n) and res.success.shape == (500,)
    assert res.success.mean() >= 0.995
    check_honest(robot, res, T)
    assert set(res.status[res.success]) == {"ok"}
    assert np.all(res.iterations <= (250 + 1) * 60)  # the documented bound on the work


def test_numpy_backend_agrees_in_validity(puma):
    rng = np.random.default_rng(11)
    T = puma.fk(puma.random_q(40, rng=rng))
    res = puma.ik(T, rng=1, backend="numpy")
    assert res.success.mean() >= 0.95
    check_honest(puma, res, T)
    res_nb = puma.ik(T, rng=1)
    assert res_nb.success.mean() >= 0.95


def test_batch_shapes_and_one_by_one_validity(puma):
    rng = np.random.default_rng(3)
    T = puma.fk(puma.random_q((3, 4), rng=rng))
    res = puma.ik(T, rng=7)
    assert res.q.shape == (3, 4, 6) and res.success.shape == (3, 4) and res.status.shape == (3, 4)
    check_honest(puma, res, T)
    for idx in np.ndindex(3, 4):
        one = puma.ik(T[idx], rng=int(np.ravel_multi_index(idx, (3, 4))))
        assert one.q.shape == (6,) and one.success.shape == ()
        assert bool(one.success) == bool(res.success[idx])
        check_honest(puma, one, T[idx])


def test_reproducible_with_seed_and_inputs_untouched(panda):
    rng = np.random.default_rng(8)
    T = panda.fk(panda.random_q(10, rng=rng))
    keep = T.copy()
    a, b = panda.ik(T, rng=42), panda.ik(T, rng=42)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(T, keep)


def test_warm_start_converges_without_restarts(ur5):
    rng = np.random.default_rng(2)
    q = ur5.random_q(20, rng=rng)
    T = ur5.fk(q)
    res = ur5.ik(T, q0=q + 0.01, rng=0)
    assert np.all(res.success) and np.all(res.restarts_used == 0)
    np.testing.assert_allclose(res.q, q, atol=1e-6)  # converges to the nearby (generating) solution
    check_honest(ur5, res, T)


def test_lecture_arm_position_only(lecture_arm):
    rng = np.random.default_rng(4)
    q = lecture_arm.random_q(50, rng=rng)
    T = lecture_arm.fk(q)
    res = lecture_arm.ik(T, mask=[1, 1, 1, 0, 0, 0], rng=0)
    assert res.success.mean() >= 0.98
    dp, _ = pose_errors(lecture_arm, res.q, T)
    assert np.all(dp[res.success] < 1e-9)  # mm
    assert np.all(lecture_arm.within_limits(res.q))
    # the 4-joint arm cannot reach an arbitrary full 6-D pose: success stays honest
    T_any = se3.transl([150.0, 40.0, 200.0]) @ se3.rotx(0.7) @ se3.roty(0.4)
    full = lecture_arm.ik(T_any, rng=0, restarts=5)
    assert not full.success and full.rotation_error > 1e-3


def test_unreachable_targets_fail_without_raising(puma):
    far = np.stack([se3.transl([3.0, 0.0, 0.5]), se3.transl([0.0, 0.0, -5.0]) @ se3.rotx(1.0)])
    res = puma.ik(far, rng=0, restarts=5)
    assert not res.success.any()
    assert np.all(res.position_error > 1.0)
    assert set(res.status) == {"not_converged"}
    check_honest(puma, res, far)


def test_limits_are_hard():
    arm = SerialRobot([Link(a=1.0, qlim=(0.0, 0.5)), Link(a=1.0, qlim=(0.0, 0.5))])
    T = se3.transl([np.cos(1.0) + np.cos(2.0), np.sin(1.0) + np.sin(2.0), 0.0])
    # both position solutions, (1, 1) and (2, -1), lie outside the limits
    res = arm.ik(T, mask=[1, 1, 0, 0, 0, 0], rng=0, restarts=10)
    assert not res.success
    assert arm.within_limits(res.q)
    free = arm.ik(T, mask=[1, 1, 0, 0, 0, 0], rng=0, restarts=10, joint_limits=False)
    assert free.success
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # free.q is outside qlim on purpose
        dp, _ = pose_errors(arm, free.q, T)
    assert dp < 1e-9


def test_target_at_singularity(puma):
    q_stretch = np.array([0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0])
    if not puma.within_limits(q_stretch):
        q_stretch = puma.configs["home"]
    T = puma.fk(q_stretch)  # the arm straight, wrist aligned: a double singularity
    res = puma.ik(T, rng=0)
    check_honest(puma, res, T)
    beyond = T.copy()
    beyond[:3, 3] *= 1.01  # just out of reach along the stretched direction
    out = puma.ik(beyond, rng=0, restarts=5)
    assert not out.success
    check_honest(puma, out, beyond)


def test_method_auto_uses_closed_form(puma):
    rng = np.random.default_rng(9)
    T = puma.fk(puma.random_q(30, rng=rng))
    res = puma.ik(T, method="auto", rng=0)
    assert np.all(res.success)
    check_honest(puma, res, T)
    assert np.all(res.iterations <= 3)  # started on an exact solution


def test_progress_bar(puma, capsys):
    T = puma.fk(puma.random_q(20, rng=0))
    puma.ik(T, rng=0, progress=True, method="numerical")  # the bar belongs to the numerical solver
    assert "ik" in capsys.readouterr().err


def test_q0_broadcast(puma):
    rng = np.random.default_rng(1)
    q = puma.random_q(5, rng=rng)
    res = puma.ik(puma.fk(q), q0=q, restarts=0)
    assert np.all(res.success) and np.all(res.iterations == 0)
    np.testing.assert_allclose(res.q, q, atol=1e-12)


def test_errors(puma):
    T = puma.fk(np.zeros(6))
    with pytest.raises(ValueError, match=r"`T` must have shape \(\.\.\., 4, 4\); got \(3, 3\)"):
        puma.ik(np.eye(3))
    with pytest.raises(ValueError, match=r"`T` must be finite rigid transforms.*entry \[1\] is not"):
        puma.ik(np.stack([T, 2 * T]))
    bad = T.copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match=r"`T` must be finite rigid transforms.*it is not"):
        puma.ik(bad)
    with pytest.raises(ValueError, match=r"`T` must be finite rigid transforms.*entry \[0\] is not"):
        puma.ik(np.stack([bad]), backend="numpy")
    with pytest.raises(ValueError, match=r"`mask` must be 6 non-negative weights.*got \[0, 0, 0, 0, 0, 0\]"):
        puma.ik(T, mask=[0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"`tol_pos` must be finite and > 0"):
        puma.ik(T, tol_pos=0.0)
    with pytest.raises(ValueError, match=r"`tol_rot` must be finite and > 0"):
        puma.ik(T, tol_rot=-1.0)
    with pytest.raises(TypeError, match=r"`max_iter` must be an int; got float"):
        puma.ik(T, max_iter=10.0)
    with pytest.raises(ValueError, match=r"`restarts` must be >= 0; got -1"):
        puma.ik(T, restarts=-1)
    with pytest.raises(TypeError, match=r"`rng` must be a numpy Generator, an int seed or None; got str"):
        puma.ik(T, rng="seed")
    with pytest.raises(ValueError, match=r"`backend` must be None, 'numba' or 'numpy'; got 'cuda'"):
        puma.ik(T, backend="cuda")
    with pytest.raises(TypeError, match=r"`joint_limits` must be True or False; got str"):
        puma.ik(T, joint_limits="yes")
    with pytest.raises(ValueError, match=r"`q0` must have shape \(n,\) or broadcast to \(2, 6\); got \(3, 6\)"):
        puma.ik(np.stack([T, T]), q0=np.zeros((3, 6)))
    with pytest.raises(ValueError, match=r"`method` must be 'auto', 'analytic' or 'numerical'; got 'fast'"):
        puma.ik(T, method="fast")
    with pytest.raises(ValueError, match=r"`damping` must be finite and > 0"):
        puma.ik(T, damping=0.0)


def test_coupled_general_axis_chain_position_only():
    from test_jacobian import coupled_robot

    robot = coupled_robot(np.random.default_rng(6))  # mimic joint, general axes, a prismatic joint
    rng = np.random.default_rng(2)
    q = rng.uniform(-1, 1, (30, robot.n))
    T = robot.fk(q)
    res = robot.ik(T, mask=[1, 1, 1, 0, 0, 0], rng=0)
    assert res.success.mean() >= 0.9
    dp, _ = pose_errors(robot, res.q, T)
    assert np.all(dp[res.success] < 1e-9)
    numpy = robot.ik(T, mask=[1, 1, 1, 0, 0, 0], rng=0, backend="numpy")
    dp, _ = pose_errors(robot, numpy.q, T)
    assert numpy.success.mean() >= 0.9 and np.all(dp[numpy.success] < 1e-9)


def test_degrees(puma):
    q = np.array([0.2, 0.6, -0.3, 0.4, 0.5, 0.1])
    T = puma.fk(q)
    rad = puma.ik(T, q0=q + 0.05, rng=0)
    deg = puma.ik(T, q0=np.rad2deg(q + 0.05), rng=0, degrees=True)
    np.testing.assert_allclose(deg.q, np.rad2deg(rad.q), atol=1e-9)
    assert bool(deg.success) and deg.position_error == rad.position_error
    path = puma.ik_path(T[None], np.rad2deg(q + 0.05), degrees=True)
    np.testing.assert_allclose(path.q[0], np.rad2deg(q), atol=1e-6)
    with pytest.raises(TypeError, match=r"`degrees` must be True or False; got str"):
        puma.ik(T, degrees="yes")


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_random_robots_never_report_a_false_success(convention):
    from test_jacobian import random_robot

    rng = np.random.default_rng(21)
    for _ in range(3):
        free = random_robot(rng, convention)
        links = [Link(a=lk.a, alpha=lk.alpha, d=lk.d, theta=lk.theta, joint=lk.joint, offset=lk.offset,
                      qlim=(-2.0, 2.0) if lk.joint == "revolute" else (-0.5, 0.5)) for lk in free.links]
        robot = SerialRobot(links, convention=convention, base=free.chain.base, tool=free.chain.tool)
        q = robot.random_q(40, rng=rng)
        T = np.concatenate([robot.fk(q), robot.fk(q[:5]) @ se3.transl([0.0, 0.0, 3.0])])  # + unreachable
        res = robot.ik(T, rng=rng, restarts=40)
        check_honest(robot, res, T)
        assert res.success[:40].mean() >= 0.9
        assert not res.success[40:].any()


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_tool_frame_mask_position_and_approach_direction(puma, backend):
    # 5-D task: position and the tool z axis (approach); rotation about tool z left free
    rng = np.random.default_rng(12)
    q = puma.random_q(30, rng=rng)
    T = puma.fk(q)
    res = puma.ik(T, mask=[1, 1, 1, 1, 1, 0], mask_frame="tool", rng=0, backend=backend)
    assert res.success.mean() >= 0.95
    Tq = puma.fk(res.q[res.success])
    dp = np.linalg.norm(Tq[:, :3, 3] - T[res.success, :3, 3], axis=-1)
    z_cross = np.linalg.norm(np.cross(Tq[:, :3, 2], T[res.success, :3, 2]), axis=-1)
    assert np.all(dp < 1e-9) and np.all(z_cross < 1e-9)
    assert np.all(np.sum(Tq[:, :3, 2] * T[res.success, :3, 2], -1) > 0)
    assert np.all(puma.within_limits(res.q))


def test_lecture_arm_position_plus_one_tool_rotation(lecture_arm):
    rng = np.random.default_rng(13)
    q = lecture_arm.random_q(30, rng=rng)
    T = lecture_arm.fk(q)
    res = lecture_arm.ik(T, mask=[1, 1, 1, 0, 1, 0], mask_frame="tool", rng=0)
    assert res.success.mean() >= 0.95
    Tq = lecture_arm.fk(res.q[res.success])
    rotvec_tool = so3.to_rotvec(np.swapaxes(Tq[:, :3, :3], -1, -2) @ T[res.success, :3, :3])
    assert np.all(np.abs(rotvec_tool[:, 1]) < 1e-9)  # the masked component, about tool y
    assert np.all(np.linalg.norm(Tq[:, :3, 3] - T[res.success, :3, 3], axis=-1) < 1e-9)
    with pytest.raises(ValueError, match=r"`mask_frame` must be 'base' or 'tool'; got 'world'"):
        lecture_arm.ik(T[0], mask_frame="world")


def test_active_set_lets_first_attempts_slide_along_limits(panda):
    # Without the active set (plain clipping) 61% of these first attempts from mid-limits
    # succeeded; NumPy and the kernel must take the same steps (same iteration counts).
    rng = np.random.default_rng(2026)
    T = panda.fk(panda.random_q(300, rng=rng))
    a = panda.ik(T, method="numerical", restarts=0, backend="numba")
    b = panda.ik(T, method="numerical", restarts=0, backend="numpy")
    check_honest(panda, a, T)
    check_honest(panda, b, T)
    assert np.array_equal(a.iterations, b.iterations)
    assert np.array_equal(a.success, b.success)
    assert a.success.mean() >= 0.75


def test_single_target_lean_path_matches_the_general_path(puma):
    q_true = np.array([0.3, -0.6, 0.4, 0.2, 0.5, -0.1])
    T = puma.fk(q_true)
    q0 = q_true + 0.2
    lean = puma.ik(T, q0, method="numerical", rng=3)                      # float64 (4, 4) target and (n,) start
    general = puma.ik(T.tolist(), q0.tolist(), method="numerical", rng=3)  # lists take the validating path
    assert np.array_equal(lean.q, general.q) and lean.iterations == general.iterations
    check_honest(puma, lean, T[None])
    assert lean.q.shape == (6,) and np.ndim(lean.success) == 0
    with pytest.raises(ValueError, match=r"`q` must be finite; got 1 NaN or inf value"):
        puma.ik(T, np.r_[np.nan, q0[1:]])
    with pytest.raises(ValueError, match=r"`q` must be finite; got 1 NaN or inf value"):
        puma.ik(T, np.r_[np.inf, q0[1:]])
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 6\); got \(5,\)"):
        puma.ik(T, q0[:5])


def test_cli_single_pose_never_imports_numba():
    import subprocess
    import sys

    code = ("import sys; from kinchain.cli import main; "
            "rc = main(['ik', 'panda', '--xyz', '0.4', '0.1', '0.5', '--rpy', '180', '0', '0', '--deg']); "
            "print(rc, 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 False"


def test_compile_command_fills_the_cache_and_first_compiles_are_announced(monkeypatch, capsys):
    pytest.importorskip("numba")
    from kinchain.cli import main
    from kinchain.ik import _lm_kernels
    from kinchain.robot import _jit

    assert main(["compile", "-q"]) == 0
    assert capsys.readouterr().out == ""
    K = _lm_kernels.kernels()
    assert _jit.is_cached(K.ik_batch) and _jit.is_cached(K.ik_path)
    # the notice: once per group, only when the cache is cold
    monkeypatch.setattr(_jit, "_ANNOUNCED", set())
    monkeypatch.setattr(_jit, "is_cached", lambda d: False)
    _jit.announce_compile("IK", K.ik_batch, "about 5 s")
    _jit.announce_compile("IK", K.ik_batch, "about 5 s")
    err = capsys.readouterr().err
    assert err.count("kinchain: compiling the Numba IK kernels once") == 1 and "kinchain compile" in err
    monkeypatch.setattr(_jit, "is_cached", lambda d: True)
    _jit.announce_compile("FK", K.ik_batch, "about 2 s")
    assert capsys.readouterr().err == ""


def test_batches_split_over_threads_give_the_same_answers(puma, monkeypatch):
    pytest.importorskip("numba")
    rng = np.random.default_rng(21)
    T = puma.fk(puma.random_q(40, rng=rng))
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    one = puma.ik(T, method="numerical", rng=5)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "3")
    three = puma.ik(T, method="numerical", rng=5)
    assert np.array_equal(one.q, three.q) and np.array_equal(one.iterations, three.iterations)
    check_honest(puma, three, T)


@pytest.mark.parametrize("fname, base, tip", [("xarm7.urdf", "link_base", "link7"),
                                             ("kuka_iiwa.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7")])
def test_trac_ik_protocol_on_7r_urdf_arms(urdf_dir, fname, base, tip):
    # bench/ik_trac.py's protocol on a sample: start at mid-limits, strict check by FK
    from kinchain import load_robot

    arm = load_robot(urdf_dir / fname, base=base, tip=tip)
    assert arm.n == 7 and np.all(arm.revolute)
    T = arm.fk(arm.random_q(60, rng=np.random.default_rng(4)))
    mid = arm.qlim.mean(axis=1)
    res = arm.ik(T, mid, method="numerical", rng=1)
    check_honest(arm, res, T)
    assert res.success.all()
    dp, ang = pose_errors(arm, res.q, T)
    assert np.all(dp < 1e-9) and np.all(ang < 1e-9)


# -- closed form first (method="auto", the default) --------------------------------------------
def _nearest_in_limits(robot, sol, q0):
    """Independent statement of the rule: over every valid in-limit solution and every 2 pi turn of its
    revolute joints that stays inside the limits, the smallest largest joint difference to q0."""
    best = np.full(q0.shape[0], np.inf)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    for i in range(q0.shape[0]):
        for qk in sol.q[i][sol.within_limits[i]]:
            d = np.abs(qk - q0[i])
            for turn in (-2 * np.pi, 2 * np.pi):
                alt = qk + turn
                d = np.where(robot.revolute & (alt >= lo) & (alt <= hi), np.minimum(d, np.abs(alt - q0[i])), d)
            best[i] = min(best[i], d.max())
    return best


def test_closed_form_first_gives_the_nearest_in_limit_solution(puma):
    rng = np.random.default_rng(21)
    q = puma.random_q(30, rng=rng)
    T = puma.fk(q)
    q0 = puma.random_q(30, rng=rng)
    res = puma.ik(T, q0)
    assert np.all(res.success) and np.all(res.iterations == 0)     # no LM step was needed
    check_honest(puma, res, T)
    got = np.abs(res.q - q0).max(axis=-1)
    np.testing.assert_allclose(got, _nearest_in_limits(puma, puma.ik_all(T), q0), atol=1e-12)


def test_numerical_method_can_be_forced(puma):
    T = puma.fk(puma.random_q(10, rng=3))
    res = puma.ik(T, method="numerical", rng=0)
    assert np.all(res.success) and np.all(res.iterations > 0)
    check_honest(puma, res, T)
    np.testing.assert_array_equal(res.q, puma.ik(T, method="numeric", rng=0).q)   # the older spelling


def test_seven_joint_arm_uses_the_closed_form_at_q0s_free_joint(panda):
    rng = np.random.default_rng(22)
    q = panda.random_q(50, rng=rng)
    q = np.clip(q, panda.qlim[:, 0] + 0.05, panda.qlim[:, 1] - 0.05)
    T = panda.fk(q)
    q0 = q + rng.normal(0.0, 0.02, size=q.shape)
    res = panda.ik(T, q0, rng=0)
    assert res.success.mean() == 1.0
    check_honest(panda, res, T)
    closed = res.iterations == 0
    held = closed & (np.abs(res.q[:, 6] - q0[:, 6]) < 1e-12)             # q7 held at q0's value
    # most with q7 at q0's value; where q0's q7 lies outside the pose's self-motion range (no in-limit
    # closed-form solution at that q7) a sweep over q7 or the numerical solver took over, and succeeded
    assert held.mean() > 0.75 and closed.mean() >= held.mean()
    sol = panda.ik_all(T[held], free=q0[held, 6])
    np.testing.assert_allclose(np.abs(res.q[held] - q0[held]).max(axis=-1),
                               _nearest_in_limits(panda, sol, q0[held]), atol=1e-12)
    other = ~held
    if other.any():                     # only targets without an in-limit solution at q0's q7 moved it
        at_q0 = panda.ik_all(T[other], free=q0[other, 6])
        assert not at_q0.within_limits.any()


def test_auto_falls_back_to_the_numerical_solver(puma):
    far = se3.transl([3.0, 0.0, 0.5])                               # no closed-form solution: LM tries, fails
    res = puma.ik(np.stack([puma.fk(puma.configs["ready"]), far]), rng=0, restarts=3)
    assert res.success.tolist() == [True, False]
    assert res.iterations[0] == 0 and res.iterations[1] > 0
    check_honest(puma, res, np.stack([puma.fk(puma.configs["ready"]), far]))


def test_analytic_method_errors(puma, lecture_arm):
    with pytest.raises(NotImplementedError, match=r"it has 4 joints.*robot\.ik"):
        lecture_arm.ik(lecture_arm.fk(np.zeros(4)), method="analytic")
    with pytest.raises(ValueError, match=r"`method='analytic'` solves the full pose; it takes no `mask`"):
        puma.ik(np.eye(4), method="analytic", mask=[1, 1, 1, 0, 0, 0])
    out = puma.ik(se3.transl([3.0, 0.0, 0.5]), method="analytic")
    assert not out.success and out.iterations == 0 and puma.within_limits(out.q)
