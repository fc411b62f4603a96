"""Rotations as ``(..., 3, 3)`` arrays: elementary rotations, Euler angles, RPY,
quaternions, axis-angle, rotation vectors.

The matrix is the hub: ``from_<repr>`` builds a rotation matrix, ``to_<repr>``
reads one back. Every function broadcasts over leading batch dimensions and
returns new float64 arrays. Conventions (left multiplication, column vectors,
moving vs fixed axes, quaternion order) are stated once in
``docs/conventions.md``.
"""

from __future__ import annotations

import functools
import re

import numpy as np
from numpy.typing import ArrayLike

from ._checks import as_batch, as_float_array, check_positive, to_radians

__all__ = [
    "rotx", "roty", "rotz", "from_euler", "to_euler", "from_rpy", "to_rpy",
    "from_quat", "to_quat", "from_axis_angle", "to_axis_angle", "from_rotvec", "to_rotvec",
    "is_rotation", "nearest_rotation", "angle_between", "slerp", "SINGULAR_TOL",
]


def _elementary(angle: ArrayLike, degrees: bool, axis: int) -> np.ndarray:
    a = to_radians(as_float_array(angle, "angle"), degrees)
    c, s = np.cos(a).ravel(), np.sin(a).ravel()
    Rt = np.zeros((9, c.size))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    Rt[4 * axis] = 1.0
    Rt[4 * i] = c
    Rt[4 * j] = c
    np.negative(s, out=Rt[3 * i + j])
    Rt[3 * j + i] = s
    return _matrices(Rt, a.shape)


# Speed: NumPy is memory bound on big batches, and writing or reading one entry of
# (..., 3, 3) stacks at a time strides through every cache line nine times. The hot
# paths therefore work on an entry-major copy (9, N), one contiguous row per entry,
# and transpose once at each end.


