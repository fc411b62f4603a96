"""DH parameters for a compiled chain (URDF robots and any other chain).

`dh_from_chain` reads the joint axes as lines in space at q = 0 and places DH
frames on their common normals (Spong's rules for "standard", Craig's for
"modified"); the base and tool transforms take what the table cannot hold.
With base and tool free, every chain whose joints are each driven by one
variable with multiplier +-1 has an exact DH description; coupled (mimic)
joints do not. See docs/urdf.md#finding-dh-parameters. It works on a `Chain` and returns plain
`Link` rows, so it sits below `SerialRobot`, whose `from_chain_dh` builds the
robot from them (``kinchain.io.urdf.chain_to_dh`` is the same for a robot or chain).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import se3, so3
from .._checks import check_choice, check_positive
from .chain import Chain, chain_from_dh, fk_chain_numpy
from .link import Link

__all__ = ["dh_from_chain"]


def dh_from_chain(chain: Chain, convention: str = "standard", *, qlim: ArrayLike | None = None,
                  joint_names=None, tol: float = 1e-9) -> tuple[tuple[Link, ...], np.ndarray, np.ndarray]:
    """DH rows plus base and tool transforms with the same FK as `chain`.

    Parameters
    ----------
    chain : Chain
        A compiled chain, e.g. ``robot.chain`` of a robot from a URDF file.
    convention : {"standard", "modified"}
        "standard": A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha); "modified" (Craig):
        A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d).
    qlim : array_like, shape (n, 2), optional
        Joint limits copied into the rows (default unlimited).
    joint_names : sequence of str, optional
        Names copied into the rows and used in error messages (default q1..qn).
    tol : float
        Axes closer than this to parallel (sine of the angle) or to intersecting
        (distance, model unit) are treated as such; default 1e-9. Parameters and
        limits within ``min(tol, 1e-9)`` of 0, of a whole degree (multiples of
        pi/2 included) or, for lengths, of a number with 4 decimals are set to
        exactly that, so files that round pi/2 to 11 digits give a clean table.

    Returns
    -------
    links : tuple of Link
        The zero angles are in each row's ``offset`` (revolute) or ``offset``
        along d (prismatic).
    base, tool : ndarray, shape (4, 4)
        ``chain_from_dh(links, convention, base=base, tool=tool)`` has the FK
        of `chain` for every q (the intermediate frames differ: DH frames are
        not URDF link frames).

    Raises
    ------
    ValueError
        When a joint is coupled to another (mimic) or scaled, naming the joints.

    Examples
    --------
    >>> from kinchain.robot.chain import chain_from_dh
    >>> arm = chain_from_dh([Link(a=1.0, alpha=np.pi / 2), Link(a=0.5, d=0.2)], "standard")
    >>> links, base, tool = dh_from_chain(arm)
    >>> q = np.array([0.3, -0.7])
    >>> dh = chain_from_dh(links, "standard", base=base, tool=tool)
    >>> bool(np.allclose(fk_chain_numpy(dh, q), fk_chain_numpy(arm, q), atol=1e-12))
    True
    """
    if not isinstance(chain, Chain):
        raise TypeError(f"`chain` must be a kinchain.robot.chain.Chain; got {type(chain).__name__}.")
    check_choice(convention, "convention", ("standard", "modified"))
    tol = check_positive(tol, "tol")
    snap = min(tol, 1e-9)   # rounding noise is far below; a coarse `tol` must not move real parameters
    n = chain.n
    names = tuple(joint_names) if joint_names is not None else tuple(f"q{i + 1}" for i in range(n))
    qlim = np.tile([-np.inf, np.inf], (n, 1)) if qlim is None else np.asarray(qlim, dtype=float)
    motion, sign = _driving(chain, names)
    frames = fk_chain_numpy(chain, np.zeros(n), all_frames=True)
    lines = []
    for k, i in enumerate(motion):
        F = frames[i] @ chain.pre[i]
        lines.append((F[:3, 3], sign[k] * (F[:3, :3] @ chain.axis[i])))
    T_tool = frames[-1]
    lines.append((T_tool[:3, 3], T_tool[:3, 2]))
    dh_frames = _place_frames(lines, convention, tol, T_tool[:3, 0])
    links = tuple(_link(se3.inv(dh_frames[k]) @ dh_frames[k + 1], convention, qlim[k], names[k],
                        bool(chain.prismatic[motion[k]]), snap) for k in range(n))
    base, tool = _snap_pose(dh_frames[0], snap), _snap_pose(se3.inv(dh_frames[-1]) @ T_tool, snap)
    _verify(chain, chain_from_dh(links, convention, base=base, tool=tool), convention)
    return links, base, tool


def _driving(ch, names):
    """Motion index and sign (+-1) driven by each variable; ValueError for coupled joints."""
    C = np.eye(ch.n_motions) if ch.coupling is None else ch.coupling
    motion, sign = [], []
    for k in range(ch.n):
        rows = np.flatnonzero(C[:, k])
        if len(rows) != 1:
            raise ValueError(f"joint {names[k]!r} drives {len(rows)} joint motions (mimic coupling); "
                             "a DH table has one motion per joint variable.")
        i = int(rows[0])
        others = [names[j] for j in np.flatnonzero(C[i]) if j != k]
        if others:
            raise ValueError(f"joint pair {names[k]!r}/{others[0]!r}: one joint motion follows both; "
                             "a DH table cannot express coupled joints.")
        if abs(abs(C[i, k]) - 1.0) > 1e-12:
            raise ValueError(f"joint {names[k]!r} moves with multiplier {C[i, k]:g}; a DH joint moves "
                             "with multiplier 1.")
        if motion and i < motion[-1]:
            raise ValueError(f"joint pair {names[k - 1]!r}/{names[k]!r}: variables are not in chain "
                             "order, so no DH table keeps the joint vector's order.")
        motion.append(i)
        sign.append(float(np.sign(C[i, k])))
    return motion, sign


def _place_frames(lines, convention, tol, tool_x):
    """DH frames 0..n in the robot's base coordinates; lines[k] = axis k+1, lines[n] = tool z.

    A standard table's last frame is the tool frame itself when the tool's z
    axis lies on the last joint axis (the usual flange), so `tool` is then a
    pure rotation about z at most.
    """
    o, x = np.zeros(3), np.array([1.0, 0.0, 0.0])
    fa, fb, x = _normal(o, x, (o, np.array([0.0, 0.0, 1.0])), lines[0], tol)
    frames = [_frame(fb, x, lines[0][1])]   # frame 0: z on axis 1, x from the base z-axis
    for k in range(len(lines) - 1):
        A, B = lines[k], lines[k + 1]
        fa, fb, x = _normal(frames[-1][:3, 3], frames[-1][:3, 0], A, B, tol)
        if convention == "standard":
            last = k == len(lines) - 2
            if last and np.allclose(fa, fb, rtol=0, atol=tol) and np.linalg.norm(np.cross(A[1], B[1])) < tol:
                fb, x = B[0], tool_x   # the tool lies on the last axis: end the table at the tool
            frames.append(_frame(fb, x, B[1]))   # frame k+1 ends link k+1, z along the next axis
        else:
            frames.append(_frame(fa, x, A[1]))   # frame k+1 sits on axis k+1
    return frames


def _normal(o_prev, x_prev, A, B, tol):
    """Feet (on A, on B) and unit direction x of the common normal from line A to line B.

    Ties are broken towards the previous frame: for parallel lines the normal
    passes through o_prev's projection on A (d = 0), x points to x_prev's side
    (so |theta offset| <= 90 deg; `a` is then signed), and for coincident
    lines x is x_prev.
    """
    (pa, ua), (pb, ub) = A, B
    fa = pa + np.dot(o_prev - pa, ua) * ua
    cr = np.cross(ua, ub)
    s = float(np.linalg.norm(cr))
    if s < tol:
        fb = pb + np.dot(fa - pb, ub) * ub
        gap = fb - fa
        if np.linalg.norm(gap) < tol:
            return fa, fa, _perpendicular(x_prev, ub)
        return fa, fb, _towards(gap / np.linalg.norm(gap), x_prev)
    w0 = pa - pb
    b, d, e = np.dot(ua, ub), np.dot(ua, w0), np.dot(ub, w0)
    den = 1.0 - b * b
    fa = pa + ((b * e - d) / den) * ua
    fb = pb + ((e - b * d) / den) * ub
    n = cr / s
    dist = float(np.dot(fb - fa, n))
    if abs(dist) < tol:
        return fa, fa, _towards(n, x_prev)
    return fa, fb, _towards(math.copysign(1.0, dist) * n, x_prev)


def _towards(x, x_prev):
    """x or -x, whichever keeps the joint's zero angle within +-90 deg (a may turn negative)."""
    return -x if np.dot(x, x_prev) < -1e-12 else x


