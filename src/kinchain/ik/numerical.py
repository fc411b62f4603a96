"""Numerical inverse kinematics with hard joint limits and honest success flags.

Method
------
Levenberg-Marquardt with error-dependent damping (Sugihara 2011, "Solvability-
unconcerned inverse kinematics by the Levenberg-Marquardt method"): each step
solves ``(J^T W J + lambda I) dq = J^T W e`` with ``lambda = mu (E + w_n)``,
``E = e^T W e / 2``. The damping shrinks with the error, so the iteration is
Gauss-Newton (quadratic) near a solution and steepest-descent-like far from it
or near singularities, without a hand-tuned damping constant; the floor ``w_n``
(`damping`, default 1e-9) is much smaller than Sugihara's 1e-3 so that targets
next to a singularity still converge to 1e-9 instead of crawling. On top of
that a step is accepted only if it lowers E (otherwise ``mu`` grows tenfold,
as in classic LM; it shrinks 0.3x per accepted step down to 0.1), which makes
every attempt monotone. The error is
``e = [p_target - p, log(R_target R^T)]`` in the base frame, positions divided
by the robot's length scale so metres and millimetres behave alike.

Joint limits are hard: every trial ``q + dq`` is projected onto the limit box,
so no iterate ever leaves it. A joint already at a limit that the step would push
further out is held for that step (its column is dropped from the normal
equations and the step recomputed for the other joints: an active set), so the
arm slides along the limit instead of stalling against it; on the Panda this
halved the attempts that end in a restart. An attempt that stalls (E not halved in 5
iterations, or ``mu`` exploding) is abandoned and the solver restarts from a
random in-limit q drawn from the seeded `rng` (the best of 12 uniform draws by
the task error, an FK each: it cut the 99th percentile of iterations on
TRAC-IK's protocol by about a quarter); the work is bounded by
``(restarts + 1) * max_iter`` iterations per target, except that an attempt
already close to the target (E < 1e-8) is given up only when E fell less than
10% over a window and may run to ``4 * max_iter`` (slow, linear convergence
next to a singularity: on TRAC-IK's protocol this rescued the one Panda target
in 10,000 that 250 restarts of 60 iterations missed).

Success is decided afterwards and independently of the solver's residual: the
returned q (within limits, unlimited revolute joints wrapped to [-pi, pi)) is
put through a fresh FK (every product done, no shortcuts: ``fk_jac(..., fast=False)`` or, without
numba, `robot.fk.fk`), and ``success`` is True only if the position error is
below `tol_pos` and the rotation error below `tol_rot` on the masked
components and q is within limits. Unreachable targets return the best effort
with ``success=False``; they never raise.
"""

from __future__ import annotations

import itertools
import os
import sys
import weakref

import numpy as np

from .._checks import as_batch, as_float_array, check_choice, check_positive, writable
from ..robot import fk as _fk
from ..robot import jacobian as _jac
from ..robot._jit import run_split
from . import _lm_kernels as _kern
from . import _nearest
from ._pick import _pick_numpy
from . import analytic as _analytic

__all__ = ["IKResult", "ik", "ik_path", "STATUS"]

_LM: list = [None]  # the compiled LM kernel module, False without numba
_INF = float("inf")


def _packed(chain):
    """(K, P): the compiled LM kernels (None without numba) and the chain packed for them.

    Examples
    --------
    >>> from kinchain import models
    >>> K, P = _packed(models.planar(2).chain)
    >>> (K is None) == (P is None)                                     # both None without Numba
    True
    """
    K = _LM[0]
    if K is None:
        K = _LM[0] = _kern.kernels() or False
    P = _jac.packed(chain)[1]            # None where the Jacobian kernels are off (no numba)
    if K is False or P is None:
        return None, None
    return K, P


STATUS = ("ok", "not_converged", "singular", "limit", "jump", "unreachable", "collision")
PROGRESS_AUTO = 10_000  # batches this large get a progress bar when stderr is a terminal
CHUNK = 1024
THREAD_MIN = 8  # batches of at least twice this many targets are split over threads
LIMIT_TOL = 1e-6  # ik_path: a joint this close to a limit (rad or length unit) counts as "at the limit"
# (window, factor) tuned on the TRAC-IK protocol arms (bench/ik_trac.py): an attempt is abandoned
# when E did not halve over its last 5 iterations
STALL = (5, 0.5)


