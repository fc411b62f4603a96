"""Compiled kernels of `kinchain.traj.time_optimal`: reachability analysis (TOPP-RA) with exact interval bounds.

Plain Python at import; `load` compiles them with Numba (``robot._jit.jit_into``,
cached on disk, ``nogil``). Called from `kinchain._timing` only; no kernel here
calls a kernel of another module, so the per-file disk cache never goes stale.

The path is a piecewise polynomial q(s) (coefficients ascending, one row per
piece). The time law is ``x = sd^2`` piecewise linear in s on a grid
``s_0 < ... < s_N`` (constant path acceleration ``u = sdd`` per interval). On one
interval ``[s_k, s_k + D]`` with ``tau = s - s_k``::

    qdd(tau)   = u f(tau) + x_k g(tau)        f = q' + 2 tau q'',  g = q''
    qd(tau)^2  = x_k a(tau) + u b(tau)        a = q'^2,  b = 2 tau q'^2

are linear in ``(u, x_k)`` for every tau. Each coefficient polynomial is the
chord between its end values plus a remainder bounded by ``D^2 / 8 max|h''|``
(``max|h''|`` bounded by the sum of its Taylor coefficients' magnitudes). So the
linear constraints at the two ends, padded by the remainders, imply the limits
at every point of the interval: the time law never exceeds a limit anywhere,
not only at grid points. A relative margin of 1e-9 covers round-off.
"""

from __future__ import annotations

import math

import numpy as np

MARGIN = 1e-9


def shift_poly(c, t, out):
    """Taylor coefficients (ascending) of sum c[i] x^i at x = t + y, in powers of y, into out."""
    K = c.shape[0]
    for i in range(K):
        out[i] = c[i]
    for j in range(K - 1):               # repeated synthetic division (Horner shift)
        for i in range(K - 2, j - 1, -1):
            out[i] += t * out[i + 1]
    return out


def stage_constraints(coef, pc, t0, D, vmax2, amax, P, R, work, nc0):
    """Rows ``u <= / >= p - r x`` of the interval [t0, t0 + D] of piece pc (local coordinate), from row nc0.

    `coef` (pieces, K, n): ascending coefficients relative to each piece's start. Returns the new row count.
    With M_i >= max |d^i q / ds^i| on the interval (sums of the Taylor coefficients' magnitudes), the
    second derivatives of the coefficient polynomials are bounded by: f: 5 M3 + 2 D M4; g: M4;
    q'^2: 2 (M2^2 + M1 M3); 2 tau q'^2: 8 M1 M2 + 4 D (M2^2 + M1 M3). A chord's error is D^2 / 8 times that.
    """
    K = coef.shape[1]
    n = coef.shape[2]
    b = work[0]
    M = work[2]        # M[i] bounds the i-th derivative, i = 1..4
    nc = nc0
    h2 = D * D / 8.0
    for j in range(n):
        for i in range(K):
            b[i] = coef[pc, i, j]
        shift_poly(b[:K], t0, work[3])
        for i in range(K):
            b[i] = work[3, i]
        for d in range(1, 5):            # Taylor-sum bounds of the d-th derivative on [0, D]
            acc = 0.0
            p = 1.0
            for i in range(d, K):
                f = 1.0
                for r in range(i - d + 1, i + 1):
                    f *= r
                acc += abs(b[i]) * f * p
                p *= D
            M[d] = acc
        q1e = 0.0
        q2e = 0.0
        for i in range(K - 1, 0, -1):
            q1e = q1e * D + i * b[i]
        for i in range(K - 1, 1, -1):
            q2e = q2e * D + i * (i - 1) * b[i]
        q10 = b[1] if K > 1 else 0.0
        q20 = 2.0 * b[2] if K > 2 else 0.0
        Rf = h2 * (5.0 * M[3] + 2.0 * D * M[4])
        Rg = h2 * M[4]
        a = amax[j]
        for end in range(2):
            F = q10 if end == 0 else q1e + 2.0 * D * q2e
            G = q20 if end == 0 else q2e
            for sg in (-1.0, 1.0):
                nc = push(P, R, nc, sg * F + Rf, sg * G + Rg, a)
                if Rf > 0.0:
                    nc = push(P, R, nc, sg * F - Rf, sg * G + Rg, a)
        if vmax2[j] < math.inf:
            w = M[2] * M[2] + M[1] * M[3]
            Ra = h2 * 2.0 * w
            Rb = h2 * (8.0 * M[1] * M[2] + 4.0 * D * w)
            nc = push(P, R, nc, Rb, q10 * q10 + Ra, vmax2[j])
            if Rb > 0.0:
                nc = push(P, R, nc, -Rb, q10 * q10 + Ra, vmax2[j])
            al = q1e * q1e
            nc = push(P, R, nc, 2.0 * D * al + Rb, al + Ra, vmax2[j])
            if Rb > 0.0:
                nc = push(P, R, nc, 2.0 * D * al - Rb, al + Ra, vmax2[j])
    return nc


