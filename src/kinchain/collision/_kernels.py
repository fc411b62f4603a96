"""Sphere-model collision kernels (plain Python until `load` compiles them with ``robot._jit.jit_into``).

Every kernel takes ``model``, ONE tuple of contiguous arrays built by ``Scene._kernel_model()``:

=====  ==========  ================================================================================
index  name        contents
=====  ==========  ================================================================================
0      ``base``    (12,) the base pose, top 3x4 rows row-major (``fk_all`` frame 0)
1      ``mot``     (m, 30) per joint motion: pre (12), post (12; the tool folded into the last one),
                   axis (3), kind (1.0 prismatic, 0.0 revolute), 1.0 where pre / post is the identity
2      ``cpl``     (m, n) coupling (identity for a plain chain): joint values v = cpl @ q + qoff
3      ``qoff``    (m,)
4      ``sph``     (S, 4) robot spheres: centre in the frame the link moves with, radius (padding included)
5      ``lstart``  (L + 1,) int64: link l owns spheres ``lstart[l]:lstart[l + 1]``
6      ``lframe``  (L,) int64: the ``fk_all`` frame link l moves with (non-decreasing in l)
7      ``lbs``     (L, 4) per link a bounding sphere of its spheres (frame coordinates): the broad phase
8      ``obs``     (K, 16) obstacles: type (0 sphere, 1 box, 2 cylinder, 3 capsule), position (3),
                   rotation (9, row-major), then radius or half sizes: sphere (r), box (hx, hy, hz),
                   cylinder and capsule (r, half-length of the straight part)
9      ``pairs``   (P, 2) int64 checked self pairs (link indices)
10     ``lomask``  (L, K) uint8: 1 where link l is checked against obstacle k
11     ``ptab``    (P,) int64: for each self pair a distance-table record (``_tables.py``), or -1:
                   spheres
12     ``trec``    (T, 12) table records: j1, j2, then (lowest node, step, nodes, Lipschitz constant)
                   per joint, the distance a hit needs, the offset of the values
13     ``tval``    flat table values (exact distances at the nodes)
=====  ==========  ================================================================================

Numba-callable from other kernels (the planner's): ``config_free(model, q) -> bool`` and
``motion_free(model, q0, q1, step) -> bool`` (the straight segment q0 -> q1 in joint space, cut into
pieces no longer than ``step`` (Euclidean joint-space norm); both ends first, then the midpoints in
bisection order, so a collision anywhere is found early; early exit). ``q`` must be finite (the
Python layer checks it). Batched entries for Python: ``free_batch``, ``motion_batch``, ``hits_batch``
(per-pair counts, no early exit, for ``allowed_collisions``) and ``hits_one`` (which pairs the spheres
flag at one q: the exact tier's broad phase). Obstacle tests are exact distances from a sphere
centre to the solid (box, cylinder, capsule, sphere): a robot sphere collides when that distance is
at most its radius.

A kernel in another module that calls these compiles a copy of them into its own cache entry,
which Numba keys on the caller's file only: see ``cache_token`` and docs/architecture.md.
"""

from __future__ import annotations

import math
import sys

import numpy as np

__all__ = ["load", "cache_token"]

_STATE: dict = {}


def cache_token() -> str:
    """SHA-256 (first 16 hex digits) of this file: callers in other modules fold it into their cache key."""
    if "token" not in _STATE:
        import hashlib

        with open(__file__, "rb") as fh:
            _STATE["token"] = hashlib.sha256(fh.read()).hexdigest()[:16]
    return _STATE["token"]


def load():
    """This module with its kernels compiled (Numba dispatchers), or None without Numba."""
    if "k" not in _STATE:
        from ..robot._jit import announce_compile, jit_into

        ok = jit_into(globals(), plain=_ENTRY, internal=_INTERNAL)
        _STATE["k"] = sys.modules[__name__] if ok else None
        if ok:
            announce_compile("collision", globals()["free_batch"], "a few seconds")
    return _STATE["k"]


