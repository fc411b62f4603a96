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
import weakref
from dataclasses import dataclass

import numpy as np

from .._checks import as_batch, check_finite
from .chain import Chain
from . import fk as _fk
from ._analytic_solvers import (_perp, _pieper_order, _solve_parallel3, _solve_pieper_general,
                                _solve_pieper_intersect, _solve_pieper_parallel, _solve_planar, _unit_perp)

__all__ = ["IKSolutions", "ik_all", "family"]

_GEOM_TOL = 1e-9       # relative tolerance of the structure tests (parallel, intersecting)
_SUPPORTED = ("6 joints with a spherical wrist (Pieper), 6 revolute joints with axes 2-4 parallel "
              "and axes 5, 6 intersecting (UR family), or 2-3 parallel revolute joints (planar)")


@dataclass(frozen=True, eq=False)
class IKSolutions:
    """Every analytic IK solution for a batch of target poses.

    Attributes
    ----------
    q : ndarray, shape (..., k, n)
        Joint solutions (rad for revolute joints, deg with ``degrees=True``;
        the robot's unit for prismatic ones), NaN where ``valid`` is False.
        Not filtered by joint limits. Revolute angles are wrapped to
        (-pi, pi]; if that value lies outside the joint's limits but the
        value + 2 pi or - 2 pi lies inside, that one is returned.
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
        ``"pieper"``, ``"parallel3"`` or ``"planar"``.
    length_scale : float
        The robot's length scale used for the position tolerance.
    """

    q: np.ndarray
    valid: np.ndarray
    within_limits: np.ndarray
    singular: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    residual: np.ndarray
    branch: tuple
    family: str
    length_scale: float

    @property
    def count(self) -> np.ndarray:
        """Number of valid solutions per pose, shape (...)."""
        return np.count_nonzero(self.valid, axis=-1)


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
    # the same length scale as robot/ik.py, so tolerances agree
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
    w, r, pr = geo.w, geo.r, geo.prismatic
    tol = _GEOM_TOL * geo.scale
    why = None
    if n in (2, 3) and not pr.any():
        if all(_parallel(w[0], w[i]) for i in range(1, n)):
            if n == 2 and _line_dist(w[1], r[1], geo.M[:3, 3]) <= tol:
                return _Plan("planar", _solve_planar, ("elbow=none",), geo, point_on_last=True)
            return _Plan("planar", _solve_planar, _labels(("elbow",)), geo)
        why = "its joint axes are not all parallel"
    elif n == 6:
        if not pr[3:].any() and not _parallel(w[3], w[4]) and not _parallel(w[4], w[5]):
            c, c2, dist = _closest(w[3], r[3], w[4], r[4])
            if dist <= tol and _line_dist(w[5], r[5], c) <= tol:
                return _detect_pieper(geo, c)
        if (not pr.any() and _parallel(w[1], w[2]) and _parallel(w[1], w[3])
                and not _parallel(w[0], w[1]) and not _parallel(w[4], w[1]) and not _parallel(w[4], w[5])):
            o, o2, dist = _closest(w[4], r[4], w[5], r[5])
            if dist <= tol and _line_dist(w[1], r[1], r[2]) > tol and _line_dist(w[2], r[2], r[3]) > tol:
                return _Plan("parallel3", _solve_parallel3, _labels(("shoulder", "wrist", "elbow")), geo, o=o,
                             kernel=2)
        why = "it has neither a spherical wrist (axes 4-6 through one point) nor axes 2-4 parallel"
    else:
        why = f"it has {n} joints"
    raise NotImplementedError(f"ik_all: no closed-form solution for this chain: {why} "
                              f"(supported: {_SUPPORTED}); use robot.ik(T) (numerical).")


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


_CACHE: "weakref.WeakKeyDictionary[Chain, object]" = weakref.WeakKeyDictionary()


def _plan(chain: Chain) -> _Plan:
    plan = _CACHE.get(chain)
    if plan is None:
        try:
            plan = _detect(chain)
        except NotImplementedError as exc:
            plan = exc
        _CACHE[chain] = plan
    if isinstance(plan, NotImplementedError):
        raise NotImplementedError(str(plan))
    return plan  # type: ignore[return-value]  # the cache holds a _Plan or the NotImplementedError


def family(chain: Chain) -> str:
    """Name of the closed-form family of `chain`; NotImplementedError (pointing to robot.ik) if none.

    Examples
    --------
    >>> from kinchain import models
    >>> family(models.puma560().chain), family(models.ur5().chain)
    ('pieper', 'parallel3')
    """
    return _plan(chain).family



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


def _polish(chain, q, T, iterations=2):
    """Gauss-Newton steps on candidates q (M, n) towards targets T (M, 4, 4) (geometric Jacobian)."""
    for _ in range(iterations):
        F = _fk.fk_all(chain, q)
        J = np.empty(q.shape[:-1] + (6, chain.n))
        p_tool = F[:, -1, :3, 3]
        for i in range(chain.n):
            G = F[:, i] @ chain.pre[i]
            w = np.einsum("mij,j->mi", G[:, :3, :3], chain.axis[i])
            if chain.prismatic[i]:
                J[:, :3, i], J[:, 3:, i] = w, 0.0
            else:
                J[:, :3, i], J[:, 3:, i] = np.cross(w, p_tool - G[:, :3, 3]), w
        E = T[:, :3, :3] @ np.swapaxes(F[:, -1, :3, :3], -1, -2)
        err = np.concatenate([T[:, :3, 3] - p_tool, 0.5 * np.stack(
            [E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], -1)], axis=-1)
        dq = np.linalg.lstsq(J, err[..., None], rcond=None)[0][..., 0] if J.shape[0] == 1 else \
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
    key = (np.asarray(qlim).tobytes(), np.asarray(revolute).tobytes())
    cache = plan.data.setdefault("G", {})
    if key not in cache:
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
        G.setflags(write=False)
        cache[key] = G
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:
        plan.data["G_last"] = (qlim, cache[key])
    return cache[key]


