"""All closed-form IK solutions (`ik_all`) for the chain families that have them.

Every family is detected from the compiled `Chain` (robot/chain.py), never
from a model name, so standard DH, modified DH and URDF chains of the same
structure are all covered. The chain is first turned into its zero-configuration
screw geometry (joint values ``v = 0``): for each joint a unit axis ``w_i`` and a
point ``r_i`` on it, in the base frame, and the tool pose ``M``, so that
``fk(v) = e_1(v_1) ... e_n(v_n) M`` (product of exponentials). Each family is
then solved with Paden-Kahan subproblems on these axes:

``"pieper"``
    Six joints whose last three are revolute with axes through one point (a
    spherical wrist: Puma 560, Stanford arm, ...). The wrist centre fixes joints
    1-3 (axes 1, 2 intersecting: subproblem 3 then 2, also with a prismatic
    joint 3; axes 1, 2 parallel: height then planar 2R; general axes: a quartic
    in joint 3, solved as the unit-circle roots of a trig polynomial); joints
    4-6 follow from the wrist rotation (subproblem 2 then 1). Up to 8 solutions.
``"parallel3"``
    Six revolute joints with axes 2, 3, 4 parallel and axes 5, 6 intersecting
    (UR family): joint 1 (2 roots), joint 5 (2), joint 6, then the planar 3R
    (elbow, 2). Up to 8 solutions.
``"planar"``
    Two or three revolute joints with parallel axes: elbow up/down.

Each candidate is re-checked with forward kinematics; it is ``valid`` only if
the position error is at most ``tol`` times the robot's length scale (the sum
of the chain's fixed offsets) and the rotation error at most ``tol`` rad. A
candidate that misses by a little (residual between ``1e-3 * tol`` and 1e-5,
e.g. an ill-conditioned root) gets two Gauss-Newton steps and is re-checked
again, so accuracy never depends on the conditioning of one subproblem alone.
Joints that a pose leaves undetermined (a singularity: e.g. the wrist with axes
4 and 6 aligned) are set so that their ``q`` is 0 and the solution is flagged
``singular``; for the UR family at q5 = 0, joint 6 is instead chosen so that the
wrist point sits at the middle of the elbow's reach, which keeps every reachable
pose solvable.

The batched NumPy solvers live in ``robot/_analytic_solvers.py`` (the
reference). With Numba installed, the Pieper family with axes 1, 2 meeting and
the UR family run in ``robot/_analytic_kernels.py`` (same subproblems and
choices, one target per loop iteration; a few microseconds per pose).
"""

from __future__ import annotations

import itertools
import math
import sys
import time
import weakref
from dataclasses import dataclass

import numpy as np

from .._checks import as_batch, as_float_array, check_finite
from ..robot import fk as _fk
from ..robot._jit import run_split
from ._subproblems import (_perp, _pieper_order, _rotmat, _solve_parallel3, _solve_pieper_general,
                                _solve_pieper_intersect, _solve_pieper_parallel, _solve_planar, _unit_perp)
from ..robot.chain import Chain

__all__ = ["IKSolutions", "default_free_joint", "family", "ik_all", "nearest", "supported"]

_GEOM_TOL = 1e-9       # relative tolerance of the structure tests (parallel, intersecting)
_SUPPORTED = ("6 joints with a spherical wrist or a spherical shoulder (Pieper), 6 revolute joints with axes "
              "2-4 parallel and axes 5, 6 intersecting (UR family), 2-3 parallel revolute joints (planar), or "
              "7 revolute joints of which one, held fixed, leaves one of these")


class IKSolutions:
    """Every analytic IK solution for a batch of target poses (read-only views of packed arrays).

    Attributes
    ----------
    q : ndarray, shape (..., k, n)
        Joint solutions (rad for revolute joints, deg with ``degrees=True``;
        the robot's unit for prismatic ones), NaN where ``valid`` is False.
        Not filtered by joint limits. Revolute angles are wrapped to
        (-pi, pi]; if that value lies outside the joint's limits but the
        value + 2 pi or - 2 pi lies inside, that one is returned. For a
        7-joint arm the fixed joint ``free_joint`` holds ``free`` (wrapped
        the same way).
    valid : ndarray of bool, shape (..., k)
        True where slot k holds a real solution that passed the FK re-check.
    within_limits : ndarray of bool, shape (..., k)
        ``valid`` and every joint within ``robot.qlim``.
    singular : ndarray of bool, shape (..., k)
        The solution is at a singularity of its branch: a joint was left
        undetermined by the pose (set to q = 0; for the UR family's q5 = 0,
        q6 is chosen as the module docstring says) or two branches coincide.
    position_error, rotation_error : ndarray, shape (..., k)
        FK re-check of the candidate in slot k (model unit, rad); NaN where no
        candidate exists (e.g. an unreachable pose).
    residual : ndarray, shape (..., k)
        ``max(position_error / length_scale, rotation_error)``; a candidate is
        valid when it is at most ``tol``.
    branch : tuple of str, length k
        Label of each slot, the same for every pose in the batch, e.g.
        ``"shoulder=left elbow=up wrist=noflip"`` (see `ik_all` for how each
        word is defined).
    family : str
        ``"pieper"`` (spherical wrist), ``"pieper_shoulder"`` (spherical
        shoulder: first three axes through one point), ``"parallel3"`` or
        ``"planar"``; for a 7-joint arm the family of the remaining six joints.
    length_scale : float
        The robot's length scale used for the position tolerance.
    free_joint : int or None
        7-joint arms: index (0-based, into ``q``) of the joint held fixed; None otherwise.
    free : ndarray, shape (...), or None
        7-joint arms: the value of the fixed joint for each pose of the batch (as
        given, broadcast with the batch of `T`; deg with ``degrees=True``).
    """

    __slots__ = ("_Q", "_F", "_B", "_shape", "branch", "family", "length_scale", "free_joint", "free")

    def __init__(self, Q, F, B, shape, branch, family, length_scale, free_joint=None, free=None):
        # Q (N, k, n) joint values, F (N, k, 3) position/rotation error and residual,
        # B (N, k, 3) bool valid / within limits / singular; shape = batch + (k,)
        self._Q, self._F, self._B, self._shape = Q, F, B, shape
        self.branch, self.family, self.length_scale = branch, family, length_scale
        self.free_joint, self.free = free_joint, free

    @property
    def q(self) -> np.ndarray:
        return self._Q.reshape(self._shape + self._Q.shape[-1:])

    @property
    def valid(self) -> np.ndarray:
        return self._B[..., 0].reshape(self._shape)

    @property
    def within_limits(self) -> np.ndarray:
        return self._B[..., 1].reshape(self._shape)

    @property
    def singular(self) -> np.ndarray:
        return self._B[..., 2].reshape(self._shape)

    @property
    def position_error(self) -> np.ndarray:
        return self._F[..., 0].reshape(self._shape)

    @property
    def rotation_error(self) -> np.ndarray:
        return self._F[..., 1].reshape(self._shape)

    @property
    def residual(self) -> np.ndarray:
        return self._F[..., 2].reshape(self._shape)

    @property
    def count(self) -> np.ndarray:
        """Number of valid solutions per pose, shape (...)."""
        return np.count_nonzero(self.valid, axis=-1)

    def __repr__(self) -> str:
        return (f"IKSolutions(family={self.family!r}, shape={self._shape}, "
                f"valid={int(np.count_nonzero(self._B[..., 0]))})")