class IKResult:
    """Outcome of `SerialRobot.ik` / `ik_path`, one entry per target (arrays of the batch shape).

    For a single target (T of shape (4, 4)) the per-target fields are NumPy scalars.

    Attributes
    ----------
    q : ndarray, shape (..., n)
        Best joint values found; always within the joint limits (when enforced).
    success : ndarray of bool, shape (...)
        True only if a fresh FK of `q` meets `tol_pos` and `tol_rot` (masked components).
    iterations : ndarray of int, shape (...)
        LM iterations spent, restarts included.
    position_error : ndarray, shape (...)
        ``|p_target - p(q)|`` in the robot's length unit (all three components).
    rotation_error : ndarray, shape (...)
        Angle of ``R(q)^T R_target`` in rad.
    restarts_used : ndarray of int, shape (...)
        Random restarts used (0: converged from `q0`).
    code : ndarray of int8, shape (...)
        Index into `STATUS`: 0 "ok", 1 "not_converged"; `ik_path` adds 2 "singular"
        (manipulability below its threshold), 3 "limit" (a joint at its limit), 4 "jump"
        (a joint step above `max_step`) and, on poses it did not reach, 5 "unreachable"
        (see `ik_path` for what each means there), and 6 "collision" (``ik_path(..., scene=)``:
        the solution collides in the scene, exact geometry). `status` gives the names.
    """

    __slots__ = ("_out", "_n", "_batch", "_code")

    def __init__(self, out: np.ndarray, n: int, batch: tuple, code: np.ndarray | None = None):
        # out (N, n + 5): q, iterations, restarts_used, success, position_error, rotation_error
        self._out, self._n, self._batch, self._code = out, n, batch, code

    def _col(self, k):
        return self._out[0, k] if not self._batch else self._out[:, k].reshape(self._batch)

    @property
    def q(self) -> np.ndarray:
        return self._out[0, :self._n] if not self._batch else self._out[:, :self._n].reshape(self._batch + (self._n,))

    @property
    def success(self) -> np.ndarray:
        return self._col(self._n + 2) > 0.5

    @property
    def iterations(self) -> np.ndarray:
        return self._col(self._n).astype(np.int64)

    @property
    def restarts_used(self) -> np.ndarray:
        return self._col(self._n + 1).astype(np.int64)

    @property
    def position_error(self) -> np.ndarray:
        return self._col(self._n + 3)

    @property
    def rotation_error(self) -> np.ndarray:
        return self._col(self._n + 4)

    @property
    def code(self) -> np.ndarray:
        if self._code is not None:
            return self._code if self._batch else self._code.reshape(())[()]
        return np.where(self.success, 0, 1).astype(np.int8)

    @property
    def status(self) -> np.ndarray:
        """Status names (...) of str, see `code`."""
        return np.asarray(STATUS)[self.code]

    def __repr__(self) -> str:
        s = np.asarray(self.success)
        return (f"IKResult(success={int(s.sum())}/{s.size}, max position_error="
                f"{np.max(self.position_error):.3g}, max rotation_error={np.max(self.rotation_error):.3g})")


def parse_mask(mask) -> np.ndarray:
    """Task weights (6,) from None, 6 bools or 6 non-negative weights."""
    if mask is None:
        return np.ones(6)
    W = as_float_array(mask, "mask")
    if W.shape != (6,) or not np.all(np.isfinite(W)) or np.any(W < 0) or not np.any(W > 0):
        raise ValueError("`mask` must be 6 non-negative weights or bools [vx vy vz wx wy wz], "
                         f"not all zero; got {np.asarray(mask).tolist()}.")
    return W


def _check_int(value, name, low):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"`{name}` must be an int; got {type(value).__name__}.")
    if value < low:
        raise ValueError(f"`{name}` must be >= {low}; got {value}.")
    return int(value)


def _check_targets(Tf, batch, offset=0) -> None:
    """NumPy twin of the kernel's `first_bad_target`: raise for a non-finite or non-rigid target."""
    R = Tf[:, :3, :3]
    with np.errstate(invalid="ignore"):
        orth = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
        bottom = np.abs(Tf[:, 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
        det = np.linalg.det(np.where(np.isfinite(R), R, 0.0))
        good = (orth <= 1e-6) & (det > 0) & (bottom <= 1e-12) & np.all(np.isfinite(Tf[:, :3, 3]), axis=-1)
    if not np.all(good):
        _raise_bad_target(Tf, offset + int(np.argmin(good)), batch)


_F64 = np.dtype(np.float64)
_FRESH = itertools.count(int.from_bytes(os.urandom(8), "little") >> 2)  # rng=None: OS entropy once per process


def _seed_base(rng) -> int:
    if rng is None:
        return (next(_FRESH) * 0xD1B54A32D192ED03 % 2 ** 64) >> 1  # a new, scrambled seed per call
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return ((int(rng) + 0x2545F4914F6CDD1D) * 0x9E3779B97F4A7C15 % 2 ** 64) >> 1
    if isinstance(rng, np.random.Generator):
        return int(rng.integers(0, 2 ** 62))
    raise TypeError(f"`rng` must be a numpy Generator, an int seed or None; got {type(rng).__name__}.")


def length_scale(chain) -> float:
    """Characteristic length of the chain (`Chain.length_scale`)."""
    return chain.length_scale


def default_q0(robot) -> np.ndarray:
    """Middle of the joint limits (0 where a side is unlimited)."""
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    both = np.isfinite(lo) & np.isfinite(hi)
    return np.where(both, 0.5 * (np.where(both, lo, 0.0) + np.where(both, hi, 0.0)), np.clip(0.0, lo, hi))


_SETTINGS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_LAST: list = [None]  # (weakref to robot, options key, settings) of the previous call


def settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping, mask_frame="base") -> dict:
    """Validated solver settings, cached per robot and options (``S`` packs them for the kernel)."""
    key = (None if mask is None else tuple(np.asarray(mask, dtype=float).ravel().tolist())
           if np.size(mask) == 6 else repr(mask), tol_pos, tol_rot, max_iter, restarts, joint_limits, damping,
           mask_frame)
    last = _LAST[0]
    if last is not None and last[0]() is robot and last[1] == key:
        return last[2]  # the common case: the same robot and options as the previous call
    per_robot = _SETTINGS.setdefault(robot, {})
    s = per_robot.get(key)
    if s is None:
        s = per_robot[key] = _settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping,
                                       mask_frame)
    _LAST[0] = (weakref.ref(robot), key, s)
    return s


