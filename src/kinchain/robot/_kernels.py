"""Compiled chain kernels (Numba, optional): packing a `Chain` and FK on it.

Nothing here imports Numba at module import. The functions below are plain
Python; `load()` imports Numba and replaces each of them, in this module's
namespace, by its ``numba.njit(cache=True, nogil=True)`` dispatcher, so a kernel calling a primitive by its global name
calls the compiled primitive. Compilation happens on first call and is cached
on disk (``__pycache__``), so later processes only load machine code.

Before `load()` the same functions run in the interpreter: with ``P`` and
``q`` as Python lists, ``walk`` evaluates one configuration in tens of
microseconds, which is how ``robot/fk.py`` serves single poses without Numba.

Building blocks for other kernels (Jacobian, IK): call ``_kernels.load()``
first (it returns None when Numba is missing), then refer to the primitives as
attributes of this module inside your own ``numba.njit`` functions.

Packed chain (`chain_arrays`): one read-only float64 vector ``P``

============================  ==================================================
``P[0], P[1]``                m (joint motions), n (independent variables)
``P[2]``                      flags: 1 coupling present, 4 tool is identity
``P[3], P[4]``                offset of the coupling block, of the limits block
``P[5:17], P[17:29]``         base, tool as 12 numbers (rows of the top 3x4)
``P[29 + 29 i + ...]``        motion i: ``+0`` kind bits (1 prismatic, 2 pre is
                              identity, 4 post is identity, 8 axis is +z,
                              16 pre, 32 post of DH form Tz Tx Rx),
                              ``+1`` qoffset, ``+2:+5`` axis, ``+5:+17`` pre,
                              ``+17:+29`` post
coupling block                m x n row-major (only when flag 1)
limits block                  n pairs (lower, upper); -inf/inf when unlimited
============================  ==================================================

A rigid transform inside a kernel is a 12-tuple ``(r00, r01, r02, px, r10,
..., r22, pz)``: the top three rows of the 4x4, row-major.

Primitives (inlined into the caller at Numba level, ``inline="always"``):
``load12(P, o)``, ``compose(A, B)`` (A @ B), ``dh_right(T, a, d, ca, sa)``
(T @ Tz(d) Tx(a) Rx(alpha)), ``rotz_right(T, c, s)``, ``shift_right(T, ux, uy,
uz)``, ``axis_rotation(ax, ay, az, c, s)``, ``fixed_right(P, fo, skip, dh,
T)`` (T @ the fixed transform stored at ``P[fo]``), ``motion_right(P, o, kind,
v, T)`` (T @ the joint motion of the record at ``P[o]``), ``joint_value(P, q,
i)``, ``write44(T, out)``, ``check_q(P, q)`` (status bits: 1 non-finite, 2
outside the limits block).
Kernels (compiled calls): ``walk(P, q, out)`` (the chain product for one q;
``out`` (1, 4, 4) gets the tool pose, (m + 1, 4, 4) every frame),
``fk_one(P, q, out)`` (out (4, 4)), ``fk_all_one(P, q, out)``,
``fk_batch(P, Q, out)`` (Q (N, n), out (N, F, 4, 4); ``robot/fk.py`` runs it on
row blocks in threads, ``_jit.run_split``); each returns the status bits over all rows.
``fk_manip_batch(P, Q, rows, out, w)``: the tool pose and Yoshikawa's
manipulability of each row in one walk (the Jacobian's columns from the axes
and origins met on the way, then the product of the diagonal of a Householder
QR; ``robot/jacobian.py`` `fk_manipulability`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["HEADER", "REC", "chain_arrays", "load", "loaded"]

HEADER = 29  # header length of a packed chain
REC = 29  # length of one motion record



def _flat12(T) -> np.ndarray:
    return np.asarray(T, dtype=np.float64)[:3, :4].reshape(12)


def _dh_form(F) -> bool:
    """F = Tz(d) Tx(a) Rx(alpha) exactly: first row (1, 0, 0, a), first column e_x, y-offset 0."""
    return bool(F[0, 0] == 1.0 and F[0, 1] == 0.0 and F[0, 2] == 0.0 and F[1, 0] == 0.0 and F[2, 0] == 0.0
                and F[1, 3] == 0.0 and F[1, 1] == F[2, 2] and F[1, 2] == -F[2, 1])


def chain_arrays(chain, qlim=None) -> np.ndarray:
    """Pack `chain` (and optional (n, 2) limits) into the read-only vector the kernels use."""
    m, n = chain.n_motions, chain.n
    eye = np.eye(4)
    ncpl = m * n if chain.coupling is not None else 0
    P = np.zeros(HEADER + REC * m + ncpl + 2 * n)
    tool_id = np.array_equal(chain.tool, eye)
    P[:5] = m, n, (1 if chain.coupling is not None else 0) | (4 if tool_id else 0), HEADER + REC * m, \
        HEADER + REC * m + ncpl
    P[5:17], P[17:29] = _flat12(chain.base), _flat12(chain.tool)
    for i in range(m):
        o = HEADER + REC * i
        ax = chain.axis[i]
        kind = (1 if chain.prismatic[i] else 0) | (2 if np.array_equal(chain.pre[i], eye) else 0) \
            | (4 if np.array_equal(chain.post[i], eye) else 0) | (8 if np.array_equal(ax, [0.0, 0.0, 1.0]) else 0) \
            | (16 if _dh_form(chain.pre[i]) else 0) | (32 if _dh_form(chain.post[i]) else 0)
        P[o], P[o + 1], P[o + 2:o + 5] = kind, chain.qoffset[i], ax
        P[o + 5:o + 17], P[o + 17:o + 29] = _flat12(chain.pre[i]), _flat12(chain.post[i])
    if ncpl:
        P[HEADER + REC * m:HEADER + REC * m + ncpl] = chain.coupling.reshape(-1)
    lim = np.tile([-np.inf, np.inf], (n, 1)) if qlim is None else np.asarray(qlim, dtype=np.float64)
    P[HEADER + REC * m + ncpl:] = lim.reshape(-1)
    P.setflags(write=False)
    return P


# -- primitives (plain Python until load(); inlined into `walk` by Numba) -----
def load12(P, o):
    return (P[o], P[o + 1], P[o + 2], P[o + 3], P[o + 4], P[o + 5],
            P[o + 6], P[o + 7], P[o + 8], P[o + 9], P[o + 10], P[o + 11])


def compose(A, B):
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    b00, b01, b02, b03, b10, b11, b12, b13, b20, b21, b22, b23 = B
    return (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
            a00 * b02 + a01 * b12 + a02 * b22, a00 * b03 + a01 * b13 + a02 * b23 + a03,
            a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
            a10 * b02 + a11 * b12 + a12 * b22, a10 * b03 + a11 * b13 + a12 * b23 + a13,
            a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
            a20 * b02 + a21 * b12 + a22 * b22, a20 * b03 + a21 * b13 + a22 * b23 + a23)


def dh_right(T, a, d, ca, sa):
    """T @ [[1, 0, 0, a], [0, ca, -sa, 0], [0, sa, ca, d]] (Tz(d) Tx(a) Rx(alpha): every DH fixed part)."""
    r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = T
    return (r00, ca * r01 + sa * r02, ca * r02 - sa * r01, px + a * r00 + d * r02,
            r10, ca * r11 + sa * r12, ca * r12 - sa * r11, py + a * r10 + d * r12,
            r20, ca * r21 + sa * r22, ca * r22 - sa * r21, pz + a * r20 + d * r22)


def rotz_right(T, c, s):
    """T @ Rz: only the first two columns change."""
    r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = T
    return (c * r00 + s * r01, c * r01 - s * r00, r02, px, c * r10 + s * r11, c * r11 - s * r10, r12, py,
            c * r20 + s * r21, c * r21 - s * r20, r22, pz)


def shift_right(T, ux, uy, uz):
    """T @ translation(u): p += R @ u."""
    r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = T
    return (r00, r01, r02, px + r00 * ux + r01 * uy + r02 * uz, r10, r11, r12, py + r10 * ux + r11 * uy + r12 * uz,
            r20, r21, r22, pz + r20 * ux + r21 * uy + r22 * uz)


def axis_rotation(ax, ay, az, c, s):
    """Rotation about the unit axis (Rodrigues) as a 12-tuple."""
    t = 1.0 - c
    return (t * ax * ax + c, t * ax * ay - s * az, t * ax * az + s * ay, 0.0,
            t * ax * ay + s * az, t * ay * ay + c, t * ay * az - s * ax, 0.0,
            t * ax * az - s * ay, t * ay * az + s * ax, t * az * az + c, 0.0)


def joint_value(P, q, i):
    """v_i = qoffset_i + (coupling @ q)_i."""
    v = P[HEADER + REC * i + 1]
    if int(P[2]) & 1:
        n = len(q)
        o = int(P[3]) + i * n
        for j in range(n):
            v += P[o + j] * q[j]
        return v
    return v + q[i]


def write44(T, out):
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = T[0], T[1], T[2], T[3]
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = T[4], T[5], T[6], T[7]
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = T[8], T[9], T[10], T[11]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


def check_q(P, q):
    """Status bits for one q: 1 non-finite value, 2 value outside the limits block."""
    status = 0
    o = int(P[4])
    for j in range(len(q)):
        x = q[j]
        if not x - x == 0.0:
            status |= 1
        elif x < P[o + 2 * j] or x > P[o + 2 * j + 1]:
            status |= 2
    return status


def fixed_right(P, fo, skip, dh, T):
    """T @ the fixed transform at P[fo:fo + 12]: nothing when `skip`, the DH shortcut when `dh`."""
    if skip:
        return T
    if dh:
        return dh_right(T, P[fo + 3], P[fo + 11], P[fo + 5], P[fo + 9])
    return compose(T, load12(P, fo))


def motion_right(P, o, kind, v, T):
    """T @ M_i(v) for the motion record at P[o]: slide or turn, +z shortcut or a general axis."""
    if kind & 1:
        return shift_right(T, v * P[o + 2], v * P[o + 3], v * P[o + 4])
    if kind & 8:
        return rotz_right(T, math.cos(v), math.sin(v))
    return compose(T, axis_rotation(P[o + 2], P[o + 3], P[o + 4], math.cos(v), math.sin(v)))


# -- kernels (compiled as calls) ------------------------------------------------
def walk(P, q, out):
    """Chain product for one q. out (F, 4, 4): F == 1 gets the tool pose, F == m + 1 every frame."""
    m = int(P[0])
    every = out.shape[0] > 1
    T = load12(P, 5)
    if every:
        write44(T, out[0])
    for i in range(m):
        o = HEADER + REC * i
        k = int(P[o])
        T = fixed_right(P, o + 5, k & 2, k & 16, T)
        T = motion_right(P, o, k, joint_value(P, q, i), T)
        T = fixed_right(P, o + 17, k & 4, k & 32, T)
        if every and i < m - 1:
            write44(T, out[i + 1])
    T = fixed_right(P, 17, int(P[2]) & 4, 0, T)
    write44(T, out[out.shape[0] - 1])


def fk_one(P, q, out):
    """Tool pose of one q into out (4, 4); returns the status bits."""
    walk(P, q, out.reshape((1, 4, 4)))
    return check_q(P, q)


def fk_all_one(P, q, out):
    """Every frame of one q into out (m + 1, 4, 4); returns the status bits."""
    walk(P, q, out)
    return check_q(P, q)


def fk_batch(P, Q, out):
    """Rows Q (N, n) into out (N, F, 4, 4) (F = 1: tool pose, F = m + 1: every frame)."""
    nan = 0
    lim = 0
    for k in range(Q.shape[0]):
        walk(P, Q[k], out[k])
        s = check_q(P, Q[k])
        nan += s & 1
        lim += s >> 1
    return (1 if nan else 0) | (2 if lim else 0)


def qr_abs_det(A, r, c):
    """Product of |R_jj| of the Householder QR of A[:r, :c] (r >= c), A overwritten: sqrt(det(A^T A)).

    Backward stable (unlike a Cholesky of A^T A, whose Gram matrix squares the condition):
    near a singularity the result is off by about eps * |A|, as the product of the SVD's values.
    """
    prod = 1.0
    for j in range(c):
        s = 0.0
        for i in range(j, r):
            s += A[i, j] * A[i, j]
        norm = math.sqrt(s)
        if norm == 0.0:
            return 0.0
        prod *= norm
        ajj = A[j, j]
        alpha = -norm if ajj >= 0.0 else norm
        A[j, j] = ajj - alpha                 # v = A[j:, j]: the reflector I - 2 v v^T / (v^T v)
        vv = 2.0 * (s - ajj * alpha)          # v^T v = (ajj - alpha)^2 + s - ajj^2 > 0
        for col in range(j + 1, c):
            d = 0.0
            for i in range(j, r):
                d += A[i, j] * A[i, col]
            f = 2.0 * d / vv
            for i in range(j, r):
                A[i, col] -= f * A[i, j]
    return prod


def lu_abs_det(A, c):
    """|det(A[:c, :c])| by Gaussian elimination with partial pivoting, A overwritten (half a QR's work)."""
    det = 1.0
    for j in range(c):
        p, big = j, abs(A[j, j])
        for i in range(j + 1, c):
            if abs(A[i, j]) > big:
                p, big = i, abs(A[i, j])
        if big == 0.0:
            return 0.0
        det *= big
        if p != j:
            for col in range(j, c):
                A[j, col], A[p, col] = A[p, col], A[j, col]
        inv = 1.0 / A[j, j]
        for i in range(j + 1, c):
            f = A[i, j] * inv
            if f != 0.0:
                for col in range(j + 1, c):
                    A[i, col] -= f * A[j, col]
    return det


def fk_manip_row(P, q, rows, out, Z, A):
    """Tool pose of q into out (4, 4); returns the manipulability over the task `rows` (indices into 0..5).

    Z (m, 6) gets each motion's axis and origin (base frame) during the walk, then its Jacobian column;
    A (>= max(n, k), >= max(n, k)) is the QR work matrix.
    """
    m, n, k = int(P[0]), int(P[1]), len(rows)
    T = load12(P, 5)
    for i in range(m):
        o = HEADER + REC * i
        kind = int(P[o])
        T = fixed_right(P, o + 5, kind & 2, kind & 16, T)
        ax, ay, az = P[o + 2], P[o + 3], P[o + 4]
        Z[i, 0] = T[0] * ax + T[1] * ay + T[2] * az
        Z[i, 1] = T[4] * ax + T[5] * ay + T[6] * az
        Z[i, 2] = T[8] * ax + T[9] * ay + T[10] * az
        Z[i, 3], Z[i, 4], Z[i, 5] = T[3], T[7], T[11]
        T = motion_right(P, o, kind, joint_value(P, q, i), T)
        T = fixed_right(P, o + 17, kind & 4, kind & 32, T)
    T = fixed_right(P, 17, int(P[2]) & 4, 0, T)
    write44(T, out)
    for i in range(m):                       # column i: [z x (p - o), z] (revolute) or [z, 0] (prismatic)
        zx, zy, zz = Z[i, 0], Z[i, 1], Z[i, 2]
        if int(P[HEADER + REC * i]) & 1:
            Z[i, 3], Z[i, 4], Z[i, 5] = 0.0, 0.0, 0.0
        else:
            dx, dy, dz = T[3] - Z[i, 3], T[7] - Z[i, 4], T[11] - Z[i, 5]
            Z[i, 3], Z[i, 4], Z[i, 5] = zx, zy, zz
            Z[i, 0], Z[i, 1], Z[i, 2] = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx
    coupled = int(P[2]) & 1
    co = int(P[3])
    for j in range(n):                       # A = J_rows^T (n x k) when k <= n, else J_rows (k x n)
        for a in range(k):
            r = rows[a]
            if coupled:
                v = 0.0
                for i in range(m):
                    v += Z[i, r] * P[co + i * n + j]
            else:
                v = Z[j, r]
            if k <= n:
                A[j, a] = v
            else:
                A[a, j] = v
    if k == n:                               # square: sqrt(det(J J^T)) = |det J|
        return lu_abs_det(A, n)
    if k < n:
        return qr_abs_det(A, n, k)
    return qr_abs_det(A, k, n)


def fk_manip_batch(P, Q, rows, out, w):
    """Rows Q (N, n): tool poses into out (N, 4, 4), manipulability over the task `rows` into w (N,)."""
    m, n = int(P[0]), int(P[1])
    s = max(n, len(rows))
    Z = np.empty((m, 6))
    A = np.empty((s, s))
    for r in range(Q.shape[0]):
        w[r] = fk_manip_row(P, Q[r], rows, out[r], Z, A)
    return 0


_INLINE = ("load12", "compose", "dh_right", "rotz_right", "shift_right", "axis_rotation", "joint_value",
           "write44", "check_q", "fixed_right", "motion_right")
_CALLED = ("walk", "fk_one", "fk_all_one", "fk_batch", "fk_manip_batch")
_INTERNAL = ("qr_abs_det", "lu_abs_det", "fk_manip_row")
_state = {"loaded": None}


def load():
    """Compile-on-demand: replace the functions above by Numba dispatchers.

    Returns this module, or None when Numba is not installed. Cheap after
    the first call.
    """
    if _state["loaded"] is not None:
        return _state["loaded"] or None
    from ._jit import jit_into

    if not jit_into(globals(), inline=_INLINE, plain=_CALLED, internal=_INTERNAL):
        _state["loaded"] = False
        return None
    import sys

    from ._jit import announce_compile

    announce_compile("FK", globals()["fk_batch"], "about 2 s")
    _state["loaded"] = sys.modules[__name__]
    return _state["loaded"]


def loaded() -> bool:
    """True when `load` has compiled-on-demand kernels in place."""
    return bool(_state["loaded"])
