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


def _oracle(robot, T, S, qlim, limits):
    """What robot.ik's 7-joint sweep must answer, from the public `ik_all` and the documented rule: the values
    of the fixed joint in the sweep's order (the start's own value, the coarse values by level and nearest
    first, then the fine values nearest first); at the first value with a usable solution (FK-checked, and
    within `qlim` with `limits`), that solution nearest to the start (largest joint difference, revolute joints
    turned by whole turns toward the start where the limits allow; ties to the lower slot). Returns the picks
    (NaN rows: none) and, per target, the candidates of least limit violation over all values, clipped into
    the limits (what a target without a usable solution is seeded with: one of these)."""
    plan = _plan(robot.chain)
    j = plan.data["default_free"]
    grid, fine = _sweep._sweep_grid(plan, qlim, j), _sweep._sweep_grid(plan, qlim, j, True)
    r = robot.with_limits(qlim=qlim)
    N, n = len(T), robot.n
    pick, least = np.full((N, n), np.nan), []
    rev = ~plan.geo.prismatic
    for t in range(N):
        f0 = S[t, j]
        order = np.concatenate([[f0], grid[_sweep._sweep_order(grid, f0)], fine[_sweep._sweep_order(fine, f0, None)]])
        sol = r.ik_all(T[t], free=order)                                      # (values, 8, n)
        cand = sol.q
        viol = (np.maximum(qlim[:, 0] - cand, 0) + np.maximum(cand - qlim[:, 1], 0)).sum(axis=-1)
        viol = np.where(np.isnan(cand[..., 0]), np.inf, viol)
        least.append(np.clip(cand[np.isfinite(viol) & (viol <= viol.min() + 1e-12)], qlim[:, 0], qlim[:, 1]))
        usable = sol.within_limits if limits else sol.valid
        for v in range(len(order)):
            if not usable[v].any():
                continue
            turned = cand[v] + 2 * np.pi * np.floor((S[t] - cand[v]) / (2 * np.pi) + 0.5)
            ok = ~limits | ((turned >= qlim[:, 0]) & (turned <= qlim[:, 1]))
            turned = np.where(rev & ok, turned, cand[v])
            d = np.where(usable[v], np.abs(turned - S[t]).max(axis=-1), np.inf)
            pick[t] = turned[np.flatnonzero(d == d.min())[0]]
            break
    return pick, least


@pytest.mark.parametrize("arm", ["panda_urdf", "iiwa14"])
def test_pruned_sweep_kernel_equals_the_enumeration(arm, case):
    """`_sweep_kernels.sweep` (branches left at the first joint outside its limits) against the enumeration
    of every closed-form solution at every value through the public `ik_all` (`_oracle`): the same picks, the
    same misses, seeds of least limit violation, with and without joint limits, with tight limits and with
    unreachable targets; FK of every answer is its target; plain Python and compiled agree."""
    import types
    import warnings

    from kinchain import models
    from kinchain.ik import _sweep_kernels
    from kinchain.ik._plans import _kernel_params

    robot = case[0] if arm == "panda_urdf" else models.iiwa14()
    n, rng = robot.n, np.random.default_rng(8)
    q = robot.random_q(120, rng=rng)
    T = robot.fk(q)
    T[:6, :3, 3] += 3.0                                       # unreachable at every value: seeds, then LM
    mid = robot.qlim.mean(axis=1)
    S = np.ascontiguousarray(np.where(np.arange(120)[:, None] % 3 == 0, q + 0.01,
                                      np.where(np.arange(120)[:, None] % 3 == 1, mid, robot.random_q(120, rng=rng))))
    robot.ik(T[:2], q0=mid, method="analytic")               # the kernels are loaded
    plan = _plan(robot.chain)
    j = plan.data["default_free"]
    sweep = _sweep._sweep_kernel()
    assert sweep is not None
    misses = 0
    for qlim in (robot.qlim, np.clip(robot.qlim * 0.8, -2.5, 2.5)):
        G = _kernel_params(plan.data["free"][j], qlim, None)
        H = _sweep._sweep_values(plan, qlim, j)[3]
        for limits in (True, False):
            got, seed = np.empty((120, n + 5)), np.empty((120, n))
            m_got = sweep(G, H, T, S, limits, 1e-9, 1e-9, got, seed)
            pick, least = _oracle(robot, T, S, qlim, limits)
            none = np.isnan(pick[:, 0])
            assert m_got == int(none.sum())
            np.testing.assert_allclose(got[:, :n], pick, rtol=0, atol=1e-9)
            ok = got[:, n + 2] > 0.5
            assert np.array_equal(ok, ~none)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")               # (without limits answers may lie outside them)
                assert np.abs(robot.fk(got[ok, :n]) - T[ok]).max() < 1e-9
            if limits:
                assert np.all((got[ok, :n] >= qlim[:, 0]) & (got[ok, :n] <= qlim[:, 1]))
                for t in np.flatnonzero(none):                # the seed: a least-violation candidate, clipped
                    if len(least[t]):
                        assert np.abs(least[t] - seed[t]).max(axis=-1).min() < 1e-9
                    else:
                        assert np.all(np.isnan(seed[t]))
            assert np.all(np.isnan(seed[~none]))
            misses += int(none.sum())
    assert misses > 4 * 6                                     # unreachable and tightly limited targets compared
    out = (np.empty((40, n + 5)), np.empty((40, n)), np.empty((40, n + 5)), np.empty((40, n)))
    G = _kernel_params(plan.data["free"][j], robot.qlim, None)
    H = _sweep._sweep_values(plan, robot.qlim, j)[3]
    src = _scalar._src()                                      # the kernel's source on plain floats
    g = dict(vars(_sweep_kernels))
    g.update({name: getattr(src, name) for name in _sweep_kernels._BOUND})
    for name in _sweep_kernels._INTERNAL + ("sweep",):
        g[name] = types.FunctionType(getattr(_sweep_kernels, name).py_func.__code__, g)
    g["sweep"](G, H, T[:40], S[:40], True, 1e-9, 1e-9, out[0], out[1])
    sweep(G, H, T[:40], S[:40], True, 1e-9, 1e-9, out[2], out[3])
    np.testing.assert_allclose(out[0], out[2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[1], out[3], rtol=0, atol=1e-12)
