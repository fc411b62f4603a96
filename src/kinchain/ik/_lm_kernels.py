"""Numba kernels of the numerical IK solver (damped least squares / LM) on a packed `Chain`.

Nothing here imports numba at module level. The functions are plain Python
until `kernels()` imports numba, loads the Jacobian kernels
(``kinchain/robot/_jac_kernels.py``: the chain packing ``P``, ``fk_jac``,
``jac_columns``, ``to_tool``) and
replaces each function here by its ``numba.njit(cache=True, nogil=True)``
dispatcher; it returns this module, or None when numba is missing (``numerical.py``
then uses its NumPy path). Numba's disk cache keys a kernel on its own file
only, and ``solve_many`` links the Jacobian kernels' machine code into its own:
so the loader passes ``depends=`` (that file) to ``jit_into``, which folds a hash
of it into the cache stamp of every kernel here. Editing either file recompiles
these kernels on the next run; nothing runs against a stale copy.

Kernels: ``solve_many(P, S, T, Q0, base, k0, Out, path)`` (per target one LM solve with
restarts, then the check of the returned q by a fresh FK with every product done and no
shortcut, ``fk_jac(..., fast=False)``, so the check shares none of the fast paths the solver
ran on; its callees `fk_jac`, `jac_columns`, `to_tool`, `pose_error`, `damped_step`,
`first_bad_target` are leaves, each called at one site: the compile-time rules of
docs/architecture.md), called through the plain-Python
``ik_batch(P, S, T, Q0, base, k0, Out)`` (run on row blocks in threads by
``numerical.py``, ``k0`` = the block's first index, so the seeds do not depend on
the split) / ``ik_path`` (sequential, warm started); these two return the index
of the first non-rigid target or -1. ``S`` packs the solver settings (see
`solve_many`), built by ``numerical.settings``.
"""

from __future__ import annotations

import sys

import numpy as np

from ..robot import _jac_kernels as _jk

__all__ = ["kernels"]

HEAD, REC, TOOL = _jk.HEAD, _jk.REC, _jk.TOOL
MU0 = 0.1  # LM multiplier start and floor (lambda = mu (E + w_n)); 0.1 beat 1 and 0.01 on the zoo
SEEDS = 12  # random draws per restart, the one with the smallest task error starts the attempt
NEAR_E, NEAR_FAC, NEAR_ITER = 1e-8, 0.9, 4  # an attempt this close (E) only stalls when E fell < 10% in a
# window and may run NEAR_ITER * max_iter iterations: slow
# (linear) convergence next to a singularity is kept going instead of restarted
_STATE: dict = {}
# compiled from robot/_jac_kernels.py, called here by global name
_FROM_JAC = ('fk_jac', 'jac_columns', 'to_tool')
fk_jac, jac_columns, to_tool = _jk.fk_jac, _jk.jac_columns, _jk.to_tool  # kernels() binds the compiled ones


def kernels():
    """This module with its functions compiled (numba dispatchers), or None without numba.

    The functions below are plain Python until then; compiling replaces each in the module
    namespace by its ``numba.njit(cache=True)`` dispatcher, so kernels calling each other by
    global name call compiled code, and the machine code is cached on disk.
    """
    if "k" not in _STATE:
        jk = _jk.kernels()
        ok = jk is not None
        if ok:
            from ..robot._jit import announce_compile, jit_into

            g = globals()
            for name in _FROM_JAC:
                g[name] = getattr(jk, name)
            # error_model="numpy": a division by zero gives inf/NaN (which the FK check then rejects) instead of
            # raising, so no exception-raising branch per division is compiled: ~1.2 s CPU less on a cold cache
            jit_into(g, plain=_ENTRY, internal=_INTERNAL, depends=(_jk.__file__,), error_model="numpy")
            announce_compile("IK", g["solve_many"], "5-10 s")
        _STATE["k"] = sys.modules[__name__] if ok else None
    return _STATE["k"]


# no inline="always" and no parallel=True twins: both multiplied the compile time (see robot/_jit.py)
_ENTRY = ('solve_many',)   # called from Python
_INTERNAL = ('damped_step', 'pose_error', 'first_bad_target')