# ---------------------------------------------------------------------------
# Chain geometry and family detection (cached per chain)
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Geometry:
    w: np.ndarray          # (n, 3) joint axes at v = 0, base frame
    r: np.ndarray          # (n, 3) a point on each axis
    M: np.ndarray          # (4, 4) tool pose at v = 0
    Minv: np.ndarray
    prismatic: np.ndarray
    default: np.ndarray    # (n,) joint value v that means q = 0 (used for undetermined joints)
    scale: float


def _geometry(chain: Chain) -> _Geometry:
    T = np.array(chain.base, dtype=float)
    w, r = [], []
    for i in range(chain.n_motions):
        F = T @ chain.pre[i]
        w.append(F[:3, :3] @ chain.axis[i])
        r.append(F[:3, 3].copy())
        T = F @ chain.post[i]
    M = T @ chain.tool
    Minv = np.eye(4)
    Minv[:3, :3] = M[:3, :3].T
    Minv[:3, 3] = -M[:3, :3].T @ M[:3, 3]
    # the same length scale as ik/numerical.py, so tolerances agree
    return _Geometry(w=np.array(w), r=np.array(r), M=M, Minv=Minv, prismatic=chain.prismatic.copy(),
                     default=chain.qoffset.copy(), scale=chain.length_scale)


def _parallel(a, b):
    return float(np.linalg.norm(np.cross(a, b))) <= _GEOM_TOL


def _closest(w1, r1, w2, r2):
    """Closest points of two non-parallel lines and their distance."""
    d = r2 - r1
    c = w1 @ w2
    den = 1.0 - c * c
    t1 = (d @ w1 - c * (d @ w2)) / den
    t2 = (c * (d @ w1) - d @ w2) / den
    p1, p2 = r1 + t1 * w1, r2 + t2 * w2
    return p1, p2, float(np.linalg.norm(p1 - p2))


def _line_dist(w, r, p):
    d = p - r
    return float(np.linalg.norm(d - w * (d @ w)))


class _Plan:
    def __init__(self, family, solver, branch, geo, **data):
        self.family, self.solver, self.branch, self.geo, self.data = family, solver, branch, geo, data


def _detect(chain: Chain) -> _Plan:
    n = chain.n
    if chain.coupling is not None and not (chain.coupling.shape == (n, n)
                                           and np.array_equal(chain.coupling, np.eye(n))):
        raise NotImplementedError("ik_all: chains with coupled (mimic) joints have no closed form here; "
                                  "use robot.ik(T) (numerical).")
    geo = _geometry(chain)
    if n == 7:
        return _detect_seven(geo)
    return _detect_geometry(geo)


def _detect_geometry(geo: _Geometry, shoulder: bool = True) -> _Plan:
    """The closed-form family of a 2-, 3- or 6-joint screw geometry (NotImplementedError naming it if none)."""
    w, r, pr = geo.w, geo.r, geo.prismatic
    n = len(w)
    tol = _GEOM_TOL * geo.scale
    why = None
    if n in (2, 3) and not pr.any():
        if all(_parallel(w[0], w[i]) for i in range(1, n)):
            if n == 2 and _line_dist(w[1], r[1], geo.M[:3, 3]) <= tol:
                return _Plan("planar", _solve_planar, ("elbow=none",), geo, point_on_last=True)
            return _Plan("planar", _solve_planar, _labels(("elbow",)), geo)
        why = "its joint axes are not all parallel"
    elif n == 6:
        c = _meet3(geo, 3, tol)
        if c is not None:
            return _detect_pieper(geo, c)
        if (not pr.any() and _parallel(w[1], w[2]) and _parallel(w[1], w[3])
                and not _parallel(w[0], w[1]) and not _parallel(w[4], w[1]) and not _parallel(w[4], w[5])):
            o, _, dist = _closest(w[4], r[4], w[5], r[5])
            if dist <= tol and _line_dist(w[1], r[1], r[2]) > tol and _line_dist(w[2], r[2], r[3]) > tol:
                return _Plan("parallel3", _solve_parallel3, _labels(("shoulder", "wrist", "elbow")), geo, o=o,
                             kernel=2)
        if shoulder and _meet3(geo, 0, tol) is not None:
            inner = _detect_pieper(_reversed(geo), _meet3(geo, 0, tol))
            return _Plan("pieper_shoulder", None, tuple(_swap_words(b) for b in inner.branch), geo, inner=inner,
                         kernel=3 if inner.data.get("kernel") == 1 else None)
        why = ("it has no spherical wrist (axes 4-6 through one point), no spherical shoulder (axes 1-3 "
               "through one point) and not axes 2-4 parallel")
    else:
        why = f"it has {n} joints"
    raise NotImplementedError(f"ik_all: no closed-form solution for this chain: {why} "
                              f"(supported: {_SUPPORTED}); use robot.ik(T) (numerical).")


def _meet3(geo, i, tol):
    """The common point of revolute axes i, i+1, i+2 (no two parallel), or None."""
    w, r, pr = geo.w, geo.r, geo.prismatic
    if pr[i:i + 3].any() or _parallel(w[i], w[i + 1]) or _parallel(w[i + 1], w[i + 2]):
        return None
    c, _, dist = _closest(w[i], r[i], w[i + 1], r[i + 1])
    return c if dist <= tol and _line_dist(w[i + 2], r[i + 2], c) <= tol else None


def _reversed(geo: _Geometry) -> _Geometry:
    """The inverse chain: P^-1 = e_n(-v_n) ... e_1(-v_1), so axes in reverse order, joint values negated."""
    eye = np.eye(4)
    return _Geometry(w=geo.w[::-1].copy(), r=geo.r[::-1].copy(), M=eye, Minv=eye, prismatic=geo.prismatic[::-1].copy(),
                     default=-geo.default[::-1], scale=geo.scale)


def _swap_words(label):
    """Branch label of the inverse chain in the arm's own terms: its wrist is the arm's shoulder."""
    words = dict(w.split("=") for w in label.split())
    out = {"shoulder": words.pop("wrist", None)}
    rest = {k: v for k, v in words.items() if k != "shoulder"}
    out.update(rest)
    out["wrist"] = words.get("shoulder")
    return " ".join(f"{k}={v}" for k, v in out.items() if v is not None)


def _screw(w, r, v):
    """4x4 motion about the line (w, r) by v (product-of-exponentials factor)."""
    E = np.eye(4)
    E[:3, :3] = _rotmat(w, np.asarray(v, dtype=float))
    E[:3, 3] = r - E[:3, :3] @ r
    return E


