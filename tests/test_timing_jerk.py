"""traj.jerk_limited and jerk_limited_batch against Ruckig (PyPI ruckig, the field's reference)."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import _jerk, models, traj

ruckig = pytest.importorskip("ruckig")
PANDA = models.panda()
V, A, J = PANDA.vlim, PANDA.alim, PANDA.jlim


def _ruckig(q0, q1, qd0=None, qdd0=None, qd1=None, qdd1=None, v=V, a=A, j=J):
    n = q0.shape[0]
    inp = ruckig.InputParameter(n)
    z = np.zeros(n)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity = (z if qd0 is None else qd0).tolist()
    inp.current_acceleration = (z if qdd0 is None else qdd0).tolist()
    inp.target_velocity = (z if qd1 is None else qd1).tolist()
    inp.target_acceleration = (z if qdd1 is None else qdd1).tolist()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
    out = ruckig.Trajectory(n)
    res = ruckig.Ruckig(n).calculate(inp, out)
    assert res in (ruckig.Result.Working, ruckig.Result.Finished)
    return out.duration


def test_rest_to_rest_batch_matches_ruckig_on_thousands_of_moves():
    rng = np.random.default_rng(0)
    B = 3000
    q0 = PANDA.random_q(B, rng=rng)
    q1 = PANDA.random_q(B, rng=rng)
    short = rng.random(B) < 0.3
    q1[short] = q0[short] + rng.uniform(-0.02, 0.02, (int(short.sum()), 7))   # profiles that never reach v or a
    batch = traj.jerk_limited_batch(q0, q1, vmax=V, amax=A, jmax=J)
    want = np.array([_ruckig(a, b) for a, b in zip(q0, q1)])
    assert np.max(np.abs(batch.duration - want)) < 1e-6
    # the NumPy closed form (no Numba) is a second implementation of the same profiles
    T, jerk, total = _jerk.rest_profiles(q0, q1, V, A, J)
    assert np.allclose(total, batch.duration, rtol=0, atol=1e-12) and np.allclose(T, batch.T, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_rest_to_rest_trajectory_within_limits_and_on_target(seed):
    rng = np.random.default_rng(seed)
    q0, q1 = PANDA.random_q(2, rng=rng)
    tr = traj.jerk_limited(q0, q1, vmax=V, amax=A, jmax=J)
    assert tr.duration == pytest.approx(_ruckig(q0, q1), abs=1e-6)
    d = tr(np.linspace(0.0, tr.duration, 20001))
    for arr, lim in ((d.qd, V), (d.qdd, A), (d.qddd, J)):
        assert np.all(np.abs(arr) <= lim * (1 + 1e-9))
    assert np.array_equal(d.q[0], q0) and np.array_equal(d.q[-1], q1)
    assert np.all(d.qd[[0, -1]] == 0) and np.all(d.qdd[[0, -1]] == 0)
    # each derivative is the time derivative of the one before (central differences at random times)
    h = 1e-6
    mid = np.sort(rng.uniform(2 * h, tr.duration - 2 * h, 200))
    lo, hi, at = tr(mid - h), tr(mid + h), tr(mid)
    assert np.allclose((hi.q - lo.q) / (2 * h), at.qd, atol=1e-6)
    assert np.allclose((hi.qd - lo.qd) / (2 * h), at.qdd, atol=1e-5)
    assert np.allclose((hi.qdd - lo.qdd) / (2 * h), at.qddd, atol=1e-3)


def test_nonzero_start_and_target_states_match_ruckig():
    rng = np.random.default_rng(5)
    worst = 0.0
    for k in range(300):
        q0, q1 = PANDA.random_q(2, rng=rng)
        st = [rng.uniform(-0.6, 0.6, 7) * V, rng.uniform(-0.5, 0.5, 7) * A,
              rng.uniform(-0.6, 0.6, 7) * V, rng.uniform(-0.5, 0.5, 7) * A]
        if k % 3 == 0:
            st[2], st[3] = np.zeros(7), np.zeros(7)
        tr = traj.jerk_limited(q0, q1, vmax=V, amax=A, jmax=J, qd0=st[0], qdd0=st[1], qd1=st[2], qdd1=st[3])
        worst = max(worst, abs(tr.duration - _ruckig(q0, q1, *st)))
        d = tr(np.linspace(0.0, tr.duration, 2001))
        assert np.allclose(d.q[0], q0, atol=1e-9) and np.allclose(d.qd[0], st[0], atol=1e-9)
        assert np.allclose(d.q[-1], q1, atol=1e-9) and np.allclose(d.qd[-1], st[2], atol=1e-9)
        assert np.allclose(d.qdd[-1], st[3], atol=1e-7)
        assert np.all(np.abs(d.qd) <= V * (1 + 1e-9) + 1e-12) and np.all(np.abs(d.qddd) <= J * (1 + 1e-9))
        assert np.all(np.abs(d.qdd) <= A * (1 + 1e-9) + 1e-12)
    assert worst < 1e-6


def test_batch_trajectory_and_shapes():
    q0 = np.zeros((2, 3, 7))
    q1 = PANDA.random_q((2, 3), rng=1)
    batch = traj.jerk_limited_batch(q0, q1, vmax=V, amax=A, jmax=J)
    assert batch.duration.shape == (2, 3) and batch.T.shape == (2, 3, 7, 8)
    one = batch.trajectory((1, 2))
    assert one.duration == pytest.approx(float(batch.duration[1, 2]))
    assert np.allclose(one.q[-1], q1[1, 2]) and one.qddd is not None


@pytest.mark.parametrize("kwargs, match", [
    (dict(vmax=0.0), "`vmax` must be finite and > 0"),
    (dict(amax=np.inf), "`amax` must be finite and > 0"),
    (dict(jmax=np.nan), "`jmax` must be finite and > 0"),
    (dict(jmax=[1.0, 2.0]), "`jmax` must be a number or have shape \\(7,\\)"),
    (dict(qd0=[1.0, 2.0]), "`qd0`"),
])
def test_bad_input(kwargs, match):
    args = dict(vmax=V, amax=A, jmax=J) | kwargs
    with pytest.raises(ValueError, match=match):
        traj.jerk_limited(np.zeros(7), np.ones(7), **args)


def test_unreachable_state_is_a_clear_error():
    with pytest.raises(ValueError, match="no jerk-limited motion between these states: target velocity"):
        traj.jerk_limited(np.zeros(1), np.ones(1), vmax=1.0, amax=1.0, jmax=1.0, qd1=5.0)


def _ruckig_line(q0, q1):
    """The fastest jerk-limited motion along the segment: Ruckig for one DoF, the arc length lam, with the
    limits the joints put on it (lam' <= min v_i / |e_i|, the same for acceleration and jerk)."""
    d = q1 - q0
    L = np.linalg.norm(d)
    e = np.abs(d) / L
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [L]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = ([float(np.min(x / e))] for x in (V, A, J))
    out = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, out)
    return out.duration


