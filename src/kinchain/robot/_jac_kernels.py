"""Numba kernels of the geometric Jacobian on a packed `Chain` (optional ``fast`` extra).

Nothing here imports numba at module level. The functions are plain Python
until `kernels()` imports numba and replaces each, in this module's namespace,
by its ``numba.njit(cache=True, nogil=True)`` dispatcher (``robot/_jit.py``); it
returns this module, or None when numba is missing (``jacobian.py`` then uses
its NumPy path). The numerical IK kernels (``kinchain/ik/_lm_kernels.py``) call
``fk_jac``, ``jac_columns`` and ``to_tool`` from here as compiled code; their
loader folds a hash of this file into their cache stamp (``_jit.jit_into``'s
``depends``), so editing this file recompiles them too.

Packed chain ``P`` (one flat float64 array, so a call unboxes one argument):

=============  ==========================================================
``P[0:3]``     m (motions), n (variables), coupled (0/1)
``P[3:15]``    base, rows 0-2 of the 4x4, row-major (3x4)
``P[15:27]``   tool (3x4)
motion ``i``   at ``o = 27 + 29 i``: pre (12), post (12), axis (3), qoffset, flags
               (1 prismatic, 2 pre is identity, 4 post is identity, 8 axis is +z)
coupling       at ``27 + 29 m``: (m, n) row-major
=============  ==========================================================

Kernels: ``fk_jac(P, q, c, Z, O, fast)`` (tool pose ``c`` 3x4 plus the axes and pivots
that ``jac_columns`` turns into the geometric Jacobian in the base frame; ``fast`` False:
every product done, the IK verifier), ``to_tool(c, J)``,
``jac_one(P, q, tool)``, ``jac_batch(P, Q, tool, out)`` (Python splits big batches over threads).
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["pack_chain", "kernels"]

HEAD = 27
REC = 29
TOOL = 15  # offset of the tool (3x4) in P
_STATE: dict = {}


def pack_chain(chain) -> np.ndarray:
    """Flat float64 array ``P`` describing `chain` (layout in the module docstring)."""
    m, n = chain.n_motions, chain.n
    P = np.zeros(HEAD + REC * m + (m * n if chain.coupling is not None else 0))
    P[0], P[1], P[2] = m, n, chain.coupling is not None
    P[3:15] = chain.base[:3].ravel()
    P[15:27] = chain.tool[:3].ravel()
    eye = np.eye(4)
    for i in range(m):
        o = HEAD + REC * i
        P[o:o + 12] = chain.pre[i][:3].ravel()
        P[o + 12:o + 24] = chain.post[i][:3].ravel()
        P[o + 24:o + 27] = chain.axis[i]
        P[o + 27] = chain.qoffset[i]
        flags = (1 * bool(chain.prismatic[i]) + 2 * bool(np.array_equal(chain.pre[i], eye))
                 + 4 * bool(np.array_equal(chain.post[i], eye))
                 + 8 * bool(np.array_equal(chain.axis[i], [0.0, 0.0, 1.0])))
        P[o + 28] = flags
    if chain.coupling is not None:
        P[HEAD + REC * m:] = chain.coupling.ravel()
    P.setflags(write=False)
    return P


def kernels():
    """This module with its functions compiled (numba dispatchers), or None without numba."""
    if "k" not in _STATE:
        from ._jit import jit_into

        ok = jit_into(globals(), plain=_ENTRY, internal=_INTERNAL)
        _STATE["k"] = sys.modules[__name__] if ok else None
    return _STATE["k"]


# no inline="always" and no parallel=True twins: both multiplied the compile time (see robot/_jit.py)
_ENTRY = ('jac_one', 'jac_batch')   # called from Python
# called only from kernels (here and in ik/_lm_kernels.py): no CPython wrapper
_INTERNAL = ('fk_jac', 'jac_columns', 'to_tool')


def fk_jac(P, q, c, Z, O, fast):
    """Tool pose c (12,) and the motion axes Z / pivots O for `jac_columns` (the base-frame Jacobian).

    ``fast`` False: every product done, no shortcuts (identity pre/post, +z axes, the prismatic
    offset along the axis column): the numerical IK's verifier of a returned q, which so shares
    none of the fast paths it checks. Callers pass a run-time bool, never a literal (a literal
    makes Numba compile one specialisation per value; the same for a ``want_j`` flag, so there is
    none). A leaf (no compiled helper below it: Numba re-optimises every linked callee inside each
    caller, so each level of calls costs a cold compile about as much as the code under it): the
    fixed transforms in chain order, pre of motion i (s = 2 i), post of motion i (s = 2 i + 1) and
    the tool (s = 2 m), go through one written-out product, the motion after its pre.
    """
    m, n = int(P[0]), int(P[1])
    coupled = P[2] != 0.0
    oc = HEAD + REC * m
    for k in range(12):
        c[k] = P[3 + k]
    for s in range(2 * m + 1):
        i = s >> 1
        if s == 2 * m:
            o, f, skip = TOOL, 0, 0
        else:
            f = int(P[HEAD + REC * i + 28])
            o = HEAD + REC * i + 12 * (s & 1)
            skip = f & (4 if s & 1 else 2) if fast else 0   # flags: 2 pre is identity, 4 post is identity
        if skip == 0:                           # c <- c @ P[o:o+12] (3x4 row-major)
            for k in range(0, 12, 4):           # a loop: a third of the code of 12 written-out sums
                a, b, d = c[k], c[k + 1], c[k + 2]
                for j in range(4):
                    x = a * P[o + j] + b * P[o + 4 + j] + d * P[o + 8 + j]
                    c[k + j] = x + c[k + 3] if j == 3 else x
        if s & 1 or s == 2 * m:
            continue
        o = HEAD + REC * i                      # motion i, after its pre
        ax, ay, az = P[o + 24], P[o + 25], P[o + 26]
        zx = c[0] * ax + c[1] * ay + c[2] * az
        zy = c[4] * ax + c[5] * ay + c[6] * az
        zz = c[8] * ax + c[9] * ay + c[10] * az
        Z[3 * i], Z[3 * i + 1], Z[3 * i + 2] = zx, zy, zz
        O[3 * i], O[3 * i + 1], O[3 * i + 2] = c[3], c[7], c[11]
        if coupled:                             # the joint value v_i = (C q)_i + qoffset_i
            vi = 0.0
            for j in range(n):
                vi += P[oc + i * n + j] * q[j]
        else:
            vi = q[i]
        vi += P[o + 27]
        if f & 1 and fast:
            c[3] += vi * zx
            c[7] += vi * zy
            c[11] += vi * zz
        elif f & 1:                             # c <- c @ [I | v a]
            tx, ty, tz = vi * ax, vi * ay, vi * az
            for k in range(3):
                a, b, d = c[4 * k], c[4 * k + 1], c[4 * k + 2]
                c[4 * k + 3] = a * tx + b * ty + d * tz + c[4 * k + 3]
        elif f & 8 and fast:
            cv, sv = np.cos(vi), np.sin(vi)
            for k in range(3):
                a, b = c[4 * k], c[4 * k + 1]
                c[4 * k] = cv * a + sv * b
                c[4 * k + 1] = cv * b - sv * a
        else:                                   # Rodrigues about the unit axis
            cv, sv = np.cos(vi), np.sin(vi)
            tv = 1.0 - cv
            r0, r1, r2 = tv * ax * ax + cv, tv * ax * ay - sv * az, tv * ax * az + sv * ay
            r3, r4, r5 = tv * ax * ay + sv * az, tv * ay * ay + cv, tv * ay * az - sv * ax
            r6, r7, r8 = tv * ax * az - sv * ay, tv * ay * az + sv * ax, tv * az * az + cv
            for k in range(3):
                a, b, d = c[4 * k], c[4 * k + 1], c[4 * k + 2]
                c[4 * k] = a * r0 + b * r3 + d * r6
                c[4 * k + 1] = a * r1 + b * r4 + d * r7
                c[4 * k + 2] = a * r2 + b * r5 + d * r8


def jac_columns(P, c, Z, O, J):
    """J (6, n) from the axes Z and pivots O of the motions and the tool point (c)."""
    m, n = int(P[0]), int(P[1])
    px, py, pz = c[3], c[7], c[11]
    coupled = P[2] != 0.0
    if coupled:
        for k in range(6):
            for j in range(n):
                J[k, j] = 0.0
    oc = HEAD + REC * m
    for i in range(m):
        zx, zy, zz = Z[3 * i], Z[3 * i + 1], Z[3 * i + 2]
        if int(P[HEAD + REC * i + 28]) & 1:
            c0, c1, c2, c3, c4, c5 = zx, zy, zz, 0.0, 0.0, 0.0
        else:
            rx, ry, rz = px - O[3 * i], py - O[3 * i + 1], pz - O[3 * i + 2]
            c0, c1, c2 = zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx
            c3, c4, c5 = zx, zy, zz
        if coupled:
            for j in range(n):
                w = P[oc + i * n + j]
                if w != 0.0:
                    J[0, j] += w * c0
                    J[1, j] += w * c1
                    J[2, j] += w * c2
                    J[3, j] += w * c3
                    J[4, j] += w * c4
                    J[5, j] += w * c5
        else:
            J[0, i], J[1, i], J[2, i], J[3, i], J[4, i], J[5, i] = c0, c1, c2, c3, c4, c5


def to_tool(c, J):
    # rotate both 3-row blocks into the tool frame: R^T @ block
    for j in range(J.shape[1]):
        for b in range(0, 6, 3):
            x, y, z = J[b, j], J[b + 1, j], J[b + 2, j]
            J[b, j] = c[0] * x + c[4] * y + c[8] * z
            J[b + 1, j] = c[1] * x + c[5] * y + c[9] * z
            J[b + 2, j] = c[2] * x + c[6] * y + c[10] * z


def jac_one(P, q, tool):
    m, n = int(P[0]), int(P[1])
    for j in range(n):
        if not np.isfinite(q[j]):
            raise ValueError("`q` must be finite; got NaN or inf value(s).")
    c, Z, O = np.empty(12), np.empty(3 * m), np.empty(3 * m)
    J = np.empty((6, n))
    fk_jac(P, q, c, Z, O, m >= 0)         # (a run-time True: a literal would be a second specialisation)
    jac_columns(P, c, Z, O, J)
    if tool:
        to_tool(c, J)
    return J


def jac_batch(P, Q, tool, out):
    m = int(P[0])
    for k in range(Q.shape[0]):
        c, Z, O = np.empty(12), np.empty(3 * m), np.empty(3 * m)
        fk_jac(P, Q[k], c, Z, O, m >= 0)  # (a run-time True, as in jac_one)
        jac_columns(P, c, Z, O, out[k])
        if tool:
            to_tool(c, out[k])
