"""robot.ik_all for 7-joint arms with one joint held fixed, and 6R arms with a spherical shoulder.

Independent references: forward kinematics of every returned solution (it must
reproduce the target to 1e-9 of the arm's reach), the generating configuration
(it must be among the solutions when the fixed joint is given its value), the
NumPy reference path against the Numba kernel, the DH and URDF models of the
same arm (same solution sets), and one-call-per-pose loops against batches.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import Link, SerialRobot, load_robot, models, se3
from kinchain.ik import _families, _nearest, _sweep, analytic

TOL = 1e-9
pytestmark = pytest.mark.filterwarnings("ignore:`q` is outside the joint limits")


@pytest.fixture(scope="module")
def panda_urdf(urdf_dir):
    return load_robot(urdf_dir / "panda.urdf", tip="panda_link8")


@pytest.fixture(scope="module")
def iiwa_urdf(urdf_dir):
    return load_robot(urdf_dir / "kuka_iiwa.urdf")


def _wrapdiff(a, b):
    return np.abs(np.angle(np.exp(1j * (a - b))))


def _check(robot, q, sol, T=None, generating=True):
    """Valid solutions reproduce their targets; the generating q is among them (each pose)."""
    T = robot.fk(q) if T is None else T
    ref = np.broadcast_to(T[..., None, :, :], sol.q.shape[:-1] + (4, 4))[sol.valid]
    T_sol = robot.fk(sol.q[sol.valid])
    reach = sol.length_scale
    np.testing.assert_allclose(T_sol[..., :3, 3], ref[..., :3, 3], atol=TOL * reach, rtol=0)
    np.testing.assert_allclose(T_sol[..., :3, :3], ref[..., :3, :3], atol=2 * TOL, rtol=0)
    assert np.all(np.isnan(sol.q[~sol.valid]))
    if generating:
        d = np.where(sol.valid, np.max(_wrapdiff(np.where(sol.valid[..., None], sol.q, 9.0), q[..., None, :]),
                                       axis=-1), np.inf)
        missing = int(np.sum(d.min(axis=-1) > 1e-6))
        assert missing == 0, f"generating q missing for {missing} poses"
    inside = robot.within_limits(np.where(sol.valid[..., None], sol.q, 0.0))
    np.testing.assert_array_equal(sol.within_limits, sol.valid & inside)


@pytest.mark.parametrize("name, free_joint, family", [
    ("panda", 6, "pieper_shoulder"), ("iiwa14", 2, "pieper"), ("iiwa14", 6, "pieper_shoulder"),
    ("iiwa14", 0, "pieper"),
])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_dh_models_every_solution_and_the_generating_one(name, free_joint, family, backend):
    robot = getattr(models, name)()
    rng = np.random.default_rng(3)
    q = robot.random_q(300 if backend == "numba" else 60, rng=rng)
    sol = analytic.ik_all(robot.chain, robot.fk(q), qlim=robot.qlim, revolute=robot.revolute,
                          free=q[:, free_joint], free_joint=free_joint, backend=backend)
    assert sol.family == family and sol.free_joint == free_joint and sol.q.shape == (len(q), 8, 7)
    np.testing.assert_array_equal(sol.free, q[:, free_joint])
    np.testing.assert_allclose(sol.q[..., free_joint][sol.valid],
                               np.broadcast_to(q[:, free_joint, None], sol.valid.shape)[sol.valid], atol=1e-15)
    _check(robot, q, sol)


def test_default_free_joint_is_q7_for_panda_and_q3_for_iiwa(panda):
    iiwa = models.iiwa14()
    assert analytic.default_free_joint(panda.chain) == 6
    assert analytic.default_free_joint(iiwa.chain) == 2
    assert analytic.default_free_joint(models.puma560().chain) is None
    q = iiwa.configs["ready"]
    by_name = iiwa.ik_all(iiwa.fk(q), free=q[2], free_joint="q3")
    by_default = iiwa.ik_all(iiwa.fk(q), free=q[2])
    np.testing.assert_array_equal(by_name.q, by_default.q)


def test_fresh_process_stays_on_numpy_for_a_few_poses():
    """A process solving a few poses (the CLI) neither imports Numba nor compiles anything."""
    import subprocess
    import sys

    code = ("import sys; from kinchain import models; p = models.panda(); q = p.configs['ready']; "
            "s = p.ik_all(p.fk(q), free=q[6]); r = p.ik(p.fk(q), q); "
            "print(int(s.count) >= 1, bool(r.success), int(r.iterations), 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True", "0", "False"]


def test_kernel_and_numpy_reference_agree(panda):
    rng = np.random.default_rng(7)
    q = panda.random_q(100, rng=rng)
    free = q[:, 6] + rng.normal(0.0, 0.3, size=100)       # other fixed values than the generating ones
    kw = {"qlim": panda.qlim, "revolute": panda.revolute, "free": free}
    a = analytic.ik_all(panda.chain, panda.fk(q), backend="numba", **kw)
    b = analytic.ik_all(panda.chain, panda.fk(q), backend="numpy", **kw)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(a.q[a.valid], b.q[b.valid], atol=1e-9)
    assert a.branch == b.branch


def test_single_pose_latency_path_agrees_with_numpy(panda, monkeypatch):
    """One C-contiguous pose with a float `free` goes through `_one_pose` (kernel 4, one target),
    also for a frozen pose and a NumPy scalar; same solutions and verdicts as the NumPy reference, FK-checked."""
    analytic.ik_all(panda.chain, panda.fk(panda.random_q(2, rng=0)), qlim=panda.qlim, free=0.0, backend="numba")
    calls = []
    real = analytic._one_pose
    monkeypatch.setattr(analytic, "_one_pose", lambda *a: calls.append(1) or real(*a))
    rng = np.random.default_rng(11)
    q = panda.random_q(20, rng=rng)
    for i, (Ti, f) in enumerate(zip(panda.fk(q), q[:, 6] + rng.normal(0.0, 0.2, 20))):
        Ti = np.ascontiguousarray(Ti)
        if i % 2:
            Ti.setflags(write=False)
        one = panda.ik_all(Ti, free=float(f) if i % 3 else np.float64(f))
        ref = analytic.ik_all(panda.chain, Ti[None], qlim=panda.qlim, free=float(f), backend="numpy")
        assert one.q.shape == (8, 7) and one.free == f and one.free_joint == 6
        np.testing.assert_array_equal(one.valid, ref.valid[0])
        np.testing.assert_array_equal(one.within_limits, ref.within_limits[0])
        np.testing.assert_allclose(one.q[one.valid], ref.q[0][ref.valid[0]], atol=1e-9)
        _check(panda, q[i], one, T=Ti, generating=False)
    assert len(calls) == 20 and analytic._one_pose(analytic._plan(panda.chain), panda.chain, Ti, 0.1, panda.qlim,
                                                   TOL) is not None


def test_panda_dh_and_urdf_agree(panda, panda_urdf):
    rng = np.random.default_rng(11)
    q = panda.random_q(100, rng=rng)
    T = panda.fk(q)
    np.testing.assert_allclose(panda_urdf.fk(q), T, atol=1e-12)       # the same flange frame
    a, b = panda.ik_all(T, free=q[:, 6]), panda_urdf.ik_all(T, free=q[:, 6])
    assert a.family == b.family and a.branch == b.branch
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(a.q[a.valid], b.q[b.valid], atol=1e-9)
    _check(panda_urdf, q, b)


def test_iiwa_dh_and_urdf_agree(iiwa_urdf):
    iiwa = models.iiwa14()
    rng = np.random.default_rng(12)
    q = iiwa.random_q(100, rng=rng)
    T_urdf = iiwa_urdf.fk(q)
    np.testing.assert_allclose(iiwa.fk(q) @ se3.transl([0.0, 0.0, -0.045]), T_urdf, atol=1e-10)  # link 7 vs flange
    a = iiwa.ik_all(T_urdf @ se3.transl([0.0, 0.0, 0.045]), free=q[:, 2])
    b = iiwa_urdf.ik_all(T_urdf, free=q[:, 2])
    np.testing.assert_array_equal(a.valid, b.valid)
    # joint space is ill-conditioned near the wrist singularity (q6 ~ 0), so 1e-6 there
    np.testing.assert_allclose(a.q[a.valid], b.q[b.valid], atol=1e-6)
    _check(iiwa_urdf, q, b)


def test_sweep_over_the_self_motion(panda):
    q = panda.configs["ready"]
    sweep = q[6] + np.linspace(-0.5, 0.5, 11)
    sol = panda.ik_all(panda.fk(q), free=sweep)
    assert sol.q.shape == (11, 8, 7) and sol.free.shape == (11,)
    assert np.all(sol.count >= 1)                                      # the pose stays reachable
    np.testing.assert_allclose(sol.q[..., 6][sol.valid], np.broadcast_to(sweep[:, None], (11, 8))[sol.valid],
                               atol=1e-12)
    _check(panda, np.broadcast_to(q, (11, 7)), sol, T=np.broadcast_to(panda.fk(q), (11, 4, 4)), generating=False)
    d = np.nanmax(_wrapdiff(sol.q[5], q), axis=-1)                     # sweep[5] is q7 itself
    assert np.nanmin(d) < 1e-9


def test_batch_with_sweep_equals_loop(panda):
    rng = np.random.default_rng(5)
    q = panda.random_q(4, rng=rng)
    T = panda.fk(q)
    free = np.array([-0.4, 0.1, 0.9])
    sol = panda.ik_all(T[:, None], free=free)
    assert sol.q.shape == (4, 3, 8, 7) and sol.free.shape == (4, 3)
    for i in range(4):
        for f in range(3):
            one = panda.ik_all(T[i], free=float(free[f]))
            np.testing.assert_array_equal(one.valid, sol.valid[i, f])
            np.testing.assert_allclose(one.q[one.valid], sol.q[i, f][sol.valid[i, f]], atol=1e-12)


def test_degrees(panda):
    q = panda.configs["ready"]
    rad = panda.ik_all(panda.fk(q), free=q[6])
    deg = panda.ik_all(panda.fk(q), free=np.rad2deg(q[6]), degrees=True)
    np.testing.assert_allclose(deg.q[deg.valid], np.rad2deg(rad.q[rad.valid]), atol=1e-9)
    assert deg.free == pytest.approx(np.rad2deg(q[6]))


def test_default_free_value_is_the_middle_of_the_limits():
    iiwa = models.iiwa14()
    q = iiwa.configs["ready"]                       # q3 = 0 = the middle of its limits
    sol = iiwa.ik_all(iiwa.fk(q)[None])
    assert sol.free.shape == (1,) and sol.free[0] == 0.0
    _check(iiwa, q[None], sol)


def _random_dh(rng, zero_a=(), zero_d=()):
    rows = []
    for i in range(7):
        a = 0.0 if i in zero_a else rng.uniform(0.05, 0.4) * rng.choice([-1, 1])
        d = 0.0 if i in zero_d else rng.uniform(0.05, 0.5) * rng.choice([-1, 1])
        alpha = rng.uniform(0.4, 1.3) * rng.choice([-1, 1])
        rows.append(Link(a=a, d=d, alpha=alpha, offset=rng.uniform(-1, 1)))
    return rows


@pytest.mark.parametrize("kind", ["srs", "panda_like", "shoulder6"])
def test_random_arms_of_the_same_families(kind):
    """Random standard-DH arms with the axis structure only: SRS (axes 1-3 and 5-7 meet; q3 fixed),
    Panda-like (axes 1-3 meet, axes 5, 6 meet, offset axis 7; q7 fixed), and 6R arms with a
    spherical shoulder (axes 1-3 meet, axes 5, 6 meet)."""
    rng = np.random.default_rng({"srs": 1, "panda_like": 2, "shoulder6": 3}[kind])
    for trial in range(4):
        if kind == "srs":    # z0, z1, z2 through one point: a1 = a2 = d2 = 0; z4, z5, z6 too: a5 = a6 = d6 = 0
            links = _random_dh(rng, zero_a=(0, 1, 4, 5), zero_d=(1, 5))
        elif kind == "panda_like":   # a5 = 0: z4 and z5 meet
            links = _random_dh(rng, zero_a=(0, 1, 4), zero_d=(1,))
        else:
            links = _random_dh(rng, zero_a=(0, 1, 4), zero_d=(1,))[:6]
        robot = SerialRobot(links, name=f"random_{kind}")
        q = rng.uniform(-np.pi, np.pi, size=(50, robot.n))
        if kind == "shoulder6":
            sol = robot.ik_all(robot.fk(q))
            assert sol.family == "pieper_shoulder"
        else:
            j = 2 if kind == "srs" else 6
            sol = robot.ik_all(robot.fk(q), free=q[:, j], free_joint=j)
            assert sol.family == ("pieper" if kind == "srs" else "pieper_shoulder")
        _check(robot, q, sol)


def test_spherical_shoulder_6r_numpy_and_kernel_agree():
    rng = np.random.default_rng(4)
    robot = SerialRobot(_random_dh(rng, zero_a=(0, 1, 4), zero_d=(1,))[:6])
    q = rng.uniform(-np.pi, np.pi, size=(40, 6))
    kw = {"qlim": robot.qlim, "revolute": robot.revolute}
    a = analytic.ik_all(robot.chain, robot.fk(q), backend="numba", **kw)
    b = analytic.ik_all(robot.chain, robot.fk(q), backend="numpy", **kw)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(a.q[a.valid], b.q[b.valid], atol=1e-9)
    assert a.branch[0] == "shoulder=noflip elbow=up wrist=left"


def test_errors(panda):
    iiwa = models.iiwa14()
    T = panda.fk(panda.configs["ready"])
    with pytest.raises(NotImplementedError, match=r"no closed form with q4 \(free_joint=3\) fixed.*free_joint=2"):
        iiwa.ik_all(iiwa.fk(iiwa.configs["ready"]), free_joint=3)
    with pytest.raises(NotImplementedError, match=r"7-joint chain with any one joint fixed.*q3 fixed: .*robot\.ik"):
        SerialRobot([Link(a=0.3, alpha=0.7, d=0.1)] * 7).ik_all(np.eye(4))
    with pytest.raises(ValueError, match=r"`free_joint` must be in 0\.\.6 \(an index into q\); got 7"):
        panda.ik_all(T, free_joint=7)
    with pytest.raises(TypeError, match=r"`free_joint` must be a joint index \(int\) or name; got float"):
        panda.ik_all(T, free_joint=6.0)
    with pytest.raises(ValueError, match=r"`free_joint` must be a joint index or one of \('q1'"):
        panda.ik_all(T, free_joint="elbow")
    with pytest.raises(ValueError, match=r"`free` and `free_joint` are for 7-joint arms; this chain has 6 joints"):
        models.puma560().ik_all(np.eye(4), free=0.1)
    with pytest.raises(ValueError, match=r"`free` must broadcast with the batch shape of `T` \(2,\); got \(3,\)"):
        panda.ik_all(np.stack([T, T]), free=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"`free` must be finite"):
        panda.ik_all(T, free=np.nan)
    with pytest.raises(TypeError, match=r"`free` must be array_like of numbers; got str"):
        panda.ik_all(T, free="q7")


def _load_kernels(robot, T):
    analytic.ik_all(robot.chain, T[:1], qlim=robot.qlim, backend="numba")


def _numpy_only(monkeypatch):
    from kinchain.ik import _analytic_kernels

    monkeypatch.setattr(analytic, "_KERNELS", [None])
    monkeypatch.setattr(_analytic_kernels, "load", lambda: None)


def _outside_self_motion(robot, n_targets, seed):
    """Targets from random in-limit q whose closed form at the mid-limits value of the free joint has no
    in-limit solution (checked with ik_all itself, the independent part being FK of what robot.ik returns)."""
    j = analytic.default_free_joint(robot.chain)
    mid = robot.qlim.mean(axis=1)
    q = robot.random_q(4 * n_targets, rng=np.random.default_rng(seed))
    T = robot.fk(q)
    at_mid = robot.ik_all(T, free=mid[j])
    keep = ~at_mid.within_limits.any(axis=-1)
    assert keep.sum() >= n_targets // 2, "the Panda's q7 = 0 should miss many random poses"
    return T[keep][:n_targets], mid, j


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_ik_sweeps_the_free_joint_when_q0s_value_misses(panda_urdf, backend, monkeypatch):
    """Poses whose self-motion excludes q0's q7 are solved by the closed form (iterations == 0), in limits."""
    robot = panda_urdf
    T, mid, j = _outside_self_motion(robot, 40, seed=11)
    if backend == "numba":
        pytest.importorskip("numba")
        _load_kernels(robot, T)
    else:
        _numpy_only(monkeypatch)
    res = robot.ik(T, mid)
    solved = res.iterations == 0
    assert solved.mean() > 0.9                                   # the sweep answers nearly all of them
    assert res.success.all()
    assert robot.within_limits(res.q).all()
    np.testing.assert_allclose(robot.fk(res.q), T, atol=1e-9 * _families._plan(robot.chain).geo.scale)
    assert np.all(np.abs(res.q[solved, j] - mid[j]) > 1e-6)      # another value of q7 than q0's
    for k in np.flatnonzero(solved)[:5]:                         # one target at a time: the same answer
        one = robot.ik(T[k], mid)
        assert int(one.iterations) == 0
        np.testing.assert_allclose(one.q, res.q[k], atol=1e-12)


