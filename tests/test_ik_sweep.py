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


@pytest.mark.parametrize("arm", ["panda_urdf", "iiwa14"])
def test_pruned_sweep_kernel_equals_the_enumeration(arm, case):
    """`_sweep_kernels.sweep` (branches left at the first joint outside its limits) against the kernel that
    enumerates all eight candidates at every value (`_analytic_kernels._nearest_free`): the same picks (to
    FMA contraction compiled, bit for bit as plain Python), the same misses and seeds, with and without
    joint limits, with tight limits and with unreachable targets; FK of every answer is its target."""
    import types

    from kinchain import models
    from kinchain.ik import _analytic_kernels, _sweep_kernels
    from kinchain.ik._plans import _kernel_params

    robot = case[0] if arm == "panda_urdf" else models.iiwa14()
    n, rng = robot.n, np.random.default_rng(8)
    q = robot.random_q(300, rng=rng)
    T = robot.fk(q)
    T[:6, :3, 3] += 3.0                                       # unreachable at every value: seeds, then LM
    mid = robot.qlim.mean(axis=1)
    S = np.ascontiguousarray(np.where(np.arange(300)[:, None] % 3 == 0, q + 0.01,
                                      np.where(np.arange(300)[:, None] % 3 == 1, mid, robot.random_q(300, rng=rng))))
    robot.ik(T[:2], q0=mid, method="analytic")               # the kernels are loaded
    plan = _plan(robot.chain)
    j = plan.data["default_free"]
    kernels, sweep = _analytic_kernels.load(), _sweep._sweep_kernel()
    assert kernels is not None and sweep is not None
    misses = 0
    for qlim in (robot.qlim, np.clip(robot.qlim * 0.8, -2.5, 2.5)):
        G = _kernel_params(plan.data["free"][j], qlim, None)
        _, grid, fine, H = _sweep._sweep_values(plan, qlim, j)
        for limits in (True, False):
            ref, ref_seed, got, got_seed = (np.empty((300, k)) for k in (n + 5, n, n + 5, n))
            m_ref = kernels["nearest_free"](G, T, S, grid, _sweep._LEVEL, fine, np.ascontiguousarray(qlim),
                                            ~plan.geo.prismatic, limits, 1e-9, 1e-9, 1e-9, ref, ref_seed)
            m_got = sweep(G, H, T, S, limits, 1e-9, 1e-9, got, got_seed)
            assert m_got == m_ref
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
            none = np.isnan(ref[:, 0])                        # seeds matter only where nothing was usable
            np.testing.assert_allclose(got_seed[none], ref_seed[none], rtol=0, atol=1e-12)
            assert np.all(np.isnan(got_seed[~none]))
            ok = got[:, n + 2] > 0.5
            assert np.abs(robot.fk(got[ok, :n]) - T[ok]).max() < 1e-9
            if limits:
                assert np.all((got[ok, :n] >= qlim[:, 0]) & (got[ok, :n] <= qlim[:, 1]))
            misses += int(none.sum())
    assert misses > 4 * 6                                     # unreachable and tightly limited targets compared
    plain = (np.empty((40, n + 5)), np.empty((40, n)), np.empty((40, n + 5)), np.empty((40, n)))
    G = _kernel_params(plan.data["free"][j], robot.qlim, None)
    _, grid, fine, H = _sweep._sweep_values(plan, robot.qlim, j)
    src = _scalar._src()                                      # both kernels' source on plain floats
    src._nearest_free(G, T[:40], S[:40], grid, _sweep._LEVEL, fine, np.ascontiguousarray(robot.qlim),
                      ~plan.geo.prismatic, True, 1e-9, 1e-9, 1e-9, plain[0], plain[1])
    g = dict(vars(_sweep_kernels))
    g.update({name: getattr(src, name) for name in _sweep_kernels._BOUND})
    for name in _sweep_kernels._INTERNAL + ("sweep",):
        g[name] = types.FunctionType(getattr(_sweep_kernels, name).py_func.__code__, g)
    g["sweep"](G, H, T[:40], S[:40], True, 1e-9, 1e-9, plain[2], plain[3])
    np.testing.assert_array_equal(plain[2], plain[0])
