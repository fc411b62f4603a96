"""Homogeneous transforms as ``(..., 4, 4)`` arrays and homogeneous points.

``T_a_b`` is the pose of frame b in frame a and maps b-coordinates to
a-coordinates: ``p_a = T_a_b @ p_b`` (docs/conventions.md#transforms).
Every function broadcasts over leading batch dimensions and returns new
float64 arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import so3
from ._checks import as_batch, as_float_array, check_positive, to_radians

__all__ = [
    "from_rt", "to_rt", "transl", "rotx", "roty", "rotz", "inv", "apply",
    "to_homogeneous", "from_homogeneous", "from_dh", "from_mdh", "is_transform",
    "interpolate", "distance",
]


def from_rt(R: ArrayLike | None = None, p: ArrayLike | None = None) -> np.ndarray:
    """Build T = [[R, p], [0, 0, 0, 1]] from a rotation and a translation.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3), optional
        Rotation (identity when omitted). Not checked for orthonormality; use
        :func:`is_transform` for that.
    p : array_like, shape (..., 3), optional
        Translation (zero when omitted).

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        Batch shape is the broadcast of the batch shapes of `R` and `p`.

    Examples
    --------
    >>> from_rt(p=[1, 2, 3])[:3, 3]
    array([1., 2., 3.])
    """
    R = np.eye(3) if R is None else as_batch(R, "R", (3, 3))
    p = np.zeros(3) if p is None else as_batch(p, "p", (3,))
    try:
        batch = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    except ValueError:
        raise ValueError(
            f"`R` and `p` batch shapes must broadcast; got {R.shape[:-2]} and {p.shape[:-1]}."
        ) from None
    T = np.zeros(batch + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def to_rt(T: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Split T into ``(R, p)`` copies: R (..., 3, 3), p (..., 3).

    Examples
    --------
    >>> R, p = to_rt(from_rt(so3.rotz(0.5), [1.0, 2.0, 3.0]))
    >>> bool(np.allclose(R, so3.rotz(0.5))), p
    (True, array([1., 2., 3.]))
    """
    T = as_batch(T, "T", (4, 4))
    return T[..., :3, :3].copy(), T[..., :3, 3].copy()


def transl(p: ArrayLike) -> np.ndarray:
    """Pure translation T_x/T_y/T_z of the lecture, for p of shape (..., 3).

    Examples
    --------
    >>> transl([1.0, 2.0, 3.0])[:3, 3]
    array([1., 2., 3.])
    >>> transl([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]).shape            # a batch of two
    (2, 4, 4)
    """
    return from_rt(p=p)