def _inv4(E):
    out = np.eye(4)
    out[:3, :3] = E[:3, :3].T
    out[:3, 3] = -E[:3, :3].T @ E[:3, 3]
    return out


def _sub_geometry(geo: _Geometry, j: int, vj: float, side: int):
    """Six-joint geometry left when joint j is held at joint value vj, and the target maps (L, Rm).

    e_1 ... e_7 = P becomes e'_1 ... e'_6 = L P Rm: with ``side == 0`` the axes after j are moved by
    E = e_j(vj) and Rm = E^-1; with ``side == 1`` the axes before j by E^-1 and L = E^-1."""
    E = _screw(geo.w[j], geo.r[j], vj)
    A = E if side == 0 else _inv4(E)
    w, r = geo.w.copy(), geo.r.copy()
    moved = np.arange(len(w)) > j if side == 0 else np.arange(len(w)) < j
    w[moved] = w[moved] @ A[:3, :3].T
    r[moved] = r[moved] @ A[:3, :3].T + A[:3, 3]
    keep = np.arange(len(w)) != j
    eye = np.eye(4)
    sub = _Geometry(w=w[keep], r=r[keep], M=eye, Minv=eye, prismatic=geo.prismatic[keep],
                    default=geo.default[keep], scale=geo.scale)
    return sub, (eye if side == 0 else A), (_inv4(E) if side == 0 else eye)


_FREE_ORDER = (2, 6, 0, 1, 3, 4, 5)   # default free joint: q3 (SRS arms), then q7 (Panda-like), then the rest


def _detect_seven(geo: _Geometry) -> _Plan:
    """A 7-joint arm: which joints, held fixed, leave a closed-form six-joint chain (checked lazily)."""
    if geo.prismatic.any():
        raise NotImplementedError("ik_all: 7-joint arms with a prismatic joint have no closed form here; "
                                  "use robot.ik(T) (numerical).")
    plan = _Plan("seven", None, (), geo, free={})
    reasons = []
    for j in _FREE_ORDER:
        sub = _free_plan(plan, j)
        if isinstance(sub, _Plan):
            plan.data["default_free"] = j
            return plan
        reasons.append(f"q{j + 1} fixed: {sub}")
    raise NotImplementedError("ik_all: no closed-form solution for this 7-joint chain with any one joint fixed ("
                              + "; ".join(reasons) + "); use robot.ik(T) (numerical).")


def _free_plan(plan: _Plan, j: int):
    """The plan of the 7-joint arm with joint j fixed, or the reason (str) there is none; cached."""
    cache = plan.data["free"]
    if j not in cache:
        geo = plan.geo
        side = 1 if j < (len(geo.w) - 1) / 2 else 0
        subs = []
        why = None
        for dv in (0.0, 0.7, -1.9):   # the structure must not depend on the fixed value
            try:
                subs.append(_detect_geometry(_sub_geometry(geo, j, geo.default[j] + dv, side)[0]))
            except NotImplementedError as exc:
                why = str(exc).split(": ", 2)[-1].split(" (supported")[0]
                break
        if why is None and len({(s.family, s.branch, s.data.get("kernel")) for s in subs}) > 1:
            why = "the remaining chain changes family with the fixed joint's value"
        if why is None and subs[0].family == "planar":
            why = "planar remainder"
        if why is None:
            s0 = subs[0]
            kernel = 3 if (s0.data.get("kernel") == 1 or s0.data.get("kernel") == 3) else None
            cache[j] = _Plan(s0.family, None, s0.branch, geo, j=j, side=side, kernel=kernel)
        else:
            cache[j] = why
    return cache[j]


def _detect_pieper(geo, c):
    w, r, pr = geo.w, geo.r, geo.prismatic
    tol = _GEOM_TOL * geo.scale
    if pr[0] or pr[1]:
        raise NotImplementedError("ik_all: spherical-wrist arm with a prismatic joint 1 or 2 is not supported; "
                                  "use robot.ik(T) (numerical).")
    if _parallel(w[0], w[1]):
        if pr[2] or _parallel(w[2], w[0]):
            raise NotImplementedError("ik_all: spherical-wrist arm with axes 1-3 parallel or a prismatic joint 3 "
                                      "after parallel axes 1, 2 is not supported; use robot.ik(T) (numerical).")
        return _Plan("pieper", _solve_pieper_parallel, _labels(("lift", "elbow", "wrist")), geo, c=c)
    s, s2, dist = _closest(w[0], r[0], w[1], r[1])
    if dist <= tol and not pr[2] and (_line_dist(w[2], r[2], s) <= tol or _line_dist(w[2], r[2], c) <= tol):
        raise NotImplementedError("ik_all: axis 3 passes through the shoulder or the wrist centre, so joint 3 "
                                  "cannot change their distance (a degenerate arm)")
    if dist <= tol:
        kind = "reach" if pr[2] else "elbow"
        return _Plan("pieper", _solve_pieper_intersect, _labels(("shoulder", kind, "wrist")), geo, c=c, s=s,
                     kernel=1)
    if pr[2]:
        raise NotImplementedError("ik_all: spherical-wrist arm with a prismatic joint 3 needs axes 1 and 2 to "
                                  "intersect; use robot.ik(T) (numerical).")
    return _Plan("pieper", _solve_pieper_general, tuple(f"arm={i + 1} {x}" for i in range(4)
                                                         for x in ("wrist=noflip", "wrist=flip")),
                 geo, c=c, r1=s, r2=s2)


_WORDS = {"shoulder": ("left", "right"), "elbow": ("up", "down"), "wrist": ("noflip", "flip"),
          "reach": ("far", "near"), "lift": ("a", "b")}


def _labels(names):
    return tuple(" ".join(f"{nm}={_WORDS[nm][i]}" for nm, i in zip(names, idx))
                 for idx in itertools.product((0, 1), repeat=len(names)))


_CACHE: weakref.WeakKeyDictionary[Chain, object] = weakref.WeakKeyDictionary()


def _plan(chain: Chain) -> _Plan:
    plan = chain._cache.get("ik_all")          # the chain's own cache dict: a plain lookup per call
    if type(plan) is _Plan:
        return plan
    plan = _CACHE.get(chain)
    if plan is None:
        try:
            plan = _detect(chain)
        except NotImplementedError as exc:
            plan = exc
        _CACHE[chain] = plan
    if isinstance(plan, NotImplementedError):
        raise NotImplementedError(str(plan))
    chain._cache["ik_all"] = plan
    return plan  # type: ignore[return-value]


def supported(chain: Chain) -> bool:
    """True when `chain` has a closed form here (what ``method="auto"`` asks first); cached, a dict lookup.

    Examples
    --------
    >>> from kinchain import models
    >>> supported(models.puma560().chain), supported(models.planar(4).chain)
    (True, False)
    """
    known = chain._cache.get("ik_all_supported")
    if known is None:
        try:
            _plan(chain)
            known = True
        except NotImplementedError:
            known = False
        chain._cache["ik_all_supported"] = known
    return known


