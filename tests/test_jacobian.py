"""Geometric Jacobian against central finite differences of fk; manipulability, condition, singularity."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import Link, SerialRobot, models, se3
from kinchain.robot import jacobian as _jacobian
from kinchain.robot.chain import Chain

BACKENDS = ["numba", "numpy"]


def random_robot(rng, convention, n=6, prismatic=True):
    links = []
    for i in range(n):
        joint = "prismatic" if prismatic and rng.random() < 0.3 else "revolute"
        links.append(Link(a=rng.uniform(-0.5, 0.5), alpha=rng.uniform(-np.pi, np.pi), d=rng.uniform(-0.5, 0.5),
                          theta=rng.uniform(-np.pi, np.pi), joint=joint, offset=rng.uniform(-0.3, 0.3)))
    base = se3.transl(rng.uniform(-1, 1, 3)) @ se3.rotx(rng.uniform(-3, 3)) @ se3.rotz(rng.uniform(-3, 3))
    tool = se3.transl(rng.uniform(-0.2, 0.2, 3)) @ se3.roty(rng.uniform(-3, 3))
    return SerialRobot(links, convention=convention, base=base, tool=tool)


def coupled_robot(rng):
    """General axes and a mimic joint: motion 3 follows variable 2 with ratio -0.7."""
    m = 4
    axis = rng.normal(size=(m, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    pre = np.stack([se3.transl(rng.uniform(-0.4, 0.4, 3)) @ se3.rotx(rng.uniform(-2, 2)) for _ in range(m)])
    post = np.stack([se3.roty(rng.uniform(-2, 2)) for _ in range(m)])
    coupling = np.array([[1, 0, 0], [0, 1, 0], [0, -0.7, 0], [0, 0, 1.0]])
    chain = Chain(base=np.eye(4), pre=pre, axis=axis, prismatic=np.array([False, False, False, True]),
                  qoffset=rng.uniform(-1, 1, m), post=post, tool=se3.transl([0.1, 0.0, 0.2]), coupling=coupling)
    return SerialRobot.from_chain(chain)


def numeric_jacobian(robot, q, h=1e-6, frame="base"):
    """Central differences: v from the tool position, w from dR/dq R^T (a skew matrix)."""
    cols = []
    T = robot.fk(q)
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = h
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T
        w = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2
        cols.append(np.r_[v, w])
    J = np.array(cols).T
    if frame == "tool":
        R = T[:3, :3]
        J = np.vstack([R.T @ J[:3], R.T @ J[3:]])
    return J


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("frame", ["base", "tool"])
def test_jacobian_matches_finite_differences(rng, convention, frame, backend):
    for _ in range(4):
        robot = random_robot(rng, convention)
        q = rng.uniform(-2, 2, robot.n)
        J = _jacobian.jacobian(robot.chain, q, frame, backend=backend)
        np.testing.assert_allclose(J, numeric_jacobian(robot, q, frame=frame), atol=1e-7)


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_coupled_general_axis_chain(rng, frame):
    robot = coupled_robot(rng)
    q = rng.uniform(-1, 1, robot.n)
    expected = numeric_jacobian(robot, q, frame=frame)
    assert robot.jacobian(q, frame).shape == (6, 3)
    np.testing.assert_allclose(robot.jacobian(q, frame), expected, atol=1e-7)
    np.testing.assert_allclose(_jacobian.jacobian(robot.chain, q, frame, backend="numpy"), expected, atol=1e-7)


def test_planar_closed_form():
    # two unit links in the x-y plane: J rows vx, vy, wz are textbook expressions
    arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
    q1, q2 = 0.4, -1.1
    J = arm.jacobian([q1, q2])
    expected = np.array([[-np.sin(q1) - np.sin(q1 + q2), -np.sin(q1 + q2)],
                         [np.cos(q1) + np.cos(q1 + q2), np.cos(q1 + q2)],
                         [0, 0], [0, 0], [0, 0], [1, 1]])
    np.testing.assert_allclose(J, expected, atol=1e-14)


def test_lecture_arm_and_prismatic_columns(lecture_arm, rng):
    q = rng.uniform(-1, 1, 4)
    J = lecture_arm.jacobian(q)
    assert J.shape == (6, 4)
    np.testing.assert_allclose(J, numeric_jacobian(lecture_arm, q, h=1e-5), atol=1e-5)
    robot = SerialRobot([Link(joint="prismatic", alpha=0.3), Link(a=0.5)])
    J = robot.jacobian([0.2, 0.1])
    np.testing.assert_allclose(J[3:, 0], 0.0, atol=0)  # a prismatic joint adds no angular velocity
    np.testing.assert_allclose(J[:3, 0], [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_batch_equals_loop(puma, rng, backend):
    q = puma.random_q((3, 70), rng=rng)  # 210 configurations: the parallel kernel path
    for frame in ("base", "tool"):
        J = _jacobian.jacobian(puma.chain, q, frame, backend=backend)
        assert J.shape == (3, 70, 6, 6)
        loop = np.stack([_jacobian.jacobian(puma.chain, x, frame, backend=backend) for x in q.reshape(-1, 6)])
        np.testing.assert_allclose(J.reshape(-1, 6, 6), loop, atol=1e-13)
    small = q[0, :5]
    np.testing.assert_allclose(puma.jacobian(small), _jacobian.jacobian(puma.chain, small, backend="numpy"),
                               atol=1e-13)


def test_degrees_input_and_no_mutation(puma):
    q_deg = np.array([10.0, -20.0, 30.0, 40.0, 50.0, 60.0])
    keep = q_deg.copy()
    np.testing.assert_allclose(puma.jacobian(q_deg, degrees=True), puma.jacobian(np.deg2rad(q_deg)), atol=1e-15)
    np.testing.assert_array_equal(q_deg, keep)


def test_manipulability_and_condition(puma, lecture_arm, rng):
    q = puma.random_q(20, rng=rng)
    J = puma.jacobian(q)
    np.testing.assert_allclose(puma.manipulability(q), np.sqrt(np.linalg.det(J @ np.swapaxes(J, -1, -2))),
                               rtol=1e-9)
    np.testing.assert_allclose(puma.condition(q), np.linalg.cond(J), rtol=1e-9)
    Jv = J[:, :3, :]
    np.testing.assert_allclose(puma.manipulability(q, mask=[1, 1, 1, 0, 0, 0]),
                               np.sqrt(np.linalg.det(Jv @ np.swapaxes(Jv, -1, -2))), rtol=1e-9)
    q4 = lecture_arm.random_q(5, rng=rng)
    J4 = lecture_arm.jacobian(q4)  # 6 x 4: Yoshikawa's measure uses J^T J
    np.testing.assert_allclose(lecture_arm.manipulability(q4),
                               np.sqrt(np.linalg.det(np.swapaxes(J4, -1, -2) @ J4)), rtol=1e-9)


def _svd_manipulability(robot, q, mask=None):
    J = robot.jacobian(q)                  # the IK kernels' Jacobian, its own code path
    if mask is not None:
        J = J[..., np.asarray(mask, dtype=bool), :]
    return np.prod(np.linalg.svd(J, compute_uv=False), axis=-1)


def _qs(robot, rng):
    """Random q within the limits (unlimited: [-2.5, 2.5]), then singular ones: one joint at a time at 0
    (aligned wrist axes, a stretched elbow) and q = 0, clipped to the limits."""
    lo, hi = np.maximum(robot.qlim[:, 0], -2.5), np.minimum(robot.qlim[:, 1], 2.5)
    q = rng.uniform(lo, hi, size=(230, robot.n))
    for j in range(robot.n):
        q[200 + j:230:robot.n, j] = 0.0
    return np.clip(np.concatenate([q, np.zeros((1, robot.n))]), lo, hi)


@pytest.mark.parametrize("name", ["puma560", "panda", "lecture_arm", "ur5", "stanford", "scara", "random",
                                  "coupled"])
@pytest.mark.parametrize("mask", [None, [1, 1, 1, 0, 0, 0], [0, 0, 1, 1, 1, 1]])
def test_one_pass_manipulability_equals_the_svd_formula(rng, name, mask):
    robot = (random_robot(rng, "standard") if name == "random" else coupled_robot(rng) if name == "coupled"
             else getattr(models, name)())
    q = _qs(robot, rng)
    want = _svd_manipulability(robot, q, mask)
    scale = max(float(np.max(want)), 1.0)          # an always-singular task (SCARA: z and tilts) has max 0
    for backend in ("numba", "numpy"):
        T, w = _jacobian.fk_manipulability(robot.chain, q, mask, backend=backend)
        np.testing.assert_allclose(w, want, rtol=1e-9, atol=1e-13 * scale)
        np.testing.assert_allclose(T, robot.fk(q), atol=1e-12)
    np.testing.assert_allclose(robot.manipulability(q, mask=mask), want, rtol=1e-9, atol=1e-13 * scale)
    np.testing.assert_allclose(robot.manipulability(q[0], mask=mask), want[0], rtol=1e-9, atol=1e-13 * scale)
    assert robot.manipulability(q.reshape(-1, 1, robot.n)).shape == (len(q), 1)


def test_singularities(puma):
    # Puma 560 wrist singularity: q5 = 0 aligns axes 4 and 6
    q = np.array([0.3, 0.5, -0.4, 0.7, 0.0, 0.2])
    assert puma.is_singular(q)
    assert puma.manipulability(q) < 1e-12
    assert np.isinf(puma.condition(q)) or puma.condition(q) > 1e12
    assert not puma.is_singular(q + [0, 0, 0, 0, 0.5, 0])
    # stretched-out elbow (the arm straight up: qz) is singular too
    assert bool(models.puma560().is_singular(np.zeros(6)))
    flags = puma.is_singular(np.stack([q, q + [0, 0, 0, 0, 0.5, 0]]))
    np.testing.assert_array_equal(flags, [True, False])


def test_errors(puma):
    with pytest.raises(ValueError, match=r"`frame` must be 'base' or 'tool'; got 'world'"):
        puma.jacobian(np.zeros(6), "world")
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 6\); got \(5,\)"):
        puma.jacobian(np.zeros(5))
    with pytest.raises(ValueError, match=r"`q` must be finite"):
        puma.jacobian(np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(ValueError, match=r"`q` must be finite"):
        puma.jacobian([[0, 0, np.nan, 0, 0, 0.0]])
    with pytest.raises(ValueError, match=r"`mask` must be 6 non-negative weights"):
        puma.manipulability(np.zeros(6), mask=[1, 1, 1])
    with pytest.raises(ValueError, match=r"`tol` must be finite and > 0"):
        puma.is_singular(np.zeros(6), tol=-1.0)