def _settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping, mask_frame):
    n = robot.n
    check_choice(mask_frame, "mask_frame", ("base", "tool"))
    tool = mask_frame == "tool"
    W = parse_mask(mask)
    tol_pos = check_positive(tol_pos, "tol_pos")
    tol_rot = check_positive(tol_rot, "tol_rot")
    damping = check_positive(damping, "damping")
    max_iter = _check_int(max_iter, "max_iter", 1)
    restarts = _check_int(restarts, "restarts", 0)
    if not isinstance(joint_limits, (bool, np.bool_)):
        raise TypeError(f"`joint_limits` must be True or False; got {type(joint_limits).__name__}.")
    chain = robot.chain
    rev = np.asarray(robot.revolute)
    inf = np.full(n, np.inf)
    lo, hi = (robot.qlim[:, 0].copy(), robot.qlim[:, 1].copy()) if joint_limits else (-inf, inf.copy())
    L = length_scale(chain)
    half = np.where(rev, np.pi, L)  # sampling half-width where a limit is missing
    slo = np.where(np.isfinite(lo), lo, np.where(np.isfinite(hi), hi - 2 * half, -half))
    shi = np.where(np.isfinite(hi), hi, np.where(np.isfinite(lo), lo + 2 * half, half))
    wrap = (rev & ~np.isfinite(lo) & ~np.isfinite(hi) & (chain.coupling is None)).astype(float)
    Wl = W * np.r_[np.full(3, 1.0 / L ** 2), np.ones(3)]
    S = np.concatenate([lo, hi, slo, shi, wrap, W, Wl, [0.5 * tol_pos, 0.5 * tol_rot, tol_pos, tol_rot,
                                                        max_iter, restarts, damping, STALL[0], STALL[1],
                                                        float(tool)]])
    S.setflags(write=False)
    q0 = np.clip(default_q0(robot), lo, hi)[None]
    # (left writable like user starts: one compiled kernel variant instead of two; never written)
    return dict(S=S, q0=q0, n=n, lo=lo, hi=hi, slo=slo, shi=shi, wrap=wrap, W=W, Wl=Wl, tool=tool, tol_pos=tol_pos,
                tol_rot=tol_rot, max_iter=max_iter, restarts=restarts, damping=damping)


def _targets(T):
    """T as (N, 4, 4) contiguous float64 plus its batch shape (rigidity checked later)."""
    if type(T) is np.ndarray and T.dtype == np.float64 and T.shape == (4, 4):
        return writable(np.ascontiguousarray(T).reshape(1, 4, 4)), ()   # frozen (trajectory poses): one signature
    T = as_batch(T, "T", (4, 4))
    return writable(np.ascontiguousarray(T.reshape(-1, 4, 4))), T.shape[:-2]


def _start(robot, q0, s, batch):
    """q0 as (1, n) or (N, n) float64 contiguous."""
    if q0 is None:
        return s["q0"]
    q0 = robot._q(q0)
    if q0.ndim == 1:
        return np.array(q0[None], order="C")  # a fresh writable copy: one kernel signature
    try:
        Q0 = np.broadcast_to(q0, batch + (robot.n,))
    except ValueError:
        raise ValueError(f"`q0` must have shape (n,) or broadcast to {batch + (robot.n,)}; "
                         f"got {q0.shape}.") from None
    return writable(np.ascontiguousarray(Q0.reshape(-1, robot.n)))   # a same-shape broadcast_to view is read-only


