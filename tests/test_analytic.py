"""robot.ik_all: closed-form IK families (Pieper, UR family, planar), checked against FK.

Independent references: forward kinematics of the returned q (every valid
solution must reproduce the target), the generating q (it must be among the
solutions), the known solution counts (8 for a generic Puma / UR pose), and
robotics-toolbox conventions for the labels are checked in bench/ik_analytic.py.
"""

from __future__ import annotations

import numpy as np
import pytest

import kinchain
from kinchain import Link, SerialRobot, models, se3
from kinchain.ik import analytic
from kinchain.robot.chain import Chain

TOL = 1e-9
# solutions are unfiltered by limits, so re-checking them with robot.fk may warn
pytestmark = pytest.mark.filterwarnings("ignore:`q` is outside the joint limits")


def _rand_q(robot, rng, count, lo=-np.pi, hi=np.pi):
    lower = np.maximum(robot.qlim[:, 0], lo)
    upper = np.minimum(robot.qlim[:, 1], hi)
    return rng.uniform(lower, upper, size=(count, robot.n))


def _joint_distance(robot, q_sol, q):
    """Largest joint difference per slot, revolute joints modulo 2 pi; (..., k)."""
    diff = q_sol - q[..., None, :]
    diff = np.where(robot.revolute, np.angle(np.exp(1j * diff)), diff)
    return np.nanmax(np.abs(diff), axis=-1) if np.any(np.isfinite(diff)) else np.full(diff.shape[:-1], np.inf)


def _check_fk(robot, T, sol):
    """Every valid solution reproduces its target T (independent FK)."""
    ref = np.broadcast_to(T[..., None, :, :], sol.q.shape[:-1] + (4, 4))[sol.valid]
    T_sol = robot.fk(sol.q[sol.valid])
    np.testing.assert_allclose(T_sol[..., :3, 3], ref[..., :3, 3], atol=TOL * sol.length_scale, rtol=0)
    np.testing.assert_allclose(T_sol[..., :3, :3], ref[..., :3, :3], atol=2 * TOL, rtol=0)


def _check_solutions(robot, q, sol):
    """Valid solutions reproduce T (independent FK); the generating q is among them."""
    T = robot.fk(q)
    got = sol.q[sol.valid]
    assert got.size and np.all(np.isfinite(got))
    T_sol = robot.fk(got)
    T_ref = np.broadcast_to(T[:, None], sol.q.shape[:-1] + (4, 4))[sol.valid]
    scale = sol.length_scale
    np.testing.assert_allclose(T_sol[..., :3, 3], T_ref[..., :3, 3], atol=TOL * scale, rtol=0)
    np.testing.assert_allclose(T_sol[..., :3, :3], T_ref[..., :3, :3], atol=2 * TOL, rtol=0)
    assert np.all(np.isnan(sol.q[~sol.valid]))
    diff = np.where(sol.valid, _joint_distance(robot, np.where(sol.valid[..., None], sol.q, 1e9), q), np.inf)
    assert np.all(diff.min(axis=-1) < 1e-6), f"generating q missing for {np.sum(diff.min(axis=-1) >= 1e-6)} poses"


def _distinct(robot, sol):
    """Number of pairwise-distinct valid solutions per pose (revolute modulo 2 pi)."""
    q = sol.q
    diff = q[..., :, None, :] - q[..., None, :, :]
    diff = np.where(robot.revolute, np.angle(np.exp(1j * diff)), diff)
    same = np.nanmax(np.abs(diff), axis=-1) < 1e-6
    k = q.shape[-2]
    earlier = np.tril(np.ones((k, k), dtype=bool), -1)
    dup = np.any(same & earlier, axis=-1)
    return np.count_nonzero(sol.valid & ~dup, axis=-1)


def _puma_mdh():
    """Craig's Puma 560 (modified DH, same geometry class: spherical wrist, axes 1, 2 intersect)."""
    h = np.pi / 2
    rows = [(0, 0, 0), (-h, 0, 0), (0, 0.4318, 0.15005), (-h, 0.0203, 0.4318), (h, 0, 0), (-h, 0, 0)]
    return SerialRobot([Link(alpha=al, a=a, d=d) for al, a, d in rows], convention="modified", name="puma_mdh")