# -- rigid transforms as 12-tuples (top 3x4 rows, row-major) -----------------------------------
def _mul(A, o, B):
    """A @ (the 3x4 stored in B[o:o + 12]) for A a 12-tuple."""
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    return (a00 * B[o] + a01 * B[o + 4] + a02 * B[o + 8], a00 * B[o + 1] + a01 * B[o + 5] + a02 * B[o + 9],
            a00 * B[o + 2] + a01 * B[o + 6] + a02 * B[o + 10], a00 * B[o + 3] + a01 * B[o + 7] + a02 * B[o + 11] + a03,
            a10 * B[o] + a11 * B[o + 4] + a12 * B[o + 8], a10 * B[o + 1] + a11 * B[o + 5] + a12 * B[o + 9],
            a10 * B[o + 2] + a11 * B[o + 6] + a12 * B[o + 10], a10 * B[o + 3] + a11 * B[o + 7] + a12 * B[o + 11] + a13,
            a20 * B[o] + a21 * B[o + 4] + a22 * B[o + 8], a20 * B[o + 1] + a21 * B[o + 5] + a22 * B[o + 9],
            a20 * B[o + 2] + a21 * B[o + 6] + a22 * B[o + 10], a20 * B[o + 3] + a21 * B[o + 7] + a22 * B[o + 11] + a23)


def _motion(A, row, v):
    """A @ M(v): a rotation about, or a translation along, the unit axis row[24:27]."""
    ax, ay, az = row[24], row[25], row[26]
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    if row[27] != 0.0:
        return (a00, a01, a02, a03 + v * (a00 * ax + a01 * ay + a02 * az),
                a10, a11, a12, a13 + v * (a10 * ax + a11 * ay + a12 * az),
                a20, a21, a22, a23 + v * (a20 * ax + a21 * ay + a22 * az))
    c, s = math.cos(v), math.sin(v)
    if ax == 0.0 and ay == 0.0 and az == 1.0:       # about z (every URDF joint with axis 0 0 1): 2 columns
        return (c * a00 + s * a01, c * a01 - s * a00, a02, a03, c * a10 + s * a11, c * a11 - s * a10, a12, a13,
                c * a20 + s * a21, c * a21 - s * a20, a22, a23)
    t = 1.0 - c
    r00, r01, r02 = t * ax * ax + c, t * ax * ay - s * az, t * ax * az + s * ay
    r10, r11, r12 = t * ax * ay + s * az, t * ay * ay + c, t * ay * az - s * ax
    r20, r21, r22 = t * ax * az - s * ay, t * ay * az + s * ax, t * az * az + c
    return (a00 * r00 + a01 * r10 + a02 * r20, a00 * r01 + a01 * r11 + a02 * r21, a00 * r02 + a01 * r12 + a02 * r22,
            a03, a10 * r00 + a11 * r10 + a12 * r20, a10 * r01 + a11 * r11 + a12 * r21,
            a10 * r02 + a11 * r12 + a12 * r22, a13, a20 * r00 + a21 * r10 + a22 * r20,
            a20 * r01 + a21 * r11 + a22 * r21, a20 * r02 + a21 * r12 + a22 * r22, a23)


def frames_into(model, q, F):
    """Every ``fk_all`` frame of q into F (m + 1, 12)."""
    base, mot, cpl, qoff = model[0], model[1], model[2], model[3]
    m, n = mot.shape[0], cpl.shape[1]
    T = (base[0], base[1], base[2], base[3], base[4], base[5], base[6], base[7], base[8], base[9], base[10],
         base[11])
    for k in range(12):
        F[0, k] = T[k]
    for i in range(m):
        row = mot[i]
        v = qoff[i]
        for j in range(n):
            v += cpl[i, j] * q[j]
        if row[28] == 0.0:
            T = _mul(T, 0, row)
        T = _motion(T, row, v)
        if row[29] == 0.0:
            T = _mul(T, 12, row)
        for k in range(12):
            F[i + 1, k] = T[k]


def _place(F, f, x, y, z, W, w):
    """W[w] = frame f of F applied to the point (x, y, z)."""
    W[w, 0] = F[f, 0] * x + F[f, 1] * y + F[f, 2] * z + F[f, 3]
    W[w, 1] = F[f, 4] * x + F[f, 5] * y + F[f, 6] * z + F[f, 7]
    W[w, 2] = F[f, 8] * x + F[f, 9] * y + F[f, 10] * z + F[f, 11]


