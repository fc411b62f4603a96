"""One compiled signature per kernel: the robot's frozen arrays never compile a read-only variant.

The robot's arrays (qlim, vlim, alim, jlim, configs), trajectory samples and ``np.broadcast_to`` views are
read-only. Numba types a read-only array differently from a writeable one, so a kernel that meets both
compiles (and caches) its machine code twice: seconds on a user's first call. The public entries copy such
arrays where they enter; here each kernel family is driven through its public API with frozen inputs and
writeable ones, then every loaded dispatcher's signatures are inspected for a read-only array type. The
answers with frozen and writeable inputs must also agree (the copy changes nothing).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from kinchain import models, traj

pytest.importorskip("numba")


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _readonly_twins() -> set[tuple[str, str]]:
    """(kernel, signature) of every compiled signature of a kinchain dispatcher that differs from another
    signature of the same dispatcher only in arrays being read-only (a second compile for the same types).

    An argument that is read-only in every call (a frozen packed model such as the analytic plan's
    parameters) has one signature and is no duplicate."""
    from numba.core import types

    def writeable(t):
        if isinstance(t, types.Buffer) and not t.mutable:
            return t.copy(readonly=False)
        if isinstance(t, types.BaseTuple):
            return types.BaseTuple.from_types([writeable(x) for x in t.types])
        return t

    found = set()
    for name, mod in list(sys.modules.items()):
        if not name.startswith("kinchain") or mod is None:
            continue
        for attr, obj in list(vars(mod).items()):
            if not hasattr(obj, "py_func") or not hasattr(obj, "signatures"):
                continue
            seen: dict = {}
            for sig in obj.signatures:
                seen.setdefault(tuple(writeable(t) for t in sig), []).append(sig)
            found |= {(f"{name}.{attr}", str(s)) for group in seen.values() if len(group) > 1 for s in group}
    return found


def _signatures(module: str, kernel: str) -> list:
    return list(getattr(sys.modules[module], kernel).signatures)


@pytest.fixture
def no_new_readonly():
    before = _readonly_twins()
    yield
    new = sorted(_readonly_twins() - before)
    assert not new, f"kernels compiled twice, for writeable and read-only arrays: {new}"


def _both(x):
    """The frozen array and a writeable copy."""
    return _frozen(x), np.array(x, dtype=float)


def test_timing_kernels_take_frozen_limits(no_new_readonly):
    robot = models.panda()
    q0, q1 = robot.configs["home"], robot.configs["ready"]
    assert not (q0.flags.writeable or robot.vlim.flags.writeable)
    lims = dict(vmax=robot.vlim, amax=robot.alim, jmax=robot.jlim)
    copies = {k: v.copy() for k, v in lims.items()}
    a = traj.jerk_limited(q0, q1, **lims)
    b = traj.jerk_limited(q0.copy(), q1.copy(), **copies)
    np.testing.assert_allclose(a.q, b.q)
    c = traj.jerk_limited(q0, q1, **lims, t=50)               # the general (non-fast) path
    d = traj.jerk_limited(q0.copy(), q1.copy(), **copies, t=50)
    np.testing.assert_allclose(c.q, d.q)
    e = traj.jerk_limited_batch(q0, q1, **lims)
    f = traj.jerk_limited_batch(np.stack([q0, q0]), np.stack([q1, q1]), **copies)
    np.testing.assert_allclose(f.duration, e.duration)
    g = traj.time_optimal(np.stack([q0, q1]), robot=robot)
    h = traj.time_optimal(np.stack([q0, q1]), vmax=copies["vmax"], amax=copies["amax"])
    np.testing.assert_allclose(g.duration, h.duration)
    assert not g.t.flags.writeable
    np.testing.assert_allclose(g(g.t).q, g(g.t.copy()).q)        # resampled at its own (frozen) times
    np.testing.assert_allclose(g(g.t).q, g.q, atol=1e-12)
    jt = traj.time_optimal(np.stack([q0, q1]), robot=robot, jmax=robot.jlim)      # jerk-limited timing
    np.testing.assert_allclose(jt(jt.t).q, jt.q, atol=1e-12)
    for kernel in ("scurve_sync", "rest_sampled", "scurve_batch"):
        assert _signatures("kinchain._topp_kernels", kernel), kernel


def test_collision_kernels_take_frozen_configurations(no_new_readonly):
    from kinchain.collision import Scene
    from kinchain.collision._demo import ball_arm

    scene = Scene(ball_arm())
    scene.add_box("wall", [1.0, 0.3, 0.0], (0.1, 0.1, 0.1))
    Q = [[0.0], [0.3], [2.0]]
    hits = []
    for q in _both(Q):
        hits.append(scene.in_collision(q))
        hits.append(scene.check_motion(q[0], q))
        hits.append(scene.check_motion(q, np.broadcast_to(q[2], (3, 1))))   # same-shape broadcast view
        hits.append([scene.colliding_pairs(r) for r in q])
    for x, y in zip(hits[:4], hits[4:]):
        assert np.array_equal(np.asarray(x, dtype=object), np.asarray(y, dtype=object))
    assert hits[0].tolist() == [False, True, False]      # the sphere model's answer (Scene's own example)
    for kernel in ("free_batch", "motion_batch", "hits_rows"):
        assert _signatures("kinchain.collision._kernels", kernel) or kernel == "motion_batch", kernel


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_ik_kernels_take_frozen_poses_and_starts(name, no_new_readonly):
    robot = models.__dict__[name]()
    q0 = next(iter(robot.configs.values()))
    assert not q0.flags.writeable
    rng = np.random.default_rng(3)
    lo, hi = np.clip(robot.qlim[:, 0], -3, 3), np.clip(robot.qlim[:, 1], -3, 3)
    Q = lo + (hi - lo) * rng.uniform(0.3, 0.7, (3, robot.n))
    T = robot.fk(Q)
    outs = []
    for Tx, start in ((_frozen(T), q0), (np.array(T), q0.copy())):
        outs.append(robot.ik(Tx[0], q0=start).q)                                        # one pose
        outs.append(robot.ik(Tx, q0=start).q)                                           # a batch
        outs.append(robot.ik(Tx, q0=np.broadcast_to(start, (3, robot.n))).q)            # same-shape view
        outs.append(robot.ik(Tx[0], q0=start, method="numerical", rng=0).q)
        outs.append(robot.ik(Tx, q0=start, method="numerical", rng=0).q)
        outs.append(robot.ik_all(Tx).q)
    for x, y in zip(outs[:6], outs[6:]):
        np.testing.assert_array_equal(x, y)
    # each reaches its target (forward kinematics, an independent check of the solves)
    np.testing.assert_allclose(robot.fk(outs[1]), T, atol=1e-7)
    np.testing.assert_allclose(robot.fk(outs[4]), T, atol=1e-7)
    assert _signatures("kinchain.ik._lm_kernels", "solve_many")


def test_jacobian_kernels_take_frozen_configurations(no_new_readonly):
    robot = models.panda()
    q = robot.configs["ready"]
    Q = _frozen(np.stack([q, robot.configs["home"]]))
    J = [robot.jacobian(q), robot.jacobian(q.copy()), robot.jacobian(Q), robot.jacobian(np.array(Q))]
    np.testing.assert_array_equal(J[0], J[1])
    np.testing.assert_array_equal(J[2], J[3])
    np.testing.assert_array_equal(J[2][0], J[0])               # the batch's first row is the single call
    assert _signatures("kinchain.robot._jac_kernels", "jac_one")
