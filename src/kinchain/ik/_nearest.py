"""The closed-form half of ``robot.ik``: per target the valid in-limit solution nearest to q0."""

from __future__ import annotations

import math

import numpy as np

from .._checks import writable
from . import _scalar
from . import analytic as _an
from ._families import _Plan, _plan
from ._pick import _fill_missing, _pick_numpy
from ._plans import _kernel_params
from ._sweep import _free_one, _nearest_free, _sweep_numpy

__all__ = ["nearest"]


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
            start = plan.data["middle"] = np.array([_an._middle(lim) for lim in qlim])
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
    sol = _an.ik_all(chain, T, qlim=qlim, free=free)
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
    kernels = _an._KERNELS[0]
    if kernels is not None:
        Sc = writable(np.ascontiguousarray(S))          # a same-shape broadcast_to view is read-only
        missing = kernels["pick"](Q, F, B, Sc, qlim, rev, bool(joint_limits), float(tol_pos), float(tol_rot), out)
    else:
        missing = _pick_numpy(Q, F, B, S, qlim, rev, joint_limits, tol_pos, tol_rot, out)
    if missing and plan.family == "seven":
        missing, seed = _sweep_numpy(plan, robot, T, S, out, batch, sol.free_joint, tol_pos, tol_rot, joint_limits)
    if missing:
        _fill_missing(plan, robot, T, out, batch, S, seed, joint_limits, fill)
    return out, batch, int(missing)


def _one_pose_nearest(plan, robot, T, start, tol_pos, tol_rot, joint_limits):
    """`nearest` for one pose of a 6-joint Pieper or UR chain straight through the loaded kernels (the
    latency path: no IKSolutions in between); None if it does not apply (then the general path)."""
    kernels, code = _an._KERNELS[0], plan.data.get("kernel")
    if (kernels is None or (code != 1 and code != 2) or type(T) is not np.ndarray or T.shape != (4, 4)
            or T.dtype != np.float64 or not T.flags.c_contiguous or start.ndim != 1):
        return None
    n, qlim = robot.n, robot.qlim
    Q, F, B = np.empty((1, 8, n)), np.empty((1, 8, 3)), np.empty((1, 8, 3), dtype=np.bool_)
    if kernels[code](_kernel_params(plan, qlim, None), writable(T).reshape(1, 4, 4), 1e-9, Q, F, B):
        return None                   # a near miss to polish or a bad target: the general path
    rev = plan.data.get("revolute")
    if rev is None:
        rev = plan.data["revolute"] = ~plan.geo.prismatic
    out = np.empty((1, n + 5))
    S = writable(np.ascontiguousarray(start).reshape(1, n))   # a frozen start (robot.configs): one signature
    missing = kernels["pick"](Q, F, B, S, qlim, rev, bool(joint_limits), float(tol_pos), float(tol_rot), out)
    return out, (), int(missing)


def one_pose(robot, T, q0, tol_pos, tol_rot):
    """`nearest` for one C-contiguous float64 (4, 4) target (robot.ik's latency path): through the
    loaded kernels, or before Numba is loaded through their source on plain floats (``_scalar.py``);
    ``out`` (1, n + 5) when the closed form solved it, else None (then the general path, which also
    says why a target is bad)."""
    plan = robot.chain._cache.get("ik_all")
    if type(plan) is not _Plan or not T.flags.c_contiguous:
        return None
    if q0 is None:
        start = plan.data.get("middle")
        if start is None:
            return None
    elif type(q0) is np.ndarray and q0.dtype == np.float64 and q0.shape == plan.geo.default.shape:
        start = q0                     # finiteness: the pick kernel checks it (-1: the general path raises)
    else:
        return None
    if _an._KERNELS[0] is None:        # the NumPy tier: the kernels' source on plain floats (ik/_scalar.py)
        if not math.isfinite(float(start @ start)):
            return None
        return _scalar.one_pose(plan, robot, T, start, tol_pos, tol_rot)
    if plan.family == "seven":
        if q0 is not None and not math.isfinite(float(q0 @ q0)):
            return None
        return _free_one(plan, robot, T, start, tol_pos, tol_rot)
    one = _one_pose_nearest(plan, robot, T, start, tol_pos, tol_rot, True)
    return one[0] if one is not None and not one[2] else None