def obstacle_distance(ob, x, y, z):
    """Distance from the point (x, y, z) to the solid obstacle row `ob` (0 inside it)."""
    dx, dy, dz = x - ob[1], y - ob[2], z - ob[3]
    lx = ob[4] * dx + ob[7] * dy + ob[10] * dz        # R^T (p - t)
    ly = ob[5] * dx + ob[8] * dy + ob[11] * dz
    lz = ob[6] * dx + ob[9] * dy + ob[12] * dz
    kind = ob[0]
    if kind == 0.0:
        return max(math.sqrt(lx * lx + ly * ly + lz * lz) - ob[13], 0.0)
    if kind == 1.0:
        ex = max(abs(lx) - ob[13], 0.0)
        ey = max(abs(ly) - ob[14], 0.0)
        ez = max(abs(lz) - ob[15], 0.0)
        return math.sqrt(ex * ex + ey * ey + ez * ez)
    er = math.sqrt(lx * lx + ly * ly)
    if kind == 2.0:
        er = max(er - ob[13], 0.0)
        ez = max(abs(lz) - ob[14], 0.0)
        return math.sqrt(er * er + ez * ez)
    ez = max(abs(lz) - ob[14], 0.0)                   # capsule: distance to the segment, minus the radius
    return max(math.sqrt(er * er + ez * ez) - ob[13], 0.0)


obstacle_distance_py = obstacle_distance   # stays plain Python after `load` (callable from Python)


def _link_spheres(model, l, F, W, done):
    """World centres of link l's spheres into W (once per configuration: `done` marks them)."""
    if done[l]:
        return
    sph, lstart, lframe = model[4], model[5], model[6]
    f = lframe[l]
    for s in range(lstart[l], lstart[l + 1]):
        _place(F, f, sph[s, 0], sph[s, 1], sph[s, 2], W, s)
    done[l] = 1


def table_hit(rec, tval, q):
    """True when the distance table `rec` cannot rule out contact at q (nearest node minus the bound)."""
    j1, j2 = int(rec[0]), int(rec[1])
    n1, n2 = int(rec[4]), int(rec[8])
    i1, d1 = 0, 0.0
    if n1 > 1:
        x = (q[j1] - rec[2]) / rec[3]
        i1 = min(max(int(math.floor(x + 0.5)), 0), n1 - 1)
        d1 = abs(q[j1] - (rec[2] + i1 * rec[3]))
    x = (q[j2] - rec[6]) / rec[7]
    i2 = min(max(int(math.floor(x + 0.5)), 0), n2 - 1) if n2 > 1 else 0
    d2 = abs(q[j2] - (rec[6] + i2 * rec[7]))
    return tval[int(rec[11]) + i1 * n2 + i2] - rec[5] * d1 - rec[9] * d2 <= rec[10]


def scan(model, q, F, W, WB, done, hits):
    """True when q is free under the sphere model.

    ``hits`` empty: stop at the first colliding pair (early exit). Otherwise ``hits`` (P + L * K,) gets
    1 for every colliding self pair (first P entries, in ``pairs`` order) and link-obstacle pair
    (``P + l * K + k``), and the scan runs to the end.
    """
    sph, lstart, lframe, lbs, obs, pairs, lomask = model[4], model[5], model[6], model[7], model[8], model[9], \
        model[10]
    early = hits.shape[0] == 0
    L, K, P = lbs.shape[0], obs.shape[0], pairs.shape[0]
    frames_into(model, q, F)
    free = True
    for l in range(L):
        done[l] = 0
        _place(F, lframe[l], lbs[l, 0], lbs[l, 1], lbs[l, 2], WB, l)
        for k in range(K):
            if lomask[l, k] == 0 or obstacle_distance(obs[k], WB[l, 0], WB[l, 1], WB[l, 2]) > lbs[l, 3]:
                continue
            _link_spheres(model, l, F, W, done)
            for s in range(lstart[l], lstart[l + 1]):
                if obstacle_distance(obs[k], W[s, 0], W[s, 1], W[s, 2]) <= sph[s, 3]:
                    if early:
                        return False
                    hits[P + l * K + k] = 1
                    free = False
                    break
    ptab, trec, tval = model[11], model[12], model[13]
    for p in range(P):
        if ptab[p] >= 0:
            if table_hit(trec[ptab[p]], tval, q):
                if early:
                    return False
                hits[p] = 1
                free = False
            continue
        a, b = pairs[p, 0], pairs[p, 1]
        dx, dy, dz = WB[a, 0] - WB[b, 0], WB[a, 1] - WB[b, 1], WB[a, 2] - WB[b, 2]
        rr = lbs[a, 3] + lbs[b, 3]
        if dx * dx + dy * dy + dz * dz > rr * rr:
            continue
        _link_spheres(model, a, F, W, done)
        _link_spheres(model, b, F, W, done)
        hit = False
        for i in range(lstart[a], lstart[a + 1]):
            dx, dy, dz = W[i, 0] - WB[b, 0], W[i, 1] - WB[b, 1], W[i, 2] - WB[b, 2]
            rr = sph[i, 3] + lbs[b, 3]
            if dx * dx + dy * dy + dz * dz > rr * rr:   # sphere i misses b's bounding sphere
                continue
            for j in range(lstart[b], lstart[b + 1]):
                dx, dy, dz = W[i, 0] - W[j, 0], W[i, 1] - W[j, 1], W[i, 2] - W[j, 2]
                rr = sph[i, 3] + sph[j, 3]
                if dx * dx + dy * dy + dz * dz <= rr * rr:
                    hit = True
                    break
            if hit:
                break
        if hit:
            if early:
                return False
            hits[p] = 1
            free = False
    return free


