"""Numba kernel of robot.ik's 7-joint sweep (`_sweep.py`): the closed form's branches pruned by the joint limits.

Enumerating all eight candidates of kernel 3 at every value of the fixed joint and then dropping
those outside the limits (what this sweep's first kernel did, 4-5 us per value on the Panda) throws
most of the work away: in the sweep most values have no in-limit candidate at all.
`sweep` walks the same candidates as a tree of the core's two-way choices (elbow root, then the
two shoulder roots, then the two wrist roots, then the last joint; the subproblem calls of
`_pieper_core`, in its order, on the arrangement `_free_core` makes) and leaves a branch as soon
as a joint it fixes is outside its limits, so a value without an in-limit candidate usually
costs the elbow's subproblem only. Only in-limit candidates that could beat the best one so
far are FK-checked. The answer is the enumeration's: the first value (in its order) with a
usable candidate, and of its candidates the one nearest to the start (ties to the lower slot).
Targets without any usable candidate then get the enumeration's seed (the candidate of least
limit violation over all values, clipped) from a second pass without pruning.

The subproblems and the other helpers are `_analytic_kernels`' functions (imported as plain
Python, so the kernel also runs uncompiled), rebound by `load()` to their compiled dispatchers
before it compiles `sweep`; Numba keys the cache on this file only, so `_analytic_kernels.py`'s
content hash joins the cache stamp (`jit_into(depends=...)`). The per-candidate steps are small
helpers of this file (`_joint`, `_distance`, `_fk_error`, ...): written inline, the one function
took about 2 s longer to compile than the enumerating kernel; split so, about the same.

Packed sweep values ``H`` (float64, per robot limits, `_sweep._sweep_values`): ``H[0]`` = K,
``H[1]`` = KF, ``H[2:2 + K]`` the coarse values (sorted), ``H[2 + K:2 + 2 K]`` their levels,
``H[2 + 2 K:2 + 2 K + KF]`` the fine values (sorted). The joint limits and revolute flags are
kernel 3's own (G[83:97], G[97:104]).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["load"]

from ._analytic_kernels import (_add, _arrange, _closest, _compose, _dot, _inv12, _motion, _motion_cs, _mv,
                                _no_pick, _pk1cs, _pk2cs, _pk3cs, _pose_error, _pt, _rotcs, _sub, _target_m,
                                _turned, _unit_perp, _v, _wrap1)

_state: dict = {"kernels": None}
# the `_analytic_kernels` functions `sweep` calls: imported above as plain Python, rebound by `load()` to their
# compiled dispatchers (which Numba then links into this module's kernel)
_BOUND = ("_add", "_arrange", "_closest", "_compose", "_dot", "_inv12", "_motion", "_motion_cs", "_mv", "_no_pick",
          "_pk1cs", "_pk2cs", "_pk3cs", "_pose_error", "_pt", "_rotcs", "_sub", "_target_m", "_turned", "_unit_perp",
          "_v", "_wrap1")
_INTERNAL = ("_joint", "_distance", "_fk_error", "_violation")


def _joint(G, V, C, Sn, q, i, v, c, s, sg):
    """Joint i of a candidate from the core's angle v (cosine c, sine s; sg = -1: the inverse chain's, negated):
    V, C, Sn as `_free_slot` fills them, q[i] wrapped as `_finish_n` wraps it; whether q[i] is outside the
    joint's limits (NaN counts as outside)."""
    V[i], C[i], Sn[i] = sg * v, c, sg * s
    lo, hi = G[83 + 2 * i], G[84 + 2 * i]
    q[i] = x = _wrap1(V[i] - G[76 + i], lo, hi, G[97 + i] == 1.0)
    return not (lo <= x <= hi)


def _distance(G, n, q, S, st, limits, qt):
    """Distance (largest joint difference) of candidate q to start S[st]: qt gets q with each revolute joint turned
    by whole turns toward the start where that stays inside the limits (or always, without limits)."""
    d = 0.0
    for i in range(n):
        x = _turned(q[i], S[st, i], G[83 + 2 * i], G[84 + 2 * i], G[97 + i] == 1.0, limits)
        qt[i] = x
        d = max(d, abs(x - S[st, i]))
    return d


def _fk_error(G, n, C, Sn, T):
    """`_finish_n`'s FK re-check of the candidate with joint cosines C and sines Sn: (position error, rotation)."""
    A = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    for i in range(n):
        A = _compose(A, _motion_cs(_v(G, 10 + 3 * i), _v(G, 31 + 3 * i), C[i], Sn[i]))
    A = _compose(A, (G[64], G[65], G[66], G[67], G[68], G[69], G[70], G[71], G[72], G[73], G[74], G[75]))
    return _pose_error(A, T)


def _violation(G, n, q):
    """Limit violation of candidate q (the seed's measure)."""
    v = 0.0
    for i in range(n):
        v += max(G[83 + 2 * i] - q[i], 0.0) + max(q[i] - G[84 + 2 * i], 0.0)
    return v


