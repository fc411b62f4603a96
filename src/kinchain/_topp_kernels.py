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


def ddbound(h, K, D):
    """Upper bound of |h''| on [0, D] for h = sum h[i] tau^i (i < K)."""
    acc = 0.0
    p = 1.0
    for i in range(2, K):
        acc += i * (i - 1) * abs(h[i]) * p
        p *= D
    return acc


def peval(h, K, t):
    acc = 0.0
    for i in range(K - 1, -1, -1):
        acc = acc * t + h[i]
    return acc


def stage_constraints(coef, pc, t0, D, vmax2, amax, P, R, work, nc0):
    """Rows ``u <= / >= p - r x`` of the interval [t0, t0 + D] of piece pc (local coordinate), from row nc0.

    `coef` (pieces, K, n): ascending coefficients relative to each piece's start. Returns the new row count.
    """
    K = coef.shape[1]
    n = coef.shape[2]
    b = work[0]
    loc = work[1]
    fq = work[2]
    gq = work[3]
    aq = work[4]
    bq = work[5]
    d1 = work[6]
    nc = nc0
    for j in range(n):
        for i in range(K):
            loc[i] = coef[pc, i, j]
        shift_poly(loc[:K], t0, b)
        # derivative polynomials
        for m in range(K):
            d1[m] = 0.0
            fq[m] = 0.0
            gq[m] = 0.0
        for m in range(K - 1):
            d1[m] = (m + 1) * b[m + 1]
            fq[m] = (m + 1) * b[m + 1] * (1 + 2 * m)
        for m in range(K - 2):
            gq[m] = (m + 2) * (m + 1) * b[m + 2]
        Kv = 2 * K - 1
        for m in range(Kv + 1):
            aq[m] = 0.0
            bq[m] = 0.0
        for i in range(K - 1):
            for l in range(K - 1):
                aq[i + l] += d1[i] * d1[l]
        for m in range(Kv):
            bq[m + 1] = 2.0 * aq[m]
        Rf = D * D / 8.0 * ddbound(fq, K, D)
        Rg = D * D / 8.0 * ddbound(gq, K, D)
        a = amax[j]
        for e in range(2):
            tau = 0.0 if e == 0 else D
            F = peval(fq, K, tau)
            G = peval(gq, K, tau)
            for sg in (-1.0, 1.0):
                for su in (-1.0, 1.0):
                    A_ = sg * F + su * Rf
                    B_ = sg * G + Rg
                    nc = push(P, R, nc, A_, B_, a)
        if vmax2[j] < math.inf:
            Ra = D * D / 8.0 * ddbound(aq, Kv + 1, D)
            Rb = D * D / 8.0 * ddbound(bq, Kv + 1, D)
            for e in range(2):
                tau = 0.0 if e == 0 else D
                al = peval(aq, Kv + 1, tau)
                be = peval(bq, Kv + 1, tau)
                for su in (-1.0, 1.0):
                    nc = push(P, R, nc, be + su * Rb, al + Ra, vmax2[j])
    return nc


def push(P, R, nc, A_, B_, C_):
    """Store ``A u + B x <= C`` as u <= p - r x (side +1) or u >= p - r x (side -1); x-only rows as side 0."""
    if A_ > 0.0:
        P[nc, 0] = C_ / A_
        P[nc, 1] = B_ / A_
        R[nc] = 1
    elif A_ < 0.0:
        P[nc, 0] = C_ / A_
        P[nc, 1] = B_ / A_
        R[nc] = -1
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
    work = np.zeros((8, 2 * K + 2))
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


_INTERNAL = ("shift_poly", "ddbound", "peval", "stage_constraints", "push", "band", "max_x")
_CALLED = ("topp2",)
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