def _perpendicular(x, z):
    x = x - np.dot(x, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    return x / np.linalg.norm(x)


def _frame(origin, x, z):
    z = z / np.linalg.norm(z)
    x = _perpendicular(x, z)
    return se3.from_rt(np.stack([x, np.cross(z, x), z], axis=-1), origin)


def _link(T, convention, lim, name, prismatic, tol):
    R, p = T[:3, :3], T[:3, 3]
    if convention == "standard":   # Rz(theta) Tz(d) Tx(a) Rx(alpha)
        theta, alpha = math.atan2(R[1, 0], R[0, 0]), math.atan2(R[2, 1], R[2, 2])
        d, a = p[2], p[0] * math.cos(theta) + p[1] * math.sin(theta)
    else:                          # Rx(alpha) Tx(a) Rz(theta) Tz(d)
        theta, alpha = math.atan2(-R[0, 1], R[0, 0]), math.atan2(-R[1, 2], R[2, 2])
        a, d = p[0], -p[1] * math.sin(alpha) + p[2] * math.cos(alpha)
    snap_q = _snap_length if prismatic else _snap_angle
    qlim = None if np.all(np.isinf(lim)) else tuple(v if math.isinf(v) else snap_q(float(v), tol) for v in lim)
    a, d = _snap_length(a, tol), _snap_length(d, tol)
    alpha, theta = _snap_angle(alpha, tol), _snap_angle(theta, tol)
    kw = {"a": a, "alpha": alpha, "qlim": qlim, "name": name}
    if prismatic:
        return Link(theta=theta, d=0.0, offset=d, joint="prismatic", **kw)
    return Link(theta=0.0, d=d, offset=theta, joint="revolute", **kw)


_DEG = math.pi / 180.0   # the factor kinchain.io uses for "angles: deg", so snapped angles save as whole degrees


def _snap_angle(x: float, tol: float) -> float:
    """x exactly k deg (0, 90, 180, 170 ...) when within `tol` rad of it; else x."""
    k = round(x / _DEG)
    return k * _DEG if abs(x - k * _DEG) <= tol else float(x)


def _snap_length(x: float, tol: float) -> float:
    """x as 0 or a number of at most 4 decimals when within `tol` of it, else without ulp noise.

    The noise of extraction (``d: -1.0e-12``) and of files that round pi/2 to 11
    digits is far below `tol`; a length of 4 decimals (0.1 mm in m) is a round number.
    """
    x = float(x)
    if abs(x) <= tol:
        return 0.0
    r = round(x, 4)
    if abs(x - r) <= tol:
        return r
    short = float(f"{x:.14g}")   # 0.6119999999999999 -> 0.612
    return short if abs(short - x) <= 4 * np.spacing(abs(x)) else x


def _snap_pose(T, tol):
    """T with its rpy angles and translation snapped (`_snap_angle`, `_snap_length`) when R moves by <= tol."""
    T = np.array(T, dtype=float)
    rpy = so3.to_rpy(T[:3, :3])
    R = so3.from_rpy([_snap_angle(float(a), tol) for a in rpy])
    out = np.eye(4)
    out[:3, :3] = R if np.max(np.abs(R - T[:3, :3])) <= tol else T[:3, :3]
    out[:3, 3] = [_snap_length(v, tol) for v in T[:3, 3]]
    return out


def _verify(chain, dh, convention):
    """FK of the DH table must match at a few configurations (guards the frame placement)."""
    n = chain.n
    q = np.stack([np.zeros(n), np.linspace(-1.3, 1.1, n), np.cos(np.arange(1, n + 1) * 1.7)])
    A, B = fk_chain_numpy(chain, q), fk_chain_numpy(dh, q)   # no joint-limit warnings
    scale = max(1.0, float(np.max(np.abs(A[..., :3, 3]))))
    err = float(np.max(np.abs(A - B) / np.array([1.0, 1.0, 1.0, scale])))
    if not err <= 5e-8:   # snapping (<= 1e-9 per parameter) moves FK by a few 1e-9 at most
        raise ValueError(f"no exact {convention} DH description found (FK differs by {err:.3g}); "
                         "the joint axes are too close to degenerate for `tol`.")