def pose_error(Tt, c, e):
    """e[:3] = p_t - p, e[3:] = log(R_t R^T) (base frame), robust near pi; returns angle."""
    e[0], e[1], e[2] = Tt[0, 3] - c[3], Tt[1, 3] - c[7], Tt[2, 3] - c[11]
    # R = R_t R^T; every entry read once (each indexing is code for Numba to type and lower)
    t00, t01, t02, t10, t11, t12 = Tt[0, 0], Tt[0, 1], Tt[0, 2], Tt[1, 0], Tt[1, 1], Tt[1, 2]
    t20, t21, t22 = Tt[2, 0], Tt[2, 1], Tt[2, 2]
    c0, c1, c2, c4, c5, c6, c8, c9, c10 = c[0], c[1], c[2], c[4], c[5], c[6], c[8], c[9], c[10]
    r01 = t00 * c4 + t01 * c5 + t02 * c6
    r02 = t00 * c8 + t01 * c9 + t02 * c10
    r10 = t10 * c0 + t11 * c1 + t12 * c2
    r12 = t10 * c8 + t11 * c9 + t12 * c10
    r20 = t20 * c0 + t21 * c1 + t22 * c2
    r21 = t20 * c4 + t21 * c5 + t22 * c6
    r00 = t00 * c0 + t01 * c1 + t02 * c2
    r11 = t10 * c4 + t11 * c5 + t12 * c6
    r22 = t20 * c8 + t21 * c9 + t22 * c10
    lx, ly, lz = r21 - r12, r02 - r20, r10 - r01
    tr = r00 + r11 + r22
    s = np.sqrt(lx * lx + ly * ly + lz * lz)
    theta = np.arctan2(s, tr - 1.0)
    if tr > -0.9:
        k = theta / s if s > 1e-300 else 0.5
        e[3], e[4], e[5] = k * lx, k * ly, k * lz
        return theta
    # near pi: the axis from the largest diagonal entry of the symmetric part, sign from l
    cth = np.cos(theta)
    d = 1.0 - cth
    if r00 >= r11 and r00 >= r22:
        ux = np.sqrt(max(0.0, (r00 - cth) / d))
        uy, uz = (r01 + r10) / (2.0 * ux * d), (r02 + r20) / (2.0 * ux * d)
    elif r11 >= r22:
        uy = np.sqrt(max(0.0, (r11 - cth) / d))
        ux, uz = (r01 + r10) / (2.0 * uy * d), (r12 + r21) / (2.0 * uy * d)
    else:
        uz = np.sqrt(max(0.0, (r22 - cth) / d))
        ux, uy = (r02 + r20) / (2.0 * uz * d), (r12 + r21) / (2.0 * uz * d)
    sign = -theta if ux * lx + uy * ly + uz * lz < 0.0 else theta
    e[3], e[4], e[5] = sign * ux, sign * uy, sign * uz
    return theta