def push(P, R, nc, A_, B_, C_):
    """Store ``A u + B x <= C`` as u <= p - r x (side +1) or u >= p - r x (side -1); x-only rows as side 0."""
    if A_ != 0.0:
        ia = 1.0 / A_
        P[nc, 0] = C_ * ia
        P[nc, 1] = B_ * ia
        R[nc] = 1 if A_ > 0.0 else -1
    else:
        if B_ > 0.0:
            P[nc, 0] = C_ / B_      # x <= P[nc, 0]
            P[nc, 1] = 0.0
            R[nc] = 0
        elif C_ >= 0.0:
            return nc               # 0 <= C or B x <= C with B < 0: never binds for x >= 0
        else:
            P[nc, 0] = -1.0         # infeasible
            P[nc, 1] = 0.0
            R[nc] = 0
    return nc + 1


def band(P, R, nc, x):
    """(lowest upper bound, highest lower bound) of u at x, and their row indices."""
    hi = math.inf
    lo = -math.inf
    ih = -1
    il = -1
    for i in range(nc):
        side = R[i]
        if side == 0:
            continue
        v = P[i, 0] - P[i, 1] * x
        if side > 0:
            if v < hi:
                hi = v
                ih = i
        elif v > lo:
            lo = v
            il = i
    return hi, lo, ih, il


def max_x(P, R, nc, xcap, ireach):
    """Largest x in [0, xcap] with a feasible u (the stage's 2-D LP): Newton steps on the concave band width.

    Row `ireach` is the upper bound u <= (xmax_next - x) / (2 D); every lower bound crossing it bounds x.
    """
    xh = xcap
    pr = P[ireach, 0]
    rr = P[ireach, 1]
    for i in range(nc):
        side = R[i]
        if side == 0:
            if P[i, 0] < xh:
                xh = P[i, 0]
        elif side < 0:
            dr = rr - P[i, 1]            # (pr - rr x) - (p_i - r_i x) >= 0  <=>  x <= (pr - p_i) / (rr - r_i)
            if dr > 0.0:
                xc = (pr - P[i, 0]) / dr
                if xc < xh:
                    xh = xc
    if xh < 0.0:
        return -1.0
    if xh == math.inf:
        return math.inf
    x = xh
    for _ in range(200):
        hi, lo, ih, il = band(P, R, nc, x)
        if hi >= lo:
            return x
        dr = P[ih, 1] - P[il, 1]
        if dr <= 0.0:
            return -1.0
        xn = (P[ih, 0] - P[il, 0]) / dr
        if xn >= x:        # round-off at the vertex: step just below it
            xn = x - 1e-15 * abs(x) - 1e-300
        if xn <= 0.0:
            hi, lo, ih, il = band(P, R, nc, 0.0)
            return 0.0 if hi >= lo - 1e-12 * (abs(hi) + abs(lo)) else -1.0
        x = xn
    return x


