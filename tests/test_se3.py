"""kinchain.se3: transforms, closed-form inverse, homogeneous points, DH matrices,
interpolation and pose distance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinchain import se3, so3


def _random_T(rng, size):
    R = Rotation.random(int(np.prod(size)), random_state=rng).as_matrix().reshape(size + (3, 3))
    return se3.from_rt(R, rng.uniform(-5, 5, size=size + (3,)))


# --- lecture numbers -----------------------------------------------------------------


def test_lecture_homogeneous_point_equivalence(lecture):
    ex = lecture["homogeneous_point_equivalence"]
    hom = np.asarray(ex["equivalent_homogeneous"], float)
    np.testing.assert_allclose(se3.from_homogeneous(hom), np.tile(ex["cartesian"], (3, 1)))
    np.testing.assert_allclose(se3.to_homogeneous(np.tile(ex["cartesian"], (3, 1)), h=hom[:, 3]), hom)
    np.testing.assert_allclose(se3.to_homogeneous(ex["cartesian"]), [2, 5, 4, 1])


def test_lecture_inverse_transform_formula(lecture, rng):
    assert "R^T" in lecture["inverse_transform"]
    T = _random_T(rng, (20,))
    Ti = se3.inv(T)
    R, p = T[:, :3, :3], T[:, :3, 3]
    np.testing.assert_allclose(Ti[:, :3, :3], np.swapaxes(R, -1, -2))
    np.testing.assert_allclose(Ti[:, :3, 3], -np.einsum("nji,nj->ni", R, p), atol=1e-14)
    np.testing.assert_allclose(Ti @ T, np.broadcast_to(np.eye(4), T.shape), atol=1e-14)
    np.testing.assert_allclose(T @ Ti, np.broadcast_to(np.eye(4), T.shape), atol=1e-14)
    np.testing.assert_allclose(Ti, np.linalg.inv(T), atol=1e-13)


def test_lecture_moving_vs_fixed_axes_transforms(lecture):
    R = np.asarray(lecture["moving_vs_fixed_axes"]["R"])
    T = se3.rotx(50, degrees=True) @ se3.roty(30, degrees=True) @ se3.rotz(20, degrees=True)
    np.testing.assert_allclose(T[:3, :3], R, atol=5e-5)


# --- basic constructors ------------------------------------------------------------


def test_from_rt_to_rt_round_trip_and_broadcast(rng):
    R = Rotation.random(4, random_state=rng).as_matrix()
    T = se3.from_rt(R, [1.0, 2.0, 3.0])
    assert T.shape == (4, 4, 4)
    R2, p2 = se3.to_rt(T)
    np.testing.assert_array_equal(R2, R)
    np.testing.assert_array_equal(p2, np.tile([1.0, 2.0, 3.0], (4, 1)))
    np.testing.assert_array_equal(T[:, 3], np.tile([0, 0, 0, 1.0], (4, 1)))


def test_elementary_transforms_and_apply(rng):
    a = rng.uniform(-3, 3, 5)
    for f4, f3 in ((se3.rotx, so3.rotx), (se3.roty, so3.roty), (se3.rotz, so3.rotz)):
        np.testing.assert_array_equal(f4(a)[:, :3, :3], f3(a))
    T = _random_T(rng, (6,))
    pts = rng.normal(size=(6, 3))
    homog = np.einsum("nij,nj->ni", T, np.c_[pts, np.ones(6)])
    np.testing.assert_allclose(se3.apply(T, pts), homog[:, :3], atol=1e-14)
    np.testing.assert_allclose(se3.apply(se3.transl([1, 2, 3]), pts), pts + [1, 2, 3])


def test_dh_matches_product_of_elementary_transforms(rng):
    th, d, a, al = rng.uniform(-2, 2, size=(4, 10))
    A = se3.from_dh(theta=th, d=d, a=a, alpha=al)
    tz = se3.transl(np.c_[np.zeros(10), np.zeros(10), d])
    tx = se3.transl(np.c_[a, np.zeros(10), np.zeros(10)])
    np.testing.assert_allclose(A, se3.rotz(th) @ tz @ tx @ se3.rotx(al), atol=1e-14)
    M = se3.from_mdh(alpha=al, a=a, theta=th, d=d)
    np.testing.assert_allclose(M, se3.rotx(al) @ tx @ se3.rotz(th) @ tz, atol=1e-14)


def test_dh_degrees_keyword_equals_radians(rng):
    th, al = rng.uniform(-180, 180, size=(2, 7))
    d, a = rng.uniform(-2, 2, size=(2, 7))
    np.testing.assert_allclose(se3.from_dh(theta=th, d=d, a=a, alpha=al, degrees=True),
                               se3.from_dh(theta=np.radians(th), d=d, a=a, alpha=np.radians(al)), atol=1e-14)
    np.testing.assert_allclose(se3.from_mdh(alpha=al, a=a, theta=th, d=d, degrees=True),
                               se3.from_mdh(alpha=np.radians(al), a=a, theta=np.radians(th), d=d), atol=1e-14)
    # lengths are never converted: d = 90 stays 90 with degrees=True
    assert se3.from_dh(theta=0, d=90.0, a=0, alpha=0, degrees=True)[2, 3] == 90.0
    with pytest.raises(TypeError, match="`degrees` must be True or False"):
        se3.from_mdh(alpha=0, a=0, theta=0, d=0, degrees="yes")
    with pytest.raises(TypeError, match="positional"):
        se3.from_dh(0.0, 0.0, 0.0, 0.0)  # keyword-only: the two conventions order them differently


def test_is_transform(rng):
    T = _random_T(rng, (3,))
    assert se3.is_transform(T).tolist() == [True] * 3
    bad = T[0].copy()
    bad[3, 0] = 0.1
    assert not se3.is_transform(bad)
    assert not se3.is_transform(np.diag([1.0, 1.0, -1.0, 1.0]))


def test_inverse_batch_equals_loop_and_input_untouched(rng):
    T = _random_T(rng, (2, 3))
    before = T.copy()
    loop = np.stack([se3.inv(x) for x in T.reshape(-1, 4, 4)]).reshape(T.shape)
    np.testing.assert_array_equal(se3.inv(T), loop)
    np.testing.assert_array_equal(T, before)


# --- interpolate, distance -----------------------------------------------------------


def test_interpolate_endpoints_midpoint_and_shapes(rng):
    T0, T1 = _random_T(rng, (1,))[0], _random_T(rng, (1,))[0]
    s = np.linspace(0, 1, 5)
    path = se3.interpolate(T0, T1, s)
    assert path.shape == (5, 4, 4)
    np.testing.assert_allclose(path[0], T0, atol=1e-14)
    np.testing.assert_allclose(path[-1], T1, atol=1e-13)
    np.testing.assert_allclose(path[2, :3, 3], (T0[:3, 3] + T1[:3, 3]) / 2, atol=1e-14)
    np.testing.assert_allclose(path[:, :3, :3], so3.slerp(T0[:3, :3], T1[:3, :3], s))
    assert np.all(se3.is_transform(path))


def test_interpolate_batch_of_pairs_equals_loop(rng):
    T0, T1, s = _random_T(rng, (4,)), _random_T(rng, (4,)), rng.uniform(size=4)
    loop = np.stack([se3.interpolate(a, b, t) for a, b, t in zip(T0, T1, s)])
    np.testing.assert_allclose(se3.interpolate(T0, T1, s), loop, atol=1e-15)


def test_distance(rng):
    T0 = _random_T(rng, (8,))
    axis = rng.normal(size=(8, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = rng.uniform(0, np.pi, 8)
    offset = rng.normal(size=(8, 3))
    T1 = se3.from_rt(T0[:, :3, :3] @ so3.from_axis_angle(axis, angle), T0[:, :3, 3] + offset)
    d, a = se3.distance(T0, T1)
    np.testing.assert_allclose(d, np.linalg.norm(offset, axis=-1), atol=1e-14)
    np.testing.assert_allclose(a, angle, atol=1e-12)
    _, deg = se3.distance(T0, T1, degrees=True)
    np.testing.assert_allclose(deg, np.rad2deg(angle), atol=1e-10)
    d, a = se3.distance(T0[0], T0[0])
    assert d == 0.0 and a == 0.0


# --- errors ---------------------------------------------------------------------------


def test_errors():
    with pytest.raises(ValueError, match=r"`T` must have shape \(\.\.\., 4, 4\); got \(3, 3\)"):
        se3.inv(np.eye(3))
    with pytest.raises(ValueError, match="`R` and `p` batch shapes must broadcast"):
        se3.from_rt(np.ones((2, 3, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError, match=r"`points` must have shape \(\.\.\., 3\)"):
        se3.apply(np.eye(4), [1, 2])
    with pytest.raises(ValueError, match="`h` must be non-zero"):
        se3.to_homogeneous([1, 2, 3], h=0)
    with pytest.raises(ValueError, match="`points_h` has h == 0"):
        se3.from_homogeneous([1, 2, 3, 0])
    with pytest.raises(ValueError, match="`T0` and `T1` batch shapes must broadcast"):
        se3.distance(np.ones((2, 4, 4)), np.ones((3, 4, 4)))
    with pytest.raises(ValueError, match=r"`T1` must have shape \(\.\.\., 4, 4\)"):
        se3.interpolate(np.eye(4), np.eye(3), 0.5)
    with pytest.raises(TypeError, match="`s` must be array_like of numbers"):
        se3.interpolate(np.eye(4), np.eye(4), "half")
    with pytest.raises(ValueError, match="`tol` must be finite and > 0"):
        se3.is_transform(np.eye(4), tol=0)
    with pytest.raises(TypeError, match="`theta` must be array_like of numbers"):
        se3.from_dh(theta="x", d=0, a=0, alpha=0)


def test_nan_propagates():
    T = np.eye(4)
    T[0, 3] = np.nan
    assert np.isnan(se3.inv(T)[0, 3])
    assert np.isnan(se3.distance(T, np.eye(4))[0])
    assert not se3.is_transform(T)
