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
candidate that misses by a little (residual between ``1e-3 * tol`` and 1e-3,
e.g. an ill-conditioned root) gets two Gauss-Newton steps and is re-checked
again, so accuracy never depends on the conditioning of one subproblem alone.
Joints that a pose leaves undetermined (a singularity: e.g. the wrist with axes
4 and 6 aligned) are set so that their ``q`` is 0 and the solution is flagged
``singular``; for the UR family at q5 = 0, joint 6 is instead chosen so that the
wrist point sits at the middle of the elbow's reach, which keeps every reachable
pose solvable.

The closed forms are split by concern: ``_families.py`` turns the chain into
its screw geometry and detects the family (a plan: which subproblems in which
order), ``_plans.py`` packs a plan for the kernels and solves it on NumPy
(``_subproblems.py``: the batched NumPy subproblems, the reference), this module
is the entry point `ik_all` with its result `IKSolutions` (FK re-check, polish,
limits), and ``robot.ik``'s closed-form half is ``_nearest.py`` (the solution
nearest to q0, ``_pick.py``) with the 7-joint sweep of the free joint
(``_sweep.py``). With Numba installed, the Pieper family with axes 1, 2 meeting,
the UR family and the 7-joint sweep run in ``_analytic_kernels.py`` (same
subproblems and choices, one target per loop iteration; a few microseconds per
pose).
"""


from __future__ import annotations

import math
import sys
import time

import numpy as np

from .._checks import as_batch, as_float_array, check_finite, writable
from ..robot import fk as _fk
from ..robot.chain import Chain
from ._analytic_kernels import POLISH_MAX
from ._families import _Plan, _plan, _seven_plan, default_free_joint, family, supported
from ._plans import _kernel_params, _solve_plan, _solve_seven

__all__ = ["IKSolutions", "default_free_joint", "family", "ik_all", "supported"]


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


def _polish(chain, q, T, iterations=20, fixed=None):
    """Gauss-Newton steps on candidates q (M, n) towards targets T (M, 4, 4) (geometric Jacobian).

    Up to `iterations` steps, fewer once every error is at rounding level (two usually do; a
    wrist within ~1e-5 rad of its singularity, whose candidate can miss by 1e-5 to 1e-4, needs
    more). Joint `fixed` (a 7-joint arm's free joint) does not move: its Jacobian column is zero."""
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
        if np.abs(err).max(initial=0.0) <= 1e-15 * max(chain.length_scale, 1.0):
            break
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
    x, y = R[..., 0], R[..., 1]     # det R = (x cross y) . z; cheaper than np.linalg.det on small batches
    det = ((x[..., 1] * y[..., 2] - x[..., 2] * y[..., 1]) * R[..., 0, 2] + (x[..., 2] * y[..., 0] - x[..., 0]
           * y[..., 2]) * R[..., 1, 2] + (x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]) * R[..., 2, 2])
    bad = (err > 1e-6) | np.any(T[..., 3, :] != (0.0, 0.0, 0.0, 1.0), axis=-1) | (det < 0)
    if np.any(bad):
        raise ValueError(f"`T` must hold rigid transforms (orthonormal rotation within 1e-6, last row "
                         f"0 0 0 1); {int(np.count_nonzero(bad))} of {bad.size} are not.")
    return T


_ZERO = np.zeros(1)
_F64 = np.dtype(np.float64)   # NumPy's float64 dtype is one object: `is` is the cheap test (others: general path)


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
    Tf, fv = writable(Tf), fv if fv is None else writable(fv)    # frozen poses / broadcast views: one signature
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
        near = (F[..., 2] > 1e-3 * tol) & (F[..., 2] < POLISH_MAX)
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
    """One pose through the compiled kernel with no broadcasting; None if anything needs the general path.

    The latency path (a few microseconds in all): everything it needs from the plan (the kernel,
    its packed parameters for the robot's own, frozen limits array, the result's labels) is looked
    up once and kept in ``plan.data["fast"]``, and each per-call step is the cheapest NumPy spelling
    (``T[None]`` rather than a reshape, three bare ``np.empty``, the fixed joint's value as a float for
    kernel 4, not a one-value array); the kernel's verdicts (FK re-check, limits) are returned as they
    are, since this path only runs when no candidate needs polishing (status 0)."""
    fast = plan.data.get("fast")
    if fast is None or fast[0] is not qlim or _KERNELS[0] is None:
        fast = _fast_entry(plan, chain, qlim)
        if fast is None:
            return None
    _, kernel, G, shape_q, j, offset, branch, fam, scale = fast
    if type(tol) is not float or not tol > 0:
        return None
    if not T.flags.writeable:         # a frozen pose: copied, so the kernel keeps one signature
        T = T.copy()
    Q, F, B = np.empty(shape_q), np.empty(_SHAPE_F), np.empty(_SHAPE_F, np.bool_)
    if j is None:
        if free is not None or kernel(G, T[None], tol, Q, F, B):
            return None
        return IKSolutions(Q, F, B, _SHAPE_K, branch, fam, scale, None, None)
    if free is None:
        free = _middle(qlim[j])
    elif type(free) is not float and not isinstance(free, np.floating):
        return None
    if not math.isfinite(free) or kernel(G, T, free + offset, tol, Q, F, B):
        return None
    return IKSolutions(Q, F, B, _SHAPE_K, branch, fam, scale, j, free)


_SHAPE_F, _SHAPE_K = (1, 8, 3), (8,)


def _fast_entry(plan, chain, qlim):
    """`_one_pose`'s per-plan tuple (limits, kernel, G, Q's shape, fixed joint, its joint value offset, labels),
    kept on the plan for the robot's own (frozen) limits array; None while the kernels are not loaded."""
    kernels = _KERNELS[0]
    sub = plan.data["free"][plan.data["default_free"]] if plan.family == "seven" else plan
    code = sub.data.get("kernel")
    if kernels is None or not code:
        return None
    j = sub.data.get("j")
    fast = (qlim, kernels[code] if j is None else kernels[4], _kernel_params(sub, qlim, None), (1, 8, chain.n), j,
            None if j is None else float(sub.geo.default[j]), sub.branch, sub.family, plan.geo.scale)
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:     # the robot's own (frozen) limits
        plan.data["fast"] = fast
    return fast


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
    plan = chain._cache.get("ik_all")         # _plan's own first step, spelled out for the latency path
    if type(plan) is not _Plan:
        plan = _plan(chain)
    if (type(T) is np.ndarray and T.shape == (4, 4) and T.dtype is _F64 and T.flags.c_contiguous
            and free_joint is None and not position_only and degrees is False and backend == "auto"):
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
        near = (residual > 1e-3 * tol) & (residual < POLISH_MAX) & (not position_only)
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