def topp2(coef, xstart, piece, s, xcap, vmax, amax, xmax, x, speed2):
    """Backward reachability then greedy forward pass; x (N + 1) gets sd^2 at the grid. Returns 0 or a failed index + 1.

    xstart[k]: start parameter of the piece of interval k; xcap (N + 1): caps on x (0: a forced stop);
    speed2 (N,) gets |q'(s_k)|^2 (the caller checks for cusps).
    """
    N = s.shape[0] - 1
    n = coef.shape[2]
    K = coef.shape[1]
    m = 12 * n + 3
    P = np.empty((N, m, 2))
    R = np.empty((N, m), np.int64)
    NC = np.empty(N, np.int64)
    work = np.zeros((4, max(K, 5)))
    vmax2 = np.empty(n)
    am = np.empty(n)
    for j in range(n):
        am[j] = amax[j] * (1.0 - MARGIN)
        vv = vmax[j] * (1.0 - MARGIN)
        vmax2[j] = vv * vv
    xmax[N] = 0.0
    for k in range(N - 1, -1, -1):
        D = s[k + 1] - s[k]
        Pk = P[k]
        Rk = R[k]
        nc = stage_constraints(coef, piece[k], s[k] - xstart[k], D, vmax2, am, Pk, Rk, work, 0)
        sp = 0.0
        for j in range(n):
            t0 = s[k] - xstart[k]
            d = 0.0
            for i in range(K - 1, 0, -1):
                d = d * t0 + i * coef[piece[k], i, j]
            sp += d * d
        speed2[k] = sp
        nc = push(Pk, Rk, nc, -2.0 * D, -1.0, 0.0)          # x_next >= 0
        NC[k] = nc
        ireach = nc
        nc = push(Pk, Rk, nc, 2.0 * D, 1.0, xmax[k + 1])    # x_next <= xmax_next
        xm = max_x(Pk, Rk, nc, xcap[k], ireach)
        if xm < 0.0:
            return k + 1
        xmax[k] = xm
    x[0] = 0.0
    for k in range(N):
        D = s[k + 1] - s[k]
        xk = min(x[k], xmax[k])
        hi, lo, ih, il = band(P[k], R[k], NC[k], xk)
        u = min(hi, (xmax[k + 1] - xk) / (2.0 * D))
        if u < -xk / (2.0 * D):
            u = -xk / (2.0 * D)
        xn = xk + 2.0 * D * u
        if xn < 0.0:
            xn = 0.0
        if xn > xmax[k + 1]:
            xn = xmax[k + 1]
        x[k] = xk
        x[k + 1] = xn
    x[N] = 0.0
    return 0


# -- jerk-limited rest-to-rest moves (traj.jerk_limited, jerk_limited_batch) -------------------------------

def scurve_one(D, v, a, j, dur):
    """Minimum-time rest-to-rest S-curve over D >= 0 into dur (7); returns its time."""
    for k in range(7):
        dur[k] = 0.0
    if D <= 0.0:
        return 0.0
    vr = a * a / j
    if v >= vr:
        t1 = a / j
        t2 = v / a - a / j
    else:
        t1 = math.sqrt(v / j)
        t2 = 0.0
    dacc = v * (2.0 * t1 + t2) / 2.0
    t4 = 0.0
    if 2.0 * dacc <= D:
        t4 = (D - 2.0 * dacc) / v
    else:
        vp = a / 2.0 * (-a / j + math.sqrt((a / j) ** 2 + 4.0 * D / a))
        if vp >= vr:
            t1 = a / j
            t2 = vp / a - a / j
        else:
            vp = (D * D * j / 4.0) ** (1.0 / 3.0)
            t1 = math.sqrt(vp / j)
            t2 = 0.0
    dur[0] = t1
    dur[1] = t2
    dur[2] = t1
    dur[3] = t4
    dur[4] = t1
    dur[5] = t2
    dur[6] = t1
    return 2.0 * (2.0 * t1 + t2) + t4


def scurve_sync(q0, q1, v, a, j, T, jerk, tmin, dur):
    """Synchronised rest-to-rest profiles of one move: T (n, 8) phase starts, jerk (n, 7); returns the duration."""
    n = q0.shape[0]
    total = 0.0
    for i in range(n):
        tmin[i] = scurve_one(abs(q1[i] - q0[i]), v[i], a[i], j[i], dur[i])
        if tmin[i] > total:
            total = tmin[i]
    for i in range(n):
        c = total / tmin[i] if tmin[i] > 0.0 else 1.0
        d = q1[i] - q0[i]
        sg = 1.0 if d > 0.0 else (-1.0 if d < 0.0 else 0.0)
        jc = sg * j[i] / (c * c * c)
        T[i, 0] = 0.0
        acc = 0.0
        for k in range(7):
            acc += dur[i, k] * c
            T[i, k + 1] = acc
        T[i, 7] = total
        jerk[i, 0] = jc
        jerk[i, 1] = 0.0
        jerk[i, 2] = -jc
        jerk[i, 3] = 0.0
        jerk[i, 4] = -jc
        jerk[i, 5] = 0.0
        jerk[i, 6] = jc
    return total