def test_sweep_kernel_and_numpy_twin_pick_the_same(panda_urdf, monkeypatch):
    pytest.importorskip("numba")
    robot = panda_urdf
    T, mid, _ = _outside_self_motion(robot, 60, seed=12)
    _load_kernels(robot, T)
    a, _, miss_a = _nearest.nearest(robot, T, mid, fill=False)
    _numpy_only(monkeypatch)
    b, _, miss_b = _nearest.nearest(robot, T, mid, fill=False)
    n = robot.n
    ok = a[:, n + 2] > 0.5
    np.testing.assert_array_equal(ok, b[:, n + 2] > 0.5)
    assert miss_a == miss_b
    np.testing.assert_allclose(a[ok, :n], b[ok, :n], atol=1e-9)


def test_sweep_takes_the_first_value_with_a_solution(panda_urdf):
    """The sweep tries the free joint's values coarse to fine, nearest to q0's first at each level, and
    answers with the first that has an in-limit solution: none exists at a value tried before the returned
    one (checked on the sweep's own grid with ik_all), and the order visits every grid value once."""
    robot = panda_urdf
    T, mid, j = _outside_self_motion(robot, 20, seed=13)
    res = robot.ik(T, mid)
    grid = _sweep._sweep_grid(_families._plan(robot.chain), robot.qlim, j)
    order = _sweep._sweep_order(grid, np.full(len(T), mid[j]))
    np.testing.assert_array_equal(np.sort(order, axis=-1), np.broadcast_to(np.arange(len(grid)), order.shape))
    first4 = np.sort(grid[order[0, :4]])
    np.testing.assert_allclose(np.diff(first4), (grid[-1] - grid[0] + grid[1] - grid[0]) / 4)   # spread first
    inside = robot.ik_all(T[:, None], free=grid).within_limits.any(axis=-1)     # (targets, grid)
    swept = np.flatnonzero(res.iterations == 0)
    assert swept.size > 0
    for k in swept:
        pos = int(np.flatnonzero(np.abs(grid[order[k]] - res.q[k, j]) < 1e-9)[0])
        assert inside[k, order[k, pos]] and not inside[k, order[k, :pos]].any()