def _dense_ok(tr, count=40001):
    d = tr(np.linspace(0.0, tr.duration, count))
    for arr, lim in ((d.qd, V), (d.qdd, A), (d.qddd, J)):
        assert np.all(np.abs(arr) <= lim * (1 + 1e-9)), np.max(np.abs(arr) / lim)
    return d


def test_time_optimal_polygon_with_jerk_is_the_sum_of_straight_line_optima():
    P = PANDA.random_q(5, rng=3)
    tr = traj.time_optimal(P, robot=PANDA, jmax=J)
    want = sum(_ruckig_line(a, b) for a, b in zip(P[:-1], P[1:]))
    assert tr.duration == pytest.approx(want, rel=1e-9)
    d = _dense_ok(tr)
    assert np.allclose(d.q[[0, -1]], P[[0, -1]], atol=1e-12) and tr.qddd is not None


@pytest.mark.parametrize("seed", range(3))
def test_time_optimal_with_jerk_on_blends_and_splines(seed):
    from scipy.interpolate import CubicSpline

    P = PANDA.random_q(6, rng=10 + seed)
    cs = CubicSpline(np.linspace(0, 1, 6), P, bc_type="clamped")
    for path, kw in ((P, dict(blend=0.1)), (cs, {})):
        lower = traj.time_optimal(path, robot=PANDA, **kw).duration     # no jerk limit: a lower bound
        tr = traj.time_optimal(path, robot=PANDA, jmax=J, **kw)
        assert lower <= tr.duration <= lower * 1.03                      # within 3 % of the best jerk-limited
        d = _dense_ok(tr)
        assert np.all(d.qd[[0, -1]] == 0) and np.allclose(d.qdd[[0, -1]], 0, atol=1e-9)
        assert np.all(np.diff(d.s) >= -1e-12)
        if kw:
            from test_timing import _distance_to_polygon
            assert np.max(_distance_to_polygon(d.q, P)) <= 0.1 * (1 + 1e-9)
        else:
            assert np.allclose(d.q, cs(np.clip(d.s, 0, 1)), atol=1e-12)