def scurve_batch(Q0, Q1, v, a, j, T, jerk, total, lo, hi):
    """scurve_sync for rows lo:hi of a batch (B, n) -> T (B, n, 8), jerk (B, n, 7), total (B)."""
    n = Q0.shape[1]
    tmin = np.empty(n)
    dur = np.empty((n, 7))
    for b in range(lo, hi):
        total[b] = scurve_sync(Q0[b], Q1[b], v, a, j, T[b], jerk[b], tmin, dur)
    return 0


def phase_states(q0, T, jerk, q1, P, V, A):
    """Position, velocity, acceleration at each phase start (n, 8) of a rest-to-rest move; the end set exactly."""
    n = T.shape[0]
    K = jerk.shape[1]
    for i in range(n):
        p = q0[i]
        vv = 0.0
        aa = 0.0
        for k in range(K):
            P[i, k] = p
            V[i, k] = vv
            A[i, k] = aa
            h = T[i, k + 1] - T[i, k]
            jk = jerk[i, k]
            p += vv * h + aa * h * h / 2.0 + jk * h * h * h / 6.0
            vv += aa * h + jk * h * h / 2.0
            aa += jk * h
        P[i, K] = q1[i]
        V[i, K] = 0.0
        A[i, K] = 0.0
    return 0


def eval_phases(T, jerk, P, V, A, times, q, qd, qdd, qddd):
    """Exact samples of per-joint constant-jerk phases at sorted or unsorted times (M,) into (M, n) arrays."""
    n = T.shape[0]
    K = jerk.shape[1]
    for m in range(times.shape[0]):
        t = times[m]
        for i in range(n):
            if t >= T[i, K]:
                q[m, i] = P[i, K]
                qd[m, i] = V[i, K]
                qdd[m, i] = A[i, K]
                qddd[m, i] = 0.0
                continue
            k = 0
            while k < K - 1 and t >= T[i, k + 1]:
                k += 1
            h = t - T[i, k]
            if h < 0.0:
                h = 0.0
            jk = jerk[i, k]
            q[m, i] = P[i, k] + V[i, k] * h + A[i, k] * h * h / 2.0 + jk * h * h * h / 6.0
            qd[m, i] = V[i, k] + A[i, k] * h + jk * h * h / 2.0
            qdd[m, i] = A[i, k] + jk * h
            qddd[m, i] = jk
    return 0


# -- verification of a jerk-limited time law (traj.time_optimal with jmax) ---------------------------------

def find_piece(xb, s):
    """Index p with xb[p] <= s < xb[p + 1], clipped to the pieces."""
    lo = 0
    hi = xb.shape[0] - 2
    if s >= xb[hi]:
        return hi
    if s <= xb[0]:
        return 0
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if xb[mid] <= s:
            lo = mid
        else:
            hi = mid - 1
    return lo


def derivs_at(coef, xb, p, s, j, out):
    """q', q'', q''' of joint j at s on piece p into out[0:3] (Horner on the piece's ascending coefficients)."""
    K = coef.shape[1]
    x = s - xb[p]
    for d in range(1, 4):
        acc = 0.0
        for i in range(K - 1, d - 1, -1):
            f = 1.0
            for r in range(i - d + 1, i + 1):
                f *= r
            acc = acc * x + f * coef[p, i, j]
        out[d - 1] = acc