def damped_step(J, Wl, e, lam, fr, A, g, x):
    """The LM step x = (F J^T W J F + lam I)^-1 F J^T W e with F = diag(fr) (fr[a] = 0 holds joint a still).

    The normal equations into A, g, then Cholesky in place (A overwritten); False if A is not
    positive definite. One compiled helper, not two: each is one more function to compile cold.
    """
    n = J.shape[1]
    for a in range(n):
        s = 0.0
        for k in range(6):
            s += J[k, a] * Wl[k] * e[k]
        g[a] = s * fr[a]
        for b in range(a + 1):
            s = 0.0
            for k in range(6):
                s += J[k, a] * Wl[k] * J[k, b]
            s *= fr[a] * fr[b]
            A[a, b] = s
            A[b, a] = s
        A[a, a] += lam
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = g[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


def solve_many(P, S, Ts, Q0, base, k0, Out, path):
    """Each target Ts[t]: LM from its start, then in-limit random restarts; verify the returned q.

    Starts Q0 (1 or N, n); target t gets the seed of global index k0 + t. With ``path`` the
    targets are solved in order, each started from the last successful q (Q0[0] first).
    Returns -1, the index of the first non-rigid target, or -2 - r for a non-finite row r of Q0
    (not checked with ``path``). One kernel for batches and paths, with the per-target loop
    inside: each level of compiled calls re-optimizes and re-emits its whole call tree, so a
    separate solver function under ``ik_batch`` and ``ik_path`` compiled that tree three times.

    S = [lo, hi, slo, shi, wrap (n each), W (6), Wl (6), tolp, tolr, vtolp, vtolr, max_iter,
    restarts, wn, stall window, stall factor, task in the tool frame (0/1)];
    Out[t] <- [q (n), iterations, restarts_used, success, pos_error, rot_error].
    With ``tool`` the task (error, Jacobian rows, mask) is expressed in the tool frame.

    Per target one loop over the points it evaluates, with one call site of each callee: a
    random draw of a restart (`mode` 0), the start of an attempt (1), an LM trial step (2) and
    the check of the returned q by a no-shortcut FK (3) all go through the same pose / error / Jacobian
    code, then each mode does its own bookkeeping. (Every call site of a linked callee is one
    more copy for LLVM to optimise: the attempts written out with three FK call sites and four of
    the error compiled about a second longer.)
    """
    bad = first_bad_target(Ts)
    if bad >= 0:
        return bad
    n = Q0.shape[1]
    if not path:
        for k in range(Q0.shape[0]):
            for a in range(n):
                if not np.isfinite(Q0[k, a]):
                    return -2 - k
    m = int(P[0])
    lo, hi, slo, shi, wrap = S[0:n], S[n:2 * n], S[2 * n:3 * n], S[3 * n:4 * n], S[4 * n:5 * n]
    W, Wl = S[5 * n:5 * n + 6], S[5 * n + 6:5 * n + 12]
    o = 5 * n + 12
    tolp, tolr, vtolp, vtolr = S[o], S[o + 1], S[o + 2], S[o + 3]
    max_iter, restarts, wn = int(S[o + 4]), int(S[o + 5]), S[o + 6]
    win, fac, tool = int(S[o + 7]), S[o + 8], S[o + 9] != 0.0
    # the current point (q, e, J) and the evaluated one (qn, en, Jn, with pose cn) swap on acceptance
    q, qn, qbest = np.empty(n), np.empty(n), np.empty(n)
    dq, g, fr = np.empty(n), np.empty(n), np.empty(n)
    cn, e, en = np.empty(12), np.empty(6), np.empty(6)
    Zn, On = np.empty(3 * m), np.empty(3 * m)
    J, Jn, A = np.empty((6, n)), np.empty((6, n)), np.empty((n, n))
    qs = np.empty(n)  # the start shared by every target: Q0[0] (a path: the last successful q)
    for a in range(n if Q0.shape[0] > 0 else 0):
        qs[a] = Q0[0, a]
    one = path or Q0.shape[0] == 1
    for t in range(Ts.shape[0]):
        Tt, out = Ts[t], Out[t]
        state = np.uint64(base) + np.uint64(k0 + t) * np.uint64(0x9E3779B97F4A7C15)   # splitmix64's state
        for a in range(n):
            qn[a] = min(max(qs[a] if one else Q0[t, a], lo[a]), hi[a])
        total, used, Ebest, ok = 0, 0, np.inf, False
        attempt, mode, draws, Eseed = 0, 1, 0, np.inf
        E, E_ref, mu, it, theta, perr, ep, er = np.inf, np.inf, MU0, 0, 0.0, 0.0, np.inf, np.inf
        while True:
            if mode == 0:      # a restart's random in-limit draw: splitmix64, uniform in [0, 1) from 53 bits
                for a in range(n):
                    state += np.uint64(0x9E3779B97F4A7C15)
                    z = (state ^ (state >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
                    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
                    z = z ^ (z >> np.uint64(31))
                    qn[a] = slo[a] + (shi[a] - slo[a]) * (float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0))
            # the one evaluation: pose cn at qn, error en (tool frame with `tool`), Ec = en^T W en
            fk_jac(P, qn, cn, Zn, On, mode != 3)   # the check (3): every product done, no shortcut
            theta = pose_error(Tt, cn, en)
            if mode == 3:
                perr = np.sqrt(en[0] * en[0] + en[1] * en[1] + en[2] * en[2])
            if tool:             # both blocks of the error into the tool frame: R^T e
                for b in range(0, 6, 3):
                    ex, ey, ez = en[b], en[b + 1], en[b + 2]
                    en[b] = cn[0] * ex + cn[4] * ey + cn[8] * ez
                    en[b + 1] = cn[1] * ex + cn[5] * ey + cn[9] * ez
                    en[b + 2] = cn[2] * ex + cn[6] * ey + cn[10] * ez
            # the masked position / rotation errors (what the tolerances test) and Ec
            Ec, sp, sr = 0.0, 0.0, 0.0
            for k in range(6):
                Ec += Wl[k] * en[k] * en[k]
            for k in range(3):
                if W[k] > 0.0:
                    sp += en[k] * en[k]
                if W[k + 3] > 0.0:
                    sr += en[k + 3] * en[k + 3]
            epn, ern = np.sqrt(sp), np.sqrt(sr)
            if mode == 3:
                break
            if mode == 0:
                # restart: the best of SEEDS draws by the (cheap, FK-only) task error starts the attempt
                if Ec < Eseed:
                    Eseed = Ec
                    q, qn = qn, q
                draws += 1
                if draws < SEEDS:
                    continue
                q, qn = qn, q
                mode = 1
                continue
            jac_columns(P, cn, Zn, On, Jn)
            if tool:
                to_tool(cn, Jn)
            En = 0.5 * Ec
            go = True            # False: this attempt is over (mu exploded or it stalled)
            if mode == 1:        # an attempt starts at qn; E = e^T W e / 2
                q, qn, e, en, J, Jn = qn, q, en, e, Jn, J
                E, ep, er, mu, E_ref, it = En, epn, ern, MU0, En, 0
            else:                # the trial step: accepted only if it lowers E
                if En < E:
                    q, qn, e, en, J, Jn = qn, q, en, e, Jn, J
                    E, ep, er = En, epn, ern
                    mu = max(mu * 0.3, MU0)
                else:
                    mu *= 10.0
                    go = not mu > 1e10
                if go and it % win == 0:  # stalled (local minimum or blocked by a limit): give up this start
                    go = not E > (NEAR_FAC if E < NEAR_E else fac) * E_ref
                    E_ref = E
            step = False
            while True:          # the next LM step from q, or the end of the attempt
                ok = ep < tolp and er < tolr
                if ok or not go or not (it < max_iter or (E < NEAR_E and it < NEAR_ITER * max_iter)):
                    break
                it += 1
                for a in range(n):
                    fr[a] = 1.0
                # active set: a joint at a limit that the step pushes further out is held, and the
                # step recomputed for the others (instead of only clipping it, which stalls the attempt)
                for rnd in range(2):
                    step = damped_step(J, Wl, e, mu * (E + wn), fr, A, g, dq)
                    if not step or rnd == 1:
                        break
                    held = False
                    for a in range(n):
                        if (q[a] <= lo[a] and dq[a] < 0.0) or (q[a] >= hi[a] and dq[a] > 0.0):
                            fr[a] = 0.0
                            held = True
                    if not held:
                        break
                if step:
                    break
                mu *= 10.0
            if step:
                for a in range(n):
                    x = q[a] + dq[a]
                    qn[a] = lo[a] if x < lo[a] else (hi[a] if x > hi[a] else x)
                mode = 2
                continue
            total += it
            if ok or E < Ebest:
                Ebest = E
                for a in range(n):
                    qbest[a] = q[a]
            if ok or attempt == restarts:
                # the answer: qbest (unlimited revolute joints wrapped), checked by a fresh FK, no shortcuts
                for a in range(n):
                    x = qbest[a]
                    if wrap[a] != 0.0:
                        x = x - 2.0 * np.pi * np.floor((x + np.pi) / (2.0 * np.pi))
                    out[a] = x
                    qn[a] = x
                mode = 3
                continue
            attempt += 1
            used += 1
            mode, draws, Eseed = 0, 0, np.inf
        # verify: [success, position_error, rotation_error] from the no-shortcut FK of the returned q
        inside = True
        for a in range(n):
            if not (lo[a] <= out[a] <= hi[a]):
                inside = False
        out[n + 2] = 1.0 if (inside and epn < vtolp and ern < vtolr) else 0.0
        out[n + 3] = perr
        out[n + 4] = theta
        out[n], out[n + 1] = total, used
        if path and out[n + 2] > 0.5:
            for a in range(n):
                qs[a] = out[a]
    return -1


def first_bad_target(Tt):
    """Index of the first non-finite or non-rigid target, or -1."""
    for k in range(Tt.shape[0]):
        T = Tt[k]
        worst = max(abs(T[3, 0]), abs(T[3, 1]), abs(T[3, 2]), abs(T[3, 3] - 1.0)) * 1e6
        for a in range(3):
            for b in range(3):
                d = T[0, a] * T[0, b] + T[1, a] * T[1, b] + T[2, a] * T[2, b] - (1.0 if a == b else 0.0)
                worst = max(worst, abs(d))
        det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
               + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
        ok = worst <= 1e-6 and det > 0.0
        for a in range(3):
            if not np.isfinite(T[a, 3]):
                ok = False
        if not ok:
            return k
    return -1


def ik_batch(P, S, Tt, Q0, base, k0, Out):
    """Targets Tt (N, 4, 4), starts Q0 (1 or N, n); target k gets the seed of global index k0 + k.

    Returns -1, the index of the first non-rigid target, or -2 - r for a non-finite row r of Q0.
    Plain Python (called from Python, on row blocks in threads): `solve_many` does the work.
    """
    return solve_many(P, S, Tt, Q0, base, k0, Out, False)


def ik_path(P, S, Tt, q0, base, Out):
    """Sequential solves, each warm-started from the last successful q (q0 first)."""
    return solve_many(P, S, Tt, q0.reshape(1, -1), base, 0, Out, True)
