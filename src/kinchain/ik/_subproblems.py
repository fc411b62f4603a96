"""The NumPy closed-form solvers behind `ik_all` (ik/analytic.py): Paden-Kahan subproblems, families.

Everything here is batched over targets (no Python loop over the batch; loops run
over the fixed number of branches only) and works on the zero-configuration screw
geometry of a chain (`analytic._Geometry`): unit axes ``w_i`` and points ``r_i`` in
the base frame. Each family solver takes ``(plan, R_P, p_P)`` with
``P = T @ inv(M) = e_1 ... e_n`` and returns joint values ``v`` (N, k, n) and
singular flags (N, k); ik/analytic.py re-checks every candidate with FK.
"""

from __future__ import annotations

import numpy as np

from ._analytic_kernels import TINY_Q6

_TINY = 1e-18          # relative squared projection below which an angle is undetermined


# ---------------------------------------------------------------------------
# Paden-Kahan subproblems, batched. Axes are constant (3,) unit vectors; the
# vectors u, v are relative to a point on the axis and broadcast over batches.
# ---------------------------------------------------------------------------
def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]   # 3-vectors; einsum costs more


def _cross(a, b):
    """a x b over the last axis (np.cross costs ~10x more on small arrays: axis moves and checks)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _rot(w, theta, u):
    """Rotate vectors u (..., 3) about the unit axis w by theta (...) (Rodrigues)."""
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    return u * c + _cross(w, u) * s + w * (_dot(u, w)[..., None] * (1.0 - c))


def _perp(w, u):
    return u - w * _dot(u, w)[..., None]


def _pk1(w, u, v, default, tiny=_TINY):
    """theta with rot(w, theta) u parallel to v in the plane normal to w; (theta, undetermined)."""
    up, vp = _perp(w, u), _perp(w, v)
    free = _dot(up, up) * _dot(vp, vp) <= tiny * np.maximum(_dot(u, u) * _dot(v, v), 1e-300)
    theta = np.arctan2(_dot(_cross(up, vp), w), _dot(up, vp))
    return np.where(free, default, theta), free


def _pk3(w, u, v, delta2, clip=False):
    """Both theta with |proj(rot(w, theta) u - v)|^2 = delta2 (plane normal to w): (..., 2), coincide.

    Out of reach gives NaN, or with `clip` the closest angles."""
    up, vp = _perp(w, u), _perp(w, v)
    a2, b2 = _dot(up, up), _dot(vp, vp)
    theta0 = np.arctan2(_dot(_cross(up, vp), w), _dot(up, vp))
    with np.errstate(invalid="ignore", divide="ignore"):
        cphi = (a2 + b2 - delta2) / (2.0 * np.sqrt(a2 * b2))
    phi = np.arccos(np.where(clip | (np.abs(cphi) <= 1.0 + 1e-9), np.clip(cphi, -1.0, 1.0), np.nan))
    return np.stack([theta0 + phi, theta0 - phi], axis=-1), np.abs(cphi) >= 1.0 - 1e-12


def _pk4(w, u, a, h, default):
    """Both theta with a . rot(w, theta) u = h: (..., 2), coincide-or-undetermined mask."""
    up = _perp(w, u)
    A, B = _dot(up, a), _dot(_cross(w, up), a)
    C = h - _dot(a, w) * _dot(u, w)
    rho = np.hypot(A, B)
    free = rho * rho <= _TINY
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = C / rho
    phi = np.arccos(np.where(np.abs(ratio) <= 1.0 + 1e-9, np.clip(ratio, -1.0, 1.0), np.nan))
    base = np.arctan2(B, A)
    theta = np.stack([base + phi, base - phi], axis=-1)
    theta = np.where(np.asarray(free)[..., None], default, theta)
    return theta, free | (np.abs(ratio) >= 1.0 - 1e-12)


def _pk2(w1, w2, u, v, defaults):
    """Both (theta1, theta2) with rot(w1, theta1) rot(w2, theta2) u = v; each (..., 2), flags."""
    c12 = float(w1 @ w2)
    n12 = _cross(w1, w2)
    s2 = float(n12 @ n12)
    alpha = (_dot(w1, v) - c12 * _dot(w2, u)) / s2
    beta = (_dot(w2, u) - c12 * _dot(w1, v)) / s2
    g2 = (_dot(u, u) - alpha ** 2 - beta ** 2 - 2.0 * alpha * beta * c12) / s2
    scale = np.maximum(_dot(u, u), 1e-300)
    gamma = np.sqrt(np.where(g2 >= -1e-9 * scale, np.maximum(g2, 0.0), np.nan))
    gamma = np.stack([gamma, -gamma], axis=-1)[..., None]
    z = alpha[..., None, None] * w1 + beta[..., None, None] * w2 + gamma * n12
    th2, f2 = _pk1(w2, u[..., None, :], z, defaults[1])
    th1, f1 = _pk1(w1, z, v[..., None, :], defaults[0])
    coincide = np.abs(g2) <= 1e-12 * scale
    return th1, th2, f1 | f2 | coincide[..., None]


# ---------------------------------------------------------------------------
# Family solvers: (plan, R_P (N, 3, 3), p_P (N, 3)) -> joint values v (N, k, n), singular (N, k)
# with P = T @ inv(M) = e_1 ... e_n (product of exponentials).
# ---------------------------------------------------------------------------
def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rotmat(w, theta):
    """Rotation matrices (..., 3, 3) about the unit axis w by theta (...)."""
    K = _skew(w)
    s, c = np.sin(theta)[..., None, None], np.cos(theta)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _unit_perp(w):
    e = np.zeros(3)
    e[int(np.argmin(np.abs(w)))] = 1.0
    x = _cross(w, e)
    return x / np.linalg.norm(x)


def _mv(R, x):
    return np.einsum("...ij,...j->...i", R, x)


def _mtv(R, x):
    return np.einsum("...ji,...j->...i", R, x)


def _wrist(geo, R_w):
    """Spherical wrist R_w = R4 R5 R6 (..., 3, 3): v4, v5, v6 (..., 2) (noflip, flip) and flags."""
    w4, w5, w6 = geo.w[3], geo.w[4], geo.w[5]
    d = geo.default
    th4, th5, f45 = _pk2(w4, w5, w6, _mv(R_w, w6), (d[3], d[4]))
    x6 = _unit_perp(w6)
    y = _rot(w5, -th5, _rot(w4, -th4, _mv(R_w, x6)[..., None, :]))
    th6, f6 = _pk1(w6, x6, y, d[5])
    return th4, th5, th6, f45 | f6


def _assemble(shape, joints, flags):
    """Broadcast per-joint arrays and flags to `shape` and flatten the branch axes."""
    V = np.stack([np.broadcast_to(v, shape) for v in joints], axis=-1)
    S = np.zeros(shape, dtype=bool)
    for f in flags:
        S = S | f
    N, k = shape[0], int(np.prod(shape[1:]))
    return V.reshape(N, k, len(joints)), S.reshape(N, k)


def _pieper_order(geo):
    """(elbow root, shoulder root) of each label pair left-up, left-down, right-up, right-down."""
    return [(1, 1), (0, 1), (0, 0), (1, 0)] if not geo.prismatic[2] else [(0, 1), (1, 1), (0, 0), (1, 0)]


def _solve_pieper_intersect(plan, R_P, p_P):
    """Axes 1, 2 meet at s: |p_w - s| fixes joint 3, subproblem 2 gives joints 1, 2."""
    geo, c, s = plan.geo, plan.data["c"], plan.data["s"]
    w, r, d = geo.w, geo.r, geo.default
    p_w = _mv(R_P, c) + p_P
    D2 = _dot(p_w - s, p_w - s)
    if geo.prismatic[2]:
        b = float(w[2] @ (c - s))
        disc = b * b - float((c - s) @ (c - s)) + D2
        tol = 1e-12 * geo.scale ** 2
        root = np.sqrt(np.where(disc >= -tol, np.maximum(disc, 0.0), np.nan))
        v3 = np.stack([-b + root, -b - root], axis=-1)
        f3 = np.abs(disc) <= tol
        Y = c + v3[..., None] * w[2]
        R3 = np.broadcast_to(np.eye(3), v3.shape + (3, 3))
    else:
        h = float(w[2] @ (c - s))
        v3, f3 = _pk3(w[2], c - r[2], s - r[2], D2 - h * h)
        Y = r[2] + _rot(w[2], v3, c - r[2])
        R3 = _rotmat(w[2], v3)
    th1, th2, f12 = _pk2(w[0], w[1], Y - s, (p_w - s)[:, None, :], (d[0], d[1]))   # (N, elbow, shoulder)
    R_123 = _rotmat(w[0], th1) @ _rotmat(w[1], th2) @ R3[:, :, None]
    th4, th5, th6, fw = _wrist(geo, np.swapaxes(R_123, -1, -2) @ R_P[:, None, None])
    shape = th4.shape
    V, S = _assemble(shape, [th1[..., None], th2[..., None], v3[:, :, None, None], th4, th5, th6],
                     [f3[:, None, None, None], f12[..., None], fw])
    # (N, elbow root, shoulder root, wrist) -> label order (shoulder, elbow, wrist): shoulder=left is
    # the -gamma root of subproblem 2; elbow=up is the -phi root of subproblem 3 for shoulder=left and
    # the +phi root for shoulder=right (so that "up" is the same side of the arm in both shoulders;
    # for the Puma 560 this reproduces Corke's l/r, u/d, n/f letters); reach=far is the longer joint 3.
    N = shape[0]
    e_idx, s_idx = np.array(_pieper_order(geo)).T
    V = V.reshape(N, 2, 2, 2, 6)[:, e_idx, s_idx].reshape(N, 8, 6)
    S = S.reshape(N, 2, 2, 2)[:, e_idx, s_idx].reshape(N, 8)
    return V, S


def _solve_pieper_parallel(plan, R_P, p_P):
    """Axes 1, 2 parallel: the height along them fixes joint 3, then a planar 2R gives joints 2, 1."""
    geo, c = plan.geo, plan.data["c"]
    w, r, d = geo.w, geo.r, geo.default
    p_w = _mv(R_P, c) + p_P
    v3, f3 = _pk4(w[2], c - r[2], w[0], _dot(p_w - r[2], w[0]), d[2])          # (N, lift)
    Y = r[2] + _rot(w[2], v3, c - r[2])
    rad = _perp(w[0], p_w - r[0])
    v2, f2 = _pk3(w[1], Y - r[1], r[0] - r[1], _dot(rad, rad)[:, None])       # (N, lift, elbow)
    X = r[1] + _rot(w[1], v2, (Y - r[1])[:, :, None, :])
    v1, f1 = _pk1(w[0], X - r[0], (p_w - r[0])[:, None, None, :], d[0])
    R_123 = _rotmat(w[0], v1) @ _rotmat(w[1], v2) @ _rotmat(w[2], v3)[:, :, None]
    th4, th5, th6, fw = _wrist(geo, np.swapaxes(R_123, -1, -2) @ R_P[:, None, None])
    return _assemble(th4.shape, [v1[..., None], v2[..., None], v3[:, :, None, None], th4, th5, th6],
                     [f3[:, None, None, None], f2[:, :, None, None], f1[..., None], fw])


def _trig_quartic(h, rho2, plan, theta):
    """f(theta3) whose zeros are the joint-3 solutions of the general 3R position problem."""
    geo, (_, _, Ginv, dv) = plan.geo, plan.data["frame"]
    w, r = geo.w, geo.r
    c, r2 = plan.data["c"], plan.data["r2"]
    Y = r[2] + _rot(w[2], theta, c - r[2])
    wv = Y - r2
    wpar = _dot(wv, w[1])
    ww = _dot(wv, wv)
    C1 = h - float(w[0] @ dv) - float(w[0] @ w[1]) * wpar
    C2 = rho2 - float(dv @ dv) - ww - 2.0 * float(dv @ w[1]) * wpar
    za = Ginv[0, 0] * C1 + Ginv[0, 1] * C2
    zb = Ginv[1, 0] * C1 + Ginv[1, 1] * C2
    return za * za + zb * zb - (ww - wpar * wpar), Y, wv, wpar, za, zb


def _quartic_frame(plan):
    frame = plan.data.get("frame")
    if frame is None:
        w = plan.geo.w
        ea = _perp(w[1], w[0])
        ea = ea / np.linalg.norm(ea)
        eb = _cross(w[1], ea)
        dv = plan.data["r2"] - plan.data["r1"]
        G = np.array([[w[0] @ ea, w[0] @ eb], [2.0 * (dv @ ea), 2.0 * (dv @ eb)]])
        frame = plan.data["frame"] = (ea, eb, np.linalg.inv(G), dv)
    return frame


def _solve_pieper_general(plan, R_P, p_P):
    """General axes 1-3: joint 3 from a degree-2 trig polynomial (up to 4 real roots)."""
    geo, c, r1 = plan.geo, plan.data["c"], plan.data["r1"]
    w, d = geo.w, geo.default
    ea, eb, Ginv, dv = _quartic_frame(plan)
    p_w = _mv(R_P, c) + p_P
    h, rho2 = _dot(p_w - r1, w[0])[:, None], _dot(p_w - r1, p_w - r1)[:, None]
    ts = 2.0 * np.pi * np.arange(5) / 5.0
    f = _trig_quartic(h, rho2, plan, ts)[0]                                        # (N, 5)
    A0 = f.mean(axis=-1)
    A1, B1 = 0.4 * f @ np.cos(ts), 0.4 * f @ np.sin(ts)
    A2, B2 = 0.4 * f @ np.cos(2 * ts), 0.4 * f @ np.sin(2 * ts)
    lead = 0.5 * (A2 - 1j * B2)
    lead = np.where(np.abs(lead) < 1e-300, 1e-300, lead)
    comp = np.zeros(f.shape[:1] + (4, 4), dtype=complex)
    comp[:, 0, :] = -np.stack([0.5 * (A1 - 1j * B1), A0, 0.5 * (A1 + 1j * B1), 0.5 * (A2 + 1j * B2)],
                              -1) / lead[:, None]
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    v3 = np.sort(np.angle(np.linalg.eigvals(comp)), axis=-1)                        # (N, arm)
    for _ in range(3):   # Newton polish: f evaluated geometrically, f' from the trig coefficients
        fv = _trig_quartic(h, rho2, plan, v3)[0]
        df = -A1[:, None] * np.sin(v3) + B1[:, None] * np.cos(v3) \
            - 2 * A2[:, None] * np.sin(2 * v3) + 2 * B2[:, None] * np.cos(2 * v3)
        step = np.where(np.abs(df) > 1e-12 * (np.abs(fv) + 1e-300), fv / np.where(df == 0, 1.0, df), 0.0)
        v3 = v3 - np.clip(step, -0.1, 0.1)
    _, Y, wv, wpar, za, zb = _trig_quartic(h, rho2, plan, v3)
    wperp = wv - wpar[..., None] * w[1]
    xa, xb = _dot(wperp, ea), _dot(wperp, eb)
    f2 = xa * xa + xb * xb <= _TINY
    v2 = np.where(f2, d[1], np.arctan2(zb, za) - np.arctan2(xb, xa))
    X = plan.data["r2"] + _rot(w[1], v2, Y - plan.data["r2"])
    v1, f1 = _pk1(w[0], X - r1, (p_w - r1)[:, None, :], d[0])
    R_123 = _rotmat(w[0], v1) @ _rotmat(w[1], v2) @ _rotmat(w[2], v3)
    th4, th5, th6, fw = _wrist(geo, np.swapaxes(R_123, -1, -2) @ R_P[:, None])
    return _assemble(th4.shape, [v1[..., None], v2[..., None], v3[..., None], th4, th5, th6],
                     [f1[..., None], f2[..., None], fw])


def _solve_parallel3(plan, R_P, p_P):
    """UR family: joint 1 from the height of the axis-5/6 point, joint 5, joint 6, planar 3R."""
    geo, o = plan.geo, plan.data["o"]
    w, r, d = geo.w, geo.r, geo.default
    wp = w[1]
    p_o = _mv(R_P, o) + p_P
    th, f1 = _pk4(w[0], p_o - r[0], wp, float(wp @ (o - r[0])), -d[0])
    v1 = -th                                                                       # (N, shoulder)
    R1wp = _rot(w[0], v1, wp)                                                      # R1 wp, (N, 2, 3)
    v5, f5 = _pk4(w[4], w[5], wp, _dot(R1wp, _mv(R_P, w[5])[:, None, :]), d[4])   # (N, shoulder, wrist)
    X = _mtv(R_P[:, None], R1wp)[:, :, None, :]
    v6, f6 = _pk1(w[5], X, _rot(w[4], -v5, wp), d[5], TINY_Q6)   # (why this threshold: _analytic_kernels)
    x = r[4] + _rot(w[4], -v5, r[3] - r[4])
    if np.any(f6):
        # axis 6 parallel to axes 2-4: joint 6 is free; put the wrist point (r4) at the middle of the
        # elbow's reach (elbow near 90 deg) rather than at q6 = 0, so a reachable pose keeps solutions
        e1r2 = r[0] + _rot(w[0], v1, r[1] - r[0])
        line = _mtv(R_P[:, None], e1r2 - p_P[:, None])[:, :, None, :]
        reach2 = _dot(_perp(wp, r[2] - r[1]), _perp(wp, r[2] - r[1])) + _dot(_perp(wp, r[3] - r[2]),
                                                                             _perp(wp, r[3] - r[2]))
        alt = _pk3(w[5], x - r[5], line - r[5], reach2, clip=True)[0][..., 0]
        v6 = np.where(f6, -alt, v6)
    # Q = e1^-1 P e6^-1 e5^-1 = e2 e3 e4: where it takes r4, and its rotation
    x = r[5] + _rot(w[5], -v6, x - r[5])
    x = _mv(R_P[:, None, None], x) + p_P[:, None, None]
    q4 = r[0] + _rot(w[0], -v1[..., None], x - r[0])                              # (N, 2, 2, 3)
    rad = _perp(wp, q4 - r[1])
    v3, f3 = _pk3(w[2], r[3] - r[2], r[1] - r[2], _dot(rad, rad))                 # (N, s, w, elbow)
    Y = r[2] + _rot(w[2], v3, r[3] - r[2])
    v2, f2 = _pk1(w[1], Y - r[1], q4[..., None, :] - r[1], d[1])
    x4 = _unit_perp(w[3])
    R_Q = (_rotmat(w[0], -v1)[:, :, None] @ R_P[:, None, None]
           @ _rotmat(w[5], -v6) @ _rotmat(w[4], -v5))                             # (N, 2, 2, 3, 3)
    y = _rot(w[2], -v3, _rot(w[1], -v2, _mv(R_Q[..., None, :, :], x4)))
    v4, f4 = _pk1(w[3], x4, y, d[3])
    shape = v4.shape
    return _assemble(shape, [v1[:, :, None, None], v2, v3, v4, v5[..., None], v6[..., None]],
                     [f1[:, None, None, None], f5[..., None, None], f6[..., None], f3[..., None], f2, f4])


def _solve_planar(plan, R_P, p_P):
    """2R/3R with parallel axes: planar 2R to the last axis (3R) or the tool point (2R).

    A 2R arm whose tool origin lies on axis 2 has one solution: joint 1 from the
    position, joint 2 from the orientation (label "elbow=none")."""
    geo = plan.geo
    w, r, d = geo.w, geo.r, geo.default
    n = w.shape[0]
    pt = r[2] if n == 3 else geo.M[:3, 3]
    target = _mv(R_P, pt) + p_P
    if plan.data.get("point_on_last"):   # 2R whose tool origin is on axis 2: q1 from it, q2 from R
        v1, f1 = _pk1(w[0], pt - r[0], target - r[0], d[0])
        x2 = _unit_perp(w[1])
        v2, f2 = _pk1(w[1], x2, _rot(w[0], -v1, _mv(R_P, x2)), d[1])
        return _assemble(v1.shape + (1,), [v1[:, None], v2[:, None]], [(f1 | f2)[:, None]])
    rad = _perp(w[0], target - r[0])
    v2, f2 = _pk3(w[1], pt - r[1], r[0] - r[1], _dot(rad, rad))                    # (N, elbow)
    X = r[1] + _rot(w[1], v2, pt - r[1])
    v1, f1 = _pk1(w[0], X - r[0], (target - r[0])[:, None, :], d[0])
    joints, flags = [v1, v2], [f1, f2[..., None]]
    if n == 3:
        x3 = _unit_perp(w[2])
        y = _rot(w[1], -v2, _rot(w[0], -v1, _mv(R_P, x3)[:, None, :]))
        v3, f3 = _pk1(w[2], x3, y, d[2])
        joints.append(v3)
        flags.append(f3)
    return _assemble(v1.shape, joints, flags)