def ik(robot, T, q0=None, *, method="auto", mask=None, tol_pos=1e-9, tol_rot=1e-9, max_iter=60,
       restarts=250, rng=None, joint_limits=True, progress=None, backend=None, damping=1e-9,
       degrees=False, mask_frame="base") -> IKResult:
    """`SerialRobot.ik` (the module docstring describes the numerical method).

    ``method="auto"`` (default): chains with a closed form (`robot.ik_all`; 7-joint arms
    with their free joint at q0's value) get, per target, the valid in-limit closed-form
    solution nearest to `q0`, verified by FK against `tol_pos`/`tol_rot`; targets where that
    gives nothing get the numerical solve, started from the closed-form solution when there
    is one (else from `q0`). Masked tasks and chains without a closed form go straight to the
    numerical solver. ``"analytic"``: the closed form only (NotImplementedError without one;
    targets without an in-limit solution keep q0 with ``success=False``). ``"numerical"``
    (or ``"numeric"``): the numerical solver only. ``degrees=True``: `q0` and the returned
    ``q`` have their revolute entries in degrees (tolerances stay in rad).
    ``mask_frame="tool"``: error, Jacobian and `mask` in the tool frame, so
    ``mask=[1, 1, 1, 1, 1, 0]`` asks for the position and the tool z axis only.

    Examples
    --------
    >>> from kinchain import models
    >>> puma = models.puma560()
    >>> T = puma.fk(puma.random_q(100, rng=0))
    >>> res = ik(puma, T, rng=0)                                       # what puma.ik(T) calls
    >>> bool(res.success.all()), bool(np.allclose(puma.fk(res.q), T, atol=1e-8))
    (True, True)
    """
    if (method == "auto" and mask is None and joint_limits is True and degrees is False and backend is None
            and progress is None and type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4)
            and type(tol_pos) is float and type(tol_rot) is float and 0.0 < tol_pos < _INF and 0.0 < tol_rot < _INF
            and type(max_iter) is int and max_iter >= 1 and type(restarts) is int and restarts >= 0
            and type(damping) is float and 0.0 < damping < _INF and (mask_frame == "base" or mask_frame == "tool")
            and (rng is None or type(rng) is int or isinstance(rng, np.random.Generator))):
        # (every option valid as the general path would check it: the closed form may answer alone)
        out = _nearest.one_pose(robot, T, q0, tol_pos, tol_rot)    # the closed form's latency path
        if out is not None:
            return IKResult(out, robot.n, ())
    if method == "auto" and not _analytic.supported(robot.chain):
        method = "numerical"                 # no closed form: straight to the numerical solver (and its lean path)
    if (degrees is False and (method == "numerical" or method == "numeric") and backend is None and progress is None
            and type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4)):
        res = _lean(robot, T, q0, mask, tol_pos, tol_rot, max_iter, restarts, rng, joint_limits, damping, mask_frame)
        if res is not None:
            return res
    if degrees is not False:
        return _to_degrees(robot, degrees, ik(
            robot, T, None if q0 is None else robot._q(q0, degrees), method=method, mask=mask, tol_pos=tol_pos,
            tol_rot=tol_rot, max_iter=max_iter, restarts=restarts, rng=rng, joint_limits=joint_limits,
            progress=progress, backend=backend, damping=damping, mask_frame=mask_frame))
    s = settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping, mask_frame)
    if method != "numerical" and method != "numeric":
        _check_rng_backend(rng, backend)     # validated even when the closed form answers
        closed = _closed_form_first(robot, T, q0, method, mask, s["tol_pos"], s["tol_rot"], joint_limits)
        if closed is not None:
            out, batch, missing = closed
            if method == "analytic" or not missing:
                return IKResult(out, robot.n, batch)
            rest = out[:, robot.n + 2] < 0.5      # the numerical solver, from the closed form's pick or q0
            Tf = np.broadcast_to(_targets(T)[0], (out.shape[0], 4, 4))
            one = batch == ()                    # one target keeps the numerical solver's latency path
            if backend is None and not one and _LM[0] is None and np.count_nonzero(rest) <= NUMPY_REST:
                backend = "numpy"                # a few left over: no first compile of the numerical kernels
            res = ik(robot, Tf[0] if one else Tf[rest], out[0, :robot.n] if one else out[rest, :robot.n],
                     method="numerical", mask=mask, tol_pos=tol_pos, tol_rot=tol_rot, max_iter=max_iter,
                     restarts=restarts, rng=rng, joint_limits=joint_limits, progress=progress, backend=backend,
                     damping=damping, mask_frame=mask_frame)
            out[rest] = res._out
            return IKResult(out, robot.n, batch)
    Tf, batch = _targets(T)
    Q0 = _start(robot, q0, s, batch)
    if backend is None and not batch and progress is None:  # one target, compiled: the latency path
        K, P = _packed(robot.chain)
        if K is not None:
            Out = np.empty((1, robot.n + 5))
            if K.ik_batch(P, s["S"], Tf, Q0, _seed_base(rng), 0, Out) >= 0:
                _raise_bad_target(Tf, 0, batch)
            return IKResult(Out, robot.n, batch)
    return _solve(robot, s, Tf, batch, Q0, rng, progress, backend)


# A batch whose closed form leaves at most this many targets to the numerical solver solves them on NumPy
# while the numerical kernels are not loaded in the process (their first compile takes seconds).
NUMPY_REST = 64


def _lean(robot, T, q0, mask, tol_pos, tol_rot, max_iter, restarts, rng, joint_limits, damping, mask_frame):
    """The latency path: one float64 (4, 4) target, compiled kernel; None when it does not apply.

    Same checks as the general path, only cheaper: a float64 (n,) `q0` is passed as it is and the
    kernel reports a NaN/inf in it (then the full validation raises the usual error).
    """
    K, P = _packed(robot.chain)
    if K is None:
        return None
    s = settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping, mask_frame)
    n = s["n"]
    if q0 is None:
        Q0 = s["q0"]
    elif (type(q0) is np.ndarray and q0.dtype is _F64 and q0.shape == (n,) and q0.flags.c_contiguous
          and q0.flags.writeable):  # the kernel's one signature as a view (never written)
        Q0 = q0.reshape(1, n)
    else:
        Q0 = _start(robot, q0, s, ())
    Tf = T.reshape(1, 4, 4) if T.flags.c_contiguous and T.flags.writeable else np.array(T).reshape(1, 4, 4)
    Out = np.empty((1, n + 5))
    bad = K.ik_batch(P, s["S"], Tf, Q0, _seed_base(rng), 0, Out)
    if bad != -1:
        if bad >= 0:
            _raise_bad_target(Tf, 0, ())
        robot._q(q0)  # raises the usual "must be finite" error
        raise ValueError("`q0` must be finite.")
    return IKResult(Out, n, ())


def _check_rng_backend(rng, backend):
    if not (rng is None or isinstance(rng, np.random.Generator)
            or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool))):
        _seed_base(rng)                                       # raises its TypeError
    if backend not in (None, "numba", "numpy"):
        raise ValueError(f"`backend` must be None, 'numba' or 'numpy'; got {backend!r}.")


