"""robot.ik's NumPy tier (ik/_scalar.py): the kernels' source on plain floats, one target.

References: the compiled Numba kernels (the same source compiled: every slot equal to
1e-12), the batched NumPy subproblems (``backend="numpy"``: an independent formulation,
to 1e-9) and forward kinematics of every answer; robot.ik's compiled latency path for the
pick (same solution to 1e-12, the 7-joint sweep included). The lecture arm (4 joints) has
no closed form and is not in these tests.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from kinchain import models
from kinchain.ik import _nearest, _scalar, analytic
from kinchain.ik._families import _plan

pytestmark = pytest.mark.filterwarnings("ignore:`q` is outside the joint limits")

ARMS = ("puma560", "stanford", "ur5", "panda", "iiwa14")


def _angle_diff(robot, a, b):
    return np.where(robot.revolute, np.angle(np.exp(1j * (a - b))), a - b)


@pytest.mark.parametrize("name", ARMS)
def test_every_slot_equals_the_compiled_kernel_and_the_numpy_reference(name):
    robot = getattr(models, name)()
    rng = np.random.default_rng(5)
    q = robot.random_q(40, rng=rng)
    q[:4, 4] = 0.0 if name != "panda" else q[:4, 4]               # wrist singularities (6R arms)
    T = robot.fk(q)
    free = q[:, 6] + rng.normal(0.0, 0.3, 40) if robot.n == 7 else None   # 7R: other fixed values too
    kw = {"qlim": robot.qlim, "revolute": robot.revolute}
    plan = _plan(robot.chain)
    compiled = 0
    for t in range(len(T)):
        extra = {} if free is None else {"free": free[t]}
        got = _scalar.solve_all(plan, robot.qlim, T[t], None if free is None else free[t])
        assert got is not None
        Q, F, B = got
        ref = analytic.ik_all(robot.chain, T[t], backend="numba", **kw, **extra)
        keep = ~((F[0, :, 2] > 1e-12) & (F[0, :, 2] < 1e-3))         # near misses: ik_all polishes them
        np.testing.assert_array_equal(B[0, keep], ref._B.reshape(8, 3)[keep])
        same = keep & B[0, :, 0] & ~B[0, :, 2]    # (singular: the free pair q4/q6 may split noise differently)
        assert np.all(np.abs(Q[0, same] - ref.q[same]) <= 1e-12)
        compiled += int(same.sum())
        numpy = analytic.ik_all(robot.chain, T[t], backend="numpy", **kw, **extra)
        both = B[0, :, 0] & numpy.valid
        regular = both & ~numpy.singular
        assert np.all(np.abs(_angle_diff(robot, Q[0, regular], numpy.q[regular])) < 1e-9)
        Tq = robot.fk(Q[0, B[0, :, 0]])
        assert np.abs(Tq - T[t]).max(initial=0.0) < 1e-8
    assert compiled >= 40 * 4                                        # most slots compared, not skipped


@pytest.mark.parametrize("name", ARMS)
def test_robot_ik_pick_equals_the_compiled_latency_path(name):
    robot = getattr(models, name)()
    rng = np.random.default_rng(9)
    q = robot.random_q(60, rng=rng)
    T = robot.fk(q)
    starts = np.where(np.arange(60)[:, None] % 2 == 0, q + 0.01, robot.random_q(60, rng=rng))  # far starts too
    plan = _plan(robot.chain)
    robot.ik(T[0], q[0])                                             # loads the kernels (compiled tier)
    assert analytic._KERNELS[0] is not None
    swept = answered = 0
    for t in range(60):
        analytic._SPENT[0] = 0.0
        got = _scalar.one_pose(plan, robot, np.ascontiguousarray(T[t]), starts[t], 1e-9, 1e-9)
        ref = _nearest.one_pose(robot, np.ascontiguousarray(T[t]), starts[t], 1e-9, 1e-9)
        if ref is None:              # the compiled path left it to the general path: compare with robot.ik
            ref = robot.ik(T[t], starts[t], method="analytic")._out
            if not ref[0, robot.n + 2]:
                continue
        if got is None:
            continue
        answered += 1
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        assert np.abs(robot.fk(got[0, :robot.n]) - T[t]).max() < 1e-8
        if robot.n == 7:
            swept += abs(got[0, plan.data["default_free"]] - starts[t, plan.data["default_free"]]) > 1e-12
    assert answered >= 50
    if robot.n == 7:
        assert swept >= 3                                            # the sweep of the fixed joint was exercised


def test_bad_targets_and_near_misses_go_to_the_general_path(puma):
    plan = _plan(puma.chain)
    q = np.array([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
    T = puma.fk(q)
    analytic._SPENT[0] = 0.0
    assert _scalar.one_pose(plan, puma, 2.0 * T, q, 1e-9, 1e-9) is None            # not rigid
    far = T.copy()
    far[:3, 3] += 10.0
    assert _scalar.one_pose(plan, puma, far, q, 1e-9, 1e-9) is None                 # unreachable
    analytic._SPENT[0] = 1.0
    assert _scalar.one_pose(plan, puma, T, q, 1e-9, 1e-9) is None                   # time to load Numba
    analytic._SPENT[0] = 0.0


def test_fresh_process_answers_from_the_scalar_path_without_numba():
    code = ("import sys, numpy as np; from kinchain import models; from kinchain.ik import _scalar; "
            "calls = []; orig = _scalar.one_pose; "
            "_scalar.one_pose = lambda *a: calls.append(1) or orig(*a); "
            "r = models.ur5(); Q = r.random_q(20, rng=1); T = r.fk(Q); "
            "res = [r.ik(np.ascontiguousarray(T[k]), Q[k] + 0.01) for k in range(20)]; "
            "ok = all(bool(x.success) and np.abs(r.fk(x.q) - T[k]).max() < 1e-9 for k, x in enumerate(res)); "
            "print(ok, len(calls), 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "19", "False"]    # the first call detects the family (general path)


@pytest.mark.parametrize("name", ARMS)
def test_branch_search_equals_the_full_enumeration(name):
    """robot.ik's NumPy tier searches only the branches that can hold the nearest candidate (`_scalar._nearest`);
    the reference enumerates all 8 candidates, sorts them and FK-checks in that order (`_nearest_all`): the same
    row (bit for bit), False or None, for near and far starts, several fixed-joint values and tight limits
    (which prune branches and leave poses without an in-limit candidate)."""
    robot = getattr(models, name)()
    rng = np.random.default_rng(11)
    q = robot.random_q(120, rng=rng)
    q[:6, 4] = 0.0                                                   # wrist singularities
    T = robot.fk(q)
    starts = np.where(np.arange(120)[:, None] % 3 == 0, q + 0.01, robot.random_q(120, rng=rng))
    starts[1::3] = q[1::3] + rng.normal(0.0, 0.3, starts[1::3].shape)
    plan = _plan(robot.chain)
    sub, code, j, offset = _scalar._sub_plan(plan)
    m = _scalar._src()
    tight = np.clip(robot.qlim * 0.6, -1.5, 1.5)
    outcomes = set()
    for qlim in (robot.qlim, tight):
        G = _scalar._params(sub, qlim)
        ctx = _scalar._context(sub, G, code, robot.n)
        for t in range(len(T)):
            Tl = np.ascontiguousarray(T[t]).ravel().tolist()
            Td = dict(zip(_scalar._KEYS, Tl))
            s = starts[t].tolist()
            values = [0.0] if j is None else [s[j] + offset] + list(np.linspace(*qlim[j], 5) + offset)
            for fval in values:
                ref = _scalar._nearest_all(m, code, G, Td, fval, s, robot.n)
                got = _scalar._nearest(ctx, code, G, _scalar._target(ctx[0], Tl), Tl, fval, s)
                assert got == ref
                outcomes.add("row" if ref else repr(ref))
                if ref:                                              # an answer: FK of its q is the target
                    assert np.abs(robot.fk(np.array(ref[:robot.n])) - T[t]).max() < 1e-8
    assert {"row", "False"} <= outcomes                              # both answers and misses were compared
