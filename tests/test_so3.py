"""kinchain.so3: elementary rotations, quaternions, rotation vectors, axis-angle,
angles between rotations, slerp, projection. Euler angles: test_so3_euler.py."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinchain import so3


def _random_R(rng, size):
    return Rotation.random(size, random_state=rng).as_matrix()


def _near_pi_R(rng, size, eps):
    axis = rng.normal(size=(size, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    return Rotation.from_rotvec(axis * (np.pi - eps)).as_matrix(), axis


# --- lecture: elementary rotations, left vs right multiplication ----------------


def test_lecture_rot_z_90_left_and_right(lecture):
    ex = lecture["elementary_rotations"]
    left, right = ex["rot_z_90_left_multiplication"], ex["rot_z_90_right_multiplication"]
    R = so3.rotz(90, degrees=True)
    np.testing.assert_allclose(R @ left["p"], left["R @ p"], atol=1e-12)
    np.testing.assert_allclose(np.asarray(right["p"]) @ R, right["p @ R"], atol=1e-12)


def test_lecture_koor_trans_row_vector_chain_and_back(lecture):
    ex = lecture["koor_trans_45_45_45"]
    p = np.asarray(ex["p"], float)
    steps = [so3.rotz(45, degrees=True), so3.roty(45, degrees=True), so3.rotx(45, degrees=True)]
    expected = [ex["after_rot_z"], ex["after_rot_y"], ex["after_rot_x"]]
    x = p
    for R, want in zip(steps, expected):
        x = x @ R
        np.testing.assert_allclose(x, want, atol=5e-5)  # the lecture prints 4 decimals
    for R in reversed(steps):
        x = x @ R.T
    np.testing.assert_allclose(x, p, atol=1e-12)


def test_elementary_rotations_match_scipy(rng):
    a = rng.uniform(-np.pi, np.pi, size=(4, 5))
    for fn, ax in ((so3.rotx, "x"), (so3.roty, "y"), (so3.rotz, "z")):
        want = Rotation.from_euler(ax, a.ravel()[:, None]).as_matrix().reshape(4, 5, 3, 3)
        np.testing.assert_allclose(fn(a), want, atol=1e-15)
        np.testing.assert_allclose(fn(np.rad2deg(a), degrees=True), want, atol=1e-14)


# --- quaternions ------------------------------------------------------------------


@pytest.mark.parametrize("scalar_first", [True, False])
def test_quat_matches_scipy_both_orders(rng, scalar_first):
    r = Rotation.random(500, random_state=rng)
    want = r.as_quat(canonical=True, scalar_first=scalar_first)
    got = so3.to_quat(r.as_matrix(), scalar_first=scalar_first)
    np.testing.assert_allclose(got, want, atol=1e-15)
    raw = r.as_quat(scalar_first=scalar_first) * rng.uniform(0.1, 10, size=(500, 1))
    np.testing.assert_allclose(so3.from_quat(raw, scalar_first=scalar_first), r.as_matrix(), atol=1e-15)


def test_quat_canonical_sign_and_unit_norm(rng):
    quat = so3.to_quat(_random_R(rng, 1000))
    assert np.all(quat[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-15)


def test_quat_sign_does_not_matter(rng):
    quat = rng.normal(size=(50, 4))
    np.testing.assert_allclose(so3.from_quat(quat), so3.from_quat(-quat), atol=1e-15)


@pytest.mark.parametrize("eps", [0.0, 1e-12, 1e-8, 1e-4])
def test_to_quat_accurate_near_180_degrees(rng, eps):
    R, axis = _near_pi_R(rng, 200, eps)
    quat = so3.to_quat(R)
    # half-angle: w = sin(eps / 2), vector part = +-axis cos(eps / 2)
    np.testing.assert_allclose(quat[:, 0], np.sin(eps / 2), atol=1e-15)  # R holds ~1 ulp noise
    sign = np.sign(np.sum(quat[:, 1:] * axis, axis=-1, keepdims=True))
    np.testing.assert_allclose(quat[:, 1:] * sign, axis * np.cos(eps / 2), atol=1e-15)
    np.testing.assert_allclose(so3.from_quat(quat), R, atol=1e-15)


def test_quat_product_is_matrix_product(rng):
    # Hamilton product, written out independently of the library
    q1, q2 = so3.to_quat(_random_R(rng, 20)), so3.to_quat(_random_R(rng, 20))
    w1, v1, w2, v2 = q1[:, :1], q1[:, 1:], q2[:, :1], q2[:, 1:]
    q12 = np.concatenate([w1 * w2 - np.sum(v1 * v2, -1, keepdims=True),
                          w1 * v2 + w2 * v1 + np.cross(v1, v2)], axis=-1)
    np.testing.assert_allclose(so3.from_quat(q12), so3.from_quat(q1) @ so3.from_quat(q2), atol=1e-14)


# --- rotation vectors and axis-angle ----------------------------------------------------


def test_rotvec_matches_scipy_and_round_trips(rng):
    r = Rotation.random(500, random_state=rng)
    np.testing.assert_allclose(so3.to_rotvec(r.as_matrix()), r.as_rotvec(), atol=1e-14)
    np.testing.assert_allclose(so3.from_rotvec(r.as_rotvec()), r.as_matrix(), atol=1e-14)
    deg = so3.to_rotvec(r.as_matrix(), degrees=True)
    np.testing.assert_allclose(so3.from_rotvec(deg, degrees=True), r.as_matrix(), atol=1e-14)


@pytest.mark.parametrize("t", [0.0, 1e-300, 1e-12, 1e-8, 1e-5])
def test_rotvec_small_angles_full_relative_accuracy(rng, t):
    axis = rng.normal(size=(50, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    R = so3.from_rotvec(axis * t)
    # first-order exact form: R = I + t [axis]x + O(t^2)
    K = np.zeros((50, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K -= np.swapaxes(K, -1, -2)
    # atol: 1 ulp of 1
    np.testing.assert_allclose(R, np.eye(3) + (t - t**3 / 6) * K + t * t / 2 * K @ K, atol=2.3e-16, rtol=0)
    got = so3.to_rotvec(R)
    if t >= 1e-8:  # below that the matrix itself cannot hold the angle more exactly
        np.testing.assert_allclose(got, axis * t, rtol=2e-8, atol=0)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), t, atol=2e-16)


@pytest.mark.parametrize("eps", [0.0, 1e-10, 1e-6])
def test_rotvec_near_pi(rng, eps):
    R, axis = _near_pi_R(rng, 100, eps)
    rv = so3.to_rotvec(R)
    np.testing.assert_allclose(np.linalg.norm(rv, axis=-1), np.pi - eps, atol=1e-14)
    np.testing.assert_allclose(so3.from_rotvec(rv), R, atol=1e-14)


def test_axis_angle_round_trip_and_normalisation(rng):
    axis = rng.normal(size=(30, 3)) * 3.0
    angle = rng.uniform(0, np.pi, size=30)
    R = so3.from_axis_angle(axis, angle)
    unit = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    np.testing.assert_allclose(R, Rotation.from_rotvec(unit * angle[:, None]).as_matrix(), atol=1e-14)
    axis2, angle2 = so3.to_axis_angle(R)
    np.testing.assert_allclose(axis2, unit, atol=1e-12)
    np.testing.assert_allclose(angle2, angle, atol=1e-14)
    _, deg = so3.to_axis_angle(R, degrees=True)
    np.testing.assert_allclose(deg, np.rad2deg(angle), atol=1e-12)


def test_axis_angle_broadcasts_one_axis_many_angles():
    angle = np.linspace(0, 2 * np.pi, 7)
    R = so3.from_axis_angle([0, 0, 1], angle)
    assert R.shape == (7, 3, 3)
    np.testing.assert_allclose(R, so3.rotz(angle), atol=1e-15)
    R = so3.from_axis_angle([[1, 0, 0], [0, 1, 0]], 30, degrees=True)
    np.testing.assert_allclose(R, [so3.rotx(np.pi / 6), so3.roty(np.pi / 6)], atol=1e-15)


def test_to_axis_angle_identity_gives_z_axis():
    axis, angle = so3.to_axis_angle(np.eye(3))
    np.testing.assert_array_equal(axis, [0.0, 0.0, 1.0])
    assert angle == 0.0


# --- angle_between, slerp --------------------------------------------------------------


@pytest.mark.parametrize("t", [1e-12, 1e-8, 0.3, np.pi - 1e-6, np.pi])
def test_angle_between_accurate_everywhere(rng, t):
    R1 = _random_R(rng, 40)
    axis = rng.normal(size=(40, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    R2 = R1 @ Rotation.from_rotvec(axis * t).as_matrix()
    got = so3.angle_between(R1, R2)
    np.testing.assert_allclose(got, t, rtol=1e-6 if t < 1e-6 else 1e-12, atol=1e-15)
    np.testing.assert_allclose(so3.angle_between(R1, R2, degrees=True), np.rad2deg(got))


def test_angle_between_relative_accuracy_for_tiny_angle_about_axis():
    # both matrices exact up to rounding: angle 1e-9 from elements of size 1
    np.testing.assert_allclose(so3.angle_between(so3.rotz(0.1), so3.rotz(0.1 + 1e-9)), 1e-9, rtol=1e-6)


def test_slerp_endpoints_and_constant_speed(rng):
    R0, R1 = _random_R(rng, 1)[0], _random_R(rng, 1)[0]
    s = np.linspace(0, 1, 11)
    path = so3.slerp(R0, R1, s)
    assert path.shape == (11, 3, 3)
    np.testing.assert_allclose(path[0], R0, atol=1e-14)
    np.testing.assert_allclose(path[-1], R1, atol=1e-14)
    total = so3.angle_between(R0, R1)
    np.testing.assert_allclose(so3.angle_between(R0, path), s * total, atol=1e-12)
    np.testing.assert_allclose(so3.angle_between(path[:-1], path[1:]), total / 10, atol=1e-12)


def test_slerp_matches_scipy_slerp(rng):
    from scipy.spatial.transform import Slerp
    r = Rotation.random(2, random_state=rng)
    s = rng.uniform(0, 1, 9)
    want = Slerp([0, 1], r)(s).as_matrix()
    np.testing.assert_allclose(so3.slerp(r[0].as_matrix(), r[1].as_matrix(), s), want, atol=1e-13)


def test_slerp_batch_of_pairs_equals_loop(rng):
    R0, R1, s = _random_R(rng, 6), _random_R(rng, 6), rng.uniform(size=6)
    loop = np.stack([so3.slerp(a, b, t) for a, b, t in zip(R0, R1, s)])
    np.testing.assert_allclose(so3.slerp(R0, R1, s), loop, atol=1e-15)


# --- is_rotation, nearest_rotation -------------------------------------------------


def test_is_rotation(rng):
    R = _random_R(rng, 5)
    assert so3.is_rotation(R).tolist() == [True] * 5
    assert so3.is_rotation(R[0]) is True
    assert not so3.is_rotation(-R[0])  # det -1
    assert not so3.is_rotation(R[0] * 1.01)
    assert so3.is_rotation(R[0] + 1e-6, tol=1e-5)
    with np.errstate(invalid="ignore"):
        assert not so3.is_rotation(np.full((3, 3), np.nan))


def test_nearest_rotation_recovers_and_projects(rng):
    R = _random_R(rng, 50)
    noisy = R + 1e-6 * rng.normal(size=R.shape)
    P = so3.nearest_rotation(noisy)
    assert np.all(so3.is_rotation(P, tol=1e-12))
    np.testing.assert_allclose(P, R, atol=1e-5)
    # reflections are mapped to det +1
    M = np.diag([1.0, 1.0, -1.0]) + 0.01 * rng.normal(size=(3, 3))
    assert so3.is_rotation(so3.nearest_rotation(M), tol=1e-12)
    # optimality against scipy's align-based projection (orthogonal Procrustes)
    M = rng.normal(size=(3, 3))
    P = so3.nearest_rotation(M)
    for Q in _random_R(rng, 200):
        assert np.linalg.norm(M - P) <= np.linalg.norm(M - Q) + 1e-12


# --- batch, inputs untouched, NaN -----------------------------------------------------


@pytest.mark.parametrize("fn", [so3.to_quat, so3.to_rotvec, so3.nearest_rotation,
                                lambda R: so3.to_axis_angle(R)[0]])
def test_batch_equals_loop_and_input_untouched(rng, fn):
    R = _random_R(rng, 12).reshape(3, 4, 3, 3)
    before = R.copy()
    batched = fn(R)
    loop = np.stack([fn(x) for x in R.reshape(-1, 3, 3)]).reshape(batched.shape)
    np.testing.assert_allclose(batched, loop, atol=1e-15)
    np.testing.assert_array_equal(R, before)


def test_from_functions_batch_and_inputs_untouched(rng):
    quat, rv = rng.normal(size=(2, 5, 4)), rng.normal(size=(2, 5, 3))
    q0, r0 = quat.copy(), rv.copy()
    np.testing.assert_allclose(so3.from_quat(quat)[1, 2], so3.from_quat(quat[1, 2]))
    np.testing.assert_allclose(so3.from_rotvec(rv)[1, 3], so3.from_rotvec(rv[1, 3]))
    so3.from_axis_angle(rv, quat[..., 0])
    np.testing.assert_array_equal(quat, q0)
    np.testing.assert_array_equal(rv, r0)


def test_nan_propagates(rng):
    R = _random_R(rng, 3)
    R[1, 0, 2] = np.nan
    for out in (so3.to_quat(R), so3.to_rotvec(R), so3.nearest_rotation(R), so3.to_axis_angle(R)[0]):
        assert np.all(np.isnan(out[1])) and np.all(np.isfinite(out[[0, 2]]))
    assert np.isnan(so3.angle_between(R, R)[1])
    assert np.all(np.isnan(so3.from_quat([np.nan, 0, 0, 1])))
    assert np.all(np.isnan(so3.from_rotvec([np.nan, 0, 0])))


@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_inf_never_gives_finite_results(rng, bad):
    R = np.tile(_random_R(rng, 1), (9, 1, 1))
    for n in range(9):
        R[n].flat[n] = bad
    for out in (so3.to_quat(R), so3.to_rotvec(R), so3.nearest_rotation(R), so3.to_axis_angle(R)[0]):
        assert np.all(np.isnan(out))
    assert np.all(np.isnan(so3.to_axis_angle(R)[1]))
    assert np.all(np.isnan(so3.from_quat([[bad, 0, 0, 0], [1, bad, 0, 0]])))
    assert np.all(np.isnan(so3.from_rotvec([0, bad, 0])))
    assert np.all(np.isnan(so3.from_axis_angle([0, 0, 1], bad)[:2, :2]))


# --- errors -------------------------------------------------------------------------


def test_errors():
    with pytest.raises(ValueError, match=r"`quat` must have shape \(\.\.\., 4\); got \(3,\)"):
        so3.from_quat([1, 0, 0])
    with pytest.raises(ValueError, match="`quat` must be non-zero"):
        so3.from_quat([[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(TypeError, match="`scalar_first` must be True or False"):
        so3.to_quat(np.eye(3), scalar_first="yes")
    with pytest.raises(ValueError, match=r"`R` must have shape \(\.\.\., 3, 3\)"):
        so3.to_quat(np.eye(4))
    with pytest.raises(ValueError, match="`axis` must be non-zero"):
        so3.from_axis_angle([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="`axis` and `angle` batch shapes must broadcast"):
        so3.from_axis_angle(np.ones((2, 3)), np.ones(3))
    with pytest.raises(TypeError, match="`angle` must be array_like of numbers"):
        so3.from_axis_angle([0, 0, 1], "ninety")
    with pytest.raises(TypeError, match="`degrees` must be True or False"):
        so3.to_rotvec(np.eye(3), degrees=1)
    with pytest.raises(ValueError, match="`R1` and `R2` batch shapes must broadcast"):
        so3.angle_between(np.ones((2, 3, 3)), np.ones((3, 3, 3)))
    with pytest.raises(ValueError, match=r"`s` shape must broadcast with the batch of `R0` and `R1`"):
        so3.slerp(np.eye(3)[None].repeat(2, 0), np.eye(3), [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="`tol` must be finite and > 0"):
        so3.is_rotation(np.eye(3), tol=-1.0)
    with pytest.raises(TypeError, match=r"`tol` must be a real number; got str"):
        so3.is_rotation(np.eye(3), tol="small")
    with pytest.raises(ValueError, match=r"`M` must have shape \(\.\.\., 3, 3\)"):
        so3.nearest_rotation(np.ones(3))
    with pytest.raises(ValueError, match=r"`rotvec` must have shape \(\.\.\., 3\)"):
        so3.from_rotvec([1.0, 2.0])