def _closed_form_first(robot, T, q0, method, mask, tol_pos, tol_rot, joint_limits):
    """`analytic.nearest` for method "auto"/"analytic" (None: use the numerical solver)."""
    if method not in ("auto", "analytic"):
        raise ValueError(f"`method` must be 'auto', 'analytic' or 'numerical'; got {method!r}.")
    full = mask is None or (np.size(mask) == 6 and np.all(np.asarray(mask, dtype=float) > 0))
    if method == "analytic" and not full:
        raise ValueError("`method='analytic'` solves the full pose; it takes no `mask`.")
    if not full:
        return None
    if method == "analytic":
        return _nearest.nearest(robot, T, q0, tol_pos=tol_pos, tol_rot=tol_rot, joint_limits=joint_limits)
    try:  # anything the closed form cannot take (no family, bad input) goes to the numerical path
        return _nearest.nearest(robot, T, q0, tol_pos=tol_pos, tol_rot=tol_rot, joint_limits=joint_limits,
                                 fill=False)
    except (NotImplementedError, ValueError, TypeError):
        return None


def _solve(robot, s, Tf, batch, Q0, rng, progress, backend) -> IKResult:
    if backend is None or backend == "numba":
        K, P = _packed(robot.chain)
        if K is None and backend == "numba":
            raise ImportError("`backend='numba'` needs numba (pip install kinchain[fast]).")
    elif backend == "numpy":
        K = P = None
    else:
        raise ValueError(f"`backend` must be None, 'numba' or 'numpy'; got {backend!r}.")
    n, N = robot.n, Tf.shape[0]
    Out = np.empty((N, n + 5))
    base = _seed_base(rng)
    bar = _progress_bar(progress, N)
    step = N if bar is None else CHUNK
    for a in range(0, N, step):
        b = min(N, a + step)
        Qa = Q0 if Q0.shape[0] == 1 else Q0[a:b]
        if K is not None:
            S = s["S"]

            def block(i, j, a=a, Qa=Qa, S=S):
                bad = K.ik_batch(P, S, Tf[a + i:a + j], Qa if Qa.shape[0] == 1 else Qa[i:j], base, a + i,
                                 Out[a + i:a + j])
                return bad + i if bad >= 0 else bad     # the kernel checks the targets (its first_bad_target)
            bad = [r for r in run_split(block, b - a, THREAD_MIN, blocks_per_thread=4) if r >= 0]
            if bad:
                _raise_bad_target(Tf, a + bad[0], batch)
        else:
            _check_targets(Tf[a:b], batch, a)
            _solve_numpy(robot, Tf[a:b], np.broadcast_to(Qa, (b - a, n)), s, base + a, Out[a:b])
        if bar is not None:
            bar.update(b - a)
    if bar is not None:
        bar.close()
    return _result(Out, batch, n)



def ik_path(robot, T_path, q0, *, max_step=None, singular_tol=1e-3, mask=None, tol_pos=1e-9, tol_rot=1e-9,
            max_iter=60, restarts=0, rng=None, joint_limits=True, damping=1e-9, degrees=False,
            mask_frame="base", scene=None) -> IKResult:
    """`SerialRobot.ik_path`: the first pose solved as `ik` solves it, then that branch followed.

    The first pose gets `ik` from `q0` (closed form first where the chain has one, then
    the numerical solver with its random restarts), so a path starts wherever ``robot.ik``
    would; every later pose is solved from the last successful one, so the solution stays
    on the chosen branch: chains with a closed form (full pose, no `mask`) take the in-limit
    closed-form solution nearest to it when no joint moves more than `max_step` (7-joint arms
    with the free joint held at the first pose's value), every other pose gets the numerical
    solver warm-started there with `restarts` (default 0) random restarts.

    Codes (`IKResult.code`, most severe wins) on a pose that was reached: 4 "jump" (some
    joint moved more than `max_step` since the previous pose: a branch switch or a too coarse
    path), 3 "limit" (a joint within `LIMIT_TOL` = 1e-6 of its limit: the path is being bent
    by it), 2 "singular" (inverse condition of J below `singular_tol`, or, for 6 joints,
    det J changed sign since the previous pose: a singularity was crossed). On a pose that
    was not reached (``success`` False; the next pose starts again from the last good q), why:
    5 "unreachable" (`ik` with restarts finds no solution, within the joint limits or not),
    3 "limit" (reachable only outside the limits, or the followed branch stopped at a joint
    limit), 2 "singular" (the followed branch stopped next to a singularity), 1
    "not_converged" (none of these: the branch was lost although the pose is reachable).
    With a `scene` (a ``collision.Scene`` of this robot), 6 "collision" marks every reached pose
    whose solution collides under the exact geometry (``res.code == 6``; the first such index is
    the first colliding pose); ``success`` still says only whether the pose was reached.

    Examples
    --------
    >>> from kinchain import models
    >>> puma = models.puma560()
    >>> q_path = np.linspace([0.1, -0.6, 0.2, 0.3, 0.5, 0.1], [0.3, -0.4, 0.4, 0.2, 0.7, 0.3], 8)
    >>> res = ik_path(puma, puma.fk(q_path), q_path[0])
    >>> bool(res.success.all()), bool(np.allclose(res.q, q_path, atol=1e-6))
    (True, True)
    """
    q0 = robot._q(q0, degrees)
    if q0.shape != (robot.n,):
        raise ValueError(f"`q0` must have shape ({robot.n},); got {q0.shape}.")
    singular_tol = check_positive(singular_tol, "singular_tol")
    s = settings(robot, mask, tol_pos, tol_rot, max_iter, restarts, joint_limits, damping, mask_frame)
    Tf, batch = _targets(T_path)
    if len(batch) != 1:
        raise ValueError(f"`T_path` must have shape (N, 4, 4); got {np.shape(T_path)}.")
    step = _max_step(robot, max_step)
    n, N = robot.n, Tf.shape[0]
    Out = np.empty((N, n + 5))
    base = _seed_base(rng)
    if N:
        _check_targets(Tf[:1], batch)
        options = dict(mask=mask, tol_pos=tol_pos, tol_rot=tol_rot, max_iter=max_iter, rng=base,
                       joint_limits=joint_limits, damping=damping, mask_frame=mask_frame)
        Out[0] = ik(robot, Tf[0], q0, **options)._out[0]   # the first pose as robot.ik solves it
        q_start = Out[0, :n] if Out[0, n + 2] > 0.5 else np.clip(q0, s["lo"], s["hi"])
        closed = mask is None and _analytic.supported(robot.chain)
        _follow(robot, s, Tf, batch, q_start, base, Out, step, closed)
    res = _result(Out, batch, n, _path_codes(robot, Out, q0, s, step, singular_tol))
    if N and not res.success.all():
        _why_failed(robot, Tf, Out, q0, s, res._code, singular_tol, options)
    if scene is not None and N:  # duck-typed: this layer never imports kinchain.collision
        hit = np.asarray(scene.in_collision(Out[:, :n], exact=True), dtype=bool).reshape(N)
        code = res._code.reshape(N)
        code[hit & (Out[:, n + 2] > 0.5)] = 6
    return _to_degrees(robot, degrees, res) if degrees else res


