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
    exact = traj.time_optimal(P, vmax=1.0, amax=1.0)
    assert exact.duration == pytest.approx(2 * 2.0, rel=1e-12)             # two 1-unit moves: 2 sqrt(1/1) each
    # blend > 0 goes through the grid pass (the reversal is not rounded, the motion stops there): never
    # faster than the closed form, and its constant-sdd intervals lose almost nothing on straight segments
    grid = traj.time_optimal(P, vmax=1.0, amax=1.0, blend=0.1)
    assert 4.0 * (1 - 1e-12) <= grid.duration <= 4.0 * (1 + 1e-6)
    for tr in (exact, grid):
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


def test_follow_reports_speeds_over_vlim_and_retimes_with_a_tool_speed():
    ur5 = models.ur5()
    q0 = np.array([0.1, -1.2, 1.1, -1.3, -1.5, 0.2])
    path = traj.cartesian(ur5.fk(q0), ur5.fk(q0 + 0.3), 40, duration=0.1)
    res = traj.follow(ur5, path, q0)
    assert np.any(res.too_fast) and not res.ok
    assert any("robot.vlim" in line for line in res.problems())
    assert np.array_equal(res.too_fast, np.any(np.abs(res.traj.qd) > ur5.vlim, axis=1))
    fast = res.retime(amax=5.0)
    d = _dense(fast)
    assert np.all(np.abs(d.qd) <= ur5.vlim * (1 + 1e-9)) and np.all(np.abs(d.qdd) <= 5.0 * (1 + 1e-9))
    assert np.allclose(d.q[[0, -1]], res.traj.q[[0, -1]], atol=1e-12)
    slow = res.retime(amax=5.0, tool_speed=0.05)
    assert slow.duration > fast.duration
    p = ur5.fk(_dense(slow, 4001).q)[:, :3, 3]                       # the tool's own speed, from FK
    step = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(_dense(slow, 4001).t)
    assert np.max(step) <= 0.05 * 1.01                                # the Hermite stand-in of the path: 1 %
    assert np.max(step) >= 0.05 * 0.9                                 # and the limit is what binds


def test_cli_time_optimal(capsys):
    from kinchain.cli import main

    assert main(["traj", "panda", "--from", "home", "--via", "0", "-0.5", "0", "-2", "0", "1.8", "0.5",
                 "--to", "ready", "--time-optimal", "--blend", "0.05", "--steps", "20", "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    qd = np.array(doc["qd"])
    assert np.all(np.abs(qd) <= PANDA.vlim * (1 + 1e-9)) and doc["degrees"] is False and len(doc["t"]) == 20
    assert "qddd" in doc and "s" in doc                                # the Panda has jerk limits: used
    assert main(["traj", "--from", "0", "0", "--to", "1", "1", "--time-optimal", "--vmax", "1",
                 "--amax", "2", "--steps", "3"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows.pop(0).startswith("# angles: rad ")                   # the CSV says its angle unit first
    assert rows[0].startswith("t,q1,q2,qd1,qd2,qdd1,qdd2") and float(rows[-1].split(",")[0]) == pytest.approx(1.5)
    assert main(["traj", "ur5", "--from", "home", "--to", "upright", "--time-optimal"]) != 0
    assert "acceleration limit" in capsys.readouterr().err


def test_trajectory_plot_draws_limits_dashed():
    import matplotlib

    matplotlib.use("Agg")
    from kinchain import plot

    tr = traj.time_optimal(PANDA.random_q(3, rng=1), robot=PANDA)
    fig = plot.trajectory(tr, robot=PANDA, joints=[0, 3])
    ax = fig.axes[1]                                                  # qd
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert sorted(round(abs(ln.get_ydata()[0]), 6) for ln in dashed) == [2.175] * 4


def test_via_points_and_bspline_optimal_options():
    P = PANDA.random_q(4, rng=12)
    a = traj.via_points(P, robot=PANDA, optimal=True, corner=0.05)
    b = traj.time_optimal(P, robot=PANDA, blend=0.05)
    assert a.duration == b.duration and len(a) == 100
    geo = traj.bspline(P, 100, duration=10.0)                          # the same spline, parameter 0..10 s
    fast = traj.bspline(P, 80, optimal=True, robot=PANDA)                # parameter 0..1 (duration 1)
    assert len(fast) == 80
    d = fast(np.linspace(0, fast.duration, 2001))
    assert np.allclose(d.q, geo(np.clip(10.0 * d.s, 0.0, 10.0)).q, atol=1e-9)
    assert np.all(np.abs(d.qd) <= PANDA.vlim * (1 + 1e-9))
    with pytest.raises(ValueError, match="optimal=True"):
        traj.via_points(P, robot=PANDA)
    with pytest.raises(ValueError, match="`durations` and `blend`"):
        traj.via_points(P, robot=PANDA, optimal=True, durations=1.0)