def verify_intervals(coef, xb, h, s0, sd0, a0, j3, vmax, amax, jmax, out):
    """Rigorous upper bounds of max |qd|/vmax, |qdd|/amax, |qddd|/jmax per interval into out (M, 3).

    Exact values at both ends plus (h^2 / 8) max|f''| (velocity, acceleration) or (h / 2) max|f'| (jerk);
    the maxima by interval arithmetic on sd, sdd, sddd and Taylor-sum bounds of q' .. q'''' over the
    interval's stretch of path (every piece it touches).
    """
    K = coef.shape[1]
    n = coef.shape[2]
    T = np.empty(K)
    Q = np.empty(5)
    e0 = np.empty(3)
    e1 = np.empty(3)
    top = xb[xb.shape[0] - 1]
    for m in range(h.shape[0]):
        hh = h[m]
        jj = j3[m]
        s_a = s0[m]
        s_b = s_a + sd0[m] * hh + a0[m] * hh * hh / 2.0 + jj * hh * hh * hh / 6.0
        sd1 = sd0[m] + a0[m] * hh + jj * hh * hh / 2.0
        a1 = a0[m] + jj * hh
        sdM = max(abs(sd0[m]), abs(sd1))
        if jj != 0.0:
            tv = -a0[m] / jj
            if 0.0 < tv < hh:
                sdM = max(sdM, abs(sd0[m] + a0[m] * tv + jj * tv * tv / 2.0))
        aM = max(abs(a0[m]), abs(a1))
        jM = abs(jj)
        lo_s = min(max(min(s_a, s_b), xb[0]), top)
        hi_s = min(max(max(s_a, s_b), xb[0]), top)
        p0 = find_piece(xb, lo_s)
        p1 = find_piece(xb, hi_s)
        pa = find_piece(xb, min(max(s_a, xb[0]), top))
        pb = find_piece(xb, min(max(s_b, xb[0]), top))
        rv = 0.0
        ra = 0.0
        rj = 0.0
        for j in range(n):
            for d in range(5):
                Q[d] = 0.0
            for p in range(p0, p1 + 1):
                lo = max(lo_s, xb[p])
                hi = min(hi_s, xb[p + 1])
                w = hi - lo
                if w < 0.0:
                    w = 0.0
                for i in range(K):
                    T[i] = coef[p, i, j]
                shift_poly(T, lo - xb[p], T)
                for d in range(1, 5):
                    acc = 0.0
                    pw = 1.0
                    for i in range(d, K):
                        f = 1.0
                        for r in range(i - d + 1, i + 1):
                            f *= r
                        acc += abs(T[i]) * f * pw
                        pw *= w
                    if acc > Q[d]:
                        Q[d] = acc
            bj = Q[3] * sdM ** 3 + 3.0 * Q[2] * sdM * aM + Q[1] * jM
            bdj = Q[4] * sdM ** 4 + 6.0 * Q[3] * sdM ** 2 * aM + 3.0 * Q[2] * aM * aM + 4.0 * Q[2] * sdM * jM
            derivs_at(coef, xb, pa, min(max(s_a, xb[0]), top), j, e0)
            derivs_at(coef, xb, pb, min(max(s_b, xb[0]), top), j, e1)
            x0 = sd0[m]
            y0 = a0[m]
            v0 = abs(e0[0] * x0)
            acc0 = abs(e0[1] * x0 * x0 + e0[0] * y0)
            jk0 = abs(e0[2] * x0 ** 3 + 3.0 * e0[1] * x0 * y0 + e0[0] * jj)
            v1 = abs(e1[0] * sd1)
            acc1 = abs(e1[1] * sd1 * sd1 + e1[0] * a1)
            jk1 = abs(e1[2] * sd1 ** 3 + 3.0 * e1[1] * sd1 * a1 + e1[0] * jj)
            v = (max(v0, v1) + hh * hh / 8.0 * bj) / vmax[j]
            a = (max(acc0, acc1) + hh * hh / 8.0 * bdj) / amax[j]
            jk = (max(jk0, jk1) + hh / 2.0 * bdj) / jmax[j]
            rv = max(rv, v)
            ra = max(ra, a)
            rj = max(rj, jk)
        out[m, 0] = rv
        out[m, 1] = ra
        out[m, 2] = rj
    return 0


_INTERNAL = ("shift_poly", "stage_constraints", "push", "band", "max_x", "scurve_one", "find_piece",
             "derivs_at")
_CALLED = ("topp2", "scurve_sync", "scurve_batch", "phase_states", "eval_phases", "verify_intervals")
_state: dict = {"loaded": None}


def load():
    """Compile the kernels (once per process, cached on disk); this module, or None without Numba."""
    if _state["loaded"] is not None:
        return _state["loaded"] or None
    from .robot._jit import announce_compile, jit_into

    if not jit_into(globals(), internal=_INTERNAL, plain=_CALLED, error_model="numpy"):
        _state["loaded"] = False
        return None
    import sys

    announce_compile("timing", globals()["topp2"], "about 5 s")
    _state["loaded"] = sys.modules[__name__]
    return _state["loaded"]
