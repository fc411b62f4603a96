"""kinchain.traj: closed forms, boundary conditions, finite differences, limits, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinchain import se3, so3, traj


def central_diff(tr, x, h=1e-6):
    """Central differences of q and qd through exact resampling at x +- h."""
    lo, hi = tr(x - h), tr(x + h)
    return (hi.q - lo.q) / (2 * h), (hi.qd - lo.qd) / (2 * h)


def poly_coeffs(t0, t1, bounds):
    """Solve the polynomial boundary system independently (rows: value/derivative at t0 and t1)."""
    order = len(bounds)
    rows, rhs = [], []
    for j, (tb, kind) in enumerate([(t0, d) for d in range(order // 2)] + [(t1, d) for d in range(order // 2)]):
        row = [0.0] * order
        for p in range(kind, order):
            row[p] = np.prod(np.arange(p - kind + 1, p + 1)) * tb ** (p - kind)
        rows.append(row)
        rhs.append(bounds[j])
    return np.linalg.solve(np.array(rows), np.array(rhs))


def eval_poly(c, x, deriv=0):
    return np.polyval(np.polyder(c[::-1], deriv) if deriv else c[::-1], x)


# -- polynomials -----------------------------------------------------------------------------------

def test_quintic_matches_6x6_boundary_system(rng):
    q0, q1, v0, v1, a0, a1 = rng.normal(size=(6, 3))
    t = np.linspace(0.5, 2.5, 41)
    tr = traj.quintic(q0, q1, t, qd0=v0, qd1=v1, qdd0=a0, qdd1=a1)
    for j in range(3):
        c = poly_coeffs(0.5, 2.5, [q0[j], v0[j], a0[j], q1[j], v1[j], a1[j]])
        for d, got in enumerate((tr.q, tr.qd, tr.qdd)):
            np.testing.assert_allclose(got[:, j], eval_poly(c, t, d), atol=1e-9)


def test_cubic_matches_textbook_coefficients(rng):
    q0, q1, v0, v1 = rng.normal(size=(4, 2))
    T = 1.7
    tr = traj.cubic(q0, q1, 30, qd0=v0, qd1=v1, duration=T)
    a2 = 3 * (q1 - q0) / T**2 - 2 * v0 / T - v1 / T
    a3 = -2 * (q1 - q0) / T**3 + (v0 + v1) / T**2
    x = tr.t[:, None]
    np.testing.assert_allclose(tr.q, q0 + v0 * x + a2 * x**2 + a3 * x**3, atol=1e-12)
    np.testing.assert_allclose(tr.qd, v0 + 2 * a2 * x + 3 * a3 * x**2, atol=1e-12)
    np.testing.assert_allclose(tr.qdd, 2 * a2 + 6 * a3 * x, atol=1e-12)


@pytest.mark.parametrize("kind", ["cubic", "quintic"])
def test_polynomial_boundaries_are_exact(rng, kind):
    q0, q1, v0, v1, a0, a1 = rng.normal(size=(6, 4))
    extra = dict(qdd0=a0, qdd1=a1) if kind == "quintic" else {}
    tr = getattr(traj, kind)(q0, q1, np.array([0.1, 0.4, 1.3]), qd0=v0, qd1=v1, **extra)
    assert np.array_equal(tr.q[0], q0) and np.array_equal(tr.q[-1], q1)
    assert np.array_equal(tr.qd[0], v0) and np.array_equal(tr.qd[-1], v1)
    if kind == "quintic":
        assert np.array_equal(tr.qdd[0], a0) and np.array_equal(tr.qdd[-1], a1)


def test_resampling_reevaluates_the_polynomial(rng):
    q0, q1 = rng.normal(size=(2, 2))
    tr = traj.quintic(q0, q1, 7, duration=2.0)
    x = np.sort(rng.uniform(0, 2, 25))
    c = [poly_coeffs(0.0, 2.0, [q0[j], 0, 0, q1[j], 0, 0]) for j in range(2)]
    np.testing.assert_allclose(tr(x).q, np.stack([eval_poly(cj, x) for cj in c], 1), atol=1e-12)
    np.testing.assert_allclose(tr(x).qd, np.stack([eval_poly(cj, x, 1) for cj in c], 1), atol=1e-12)


# -- derivatives agree with finite differences, for every kind ------------------------------------

def _all_kinds():
    P = np.array([[0.0, 1.0], [1.0, -0.5], [2.5, 0.5], [2.0, 2.0]])
    return {
        "cubic": traj.cubic([0, 1], [2, -1], 20, qd0=[1, 0], qd1=[0, 2], duration=2.0),
        "quintic": traj.quintic([0, 1], [2, -1], 20, qd0=[1, 0], qdd1=[3, 0], duration=2.0),
        "trapezoidal": traj.trapezoidal([0, 1], [2, -1], 20, vmax=[1.5, 2], amax=[2, 3]),
        "via_durations": traj.via_points(P, durations=[1.0, 0.7, 1.2], blend=0.3),
        "via_limits": traj.via_points(P, vmax=[1.0, 2.0], amax=[2.0, 2.0]),
        "bspline": traj.bspline(P, 20, duration=3.0),
        "bspline_approx": traj.bspline(P, 20, interpolate=False, degree=5),
    }


@pytest.mark.parametrize("kind", list(_all_kinds()))
def test_derivatives_match_finite_differences(kind, rng):
    tr = _all_kinds()[kind]
    x = np.sort(rng.uniform(tr.t[0] + 1e-3, tr.t[-1] - 1e-3, 40))
    qd_fd, qdd_fd = central_diff(tr, x)
    here = tr(x)
    np.testing.assert_allclose(here.qd, qd_fd, atol=1e-6)
    np.testing.assert_allclose(here.qdd, qdd_fd, atol=2e-4)


@pytest.mark.parametrize("kind", list(_all_kinds()))
def test_samples_equal_resampling_and_fine_grid_gradient(kind):
    tr = _all_kinds()[kind]
    fine = tr(np.linspace(tr.t[0], tr.t[-1], 20001))
    again = tr(tr.t)
    np.testing.assert_allclose(again.q, tr.q, atol=1e-12)
    # second-order gradient on a fine grid: error O(h) only next to acceleration jumps
    h = fine.t[1] - fine.t[0]
    grad = np.gradient(fine.q, fine.t, axis=0)
    np.testing.assert_allclose(grad, fine.qd, atol=2 * h * np.max(np.abs(fine.qdd)) + 1e-9)


# -- the scaled parameter stays in [0, 1] -----------------------------------------------------------

ADVERSARIAL = [
    np.array([0.0, np.nextafter(0.0, 1.0), 0.5, np.nextafter(1.0, 0.0), 1.0]),
    1e9 + np.array([0.0, 1e-7, 0.1, 0.3, 1.0 / 3.0, 0.7]),
    np.array([-3.0, -1.0 / 3.0, 0.1, 1.0 / 3.0]),
    np.linspace(0.1, 0.7, 7) ** 3,
]


@pytest.mark.parametrize("times", ADVERSARIAL)
@pytest.mark.parametrize("kind", ["cubic", "quintic", "trapezoidal"])
def test_scaled_parameter_never_leaves_unit_interval(kind, times):
    tr = getattr(traj, kind)([0.0, 5.0], [1.0, -3.0], times)
    s = tr.q[:, 0]
    assert s.min() >= 0.0 and s.max() <= 1.0
    assert s[0] == 0.0 and s[-1] == 1.0
    assert np.all(tr.q[:, 1] <= 5.0) and np.all(tr.q[:, 1] >= -3.0)
    x = np.linspace(times[0], times[-1], 1001)
    s_new = tr(x).q[:, 0]
    assert s_new.min() >= 0.0 and s_new.max() <= 1.0 and np.all(np.diff(s_new) >= 0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=12, unique=True),
       st.sampled_from(["cubic", "quintic", "trapezoidal"]))
def test_scaled_parameter_in_unit_interval_hypothesis(raw, kind):
    times = np.unique(np.array(raw))
    if times.size < 2 or np.any(np.diff(times) < 1e-9):   # sub-nanosecond spans overflow qdd
        return
    s = getattr(traj, kind)(0.0, 1.0, times).q[:, 0]
    assert s.min() >= 0.0 and s.max() <= 1.0 and s[0] == 0.0 and s[-1] == 1.0


# -- trapezoidal (LSPB) ------------------------------------------------------------------------------

def lspb_literature(q0, q1, tf, V, t):
    """The textbook LSPB with cruise speed V: tb = (q0 - q1 + V tf) / V, a = V / tb."""
    tb = (q0 - q1 + V * tf) / V
    a = V / tb
    return np.where(t <= tb, q0 + a / 2 * t**2,
                    np.where(t <= tf - tb, (q1 + q0 - V * tf) / 2 + V * t,
                             q1 - a / 2 * tf**2 + a * tf * t - a / 2 * t**2))


def test_trapezoidal_default_matches_literature():
    tr = traj.trapezoidal([0.0, 2.0], [3.0, -1.0], 101, duration=2.0)
    for j, (a, b) in enumerate([(0.0, 3.0), (2.0, -1.0)]):
        np.testing.assert_allclose(tr.q[:, j], lspb_literature(a, b, 2.0, 1.5 * (b - a) / 2.0, tr.t), atol=1e-12)
    assert np.max(np.abs(tr.qd[:, 0])) == pytest.approx(1.5 * 3.0 / 2.0)


def test_trapezoidal_with_vmax_and_duration_uses_that_cruise_speed():
    tr = traj.trapezoidal([0.0], [3.0], 201, duration=2.0, vmax=3.0)   # default V = 1.5 D / T = 2.25 < 3
    np.testing.assert_allclose(tr.q[:, 0], lspb_literature(0.0, 3.0, 2.0, 2.25, tr.t), atol=1e-12)
    tr = traj.trapezoidal([0.0], [3.0], 201, duration=2.0, vmax=2.0)   # lowered to the limit
    np.testing.assert_allclose(tr.q[:, 0], lspb_literature(0.0, 3.0, 2.0, 2.0, tr.t), atol=1e-9)


def test_trapezoidal_minimum_time_profiles():
    tr = traj.trapezoidal([0.0, 0.0], [2.0, 1.0], 50, vmax=1.0, amax=2.0)
    assert tr.t[-1] == pytest.approx(2.0 / 1.0 + 1.0 / 2.0)            # T = D / V + V / A
    tri = traj.trapezoidal([0.0], [1.0], 51, vmax=10.0, amax=4.0)       # vmax unreachable: triangle
    assert tri.t[-1] == pytest.approx(2 * np.sqrt(1.0 / 4.0))
    assert np.max(tri.qd) == pytest.approx(np.sqrt(4.0 * 1.0), rel=1e-3)


@pytest.mark.parametrize("limit", ["vmax", "amax"])
def test_trapezoidal_one_limit_scales_the_third_blend_profile(limit):
    # joint 0 is the slowest (D = 2); tb = T / 3, so V = 1.5 D / T and the blend acceleration is 4.5 D / T^2:
    # vmax = 1 alone gives T = 1.5 D / vmax = 3, amax = 1 alone T = sqrt(4.5 D / amax) = 3 -- the same profile
    tr = traj.trapezoidal([0.0, 0.0], [2.0, -1.0], 301, **{limit: [1.0, 4.0]})
    assert tr.t[-1] == pytest.approx(3.0, rel=1e-9)
    np.testing.assert_allclose(tr.q[:, 0], lspb_literature(0.0, 2.0, 3.0, 1.0, tr.t), atol=1e-9)
    np.testing.assert_allclose(tr.q[:, 1], -tr.q[:, 0] / 2, atol=1e-12)   # synchronised
    assert np.max(np.abs(tr.qd[:, 0])) == pytest.approx(1.0, rel=1e-9)
    assert np.max(np.abs(tr.qdd[:, 0])) == pytest.approx(1.0, rel=1e-9)


def test_trapezoidal_start_equals_goal():
    for kw in ({}, {"vmax": 1.0}, {"vmax": 1.0, "amax": 1.0}, {"duration": 2.0, "amax": 3.0}):
        tr = traj.trapezoidal([0.3, -1.0], [0.3, -1.0], 10, **kw)
        assert np.all(tr.q == [0.3, -1.0]) and not np.any(tr.qd) and not np.any(tr.qdd)
        assert len(tr(tr.t[-1])) == 1


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(-10, 10, allow_subnormal=False), min_size=3, max_size=3),
       st.lists(st.floats(-10, 10, allow_subnormal=False), min_size=3, max_size=3),
       st.lists(st.floats(0.01, 50), min_size=3, max_size=3), st.lists(st.floats(0.01, 50), min_size=3, max_size=3),
       st.one_of(st.none(), st.floats(0.05, 30)))
def test_trapezoidal_never_exceeds_limits(q0, q1, vmax, amax, duration):
    try:
        tr = traj.trapezoidal(q0, q1, 257, vmax=vmax, amax=amax, duration=duration)
    except ValueError as exc:            # only when the fixed duration is too short (or the move underflows)
        assert "too small" in str(exc) and (duration is not None or "to time" in str(exc))
        return
    fine = tr(np.linspace(tr.t[0], tr.t[-1], 1001))
    for x in (tr, fine):
        assert np.all(np.abs(x.qd) <= vmax) and np.all(np.abs(x.qdd) <= amax)
    assert np.array_equal(tr.q[-1], np.asarray(q1, dtype=float))
    if duration is None and not np.array_equal(q0, q1):   # minimum time: some limit is touched
        touched = np.max(np.abs(tr.qd) / vmax) > 1 - 1e-6 or np.max(np.abs(tr.qdd) / amax) > 1 - 1e-6
        assert touched


# -- via points --------------------------------------------------------------------------------------

def test_via_points_cut_corners_by_dv_b_over_8():
    P = np.array([[0.0], [1.0], [3.0], [3.0]])
    tr = traj.via_points(P, durations=[1.0, 1.0, 1.0], blend=0.4)
    # interior line velocities: 2 (segment 1); segment 0 line from P0 at b/2 to P1 at 1: 1 / 0.8
    v0, v1 = 1.0 / 0.8, 2.0
    assert tr(1.0).q[0, 0] == pytest.approx(1.0 + (v1 - v0) * 0.4 / 8)
    assert tr(0.2 + 0.2).qd[0, 0] == pytest.approx(v0)
    assert tr.t[-1] == 3.0 and tr.q[-1, 0] == 3.0 and tr.qd[-1, 0] == 0.0 and tr.q[0, 0] == 0.0


def test_via_points_velocity_is_continuous_and_limits_hold(rng):
    P = rng.uniform(-2, 2, size=(6, 3))
    vmax, amax = np.array([1.0, 0.5, 2.0]), np.array([1.0, 3.0, 2.0])
    tr = traj.via_points(P, vmax=vmax, amax=amax, t=5001)
    assert np.all(np.abs(tr.qd) <= vmax) and np.all(np.abs(tr.qdd) <= amax)
    dt = tr.t[1] - tr.t[0]
    assert np.max(np.abs(np.diff(tr.qd, axis=0))) <= np.max(amax) * dt * (1 + 1e-9)
    assert np.array_equal(tr.q[0], P[0]) and np.array_equal(tr.q[-1], P[-1])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.floats(-5, 5, allow_subnormal=False), min_size=2, max_size=2), min_size=2, max_size=6),
       st.lists(st.floats(0.05, 20), min_size=2, max_size=2), st.lists(st.floats(0.05, 20), min_size=2, max_size=2))
def test_via_points_never_exceed_limits_hypothesis(points, vmax, amax):
    P = np.array(points)
    if np.any(np.max(np.abs(np.diff(P, axis=0)), axis=1) < 1e-6):
        return                                           # repeated points need `durations`
    tr = traj.via_points(P, vmax=vmax, amax=amax, t=301)
    fine = tr(np.linspace(tr.t[0], tr.t[-1], 2001))
    for x in (tr, fine):
        assert np.all(np.abs(x.qd) <= vmax) and np.all(np.abs(x.qdd) <= amax)
    assert np.array_equal(tr.q[0], P[0]) and np.array_equal(tr.q[-1], P[-1])
    assert np.all(tr.qd[[0, -1]] == 0)


def test_via_points_two_points_is_an_lspb():
    tr = traj.via_points([[0.0], [3.0]], durations=2.0, blend=2.0 / 3.0, t=101)
    np.testing.assert_allclose(tr.q[:, 0], lspb_literature(0.0, 3.0, 2.0, 2.25, tr.t), atol=1e-12)


# -- B-splines ---------------------------------------------------------------------------------------

def test_bspline_interpolates_waypoints_at_even_times(rng):
    P = rng.normal(size=(5, 2))
    tr = traj.bspline(P, np.linspace(1.0, 3.0, 9))
    np.testing.assert_allclose(tr.q[::2], P, atol=1e-12)
    assert np.array_equal(tr.q[[0, -1]], P[[0, -1]])
    np.testing.assert_allclose(tr.qd[[0, -1]], 0.0, atol=1e-12)   # rest


def test_bspline_degree_one_is_piecewise_linear(rng):
    P = rng.normal(size=(4, 3))
    tr = traj.bspline(P, 31, degree=1)
    for j in range(3):
        np.testing.assert_allclose(tr.q[:, j], np.interp(tr.t, np.linspace(0, 1, 4), P[:, j]), atol=1e-12)


def test_bspline_approximating_stays_in_control_hull(rng):
    P = rng.uniform(-1, 1, size=(7, 2))
    tr = traj.bspline(P, 200, interpolate=False)
    assert np.all(tr.q >= P.min(0) - 1e-12) and np.all(tr.q <= P.max(0) + 1e-12)
    assert np.array_equal(tr.q[[0, -1]], P[[0, -1]])
    np.testing.assert_allclose(tr.qd[[0, -1]], 0.0, atol=1e-12)


# -- Cartesian ---------------------------------------------------------------------------------------

def _pose(rng, scale=1.0):
    return se3.from_rt(so3.from_rotvec(rng.normal(size=3)), scale * rng.normal(size=3))


@pytest.mark.parametrize("scaling", ["trapezoidal", "quintic"])
def test_cartesian_line_and_slerp(rng, scaling):
    from scipy.spatial.transform import Rotation, Slerp

    T0, T1 = _pose(rng), _pose(rng)
    path = traj.cartesian(T0, T1, 50, scaling=scaling, duration=2.0)
    s = (path.T[:, :3, 3] - T0[:3, 3]) @ (T1[:3, 3] - T0[:3, 3]) / np.sum((T1[:3, 3] - T0[:3, 3]) ** 2)
    np.testing.assert_allclose(path.T[:, :3, 3], T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3]), atol=1e-12)
    assert s.min() >= -1e-15 and s.max() <= 1 + 1e-15
    ref = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([T0[:3, :3], T1[:3, :3]])))(np.clip(s, 0, 1))
    np.testing.assert_allclose(path.T[:, :3, :3], ref.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(path.T[:, :3, :3], so3.slerp(T0[:3, :3], T1[:3, :3], np.clip(s, 0, 1)), atol=1e-9)
    assert np.array_equal(path.T[0], T0) and np.array_equal(path.T[-1], T1)


def test_cartesian_velocities_match_finite_differences(rng):
    T0, T1 = _pose(rng), _pose(rng)
    path = traj.cartesian(T0, T1, 10, scaling="quintic", duration=1.5)
    x, h = np.linspace(0.1, 1.4, 9), 1e-6
    lo, hi, mid = path(x - h), path(x + h), path(x)
    np.testing.assert_allclose(mid.v, (hi.T[:, :3, 3] - lo.T[:, :3, 3]) / (2 * h), atol=1e-6)
    dR = hi.T[:, :3, :3] @ np.swapaxes(lo.T[:, :3, :3], -1, -2)       # base-frame increment
    np.testing.assert_allclose(mid.w, so3.to_rotvec(dR) / (2 * h), atol=1e-6)


def test_cartesian_pure_translation_and_identity():
    path = traj.cartesian(np.eye(4), se3.transl([1, 2, 3]), 5)
    assert np.all(path.w == 0) and np.all(path.T[:, :3, :3] == np.eye(3))
    still = traj.cartesian(np.eye(4), np.eye(4), 5)
    assert np.all(still.T == np.eye(4)) and not np.any(still.v)


def test_csv_round_trip(tmp_path, rng):
    tr = traj.quintic(rng.normal(size=2), rng.normal(size=2), 11)
    tr.to_csv(tmp_path / "j.csv")
    head = (tmp_path / "j.csv").read_text().splitlines()[0]
    assert head == "t,q1,q2,qd1,qd2,qdd1,qdd2"
    data = np.loadtxt(tmp_path / "j.csv", delimiter=",", skiprows=1)
    assert np.array_equal(data, np.column_stack([tr.t, tr.q, tr.qd, tr.qdd]))
    path = traj.cartesian(np.eye(4), _pose(rng), 4)
    path.to_csv(tmp_path / "c.csv")
    data = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 1:4], path.T[:, :3, 3]) and np.array_equal(data[:, 4:13].reshape(-1, 3, 3),
                                                                              path.T[:, :3, :3])


def test_hand_built_trajectory_resamples_by_hermite():
    t = np.linspace(0.0, 2.0, 5)
    q = (t**3 - t)[:, None]
    tr = traj.Trajectory(t, q, (3 * t**2 - 1)[:, None], (6 * t)[:, None])
    x = np.linspace(0, 2, 17)
    np.testing.assert_allclose(tr(x).q[:, 0], x**3 - x, atol=1e-12)   # Hermite is exact on cubics
    np.testing.assert_allclose(tr(x).qd[:, 0], 3 * x**2 - 1, atol=1e-12)


def test_inputs_not_modified_and_outputs_read_only():
    q0, q1 = np.array([0.0, 1.0]), np.array([2.0, 3.0])
    tr = traj.trapezoidal(q0, q1, 5)
    assert q0.tolist() == [0.0, 1.0] and not tr.q.flags.writeable
    with pytest.raises(AttributeError, match="cannot assign to field 'q'"):
        tr.q = None


# -- follow (with a stand-in robot: the report logic; real robots in test_follow_real_robot) ---------

class _StubRobot:
    """Minimal robot: 2 joints, ik_path returns given joint values (a stand-in for SerialRobot)."""

    n = 2
    qlim = np.array([[-1.0, 1.0], [-np.inf, np.inf]])

    def __init__(self, q, success):
        self._q, self._success = q, success

    def ik_path(self, T_path, q0, **options):
        from types import SimpleNamespace
        assert T_path.shape == (self._q.shape[0], 4, 4)
        return SimpleNamespace(q=self._q, success=self._success)


def test_follow_reports_failures_limits_and_jumps():
    t = np.linspace(0, 1, 11)
    q = np.column_stack([0.1 * t, np.sin(t)])
    q[6:, 1] += 3.0                                    # a branch flip between samples 5 and 6
    q[9, 0] = 1.5                                      # out of limits
    success = np.ones(11, bool)
    success[2] = False
    path = traj.cartesian(np.eye(4), se3.transl([1, 0, 0]), t)
    res = traj.follow(_StubRobot(q, success), path, [0, 0])
    assert not res.ok
    assert np.flatnonzero(~res.success).tolist() == [2]
    assert np.flatnonzero(~res.within_limits).tolist() == [9]
    assert np.flatnonzero(res.jump).tolist() == [6, 9, 10] and not res.singular.any()
    lines = res.problems()
    assert len(lines) == 3 and "2 (t=0.2)" in lines[0] and "limits" in lines[1]
    np.testing.assert_allclose(res.traj.qd[:, 1][:5], np.cos(t[:5]), atol=0.1**2 / 2)   # 2nd-order differences


def test_follow_smooth_path_is_ok():
    t = np.linspace(0, 1, 21)
    q = np.column_stack([0.5 * t**2, -t])
    res = traj.follow(_StubRobot(q, np.ones(21, bool)), traj.cartesian(np.eye(4), np.eye(4), t), [0, 0])
    assert res.ok and res.problems() == []
    np.testing.assert_allclose(res.traj.qd, np.column_stack([t, -np.ones(21)]), atol=1e-12)
    np.testing.assert_allclose(res.traj.qdd, np.column_stack([np.ones(21), np.zeros(21)]), atol=1e-9)


# -- errors ------------------------------------------------------------------------------------------

Q2 = ([0.0, 0.0], [1.0, 1.0])


@pytest.mark.parametrize("call, exc, match", [
    (lambda: traj.quintic(*Q2, 1), ValueError, "number of steps must be >= 2"),
    (lambda: traj.quintic(*Q2, 5.0), TypeError, "int number of steps or a 1-D time vector"),
    (lambda: traj.quintic(*Q2, [[0, 1]]), ValueError, "1-D with at least 2"),
    (lambda: traj.quintic(*Q2, [0.0, np.nan]), ValueError, "`t` must be finite"),
    (lambda: traj.quintic(*Q2, [0.0, 2.0, 1.0]), ValueError, "strictly increasing"),
    (lambda: traj.quintic(*Q2, [0.0, 1.0], duration=2.0), ValueError, "`duration` can only be given"),
    (lambda: traj.trapezoidal(*Q2, [0.0, 1.0], duration=2.0), ValueError, "`duration` can only be given"),
    (lambda: traj.cubic(*Q2, 5, duration=-1.0), ValueError, r"`duration` must be finite and > 0"),
    (lambda: traj.cubic(*Q2, 5, duration=0.0), ValueError, r"`duration` must be finite and > 0"),
    (lambda: traj.cubic([[0.0]], [1.0], 5), ValueError, r"`q0` must have shape \(n,\)"),
    (lambda: traj.cubic([0.0, 1.0], [1.0], 5), ValueError, r"`q1` must have shape \(2,\) like `q0`"),
    (lambda: traj.cubic(*Q2, 5, qd0=[1, 2, 3]), ValueError, r"`qd0` must be a scalar or have shape \(2,\)"),
    (lambda: traj.quintic([np.nan, 0], [1, 1], 5), ValueError, "`q0` must be finite"),
    (lambda: traj.quintic(*Q2, 5, qdd1=np.inf), ValueError, "`qdd1` must be finite"),
    (lambda: traj.quintic("ab", [1, 1], 5), TypeError, "`q0` must be array_like"),
    (lambda: traj.trapezoidal(*Q2, 5, vmax=-1.0), ValueError, "`vmax` must be > 0"),
    (lambda: traj.trapezoidal(*Q2, 5, amax=[1.0, 0.0]), ValueError, "`amax` must be > 0"),
    (lambda: traj.trapezoidal(*Q2, 5, vmax=np.nan), ValueError, "`vmax` must not contain NaN"),
    (lambda: traj.trapezoidal(*Q2, 5, duration=1.0, vmax=0.9), ValueError, "`vmax` is too small for the duration"),
    (lambda: traj.trapezoidal(*Q2, [0, 1], vmax=1.0), ValueError, "`vmax` is too small for the duration"),
    (lambda: traj.trapezoidal(*Q2, 5, duration=1.0, amax=3.9), ValueError, "`amax` is too small for the duration"),
    (lambda: traj.trapezoidal(*Q2, 5, duration=1.0, vmax=1.1, amax=5.0), ValueError, "together are too small"),
    (lambda: traj.trapezoidal([0.0], [1e-310], 5, vmax=1.0), ValueError, "too small to time"),
    (lambda: traj.via_points([[0], [1]], durations=1, vmax=1), ValueError, "give either `durations`"),
    (lambda: traj.via_points([[0], [1]]), ValueError, "needs `durations` or `vmax`"),
    (lambda: traj.via_points([[0], [1], [1]], vmax=1), ValueError, "`points` 1 and 2 are equal"),
    (lambda: traj.via_points([[0], [1]], vmax=1, amax=1, blend=0.1), ValueError, "give `amax` or `blend`"),
    (lambda: traj.via_points([[0], [1], [2]], durations=1, blend=1.5), ValueError, "`blend` is too long"),
    (lambda: traj.via_points([[0], [1]], durations=1, blend=0.0), ValueError, "`blend` must be > 0"),
    (lambda: traj.via_points([[0], [1]], durations=-1), ValueError, "`durations` must be > 0"),
    (lambda: traj.via_points([[0], [1]], durations=[1, 1]), ValueError,
     r"`durations` must be a scalar or have shape \(1,\)"),
    (lambda: traj.via_points([0, 1], durations=1), ValueError, r"`points` must have shape \(K \+ 1, n\)"),
    (lambda: traj.via_points([[0], [1]], durations=1, t=[0, 2]), ValueError, "`t` spans 2 s but the motion takes 1 s"),
    (lambda: traj.bspline([[0], [1]], 5, degree=2.0), TypeError, "`degree` must be an int"),
    (lambda: traj.bspline([[0], [1]], 5, degree=7), ValueError, "`degree` must be 1, 2, 3, 4 or 5"),
    (lambda: traj.bspline([[0], [1], [2]], 5, degree=2), ValueError, "`rest=True` needs an odd `degree`"),
    (lambda: traj.bspline([[0], [1], [2]], 5, rest=False), ValueError, "`points` needs at least 4 rows"),
    (lambda: traj.bspline([[0], [1]], 5, interpolate=False, rest=False), ValueError, "`points` needs at least 4 rows"),
    (lambda: traj.bspline([[0]], 5), ValueError, r"`points` must have shape \(M, n\) with M >= 2"),
    (lambda: traj.cartesian(np.eye(4), np.eye(4), 5, scaling="cubic"), ValueError,
     "`scaling` must be 'trapezoidal' or"),
    (lambda: traj.cartesian(np.eye(3), np.eye(4), 5), ValueError, r"`T0` must have shape \(\.\.\., 4, 4\)"),
    (lambda: traj.cartesian(np.eye(4), np.zeros((2, 4, 4)), 5), ValueError, r"`T1` must have shape \(4, 4\)"),
    (lambda: traj.cartesian(np.eye(4), 2 * np.eye(4), 5), ValueError, "`T1` must be a rigid transform"),
    (lambda: traj.Trajectory([0, 1], [[0], [1]], [[0]], [[0], [0]]), ValueError, r"`qd` must have shape \(2, n\)"),
    (lambda: traj.Trajectory([1, 0], [[0], [1]], [[0], [0]], [[0], [0]]), ValueError,
     "`t` must be finite and non-decreasing"),
    (lambda: traj.Trajectory([[1, 0]], [[0], [1]], [[0], [0]], [[0], [0]]), ValueError, r"`t` must have shape \(N,\)"),
    (lambda: traj.CartesianTrajectory([0, 1], np.eye(4)[None], np.zeros((2, 3)), np.zeros((2, 3))), ValueError,
     r"`T` must have shape \(2, 4, 4\)"),
    (lambda: traj.quintic(*Q2, 5)(1.5), ValueError, r"`t_new` must lie within \[0, 1\]"),
    (lambda: traj.quintic(*Q2, 5)([[0.5]]), ValueError, "`t_new` must be a scalar or 1-D"),
    (lambda: traj.CartesianTrajectory([0, 1], np.stack([np.eye(4)] * 2), np.zeros((2, 3)), np.zeros((2, 3)))(0.5),
     NotImplementedError, "cannot be resampled"),
    (lambda: traj.follow(_StubRobot(np.zeros((2, 2)), True), "path", [0, 0]), TypeError,
     "`path` must be a CartesianTrajectory"),
    (lambda: traj.follow(_StubRobot(np.zeros((1, 2)), True), traj.CartesianTrajectory(
        [0.0], np.eye(4)[None], np.zeros((1, 3)), np.zeros((1, 3))), [0, 0]), ValueError,
     r"`path` must have at least 2 samples; got 1"),
    (lambda: traj.follow(_StubRobot(np.zeros((2, 2)), True), traj.cartesian(np.eye(4), np.eye(4), 2), [0, 0],
                         velocity="exact"), ValueError, "`velocity` must be 'differences' or 'jacobian'"),
    (lambda: traj.follow(_StubRobot(np.zeros((2, 2)), True), traj.cartesian(np.eye(4), np.eye(4), 2), [0, 0],
                         max_step=0), ValueError, "`max_step` must be finite and > 0"),
])
def test_errors(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_follow_real_robot_stays_on_the_path():
    from kinchain import models

    robot = models.puma560()
    q0 = np.array([0.1, -0.6, 0.4, 0.2, 0.5, 0.3])
    T0 = robot.fk(q0)
    path = traj.cartesian(T0, se3.transl([0.05, 0.05, -0.05]) @ T0 @ se3.rotx(0.3), 15)
    res = traj.follow(robot, path, q0)
    assert res.ok, res.problems()
    np.testing.assert_allclose(robot.fk(res.traj.q), path.T, atol=1e-8)
    np.testing.assert_allclose(res.traj.q[0], q0, atol=1e-8)
    exact = traj.follow(robot, path, q0, velocity="jacobian")
    fine = traj.follow(robot, traj.cartesian(T0, path.T[-1], 401), q0)   # differences on a fine grid
    np.testing.assert_allclose(exact.traj.qd, fine.traj(path.t).qd, atol=1e-4)
    np.testing.assert_allclose(robot.jacobian(exact.traj.q) @ exact.traj.qd[..., None],
                               np.concatenate([path.v, path.w], 1)[..., None], atol=1e-9)
    far = traj.cartesian(T0, se3.transl([5.0, 0, 0]) @ T0, 5)          # leaves the workspace
    bad = traj.follow(robot, far, q0)
    assert not bad.ok and not bad.success[-1] and bad.problems()[0].startswith("unreachable (no IK solution)")
    assert bad.ik.status[-1] == "unreachable"


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 0.7, 2.0, np.pi - 1e-2, np.pi - 1e-4, np.pi - 1e-8, np.pi])
def test_private_rotation_log_matches_so3(rng, angle):
    for axis in rng.normal(size=(5, 3)):
        rotvec = axis / np.linalg.norm(axis) * angle
        R = so3.from_rotvec(rotvec)
        got = traj._rotvec(R)
        np.testing.assert_allclose(so3.from_rotvec(got), R, atol=1e-12)    # same rotation
        assert np.linalg.norm(got) == pytest.approx(angle, abs=1e-9)
        if angle < np.pi - 1e-3:
            np.testing.assert_allclose(got, so3.to_rotvec(R), atol=1e-9)