def family(chain: Chain, free_joint: int | None = None) -> str:
    """Name of the closed-form family of `chain`; NotImplementedError (pointing to robot.ik) if none.

    For a 7-joint chain: the family of the six joints left when `free_joint` (default
    `default_free_joint`) is held fixed.

    Examples
    --------
    >>> from kinchain import models
    >>> family(models.puma560().chain), family(models.ur5().chain)
    ('pieper', 'parallel3')
    >>> family(models.panda().chain) == family(models.panda().chain, free_joint=6)   # q7 held by default
    True
    """
    plan = _plan(chain)
    return _seven_plan(plan, free_joint).family if plan.family == "seven" else plan.family


def default_free_joint(chain: Chain) -> int | None:
    """7-joint chains: the index of the joint `ik_all` holds fixed by default; None for other chains.

    Examples
    --------
    >>> from kinchain import models
    >>> default_free_joint(models.panda().chain), default_free_joint(models.iiwa14().chain)   # q7, q3
    (6, 2)
    >>> default_free_joint(models.puma560().chain) is None
    True
    """
    plan = _plan(chain)
    return plan.data["default_free"] if plan.family == "seven" else None


def _seven_plan(plan: _Plan, free_joint) -> _Plan:
    if free_joint is None:
        return plan.data["free"][plan.data["default_free"]]
    if isinstance(free_joint, (bool, np.bool_)) or not isinstance(free_joint, (int, np.integer)):
        raise TypeError(f"`free_joint` must be a joint index (int) or name; got {type(free_joint).__name__}.")
    j = int(free_joint)
    if not 0 <= j < 7:
        raise ValueError(f"`free_joint` must be in 0..6 (an index into q); got {j}.")
    sub = _free_plan(plan, j)
    if isinstance(sub, str):
        raise NotImplementedError(f"ik_all: no closed form with q{j + 1} (free_joint={j}) fixed: {sub}; "
                                  f"free_joint={plan.data['default_free']} has one.")
    return sub



# ---------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------
def _wrap(q, revolute, qlim):
    """Wrap revolute entries to (-pi, pi]; use q +- 2 pi instead when only that is inside the limits."""
    lo, hi = qlim[:, 0], qlim[:, 1]
    wrapped = np.pi - np.mod(np.pi - q, 2.0 * np.pi)
    out = np.where(revolute, wrapped, q)
    inside = (out >= lo) & (out <= hi)
    for shift in (2.0 * np.pi, -2.0 * np.pi):
        alt = out + shift
        use = revolute & ~inside & (alt >= lo) & (alt <= hi)
        out = np.where(use, alt, out)
        inside = inside | use
    return out


def _rotation_angle(R_a, R_b):
    """Angle of R_a^T R_b, accurate for small angles too."""
    E = np.swapaxes(R_a, -1, -2) @ R_b
    vee = np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(vee, axis=-1), 0.5 * (np.trace(E, axis1=-2, axis2=-1) - 1.0))


def _polish(chain, q, T, iterations=2, fixed=None):
    """Gauss-Newton steps on candidates q (M, n) towards targets T (M, 4, 4) (geometric Jacobian).

    Joint `fixed` (a 7-joint arm's free joint) does not move: its Jacobian column is zero."""
    for _ in range(iterations):
        F = _fk.fk_all(chain, q)
        J = np.zeros(q.shape[:-1] + (6, chain.n))
        p_tool = F[:, -1, :3, 3]
        for i in range(chain.n):
            if i == fixed:
                continue
            G = F[:, i] @ chain.pre[i]
            w = np.einsum("mij,j->mi", G[:, :3, :3], chain.axis[i])
            if chain.prismatic[i]:
                J[:, :3, i], J[:, 3:, i] = w, 0.0
            else:
                J[:, :3, i], J[:, 3:, i] = np.cross(w, p_tool - G[:, :3, 3]), w
        E = T[:, :3, :3] @ np.swapaxes(F[:, -1, :3, :3], -1, -2)
        err = np.concatenate([T[:, :3, 3] - p_tool, 0.5 * np.stack(
            [E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], -1)], axis=-1)
        dq = np.linalg.lstsq(J[0], err[0], rcond=None)[0][None] if J.shape[0] == 1 else \
            np.einsum("mij,mj->mi", np.linalg.pinv(J, rcond=1e-10), err)
        q = q + dq
    return q


def _recheck(chain, q, T, scale, position_only):
    Tq = _fk.fk(chain, q)
    pos = np.linalg.norm(Tq[..., :3, 3] - T[..., :3, 3], axis=-1)
    rot = _rotation_angle(Tq[..., :3, :3], T[..., :3, :3])
    return pos, rot, (pos / scale if position_only else np.maximum(pos / scale, rot))


def _check_targets(T):
    T = as_batch(T, "T", (4, 4))
    check_finite(T, "T")
    R = T[..., :3, :3]
    err = np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(axis=(-2, -1), initial=0.0)
    bad = (err > 1e-6) | np.any(T[..., 3, :] != (0.0, 0.0, 0.0, 1.0), axis=-1) | (np.linalg.det(R) < 0)
    if np.any(bad):
        raise ValueError(f"`T` must hold rigid transforms (orthonormal rotation within 1e-6, last row "
                         f"0 0 0 1); {int(np.count_nonzero(bad))} of {bad.size} are not.")
    return T


def _kernel_params(plan, qlim, revolute):
    """Packed parameter vector for robot/_analytic_kernels.py (cached per limits)."""
    last = plan.data.get("G_last")
    if last is not None and last[0] is qlim:          # the same robot calling again
        return last[1]
    key = (np.asarray(qlim).tobytes(), None if revolute is None else np.asarray(revolute).tobytes())
    cache = plan.data.setdefault("G", {})
    if key not in cache:
        revolute = ~plan.geo.prismatic if revolute is None else revolute
        cache[key] = _pack_free(plan, qlim, revolute) if plan.data["kernel"] == 3 else _pack(plan, qlim, revolute)
        cache[key].setflags(write=False)
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:
        plan.data["G_last"] = (qlim, cache[key])
    return cache[key]


def _pack(plan, qlim, revolute):
    geo, w, r = plan.geo, plan.geo.w, plan.geo.r
    G = np.zeros(105)
    G[0], G[1], G[2] = plan.data["kernel"], float(geo.prismatic[2]), geo.scale
    G[4:22], G[22:40] = w.reshape(-1), r.reshape(-1)
    G[40:52], G[52:64] = geo.Minv[:3].reshape(-1), geo.M[:3].reshape(-1)
    G[64:67] = plan.data["c"] if plan.data["kernel"] == 1 else plan.data["o"]
    if plan.data["kernel"] == 1:
        G[67:70] = plan.data["s"]
        for slot, (e, s_) in enumerate(_pieper_order(geo)):
            G[101 + 2 * e + s_] = slot
    G[70:76], G[76:88], G[88:94] = geo.default, np.asarray(qlim).reshape(-1), np.asarray(revolute)
    G[94:97], G[97:100] = _unit_perp(w[5]), _unit_perp(w[3])
    G[100] = float(np.sum(_perp(w[1], r[2] - r[1]) ** 2) + np.sum(_perp(w[1], r[3] - r[2]) ** 2))
    return G