def _follow(robot, s, Tf, batch, q_start, base, Out, step, closed):
    """Poses 1.. of a path, each from the last successful q (q_start first); Out[1:] written.

    With `closed` (a chain with a closed form, full pose): per pose the in-limit closed-form
    solution nearest to that q (whole turns allowed), taken when no joint moves more than
    `step`, else the warm-started numerical solve; otherwise the numerical solve throughout."""
    n, N = robot.n, Tf.shape[0]
    if N < 2:
        return
    K, P = _packed(robot.chain)
    if not closed:
        if K is not None:
            bad = K.ik_path(P, s["S"], Tf[1:], np.ascontiguousarray(q_start), base + 1, Out[1:])
            if bad >= 0:
                _raise_bad_target(Tf, bad + 1, batch)
            return
        _check_targets(Tf[1:], batch, 1)
    j = _analytic.default_free_joint(robot.chain) if closed else None
    if closed:   # every pose at once; 7-joint arms hold the free joint at the start's value
        try:
            sol = _analytic.ik_all(robot.chain, Tf[1:], qlim=robot.qlim, free=None if j is None else q_start[j])
        except ValueError:
            _check_targets(Tf[1:], batch, 1)            # says which pose is not a rigid transform
            raise
        rev = np.asarray(robot.revolute)
        limits = bool(np.isfinite(s["lo"]).any() or np.isfinite(s["hi"]).any())
    q = q_start
    for k in range(1, N):
        row = Out[k:k + 1]
        if closed:
            _pick_numpy(sol._Q[k - 1:k], sol._F[k - 1:k], sol._B[k - 1:k], q[None], robot.qlim, rev, limits,
                        s["tol_pos"], s["tol_rot"], row)
            if row[0, n + 2] > 0.5 and np.all(np.abs(row[0, :n] - q) <= step):
                q = row[0, :n]
                continue
        if K is not None:
            bad = K.ik_path(P, s["S"], Tf[k:k + 1], np.ascontiguousarray(q), base + k, row)
            if bad >= 0:
                _raise_bad_target(Tf, k, batch)
        else:
            _solve_numpy(robot, Tf[k:k + 1], q[None], s, base + k, row)
        if row[0, n + 2] > 0.5:
            q = row[0, :n]


def _why_failed(robot, Tf, Out, q0, s, code, singular_tol, options):
    """Codes of the poses `ik_path` did not reach (see `ik_path`): unreachable, limit, singular, not_converged."""
    n = robot.n
    ok = Out[:, n + 2] > 0.5
    fail = np.flatnonzero(~ok)
    last = np.maximum.accumulate(np.where(ok, np.arange(len(ok)), -1))[np.maximum(fail - 1, 0)]
    prev = np.where(((fail > 0) & (last >= 0))[:, None], Out[np.maximum(last, 0), :n], np.clip(q0, s["lo"], s["hi"]))
    options = dict(options, method="auto")
    within = ik(robot, Tf[fail], prev, **options).success
    why = np.where(within, 1, 5).astype(np.int8)
    rest = ~within
    if rest.any() and options["joint_limits"]:
        outside = ik(robot, Tf[fail[rest]], prev[rest], **dict(options, joint_limits=False)).success
        why[np.flatnonzero(rest)[outside]] = 3
    q = Out[fail, :n]
    at_limit = np.any((np.abs(q - s["lo"]) <= LIMIT_TOL) | (np.abs(s["hi"] - q) <= LIMIT_TOL), axis=-1)
    singular = _jac.is_singular(_jac.jacobian(robot.chain, np.concatenate([q, prev])), singular_tol)
    singular = singular[:len(fail)] | singular[len(fail):]
    why[within & at_limit] = 3
    why[within & ~at_limit & singular] = 2
    code[fail] = why