def _buffers(model):
    m, S, L = model[1].shape[0], model[4].shape[0], model[7].shape[0]
    return np.empty((m + 1, 12)), np.empty((S, 3)), np.empty((L, 3)), np.zeros(L, dtype=np.uint8)


def config_free(model, q):
    """True when configuration q (n,) is free under the sphere model (early exit)."""
    F, W, WB, done = _buffers(model)
    return scan(model, q, F, W, WB, done, np.zeros(0, dtype=np.uint8))


def _segment_free(model, q0, q1, step, qs, F, W, WB, done, none):
    n = q0.shape[0]
    d = 0.0
    for j in range(n):
        d += (q1[j] - q0[j]) ** 2
    d = math.sqrt(d)
    pieces = max(1, int(math.ceil(d / step))) if d > 0.0 else 1
    if not scan(model, q0, F, W, WB, done, none) or not scan(model, q1, F, W, WB, done, none):
        return False
    stride = 1
    while stride * 2 < pieces:
        stride *= 2
    while stride >= 1:                    # bisection order: every index 1..pieces-1 once, coarse first
        for i in range(stride, pieces, 2 * stride):
            t = i / pieces
            for j in range(n):
                qs[j] = q0[j] + t * (q1[j] - q0[j])
            if not scan(model, qs, F, W, WB, done, none):
                return False
        stride //= 2
    return True


def motion_free(model, q0, q1, step):
    """True when the straight joint-space segment q0 -> q1 is free at every checked state (see module doc)."""
    F, W, WB, done = _buffers(model)
    return _segment_free(model, q0, q1, step, np.empty(q0.shape[0]), F, W, WB, done, np.zeros(0, dtype=np.uint8))


def free_batch(model, Q, out):
    """out[i] = config_free(model, Q[i]) for Q (N, n); buffers allocated once."""
    F, W, WB, done = _buffers(model)
    none = np.zeros(0, dtype=np.uint8)
    for i in range(Q.shape[0]):
        out[i] = scan(model, Q[i], F, W, WB, done, none)


def motion_batch(model, Q0, Q1, step, out):
    """out[i] = motion_free(model, Q0[i], Q1[i], step)."""
    F, W, WB, done = _buffers(model)
    none = np.zeros(0, dtype=np.uint8)
    qs = np.empty(Q0.shape[1])
    for i in range(Q0.shape[0]):
        out[i] = _segment_free(model, Q0[i], Q1[i], step, qs, F, W, WB, done, none)


def hits_one(model, q, hits):
    """hits (P + L * K,) <- 1 for every pair the spheres flag at q (zeroed first); True when free."""
    F, W, WB, done = _buffers(model)
    for i in range(hits.shape[0]):
        hits[i] = 0
    return scan(model, q, F, W, WB, done, hits)


def hits_rows(model, Q, H):
    """H (N, P + L * K) uint8 <- the pairs the spheres flag at each row of Q (zeroed first)."""
    F, W, WB, done = _buffers(model)
    for i in range(Q.shape[0]):
        for j in range(H.shape[1]):
            H[i, j] = 0
        scan(model, Q[i], F, W, WB, done, H[i])


def hits_batch(model, Q, counts):
    """counts (P + L * K,) int64 += per pair the number of rows of Q whose spheres collide on it."""
    F, W, WB, done = _buffers(model)
    hits = np.zeros(counts.shape[0], dtype=np.uint8)
    for i in range(Q.shape[0]):
        for j in range(hits.shape[0]):
            hits[j] = 0
        scan(model, Q[i], F, W, WB, done, hits)
        for j in range(hits.shape[0]):
            counts[j] += hits[j]


_ENTRY = ("free_batch", "motion_batch", "hits_one", "hits_rows", "hits_batch", "config_free", "motion_free")
_INTERNAL = ("_mul", "_motion", "frames_into", "_place", "obstacle_distance", "_link_spheres", "table_hit", "scan",
             "_buffers",
             "_segment_free")