def _random_pieper(rng):
    """Random standard-DH arm with a spherical wrist and general axes 1-3 (the quartic case)."""
    a = rng.uniform(0.1, 0.5, 3) * rng.choice([-1, 1], 3)
    d = rng.uniform(0.05, 0.4, 4) * rng.choice([-1, 1], 4)
    al = rng.uniform(0.3, 2.8, 5) * rng.choice([-1, 1], 5)
    links = [Link(a=a[0], d=d[0], alpha=al[0], offset=rng.uniform(-1, 1)), Link(a=a[1], d=d[1], alpha=al[1]),
             Link(a=a[2], d=d[2], alpha=al[2]), Link(d=d[3], alpha=al[3]), Link(alpha=al[4]),
             Link(d=rng.uniform(0.0, 0.2), a=rng.uniform(0.0, 0.1))]
    tool = se3.from_rt(p=rng.uniform(-0.1, 0.1, 3)) @ se3.rotx(rng.uniform(-1, 1))
    return SerialRobot(links, tool=tool, base=se3.rotz(rng.uniform(-1, 1)) @ se3.transl(rng.uniform(-1, 1, 3)))


def _random_stanford_like(rng):
    """Random arm with axes 1, 2 meeting, a prismatic joint 3 and a spherical wrist (modified DH)."""
    al = rng.uniform(0.4, 2.7, 5) * rng.choice([-1, 1], 5)
    links = [Link(d=rng.uniform(0.1, 0.4)), Link(alpha=al[0], d=rng.uniform(-0.2, 0.2)),
             Link(alpha=al[1], a=rng.uniform(-0.2, 0.2), theta=rng.uniform(-1, 1), joint="prismatic",
                  offset=0.3, qlim=(0.0, 1.0)),
             Link(alpha=al[2], a=rng.uniform(-0.1, 0.1), d=rng.uniform(-0.1, 0.1)), Link(alpha=al[3]),
             Link(alpha=al[4], d=rng.uniform(0.0, 0.1))]
    return SerialRobot(links, convention="modified", tool=se3.transl([0.0, 0.0, rng.uniform(0.0, 0.2)]))


def _random_ur_like(rng):
    """Random standard-DH arm with axes 2-4 parallel and axes 5, 6 intersecting."""
    sgn = rng.choice([-1, 1], 6)
    al = rng.uniform(0.4, 2.7, 3) * rng.choice([-1, 1], 3)
    links = [Link(d=0.1 * sgn[0] + rng.uniform(-0.05, 0.05), a=rng.uniform(-0.1, 0.1), alpha=al[0]),
             Link(a=sgn[1] * rng.uniform(0.3, 0.6), d=rng.uniform(-0.1, 0.1)),
             Link(a=sgn[2] * rng.uniform(0.3, 0.6), d=rng.uniform(-0.1, 0.1)),
             Link(d=sgn[3] * rng.uniform(0.05, 0.2), a=rng.uniform(-0.1, 0.1), alpha=al[1]),
             Link(d=sgn[4] * rng.uniform(0.05, 0.2), alpha=al[2], offset=rng.uniform(-1, 1)),
             Link(d=sgn[5] * rng.uniform(0.05, 0.2), a=rng.uniform(-0.05, 0.05))]
    base = se3.rotx(rng.uniform(-1, 1)) @ se3.transl(rng.uniform(-0.5, 0.5, 3))
    return SerialRobot(links, base=base, tool=se3.transl(rng.uniform(-0.1, 0.1, 3)) @ se3.roty(0.3))


