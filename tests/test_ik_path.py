"""`ik_path`: warm-started solves that stay on q0's branch and say where they could not."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import Link, SerialRobot


def joint_line(q_start, q_end, steps):
    s = np.linspace(0.0, 1.0, steps)[:, None]
    return (1 - s) * np.asarray(q_start) + s * np.asarray(q_end)


def test_smooth_path_stays_on_the_generating_branch(puma):
    q_path = joint_line([0.3, 0.5, -0.4, 0.6, 0.8, 0.2], [1.2, 0.9, -1.1, -0.3, 1.3, 1.0], 60)
    T_path = puma.fk(q_path)
    res = puma.ik_path(T_path, q_path[0])
    assert np.all(res.success)
    assert set(res.status) == {"ok"}
    np.testing.assert_allclose(res.q, q_path, atol=1e-7)  # the same branch all along
    np.testing.assert_allclose(puma.fk(res.q), T_path, atol=1e-9)
    assert np.all(res.restarts_used == 0)


def test_other_branch_start_is_kept(puma):
    q_path = joint_line([0.3, 0.5, -0.4, 0.6, 0.8, 0.2], [0.6, 0.7, -0.6, 0.4, 1.0, 0.4], 20)
    T_path = puma.fk(q_path)
    sol = puma.ik_all(T_path[0])
    flip = sol.q[~np.all(np.isclose(sol.q, q_path[0], atol=1e-6), axis=-1) & sol.valid & sol.within_limits][0]
    res = puma.ik_path(T_path, flip)
    assert np.max(np.abs(res.q[0] - flip)) < 1e-6  # on the start's branch, not the generating one
    ok = res.status == "ok"
    assert ok[0] and not np.any(res.status == "jump")
    steps = np.abs(np.diff(np.vstack([flip, res.q]), axis=0)).max(axis=-1)
    assert np.all(steps[ok] < 0.2)  # continuous wherever it reports "ok"
    assert np.all(res.success[ok])
    # this branch runs into q1's limit (160 deg) before the end: said so, and the q there is at the limit
    failed = ~res.success
    assert failed.any() and set(res.status[failed]) == {"limit"}
    q_fail = res.q[failed]
    assert np.all(np.any(np.isclose(q_fail, puma.qlim[:, 0], atol=1e-6) | np.isclose(q_fail, puma.qlim[:, 1],
                                                                                      atol=1e-6), axis=-1))
    np.testing.assert_allclose(puma.fk(res.q[res.success]), T_path[res.success], atol=1e-9)


def test_wrist_singularity_crossing_is_reported(puma):
    q_path = joint_line([0.3, 0.5, -0.4, 0.6, 0.4, 0.2], [0.4, 0.6, -0.5, 0.6, -0.4, 0.3], 41)
    res = puma.ik_path(puma.fk(q_path), q_path[0])
    assert np.all(res.success)
    flagged = np.flatnonzero(res.status == "singular")
    assert flagged.size >= 1
    assert np.all(np.abs(q_path[flagged, 4]) < 0.05)  # around q5 = 0, where det J changes sign
    assert res.status[0] == "ok" and res.status[-1] == "ok"


def test_jump_is_reported(puma):
    qa = np.array([0.3, 0.5, -0.4, 0.6, 0.8, 0.2])
    qb = np.array([1.6, 0.2, -0.9, -1.0, 0.6, 1.5])
    res = puma.ik_path(puma.fk(np.stack([qa, qb])), qa, restarts=20, rng=0)
    assert res.status[0] == "ok"
    assert res.status[1] == "jump" and res.success[1]
    wide = puma.ik_path(puma.fk(np.stack([qa, qb])), qa, restarts=20, rng=0, max_step=10.0)
    assert wide.status[1] != "jump"  # (a branch change still shows as a det J sign change: "singular")


def test_limit_and_unreachable_are_reported():
    arm = SerialRobot([Link(a=1.0, qlim=(-1.0, 1.0)), Link(a=0.8, qlim=(-2.5, 2.5)), Link(a=0.3)])
    mask = [1, 1, 0, 0, 0, 1]  # planar pose: x, y and the heading
    q_path = joint_line([0.2, 0.5, -0.3], [1.0, 0.3, -0.1], 9)
    q_path = np.vstack([q_path, q_path[-1:], joint_line([1.1, 0.3, -0.1], [1.4, 0.3, -0.1], 3)])
    with pytest.warns(Warning):
        T_path = arm.fk(q_path)
    far = T_path[-1].copy()
    far[:3, 3] = [2.5, 0.3, 0.0]          # beyond the reach (1 + 0.8 + 0.3 = 2.1)
    T_path = np.concatenate([T_path, far[None]])
    res = arm.ik_path(T_path, q_path[0], mask=mask)
    assert np.all(res.success[:10])
    assert set(res.status[:8]) == {"ok"}
    assert res.status[8] == "limit" and res.status[9] == "limit"  # q1 exactly at its upper limit
    # poses 10-12 need q1 > 1 (generated there): not reached, and said to be the joint limit's doing
    assert not np.any(res.success[10:]) and set(res.status[10:13]) == {"limit"}
    assert res.status[13] == "unreachable"
    assert np.all(arm.within_limits(res.q))


def test_errors(puma):
    T = puma.fk(np.zeros(6))
    with pytest.raises(ValueError, match=r"`T_path` must have shape \(N, 4, 4\); got \(4, 4\)"):
        puma.ik_path(T, np.zeros(6))
    with pytest.raises(ValueError, match=r"`q0` must have shape \(6,\); got \(2, 6\)"):
        puma.ik_path(T[None], np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"`max_step` must be a positive number or 6 of them"):
        puma.ik_path(T[None], np.zeros(6), max_step=-1.0)
    with pytest.raises(ValueError, match=r"`singular_tol` must be finite and > 0"):
        puma.ik_path(T[None], np.zeros(6), singular_tol=0.0)
    with pytest.raises(ValueError, match=r"`T` must be finite rigid transforms.*entry \[1\] is not"):
        puma.ik_path(np.stack([T, 2 * T]), np.zeros(6))


def test_numpy_fallback_path_agrees(puma, monkeypatch):
    from kinchain.robot import jacobian as _jacobian

    q_path = joint_line([0.3, 0.5, -0.4, 0.6, 0.8, 0.2], [0.9, 0.8, -0.9, 0.1, 1.1, 0.7], 15)
    T_path = puma.fk(q_path)
    compiled = puma.ik_path(T_path, q_path[0])
    monkeypatch.setattr(_jacobian, "_K", [False])  # as if numba were not installed
    fallback = puma.ik_path(T_path, q_path[0])
    assert np.all(fallback.success) and set(fallback.status) == {"ok"}
    np.testing.assert_allclose(fallback.q, q_path, atol=1e-7)
    np.testing.assert_allclose(fallback.q, compiled.q, atol=1e-7)
