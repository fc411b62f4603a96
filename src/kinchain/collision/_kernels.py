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
14     ``obox``    (K, 6) per obstacle row a world axis-aligned box (lo 3, hi 3) holding the solid,
                   padded by ``_model.BOX_PAD`` (far above rounding): the broad phase, no type dispatch
15     ``qidx``    (m,) int64: j where row i of ``cpl`` is the unit vector e_j (v = q[j] + qoff), else -1
16     ``lspeed``  (L, m) per link and motion a bound on its sphere centres' speed per unit of the motion's
                   value, whatever the other joints (``_model.link_speeds``): the certified edge checks
=====  ==========  ================================================================================

Numba-callable from other kernels (the planner's): ``config_free(model, q) -> bool`` and
``motion_free(model, q0, q1, step) -> bool`` (the straight segment q0 -> q1 in joint space, cut into
pieces no longer than ``step`` (Euclidean joint-space norm): True when every one of those states is
free, the same verdict as scanning each, but found by certifying stretches: a scanned free state's
clearance over the links' speed bounds proves its neighbours free (`scan`, `_segment_free`); both
ends first, then the middles of what is left, longest first, early exit); for a caller that checks many
states, ``ws = scratch(model)`` once and ``config_free_ws(model, ws, q)`` / ``motion_free_ws(model, ws,
q0, q1, step)`` (the same verdicts without allocating per call, and the pair that collided last is
tried first across calls). ``q`` must be finite (the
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

        ok = jit_into(globals(), internal=_BARE, **_bare()) and \
            jit_into(globals(), plain=_ENTRY, internal=("_buffers", "scratch"))
        _STATE["k"] = sys.modules[__name__] if ok else None
        if ok:
            announce_compile("collision", globals()["free_batch"], "a few seconds")
    return _STATE["k"]


def _bare() -> dict:
    """``{"_nrt": False}`` where this Numba knows the flag (private: no reference counting in the scan,
    which allocates nothing), else ``{}`` (the same kernels, slower)."""
    try:
        from numba.core.options import DefaultOptions
    except ImportError:  # pragma: no cover - another Numba layout
        return {}
    return {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}


# -- rigid transforms as 12-tuples (top 3x4 rows, row-major) -----------------------------------
# Arrays travel with a row index, never as row views: a view costs two calls into Numba's reference
# counting, and in a loop over link-obstacle pairs those calls were most of the time.
def _mul(A, M, r, o):
    """A @ (the 3x4 stored in M[r, o:o + 12]) for A a 12-tuple."""
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    b00, b01, b02, b03, b10, b11, b12, b13, b20, b21, b22, b23 = (M[r, o], M[r, o + 1], M[r, o + 2], M[r, o + 3],
                                                                  M[r, o + 4], M[r, o + 5], M[r, o + 6],
                                                                  M[r, o + 7], M[r, o + 8], M[r, o + 9],
                                                                  M[r, o + 10], M[r, o + 11])
    return (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
            a00 * b02 + a01 * b12 + a02 * b22, a00 * b03 + a01 * b13 + a02 * b23 + a03,
            a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
            a10 * b02 + a11 * b12 + a12 * b22, a10 * b03 + a11 * b13 + a12 * b23 + a13,
            a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
            a20 * b02 + a21 * b12 + a22 * b22, a20 * b03 + a21 * b13 + a22 * b23 + a23)


def _motion(A, mot, r, v):
    """A @ M(v): a rotation about, or a translation along, the unit axis mot[r, 24:27]."""
    ax, ay, az = mot[r, 24], mot[r, 25], mot[r, 26]
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    if mot[r, 27] != 0.0:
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


def _frames_to(base, mot, cpl, qoff, qidx, q, F, st, f):
    """Frames 0..f of q into F (m + 1, 12), lazily: st[0] counts the frames already there this configuration."""
    i = st[0]
    if i > f:
        return
    n = cpl.shape[1]
    if i == 0:
        for k in range(12):
            F[0, k] = base[k]
        i = 1
    T = (F[i - 1, 0], F[i - 1, 1], F[i - 1, 2], F[i - 1, 3], F[i - 1, 4], F[i - 1, 5], F[i - 1, 6], F[i - 1, 7],
         F[i - 1, 8], F[i - 1, 9], F[i - 1, 10], F[i - 1, 11])
    while i <= f:
        r = i - 1
        j = qidx[r]
        if j >= 0:                            # a plain joint: cpl row r is the unit vector e_j
            v = qoff[r] + q[j]
        else:
            v = qoff[r]
            for j in range(n):
                v += cpl[r, j] * q[j]
        if mot[r, 28] == 0.0:
            T = _mul(T, mot, r, 0)
        T = _motion(T, mot, r, v)
        if mot[r, 29] == 0.0:
            T = _mul(T, mot, r, 12)
        for k in range(12):
            F[i, k] = T[k]
        i += 1
    st[0] = i


def _place(F, f, x, y, z, W, w):
    """W[w] = frame f of F applied to the point (x, y, z)."""
    W[w, 0] = F[f, 0] * x + F[f, 1] * y + F[f, 2] * z + F[f, 3]
    W[w, 1] = F[f, 4] * x + F[f, 5] * y + F[f, 6] * z + F[f, 7]
    W[w, 2] = F[f, 8] * x + F[f, 9] * y + F[f, 10] * z + F[f, 11]


def _odist(obs, k, x, y, z):
    """Distance from the point (x, y, z) to the solid obstacle row obs[k] (0 inside it)."""
    dx, dy, dz = x - obs[k, 1], y - obs[k, 2], z - obs[k, 3]
    lx = obs[k, 4] * dx + obs[k, 7] * dy + obs[k, 10] * dz        # R^T (p - t)
    ly = obs[k, 5] * dx + obs[k, 8] * dy + obs[k, 11] * dz
    lz = obs[k, 6] * dx + obs[k, 9] * dy + obs[k, 12] * dz
    kind = obs[k, 0]
    if kind == 0.0:
        return max(math.sqrt(lx * lx + ly * ly + lz * lz) - obs[k, 13], 0.0)
    if kind == 1.0:
        ex = max(abs(lx) - obs[k, 13], 0.0)
        ey = max(abs(ly) - obs[k, 14], 0.0)
        ez = max(abs(lz) - obs[k, 15], 0.0)
        return math.sqrt(ex * ex + ey * ey + ez * ez)
    er = math.sqrt(lx * lx + ly * ly)
    if kind == 2.0:
        er = max(er - obs[k, 13], 0.0)
        ez = max(abs(lz) - obs[k, 14], 0.0)
        return math.sqrt(er * er + ez * ez)
    ez = max(abs(lz) - obs[k, 14], 0.0)                   # capsule: distance to the segment, minus the radius
    return max(math.sqrt(er * er + ez * ez) - obs[k, 13], 0.0)


_odist_py = _odist   # stays plain Python after `load`


def obstacle_distance_py(ob, x, y, z):
    """Distance from the point (x, y, z) to the solid obstacle row `ob` (16,) (0 inside it); plain Python."""
    return _odist_py(np.asarray(ob, dtype=float).reshape(1, -1), 0, x, y, z)


def _near_box(box, k, x, y, z, r):
    """False when the sphere (x, y, z; r) misses obstacle k's world box ``box[k]`` (lo 3, hi 3, padded)."""
    ex = max(box[k, 0] - x, x - box[k, 3], 0.0)
    ey = max(box[k, 1] - y, y - box[k, 4], 0.0)
    ez = max(box[k, 2] - z, z - box[k, 5], 0.0)
    return ex * ex + ey * ey + ez * ez <= r * r


def _spheres(sph, lstart, lframe, F, W, done, l):
    """World centres of link l's spheres into W (its frame is there), once per configuration."""
    if done[l] == 1:
        f = lframe[l]
        for s in range(lstart[l], lstart[l + 1]):
            _place(F, f, sph[s, 0], sph[s, 1], sph[s, 2], W, s)
        done[l] = 2


def _obstacle_gap(sph, lstart, lframe, lbs, obs, box, F, W, WB, done, l, k, s):
    """-1.0 when a sphere of link l (bound placed) touches obstacle row k (world box, the link's bound, then
    its spheres), else a lower bound of their gap (the least distance minus radius) when that is below `s`,
    and `s` or more when it is not (``s = 0``: the hit test alone, as cheap)."""
    x, y, z, r = WB[l, 0], WB[l, 1], WB[l, 2], lbs[l, 3]
    if not _near_box(box, k, x, y, z, r + s):
        return s
    gb = _odist(obs, k, x, y, z) - r
    if gb > 0.0 and gb >= s:
        return s
    _spheres(sph, lstart, lframe, F, W, done, l)
    g = s
    for i in range(lstart[l], lstart[l + 1]):
        rs = sph[i, 3]
        if not _near_box(box, k, W[i, 0], W[i, 1], W[i, 2], rs + g):
            continue
        d = _odist(obs, k, W[i, 0], W[i, 1], W[i, 2])
        if d <= rs:
            return -1.0
        if d - rs < g:
            g = d - rs
    return max(g, gb)


def _spheres_gap(sph, lstart, lframe, lbs, F, W, WB, done, a, b, s):
    """-1.0 when a sphere of link a touches one of link b (both bounds placed; bounds first), else a lower
    bound of the least gap between their spheres when that is below `s`, and `s` or more when it is not."""
    dx, dy, dz = WB[a, 0] - WB[b, 0], WB[a, 1] - WB[b, 1], WB[a, 2] - WB[b, 2]
    d2 = dx * dx + dy * dy + dz * dz
    rr = lbs[a, 3] + lbs[b, 3]
    if d2 > (rr + s) * (rr + s):
        return s
    gb = math.sqrt(d2) - rr if s > 0.0 else -1.0
    if gb > 0.0 and gb >= s:
        return s
    _spheres(sph, lstart, lframe, F, W, done, a)
    _spheres(sph, lstart, lframe, F, W, done, b)
    g = s
    for i in range(lstart[a], lstart[a + 1]):
        dx, dy, dz = W[i, 0] - WB[b, 0], W[i, 1] - WB[b, 1], W[i, 2] - WB[b, 2]
        rr = sph[i, 3] + lbs[b, 3] + g
        if dx * dx + dy * dy + dz * dz > rr * rr:   # sphere i is farther than g from b's bounding sphere
            continue
        for j in range(lstart[b], lstart[b + 1]):
            dx, dy, dz = W[i, 0] - W[j, 0], W[i, 1] - W[j, 1], W[i, 2] - W[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            rr = sph[i, 3] + sph[j, 3]
            if d2 <= rr * rr:
                return -1.0
            if g > 0.0 and d2 < (rr + g) * (rr + g):
                g = math.sqrt(d2) - rr
    return max(g, gb)


def table_hit(trec, t, tval, q):
    """True when the distance table trec[t] cannot rule out contact at q (nearest node minus the bound)."""
    j1, j2 = int(trec[t, 0]), int(trec[t, 1])
    n1, n2 = int(trec[t, 4]), int(trec[t, 8])
    i1, d1 = 0, 0.0
    if n1 > 1:
        x = (q[j1] - trec[t, 2]) / trec[t, 3]
        i1 = min(max(int(math.floor(x + 0.5)), 0), n1 - 1)
        d1 = abs(q[j1] - (trec[t, 2] + i1 * trec[t, 3]))
    x = (q[j2] - trec[t, 6]) / trec[t, 7]
    i2 = min(max(int(math.floor(x + 0.5)), 0), n2 - 1) if n2 > 1 else 0
    d2 = abs(q[j2] - (trec[t, 6] + i2 * trec[t, 7]))
    return tval[int(trec[t, 11]) + i1 * n2 + i2] - trec[t, 5] * d1 - trec[t, 9] * d2 <= trec[t, 10]


def scan(model, q, F, W, WB, done, st, hits, lam, want):
    """-1.0 when q collides under the sphere model, else its certified radius (0.0 when ``want`` is 0).

    ``hits`` empty: stop at the first colliding pair (early exit). Otherwise ``hits`` (P + L * K,) gets
    1 for every colliding self pair (first P entries, in ``pairs`` order) and link-obstacle pair
    (``P + l * K + k``), and the scan runs to the end. Order: the pair that collided last in this
    buffer's previous configuration (``st[1]``: 0 none, 1 self pair ``st[2]``, 2 link-obstacle pair
    ``st[2]``), the distance tables (q only, no frames), link-obstacle pairs link by link (frames
    computed as far as the link needs), the other self pairs. The order changes the time, never the verdict.

    Certified radius (``want > 0``; ``lam`` (L, m + 1): ``lam[l, f] = sum_{r >= f} model[16][l, r] |dv_r|``
    for an edge direction dq, dv = cpl dq: a bound on how far link l's sphere centres and bound centre
    move per unit of the edge parameter t, relative to frame f): the largest rho <= want such that
    every sphere pair (link-obstacle and self pairs without a distance table) stays free for |t| < rho.
    A pair's gap g (centre distance minus radii; for a pair the broad phase skips, its bounding
    spheres' gap, a lower bound) can shrink by at most ``lam[l, 0] |t|`` (obstacle pairs: the distance
    to a fixed solid is 1-Lipschitz in the centre) or ``lam[b, lframe[a]] |t|`` (self pairs, b the link
    of the later frame: the motions before a's frame move both rigidly and keep their distance; 0 on
    one frame), so rho = min over pairs of g / speed keeps every sphere
    centre's path shorter than its gap; g is taken ``GAP_TOL`` smaller first (far above rounding). Pairs
    with a distance table are not covered (callers check them at every state). With ``want = 0``,
    ``lam`` is never read (any 2-D float array will do) and the scan costs what the hit test alone costs.
    """
    base, mot, cpl, qoff, sph, lstart, lframe, lbs, obs, pairs, lomask, ptab, trec, tval, box, qidx = model[:16]
    early = hits.shape[0] == 0
    L, K, P = lbs.shape[0], obs.shape[0], pairs.shape[0]
    st[0] = 0
    for l in range(L):
        done[l] = 0
    if early and st[1] != 0:  # the pair that collided last: inline too (a call with `model` copies ~130 words)
        r = st[2]
        if st[1] == 1 and ptab[r] >= 0:
            if table_hit(trec, ptab[r], tval, q):
                return -1.0
        else:
            a, b = (pairs[r, 0], pairs[r, 1]) if st[1] == 1 else (r // K, r // K)
            _frames_to(base, mot, cpl, qoff, qidx, q, F, st, max(lframe[a], lframe[b]))
            for l in (a, b):
                if done[l] == 0:
                    _place(F, lframe[l], lbs[l, 0], lbs[l, 1], lbs[l, 2], WB, l)
                    done[l] = 1
            if (_spheres_gap(sph, lstart, lframe, lbs, F, W, WB, done, a, b, 0.0) if st[1] == 1 else
                    _obstacle_gap(sph, lstart, lframe, lbs, obs, box, F, W, WB, done, a, r % K, 0.0)) < 0.0:
                return -1.0
    free = True
    for p in range(P):
        if ptab[p] >= 0 and table_hit(trec, ptab[p], tval, q):
            if early:
                st[1], st[2] = 1, p
                return -1.0
            hits[p] = 1
            free = False
    cur = want
    for l in range(L):       # the broad phase inline: a call passes every array as ~8 words
        if done[l] == 0:
            f = lframe[l]
            if st[0] <= f:
                _frames_to(base, mot, cpl, qoff, qidx, q, F, st, f)
            _place(F, f, lbs[l, 0], lbs[l, 1], lbs[l, 2], WB, l)
            done[l] = 1
        x, y, z = WB[l, 0], WB[l, 1], WB[l, 2]
        s = cur * lam[l, 0] if cur > 0.0 else 0.0         # how far link l may move within the radius so far
        rr = lbs[l, 3] + s
        for k in range(K):
            if lomask[l, k] == 0:
                continue
            ex = max(box[k, 0] - x, x - box[k, 3], 0.0)
            ey = max(box[k, 1] - y, y - box[k, 4], 0.0)
            ez = max(box[k, 2] - z, z - box[k, 5], 0.0)
            if ex * ex + ey * ey + ez * ez > rr * rr:
                continue
            g = _obstacle_gap(sph, lstart, lframe, lbs, obs, box, F, W, WB, done, l, k, s)
            if g < 0.0:
                if early:
                    st[1], st[2] = 2, l * K + k
                    return -1.0
                hits[P + l * K + k] = 1
                free = False
            elif g < s:
                g = max(g - GAP_TOL * (1.0 + lbs[l, 3]), 0.0)
                cur = g / lam[l, 0]
                s = g
                rr = lbs[l, 3] + s
    for p in range(P):        # every bound is placed by now
        if ptab[p] >= 0:
            continue
        a, b = pairs[p, 0], pairs[p, 1]
        v = 0.0
        if cur > 0.0:
            fa, fb = lframe[a], lframe[b]
            v = lam[b, fa] if fb > fa else lam[a, fb]
        s = cur * v
        dx, dy, dz = WB[a, 0] - WB[b, 0], WB[a, 1] - WB[b, 1], WB[a, 2] - WB[b, 2]
        rr = lbs[a, 3] + lbs[b, 3] + s
        if dx * dx + dy * dy + dz * dz > rr * rr:
            continue
        g = _spheres_gap(sph, lstart, lframe, lbs, F, W, WB, done, a, b, s)
        if g < 0.0:
            if early:
                st[1], st[2] = 1, p
                return -1.0
            hits[p] = 1
            free = False
        elif g < s:
            cur = max(g - GAP_TOL * (1.0 + lbs[a, 3] + lbs[b, 3]), 0.0) / v
    return cur if free else -1.0


GAP_TOL = 1e-9  # per model unit of the bounding radii: what a certified gap gives up for rounding (~1e-15 of it)


def _buffers(model):
    m, S, L = model[1].shape[0], model[4].shape[0], model[7].shape[0]
    return (np.empty((m + 1, 12)), np.empty((S, 3)), np.empty((L, 3)), np.zeros(L, dtype=np.uint8),
            np.zeros(3, dtype=np.int64))


def config_free(model, q):
    """True when configuration q (n,) is free under the sphere model (early exit)."""
    F, W, WB, done, st = _buffers(model)
    return scan(model, q, F, W, WB, done, st, np.zeros(0, dtype=np.uint8), model[16], 0.0) >= 0.0


END_WANT = 0.25  # the radius (edge fraction) asked of an edge's end states: the middles cover the rest, and a
# scan's cost grows with the radius asked (more pairs pass the broad phase): 1.0 cost 8 % more on MBM edges
QCAP = 64  # pending stretches of a certified edge check; beyond that a stretch is checked state by state


def _segment_free(model, q0, q1, step, ends, qs, F, W, WB, done, st, none, lam, iv):
    """The states q0 + (i / pieces) (q1 - q0), i = 0..pieces (pieces = ceil(|q1 - q0| / step)), all free
    under the sphere model (``ends`` 2; 1: i = 1..pieces, q0 known free; 0: i = 1..pieces-1): the same verdict
    as scanning each of them, found by certifying stretches (conservative advancement).

    ``lam`` (L, m + 1) <- per link and frame f the bound sum_{r >= f} model[16][l, r] |dv_r| (dv = cpl
    (q1 - q0); ``_model.link_speeds``) on how far link l's sphere centres move per unit of t relative to
    frame f, so a scanned state's certified radius rho (`scan`)
    proves every sphere pair free on the states within rho of it: a state that collides is never
    certified, hence it is scanned itself and found. The distance-table pairs are not covered by rho:
    every certified state is checked on them (``table_hit``, a few flops, no frames). Order: the ends
    (radius up to the whole edge), then the longest unresolved stretch's middle state (radius up to
    the stretch's ends), which splits it in at most two (bisection, early exit on the first hit).
    """
    n = q0.shape[0]
    cpl, qidx, lv, trec, tval = model[2], model[15], model[16], model[12], model[13]
    d = 0.0
    for j in range(n):
        e = q1[j] - q0[j]
        d += e * e
    d = math.sqrt(d)
    pieces = max(1, int(math.ceil(d / step))) if d > 0.0 else 1
    m = lv.shape[1]
    for l in range(lv.shape[0]):
        lam[l, m] = 0.0
    for r in range(m - 1, -1, -1):
        j = qidx[r]
        if j >= 0:
            dv = abs(q1[j] - q0[j])
        else:
            dv = 0.0
            for j in range(n):
                dv += cpl[r, j] * (q1[j] - q0[j])
            dv = abs(dv)
        for l in range(lv.shape[0]):
            lam[l, r] = lam[l, r + 1] + lv[l, r] * dv
    lo, hi = 1, pieces - 1
    if ends == 2:
        r = scan(model, q0, F, W, WB, done, st, none, lam, END_WANT)
        if r < 0.0:
            return False
        k = int(r * pieces)
        if not _tables_free(trec, tval, q0, q1, pieces, 1, min(k, pieces), qs):
            return False
        lo = k + 1
    if ends >= 1 and lo <= pieces:
        r = scan(model, q1, F, W, WB, done, st, none, lam, END_WANT)
        if r < 0.0:
            return False
        k = int(r * pieces)
        if not _tables_free(trec, tval, q0, q1, pieces, max(lo, pieces - k), pieces - 1, qs):
            return False
        hi = pieces - 1 - k
    cnt = 0
    if lo <= hi:
        iv[0, 0], iv[0, 1] = lo, hi
        cnt = 1
    while cnt > 0:
        c = 0
        for i in range(1, cnt):     # the longest stretch first: coarse to fine, as a bisection
            if iv[i, 1] - iv[i, 0] > iv[c, 1] - iv[c, 0]:
                c = i
        a, b = iv[c, 0], iv[c, 1]
        cnt -= 1
        iv[c, 0], iv[c, 1] = iv[cnt, 0], iv[cnt, 1]
        mid = (a + b) // 2
        t = mid / pieces
        for j in range(n):
            qs[j] = q0[j] + t * (q1[j] - q0[j])
        far = max(mid - a, b - mid)
        want = far / pieces
        r = scan(model, qs, F, W, WB, done, st, none, lam, want)
        if r < 0.0:
            return False
        k = far if r >= want else int(r * pieces)    # offsets k with k / pieces <= r are certified
        ca, cb = max(a, mid - k), min(b, mid + k)
        if k > 0 and not (_tables_free(trec, tval, q0, q1, pieces, ca, mid - 1, qs) and
                          _tables_free(trec, tval, q0, q1, pieces, mid + 1, cb, qs)):
            return False
        for x, y in ((a, ca - 1), (cb + 1, b)):
            if x > y:
                continue
            if cnt < iv.shape[0]:
                iv[cnt, 0], iv[cnt, 1] = x, y
                cnt += 1
                continue
            for i in range(x, y + 1):     # no room left: this stretch state by state
                t = i / pieces
                for j in range(n):
                    qs[j] = q0[j] + t * (q1[j] - q0[j])
                if scan(model, qs, F, W, WB, done, st, none, lam, 0.0) < 0.0:
                    return False
    return True


def _tables_free(trec, tval, q0, q1, pieces, a, b, qs):
    """No distance table flags the states a..b (indices, as in `_segment_free`) of q0 -> q1."""
    if trec.shape[0] == 0:
        return True
    n = q0.shape[0]
    for i in range(a, b + 1):
        t = i / pieces
        for j in range(n):
            qs[j] = q0[j] + t * (q1[j] - q0[j])
        for r in range(trec.shape[0]):
            if table_hit(trec, r, tval, qs):
                return False
    return True


def motion_free(model, q0, q1, step):
    """True when the straight joint-space segment q0 -> q1 is free at every checked state (see module doc)."""
    F, W, WB, done, st = _buffers(model)
    return _segment_free(model, q0, q1, step, 2, np.empty(q0.shape[0]), F, W, WB, done, st,
                         np.zeros(0, dtype=np.uint8), np.empty((model[7].shape[0], model[1].shape[0] + 1)),
                         np.empty((QCAP, 2), dtype=np.int64))


def scratch(model):
    """One checking thread's buffers for `config_free_ws` / `motion_free_ws`: allocate once per kernel call.

    ``config_free`` / ``motion_free`` allocate them on every call (five arrays) and forget which pair
    collided last; a caller checking many states (the planner's search) keeps one and passes it on.
    """
    F, W, WB, done, st = _buffers(model)
    return (F, W, WB, done, st, np.zeros(0, dtype=np.uint8), np.empty(model[2].shape[1]),
            np.empty((model[7].shape[0], model[1].shape[0] + 1)), np.empty((QCAP, 2), dtype=np.int64))


def config_free_ws(model, ws, q):
    """`config_free` on the buffers `ws` of `scratch` (same verdict)."""
    return scan(model, q, ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], model[16], 0.0) >= 0.0


def motion_free_ws(model, ws, q0, q1, step):
    """`motion_free` on the buffers `ws` of `scratch` (same verdict; uses ``ws[6:]``)."""
    return _segment_free(model, q0, q1, step, 2, ws[6], ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[7], ws[8])


def interior_free_ws(model, ws, q0, q1, step):
    """`motion_free_ws` without its two ends (the caller knows them free): the states strictly between."""
    return _segment_free(model, q0, q1, step, 0, ws[6], ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[7],
                         ws[8])


def onward_free_ws(model, ws, q0, q1, step):
    """`motion_free_ws` without q0 (the caller knows it free: OMPL's motion validators assume it): q1 and the
    states between."""
    return _segment_free(model, q0, q1, step, 1, ws[6], ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[7], ws[8])


def free_batch(model, Q, out):
    """out[i] = config_free(model, Q[i]) for Q (N, n); buffers allocated once."""
    F, W, WB, done, st = _buffers(model)
    none = np.zeros(0, dtype=np.uint8)
    for i in range(Q.shape[0]):
        out[i] = scan(model, Q[i], F, W, WB, done, st, none, model[16], 0.0) >= 0.0


def clearance_batch(model, Q, LAM, want, out):
    """out[i] = `scan`'s certified radius of Q[i] (-1.0: it collides) for the link speeds LAM[i] (L, m + 1),
    up to `want` (the tests' handle on the bound)."""
    F, W, WB, done, st = _buffers(model)
    none = np.zeros(0, dtype=np.uint8)
    for i in range(Q.shape[0]):
        out[i] = scan(model, Q[i], F, W, WB, done, st, none, LAM[i], want)


def motion_batch(model, Q0, Q1, step, out):
    """out[i] = motion_free(model, Q0[i], Q1[i], step)."""
    F, W, WB, done, st = _buffers(model)
    none = np.zeros(0, dtype=np.uint8)
    qs = np.empty(Q0.shape[1])
    lam = np.empty((model[7].shape[0], model[1].shape[0] + 1))
    iv = np.empty((QCAP, 2), dtype=np.int64)
    for i in range(Q0.shape[0]):
        out[i] = _segment_free(model, Q0[i], Q1[i], step, 2, qs, F, W, WB, done, st, none, lam, iv)


def hits_one(model, q, hits):
    """hits (P + L * K,) <- 1 for every pair the spheres flag at q (zeroed first); True when free."""
    F, W, WB, done, st = _buffers(model)
    for i in range(hits.shape[0]):
        hits[i] = 0
    return scan(model, q, F, W, WB, done, st, hits, model[16], 0.0) >= 0.0


def hits_rows(model, Q, H):
    """H (N, P + L * K) uint8 <- the pairs the spheres flag at each row of Q (zeroed first)."""
    F, W, WB, done, st = _buffers(model)
    for i in range(Q.shape[0]):
        for j in range(H.shape[1]):
            H[i, j] = 0
        scan(model, Q[i], F, W, WB, done, st, H[i], model[16], 0.0)


def hits_batch(model, Q, counts):
    """counts (P + L * K,) int64 += per pair the number of rows of Q whose spheres collide on it."""
    F, W, WB, done, st = _buffers(model)
    hits = np.zeros(counts.shape[0], dtype=np.uint8)
    for i in range(Q.shape[0]):
        for j in range(hits.shape[0]):
            hits[j] = 0
        scan(model, Q[i], F, W, WB, done, st, hits, model[16], 0.0)
        for j in range(hits.shape[0]):
            counts[j] += hits[j]


_ENTRY = ("free_batch", "motion_batch", "hits_one", "hits_rows", "hits_batch", "config_free", "motion_free",
          "clearance_batch")
_BARE = ("_mul", "_motion", "_frames_to", "_odist", "_place", "_near_box", "_spheres", "_obstacle_gap",
         "_spheres_gap", "table_hit", "scan", "_tables_free", "_segment_free", "config_free_ws", "motion_free_ws",
         "interior_free_ws", "onward_free_ws")