def _flipped_axes(robot):
    """Same structure, compiled by hand: joints 2 and 5 turn about -z (as a URDF might say)."""
    ch = robot.chain
    axis = ch.axis.copy()
    axis[[1, 4]] *= -1
    chain = Chain(base=ch.base, pre=ch.pre, axis=axis, prismatic=ch.prismatic, qoffset=ch.qoffset,
                  post=ch.post, tool=ch.tool)
    return SerialRobot.from_chain(chain, qlim=robot.qlim, name=robot.name + "_flipped")


CASES = {
    "puma560": (models.puma560, "pieper", 8),
    "puma_mdh": (_puma_mdh, "pieper", 8),
    "puma_flipped": (lambda: _flipped_axes(models.puma560()), "pieper", 8),
    "stanford": (models.stanford, "pieper", 8),
    "ur5": (models.ur5, "parallel3", 8),
    "ur10": (models.ur10, "parallel3", 8),
    "ur5_flipped": (lambda: _flipped_axes(models.ur5()), "parallel3", 8),
    "planar3": (lambda: models.planar(3), "planar", 2),
    "planar2": (lambda: models.planar(2), "planar", 2),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_solutions_reproduce_target_and_include_generating_q(name, rng):
    make, fam, k = CASES[name]
    robot = make()
    q = _rand_q(robot, rng, 300)
    sol = robot.ik_all(robot.fk(q))
    assert sol.family == fam
    assert sol.q.shape == (300, k, robot.n) and len(sol.branch) == k
    _check_solutions(robot, q, sol)
    assert np.array_equal(sol.count, np.count_nonzero(sol.valid, axis=-1))


@pytest.mark.parametrize("seed", range(4))
def test_random_pieper_and_ur_like_arms(seed):
    rng = np.random.default_rng(seed)
    for robot, fam in ((_random_pieper(rng), "pieper"), (_random_ur_like(rng), "parallel3"),
                       (_random_stanford_like(rng), "pieper")):
        q = _rand_q(robot, rng, 200)
        sol = robot.ik_all(robot.fk(q))
        assert sol.family == fam and sol.q.shape[-2] == 8
        _check_solutions(robot, q, sol)
        # real solutions of these families come in pairs (the wrist / elbow alternatives)
        assert np.all(sol.count % 2 == 0)


@pytest.mark.parametrize("name", ["puma560", "puma_mdh", "stanford"])
def test_generic_pieper_poses_have_eight_distinct_solutions(name, rng):
    robot = CASES[name][0]()
    q = _rand_q(robot, rng, 200, -1.2, 1.2)
    q[:, 4] = np.where(np.abs(q[:, 4]) < 0.1, 0.5, q[:, 4])      # away from the wrist singularity
    sol = robot.ik_all(robot.fk(q))
    assert np.all(_distinct(robot, sol) == 8)


def test_ur_poses_have_eight_distinct_solutions_where_all_branches_reach():
    # a pose well inside the UR5's workspace: all 8 classic solutions exist
    ur = models.ur5()
    q = np.array([[0.3, -1.2, 1.4, -0.8, 1.1, 0.4], [-2.0, -0.7, -1.0, 0.5, -1.8, 2.5]])
    sol = ur.ik_all(ur.fk(q))
    assert np.all(_distinct(ur, sol) == 8)
    _check_solutions(ur, q, sol)


def test_puma_branch_labels_follow_the_arm_geometry():
    # elbow=up / down for a fixed shoulder differ only in joints 2, 3 (and the wrist);
    # wrist=flip is (q4 + pi, -q5, q6 + pi) of wrist=noflip
    puma = models.puma560()
    sol = puma.ik_all(puma.fk([0.2, 0.5, -0.3, 0.4, 0.6, -0.2]))
    idx = {b: i for i, b in enumerate(sol.branch)}
    assert set(sol.branch) == {f"shoulder={s} elbow={e} wrist={w}" for s in ("left", "right")
                               for e in ("up", "down") for w in ("noflip", "flip")}
    a = sol.q[idx["shoulder=left elbow=up wrist=noflip"]]
    b = sol.q[idx["shoulder=left elbow=up wrist=flip"]]
    expect = np.array([0, 0, 0, np.pi, -2 * a[4], np.pi])
    np.testing.assert_allclose(np.angle(np.exp(1j * (b - a - expect))), 0.0, atol=1e-9)
    c = sol.q[idx["shoulder=left elbow=down wrist=noflip"]]
    assert abs(np.angle(np.exp(1j * (c[0] - a[0])))) < 1e-9


def test_puma_branch_labels_match_paul_and_zhang(rng):
    """Each label's meaning from Paul & Zhang's closed form (the letters of Corke's ikine_a).

    Wrist centre p (FK of the generating q), r = |p_xy|: shoulder=right has
    q1 = atan2(py, px) + asin(d3 / r), left q1 = atan2(py, px) + pi - asin(d3 / r);
    q2 = atan2(pz, px c1 + py s1) + K psi with psi in [0, pi] and K = +1 for
    right-up / left-down; wrist=flip has q5 > 0. The symmetric relations above
    cannot tell a swapped pair of labels apart; these can.
    """
    puma = models.puma560()
    q = _rand_q(puma, rng, 200, -1.2, 1.2)
    q[:, 4] = np.where(np.abs(q[:, 4]) < 0.1, 0.5, q[:, 4])      # away from the wrist singularity
    sol = puma.ik_all(puma.fk(q))
    assert sol.valid.all()
    px, py, pz = puma.fk_all(q)[:, 4, :3, 3].T
    d3 = puma.links[2].d
    wrap = lambda x: np.angle(np.exp(1j * x))   # noqa: E731
    for k, label in enumerate(sol.branch):
        words = dict(w.split("=") for w in label.split())
        q1, q2, q5 = sol.q[:, k, 0], sol.q[:, k, 1], sol.q[:, k, 4]
        right = words["shoulder"] == "right"
        want_q1 = np.arctan2(py, px) + (np.arcsin(d3 / np.hypot(px, py)) if right
                                        else np.pi - np.arcsin(d3 / np.hypot(px, py)))
        np.testing.assert_allclose(wrap(q1 - want_q1), 0.0, atol=1e-9, err_msg=label)
        K = 1.0 if right == (words["elbow"] == "up") else -1.0
        psi = wrap(q2 - np.arctan2(pz, px * np.cos(q1) + py * np.sin(q1)))
        assert np.all(K * psi >= -1e-9), label
        assert np.all(q5 > 0) if words["wrist"] == "flip" else np.all(q5 < 0), label


@pytest.mark.parametrize("make", [models.ur5, models.ur10])
def test_ur_branch_labels_match_the_closed_form(make, rng):
    """Hawkins' UR closed form: p5 = T @ (0, 0, -d6), q1 = atan2(p5y, p5x) +- acos(d4 / |p5_xy|) + pi/2
    (+ is shoulder=right); elbow=up turns joint 3 negatively (as for the planar arms); wrist=flip has q5 < 0."""
    ur = make()
    q = _rand_q(ur, rng, 200)
    q[:, 4] = np.where(np.abs(q[:, 4]) < 0.1, 0.5, q[:, 4])      # away from the wrist singularity
    q[:, 2] = np.where(np.abs(q[:, 2]) < 0.05, 0.3, q[:, 2])     # and from the stretched elbow
    T = ur.fk(q)
    sol = ur.ik_all(T)
    d4, d6 = ur.links[3].d, ur.links[5].d
    p5 = (T @ np.array([0.0, 0.0, -d6, 1.0]))[:, :3]
    phi, beta = np.arctan2(p5[:, 1], p5[:, 0]), np.arccos(d4 / np.hypot(p5[:, 0], p5[:, 1]))
    for k, label in enumerate(sol.branch):
        words = dict(w.split("=") for w in label.split())
        ok = sol.valid[:, k]
        assert ok.mean() > 0.5, label
        sign = 1.0 if words["shoulder"] == "right" else -1.0
        np.testing.assert_allclose(np.angle(np.exp(1j * (sol.q[ok, k, 0] - phi[ok] - sign * beta[ok] - np.pi / 2))),
                                   0.0, atol=1e-8, err_msg=label)
        assert np.all((sol.q[ok, k, 2] < 0) == (words["elbow"] == "up")), label
        assert np.all((sol.q[ok, k, 4] < 0) == (words["wrist"] == "flip")), label


def test_batch_equals_loop(rng):
    for robot in (models.puma560(), models.ur5(), models.planar(3)):
        q = _rand_q(robot, rng, 12).reshape(3, 4, robot.n)
        T = robot.fk(q)
        T[0, 0, :3, 3] += 100.0                                      # one unreachable pose in the batch
        batched = robot.ik_all(T)
        looped = [robot.ik_all(t) for t in T.reshape(-1, 4, 4)]
        for field in ("q", "valid", "within_limits", "residual", "singular"):
            got = getattr(batched, field)
            ref = np.stack([getattr(s, field) for s in looped]).reshape(got.shape)
            np.testing.assert_array_equal(got, ref)
        assert looped[0].q.ndim == 2 and not looped[0].valid.any()


def test_unreachable_poses_are_all_invalid_without_raising():
    T = np.stack([se3.transl([50.0, 0.0, 0.0]), se3.transl([0.0, -30.0, 20.0]) @ se3.rotx(0.3)])
    for robot in (models.puma560(), models.ur5(), models.planar(2), models.planar(3),
                  _random_pieper(np.random.default_rng(3))):
        sol = robot.ik_all(T)
        assert not sol.valid.any() and not sol.within_limits.any() and np.all(np.isnan(sol.q))
        assert np.all(sol.count == 0)
    # the Stanford arm's prismatic joint reaches them, but far outside its limits
    stanford = models.stanford()
    sol = stanford.ik_all(T)
    assert sol.valid.any() and not sol.within_limits.any()
    _check_fk(stanford, T, sol)


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_wrist_singularity_neither_raises_nor_reports_false_solutions(name, rng):
    robot = models.puma560() if name == "puma560" else models.ur5()
    q = _rand_q(robot, rng, 50, -1.0, 1.0)
    q[:, 4] = 0.0                                                    # axes 4 and 6 aligned
    T = robot.fk(q)
    sol = robot.ik_all(T)
    assert np.all(sol.count >= 1)
    _check_fk(robot, T, sol)
    got = sol.q[sol.valid]
    at_zero = np.isclose(got[:, 4], 0.0, atol=1e-9)
    assert at_zero.any() and np.all(sol.singular[sol.valid][at_zero])
    if name == "puma560":   # the undetermined joint 4 is set to 0 where the solution has q5 = 0
        np.testing.assert_allclose(got[at_zero, 3], 0.0, atol=1e-7)


def test_elbow_stretched_boundary_pose_does_not_raise():
    arm = models.planar(2)
    sol = arm.ik_all(arm.fk([0.4, 0.0]))
    assert sol.count == 2 and sol.singular.all()          # the two elbows coincide
    np.testing.assert_allclose(sol.q, [[0.4, 0.0], [0.4, 0.0]], atol=1e-7)


def test_limits_flag_and_two_pi_choice():
    # joint 1 limited to [1, 5]: 4.0 rad must come back as 4.0, not as its wrapped -2.28
    arm = SerialRobot([Link(a=1.0, qlim=(1.0, 5.0)), Link(a=1.0, qlim=(-1.0, 1.0))])
    sol = arm.ik_all(arm.fk([4.0, 0.5]), position_only=True)
    assert sol.branch == ("elbow=up", "elbow=down")
    np.testing.assert_allclose(sol.q[1], [4.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(sol.q[0], [4.5, -0.5], atol=1e-12)
    assert sol.within_limits.tolist() == [True, True]
    sol = arm.ik_all(arm.fk([2.0, -0.9]), position_only=True)
    # elbow=up solution q = (2.0, -0.9) is inside; elbow=down (1.1, 0.9) too; check against qlim directly
    inside = np.all((sol.q >= arm.qlim[:, 0]) & (sol.q <= arm.qlim[:, 1]), axis=-1)
    assert sol.within_limits.tolist() == inside.tolist()


def test_within_limits_matches_qlim_and_angles_are_wrapped(rng):
    puma = models.puma560()
    q = _rand_q(puma, rng, 100)
    sol = puma.ik_all(puma.fk(q))
    inside = np.all((sol.q >= puma.qlim[:, 0]) & (sol.q <= puma.qlim[:, 1]), axis=-1)
    assert np.array_equal(sol.within_limits, inside & sol.valid)
    assert sol.within_limits.any() and (sol.valid & ~sol.within_limits).any()
    # joint 1 is limited to +-160 deg, so its angles are the wrapped ones
    q1 = sol.q[..., 0][sol.valid]
    assert np.all((q1 > -np.pi) & (q1 <= np.pi))


def test_degrees_converts_revolute_joints_only(rng):
    stanford = models.stanford()
    T = stanford.fk(_rand_q(stanford, rng, 5))
    rad, deg = stanford.ik_all(T), stanford.ik_all(T, degrees=True)
    expect = np.where(stanford.revolute, np.rad2deg(rad.q), rad.q)
    np.testing.assert_allclose(deg.q, expect, rtol=1e-15)


def test_position_only_planar_2r_gives_both_elbows():
    arm = models.planar(2)
    sol = arm.ik_all(arm.fk([0.3, 0.8]) @ se3.rotz(0.5), position_only=True)
    assert sol.count == 2
    np.testing.assert_allclose(sol.q, [[1.1, -0.8], [0.3, 0.8]], atol=1e-12)
    assert arm.ik_all(arm.fk([0.3, 0.8]) @ se3.rotz(0.5)).count == 0


def test_ik_solutions_is_exported():
    assert kinchain.IKSolutions is analytic.IKSolutions


@pytest.mark.parametrize("robot, match", [
    (lambda: SerialRobot([Link(a=0.3, alpha=0.7, d=0.1)] * 7), r"7-joint chain with any one joint fixed.*robot\.ik"),
    (models.lecture_arm, r"it has 4 joints.*use robot\.ik"),
    (lambda: SerialRobot([Link(a=1.0, alpha=0.5), Link(a=1.0)]), r"axes are not all parallel.*robot\.ik"),
    (lambda: SerialRobot([Link(a=0.3, alpha=0.7)] * 6), r"no spherical wrist.*no spherical shoulder.*robot\.ik"),
    (lambda: SerialRobot([Link(joint="prismatic", alpha=1.0), Link(alpha=1.0), Link(a=1.0, alpha=0.5),
                          Link(alpha=1.0), Link(alpha=-1.0), Link()]), r"prismatic joint 1 or 2.*robot\.ik"),
    (lambda: SerialRobot([Link(a=0.3), Link(a=0.4, alpha=1.0), Link(joint="prismatic", alpha=0.5),
                          Link(alpha=1.0), Link(alpha=-1.0), Link()]), r"after parallel axes 1, 2.*robot\.ik"),
    (lambda: SerialRobot([Link(a=0.3, d=0.2, alpha=1.0), Link(a=0.4, alpha=1.0), Link(joint="prismatic", alpha=0.5),
                          Link(alpha=1.0), Link(alpha=-1.0), Link()]), r"needs axes 1 and 2 to\s+intersect.*robot\.ik"),
])
def test_unsupported_chains_raise_not_implemented(robot, match):
    r = robot()
    with pytest.raises(NotImplementedError, match=match):
        r.ik_all(np.eye(4))
    with pytest.raises(NotImplementedError, match=match):        # cached plan, same message
        analytic.family(r.chain)


def test_coupled_chain_raises_not_implemented():
    ch = models.planar(2).chain
    coupled = Chain(base=ch.base, pre=ch.pre, axis=ch.axis, prismatic=ch.prismatic, qoffset=ch.qoffset,
                    post=ch.post, tool=ch.tool, coupling=np.array([[1.0], [1.0]]))
    with pytest.raises(NotImplementedError, match=r"coupled \(mimic\) joints.*robot\.ik"):
        SerialRobot.from_chain(coupled).ik_all(np.eye(4))


def test_bad_arguments_raise():
    puma = models.puma560()
    with pytest.raises(ValueError, match=r"`T` must have shape \(\.\.\., 4, 4\); got \(3, 3\)"):
        puma.ik_all(np.eye(3))
    with pytest.raises(ValueError, match=r"`T` must be finite"):
        puma.ik_all(np.full((4, 4), np.nan))
    skewed = np.stack([np.eye(4), np.diag([2.0, 1.0, 1.0, 1.0])])
    with pytest.raises(ValueError, match=r"`T` must hold rigid transforms .*; 1 of 2 are not"):
        puma.ik_all(skewed)
    with pytest.raises(ValueError, match=r"`T` must hold rigid transforms"):
        puma.ik_all(np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match=r"`tol` must be a finite number > 0; got -1"):
        puma.ik_all(np.eye(4), tol=-1)
    with pytest.raises(TypeError, match=r"`degrees` must be True or False; got str"):
        puma.ik_all(np.eye(4), degrees="yes")
    with pytest.raises(ValueError, match=r"`position_only` needs a planar 2R arm.*'pieper' chain with 6"):
        puma.ik_all(np.eye(4), position_only=True)


def test_inputs_are_not_modified(rng):
    ur = models.ur5()
    T = ur.fk(_rand_q(ur, rng, 3))
    before = T.copy()
    ur.ik_all(T)
    np.testing.assert_array_equal(T, before)


@pytest.mark.parametrize("name", ["puma560", "stanford", "ur5", "puma_flipped"])
def test_compiled_and_numpy_paths_agree(name, rng):
    robot = CASES[name][0]()
    q = _rand_q(robot, rng, 100)
    q[:10, 4] = 0.0                                                  # include wrist singularities
    T = robot.fk(q)
    T[-1, :3, 3] += 10.0                                             # and an unreachable pose
    kw = dict(qlim=robot.qlim, revolute=robot.revolute)
    for batch in (T, T[3]):                                          # a batch and a single pose
        auto = analytic.ik_all(robot.chain, batch, backend="numba", **kw)   # the compiled kernels
        ref = analytic.ik_all(robot.chain, batch, backend="numpy", **kw)
        for field in ("valid", "within_limits", "singular"):
            np.testing.assert_array_equal(getattr(auto, field), getattr(ref, field))
        assert np.array_equal(np.isnan(auto.q), np.isnan(ref.q))
        diff = np.where(robot.revolute, np.angle(np.exp(1j * (auto.q - ref.q))), auto.q - ref.q)
        # (pi and -pi may differ in rounding; at a singularity the free joint pair q4/q6 may differ
        # by noise: one path sees the free case, the other a tiny angle; both pass the FK re-check)
        regular = np.isfinite(diff) & ~ref.singular[..., None]
        assert np.all(np.abs(diff[regular]) < 1e-9)
        np.testing.assert_allclose(auto.residual, ref.residual, atol=1e-9, equal_nan=True)
    with pytest.raises(ValueError, match=r"`backend` must be 'auto', 'numpy' or 'numba'; got 'gpu'"):
        analytic.ik_all(robot.chain, T, backend="gpu", **kw)
    with pytest.raises(ValueError, match=r"`T` must hold rigid transforms"):
        analytic.ik_all(robot.chain, T * 2.0, **kw)


def test_empty_batches_and_integer_input():
    for robot in (models.puma560(), models.ur5(), models.planar(3), _random_pieper(np.random.default_rng(1))):
        k = 2 if robot.n == 3 else 8
        assert robot.ik_all(np.zeros((2, 0, 4, 4))).q.shape == (2, 0, k, robot.n)
        sol = robot.ik_all(np.eye(4, dtype=int))
        assert sol.q.shape == (k, robot.n) and sol.count.shape == ()


def test_urdf_chains_are_detected_from_their_structure(urdf_dir, rng):
    # the UR5/UR10 URDFs (joint frames not in DH form) and a 2R pendulum whose tip is on joint 2
    for fname, tip, fam, k in (("ur5_robot.urdf", "tool0", "parallel3", 8),
                               ("ur10_robot.urdf", "tool0", "parallel3", 8),
                               ("double_pendulum.urdf", None, "planar", 1)):
        robot = kinchain.load_robot(urdf_dir / fname, **({"tip": tip} if tip else {}))
        q = _rand_q(robot, rng, 100)
        sol = robot.ik_all(robot.fk(q))
        assert sol.family == fam and sol.q.shape == (100, k, robot.n)
        _check_solutions(robot, q, sol)


def test_length_scale_matches_numerical_ik():
    from kinchain.ik import numerical as ik

    for robot in (models.puma560(), models.stanford(), models.ur5(), models.planar(2)):
        assert robot.ik_all(np.eye(4)).length_scale == pytest.approx(ik.length_scale(robot.chain), rel=1e-12)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_near_misses_are_polished_and_rechecked(backend, rng):
    # with a tight tol nearly every candidate lands in the "near miss" band and is polished
    puma = models.puma560()
    q = _rand_q(puma, rng, 40)
    T = puma.fk(q)
    sol = analytic.ik_all(puma.chain, T, qlim=puma.qlim, revolute=puma.revolute, tol=1e-14, backend=backend)
    assert sol.valid.mean() > 0.9
    ref = np.broadcast_to(T[:, None], sol.q.shape[:-1] + (4, 4))[sol.valid]
    T_sol = puma.fk(sol.q[sol.valid])
    np.testing.assert_allclose(T_sol[..., :3, 3], ref[..., :3, 3], atol=3e-14 * sol.length_scale, rtol=0)
    assert np.all(np.isnan(sol.q[~sol.valid])) and not np.any(sol.singular & ~sol.valid)
    assert np.array_equal(sol.within_limits, sol.valid & np.all((sol.q >= puma.qlim[:, 0])
                                                                & (sol.q <= puma.qlim[:, 1]), axis=-1))


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_ik_one_pose_latency_path_equals_the_batch(name):
    """robot.ik on one pose (straight through the kernels when loaded) picks what the batch picks."""
    robot = getattr(models, name)()
    rng = np.random.default_rng(5)
    q = robot.random_q(20, rng=rng)
    T = robot.fk(q)
    q0 = np.clip(q + rng.normal(0.0, 0.05, q.shape), robot.qlim[:, 0], robot.qlim[:, 1])
    batch = robot.ik(T, q0)
    for k in range(len(q)):
        one = robot.ik(T[k], q0[k])
        assert bool(one.success) and int(one.iterations) == 0
        np.testing.assert_allclose(one.q, batch.q[k], atol=1e-12)
    np.testing.assert_allclose(robot.fk(batch.q), T, atol=1e-9)


@pytest.mark.filterwarnings("ignore::kinchain.robot.serial.JointLimitWarning")
@pytest.mark.parametrize("eps", [3e-5, 1e-6])
def test_near_singular_wrist_keeps_every_branch(eps):
    """Within ~1e-5 rad of the wrist singularity a subproblem root can miss by 1e-5..1e-4: polished (wider
    window, more Gauss-Newton steps), not dropped. Checked by FK of every reported solution."""
    puma = models.puma560()
    rng = np.random.default_rng(3)
    q = puma.random_q(200, rng=rng)
    q[:, 4] = eps * rng.choice([-1.0, 1.0], len(q))
    T = puma.fk(q)
    for backend in ("numpy", "auto"):
        sol = analytic.ik_all(puma.chain, T, qlim=puma.qlim, backend=backend)
        assert np.all(sol.valid.sum(axis=-1) == 8)           # was 6 of 8 (both generating-branch wrists dropped)
        Tq = puma.fk(sol.q[sol.valid])
        np.testing.assert_allclose(Tq, np.broadcast_to(T[:, None], sol.q.shape[:2] + (4, 4))[sol.valid], atol=1e-9)