def _rows(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> contiguous (9, N): row 3 r + s holds entry (r, s) of every matrix."""
    return np.ascontiguousarray(R.reshape(-1, 9).T)


def _matrices(Rt: np.ndarray, batch: tuple) -> np.ndarray:
    """Inverse of :func:`_rows`: (9, N) -> new C-contiguous (*batch, 3, 3)."""
    R = np.empty(batch + (3, 3))
    np.copyto(R.reshape(-1, 9), Rt.T)
    return R


def rotx(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation about the x axis, R_x(psi) of the lecture.

    Parameters
    ----------
    angle : array_like, shape (...)
        Rotation angle (rad, or deg with ``degrees=True``).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> rotx(90, degrees=True).round(12) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    return _elementary(angle, degrees, 0)


def roty(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation about the y axis, R_y(theta) of the lecture (+sin in row 1, column 3).

    Examples
    --------
    >>> roty(90, degrees=True).round(12) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  1.,  0.],
           [-1.,  0.,  0.]])
    """
    return _elementary(angle, degrees, 1)


def rotz(angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation about the z axis, R_z(phi) of the lecture.

    Examples
    --------
    >>> rotz(90, degrees=True).round(12) @ [1, 1, 0] + 0.0
    array([-1.,  1.,  0.])
    """
    return _elementary(angle, degrees, 2)


# ---------------------------------------------------------------------------
# Euler angles and roll-pitch-yaw

_TAIT_BRYAN = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_PROPER = ("XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ")
_PRIMED = re.compile(r"([XYZ])-?([XYZ])'-?([XYZ])''")
_SEQ_HELP = (
    "`seq` must be one of the 12 axis sequences, upper case for moving axes (intrinsic: "
    + ", ".join(_TAIT_BRYAN + _PROPER)
    + "; the primed forms \"ZX'Z''\", \"Z-X'-Z''\" mean the same) or lower case for fixed axes "
    "(extrinsic: " + ", ".join(x.lower() for x in _TAIT_BRYAN + _PROPER) + ")"
)
#: to_euler's default gimbal-lock threshold on |cos(second)| (Tait-Bryan) or
#: |sin(second)| (proper Euler); a flagged triple reproduces R to within about this
SINGULAR_TOL = 1e-14


@functools.lru_cache(maxsize=None)
def _parse_seq(seq: str) -> tuple[tuple[int, int, int], bool, bool]:
    """``((i, j, k), intrinsic, proper)`` for an Euler sequence string.

    The returned axes are those of the equivalent intrinsic product
    ``R_i(a) R_j(b) R_k(c)`` (an extrinsic ``"xyz"`` is the intrinsic "ZYX" with
    the angles reversed), with k the third axis, distinct from i and j.
    """
    m = _PRIMED.fullmatch(seq)
    plain = "".join(m.groups()) if m else seq
    upper = plain.upper()
    if upper not in _TAIT_BRYAN + _PROPER or plain not in (upper, upper.lower()):
        raise ValueError(f"{_SEQ_HELP}; got {seq!r}.")
    intrinsic = plain == upper
    axes = ["XYZ".index(c) for c in (upper if intrinsic else upper[::-1])]
    proper = axes[0] == axes[2]
    if proper:
        axes[2] = 3 - axes[0] - axes[1]
    return (axes[0], axes[1], axes[2]), intrinsic, proper


def _seq(seq) -> tuple[tuple[int, int, int], bool, bool]:
    if not isinstance(seq, str):
        raise ValueError(f"{_SEQ_HELP}; got {type(seq).__name__} {seq!r}.")
    return _parse_seq(seq)


def from_euler(seq: str, angles: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation matrix from three Euler angles about moving or fixed axes.

    Upper case is intrinsic (moving axes): ``"XYZ"`` is ``Rx(a) Ry(b) Rz(c)``,
    and the lecture's ``"ZX'Z''"`` / ``"Z-X'-Z''"`` equal ``"ZXZ"``. Lower case
    is extrinsic (fixed axes): ``"xyz"`` is ``Rz(c) Ry(b) Rx(a)``, the first
    angle applied first. See docs/conventions.md#euler-angles.

    Parameters
    ----------
    seq : str
        One of the 12 sequences (Tait-Bryan XYZ ... ZYX, proper Euler XYX ... ZYZ),
        in upper or lower case.
    angles : array_like, shape (..., 3)
        ``(a, b, c)`` in the order of `seq` (rad, or deg with ``degrees=True``).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        A NaN or inf angle gives NaN in every entry that depends on it.

    Examples
    --------
    >>> R = from_euler("XYZ", [50, 30, 20], degrees=True)       # X Y' Z''
    >>> bool(np.allclose(R, from_euler("zyx", [20, 30, 50], degrees=True)))
    True
    >>> R.round(4)
    array([[ 0.8138, -0.2962,  0.5   ],
           [ 0.5798,  0.473 , -0.6634],
           [-0.04  ,  0.8298,  0.5567]])
    """
    (i, j, k), intrinsic, proper = _seq(seq)
    angles = to_radians(as_batch(angles, "angles", (3,)), degrees)
    a, b, c = (angles[..., 0], angles[..., 1], angles[..., 2]) if intrinsic else (
        angles[..., 2], angles[..., 1], angles[..., 0])
    e = 1.0 if (j - i) % 3 == 1 else -1.0   # +1 for a cyclic (i, j, k)
    with np.errstate(invalid="ignore"):   # inf -> NaN, silently
        ca, cb, cc = np.cos(a), np.cos(b), np.cos(c)
        sa, sb, sc = np.sin(a), np.sin(b), np.sin(c)
    if e < 0:
        sa, sb, sc = -sa, -sb, -sc
    if proper:   # M = Rx(a) Ry(b) Rx(c) in the axis order (i, j, k)
        cbs, cbc = cb * sc, cb * cc
        M = ((cb, sb * sc, sb * cc),
             (sa * sb, ca * cc - sa * cbs, -ca * sc - sa * cbc),
             (-ca * sb, sa * cc + ca * cbs, ca * cbc - sa * sc))
    else:        # M = Rx(a) Ry(b) Rz(c) in the axis order (i, j, k)
        sbc, sbs = sb * cc, sb * sc
        M = ((cb * cc, -cb * sc, sb),
             (ca * sc + sa * sbc, ca * cc - sa * sbs, -sa * cb),
             (sa * sc - ca * sbc, sa * cc + ca * sbs, ca * cb))
    P = (i, j, k)
    Rt = np.empty((9, ca.size))
    for r in range(3):
        for s_ in range(3):
            Rt[3 * P[r] + P[s_]] = np.ravel(M[r][s_])
    return _matrices(Rt, angles.shape[:-1])


def to_euler(R: ArrayLike, seq: str, *, degrees: bool = False, return_singular: bool = False,
             tol: float = SINGULAR_TOL):
    """Euler angles of R for a sequence (inverse of :func:`from_euler`).

    Ranges: first and third angle in (-pi, pi]; the second in [-pi/2, pi/2]
    for Tait-Bryan sequences (``"XYZ"``, ``"zyx"``, ...) and in [0, pi] for
    proper Euler sequences (``"ZXZ"``, ``"ZX'Z''"``, ...). Every angle comes
    from ``atan2`` of well-scaled matrix entries (the second from ``atan2``
    against a ``hypot``, the sum or difference of first and third from entries
    scaled by 1 + |sin| or 1 + |cos| of the second), so the triple reproduces R
    to rounding error near the singular set as well as far from it.

    Gimbal lock (``|cos b| <= tol`` for Tait-Bryan, ``|sin b| <= tol`` for
    proper Euler) does not raise: only the sum or difference of the first and
    third angle is defined there; the **third** angle (in the order of `seq`)
    is set to 0 and the first carries the rotation. NaN or inf in R gives NaN
    angles (and ``singular`` False). See docs/conventions.md#euler-angles.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    seq : str
        As for :func:`from_euler`.
    return_singular : bool, default False
        Also return the boolean gimbal-lock mask of the batch shape.
    tol : float, default SINGULAR_TOL (1e-14)
        Gimbal-lock threshold. Unflagged triples reproduce R to rounding
        error; flagged ones (third angle 0) to within about `tol`.

    Returns
    -------
    angles : ndarray, shape (..., 3)
        Rad, or deg with ``degrees=True``.
    singular : ndarray of bool, shape (...)
        Only with ``return_singular=True``.

    Examples
    --------
    >>> to_euler(from_euler("ZXZ", [10, 20, 30], degrees=True), "Z-X'-Z''", degrees=True)
    array([10., 20., 30.])
    >>> R = from_euler("ZYX", [30, 90, 20], degrees=True)    # gimbal lock: only 30 - 20 counts
    >>> to_euler(R, "ZYX", degrees=True, return_singular=True)
    (array([10., 90.,  0.]), True)
    """
    (i, j, k), intrinsic, proper = _seq(seq)
    R = as_batch(R, "R", (3, 3))
    tol = check_positive(tol, "tol")
    _check_bool(return_singular, "return_singular")
    e = 1.0 if (j - i) % 3 == 1 else -1.0
    batch, Rt = R.shape[:-2], _rows(R)
    with np.errstate(invalid="ignore"):
        a, b, c, sing = _euler_core(Rt, (i, j, k), e, proper, zero_first=not intrinsic, tol=tol)
        bad = ~np.isfinite(Rt.sum(axis=0))   # NaN or inf anywhere in the matrix
    out = np.empty((a.size, 3))
    out[:, 0], out[:, 1], out[:, 2] = (a, b, c) if intrinsic else (c, b, a)
    if bad.any():
        out[bad] = np.nan
        sing[bad] = False
    out, sing = out.reshape(batch + (3,)), sing.reshape(batch)
    if _flag(degrees):
        out = np.rad2deg(out)
    if return_singular:
        return out, (bool(sing) if sing.ndim == 0 else sing)
    return out


def _euler_core(Rt, P, e, proper, zero_first, tol):
    """Angles (a, b, c) of R = R_i(a) R_j(b) R_k'(c) and the gimbal-lock mask; Rt = _rows(R).

    M[r][s] = R[P[r], P[s]] is R in the axis order (i, j, k): the XYZ (or XYX)
    product of the angles times e. h = atan2 of entries scaled by (1 + |..|)
    is a + c (sgn = +1) or a - c (sgn = -1), whichever is well defined; the
    third angle is then c = sgn (h - a), so h is reproduced exactly.
    """
    def M(r, s):
        return Rt[3 * P[r] + P[s]]

    if proper:
        sin_b = np.hypot(M(0, 1), M(0, 2))
        b = np.arctan2(sin_b, M(0, 0))
        a = np.arctan2(M(1, 0) + 0.0, -e * M(2, 0))
        sgn = np.copysign(1.0, M(0, 0))
        h = np.arctan2(e * (M(2, 1) - sgn * M(1, 2)) + 0.0, M(1, 1) + sgn * M(2, 2))
        sing = sin_b <= tol
    else:
        cos_b = np.hypot(M(0, 0), M(0, 1))
        b = np.arctan2(e * M(0, 2), cos_b)
        a = np.arctan2(-e * M(1, 2) + 0.0, M(2, 2))
        sgn = np.copysign(1.0, M(0, 2))
        h = np.arctan2(e * (M(2, 1) + sgn * M(1, 0)) + 0.0, M(1, 1) - sgn * M(2, 0))
        sing = cos_b <= tol
    if np.any(sing):
        a[sing] = 0.0 if zero_first else h[sing]
    c = h - a
    c *= sgn
    c += 0.0  # no -0.0
    c[c > np.pi] -= 2.0 * np.pi
    c[c <= -np.pi] += 2.0 * np.pi
    return a, b, c, sing


def from_rpy(rpy: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation from roll, pitch, yaw about the fixed x, y, z axes: Rz(yaw) Ry(pitch) Rx(roll).

    The lecture's X-Y-Z RPY, i.e. ``from_euler("xyz", rpy)``; see
    docs/conventions.md#rpy.

    Examples
    --------
    >>> bool(np.allclose(from_rpy([0.1, 0.2, 0.3]), rotz(0.3) @ roty(0.2) @ rotx(0.1)))
    True
    """
    return from_euler("xyz", rpy, degrees=degrees)


def to_rpy(R: ArrayLike, *, degrees: bool = False, return_singular: bool = False):
    """Roll, pitch, yaw of R (``to_euler(R, "xyz")``): roll, yaw in (-pi, pi], pitch in [-pi/2, pi/2].

    At pitch = +-90 degrees yaw is set to 0 (see :func:`to_euler`).

    Examples
    --------
    >>> to_rpy(from_rpy([10, 20, 30], degrees=True), degrees=True)
    array([10., 20., 30.])
    """
    return to_euler(R, "xyz", degrees=degrees, return_singular=return_singular)


# ---------------------------------------------------------------------------
# quaternions, rotation vectors, axis-angle


def _skew_fill(R: np.ndarray, c, b, a, u) -> np.ndarray:
    """Fill R = c I + b u u^T + a [u]x (Rodrigues) from the components of u (..., 3)."""
    x, y, z = u[..., 0], u[..., 1], u[..., 2]
    bx, by, bz = b * x, b * y, b * z
    ax, ay, az = a * x, a * y, a * z
    R[..., 0, 0] = bx * x + c
    R[..., 1, 1] = by * y + c
    R[..., 2, 2] = bz * z + c
    bxy, bxz, byz = bx * y, bx * z, by * z
    R[..., 0, 1] = bxy - az
    R[..., 1, 0] = bxy + az
    R[..., 0, 2] = bxz + ay
    R[..., 2, 0] = bxz - ay
    R[..., 1, 2] = byz - ax
    R[..., 2, 1] = byz + ax
    return R


def from_quat(quat: ArrayLike, *, scalar_first: bool = True) -> np.ndarray:
    """Rotation matrix of a quaternion (normalised first).

    Quaternions are scalar-first ``(w, x, y, z)`` by default; pass
    ``scalar_first=False`` for ``(x, y, z, w)`` (scipy's and ROS's order);
    see docs/conventions.md#quaternions. ``q`` and ``-q`` give the same matrix.

    Parameters
    ----------
    quat : array_like, shape (..., 4)
        Any non-zero quaternion; it is divided by its norm.
    scalar_first : bool, default True
        Component order of `quat`.

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        A zero quaternion raises ValueError; NaN or inf entries give all-NaN
        matrices.

    Examples
    --------
    >>> from_quat([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    quat = as_batch(quat, "quat", (4,))
    _check_bool(scalar_first, "scalar_first")
    q = quat.reshape(-1, 4)
    s = np.einsum("ij,ij->i", q, q)
    if np.any(s == 0):
        raise ValueError("`quat` must be non-zero; got a quaternion of norm 0.")
    s[~np.isfinite(s)] = np.nan   # NaN or inf anywhere: an all-NaN matrix
    np.divide(2.0, s, out=s)
    R = np.empty((q.shape[0], 9))
    order = (0, 1, 2, 3) if scalar_first else (3, 0, 1, 2)
    B = min(_QUAT_BLOCK, q.shape[0])
    QT, RT, tmp = np.empty((4, B)), np.empty((9, B)), np.empty((5, B))
    # cache-sized blocks, transposed so that every product runs on contiguous rows (SIMD),
    # written back into R with one transposing copy per block
    for a in range(0, q.shape[0], _QUAT_BLOCK):
        b = min(q.shape[0], a + _QUAT_BLOCK)
        qt, Rt, sb = QT[:, :b - a], RT[:, :b - a], s[a:b]
        np.copyto(qt, q[a:b].T)
        w, x, y, z = (qt[i] for i in order)
        xs, ys, zs, u, v = (t[:b - a] for t in tmp)
        np.multiply(x, sb, out=xs)
        np.multiply(y, sb, out=ys)
        np.multiply(z, sb, out=zs)
        for plus, minus, u1, u2, v1, v2 in ((7, 5, y, zs, w, xs), (2, 6, x, zs, w, ys), (3, 1, x, ys, w, zs)):
            np.multiply(v1, v2, out=v)
            np.multiply(u1, u2, out=u)
            np.add(u, v, out=Rt[plus])
            np.subtract(u, v, out=Rt[minus])
        xs *= x
        ys *= y
        zs *= z
        for row, p1, p2 in ((0, ys, zs), (4, xs, zs), (8, xs, ys)):
            np.add(p1, p2, out=u)
            np.subtract(1.0, u, out=Rt[row])
        np.copyto(R[a:b], Rt.T)
    return R.reshape(quat.shape[:-1] + (3, 3))


_QUAT_BLOCK = 4096  # quaternions per block of from_quat (fits L2 with its scratch rows)


def _check_bool(value, name: str) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"`{name}` must be True or False; got {type(value).__name__}.")


def _quat_of(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of rotation matrices R (..., 3, 3).

    Markley's method: of the four equivalent formulas, use the one built on the
    largest of 4w^2, 4x^2, 4y^2, 4z^2, so no branch divides by a small number
    (accurate near 180 degrees as well as near 0).
    """
    r = _rows(R)
    d = np.empty((4, r.shape[1]))
    np.add(r[0], r[4], out=d[0])
    d[0] += r[8]
    d[1:] = r[[0, 4, 8]]
    k = np.argmax(d, axis=0)
    t = np.take_along_axis(d, k[None], axis=0)[0]
    t *= 2.0
    t += 1.0
    t -= d[0]
    a, b, c = r[7] - r[5], r[2] - r[6], r[3] - r[1]
    e, f, g = r[1] + r[3], r[2] + r[6], r[5] + r[7]
    q = np.empty((4, t.size))
    np.choose(k, (t, a, b, c), out=q[0])
    np.choose(k, (a, t, e, f), out=q[1])
    np.choose(k, (b, e, t, g), out=q[2])
    np.choose(k, (c, f, g, t), out=q[3])
    np.sqrt(t, out=t)
    scale = np.copysign(np.divide(0.5, t, out=t), q[0], out=t)
    q *= scale
    return np.ascontiguousarray(q.T).reshape(R.shape[:-2] + (4,))


def _nan_rows(x: np.ndarray, ndim: int) -> np.ndarray:
    """Set whole items (last `ndim` axes) to NaN where any entry is non-finite."""
    axes = tuple(range(-ndim, 0))
    ok = np.isfinite(x).all(axis=axes)
    if not ok.all():
        x[~ok] = np.nan
    return x


def to_quat(R: ArrayLike, *, scalar_first: bool = True) -> np.ndarray:
    """Unit quaternion of a rotation matrix, canonical sign w >= 0.

    Uses Markley's branch on the largest of 4w^2, 4x^2, 4y^2, 4z^2, so it is
    accurate for every angle including 180 degrees; see
    docs/conventions.md#quaternions for the component order.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices (not checked; use :func:`nearest_rotation` first
        for noisy ones).
    scalar_first : bool, default True
        Return ``(w, x, y, z)``; False returns ``(x, y, z, w)``.

    Returns
    -------
    quat : ndarray, shape (..., 4)
        Unit quaternion with w >= 0 (at exactly 180 degrees, w == 0 and the
        sign of the vector part is whatever the matrix gives). A matrix with
        NaN or inf gives an all-NaN quaternion.

    Examples
    --------
    >>> to_quat(rotz(90, degrees=True)).round(6) + 0.0
    array([0.707107, 0.      , 0.      , 0.707107])
    >>> to_quat(rotx(180, degrees=True), scalar_first=False) + 0.0
    array([1., 0., 0., 0.])
    """
    R = as_batch(R, "R", (3, 3))
    _check_bool(scalar_first, "scalar_first")
    with np.errstate(invalid="ignore"):
        q = _nan_rows(_quat_of(R), 1)
    return q if scalar_first else np.roll(q, -1, axis=-1)


def from_rotvec(rotvec: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis times angle), the exponential map.

    Rodrigues' formula ``R = cos(t) I + (1 - cos t)/t^2 v v^T + sin(t)/t [v]x``
    with ``t = |v|``, written with sinc so that it is exact near ``t = 0``.

    Parameters
    ----------
    rotvec : array_like, shape (..., 3)
        Rotation vector (rad, or deg with ``degrees=True``).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> bool(np.allclose(from_rotvec([0, 0, np.pi / 2]), rotz(np.pi / 2)))
    True
    """
    rotvec = to_radians(as_batch(rotvec, "rotvec", (3,)), degrees)
    t = np.sqrt(np.einsum("...i,...i->...", rotvec, rotvec))
    with np.errstate(invalid="ignore"):   # inf -> NaN, silently
        a = np.sinc(t / np.pi)                      # sin(t) / t
        b = 0.5 * np.sinc(t / (2.0 * np.pi)) ** 2   # (1 - cos t) / t^2
        return _skew_fill(np.empty(rotvec.shape + (3,)), np.cos(t), b, a, rotvec)


def _log(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vector part of the unit quaternion, its norm, angle in [0, pi]) of R."""
    with np.errstate(invalid="ignore"):
        q = _nan_rows(_quat_of(R), 1)
    v = q[..., 1:]
    n = np.sqrt(np.einsum("...i,...i->...", v, v))
    return v, n, 2.0 * np.arctan2(n, q[..., 0])


def to_rotvec(R: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation vector (axis times angle, angle in [0, pi]) of R, the logarithm map.

    Computed through the canonical quaternion, so it is accurate near 0
    (no ``arccos`` of the trace) and near pi (Markley branch). At exactly pi
    the sign of the axis is arbitrary. NaN in R gives NaN.

    Examples
    --------
    >>> to_rotvec(rotz(0.5)).round(12) + 0.0
    array([0. , 0. , 0.5])
    """
    R = as_batch(R, "R", (3, 3))
    v, n, angle = _log(R)
    # angle / n = 2 atan2(n, w) / n, which tends to 2 / w as n -> 0 (w -> 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(n > 1e-300, angle / n, 2.0)
    out = v * scale[..., None]
    return np.rad2deg(out) if _flag(degrees) else out


def _flag(degrees) -> bool:
    _check_bool(degrees, "degrees")
    return bool(degrees)


def from_axis_angle(axis: ArrayLike, angle: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Rotation by `angle` about `axis` (right-hand rule).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axis; normalised here, must be non-zero.
    angle : array_like, shape (...)
        Angle (rad, or deg with ``degrees=True``); broadcasts with `axis`.

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        Batch shape is the broadcast of `axis`'s and `angle`'s.

    Examples
    --------
    >>> bool(np.allclose(from_axis_angle([0, 0, 2], 90, degrees=True), rotz(np.pi / 2)))
    True
    """
    axis = as_batch(axis, "axis", (3,))
    angle = to_radians(as_float_array(angle, "angle"), degrees)
    n = np.sqrt(np.einsum("...i,...i->...", axis, axis))
    if np.any(n == 0):
        raise ValueError("`axis` must be non-zero; got a zero vector.")
    try:
        batch = np.broadcast_shapes(axis.shape[:-1], angle.shape)
    except ValueError:
        raise ValueError(f"`axis` and `angle` batch shapes must broadcast; got "
                         f"{axis.shape[:-1]} and {angle.shape}.") from None
    with np.errstate(invalid="ignore"):   # inf -> NaN, silently
        u = np.broadcast_to(axis / n[..., None], batch + (3,))
        angle = np.broadcast_to(angle, batch)
        c = np.cos(angle)
        return _skew_fill(np.empty(batch + (3, 3)), c, 1.0 - c, np.sin(angle), u)


def to_axis_angle(R: ArrayLike, *, degrees: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Unit axis and angle in [0, pi] of R; returns ``(axis, angle)``.

    For the identity (angle 0) the axis is undefined and returned as
    ``(0, 0, 1)``; at exactly pi its sign is arbitrary. NaN in R gives NaN.

    Examples
    --------
    >>> axis, angle = to_axis_angle(rotx(-0.25))
    >>> axis.round(12) + 0.0, float(angle.round(12))
    (array([-1.,  0.,  0.]), 0.25)
    """
    R = as_batch(R, "R", (3, 3))
    v, n, angle = _log(R)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = v / n[..., None]
    zero = n == 0
    if np.any(zero):
        axis[zero] = (0.0, 0.0, 1.0)
    return axis, (np.rad2deg(angle) if _flag(degrees) else angle)


def is_rotation(R: ArrayLike, tol: float = 1e-9) -> np.ndarray | bool:
    """True where R is orthonormal with det +1 (within `tol` per entry).

    Returns a bool array of the batch shape (a plain bool for one matrix);
    NaN or inf entries give False.

    Examples
    --------
    >>> is_rotation(rotz(0.3)), is_rotation(np.diag([1.0, 1.0, -1.0]))
    (True, False)
    """
    tol = check_positive(tol, "tol")
    R = as_batch(R, "R", (3, 3))
    eye = np.einsum("...ji,...jk->...ik", R, R)
    ok = np.all(np.abs(eye - np.eye(3)) <= tol, axis=(-1, -2))
    with np.errstate(invalid="ignore"):
        ok &= np.abs(np.linalg.det(R) - 1.0) <= tol
    ok &= np.all(np.isfinite(R), axis=(-1, -2))
    return bool(ok) if ok.ndim == 0 else ok


def nearest_rotation(M: ArrayLike) -> np.ndarray:
    """The rotation closest to M in the Frobenius norm (SVD projection, det +1).

    ``U diag(1, 1, det(U V^T)) V^T`` for ``M = U S V^T``. Items with NaN or
    inf give NaN matrices.

    Examples
    --------
    >>> R = nearest_rotation(rotz(0.3) + 1e-3)
    >>> bool(is_rotation(R)), bool(np.allclose(R, rotz(0.3), atol=2e-3))
    (True, True)
    """
    M = as_batch(M, "M", (3, 3))
    ok = np.isfinite(M).all(axis=(-1, -2))
    U, _, Vt = np.linalg.svd(np.where(ok[..., None, None], M, 0.0))
    d = np.linalg.det(U @ Vt)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    R = U @ Vt
    R[~ok] = np.nan
    return R


def _relative(R1, R2, name1: str, name2: str) -> np.ndarray:
    R1 = as_batch(R1, name1, (3, 3))
    R2 = as_batch(R2, name2, (3, 3))
    try:
        np.broadcast_shapes(R1.shape[:-2], R2.shape[:-2])
    except ValueError:
        raise ValueError(f"`{name1}` and `{name2}` batch shapes must broadcast; got "
                         f"{R1.shape[:-2]} and {R2.shape[:-2]}.") from None
    return np.swapaxes(R1, -1, -2) @ R2


def angle_between(R1: ArrayLike, R2: ArrayLike, *, degrees: bool = False) -> np.ndarray:
    """Angle in [0, pi] of the relative rotation ``R1^T R2`` (geodesic distance).

    Computed from the quaternion's vector norm, not ``arccos`` of the trace,
    so angles of 1e-8 rad come out with full relative accuracy.

    Examples
    --------
    >>> float(angle_between(rotz(0.1), rotz(0.1 + 1e-9)).round(20))
    1e-09
    """
    _, _, angle = _log(_relative(R1, R2, "R1", "R2"))
    return np.rad2deg(angle) if _flag(degrees) else angle


def slerp(R0: ArrayLike, R1: ArrayLike, s: ArrayLike) -> np.ndarray:
    """Geodesic interpolation ``R0 exp(s log(R0^T R1))``: s = 0 gives R0, s = 1 gives R1.

    Parameters
    ----------
    R0, R1 : array_like, shape (..., 3, 3)
    s : array_like, shape (...)
        Interpolation parameter(s); broadcasts with the batch of R0 and R1
        (e.g. one pair of rotations and ``s`` of shape (N,) gives (N, 3, 3)).
        Values outside [0, 1] extrapolate. For a relative angle of exactly pi
        the direction of travel is arbitrary.

    Examples
    --------
    >>> bool(np.allclose(slerp(np.eye(3), rotz(1.0), 0.25), rotz(0.25)))
    True
    """
    R0 = as_batch(R0, "R0", (3, 3))
    rv = to_rotvec(_relative(R0, R1, "R0", "R1"))
    s = as_float_array(s, "s")
    try:
        step = from_rotvec(s[..., None] * rv)
    except ValueError:
        raise ValueError(f"`s` shape must broadcast with the batch of `R0` and `R1`; got "
                         f"{s.shape} and {rv.shape[:-1]}.") from None
    return R0 @ step