def test_jerk_verification_kernel_matches_numpy_and_bounds_the_samples():
    from scipy.interpolate import CubicSpline

    from kinchain import _timing, _topp_kernels

    P = PANDA.random_q(5, rng=31)
    pp, _ = _timing.path_from(CubicSpline(np.linspace(0, 1, 5), P, bc_type="clamped"))
    law = _timing.jerk_law(pp, V, A, J)
    h = np.diff(law.t)
    numpy_r = _timing._interval_ratios(pp, h, law.s, law.sd, law.sdd, law.sddd, V, A, J)
    K = _topp_kernels.load()
    if K is not None:
        kern = np.empty_like(numpy_r)
        # (writeable copies of the robot's frozen limits: the kernel's one compiled signature)
        K.verify_intervals(pp.coef, pp.xb, h, law.s, law.sd, law.sdd, law.sddd, V.copy(), A.copy(), J.copy(), kern)
        assert np.allclose(kern, numpy_r, rtol=1e-12, atol=0)
    ev = _timing.timed_eval(pp, law, 0.0, jerk=True)
    _, qd, qdd, qddd, _ = ev(np.linspace(0.0, law.duration, 50001))
    sampled = np.array([np.max(np.abs(qd) / V), np.max(np.abs(qdd) / A), np.max(np.abs(qddd) / J)])
    bound = _timing.verify_law(pp, law, V, A, J)
    assert np.all(sampled <= bound * (1 + 1e-12)) and np.all(bound <= 1.0)


def test_single_call_fast_path_matches_the_general_path():
    # float64 vectors at rest take one compiled call; lists take the general path (separate kernels)
    P = models.panda()
    rng = np.random.default_rng(7)
    for q0, q1 in zip(P.random_q(5, rng=rng), P.random_q(5, rng=rng)):
        fast = traj.jerk_limited(q0, q1, vmax=P.vlim, amax=P.alim, jmax=P.jlim)
        slow = traj.jerk_limited(q0.tolist(), q1.tolist(), vmax=P.vlim.tolist(), amax=P.alim.tolist(),
                                 jmax=P.jlim.tolist())
        for name in ("t", "q", "qd", "qdd", "qddd"):
            np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast(slow.t[::7]).q, slow(slow.t[::7]).q, rtol=0, atol=1e-12)
    bad = np.array([0.0, np.nan])
    with pytest.raises(ValueError, match="q0"):
        traj.jerk_limited(bad, np.zeros(2), vmax=1.0, amax=1.0, jmax=1.0)
    with pytest.raises(ValueError, match="jmax"):
        traj.jerk_limited(np.zeros(2), np.ones(2), vmax=1.0, amax=1.0, jmax=np.array([1.0, -1.0]))
