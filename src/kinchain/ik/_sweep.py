"""7-joint arms in ``robot.ik``: sweep the free joint over its limits, coarse to fine, nearest to q0 first."""

from __future__ import annotations

import math
import sys

import numpy as np

from .._checks import as_batch, writable
from ..robot._jit import run_split
from . import analytic as _an
from ._pick import _pick_numpy
from ._plans import _kernel_params


SWEEP = 32   # 7-joint arms: values of the fixed joint tried by robot.ik when q0's own value gives nothing
# their order, coarse to fine: 4 values spread over the range, then the 4 between them, then 8, then 16
# (on the Panda's q7 from mid-limits starts: 3 values tried on average instead of 8 nearest-first)
FINE = 256   # then, if none of them has an in-limit solution, this many finer values nearest to q0's first: the
# Panda's self-motion can stay inside the limits over a q7 window narrower than SWEEP's spacing (0.19 rad) or
# beyond its outermost values (0.4% of random poses: 0.05-0.3 rad wide); 0.023 rad apart, cheaper than a
# cold numerical start


_KERNEL: list = [None]
_LEVEL = np.array([0 if i % 8 == 4 else 1 if i % 8 == 0 else 2 if i % 4 == 2 else 3 for i in range(SWEEP)])


def _sweep_grid(plan, qlim, j, fine=False):
    """The fixed joint's sweep values (sorted): the midpoints of SWEEP (``fine``: FINE) equal cells of its limits."""
    return _sweep_values(plan, qlim, j)[2 if fine else 1]


def _sweep_values(plan, qlim, j):
    """(qlim, coarse values, fine values, the kernel's packed values ``H``: K, KF, coarse, levels, fine), cached
    per read-only limits array."""
    last = plan.data.get("sweep_last")
    if last is not None and last[0] is qlim:          # the same robot calling again
        return last
    lo, hi = (float(x) for x in qlim[j])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = max(lo, -math.pi), min(hi, math.pi)
    grid, fine_grid = (lo + (np.arange(k) + 0.5) * ((hi - lo) / k) for k in (SWEEP, FINE))
    H = np.concatenate([[SWEEP, FINE], grid, _LEVEL, fine_grid])
    H.setflags(write=False)
    last = (qlim, grid, fine_grid, H)
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:
        plan.data["sweep_last"] = last
    return last


def _sweep_kernel():
    """The compiled sweep (`_sweep_kernels.sweep`), loaded with the analytic kernels; None without them."""
    kernel = _KERNEL[0]
    if kernel is None:
        from . import _sweep_kernels

        got = _sweep_kernels.load()
        if got is None:
            return None
        kernel = _KERNEL[0] = got["sweep"]
    return kernel


def _sweep_order(grid, f0, level=_LEVEL):
    """Indices into `grid` in the order the sweep tries them for start values f0 (M,): (M, len(grid)); by
    `level` first (None: one level), then nearest to f0 (at a tie the lower value first)."""
    d = np.abs(grid - np.asarray(f0)[..., None])
    if level is None:
        return np.argsort(d, axis=-1, kind="stable")
    return np.lexsort((d, np.broadcast_to(level, d.shape)), axis=-1)


def _nearest_free(plan, robot, T, start, tol_pos, tol_rot, joint_limits):
    """`nearest` for a 7-joint arm in one compiled call per block of targets (q0's value, then the sweep);
    None if it does not apply (no kernels, other shapes: the general path, same picks)."""
    j = plan.data["default_free"]
    sub = plan.data["free"][j]
    if sub.data.get("kernel") != 3:
        return None
    kernels = _an._KERNELS[0]
    if kernels is None:              # loaded here under ik_all's rule, so robot.ik compiles only what it calls
        if not (_an._SPENT[0] > _an.NUMBA_AFTER_SECONDS or "numba" in sys.modules
                or (isinstance(T, np.ndarray) and T.size >= 16 * _an.NUMBA_MIN_BATCH)):
            return None
        from . import _analytic_kernels

        kernels = _an._KERNELS[0] = _analytic_kernels.load()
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
    Tf, S = writable(np.ascontiguousarray(Tf)), writable(S)     # frozen poses / starts: one kernel signature
    kernel = _sweep_kernel()
    if kernel is None:
        return None
    G, H = _kernel_params(sub, qlim, None), _sweep_values(plan, qlim, j)[3]
    N = Tf.shape[0]
    out, seed = np.empty((N, n + 5)), np.empty((N, n))
    limits, tp, tr = bool(joint_limits), float(tol_pos), float(tol_rot)
    if N == 1:                       # one target: no thread split
        m = kernel(G, H, Tf, S, limits, tp, tr, out, seed)
        return None if m < 0 else (out, batch, m, seed)

    def block(a, b):
        m = kernel(G, H, Tf[a:b], S if S.shape[0] == 1 else S[a:b], limits, tp, tr, out[a:b], seed[a:b])
        return m if m >= 0 else m - a

    counts = run_split(block, N, 256, blocks_per_thread=4)
    if min(counts) < 0:
        return None                  # a target that is not a rigid transform: the general path says which
    return out, batch, int(sum(counts)), seed


