"""The 7-joint sweep's fine level: targets whose self-motion stays inside the limits only over a q7 window the
coarse values miss are solved in closed form (no numerical solver), with the documented pick, on every tier.

Independent checks: FK of the answers, the joint limits, `ik_all` over the same q7 values (which value and
which branch the pick rule selects), and the NumPy twin and the NumPy tier's scalar path against the kernel.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import load_robot
from kinchain.ik import _nearest, _scalar, _sweep, analytic
from kinchain.ik._families import _plan

URDF = "tests/data/urdf/panda.urdf"


@pytest.fixture(scope="module")
def case():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                       # the URDF's meshes are not shipped
        robot = load_robot(URDF, base="panda_link0", tip="panda_link8")
    mid = robot.qlim.mean(axis=1)
    q = robot.random_q(2000, rng=np.random.default_rng(2026))
    T = robot.fk(q)
    plan = _plan(robot.chain)
    j = plan.data["default_free"]
    coarse = np.concatenate([[mid[j]], _sweep._sweep_grid(plan, robot.qlim, j)])
    none = ~robot.ik_all(T[:, None], free=coarse).within_limits.any(axis=(-1, -2))
    return robot, mid, plan, j, q[none], T[none]


def test_coarse_misses_are_solved_in_closed_form_with_the_pick_rule(case):
    robot, mid, plan, j, q, T = case
    assert len(T) >= 4                          # (8 of these 2,000 poses: the coarse values miss them)
    res = robot.ik(T, q0=mid, method="analytic")
    assert np.all(res.success) and np.all(res.iterations == 0)
    assert np.abs(robot.fk(res.q) - T).max() < 1e-9
    assert np.all(robot.within_limits(res.q))
    fine = _sweep._sweep_grid(plan, robot.qlim, j, True)
    sol = robot.ik_all(T[:, None], free=fine)                 # (M, FINE, 8, 7)
    usable = sol.within_limits.any(axis=-1)
    for t in range(len(T)):                                   # the fine value nearest to q0's, lower at a tie
        d = np.where(usable[t], np.abs(fine - mid[j]), np.inf)
        f = np.flatnonzero(d == d.min())[0]
        assert res.q[t, j] == pytest.approx(fine[f], abs=1e-12)
        Qf = sol.q[t, f][sol.within_limits[t, f]]             # and its solution nearest to q0
        assert np.abs(res.q[t] - mid).max() == pytest.approx(np.abs(Qf - mid).max(axis=-1).min(), abs=1e-12)


def test_numpy_twin_and_scalar_tier_agree_with_the_kernel(case):
    robot, mid, plan, j, q, T = case
    res = robot.ik(T, q0=mid, method="analytic")
    assert analytic._KERNELS[0] is not None                   # the kernel answered above
    n = robot.n
    out = np.zeros((len(T), n + 5))
    missing, seed = _sweep._sweep_numpy(plan, robot, T, mid.reshape(1, n), out, T.shape[:-2], j, 1e-9, 1e-9, True)
    assert missing == 0 and np.all(np.isnan(seed))
    np.testing.assert_allclose(out[:, :n], res.q, rtol=0, atol=1e-12)
    for t in range(len(T)):
        analytic._SPENT[0] = 0.0
        got = _scalar.one_pose(plan, robot, np.ascontiguousarray(T[t]), mid, 1e-9, 1e-9)
        ref = _nearest.one_pose(robot, np.ascontiguousarray(T[t]), mid, 1e-9, 1e-9)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    analytic._SPENT[0] = 0.0


def test_unreachable_target_still_goes_to_the_numerical_solver(case):
    robot, mid, plan, j, q, T = case
    far = T[0].copy()
    far[:3, 3] += 5.0                                          # 5 m away: no closed form at any q7
    res = robot.ik(far, q0=mid, method="analytic")
    assert not res.success
    res = robot.ik(far, q0=mid, rng=0)
    assert not res.success and res.iterations > 0


def test_single_target_latency_path_equals_the_batched_kernel_call(case):
    """robot.ik's one-target path on a 7-joint arm (`_sweep._free_one`: the kernel's arguments cached per robot)
    answers as the batched call does, for starts that answer at q0's value, need the sweep, and are read-only
    (robot.configs); FK of every answer is the target."""
    robot, mid, plan, j, _, _ = case
    rng = np.random.default_rng(4)
    q = robot.random_q(60, rng=rng)
    T = robot.fk(q)
    starts = np.where(np.arange(60)[:, None] % 2 == 0, q + 0.01, mid)   # q0's value, or mid-limits (the sweep)
    robot.ik(T[:2], q0=mid, method="analytic")                          # the kernels are loaded
    batch = _sweep._nearest_free(plan, robot, T, starts, 1e-9, 1e-9, True)
    assert batch is not None
    out, _, _, _ = batch
    swept = 0
    for t in range(60):
        got = _sweep._free_one(plan, robot, np.ascontiguousarray(T[t]), starts[t], 1e-9, 1e-9)
        if got is None:                                                  # no in-limit solution: batch says so
            assert not out[t, robot.n + 2]
            continue
        np.testing.assert_array_equal(got[0], out[t])
        assert np.abs(robot.fk(got[0, :robot.n]) - T[t]).max() < 1e-9
        swept += abs(got[0, j] - starts[t, j]) > 1e-12
    assert swept >= 10
    frozen = q[0] + np.where(np.arange(robot.n) == j, 0.0, 0.01)        # a read-only start: copied, same answer
    frozen.setflags(write=False)
    got = _sweep._free_one(plan, robot, np.ascontiguousarray(T[0]), frozen, 1e-9, 1e-9)
    np.testing.assert_array_equal(got, _sweep._free_one(plan, robot, np.ascontiguousarray(T[0]), frozen.copy(),
                                                        1e-9, 1e-9))
    assert np.abs(got[0, :robot.n] - q[0]).max() < 1e-9                  # the generating configuration