def _to_degrees(robot, degrees, res):
    """Revolute columns of res.q in degrees (``degrees=True``)."""
    if not isinstance(degrees, (bool, np.bool_)):
        raise TypeError(f"`degrees` must be True or False; got {type(degrees).__name__}.")
    if degrees:
        cols = np.flatnonzero(robot.revolute)
        res._out[:, cols] = np.rad2deg(res._out[:, cols])
    return res


def _max_step(robot, max_step):
    if max_step is None:
        return np.where(robot.revolute, 0.5, 0.1 * length_scale(robot.chain))
    step = np.broadcast_to(as_batch(np.atleast_1d(max_step), "max_step", (np.size(max_step),)), (robot.n,)) \
        if np.size(max_step) in (1, robot.n) else None
    if step is None or not np.all(step > 0):
        raise ValueError(f"`max_step` must be a positive number or {robot.n} of them; got {max_step!r}.")
    return step


def _path_codes(robot, Out, q0, s, step, singular_tol):
    n = robot.n
    q, ok = Out[:, :n], Out[:, n + 2] > 0.5
    # compare with the last successful q before each pose; the first pose with itself (robot.ik chose its
    # branch, which may be far from q0: that is no jump)
    last = np.maximum.accumulate(np.where(ok, np.arange(len(ok)), -1))
    prev = np.where((np.r_[-1, last[:-1]] >= 0)[:, None], q[np.maximum(np.r_[-1, last[:-1]], 0)], q[:1])
    jump = np.any(np.abs(q - prev) > step, axis=-1)
    at_limit = np.any((np.abs(q - s["lo"]) <= LIMIT_TOL) | (np.abs(s["hi"] - q) <= LIMIT_TOL), axis=-1)
    J = _jac.jacobian(robot.chain, np.vstack([q[:1], q]))
    singular = _jac.is_singular(J[1:], singular_tol)
    if n == 6:
        det = np.linalg.det(J)
        singular |= np.sign(det[1:]) != np.sign(det[:-1])
    code = np.zeros(len(ok), np.int8)
    for c, flag in ((2, singular), (3, at_limit), (4, jump), (1, ~ok)):
        code[flag] = c
    return code


def _raise_bad_target(Tf, k, batch):
    idx = [int(i) for i in np.unravel_index(k, batch)] if batch else []
    where = f"entry {idx}" if batch else "it"
    raise ValueError("`T` must be finite rigid transforms (orthonormal R with det +1, last row 0 0 0 1); "
                     f"{where} is not.")


def _result(Out, batch, n, code=None):
    return IKResult(Out, n, batch, None if code is None else code.reshape(batch))


def _progress_bar(progress, N):
    if progress is None:
        progress = N >= PROGRESS_AUTO and hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        if progress is True:
            raise ImportError("`progress=True` needs tqdm (pip install kinchain[progress]).") from None
        return None
    return tqdm(total=N, desc="ik", unit="pose")


# -- NumPy fallback (no numba): LM vectorized over all unconverged targets ------------------------

def _log_error(T_t, T):
    """e (..., 6) = [p_t - p, log(R_t R^T)] and the rotation angle (...), robust near pi."""
    R = T_t[..., :3, :3] @ np.swapaxes(T[..., :3, :3], -1, -2)
    l = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    tr = np.trace(R, axis1=-2, axis2=-1)
    s = np.linalg.norm(l, axis=-1)
    theta = np.arctan2(s, tr - 1.0)
    k = np.where(s > 1e-300, theta / np.where(s > 1e-300, s, 1.0), 0.5)
    w = k[..., None] * l
    near = tr <= -0.9
    if np.any(near):  # axis from the symmetric part, sign from l
        c = np.cos(theta[near])
        S = (R[near] + np.swapaxes(R[near], -1, -2)) / 2 - c[:, None, None] * np.eye(3)
        i = np.argmax(np.diagonal(S, axis1=-2, axis2=-1), axis=-1)
        u = S[np.arange(len(i)), i] / np.sqrt(np.maximum(S[np.arange(len(i)), i, i], 1e-300))[:, None]
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        u *= np.where(np.sum(u * l[near], -1) < 0, -1.0, 1.0)[:, None]
        w[near] = theta[near, None] * u
    return np.concatenate([T_t[..., :3, 3] - T[..., :3, 3], w], axis=-1), theta