def _pack_free(plan, qlim, revolute):
    """Kernel 3 (robot/_analytic_kernels.py): a Pieper chain with a spherical wrist or shoulder, 6 or 7 joints."""
    geo = plan.geo
    n = len(geo.w)
    G = np.zeros(104)
    G[0], G[1], G[2] = 3.0, n, geo.scale
    G[3], G[4] = plan.data.get("j", -1), plan.data.get("side", 0)
    G[5] = float(plan.family == "pieper_shoulder")
    for slot, (e, s_) in enumerate(_pieper_order(_Geometry(geo.w, geo.r, geo.M, geo.Minv, np.zeros(6, bool),
                                                           geo.default, geo.scale))):
        G[6 + 2 * e + s_] = slot
    G[10:10 + 3 * n], G[31:31 + 3 * n] = geo.w.reshape(-1), geo.r.reshape(-1)
    G[52:64], G[64:76] = geo.Minv[:3].reshape(-1), geo.M[:3].reshape(-1)
    G[76:76 + n], G[83:83 + 2 * n], G[97:97 + n] = geo.default, np.asarray(qlim).reshape(-1), np.asarray(revolute)
    return G


_ZERO = np.zeros(1)


def _ik_all_kernel(plan, chain, Tf, fv, qlim, revolute, tol, force=False):
    """Numba path on Tf (N, 4, 4) C-contiguous (and joint values fv (N,) or (1,) of the fixed joint).

    None when Numba is missing or a target is not rigid (the NumPy path then raises)."""
    kernels = _KERNELS[0]
    if kernels is None:
        if not (force or Tf.shape[0] >= NUMBA_MIN_BATCH or _SPENT[0] > NUMBA_AFTER_SECONDS
                or "numba" in sys.modules):
            return None
        from . import _analytic_kernels

        kernels = _analytic_kernels.load()
        if kernels is None:
            if force:
                raise ImportError("`backend='numba'` needs Numba: pip install 'kinchain[fast]'.")
            return None
        _KERNELS[0] = kernels
    G = _kernel_params(plan, qlim, revolute)
    N, n = Tf.shape[0], chain.n
    Q, F, B = np.empty((N, 8, n)), np.empty((N, 8, 3)), np.empty((N, 8, 3), dtype=np.bool_)
    code = plan.data["kernel"]
    if code == 3:
        status = kernels[3](G, Tf, _ZERO if fv is None else fv, float(tol), Q, F, B)
    else:
        status = kernels[code](G, Tf, float(tol), Q, F, B)
    if status:
        if status & 1:
            return None
        near = (F[..., 2] > 1e-3 * tol) & (F[..., 2] < 1e-5)
        Tn = np.broadcast_to(Tf[:, None], near.shape + (4, 4))[near]
        qn = _polish(chain, Q[near], Tn, fixed=plan.data.get("j"))
        pos, rot, res = _recheck(chain, qn, Tn, plan.geo.scale, False)
        qn = _wrap(qn, revolute, qlim)
        ok = res <= tol
        qn[~ok] = np.nan
        Q[near], F[near] = qn, np.stack([pos, rot, res], axis=-1)
        B[near] = np.stack([ok, ok & np.all((qn >= qlim[:, 0]) & (qn <= qlim[:, 1]), axis=-1),
                            ok & B[near, 2]], axis=-1)
    return Q, F, B


def _solve_plan(plan, P):
    """Joint values V (N, k, n) and singular flags of a 2-, 3- or 6-joint plan for P = e_1 ... e_n (N, 4, 4)."""
    inner = plan.data.get("inner")
    if inner is None:
        return plan.solver(plan, P[:, :3, :3], P[:, :3, 3])
    R_inv = np.swapaxes(P[:, :3, :3], -1, -2)           # the inverse chain solves P^-1
    V, S = inner.solver(inner, R_inv, -_mv(R_inv, P[:, :3, 3]))
    return -V[..., ::-1], S


def _mv(R, x):
    return np.einsum("...ij,...j->...i", R, x)


def _solve_seven(sub, P, vfree):
    """7-joint arm, joint ``sub.data["j"]`` at joint values vfree (N,): V (N, k, 7) and singular flags.

    The NumPy reference loops over the distinct fixed values (each gives its own six-joint
    geometry) and is batched over the poses sharing one; the Numba kernel needs no loop."""
    geo, j, side = sub.geo, sub.data["j"], sub.data["side"]
    N, k = P.shape[0], len(sub.branch)
    V, S = np.full((N, k, 7), np.nan), np.zeros((N, k), dtype=bool)
    keep = np.arange(7) != j
    vals, inv = np.unique(vfree, return_inverse=True)
    for u, val in enumerate(vals):
        sel = inv.reshape(-1) == u
        geo6, L, Rm = _sub_geometry(geo, j, val, side)
        V6, S6 = _solve_plan(_detect_geometry(geo6), L @ P[sel] @ Rm)
        Vs = np.empty(V6.shape[:-1] + (7,))
        Vs[..., keep], Vs[..., j] = V6, val
        V[sel], S[sel] = Vs, S6
    return V, S


def _free_values(sub, free, batch_T, qlim, revolute, degrees):
    """The fixed joint's values as given (broadcast with T's batch), its joint values v (N,), the batch shape."""
    j = sub.data["j"]
    given = as_float_array(_middle(qlim[j]) if free is None else free, "free")
    check_finite(given, "free")
    try:
        batch = np.broadcast_shapes(batch_T, given.shape)
    except ValueError:
        raise ValueError(f"`free` must broadcast with the batch shape of `T` {batch_T}; got {given.shape}.") from None
    rad = np.deg2rad(given) if degrees and revolute[j] else given
    v = np.ascontiguousarray(np.broadcast_to(rad, batch).reshape(-1)) + sub.geo.default[j]
    return (given if given.shape == batch else np.broadcast_to(given, batch)), v, batch


