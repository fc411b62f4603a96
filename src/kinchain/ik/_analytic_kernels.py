"""Numba kernels for `ik_all` (optional): the Pieper (axes 1, 2 intersecting) and UR families.

Scalar re-statements of the batched NumPy solvers in ``ik/analytic.py`` (same
subproblems, same root order, same choices at singularities), one target per
loop iteration, so a single pose costs microseconds instead of the NumPy path's
hundreds of small array operations. Nothing imports Numba at module import:
`load()` wraps them (``cache=True``, ``error_model="numpy"`` so 0/0 gives NaN like
NumPy; each family's kernel compiles on its first call) and returns them, or None
without Numba. The NumPy path
stays the reference; tests check that both agree.

Packed parameters ``G`` (float64 vector), built by ``analytic._kernel_params``:

=========  ==========================================================
``0``      family (1 Pieper with axes 1, 2 intersecting, 2 UR family)
``1``      1 if joint 3 is prismatic
``2``      length scale
``4:22``   joint axes w (6 x 3); ``22:40`` points r on them
``40:52``  inv(M) top 3x4 rows; ``52:64`` M (tool pose at v = 0)
``64:67``  wrist centre c (Pieper) / axis-5/6 point o (UR)
``67:70``  axis-1/2 intersection s (Pieper)
``70:76``  default joint values (q = 0); ``76:88`` qlim rows; ``88:94`` revolute
``94:97``  unit vector normal to w6; ``97:100`` normal to w4
``100``    UR: squared mid reach of the elbow (r2->r3 plus r3->r4, in-plane)
``101:105`` Pieper: label slot of (elbow root, shoulder root) pair e * 2 + s
=========  ==========================================================
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["load"]

_TINY = 1e-18
# UR family's q6: both vectors of its subproblem 1 lie within |sin q5| of axis 6, so the product of their
# squared projections is sin^4 q5: at _TINY (|sin q5| < 3e-5) q6 was declared free while still determined to
# ~1e-16 / |sin q5| (the generating q of 1 pose in 2,000 was lost). Free only at rounding level (an exactly
# singular pose leaves |sin q5| ~ 1e-8 from the acos and ~1e-16 in the target: product ~ 1e-48).
TINY_Q6 = 1e-40
POLISH_MAX = 1e-3   # candidates missing by less (residual, and more than 1e-3 tol) get Gauss-Newton steps in Python
_state = {"kernels": None}


def _v(G, o):
    return (G[o], G[o + 1], G[o + 2])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _mul(a, k):
    return (a[0] * k, a[1] * k, a[2] * k)


def _perp(w, u):
    return _sub(u, _mul(w, _dot(w, u)))


def _rot(w, th, u):
    return _rotcs(w, math.cos(th), math.sin(th), u)


def _mv(P, x):
    return (P[0] * x[0] + P[1] * x[1] + P[2] * x[2], P[4] * x[0] + P[5] * x[1] + P[6] * x[2],
            P[8] * x[0] + P[9] * x[1] + P[10] * x[2])


def _mtv(P, x):
    return (P[0] * x[0] + P[4] * x[1] + P[8] * x[2], P[1] * x[0] + P[5] * x[1] + P[9] * x[2],
            P[2] * x[0] + P[6] * x[1] + P[10] * x[2])


def _pt(P, x):
    y = _mv(P, x)
    return (y[0] + P[3], y[1] + P[7], y[2] + P[11])


def _compose(A, B):
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
    b00, b01, b02, b03, b10, b11, b12, b13, b20, b21, b22, b23 = B
    return (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
            a00 * b02 + a01 * b12 + a02 * b22, a00 * b03 + a01 * b13 + a02 * b23 + a03,
            a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
            a10 * b02 + a11 * b12 + a12 * b22, a10 * b03 + a11 * b13 + a12 * b23 + a13,
            a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
            a20 * b02 + a21 * b12 + a22 * b22, a20 * b03 + a21 * b13 + a22 * b23 + a23)


def _motion(w, r, v, prismatic):
    """Joint motion about/along the line (w, r) at v = 0 (product-of-exponentials factor) as 12 numbers."""
    if prismatic:
        return (1.0, 0.0, 0.0, w[0] * v, 0.0, 1.0, 0.0, w[1] * v, 0.0, 0.0, 1.0, w[2] * v)
    return _motion_cs(w, r, math.cos(v), math.sin(v))


def _pk1(w, u, v, default, tiny):
    """theta with rot(w, theta) u parallel to v in the plane normal to w, and whether it is undetermined
    (the product of the squared projections at most `tiny` times that of the squared lengths); written out."""
    wx, wy, wz = w
    ux, uy, uz = u
    vx, vy, vz = v
    a, b = wx * ux + wy * uy + wz * uz, wx * vx + wy * vy + wz * vz
    px, py, pz = ux - wx * a, uy - wy * a, uz - wz * a
    ox, oy, oz = vx - wx * b, vy - wy * b, vz - wz * b
    if ((px * px + py * py + pz * pz) * (ox * ox + oy * oy + oz * oz)
            <= tiny * max((ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz), 1e-300)):
        return default, True
    return math.atan2((py * oz - pz * oy) * wx + (pz * ox - px * oz) * wy + (px * oy - py * ox) * wz,
                      px * ox + py * oy + pz * oz), False


def _pk3(w, u, v, delta2, clip):
    up, vp = _perp(w, u), _perp(w, v)
    a2, b2 = _dot(up, up), _dot(vp, vp)
    theta0 = math.atan2(_dot(_cross(up, vp), w), _dot(up, vp))
    cphi = (a2 + b2 - delta2) / (2.0 * math.sqrt(a2 * b2))
    if clip or abs(cphi) <= 1.0 + 1e-9:
        phi = math.acos(min(max(cphi, -1.0), 1.0))
    else:
        phi = math.nan
    return theta0 + phi, theta0 - phi, abs(cphi) >= 1.0 - 1e-12


def _pk4(w, u, a, h, default):
    up = _perp(w, u)
    A, B = _dot(up, a), _dot(_cross(w, up), a)
    C = h - _dot(a, w) * _dot(u, w)
    rho = math.sqrt(A * A + B * B)
    free = rho * rho <= _TINY
    ratio = C / rho
    if free:
        return default, default, True
    phi = math.acos(min(max(ratio, -1.0), 1.0)) if abs(ratio) <= 1.0 + 1e-9 else math.nan
    base = math.atan2(B, A)
    return base + phi, base - phi, abs(ratio) >= 1.0 - 1e-12


def _rotcs(w, c, s, u):
    """_rot with the cosine and sine of the angle given (written out: no helper calls, which the
    uncompiled copy run by ``_scalar.py`` pays for)."""
    wx, wy, wz = w
    ux, uy, uz = u
    k = (wx * ux + wy * uy + wz * uz) * (1.0 - c)
    return (ux * c + (wy * uz - wz * uy) * s + wx * k, uy * c + (wz * ux - wx * uz) * s + wy * k,
            uz * c + (wx * uy - wy * ux) * s + wz * k)


def _motion_cs(w, r, c, s):
    """_motion of a revolute joint from the cosine and sine of its joint value."""
    x, y, z = w
    t = 1.0 - c
    r00, r01, r02 = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    r10, r11, r12 = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    r20, r21, r22 = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    return (r00, r01, r02, r[0] - (r00 * r[0] + r01 * r[1] + r02 * r[2]),
            r10, r11, r12, r[1] - (r10 * r[0] + r11 * r[1] + r12 * r[2]),
            r20, r21, r22, r[2] - (r20 * r[0] + r21 * r[1] + r22 * r[2]))


def _pk1cs(w, u, v, default):
    """_pk1 plus the cosine and sine of the angle (from the same two numbers as its atan2); written out."""
    wx, wy, wz = w
    ux, uy, uz = u
    vx, vy, vz = v
    a, b = wx * ux + wy * uy + wz * uz, wx * vx + wy * vy + wz * vz
    px, py, pz = ux - wx * a, uy - wy * a, uz - wz * a          # u and v without their w components
    ox, oy, oz = vx - wx * b, vy - wy * b, vz - wz * b
    if ((px * px + py * py + pz * pz) * (ox * ox + oy * oy + oz * oz)
            <= _TINY * max((ux * ux + uy * uy + uz * uz) * (vx * vx + vy * vy + vz * vz), 1e-300)):
        return default, math.cos(default), math.sin(default), True
    x = px * ox + py * oy + pz * oz
    y = (py * oz - pz * oy) * wx + (pz * ox - px * oz) * wy + (px * oy - py * ox) * wz
    h = math.sqrt(x * x + y * y)
    return math.atan2(y, x), x / h, y / h, False


def _pk2cs(w1, w2, u, v, d1, d2, sign):
    """_pk2 with the cosines and sines: (th1, c1, s1, th2, c2, s2, flag)."""
    ax, ay, az = w1
    bx, by, bz = w2
    c12 = ax * bx + ay * by + az * bz
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    s2 = nx * nx + ny * ny + nz * nz
    w1v, w2u = ax * v[0] + ay * v[1] + az * v[2], bx * u[0] + by * u[1] + bz * u[2]
    alpha = (w1v - c12 * w2u) / s2
    beta = (w2u - c12 * w1v) / s2
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    g2 = (uu - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / s2
    scale = max(uu, 1e-300)
    gamma = math.sqrt(max(g2, 0.0)) if g2 >= -1e-9 * scale else math.nan
    sg = sign * gamma
    z = (ax * alpha + bx * beta + nx * sg, ay * alpha + by * beta + ny * sg, az * alpha + bz * beta + nz * sg)
    th2, ca, sa, f2 = _pk1cs(w2, u, z, d2)
    th1, cb, sb, f1 = _pk1cs(w1, z, v, d1)
    return th1, cb, sb, th2, ca, sa, f1 or f2 or abs(g2) <= 1e-12 * scale


def _pk3cs(w, u, v, delta2):
    """_pk3 (no clipping) with cosines and sines: (tha, ca, sa, thb, cb, sb, flag), tha = theta0 + phi."""
    up, vp = _perp(w, u), _perp(w, v)
    a2, b2 = _dot(up, up), _dot(vp, vp)
    x, y = _dot(up, vp), _dot(_cross(up, vp), w)
    h = math.sqrt(x * x + y * y)
    theta0, c0, s0 = math.atan2(y, x), x / h, y / h
    cphi = (a2 + b2 - delta2) / (2.0 * math.sqrt(a2 * b2))
    if abs(cphi) <= 1.0 + 1e-9:
        cp = min(max(cphi, -1.0), 1.0)
        phi, sp = math.acos(cp), math.sqrt(1.0 - cp * cp)
    else:
        phi = cp = sp = math.nan
    return (theta0 + phi, c0 * cp - s0 * sp, s0 * cp + c0 * sp, theta0 - phi, c0 * cp + s0 * sp, s0 * cp - c0 * sp,
            abs(cphi) >= 1.0 - 1e-12)


def _finish(G, T, V, C, S, sing, tol, Q, F, B, t, k, A3, Z=None):
    """FK re-check (product of exponentials), wrap, limits; returns 4 for a near miss, else 0.

    V are the joint values, C and S the cosines and sines of the revolute ones as the
    subproblems produced them (the same numbers as cos V, sin V to rounding; the FK uses
    them so that it needs no further trigonometric calls). Q gets the wrapped candidate (NaN
    if not valid, except for a near miss, which the caller polishes), B the flags valid,
    valid-and-inside-limits, singular. A3: e_1 e_2 e_3 (Pieper: shared by the two wrist roots), or
    None to start from the base. Z: e_5 e_6 M (UR family: shared by the two elbow roots), or None
    (joints 5, 6 here, then M)."""
    for j in range(6):
        if math.isnan(V[j]):          # no candidate in this slot (an unreachable root)
            for m in range(6):
                Q[t, k, m] = math.nan
            F[t, k, 0], F[t, k, 1], F[t, k, 2] = math.nan, math.nan, math.nan
            B[t, k, 0], B[t, k, 1], B[t, k, 2] = False, False, False
            return 0
    if A3 is None:                    # joint 1 is revolute in both layouts: its motion starts the product
        A, j0 = _motion_cs((G[4], G[5], G[6]), (G[22], G[23], G[24]), C[0], S[0]), 1
    else:
        A, j0 = A3, 3
    for j in range(j0, 6 if Z is None else 4):
        if G[1] == 1.0 and j == 2:
            A = _compose(A, _motion(_v(G, 4 + 3 * j), _v(G, 22 + 3 * j), V[j], True))
        else:
            A = _compose(A, _motion_cs(_v(G, 4 + 3 * j), _v(G, 22 + 3 * j), C[j], S[j]))
    if Z is None:
        A = _compose(A, (G[52], G[53], G[54], G[55], G[56], G[57], G[58], G[59], G[60], G[61], G[62], G[63]))
    else:
        A = _compose(A, Z)
    pos, rot = _pose_error(A, T)
    res = max(pos / G[2], rot)
    valid = res <= tol
    near = res > 1e-3 * tol and res < POLISH_MAX
    inside = True
    for j in range(6):
        q = V[j] - G[70 + j]
        lo, hi = G[76 + 2 * j], G[77 + 2 * j]
        if G[88 + j] == 1.0:
            q = _wrap_pi(q)
            if not (lo <= q <= hi):
                if lo <= q + 2.0 * math.pi <= hi:
                    q += 2.0 * math.pi
                elif lo <= q - 2.0 * math.pi <= hi:
                    q -= 2.0 * math.pi
        inside = inside and (lo <= q <= hi)
        Q[t, k, j] = q if (valid or near) else math.nan
    F[t, k, 0], F[t, k, 1], F[t, k, 2] = pos, rot, res
    B[t, k, 0], B[t, k, 1], B[t, k, 2] = valid, valid and inside, sing and (valid or near)
    return 4 if near else 0


def _target(G, T):
    """P = T @ inv(M) as 12 numbers, and status bits (1 not rigid / not finite)."""
    return _target_m(G[40:52], T, np.empty(12))


def _target_m(Mi, T, P):
    """P (12, written) = T @ Mi (Mi: the top 3x4 rows of inv(M)) and the status bits of `_target`.

    Straight-line code (the entries read once, no loops or short-circuit chains): a quarter of its
    former first compile, which unrolled the loops and typed every branch of them."""
    t00, t01, t02, t03, t10, t11, t12, t13 = T[0, 0], T[0, 1], T[0, 2], T[0, 3], T[1, 0], T[1, 1], T[1, 2], T[1, 3]
    t20, t21, t22, t23, t30, t31, t32, t33 = T[2, 0], T[2, 1], T[2, 2], T[2, 3], T[3, 0], T[3, 1], T[3, 2], T[3, 3]
    m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11 = (Mi[0], Mi[1], Mi[2], Mi[3], Mi[4], Mi[5], Mi[6], Mi[7],
                                                        Mi[8], Mi[9], Mi[10], Mi[11])
    P[0], P[1] = t00 * m0 + t01 * m4 + t02 * m8 + 0.0, t00 * m1 + t01 * m5 + t02 * m9 + 0.0
    P[2], P[3] = t00 * m2 + t01 * m6 + t02 * m10 + 0.0, t00 * m3 + t01 * m7 + t02 * m11 + t03
    P[4], P[5] = t10 * m0 + t11 * m4 + t12 * m8 + 0.0, t10 * m1 + t11 * m5 + t12 * m9 + 0.0
    P[6], P[7] = t10 * m2 + t11 * m6 + t12 * m10 + 0.0, t10 * m3 + t11 * m7 + t12 * m11 + t13
    P[8], P[9] = t20 * m0 + t21 * m4 + t22 * m8 + 0.0, t20 * m1 + t21 * m5 + t22 * m9 + 0.0
    P[10], P[11] = t20 * m2 + t21 * m6 + t22 * m10 + 0.0, t20 * m3 + t21 * m7 + t22 * m11 + t23
    # rows' dot products (each pair once: the products commute, so d_ij == d_ji bit for bit)
    e = max(max(max(abs(t00 * t00 + t01 * t01 + t02 * t02 - 1.0), abs(t10 * t10 + t11 * t11 + t12 * t12 - 1.0)),
                max(abs(t20 * t20 + t21 * t21 + t22 * t22 - 1.0), abs(t00 * t10 + t01 * t11 + t02 * t12))),
            max(abs(t00 * t20 + t01 * t21 + t02 * t22), abs(t10 * t20 + t11 * t21 + t12 * t22)))
    det = t00 * (t11 * t22 - t12 * t21) - t01 * (t10 * t22 - t12 * t20) + t02 * (t10 * t21 - t11 * t20)
    # x * 0 is 0 for every finite x and NaN for inf / NaN: one test for all 16 entries
    z = ((t00 * 0.0 + t01 * 0.0 + t02 * 0.0 + t03 * 0.0) + (t10 * 0.0 + t11 * 0.0 + t12 * 0.0 + t13 * 0.0)
         + (t20 * 0.0 + t21 * 0.0 + t22 * 0.0 + t23 * 0.0) + (t30 * 0.0 + t31 * 0.0 + t32 * 0.0 + t33 * 0.0))
    ok = (t30 == 0.0) & (t31 == 0.0) & (t32 == 0.0) & (t33 == 1.0) & (e <= 1e-6) & (det >= 0.0) & (z == 0.0)
    return P, 0 if ok else 1


def _prefix3(G, V, C, S):
    """e_1 e_2 e_3 of a Pieper candidate (12 numbers), joint 3 prismatic when G[1] == 1."""
    A = _motion_cs((G[4], G[5], G[6]), (G[22], G[23], G[24]), C[0], S[0])
    A = _compose(A, _motion_cs((G[7], G[8], G[9]), (G[25], G[26], G[27]), C[1], S[1]))
    if G[1] == 1.0:
        return _compose(A, _motion((G[10], G[11], G[12]), (G[28], G[29], G[30]), V[2], True))
    return _compose(A, _motion_cs((G[10], G[11], G[12]), (G[28], G[29], G[30]), C[2], S[2]))


def _pieper_core(w1, w2, w3, w4, w5, w6, r3, c, s, x6, d, prism, scale, P, slots, V8, C8, S8, Z8):
    """The 8 candidates of a spherical-wrist arm with axes 1, 2 meeting at s.

    V8 (8, 6) joint values, C8, S8 their cosines and sines, Z8 singular flags. P = e_1 ... e_6
    (12 numbers); c the wrist centre, x6 a unit normal of w6; slots[e * 2 + g] the label slot
    of (elbow root e, shoulder root g); d the joint values meaning q = 0; scale the length scale."""
    pw = _pt(P, c)
    D2 = _dot(_sub(pw, s), _sub(pw, s))
    a, b = _mv(P, w6), _mv(P, x6)
    if prism:
        bb = _dot(w3, _sub(c, s))
        disc = bb * bb - _dot(_sub(c, s), _sub(c, s)) + D2
        tolp = 1e-12 * scale * scale
        root = math.sqrt(max(disc, 0.0)) if disc >= -tolp else math.nan
        v3a, c3a, s3a, v3b, c3b, s3b = -bb + root, 1.0, 0.0, -bb - root, 1.0, 0.0
        f3 = abs(disc) <= tolp
    else:
        h = _dot(w3, _sub(c, s))
        v3a, c3a, s3a, v3b, c3b, s3b, f3 = _pk3cs(w3, _sub(c, r3), _sub(s, r3), D2 - h * h)
    for e in range(2):
        v3, c3, s3 = (v3a, c3a, s3a) if e == 0 else (v3b, c3b, s3b)
        Y = _add(c, _mul(w3, v3)) if prism else _add(r3, _rotcs(w3, c3, s3, _sub(c, r3)))
        for g in range(2):
            sign = 1.0 if g == 0 else -1.0
            th1, c1, s1, th2, c2, s2, f12 = _pk2cs(w1, w2, _sub(Y, s), _sub(pw, s), d[0], d[1], sign)
            aw = _rotcs(w2, c2, -s2, _rotcs(w1, c1, -s1, a))
            bw = _rotcs(w2, c2, -s2, _rotcs(w1, c1, -s1, b))
            if not prism:
                aw, bw = _rotcs(w3, c3, -s3, aw), _rotcs(w3, c3, -s3, bw)
            for f in range(2):
                th4, c4, s4, th5, c5, s5, f45 = _pk2cs(w4, w5, w6, aw, d[3], d[4], 1.0 if f == 0 else -1.0)
                y = _rotcs(w5, c5, -s5, _rotcs(w4, c4, -s4, bw))
                th6, c6, s6, f6 = _pk1cs(w6, x6, y, d[5])
                k = int(slots[2 * e + g]) * 2 + f
                V8[k, 0], V8[k, 1], V8[k, 2], V8[k, 3], V8[k, 4], V8[k, 5] = th1, th2, v3, th4, th5, th6
                C8[k, 0], C8[k, 1], C8[k, 2], C8[k, 3], C8[k, 4], C8[k, 5] = c1, c2, c3, c4, c5, c6
                S8[k, 0], S8[k, 1], S8[k, 2], S8[k, 3], S8[k, 4], S8[k, 5] = s1, s2, s3, s4, s5, s6
                Z8[k] = f3 or f12 or f45 or f6


def _ur_core(G, P, V8, C8, S8, Z8):
    """The 8 candidates of a UR-family arm for P = e_1 ... e_6 (12 numbers), as `_pieper_core` fills them."""
    w1, wp, w3, w4, w5, w6 = (G[4], G[5], G[6]), (G[7], G[8], G[9]), (G[10], G[11], G[12]), \
        (G[13], G[14], G[15]), (G[16], G[17], G[18]), (G[19], G[20], G[21])
    r1, r2, r3, r4, r5, r6 = (G[22], G[23], G[24]), (G[25], G[26], G[27]), (G[28], G[29], G[30]), \
        (G[31], G[32], G[33]), (G[34], G[35], G[36]), (G[37], G[38], G[39])
    o, d, x4 = (G[64], G[65], G[66]), G[70:76], (G[97], G[98], G[99])
    pt_o = _pt(P, o)
    th_a, th_b, f1 = _pk4(w1, _sub(pt_o, r1), wp, _dot(wp, _sub(o, r1)), -d[0])
    g6 = _mv(P, w6)
    pP = (P[3], P[7], P[11])
    for sh in range(2):
        v1 = -(th_a if sh == 0 else th_b)
        R1wp = _rot(w1, v1, wp)
        v5a, v5b, f5 = _pk4(w5, w6, wp, _dot(R1wp, g6), d[4])
        X = _mtv(P, R1wp)
        for wr in range(2):
            v5 = v5a if wr == 0 else v5b
            v6, f6 = _pk1(w6, X, _rot(w5, -v5, wp), d[5], TINY_Q6)
            x = _add(r5, _rot(w5, -v5, _sub(r4, r5)))
            if f6:
                e1r2 = _add(r1, _rot(w1, v1, _sub(r2, r1)))
                line = _mtv(P, _sub(e1r2, pP))
                v6 = -_pk3(w6, _sub(x, r6), _sub(line, r6), G[100], True)[0]
            x = _add(r6, _rot(w6, -v6, _sub(x, r6)))
            q4 = _add(r1, _rot(w1, -v1, _sub(_pt(P, x), r1)))
            rad = _perp(wp, _sub(q4, r2))
            v3a, v3b, f3 = _pk3(w3, _sub(r4, r3), _sub(r2, r3), _dot(rad, rad), False)
            yq = _rot(w1, -v1, _mv(P, _rot(w6, -v6, _rot(w5, -v5, x4))))
            for el in range(2):
                v3 = v3a if el == 0 else v3b
                Y = _add(r3, _rot(w3, v3, _sub(r4, r3)))
                v2, f2 = _pk1(wp, _sub(Y, r2), _sub(q4, r2), d[1], _TINY)
                v4, f4 = _pk1(w4, x4, _rot(w3, -v3, _rot(wp, -v2, yq)), d[3], _TINY)
                k = sh * 4 + wr * 2 + el
                V8[k, 0], V8[k, 1], V8[k, 2], V8[k, 3], V8[k, 4], V8[k, 5] = v1, v2, v3, v4, v5, v6
                # written as the rotations above spell them (cos(-v), -sin(-v) for those turned by -v),
                # so the compiler reuses those values instead of calling cos and sin again
                C8[k, 0], S8[k, 0], C8[k, 2], S8[k, 2] = math.cos(v1), math.sin(v1), math.cos(v3), math.sin(v3)
                C8[k, 1], S8[k, 1], C8[k, 3], S8[k, 3] = math.cos(-v2), -math.sin(-v2), math.cos(v4), math.sin(v4)
                C8[k, 4], S8[k, 4], C8[k, 5], S8[k, 5] = math.cos(-v5), -math.sin(-v5), math.cos(-v6), -math.sin(-v6)
                Z8[k] = f1 or f5 or f6 or f3 or f2 or f4


def _inv12(A):
    """Inverse of a rigid motion given as its top 3x4 rows (12 numbers)."""
    return (A[0], A[4], A[8], -(A[0] * A[3] + A[4] * A[7] + A[8] * A[11]),
            A[1], A[5], A[9], -(A[1] * A[3] + A[5] * A[7] + A[9] * A[11]),
            A[2], A[6], A[10], -(A[2] * A[3] + A[6] * A[7] + A[10] * A[11]))


def _closest(w1, r1, w2, r2):
    """The point of line (w1, r1) closest to line (w2, r2) (unit directions, not parallel)."""
    d = _sub(r2, r1)
    c = _dot(w1, w2)
    t1 = (_dot(d, w1) - c * _dot(d, w2)) / (1.0 - c * c)
    return _add(r1, _mul(w1, t1))


def _unit_perp(w):
    ax, ay, az = abs(w[0]), abs(w[1]), abs(w[2])
    e = (1.0, 0.0, 0.0) if (ax <= ay and ax <= az) else ((0.0, 1.0, 0.0) if ay <= az else (0.0, 0.0, 1.0))
    x = _cross(w, e)
    return _mul(x, 1.0 / math.sqrt(_dot(x, x)))


def _free_slot(G, V8, C8, S8, k, idx, fval, V, C, Sn):
    """Candidate k of `_free_core` as the arm's n joint values V, cosines C and sines Sn (the fixed joint's too)."""
    j, rev = int(G[3]), G[5] == 1.0
    if j >= 0:
        V[j], C[j], Sn[j] = fval, math.cos(fval), math.sin(fval)
    for i in range(6):
        V[idx[i]] = -V8[k, i] if rev else V8[k, i]
        C[idx[i]] = C8[k, i]
        Sn[idx[i]] = -S8[k, i] if rev else S8[k, i]


def _arrange(G, n, j, side, inv, E, W, R, D, idx):
    """Kernel 3's arrangement of the six joints other than j into the core's order (axes W, points R, joint
    values meaning q = 0 D, joint indices idx; reversed for the inverse chain, `inv`), the axes the fixed joint
    moves carried by its motion E (`_free_core`; the 7-joint sweep once per value or per robot)."""
    m = 0
    for i in range(n):
        if i == j:
            continue
        wi, ri = _v(G, 10 + 3 * i), _v(G, 31 + 3 * i)
        if j >= 0 and ((side == 0.0 and i > j) or (side == 1.0 and i < j)):
            wi, ri = _mv(E, wi), _pt(E, ri)
        mm = 5 - m if inv else m
        W[mm, 0], W[mm, 1], W[mm, 2] = wi
        R[mm, 0], R[mm, 1], R[mm, 2] = ri
        D[mm] = -G[76 + i] if inv else G[76 + i]
        idx[mm] = i
        m += 1


def _free_core(G, T, fval, P, W, R, D, idx, V8, C8, S8, Z8):
    """The 8 candidates of kernel 3 (six-joint ordering, see `_free_slot`); status bit 1: T not rigid.

    G (analytic._pack_free): 0 code 3, 1 n, 2 length scale, 3 fixed joint j (-1: none), 4 side
    (0: the axes after j move with joint j, 1: those before it), 5 inverse chain (spherical
    shoulder), 6:10 label slots, 10:31 axes w, 31:52 points r (n x 3), 52:64 inv(M), 64:76 M,
    76:83 joint values meaning q = 0, 83:97 qlim rows, 97:104 revolute. fval: joint value of j."""
    P, status = _target_m(G[52:64], T, P)
    if status:
        return status
    n, j, side, rev = int(G[1]), int(G[3]), G[4], G[5] == 1.0
    Pt = (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11])
    E = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    if j >= 0:
        E = _motion(_v(G, 10 + 3 * j), _v(G, 31 + 3 * j), fval, False)
        if side == 0.0:
            Pt = _compose(Pt, _inv12(E))
        else:
            E = _inv12(E)
            Pt = _compose(E, Pt)
    _arrange(G, n, j, side, rev, E, W, R, D, idx)
    if rev:
        Pt = _inv12(Pt)
    w0, w1, w2 = (W[0, 0], W[0, 1], W[0, 2]), (W[1, 0], W[1, 1], W[1, 2]), (W[2, 0], W[2, 1], W[2, 2])
    w3, w4, w5 = (W[3, 0], W[3, 1], W[3, 2]), (W[4, 0], W[4, 1], W[4, 2]), (W[5, 0], W[5, 1], W[5, 2])
    s = _closest(w0, (R[0, 0], R[0, 1], R[0, 2]), w1, (R[1, 0], R[1, 1], R[1, 2]))
    c = _closest(w3, (R[3, 0], R[3, 1], R[3, 2]), w4, (R[4, 0], R[4, 1], R[4, 2]))
    _pieper_core(w0, w1, w2, w3, w4, w5, (R[2, 0], R[2, 1], R[2, 2]), c, s, _unit_perp(w5), D, False, G[2], Pt,
                 G[6:10], V8, C8, S8, Z8)
    return 0


def _finish_n(G, n, T, V, C, S, sing, tol, Q, F, B, t, k, prune):
    """_finish for kernel 3's layout and n revolute joints (FK of the whole chain, the fixed joint included).

    prune (the NumPy tier's 7-joint sweep, `_scalar`): a candidate outside the joint limits is not re-checked;
    Q keeps its wrapped joint values (a seed for the numerical solver), F is +inf, B all False."""
    for i in range(n):
        if math.isnan(V[i]):          # no candidate in this slot (an unreachable root)
            for m in range(n):
                Q[t, k, m] = math.nan
            F[t, k, 0], F[t, k, 1], F[t, k, 2] = math.nan, math.nan, math.nan
            B[t, k, 0], B[t, k, 1], B[t, k, 2] = False, False, False
            return 0
    if prune:
        inside = True
        for i in range(n):
            q = _wrap1(V[i] - G[76 + i], G[83 + 2 * i], G[84 + 2 * i], G[97 + i] == 1.0)
            inside = inside and (G[83 + 2 * i] <= q <= G[84 + 2 * i])
            Q[t, k, i] = q
        if not inside:
            F[t, k, 0], F[t, k, 1], F[t, k, 2] = math.inf, math.inf, math.inf
            B[t, k, 0], B[t, k, 1], B[t, k, 2] = False, False, False
            return 0
    A = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    for i in range(n):
        A = _compose(A, _motion_cs(_v(G, 10 + 3 * i), _v(G, 31 + 3 * i), C[i], S[i]))
    A = _compose(A, (G[64], G[65], G[66], G[67], G[68], G[69], G[70], G[71], G[72], G[73], G[74], G[75]))
    pos, rot = _pose_error(A, T)
    res = max(pos / G[2], rot)
    valid = res <= tol
    near = res > 1e-3 * tol and res < POLISH_MAX
    inside = True
    for i in range(n):
        q = _wrap1(V[i] - G[76 + i], G[83 + 2 * i], G[84 + 2 * i], G[97 + i] == 1.0)
        inside = inside and (G[83 + 2 * i] <= q <= G[84 + 2 * i])
        Q[t, k, i] = q if (valid or near) else math.nan
    F[t, k, 0], F[t, k, 1], F[t, k, 2] = pos, rot, res
    B[t, k, 0], B[t, k, 1], B[t, k, 2] = valid, valid and inside, sing and (valid or near)
    return 4 if near else 0


def _wrap_pi(q):
    """q wrapped to (-pi, pi]: one or two whole turns by subtraction (the solvers' angles are within
    a few pi; fmod, which Python's % compiles to, costs tens of cycles), the % otherwise."""
    if -math.pi < q <= math.pi:
        return q
    if -3.0 * math.pi < q <= 3.0 * math.pi:
        q = q - 2.0 * math.pi if q > math.pi else q + 2.0 * math.pi
        if -math.pi < q <= math.pi:
            return q
    return math.pi - (math.pi - q) % (2.0 * math.pi)


def _wrap1(q, lo, hi, revolute):
    if revolute:
        q = _wrap_pi(q)
        if not (lo <= q <= hi):
            if lo <= q + 2.0 * math.pi <= hi:
                q += 2.0 * math.pi
            elif lo <= q - 2.0 * math.pi <= hi:
                q -= 2.0 * math.pi
    return q


def _pose_error(A, T):
    """Position error and rotation angle of R_A^T R_T between A (12 numbers) and T (4, 4)."""
    dx, dy, dz = A[3] - T[0, 3], A[7] - T[1, 3], A[11] - T[2, 3]     # products, not ** 2: each power is
    pos = math.sqrt(dx * dx + dy * dy + dz * dz)                      # an internal compile (~0.2 s for three)
    tr = 0.0 + (A[0] * T[0, 0] + A[4] * T[1, 0] + A[8] * T[2, 0])     # written out: no loop to unroll
    tr = tr + (A[1] * T[0, 1] + A[5] * T[1, 1] + A[9] * T[2, 1])
    tr = tr + (A[2] * T[0, 2] + A[6] * T[1, 2] + A[10] * T[2, 2])
    e01 = A[0] * T[0, 1] + A[4] * T[1, 1] + A[8] * T[2, 1]
    e10 = A[1] * T[0, 0] + A[5] * T[1, 0] + A[9] * T[2, 0]
    e02 = A[0] * T[0, 2] + A[4] * T[1, 2] + A[8] * T[2, 2]
    e20 = A[2] * T[0, 0] + A[6] * T[1, 0] + A[10] * T[2, 0]
    e12 = A[1] * T[0, 2] + A[5] * T[1, 2] + A[9] * T[2, 2]
    e21 = A[2] * T[0, 1] + A[6] * T[1, 1] + A[10] * T[2, 1]
    vx, vy, vz = e21 - e12, e02 - e20, e10 - e01
    return pos, math.atan2(0.5 * math.sqrt(vx * vx + vy * vy + vz * vz), 0.5 * (tr - 1.0))


def _solve_free(G, T, fv, tol, Q, F, B):
    """Kernel 3 over targets T (N, 4, 4), fixed joint values fv (N,) or (1,); returns the OR of the status bits.

    A 6- or 7-joint arm whose six (remaining) joints have a spherical wrist or shoulder (G:
    `_free_core`). The per-target work is written out here, as in `_solve_pieper`."""
    status = 0
    n = int(G[1])
    P, W, R, D, idx = np.empty(12), np.empty((6, 3)), np.empty((6, 3)), np.empty(6), np.empty(6, dtype=np.int64)
    W8 = np.empty((3, 8, 6))      # one allocation for the three candidate tables (a latency cost per call)
    V8, C8, S8, Z8 = W8[0], W8[1], W8[2], np.empty(8, dtype=np.bool_)
    V, C, Sn = np.empty(n), np.empty(n), np.empty(n)
    prune = tol < 0.0     # False, spelled as a run-time bool: a literal would compile `_finish_n` once more
    for t in range(T.shape[0]):   # scratch arrays allocated once per call, not per target
        fval = fv[t] if fv.shape[0] > 1 else fv[0]
        Tt = T[t]
        bad = _free_core(G, Tt, fval, P, W, R, D, idx, V8, C8, S8, Z8)
        if bad:
            status |= bad
            continue
        for k in range(8):
            _free_slot(G, V8, C8, S8, k, idx, fval, V, C, Sn)
            status |= _finish_n(G, n, Tt, V, C, Sn, Z8[k], tol, Q, F, B, t, k, prune)
    return status


def _solve_free1(G, T, fval, tol, Q, F, B):
    """Kernel 3 for one target T (4, 4) and the fixed joint's value fval (a float): `_solve_free`'s loop body
    for t = 0 (written out again rather than shared through a helper: a helper is one more level of calls,
    which Numba optimises once more inside every caller), two arguments cheaper to pass than a (1,) array."""
    n = int(G[1])
    P, W, R, D, idx = np.empty(12), np.empty((6, 3)), np.empty((6, 3)), np.empty(6), np.empty(6, dtype=np.int64)
    W8 = np.empty((3, 8, 6))      # one allocation for the three candidate tables (a latency cost per call)
    V8, C8, S8, Z8 = W8[0], W8[1], W8[2], np.empty(8, dtype=np.bool_)
    V, C, Sn = np.empty(n), np.empty(n), np.empty(n)
    prune = tol < 0.0     # False, spelled as a run-time bool: a literal would compile `_finish_n` once more
    status = _free_core(G, T, fval, P, W, R, D, idx, V8, C8, S8, Z8)
    if status:
        return status
    for k in range(8):
        _free_slot(G, V8, C8, S8, k, idx, fval, V, C, Sn)
        status |= _finish_n(G, n, T, V, C, Sn, Z8[k], tol, Q, F, B, 0, k, prune)
    return status


def _turned(x, s, lo, hi, rev, limits):
    """Joint value x turned by whole turns toward s (a revolute joint) where that stays inside [lo, hi], or
    always without `limits`: how robot.ik's pick and the 7-joint sweep measure and report a candidate."""
    if rev:
        alt = x + 2.0 * math.pi * math.floor((s - x) / (2.0 * math.pi) + 0.5)
        if not limits or (lo <= alt <= hi):
            return alt
    return x


def _no_pick(out, t, n):
    """Row t of `out` (IKResult's layout) for a target without a usable solution: NaN joints and errors."""
    for i in range(n):
        out[t, i] = math.nan
    out[t, n + 2], out[t, n + 3], out[t, n + 4] = 0.0, math.nan, math.nan


def _pick(Q, F, B, S, qlim, rev, limits, tol_pos, tol_rot, out):
    """robot.ik's closed-form pick (analytic.nearest): per target the usable slot nearest to its start.

    Q, F, B as the kernels fill them, S (N or 1, n) starts; a revolute joint may turn by whole
    turns towards the start inside its limits. out (N, n + 5) in IKResult's layout; the
    success column is the FK re-check against tol_pos/tol_rot. Returns the number of targets
    without a successful pick (their q is NaN, for the caller to fill), or -1 (nothing written)
    if a start is not finite."""
    N, k, n = Q.shape
    for t in range(S.shape[0]):
        for i in range(n):
            if not math.isfinite(S[t, i]):
                return -1
    missing = 0
    for t in range(N):
        st = t if S.shape[0] > 1 else 0
        best, kb = math.inf, -1
        for kk in range(k):
            if not (B[t, kk, 1] if limits else B[t, kk, 0]):
                continue
            d = 0.0
            for i in range(n):
                x = _turned(Q[t, kk, i], S[st, i], qlim[i, 0], qlim[i, 1], rev[i], limits)
                d = max(d, abs(x - S[st, i]))
            if d < best:
                best, kb = d, kk
        out[t, n], out[t, n + 1] = 0.0, 0.0
        if kb < 0:
            _no_pick(out, t, n)
            missing += 1
            continue
        for i in range(n):
            out[t, i] = _turned(Q[t, kb, i], S[st, i], qlim[i, 0], qlim[i, 1], rev[i], limits)
        ok = F[t, kb, 0] <= tol_pos and F[t, kb, 1] <= tol_rot
        out[t, n + 2], out[t, n + 3], out[t, n + 4] = 1.0 if ok else 0.0, F[t, kb, 0], F[t, kb, 1]
        if not ok:
            missing += 1
    return missing


def _solve_pieper(G, T, tol, Q, F, B):
    """Kernel 1 over targets T (N, 4, 4); returns the OR of the status bits (1: a target not rigid).

    One loop with the per-target work written out (no per-target helper: Numba links a callee's
    optimised code into its caller and optimises it again there, so each level of calls costs a
    first compile about as much as the code below it)."""
    status = 0
    P = np.empty(12)
    W8 = np.empty((3, 8, 6))      # one allocation for the three candidate tables (a latency cost per call)
    V8, C8, S8, Z8 = W8[0], W8[1], W8[2], np.empty(8, dtype=np.bool_)
    w1, w2, w3, w4, w5, w6 = (G[4], G[5], G[6]), (G[7], G[8], G[9]), (G[10], G[11], G[12]), \
        (G[13], G[14], G[15]), (G[16], G[17], G[18]), (G[19], G[20], G[21])
    for t in range(T.shape[0]):
        Tt = T[t]
        P, bad = _target_m(G[40:52], Tt, P)
        if bad:
            status |= bad
            continue
        _pieper_core(w1, w2, w3, w4, w5, w6, (G[28], G[29], G[30]), (G[64], G[65], G[66]), (G[67], G[68], G[69]),
                     (G[94], G[95], G[96]), G[70:76], G[1] == 1.0, G[2], P, G[101:105], V8, C8, S8, Z8)
        A3 = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
        for k in range(8):
            if k % 2 == 0:   # slots 2m and 2m + 1 differ in the wrist only: joints 1-3 (e_1 e_2 e_3) once per pair
                A3 = _prefix3(G, V8[k], C8[k], S8[k])
            status |= _finish(G, Tt, V8[k], C8[k], S8[k], Z8[k], tol, Q, F, B, t, k, A3, None)
    return status


def _solve_ur(G, T, tol, Q, F, B):
    """Kernel 2 over targets T (N, 4, 4), written out as `_solve_pieper` is."""
    status = 0
    P = np.empty(12)
    W8 = np.empty((3, 8, 6))      # one allocation for the three candidate tables (a latency cost per call)
    V8, C8, S8, Z8 = W8[0], W8[1], W8[2], np.empty(8, dtype=np.bool_)
    for t in range(T.shape[0]):
        Tt = T[t]
        P, bad = _target_m(G[40:52], Tt, P)
        if bad:
            status |= bad
            continue
        _ur_core(G, P, V8, C8, S8, Z8)
        Z = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
        for k in range(8):
            if k % 2 == 0:   # slots 2m and 2m + 1 differ in the elbow only: e_5 e_6 M once per pair
                Z = _compose(_motion_cs((G[16], G[17], G[18]), (G[34], G[35], G[36]), C8[k, 4], S8[k, 4]),
                             _compose(_motion_cs((G[19], G[20], G[21]), (G[37], G[38], G[39]), C8[k, 5], S8[k, 5]),
                                      (G[52], G[53], G[54], G[55], G[56], G[57], G[58], G[59], G[60], G[61],
                                       G[62], G[63])))
            status |= _finish(G, Tt, V8[k], C8[k], S8[k], Z8[k], tol, Q, F, B, t, k, None, Z)
    return status


# No Numba IR inlining (inline="always" compiled each helper again into every caller) and no helper
# called with literal offsets (``_v(G, 4)`` compiled once per literal): first compile ~1 s shorter.
_INLINE: tuple = ()
_ENTRY = ("_solve_pieper", "_solve_ur", "_solve_free", "_solve_free1", "_pick")  # from Python
_FORCEINLINE = ("_finish", "_pieper_core", "_ur_core", "_target_m", "_prefix3", "_free_core", "_finish_n",
                "_free_slot", "_pk1cs", "_pk2cs", "_pk3cs", "_pose_error", "_turned", "_no_pick", "_arrange")
_CALLED = ("_v", "_dot", "_cross", "_add", "_sub", "_mul", "_perp", "_rot", "_rotcs", "_mv", "_mtv", "_pt",
           "_compose", "_motion", "_motion_cs", "_pk1cs", "_pk2cs", "_pk3cs", "_pk1", "_pk3", "_pk4",
           "_finish", "_target_m", "_target", "_pieper_core", "_ur_core", "_inv12", "_closest",
           "_unit_perp", "_wrap_pi", "_wrap1", "_pose_error", "_prefix3", "_finish_n", "_free_core",
           "_free_slot")


def load():
    """Return {family code: batch kernel} (compiled lazily per family, cached on disk), or None.

    Serial kernels only: one target takes microseconds, and a parallel variant would
    double the first-use compile time for little gain next to the NumPy bookkeeping.
    """
    if _state["kernels"] is not None:
        return _state["kernels"] or None
    from ..robot._jit import jit_into

    g = globals()
    # the per-target parts (one call site per kernel, or one per loop) and the subproblems they call are
    # inlined by LLVM (forceinline: LLVM IR, not Numba's IR, so no re-typing per caller): array arguments
    # were passed field by field and reference-counted on every call, tuples of floats through memory;
    # 10-20 % of a 6R pose, first compile not longer in interleaved runs
    if not jit_into(g, internal=_FORCEINLINE, forceinline=True, error_model="numpy", fastmath={"contract"},
                    no_cfunc_wrapper=True):
        _state["kernels"] = False
        return None
    # no_cfunc_wrapper: no C-callable wrapper per function (kernels call each other natively and Python
    # calls the entries through their CPython wrapper; nothing takes their address): less to build and
    # link on a first compile
    if not jit_into(g, inline=_INLINE, plain=_ENTRY, internal=_CALLED, error_model="numpy", fastmath={"contract"},
                    no_cfunc_wrapper=True):
        _state["kernels"] = False
        return None
    _state["kernels"] = {1: g["_solve_pieper"], 2: g["_solve_ur"], 3: g["_solve_free"], 4: g["_solve_free1"],
                        "pick": g["_pick"]}
    return _state["kernels"]