def _rotate_blocks(T, X):
    """R^T applied to both 3-row blocks of X (..., 6, k): base-frame task -> tool frame."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return np.concatenate([Rt @ X[..., :3, :], Rt @ X[..., 3:, :]], axis=-2)


def _task_fkj(chain, q, Tt, tool):
    """(J, e) of the task, in the base frame or (``tool``) in the tool frame."""
    T, J = _jac.fk_jacobian_numpy(chain, q)
    e, _ = _log_error(Tt, T)
    if tool:
        return _rotate_blocks(T, J), _rotate_blocks(T, e[..., None])[..., 0]
    return J, e


def _task(e, W):
    return np.linalg.norm(e[..., :3] * (W[:3] > 0), axis=-1), np.linalg.norm(e[..., 3:] * (W[3:] > 0), axis=-1)


def _solve_numpy(robot, Tt, Q0, s, seed, Out):
    """LM on every unconverged target at once; same steps, stall rule and restarts as the kernel."""
    chain, n, N = robot.chain, robot.n, Tt.shape[0]
    gen = np.random.default_rng(seed)
    lo, hi, W, Wl, wn = s["lo"], s["hi"], s["W"], s["Wl"], s["damping"]
    q = np.clip(Q0, lo, hi)
    best_q, best_E = q.copy(), np.full(N, np.inf)
    iters, used = np.zeros(N, np.int64), np.zeros(N, np.int64)
    done = np.zeros(N, bool)
    J, e = _task_fkj(chain, q, Tt, s["tool"])
    E = 0.5 * np.sum(Wl * e * e, -1)
    mu, E_ref, age = np.full(N, _kern.MU0), E.copy(), np.zeros(N, np.int64)
    cap = _kern.NEAR_ITER * s["max_iter"]  # attempts close to the target may run longer, as in the kernel
    for _ in range((s["restarts"] + 1) * cap):
        ep, er = _task(e, W)
        conv = (ep < 0.5 * s["tol_pos"]) & (er < 0.5 * s["tol_rot"])
        better = ~done & (conv | (E < best_E))
        best_q[better], best_E[better] = q[better], E[better]
        done |= conv
        a = np.flatnonzero(~done & (age < np.where(E < _kern.NEAR_E, cap, s["max_iter"])))
        if a.size == 0:
            break
        iters[a] += 1
        age[a] += 1
        Jt = np.swapaxes(J[a], -1, -2)
        A = Jt @ (Wl[:, None] * J[a]) + (mu[a] * (E[a] + wn))[:, None, None] * np.eye(n)
        dq = np.linalg.solve(A, (Jt @ (Wl * e[a])[..., None]))[..., 0]
        held = ((q[a] <= lo) & (dq < 0)) | ((q[a] >= hi) & (dq > 0))  # active set, as in the kernel
        if held.any():
            Jf = J[a] * (~held)[:, None, :]
            Jt = np.swapaxes(Jf, -1, -2)
            A = Jt @ (Wl[:, None] * Jf) + (mu[a] * (E[a] + wn))[:, None, None] * np.eye(n)
            dq = np.linalg.solve(A, (Jt @ (Wl * e[a])[..., None]))[..., 0]
        qn = np.clip(q[a] + dq, lo, hi)
        Jn, en = _task_fkj(chain, qn, Tt[a], s["tool"])
        En = 0.5 * np.sum(Wl * en * en, -1)
        ok = En < E[a]
        acc = a[ok]
        q[acc], J[acc], e[acc], E[acc] = qn[ok], Jn[ok], en[ok], En[ok]
        mu[acc] = np.maximum(mu[acc] * 0.3, _kern.MU0)
        mu[a[~ok]] = np.minimum(mu[a[~ok]] * 10.0, 1e12)
        check = age[a] % STALL[0] == 0
        near = E[a] < _kern.NEAR_E
        stalled = ((check & (E[a] > np.where(near, _kern.NEAR_FAC, STALL[1]) * E_ref[a])) | (mu[a] > 1e10)
                   | (age[a] >= np.where(near, cap, s["max_iter"])))
        E_ref[a[check]] = E[a[check]]
        r = a[stalled & (used[a] < s["restarts"])]
        if r.size:
            used[r] += 1
            # the best of SEEDS draws by the task error, as the kernel does
            cand = s["slo"] + (s["shi"] - s["slo"]) * gen.random((r.size, _kern.SEEDS, n))
            Tc = _fk.fk(chain, cand)
            ec, _ = _log_error(Tt[r][:, None], Tc)
            if s["tool"]:
                ec = _rotate_blocks(Tc, ec[..., None])[..., 0]
            q[r] = cand[np.arange(r.size), np.argmin(np.sum(Wl * ec * ec, -1), axis=-1)]
            J[r], e[r] = _task_fkj(chain, q[r], Tt[r], s["tool"])
            E[r] = 0.5 * np.sum(Wl * e[r] * e[r], -1)
            mu[r], E_ref[r], age[r] = _kern.MU0, E[r], 0
        age[a[stalled & (used[a] >= s["restarts"])]] = cap
    ep, er = _task(e, W)
    fresh = ~done & (E < best_E)
    best_q[fresh] = q[fresh]
    _finish_numpy(robot, Tt, best_q, s, iters, used, Out)


def _finish_numpy(robot, Tt, q, s, iters, used, Out):
    n = robot.n
    q = np.where(s["wrap"] > 0, q - 2 * np.pi * np.floor((q + np.pi) / (2 * np.pi)), q)
    T = _fk.fk(robot.chain, q)
    e, theta = _log_error(Tt, T)
    perr = np.linalg.norm(e[..., :3], axis=-1)
    if s["tool"]:
        e = _rotate_blocks(T, e[..., None])[..., 0]
    ep, er = _task(e, s["W"])
    inside = np.all((q >= s["lo"]) & (q <= s["hi"]), axis=-1)
    Out[:, :n] = q
    Out[:, n], Out[:, n + 1] = iters, used
    Out[:, n + 2] = inside & (ep < s["tol_pos"]) & (er < s["tol_rot"])
    Out[:, n + 3], Out[:, n + 4] = perr, theta