def _check_options(degrees, tol, backend):
    if not isinstance(degrees, (bool, np.bool_)):
        raise TypeError(f"`degrees` must be True or False; got {type(degrees).__name__}.")
    if not (isinstance(tol, (int, float)) and not isinstance(tol, bool) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be a finite number > 0; got {tol!r}.")
    if backend not in ("auto", "numpy", "numba"):
        raise ValueError(f"`backend` must be 'auto', 'numpy' or 'numba'; got {backend!r}.")


def _one_pose(plan, chain, T, free, qlim, tol):
    """One pose through the compiled kernel with no broadcasting; None if anything needs the general path."""
    fast = plan.data.get("fast")
    if fast is None:                  # (sub-plan, kernel code, fixed joint, its joint value offset), once
        sub = plan.data["free"][plan.data["default_free"]] if plan.family == "seven" else plan
        j = sub.data.get("j")
        fast = plan.data["fast"] = (sub, sub.data.get("kernel"), j, None if j is None else float(sub.geo.default[j]))
    sub, code, j, offset = fast
    kernels = _KERNELS[0]
    if not code or kernels is None or type(tol) is not float or not tol > 0:
        return None
    G = _kernel_params(sub, qlim, None)
    Q, F, B = np.empty((1, 8, chain.n)), np.empty((1, 8, 3)), np.empty((1, 8, 3), dtype=np.bool_)
    if j is not None:
        if free is None:
            free = _middle(qlim[j])
        elif type(free) is not float and not isinstance(free, np.floating):
            return None
        if not math.isfinite(free):
            return None
        status = kernels[4](G, T, free + offset, tol, Q, F, B)
    elif free is not None:
        return None
    else:
        status = kernels[code](G, T.reshape(1, 4, 4), tol, Q, F, B)
    if status:
        return None
    return IKSolutions(Q, F, B, (8,), sub.branch, sub.family, plan.geo.scale, j, free)


def _middle(lim):
    lo, hi = lim
    return 0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else float(np.clip(0.0, lo, hi))


_KERNELS: list = [None]   # the loaded Numba kernels (robot/_analytic_kernels.py) once a call needed them
# When the kernels load (as robot/fk.py does for FK): importing Numba and reading the cached kernels costs
# about half a second (compiling them the first time after installation, seconds), so a process that solves
# a few poses (the ``kinchain ik`` command) stays on NumPy. They load when Numba is already imported, for a
# batch of at least NUMBA_MIN_BATCH poses, or once the NumPy path has spent NUMBA_AFTER_SECONDS here.
NUMBA_MIN_BATCH = 10_000
NUMBA_AFTER_SECONDS = 0.25
_SPENT = [0.0]


def ik_all(chain: Chain, T, *, qlim: np.ndarray, revolute: np.ndarray | None = None, degrees: bool = False,
           tol: float = 1e-9, position_only: bool = False, backend: str = "auto", free=None,
           free_joint: int | None = None) -> IKSolutions:
    """Every closed-form IK solution of `chain` for target poses T (..., 4, 4).

    Called as ``robot.ik_all(T)``; see `kinchain.SerialRobot.ik_all` for the
    branch labels, the fixed joint of 7-joint arms and the choices made at singularities.

    Examples
    --------
    >>> from kinchain import models
    >>> puma = models.puma560()
    >>> T = puma.fk([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
    >>> sols = ik_all(puma.chain, T, qlim=puma.qlim, revolute=puma.revolute)
    >>> int(sols.valid.sum())                                          # the Puma's 8 branches
    8
    >>> bool(np.allclose(_fk.fk(puma.chain, sols.q[sols.valid]), T))   # each one reaches T (limits aside)
    True
    """
    plan = _plan(chain)
    if (free_joint is None and not position_only and degrees is False and backend == "auto"
            and type(T) is np.ndarray and T.shape == (4, 4) and T.dtype == np.float64 and T.flags.c_contiguous):
        out = _one_pose(plan, chain, T, free, qlim, tol)      # the latency path: one pose, compiled kernel
        if out is not None:
            return out
    if revolute is None:
        revolute = ~chain.prismatic
    if degrees is not False or tol != 1e-9 or backend != "auto":
        _check_options(degrees, tol, backend)
    seven = plan.family == "seven"
    if seven:
        sub = _seven_plan(plan, free_joint)
    elif free is not None or free_joint is not None:
        raise ValueError(f"`free` and `free_joint` are for 7-joint arms; this chain has {chain.n} joints.")
    else:
        sub = plan
    if position_only and not (sub.family == "planar" and chain.n == 2):
        raise ValueError(f"`position_only` needs a planar 2R arm (finitely many position solutions); "
                         f"got a {sub.family!r} chain with {chain.n} joints.")
    if type(T) is np.ndarray and T.shape == (4, 4) and T.dtype == np.float64 and T.flags.c_contiguous:
        batch, Tf = (), T.reshape(1, 4, 4)                                # one pose: the latency path
    else:
        T = as_batch(T, "T", (4, 4))
        batch, Tf = T.shape[:-2], T.reshape(-1, 4, 4)
    given = fv = None
    if seven:
        given, fv, batch = _free_values(sub, free, batch, qlim, revolute, degrees)
        if Tf.shape[0] != fv.shape[0]:
            Tf = np.broadcast_to(T, batch + (4, 4)).reshape(-1, 4, 4)
    out = None
    if backend != "numpy" and sub.data.get("kernel"):
        out = _ik_all_kernel(sub, chain, Tf if Tf.flags.c_contiguous else np.ascontiguousarray(Tf), fv, qlim,
                             revolute, tol, force=backend == "numba")
    if out is None:
        t0 = time.perf_counter()
        _check_targets(Tf)
        out = _ik_all_numpy(sub, chain, Tf, fv, qlim, revolute, tol, position_only)
        _SPENT[0] += time.perf_counter() - t0
    Q, F, B = out
    if degrees:
        Q = np.where(revolute, np.rad2deg(Q), Q)
    return IKSolutions(Q, F, B, batch + (Q.shape[-2],), sub.branch, sub.family, plan.geo.scale,
                       sub.data.get("j") if seven else None, given)


def _ik_all_numpy(plan, chain, Tf, fv, qlim, revolute, tol, position_only):
    geo = plan.geo
    P = Tf @ geo.Minv
    fixed = plan.data.get("j")
    with np.errstate(invalid="ignore"):
        V, singular = _solve_seven(plan, P, fv) if fixed is not None else _solve_plan(plan, P)
        q = V - geo.default
        pos, rot, residual = _recheck(chain, q, Tf[:, None], geo.scale, position_only)
        near = (residual > 1e-3 * tol) & (residual < 1e-5) & (not position_only)
        if np.any(near):   # a near miss (ill-conditioned subproblem): polish it, then re-check
            qn = _polish(chain, q[near], np.broadcast_to(Tf[:, None], near.shape + (4, 4))[near], fixed=fixed)
            q[near] = qn
            pos[near], rot[near], residual[near] = _recheck(chain, qn, Tf[:, None].repeat(
                near.shape[1], 1)[near], geo.scale, False)
        q = _wrap(q, revolute, qlim)
        valid = residual <= tol
    q[~valid] = np.nan
    within = valid & np.all((q >= qlim[:, 0]) & (q <= qlim[:, 1]), axis=-1)
    return q, np.stack([pos, rot, residual], axis=-1), np.stack([valid, within, singular & valid], axis=-1)


def nearest(robot, T, q0=None, *, tol_pos: float = 1e-9, tol_rot: float = 1e-9, joint_limits: bool = True,
            fill: bool = True):
    """Per target the closed-form solution nearest to `q0` (the closed-form half of ``robot.ik``).

    Solves ``ik_all`` (7-joint arms: with the fixed joint at q0's value), keeps the valid
    solutions (and within the limits unless ``joint_limits=False``), and picks the one with the
    smallest largest joint difference to q0 (default: the middle of the limits); a revolute
    joint may be turned by whole turns towards q0 where that stays inside its limits. Returns
    ``(out, batch, missing)``: ``out`` (N, n + 5) in `IKResult`'s layout (q, iterations = 0,
    restarts = 0, success, position_error, rotation_error), where ``success`` is the FK re-check
    against `tol_pos` (model unit) and `tol_rot` (rad), and ``missing`` the number of targets
    without success; those without any usable solution keep q0 (clipped into the limits) with
    its own FK errors (``fill=False``: q0 clipped and NaN errors, for a caller that solves them
    numerically anyway). NotImplementedError for chains without a closed form.

    Examples
    --------
    >>> from kinchain import models
    >>> puma = models.puma560()
    >>> q = np.array([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
    >>> out, batch, missing = nearest(puma, puma.fk(q), q + 0.01)
    >>> batch, missing, bool(np.allclose(out[0, :6], q))     # the branch q came from is the nearest
    ((), 0, True)
    """
    chain, qlim = robot.chain, robot.qlim
    plan = _plan(chain)
    n = chain.n
    if q0 is None:
        start = plan.data.get("middle")
        if start is None:
            start = plan.data["middle"] = np.array([_middle(lim) for lim in qlim])
    elif type(q0) is np.ndarray and q0.dtype == np.float64 and q0.shape == (n,) and math.isfinite(q0 @ q0):
        start = q0                                     # one finite start: nothing to convert or check
    else:
        start = robot._q(q0)
    free: float | np.ndarray | None = None
    seed = None
    if plan.family == "seven":
        fast = _nearest_free(plan, robot, T, start, tol_pos, tol_rot, joint_limits)
        if fast is not None:
            out, batch, missing, seed = fast
            if missing:
                _fill_missing(plan, robot, T, out, batch, start, seed, joint_limits, fill)
            return out, batch, missing
        f = start[..., plan.data["default_free"]]
        free = float(f) if f.ndim == 0 else f
    else:
        one = _one_pose_nearest(plan, robot, T, start, tol_pos, tol_rot, joint_limits)
        if one is not None:
            if one[2]:
                _fill_missing(plan, robot, T, one[0], (), start, None, joint_limits, fill)
            return one
    sol = ik_all(chain, T, qlim=qlim, free=free)
    Q, F, B = sol._Q, sol._F, sol._B
    batch = sol._shape[:-1]
    try:
        S = start.reshape(1, n) if start.ndim == 1 else np.broadcast_to(start, batch + (n,)).reshape(-1, n)
    except ValueError:
        raise ValueError(f"`q0` must have shape (n,) or broadcast to {batch + (n,)}; got {start.shape}.") from None
    rev = plan.data.get("revolute")
    if rev is None:
        rev = plan.data["revolute"] = ~plan.geo.prismatic
    out = np.empty((Q.shape[0], n + 5))
    kernels = _KERNELS[0]
    if kernels is not None:
        missing = kernels["pick"](Q, F, B, np.ascontiguousarray(S), qlim, rev, bool(joint_limits), float(tol_pos),
                                  float(tol_rot), out)
    else:
        missing = _pick_numpy(Q, F, B, S, qlim, rev, joint_limits, tol_pos, tol_rot, out)
    if missing and plan.family == "seven":
        missing, seed = _sweep_numpy(plan, robot, T, S, out, batch, sol.free_joint, tol_pos, tol_rot, joint_limits)
    if missing:
        _fill_missing(plan, robot, T, out, batch, S, seed, joint_limits, fill)
    return out, batch, int(missing)


SWEEP = 32   # 7-joint arms: values of the fixed joint tried by robot.ik when q0's own value gives nothing
# their order, coarse to fine: 4 values spread over the range, then the 4 between them, then 8, then 16
# (on the Panda's q7 from mid-limits starts: 3 values tried on average instead of 8 nearest-first)
_LEVEL = np.array([0 if i % 8 == 4 else 1 if i % 8 == 0 else 2 if i % 4 == 2 else 3 for i in range(SWEEP)])


def _sweep_grid(plan, qlim, j):
    """The fixed joint's sweep values (sorted): the midpoints of SWEEP equal cells of its limits."""
    last = plan.data.get("sweep_last")
    if last is not None and last[0] is qlim:          # the same robot calling again
        return last[1]
    lo, hi = (float(x) for x in qlim[j])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = max(lo, -math.pi), min(hi, math.pi)
    grid = lo + (np.arange(SWEEP) + 0.5) * ((hi - lo) / SWEEP)
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:
        plan.data["sweep_last"] = (qlim, grid)
    return grid


def _sweep_order(grid, f0):
    """Indices into `grid` in the order the sweep tries them for start values f0 (M,): (M, SWEEP)."""
    d = np.abs(grid - np.asarray(f0)[..., None])
    return np.lexsort((d, np.broadcast_to(_LEVEL, d.shape)), axis=-1)


def _nearest_free(plan, robot, T, start, tol_pos, tol_rot, joint_limits):
    """`nearest` for a 7-joint arm in one compiled call per block of targets (q0's value, then the sweep);
    None if it does not apply (no kernels, other shapes: the general path, same picks)."""
    j = plan.data["default_free"]
    sub = plan.data["free"][j]
    if sub.data.get("kernel") != 3:
        return None
    kernels = _KERNELS[0]
    if kernels is None:              # loaded here under ik_all's rule, so robot.ik compiles only what it calls
        if not (_SPENT[0] > NUMBA_AFTER_SECONDS or "numba" in sys.modules
                or (isinstance(T, np.ndarray) and T.size >= 16 * NUMBA_MIN_BATCH)):
            return None
        from . import _analytic_kernels

        kernels = _KERNELS[0] = _analytic_kernels.load()
        if kernels is None:
            return None
    if type(T) is np.ndarray and T.dtype == np.float64 and T.shape == (4, 4):
        batch, Tf = (), T.reshape(1, 4, 4)
    else:
        try:
            T = as_batch(T, "T", (4, 4))
        except (TypeError, ValueError):
            return None
        batch, Tf = T.shape[:-2], T.reshape(-1, 4, 4)
    n, qlim = robot.n, robot.qlim
    if start.ndim == 1:
        S = start.reshape(1, n) if start.flags.c_contiguous else np.ascontiguousarray(start).reshape(1, n)
    elif start.shape[:-1] == batch:
        S = np.ascontiguousarray(start.reshape(-1, n))
    else:
        return None
    Tf = Tf if Tf.flags.c_contiguous else np.ascontiguousarray(Tf)
    rev = plan.data.get("revolute")
    if rev is None:
        rev = plan.data["revolute"] = ~plan.geo.prismatic
    G, grid = _kernel_params(sub, qlim, None), _sweep_grid(plan, qlim, j)
    N = Tf.shape[0]
    out, seed = np.empty((N, n + 5)), np.empty((N, n))
    kernel, limits, tp, tr = kernels["nearest_free"], bool(joint_limits), float(tol_pos), float(tol_rot)
    if N == 1:                       # one target: no thread split
        m = kernel(G, Tf, S, grid, _LEVEL, qlim, rev, limits, 1e-9, tp, tr, out, seed)
        return None if m < 0 else (out, batch, m, seed)

    def block(a, b):
        m = kernel(G, Tf[a:b], S if S.shape[0] == 1 else S[a:b], grid, _LEVEL, qlim, rev, limits, 1e-9, tp, tr,
                   out[a:b], seed[a:b])
        return m if m >= 0 else m - a

    counts = run_split(block, N, 256, blocks_per_thread=4)
    if min(counts) < 0:
        return None                  # a target that is not a rigid transform: the general path says which
    return out, batch, int(sum(counts)), seed


def _one_pose_nearest(plan, robot, T, start, tol_pos, tol_rot, joint_limits):
    """`nearest` for one pose of a 6-joint Pieper or UR chain straight through the loaded kernels (the
    latency path: no IKSolutions in between); None if it does not apply (then the general path)."""
    kernels, code = _KERNELS[0], plan.data.get("kernel")
    if (kernels is None or (code != 1 and code != 2) or type(T) is not np.ndarray or T.shape != (4, 4)
            or T.dtype != np.float64 or not T.flags.c_contiguous or start.ndim != 1):
        return None
    n, qlim = robot.n, robot.qlim
    Q, F, B = np.empty((1, 8, n)), np.empty((1, 8, 3)), np.empty((1, 8, 3), dtype=np.bool_)
    if kernels[code](_kernel_params(plan, qlim, None), T.reshape(1, 4, 4), 1e-9, Q, F, B):
        return None                   # a near miss to polish or a bad target: the general path
    rev = plan.data.get("revolute")
    if rev is None:
        rev = plan.data["revolute"] = ~plan.geo.prismatic
    out = np.empty((1, n + 5))
    S = start.reshape(1, n) if start.flags.c_contiguous else np.ascontiguousarray(start).reshape(1, n)
    missing = kernels["pick"](Q, F, B, S, qlim, rev, bool(joint_limits), float(tol_pos), float(tol_rot), out)
    return out, (), int(missing)


def _sweep_numpy(plan, robot, T, S, out, batch, j, tol_pos, tol_rot, joint_limits):
    """The NumPy twin of the kernel's sweep for the targets `nearest` left without a solution (out updated)."""
    n, qlim = robot.n, robot.qlim
    miss = out[:, n + 2] < 0.5
    idx = np.flatnonzero(miss)
    Tm = np.broadcast_to(np.asarray(T, dtype=float), batch + (4, 4)).reshape(-1, 4, 4)[idx]
    Sm = np.ascontiguousarray(np.broadcast_to(S, (out.shape[0], n))[idx])
    grid = _sweep_grid(plan, qlim, j)
    sol = ik_all(robot.chain, Tm[:, None], qlim=qlim, free=grid, backend="numpy")   # (no first compile here)
    M = idx.size
    Q, F, B = sol._Q.reshape(M, len(grid), -1, n), sol._F.reshape(M, len(grid), -1, 3), sol._B.reshape(
        M, len(grid), -1, 3)
    # the kernel's order (coarse to fine, nearest to the start's value first); the first with a usable solution
    order = _sweep_order(grid, Sm[:, j])
    usable = (B[..., 1] if joint_limits else B[..., 0]).any(axis=-1)
    first = order[np.arange(M), np.argmax(np.take_along_axis(usable, order, axis=-1), axis=-1)]
    rows = np.arange(M)
    part = np.empty((M, n + 5))
    _pick_numpy(Q[rows, first], F[rows, first], B[rows, first], Sm, qlim,
                plan.data.get("revolute", ~plan.geo.prismatic), joint_limits, tol_pos, tol_rot, part)
    Q, B = Q.reshape(M, -1, n), B.reshape(M, -1, 3)
    found = ~np.isnan(part[:, 0])
    out[idx[found]] = part[found]
    seed = np.full((out.shape[0], n), np.nan)
    if joint_limits:   # a seed for the numerical solver: the valid candidate of least limit violation, clipped
        with np.errstate(invalid="ignore"):
            v = (np.maximum(qlim[:, 0] - Q, 0.0) + np.maximum(Q - qlim[:, 1], 0.0)).sum(axis=-1)
        v = np.where(B[..., 0], v, np.inf)
        k = np.argmin(v, axis=-1)
        has = np.isfinite(v[np.arange(M), k])
        seed[idx[has]] = np.clip(Q[np.arange(M), k][has], qlim[:, 0], qlim[:, 1])
    return int(np.count_nonzero(out[:, n + 2] < 0.5)), seed


def _fill_missing(plan, robot, T, out, batch, S, seed, joint_limits, fill):
    """Targets without a usable solution: q0 (clipped) and its own FK errors (fill), else the seed (for the
    numerical solver: the sweep's candidate of least limit violation, clipped, where there is one) and NaN."""
    chain, qlim, n = robot.chain, robot.qlim, robot.n
    miss = np.isnan(out[:, 0])
    if not miss.any():
        return
    Sm = np.broadcast_to(S, (out.shape[0], n))[miss]
    q_miss = np.clip(Sm, qlim[:, 0], qlim[:, 1]) if joint_limits else Sm
    if fill:
        out[miss, :n] = q_miss
        Tm = np.broadcast_to(np.asarray(T, dtype=float), batch + (4, 4)).reshape(-1, 4, 4)[miss]
        out[miss, n + 3], out[miss, n + 4], _ = _recheck(chain, q_miss, Tm, plan.geo.scale, False)
    else:
        sd = None if seed is None else seed[miss]
        out[miss, :n] = q_miss if sd is None else np.where(np.isnan(sd[:, :1]), q_miss, sd)


def _pick_numpy(Q, F, B, S, qlim, rev, joint_limits, tol_pos, tol_rot, out):
    """The NumPy twin of ``_analytic_kernels._pick`` (no Numba)."""
    n = Q.shape[-1]
    usable = B[..., 1] if joint_limits else B[..., 0]
    with np.errstate(invalid="ignore"):
        alt = Q + 2.0 * np.pi * np.floor((S[:, None, :] - Q) / (2.0 * np.pi) + 0.5)
        inside = (alt >= qlim[:, 0]) & (alt <= qlim[:, 1]) if joint_limits else np.isfinite(alt)
    Q = np.where(rev & inside, alt, Q)
    d = np.where(usable, np.abs(Q - S[:, None, :]).max(axis=-1), np.inf)
    best = np.argmin(d, axis=-1)
    rows = np.arange(Q.shape[0])
    found = usable[rows, best]
    out[:, :n] = np.where(found[:, None], Q[rows, best], np.nan)
    out[:, n:n + 2] = 0.0
    out[:, n + 3], out[:, n + 4] = F[rows, best, 0], F[rows, best, 1]
    ok = found & (out[:, n + 3] <= tol_pos) & (out[:, n + 4] <= tol_rot)
    out[:, n + 2] = ok
    return int(np.count_nonzero(~ok))