def rotx(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """4x4 rotation about x (see :func:`kinchain.so3.rotx`).

    Examples
    --------
    >>> bool(np.allclose(rotx(90, degrees=True) @ [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]))
    True
    """
    return from_rt(so3.rotx(angle, degrees=degrees))


def roty(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """4x4 rotation about y (see :func:`kinchain.so3.roty`).

    Examples
    --------
    >>> bool(np.allclose(roty(90, degrees=True) @ [0.0, 0.0, 1.0, 1.0], [1.0, 0.0, 0.0, 1.0]))
    True
    """
    return from_rt(so3.roty(angle, degrees=degrees))


def rotz(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """4x4 rotation about z (see :func:`kinchain.so3.rotz`).

    Examples
    --------
    >>> bool(np.allclose(rotz(90, degrees=True) @ [1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]))
    True
    """
    return from_rt(so3.rotz(angle, degrees=degrees))


def inv(T: ArrayLike) -> np.ndarray:
    """Closed-form inverse of a rigid transform: [[R^T, -R^T p], [0, 0, 0, 1]].

    Assumes the rotation block is orthonormal (as for every pose kinchain
    produces); for a general 4x4 matrix use ``np.linalg.inv``.

    Examples
    --------
    >>> T = from_rt(so3.rotz(0.3), [1.0, 2.0, 3.0])
    >>> bool(np.allclose(inv(T) @ T, np.eye(4)))
    True
    """
    T = as_batch(T, "T", (4, 4))
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    Ti[..., 3, 3] = 1.0
    return Ti


def apply(T: ArrayLike, points: ArrayLike) -> np.ndarray:
    """Map points (rows, shape (..., 3)) through T: ``p_a = R p_b + t``.

    Batch shapes of `T` (...,4,4) and `points` (...,3) broadcast.

    Examples
    --------
    >>> apply(transl([1, 0, 0]), [[0, 0, 0], [1, 1, 1]])
    array([[1., 0., 0.],
           [2., 1., 1.]])
    """
    T = as_batch(T, "T", (4, 4))
    points = as_batch(points, "points", (3,))
    return np.einsum("...ij,...j->...i", T[..., :3, :3], points) + T[..., :3, 3]


def to_homogeneous(points: ArrayLike, h: ArrayLike = 1.0) -> np.ndarray:
    """(x, y, z) -> (h x, h y, h z, h); `h` must be non-zero (broadcasts over the batch).

    Examples
    --------
    >>> to_homogeneous([2, 5, 4], h=0.5)
    array([1. , 2.5, 2. , 0.5])
    """
    points = as_batch(points, "points", (3,))
    h = as_float_array(h, "h")
    if np.any(h == 0):
        raise ValueError("`h` must be non-zero; got 0 (a point at infinity has no Cartesian form).")
    h = np.broadcast_to(h, points.shape[:-1]) if h.ndim else np.full(points.shape[:-1], float(h))
    return np.concatenate([points * h[..., None], h[..., None]], axis=-1)


def from_homogeneous(points_h: ArrayLike) -> np.ndarray:
    """(hx, hy, hz, h) -> (x, y, z), dividing by h; h == 0 raises ValueError.

    Examples
    --------
    >>> from_homogeneous([[1, 2.5, 2, 0.5], [4, 10, 8, 2]])
    array([[2., 5., 4.],
           [2., 5., 4.]])
    """
    points_h = as_batch(points_h, "points_h", (4,))
    h = points_h[..., 3:]
    if np.any(h == 0):
        raise ValueError("`points_h` has h == 0 (a point at infinity); cannot divide by h.")
    return points_h[..., :3] / h


def from_dh(*, theta: ArrayLike, d: ArrayLike, a: ArrayLike, alpha: ArrayLike,
            degrees: bool = False) -> np.ndarray:
    """Standard DH link matrix A = Rz(theta) Tz(d) Tx(a) Rx(alpha) (the lecture's).

    Keyword-only, because the modified convention orders its parameters
    differently (docs/conventions.md). All four broadcast.

    Parameters
    ----------
    theta, alpha : array_like, shape (...)
        Joint angle about z and link twist about x (rad, or deg with ``degrees=True``).
    d, a : array_like, shape (...)
        Offset along z and link length along x (model length unit).
    degrees : bool, optional
        Read `theta` and `alpha` in degrees.

    Returns
    -------
    A : ndarray, shape (..., 4, 4)
        ``T_{i-1}_i``, the pose of link frame i in frame i - 1.

    Examples
    --------
    >>> A = from_dh(theta=0.0, d=100.0, a=20.0, alpha=-90.0, degrees=True)
    >>> A[:3, 3]
    array([ 20.,   0., 100.])
    >>> bool(np.allclose(A, from_dh(theta=0.0, d=100.0, a=20.0, alpha=-np.pi / 2)))
    True
    """
    theta, d, a, alpha = np.broadcast_arrays(*(as_float_array(v, n) for v, n in
                                              ((theta, "theta"), (d, "d"), (a, "a"), (alpha, "alpha"))))
    theta, alpha = to_radians(theta, degrees), to_radians(alpha, degrees)
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, d
    A[..., 3, 3] = 1.0
    return A


def from_mdh(*, alpha: ArrayLike, a: ArrayLike, theta: ArrayLike, d: ArrayLike,
             degrees: bool = False) -> np.ndarray:
    """Modified (Craig) DH link matrix A = Rx(alpha) Tx(a) Rz(theta) Tz(d).

    Keyword-only like :func:`from_dh`; all four broadcast.

    Parameters
    ----------
    alpha, theta : array_like, shape (...)
        Twist about x_{i-1} and joint angle about z_i (rad, or deg with ``degrees=True``).
    a, d : array_like, shape (...)
        Length along x_{i-1} and offset along z_i (model length unit).
    degrees : bool, optional
        Read `alpha` and `theta` in degrees.

    Returns
    -------
    A : ndarray, shape (..., 4, 4)
        ``T_{i-1}_i`` in the modified convention.

    Examples
    --------
    >>> A = from_mdh(alpha=0.0, a=1.0, theta=90.0, d=0.0, degrees=True)
    >>> A[:3, 3] + 0.0
    array([1., 0., 0.])
    >>> bool(np.allclose(A, from_mdh(alpha=0.0, a=1.0, theta=np.pi / 2, d=0.0)))
    True
    """
    alpha, a, theta, d = np.broadcast_arrays(*(as_float_array(v, n) for v, n in
                                              ((alpha, "alpha"), (a, "a"), (theta, "theta"), (d, "d"))))
    alpha, theta = to_radians(alpha, degrees), to_radians(theta, degrees)
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    A = np.zeros(theta.shape + (4, 4))
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 3] = ct, -st, a
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
    A[..., 2, 0], A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = st * sa, ct * sa, ca, ca * d
    A[..., 3, 3] = 1.0
    return A


def is_transform(T: ArrayLike, tol: float = 1e-9) -> np.ndarray | bool:
    """True where T is a rigid transform: orthonormal R with det +1, last row [0, 0, 0, 1].

    Returns a bool array of the batch shape (a plain bool for a single T).
    NaN or inf entries give False.

    Examples
    --------
    >>> is_transform(from_rt(so3.rotx(0.3), [1.0, 2.0, 3.0]))
    True
    >>> is_transform(np.stack([np.eye(4), 2 * np.eye(4)]))          # scaled: not rigid
    array([ True, False])
    """
    tol = check_positive(tol, "tol")
    T = as_batch(T, "T", (4, 4))
    R = T[..., :3, :3]
    eye = np.einsum("...ji,...jk->...ik", R, R)
    ok = np.all(np.abs(eye - np.eye(3)) <= tol, axis=(-1, -2))
    ok &= np.abs(np.linalg.det(R) - 1.0) <= tol
    ok &= np.all(np.abs(T[..., 3, :] - [0.0, 0.0, 0.0, 1.0]) <= tol, axis=-1)
    ok &= np.all(np.isfinite(T), axis=(-1, -2))
    return bool(ok) if ok.ndim == 0 else ok


def _pair(T0: ArrayLike, T1: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    T0 = as_batch(T0, "T0", (4, 4))
    T1 = as_batch(T1, "T1", (4, 4))
    try:
        np.broadcast_shapes(T0.shape[:-2], T1.shape[:-2])
    except ValueError:
        raise ValueError(f"`T0` and `T1` batch shapes must broadcast; got "
                         f"{T0.shape[:-2]} and {T1.shape[:-2]}.") from None
    return T0, T1


def interpolate(T0: ArrayLike, T1: ArrayLike, s: ArrayLike) -> np.ndarray:
    """Pose between T0 (s = 0) and T1 (s = 1): slerp of the rotations, lerp of the origins.

    Parameters
    ----------
    T0, T1 : array_like, shape (..., 4, 4)
    s : array_like, shape (...)
        Broadcasts with the batch of T0 and T1 (one pair and ``s`` of shape
        (N,) gives (N, 4, 4)); values outside [0, 1] extrapolate.

    Returns
    -------
    T : ndarray, shape (..., 4, 4)
        Rotation ``so3.slerp(R0, R1, s)``, origin ``(1 - s) p0 + s p1``.

    Examples
    --------
    >>> T = interpolate(np.eye(4), from_rt(so3.rotz(1.0), [2.0, 0.0, 0.0]), 0.5)
    >>> bool(np.allclose(T, from_rt(so3.rotz(0.5), [1.0, 0.0, 0.0])))
    True
    """
    T0, T1 = _pair(T0, T1)
    s = as_float_array(s, "s")
    R = so3.slerp(T0[..., :3, :3], T1[..., :3, :3], s)
    p0, p1 = T0[..., :3, 3], T1[..., :3, 3]
    return from_rt(R, p0 + s[..., None] * (p1 - p0))


def distance(T0: ArrayLike, T1: ArrayLike, *, degrees: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """How far apart two poses are: ``(translation_error, rotation_angle)``.

    `translation_error` is ``|p1 - p0|`` (model length unit); `rotation_angle`
    is the angle of ``R0^T R1`` in [0, pi] (rad, or deg with ``degrees=True``),
    accurate for small angles (see :func:`kinchain.so3.angle_between`).
    Both have the broadcast batch shape of T0 and T1.

    Examples
    --------
    >>> d, angle = distance(np.eye(4), from_rt(so3.rotx(0.2), [3.0, 4.0, 0.0]))
    >>> float(d), float(angle.round(12))
    (5.0, 0.2)
    """
    T0, T1 = _pair(T0, T1)
    dp = T1[..., :3, 3] - T0[..., :3, 3]
    angle = so3.angle_between(T0[..., :3, :3], T1[..., :3, :3], degrees=degrees)
    return np.sqrt(np.einsum("...i,...i->...", dp, dp)), angle
