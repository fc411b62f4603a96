"""traj.time_optimal on waypoints: straight lines, polygons, blends, bad input (splines: test_timing_splines.py)."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import models, traj

PANDA = models.panda()


def _line_optimum(q0, q1, vmax, amax):
    """Closed form, written in the segment's own parameter lam in [0, 1] (q = q0 + lam d).

    lam' <= V = min_i v_i / |d_i| and |lam''| <= A = min_i a_i / |d_i|; the fastest rest-to-rest motion of
    lam is bang-bang: 1 / V + V / A when V is reached (V^2 / A <= 1), else 2 / sqrt(A).
    """
    d = np.abs(np.asarray(q1, float) - np.asarray(q0, float))
    moving = d > 0
    V = np.min(vmax[moving] / d[moving])
    A = np.min(amax[moving] / d[moving])
    return float(1 / V + V / A) if V * V / A <= 1 else float(2 / np.sqrt(A))


def _single_joint_bound(q0, q1, vmax, amax):
    """No motion can beat its slowest joint moving alone (a lower bound, not the optimum)."""
    d = np.abs(np.asarray(q1, float) - np.asarray(q0, float))
    tri = d * amax <= vmax**2
    return float(np.max(np.where(tri, 2 * np.sqrt(d / amax), d / vmax + vmax / amax)))


def _dense(tr, count=20001):
    return tr(np.linspace(0.0, tr.duration, count))


def _within(tr, vmax, amax, rel=1e-9):
    d = _dense(tr)
    assert np.all(np.abs(d.qd) <= vmax * (1 + rel)), np.max(np.abs(d.qd) / vmax)
    assert np.all(np.abs(d.qdd) <= amax * (1 + rel)), np.max(np.abs(d.qdd) / amax)


@pytest.mark.parametrize("seed", range(20))
def test_straight_line_is_the_analytic_optimum(seed):
    rng = np.random.default_rng(seed)
    q0, q1 = PANDA.random_q(2, rng=rng)
    if seed % 3 == 0:
        q1 = q0 + rng.uniform(-0.05, 0.05, 7)       # short moves: triangular profiles
    tr = traj.time_optimal([q0, q1], robot=PANDA)
    assert tr.duration == pytest.approx(_line_optimum(q0, q1, PANDA.vlim, PANDA.alim), rel=1e-9)
    assert tr.duration >= _single_joint_bound(q0, q1, PANDA.vlim, PANDA.alim) * (1 - 1e-12)
    assert np.array_equal(tr.q[0], q0) and np.allclose(tr.q[-1], q1, rtol=0, atol=1e-12)
    assert np.all(tr.qd[[0, -1]] == 0.0)
    _within(tr, PANDA.vlim, PANDA.alim)
    # on the segment: q - q0 is parallel to q1 - q0 and s is the arc length
    d = _dense(tr, 501)
    lam = (d.q - q0) @ (q1 - q0) / np.sum((q1 - q0) ** 2)
    assert np.allclose(d.q, q0 + lam[:, None] * (q1 - q0), atol=1e-12)
    assert np.allclose(d.s, lam * np.linalg.norm(q1 - q0), atol=1e-12)
    assert np.all(np.diff(d.s) >= 0)


def test_line_agrees_with_trapezoidal_minimum_time():
    q0, q1 = np.zeros(3), np.array([1.0, -0.5, 2.0])
    vmax, amax = np.array([1.0, 2.0, 1.5]), np.array([2.0, 3.0, 1.0])
    tr = traj.time_optimal([q0, q1], vmax=vmax, amax=amax)
    # trapezoidal's synchronized minimum time at its defaults (a second, older implementation)
    ref = traj.trapezoidal(q0, q1, 50, vmax=vmax, amax=amax)
    assert tr.duration <= ref.duration * (1 + 1e-9)
    assert tr.duration == pytest.approx(_line_optimum(q0, q1, vmax, amax), rel=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_polygon_without_blend_is_the_sum_of_segment_optima(seed):
    rng = np.random.default_rng(100 + seed)
    P = PANDA.random_q(6, rng=rng)
    tr = traj.time_optimal(P, robot=PANDA)
    want = sum(_line_optimum(a, b, PANDA.vlim, PANDA.alim) for a, b in zip(P[:-1], P[1:]))
    assert tr.duration == pytest.approx(want, rel=1e-9)
    _within(tr, PANDA.vlim, PANDA.alim)
    at = tr(np.linspace(0, tr.duration, 4001))
    for p in P:           # passes through every waypoint, at rest
        i = np.argmin(np.linalg.norm(at.q - p, axis=1))
        assert np.linalg.norm(at.q[i] - p) < 1e-3
    stops = [np.argmin(np.abs(tr.s - s)) for s in np.cumsum(np.r_[0, np.linalg.norm(np.diff(P, axis=0), axis=1)])]
    assert np.allclose(tr.qd[stops], 0.0, atol=1e-9)


def _distance_to_polygon(X, P):
    best = np.full(X.shape[0], np.inf)
    for a, b in zip(P[:-1], P[1:]):
        d = b - a
        lam = np.clip((X - a) @ d / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(X - (a + lam[:, None] * d), axis=1))
    return best


@pytest.mark.parametrize("blend", [0.01, 0.05, 0.2])
def test_blend_is_shorter_and_stays_within_blend(blend):
    rng = np.random.default_rng(7)
    P = PANDA.random_q(6, rng=rng)
    stop = traj.time_optimal(P, robot=PANDA)
    tr = traj.time_optimal(P, robot=PANDA, blend=blend)
    assert tr.duration < stop.duration
    d = _dense(tr)
    assert np.max(_distance_to_polygon(d.q, P)) <= blend * (1 + 1e-9)
    assert np.allclose(d.q[[0, -1]], P[[0, -1]], atol=1e-12)
    _within(tr, PANDA.vlim, PANDA.alim)
    assert np.all(np.diff(d.s) >= 0) and np.all(tr.qd[[0, -1]] == 0.0)


def test_blend_larger_blends_are_faster():
    P = PANDA.random_q(5, rng=3)
    durations = [traj.time_optimal(P, robot=PANDA, blend=b).duration for b in (0.0, 0.02, 0.1, 0.3)]
    assert all(a > b for a, b in zip(durations, durations[1:]))


def test_repeated_and_reversing_waypoints():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]])        # repeat, then straight back
    for blend in (0.0, 0.1):
        tr = traj.time_optimal(P, vmax=1.0, amax=1.0, blend=blend)
        assert tr.duration == pytest.approx(2 * 2.0, rel=1e-9)             # two 1-unit moves: 2 sqrt(1/1) each
        assert np.allclose(tr.q[-1], 0.0, atol=1e-12)


def test_resampling_is_exact_and_samples_can_be_chosen():
    P = PANDA.random_q(4, rng=5)
    tr = traj.time_optimal(P, robot=PANDA, blend=0.05)
    t = np.sort(np.random.default_rng(0).uniform(0, tr.duration, 50))
    again = tr(t)
    sub = traj.time_optimal(P, robot=PANDA, blend=0.05, t=t)
    assert np.array_equal(again.q, sub.q) and np.array_equal(again.s, sub.s)
    n = traj.time_optimal(P, robot=PANDA, blend=0.05, t=11)
    assert len(n) == 11 and n.t[-1] == pytest.approx(tr.duration)
    # qd is the time derivative of q (central differences of the exact evaluator)
    h = 1e-6
    mid = t[(t > 2 * h) & (t < tr.duration - 2 * h)]
    fd = (tr(mid + h).q - tr(mid - h).q) / (2 * h)
    assert np.allclose(fd, tr(mid).qd, atol=1e-6)


def test_robot_limits_are_the_defaults_and_arguments_override():
    P = PANDA.random_q(3, rng=9)
    a = traj.time_optimal(P, robot=PANDA)
    b = traj.time_optimal(P, vmax=PANDA.vlim, amax=PANDA.alim)
    assert a.duration == b.duration
    slow = traj.time_optimal(P, robot=PANDA, vmax=0.5)
    assert slow.duration > a.duration
    assert np.all(np.abs(_dense(slow).qd) <= 0.5 * (1 + 1e-9))


@pytest.mark.parametrize("kwargs, match", [
    (dict(vmax=0.0, amax=1.0), "`vmax` must be > 0"),
    (dict(vmax=-1.0, amax=1.0), "`vmax` must be > 0"),
    (dict(vmax=np.nan, amax=1.0), "`vmax` must be > 0"),
    (dict(vmax=1.0, amax=[1.0, 2.0, 3.0]), "`amax` must be a number or have shape \\(2,\\)"),
    (dict(vmax=1.0), "finite acceleration limit"),
    (dict(vmax=1.0, jmax=10.0), "`jmax` needs an acceleration limit"),
    (dict(vmax=1.0, amax=1.0, blend=-0.1), "`blend`"),
    (dict(vmax=1.0, amax=1.0, robot=PANDA), "`robot` has 7 joints but the path has 2"),
])
def test_bad_limits(kwargs, match):
    with pytest.raises(ValueError, match=match):
        traj.time_optimal([[0.0, 0.0], [1.0, 1.0]], **kwargs)


@pytest.mark.parametrize("path, match", [
    ([[0.0, np.nan], [1.0, 1.0]], "`path` must be finite"),
    ([[0.0, 1.0]], "shape \\(m, n\\) with m >= 2"),
    ([0.0, 1.0], "shape \\(m, n\\) with m >= 2"),
    ([[1.0, 1.0], [1.0, 1.0]], "all equal"),
])
def test_bad_waypoints(path, match):
    with pytest.raises(ValueError, match=match):
        traj.time_optimal(path, vmax=1.0, amax=1.0)


def test_ur5_needs_an_acceleration_limit():
    ur5 = models.ur5()
    with pytest.raises(ValueError, match="robot.alim"):
        traj.time_optimal(ur5.random_q(2, rng=0), robot=ur5)
    tr = traj.time_optimal(ur5.random_q(2, rng=0), robot=ur5, amax=5.0)
    assert np.all(np.abs(_dense(tr).qd) <= ur5.vlim * (1 + 1e-9))