def sweep(G, H, T, S, limits, tol_pos, tol_rot, out, seed):
    """Per target T[t] (N, 4, 4) the usable solution nearest to its start S[t] (or S[0]) with the fixed joint
    at the start's value, else at the sweep's values (coarse by level, nearest to the start's value first
    within a level; then the fine values nearest first), the first value with one. out (N, n + 5) in
    IKResult's layout; seed (N, n): for targets without a usable solution the candidate of least limit
    violation, clipped into the limits (NaN if there was none). Returns the number of targets without
    success, or -1 - t for a target T[t] that is not a rigid transform."""
    N, n, j, K, KF = T.shape[0], int(G[1]), int(G[3]), int(H[0]), int(H[1])
    side, inv, scale = G[4], G[5] == 1.0, G[2]
    sg = -1.0 if inv else 1.0
    nlev = 0
    for i in range(K):
        nlev = max(nlev, int(H[2 + K + i]) + 1)
    off = G[76 + j]
    moving = False               # does the fixed joint move any of the other axes? (no: one arrangement)
    for i in range(n):
        if i != j and ((side == 0.0 and i > j) or (side == 1.0 and i < j)):
            moving = True
    P, W, R, D, idx = np.empty(12), np.empty((6, 3)), np.empty((6, 3)), np.empty(6), np.empty(6, dtype=np.int64)
    V, C, Sn, q, qt = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    ready = False
    missing = 0
    for t in range(N):
        st = t if S.shape[0] > 1 else 0
        f0 = S[st, j]
        Tt = T[t]
        P, bad = _target_m(G[52:64], Tt, P)
        if bad:
            return -1 - t
        best, kb = math.inf, -1
        worst, wv, kw, nv = math.inf, -1, -1, 0     # the seed's violation, value number, slot; values so far
        for i in range(n):
            seed[t, i] = math.nan
        for pas in range(2):     # pass 0: pruned by the limits; pass 1 (nothing usable, limits): the seed
            prune = limits and pas == 0
            if pas == 1 and (kb >= 0 or not limits):
                break
            for lev in range(-1, nlev + 1):   # level -1: the start's own value; level nlev: the fine values
                g0, Kg = (2 + 2 * K, KF) if lev == nlev else (2, K)
                start = 0
                while start < Kg and H[g0 + start] < f0:
                    start += 1
                lo, hi = start - 1, start
                while True:
                    if lev == -1:
                        f = f0
                    elif hi >= Kg and lo < 0:
                        break
                    elif hi >= Kg or (lo >= 0 and f0 - H[g0 + lo] <= H[g0 + hi] - f0):
                        lo -= 1
                        if lev < nlev and int(H[2 + K + lo + 1]) != lev:
                            continue
                        f = H[g0 + lo + 1]
                    else:
                        hi += 1
                        if lev < nlev and int(H[2 + K + hi - 1]) != lev:
                            continue
                        f = H[g0 + hi - 1]
                    fval = f + off
                    nv += 1
                    out_j = _joint(G, V, C, Sn, q, j, fval, math.cos(fval), math.sin(fval), 1.0)
                    if out_j and prune:
                        if lev == -1:
                            break
                        continue
                    # `_free_core`'s arrangement of the six other joints and its target Pt
                    Pt = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11])
                    E = _motion(_v(G, 10 + 3 * j), _v(G, 31 + 3 * j), fval, False)
                    if side == 0.0:
                        Pt = _compose(Pt, _inv12(E))
                    else:
                        E = _inv12(E)
                        Pt = _compose(E, Pt)
                    if moving or not ready:
                        _arrange(G, n, j, side, inv, E, W, R, D, idx)
                        ready = True
                    if inv:
                        Pt = _inv12(Pt)
                    w1, w2, w3 = (W[0, 0], W[0, 1], W[0, 2]), (W[1, 0], W[1, 1], W[1, 2]), (W[2, 0], W[2, 1], W[2, 2])
                    w4, w5, w6 = (W[3, 0], W[3, 1], W[3, 2]), (W[4, 0], W[4, 1], W[4, 2]), (W[5, 0], W[5, 1], W[5, 2])
                    s = _closest(w1, (R[0, 0], R[0, 1], R[0, 2]), w2, (R[1, 0], R[1, 1], R[1, 2]))
                    c = _closest(w4, (R[3, 0], R[3, 1], R[3, 2]), w5, (R[4, 0], R[4, 1], R[4, 2]))
                    r3, x6 = (R[2, 0], R[2, 1], R[2, 2]), _unit_perp(w6)
                    # `_pieper_core` (all revolute), pruned: each joint wrapped and checked as `_finish_n` does
                    pw = _pt(Pt, c)
                    D2 = _dot(_sub(pw, s), _sub(pw, s))
                    a, b = _mv(Pt, w6), _mv(Pt, x6)
                    h = _dot(w3, _sub(c, s))
                    v3a, c3a, s3a, v3b, c3b, s3b, _ = _pk3cs(w3, _sub(c, r3), _sub(s, r3), D2 - h * h)
                    for e in range(2):
                        v3, c3, s3 = (v3a, c3a, s3a) if e == 0 else (v3b, c3b, s3b)
                        if math.isnan(v3):
                            continue     # no candidate below (an unreachable root)
                        out3 = _joint(G, V, C, Sn, q, idx[2], v3, c3, s3, sg)
                        if out3 and prune:
                            continue
                        Y = _add(r3, _rotcs(w3, c3, s3, _sub(c, r3)))
                        for gg in range(2):
                            th1, c1, s1, th2, c2, s2, _ = _pk2cs(w1, w2, _sub(Y, s), _sub(pw, s), D[0], D[1],
                                                                 1.0 if gg == 0 else -1.0)
                            if math.isnan(th1) or math.isnan(th2):
                                continue
                            out12 = _joint(G, V, C, Sn, q, idx[0], th1, c1, s1, sg) | \
                                _joint(G, V, C, Sn, q, idx[1], th2, c2, s2, sg)
                            if out12 and prune:
                                continue
                            aw = _rotcs(w2, c2, -s2, _rotcs(w1, c1, -s1, a))
                            bw = _rotcs(w2, c2, -s2, _rotcs(w1, c1, -s1, b))
                            aw, bw = _rotcs(w3, c3, -s3, aw), _rotcs(w3, c3, -s3, bw)
                            for ff in range(2):
                                th4, c4, s4, th5, c5, s5, _ = _pk2cs(w4, w5, w6, aw, D[3], D[4],
                                                                     1.0 if ff == 0 else -1.0)
                                if math.isnan(th4) or math.isnan(th5):
                                    continue
                                out45 = _joint(G, V, C, Sn, q, idx[3], th4, c4, s4, sg) | \
                                    _joint(G, V, C, Sn, q, idx[4], th5, c5, s5, sg)
                                if out45 and prune:
                                    continue
                                y = _rotcs(w5, c5, -s5, _rotcs(w4, c4, -s4, bw))
                                th6, c6, s6, _ = _pk1cs(w6, x6, y, D[5])
                                if math.isnan(th6):
                                    continue
                                out6 = _joint(G, V, C, Sn, q, idx[5], th6, c6, s6, sg)
                                k = int(G[6 + 2 * e + gg]) * 2 + ff
                                if limits and (out_j or out3 or out12 or out45 or out6):
                                    if pas == 1:   # the seed: least limit violation (a tie: the first value,
                                        v = _violation(G, n, q)     # its lowest slot)
                                        if v < worst or (v == worst and wv == nv and k < kw):
                                            worst, wv, kw = v, nv, k
                                            for i in range(n):
                                                seed[t, i] = min(max(q[i], G[83 + 2 * i]), G[84 + 2 * i])
                                    continue
                                if pas == 1:
                                    continue       # (pass 1 runs only where no candidate was usable)
                                d = _distance(G, n, q, S, st, limits, qt)
                                if not (d < best or (d == best and k < kb)):
                                    continue       # cannot be the pick: no FK check
                                pos, rot = _fk_error(G, n, C, Sn, Tt)
                                if max(pos / scale, rot) <= 1e-9:
                                    best, kb = d, k
                                    for i in range(n):
                                        out[t, i] = qt[i]
                                    out[t, n + 3], out[t, n + 4] = pos, rot
                    if kb >= 0 or lev == -1:
                        break            # found (this value is the answer), or the start's value done
                if kb >= 0:
                    break
        out[t, n], out[t, n + 1] = 0.0, 0.0
        if kb < 0:
            _no_pick(out, t, n)
            missing += 1
            continue
        for i in range(n):
            seed[t, i] = math.nan
        ok = out[t, n + 3] <= tol_pos and out[t, n + 4] <= tol_rot
        out[t, n + 2] = 1.0 if ok else 0.0
        if not ok:
            missing += 1
    return missing


def load():
    """{"sweep": the compiled kernel} (cached on disk), or None without Numba."""
    if _state["kernels"] is not None:
        return _state["kernels"] or None
    from ..robot._jit import jit_into
    from . import _analytic_kernels as ak

    if ak.load() is None:            # (no Numba: `ak` remembers that itself)
        return None
    g = globals()
    for name in _BOUND:
        g[name] = vars(ak)[name]
    if not jit_into(g, plain=("sweep",), internal=_INTERNAL, depends=(ak.__file__,), error_model="numpy",
                    fastmath={"contract"}):
        _state["kernels"] = False
        return None
    _state["kernels"] = {"sweep": g["sweep"]}
    return _state["kernels"]
