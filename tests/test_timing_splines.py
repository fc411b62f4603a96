"""traj.time_optimal on splines and Trajectories: against a dense toppra reference, limits densely and per interval."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline, CubicSpline, PPoly, make_interp_spline

from kinchain import models, traj

PANDA = models.panda()
V, A = PANDA.vlim, PANDA.alim


def _reference(path, s0, s1, N=10000):
    """toppra (an independent implementation, collocation TOPP-RA) on a dense grid: its duration converges to
    the optimum from above (measured: 0.04 % above at 10,000 points on such paths), so it bounds the optimum."""
    toppra = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    class _Path(toppra.interpolator.AbstractGeometricPath):
        def __call__(self, s, order=0):
            return path(np.asarray(s, dtype=float), order)

        @property
        def dof(self):
            return 7

        @property
        def path_interval(self):
            return np.array([s0, s1])

    inst = algo.TOPPRA([constraint.JointVelocityConstraint(np.c_[-V, V]),
                        constraint.JointAccelerationConstraint(np.c_[-A, A])], _Path(),
                       parametrizer="ParametrizeConstAccel", gridpoints=np.linspace(s0, s1, N + 1))
    return float(inst.compute_trajectory().duration)


def _random_spline(seed, m=6, kind="cubic"):
    rng = np.random.default_rng(seed)
    W = PANDA.random_q(m, rng=rng)
    s = np.linspace(0.0, 1.0, m)
    if kind == "cubic":
        return CubicSpline(s, W, bc_type="clamped")
    return make_interp_spline(s, W, k=5, bc_type=([(1, np.zeros(7)), (2, np.zeros(7))],) * 2)


def _interval_max(tr, vmax, amax):
    """Largest |qd| / vmax and |qdd| / amax, found exactly per interval between the samples (which include every
    switch of the time law). Within one interval s(t) is a quadratic and q a cubic in s, so qd and qdd are
    polynomials in t of degree 5 and 4: fitted exactly through 7 points, their extrema are at the ends or at
    real roots of the derivative (numpy.roots)."""
    T = tr.t
    worst = np.zeros(2)
    x = np.linspace(0.0, 1.0, 7)
    for t0, t1 in zip(T[:-1], T[1:]):
        if t1 <= t0:
            continue
        d = tr(t0 + x * (t1 - t0))
        for k, (arr, lim) in enumerate(((d.qd, vmax), (d.qdd, amax))):
            for j in range(arr.shape[1]):
                c = np.polyfit(x, arr[:, j], 6)
                roots = np.roots(np.polyder(c))
                ext = np.concatenate([[0.0, 1.0], roots[(abs(roots.imag) < 1e-9) & (roots.real > 0)
                                                        & (roots.real < 1)].real])
                worst[k] = max(worst[k], np.max(np.abs(np.polyval(c, ext))) / lim[j])
    return worst


@pytest.mark.parametrize("seed", range(6))
def test_random_cubic_splines_against_dense_toppra(seed):
    cs = _random_spline(seed)
    tr = traj.time_optimal(cs, robot=PANDA)
    ref = _reference(cs, 0.0, 1.0)
    assert tr.duration >= ref * (1 - 1e-3)          # faster than the optimum would mean a violated limit
    assert tr.duration <= ref * 1.005               # the docstring's 0.5 %
    d = tr(np.linspace(0.0, tr.duration, 40001))
    assert np.all(np.abs(d.qd) <= V * (1 + 1e-9)) and np.all(np.abs(d.qdd) <= A * (1 + 1e-9))
    assert np.allclose(d.q, cs(d.s), atol=1e-12)    # on the path, s the spline's own parameter
    assert np.all(np.diff(d.s) >= 0) and d.s[0] == 0.0 and d.s[-1] == 1.0
    assert np.all(d.qd[[0, -1]] == 0.0)


def test_quintic_bspline_and_ppoly_paths():
    b = _random_spline(11, kind="quintic")
    tr_b = traj.time_optimal(b, robot=PANDA)
    ref = _reference(b, 0.0, 1.0)
    assert ref * (1 - 1e-3) <= tr_b.duration <= ref * 1.005
    pp = PPoly.from_spline((b.t, b.c[:, 0], b.k))        # one joint as a scalar PPoly: same timing rules
    tr_p = traj.time_optimal(pp, vmax=V[0], amax=A[0])
    assert np.all(np.abs(tr_p(np.linspace(0, tr_p.duration, 5001)).qd) <= V[0] * (1 + 1e-9))
    assert isinstance(b, BSpline)


def test_limits_hold_inside_every_interval():
    cs = _random_spline(3)
    tr = traj.time_optimal(cs, robot=PANDA, grid=100)                # coarse grid: long intervals
    wv, wa = _interval_max(tr, V, A)
    assert wv <= 1 + 1e-9 and wa <= 1 + 1e-9
    assert max(wv, wa) > 0.99                                          # and some limit is (nearly) reached


def test_spline_through_a_straight_line_matches_the_closed_form():
    q0, q1 = PANDA.random_q(2, rng=21)
    line = CubicSpline([0.0, 1.0], np.stack([q0, q1]), bc_type=((2, np.zeros(7)), (2, np.zeros(7))))
    exact = traj.time_optimal([q0, q1], robot=PANDA).duration
    grid = traj.time_optimal(line, robot=PANDA).duration
    assert exact * (1 - 1e-12) <= grid <= exact * (1 + 1e-5)


@pytest.mark.parametrize("make", [
    lambda q0, q1: traj.quintic(q0, q1, 50),
    lambda q0, q1: traj.cubic(q0, q1, 7),
    lambda q0, q1: traj.bspline(np.stack([q0, 0.5 * (q0 + q1) + 0.1, q1]), 40),
])
def test_trajectory_is_retimed_along_its_own_geometry(make):
    q0, q1 = PANDA.random_q(2, rng=4)
    src = make(q0, q1)
    tr = traj.time_optimal(src, robot=PANDA)
    d = tr(np.linspace(0.0, tr.duration, 3001))
    assert np.allclose(d.q, src(np.clip(d.s, src.t[0], src.t[-1])).q, atol=1e-9)   # same points, new timing
    assert np.all(np.abs(d.qd) <= V * (1 + 1e-9)) and np.all(np.abs(d.qdd) <= A * (1 + 1e-9))


def test_straight_trajectories_retime_to_the_line_optimum():
    q0, q1 = PANDA.random_q(2, rng=8)
    exact = traj.time_optimal([q0, q1], robot=PANDA).duration
    for src in (traj.quintic(q0, q1, 20), traj.cubic(q0, q1, 20)):
        assert exact * (1 - 1e-12) <= traj.time_optimal(src, robot=PANDA).duration <= exact * 1.005


def test_cusp_and_bad_paths_are_clear_errors():
    s = np.linspace(0.0, 1.0, 5)
    W = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    stand = PPoly(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])[:, :, None].repeat(2, axis=2), [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="cusp"):
        traj.time_optimal(stand, vmax=1.0, amax=1.0)                    # q' = 0 at s = 1 (q = s^2 then 1 + s)
    cs = CubicSpline(s, W)
    tr = traj.time_optimal(cs, vmax=1.0, amax=1.0)                      # no cusp here: it just moves
    assert tr.duration > 0
    with pytest.raises(ValueError, match="finite"):
        traj.time_optimal(CubicSpline(s, np.where(W == 3.0, np.nan, W)), vmax=1.0, amax=1.0)
    with pytest.raises(TypeError, match="`path` must be waypoints"):
        traj.time_optimal(lambda s, nu=0: s, vmax=1.0, amax=1.0)
    with pytest.raises(ValueError, match="`blend` applies to waypoints"):
        traj.time_optimal(cs, vmax=1.0, amax=1.0, blend=0.1)
    with pytest.raises(ValueError, match="`vmax` must be a number or have shape \\(2,\\)"):
        traj.time_optimal(cs, vmax=[1.0, 1.0, 1.0], amax=1.0)


def test_corners_of_a_linear_bspline_are_stops():
    P = PANDA.random_q(4, rng=2)
    lin = make_interp_spline(np.arange(4.0), P, k=1)
    a = traj.time_optimal(lin, robot=PANDA).duration
    b = traj.time_optimal(P, robot=PANDA).duration
    assert b * (1 - 1e-12) <= a <= b * (1 + 1e-5)                      # the polygon with stops, through the grid


def test_interpreted_kernels_agree_with_the_compiled_ones(monkeypatch):
    from kinchain import _topp_kernels

    cs = _random_spline(9)
    compiled = traj.time_optimal(cs, robot=PANDA, grid=100)
    monkeypatch.setattr(_topp_kernels, "load", lambda: None)             # the plain-Python kernel code
    plain = traj.time_optimal(cs, robot=PANDA, grid=100)
    assert plain.duration == pytest.approx(compiled.duration, rel=1e-12)
    assert np.allclose(plain.q, compiled.q, atol=1e-12)