def _ik_all_kernel(plan, chain, T, qlim, revolute, tol):
    """Numba path; None when Numba is missing or a candidate needs the NumPy path's polish."""
    from . import _analytic_kernels

    kernels = _analytic_kernels.load()
    if kernels is None:
        return None
    G = _kernel_params(plan, qlim, revolute)
    Tf = np.ascontiguousarray(T.reshape(-1, 4, 4))
    N = Tf.shape[0]
    Q, F = np.empty((N, 8, 6)), np.empty((N, 8, 3))
    B, S = np.zeros((N, 8, 3), dtype=np.bool_), np.zeros(N, dtype=np.int64)
    kernels[plan.data["kernel"]](G, Tf, float(tol), Q, F, B, S)
    if S.any():
        if np.any(S & 1):
            _check_targets(T)
            return None
        near = (F[..., 2] > 1e-3 * tol) & (F[..., 2] < 1e-5)
        Tn = np.broadcast_to(Tf[:, None], near.shape + (4, 4))[near]
        qn = _polish(chain, Q[near], Tn)
        pos, rot, res = _recheck(chain, qn, Tn, plan.geo.scale, False)
        qn = _wrap(qn, revolute, qlim)
        ok = res <= tol
        qn[~ok] = np.nan
        Q[near], F[near] = qn, np.stack([pos, rot, res], axis=-1)
        B[near] = np.stack([ok, ok & np.all((qn >= qlim[:, 0]) & (qn <= qlim[:, 1]), axis=-1),
                            ok & B[near, 2]], axis=-1)
    return Q, F, B


def ik_all(chain: Chain, T, *, qlim: np.ndarray, revolute: np.ndarray, degrees: bool = False,
           tol: float = 1e-9, position_only: bool = False, backend: str = "auto") -> IKSolutions:
    """Every closed-form IK solution of `chain` for target poses T (..., 4, 4).

    Called as ``robot.ik_all(T)``; see `kinchain.SerialRobot.ik_all` for the
    branch labels and the choices made at singularities.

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
    if not isinstance(degrees, (bool, np.bool_)):
        raise TypeError(f"`degrees` must be True or False; got {type(degrees).__name__}.")
    if not (isinstance(tol, (int, float)) and not isinstance(tol, bool) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"`tol` must be a finite number > 0; got {tol!r}.")
    if position_only and not (plan.family == "planar" and chain.n == 2):
        raise ValueError(f"`position_only` needs a planar 2R arm (finitely many position solutions); "
                         f"got a {plan.family!r} chain with {chain.n} joints.")
    if backend not in ("auto", "numpy"):
        raise ValueError(f"`backend` must be 'auto' or 'numpy'; got {backend!r}.")
    if backend == "auto" and "kernel" in plan.data:
        T = as_batch(T, "T", (4, 4))
        out = _ik_all_kernel(plan, chain, T, qlim, revolute, tol)
        if out is not None:
            Q, F, B = out
            return _result(plan, Q, B[..., 0], B[..., 1], B[..., 2], F[..., 0], F[..., 1], F[..., 2],
                           T.shape[:-2], revolute, degrees)
    T = _check_targets(T)
    batch = T.shape[:-2]
    Tf = T.reshape(-1, 4, 4)
    geo = plan.geo
    P = Tf @ geo.Minv
    with np.errstate(invalid="ignore"):
        V, singular = plan.solver(plan, P[:, :3, :3], P[:, :3, 3])
        q = V - geo.default
        pos, rot, residual = _recheck(chain, q, Tf[:, None], geo.scale, position_only)
        near = (residual > 1e-3 * tol) & (residual < 1e-5) & (not position_only)
        if np.any(near):   # a near miss (ill-conditioned subproblem): polish it, then re-check
            qn = _polish(chain, q[near], np.broadcast_to(Tf[:, None], near.shape + (4, 4))[near])
            q[near] = qn
            pos[near], rot[near], residual[near] = _recheck(chain, qn, Tf[:, None].repeat(
                near.shape[1], 1)[near], geo.scale, False)
        q = _wrap(q, revolute, qlim)
        valid = residual <= tol
    q[~valid] = np.nan
    within = valid & np.all((q >= qlim[:, 0]) & (q <= qlim[:, 1]), axis=-1)
    return _result(plan, q, valid, within, singular & valid, pos, rot, residual, batch, revolute, degrees)


def _result(plan, q, valid, within, singular, pos, rot, residual, batch, revolute, degrees):
    if degrees:
        q = np.where(revolute, np.rad2deg(q), q)
    k, n = q.shape[-2:]
    shape = batch + (k,)
    return IKSolutions(q=q.reshape(shape + (n,)), valid=valid.reshape(shape), within_limits=within.reshape(shape),
                       singular=singular.reshape(shape), position_error=pos.reshape(shape),
                       rotation_error=rot.reshape(shape), residual=residual.reshape(shape), branch=plan.branch,
                       family=plan.family, length_scale=plan.geo.scale)