def _free_one(plan, robot, T, start, tol_pos, tol_rot):
    """`_nearest_free` for one float64 (4, 4) C-contiguous target and a finite start (n,), within the limits,
    with the kernels loaded: ``out`` (1, n + 5) if the closed form solved it, else None (robot.ik's latency
    path: the kernel's arguments cached per robot limits, no batch handling)."""
    qlim = robot.qlim
    one = plan.data.get("sweep_one")
    if one is None or one[0] is not qlim:
        j = plan.data["default_free"]
        sub = plan.data["free"][j]
        kernel = _KERNEL[0] if _an._KERNELS[0] is not None else None
        if sub.data.get("kernel") != 3 or kernel is None or qlim.flags.writeable:
            fast = _nearest_free(plan, robot, T, start, tol_pos, tol_rot, True)
            return fast[0] if fast is not None and not fast[2] else None
        one = plan.data["sweep_one"] = (qlim, _kernel_params(sub, qlim, None), _sweep_values(plan, qlim, j)[3],
                                        kernel)
    _, G, H, kernel = one
    n = robot.n
    S = start.reshape(1, n) if start.flags.writeable and start.flags.c_contiguous else np.array(start).reshape(1, n)
    out, seed = np.empty((1, n + 5)), np.empty((1, n))
    m = kernel(G, H, writable(T).reshape(1, 4, 4), S, True, float(tol_pos), float(tol_rot), out, seed)
    return out if m == 0 else None


def _sweep_numpy(plan, robot, T, S, out, batch, j, tol_pos, tol_rot, joint_limits):
    """The NumPy twin of the kernel's sweep for the targets `nearest` left without a solution (out updated)."""
    n, qlim = robot.n, robot.qlim
    Tall = np.broadcast_to(np.asarray(T, dtype=float), batch + (4, 4)).reshape(-1, 4, 4)
    Sall = np.broadcast_to(S, (out.shape[0], n))
    rev = plan.data.get("revolute", ~plan.geo.prismatic)
    seed = np.full((out.shape[0], n), np.nan)
    least = np.full(out.shape[0], np.inf)      # limit violation of each target's seed so far
    for grid, level in ((_sweep_grid(plan, qlim, j), _LEVEL), (_sweep_grid(plan, qlim, j, True), None)):
        idx = np.flatnonzero(out[:, n + 2] < 0.5)
        if idx.size == 0:
            break
        M, K = idx.size, len(grid)
        Sm = np.ascontiguousarray(Sall[idx])
        sol = _an.ik_all(robot.chain, Tall[idx][:, None], qlim=qlim, free=grid, backend="numpy")   # (no compile)
        Q, F, B = sol._Q.reshape(M, K, -1, n), sol._F.reshape(M, K, -1, 3), sol._B.reshape(M, K, -1, 3)
        # the kernel's order (coarse to fine, nearest to the start's value first); the first with a usable solution
        order = _sweep_order(grid, Sm[:, j], level)
        usable = (B[..., 1] if joint_limits else B[..., 0]).any(axis=-1)
        rows = np.arange(M)
        first = order[rows, np.argmax(np.take_along_axis(usable, order, axis=-1), axis=-1)]
        part = np.empty((M, n + 5))
        _pick_numpy(Q[rows, first], F[rows, first], B[rows, first], Sm, qlim, rev, joint_limits, tol_pos, tol_rot,
                    part)
        found = ~np.isnan(part[:, 0])
        out[idx[found]] = part[found]
        if joint_limits:   # a seed for the numerical solver: the valid candidate of least limit violation, clipped
            Q, B = Q.reshape(M, -1, n), B.reshape(M, -1, 3)
            with np.errstate(invalid="ignore"):
                v = (np.maximum(qlim[:, 0] - Q, 0.0) + np.maximum(Q - qlim[:, 1], 0.0)).sum(axis=-1)
            v = np.where(B[..., 0], v, np.inf)
            k = np.argmin(v, axis=-1)
            better = v[rows, k] < least[idx]
            least[idx[better]] = v[rows, k][better]
            seed[idx[better]] = np.clip(Q[rows, k][better], qlim[:, 0], qlim[:, 1])
    seed[out[:, n + 2] >= 0.5] = np.nan
    return int(np.count_nonzero(out[:, n + 2] < 0.5)), seed
