"""``robot.ik``'s single-target closed form without Numba: the kernels' own source run on plain floats.

A process that has not loaded Numba (the NumPy tier: a script solving a few poses, the
``kinchain ik`` command) used to solve one target through the batched NumPy subproblems,
hundreds of small array operations (~3 ms). The Numba kernels in ``_analytic_kernels.py``
are scalar Python on tuples of floats before they are compiled, so this module executes a
second, never-compiled copy of that file (`_src`) and runs it on Python floats: lists and
dicts keyed by index tuples stand in for the arrays (``V8[k, i]`` works on both). Same
source, same subproblems, same root order: the answers are the kernels' to rounding.

For ``robot.ik`` only the candidates nearest to q0 are re-checked by FK (in order of their
distance, until one is valid), not all eight: the kernel's pick (`_pick`: the valid
in-limit solution with the smallest largest joint difference, ties to the lower slot) is
the first valid one in that order. Anything unusual (a near miss to polish, a target that
is not rigid, no usable candidate, a 7-joint arm whose q0 value of the fixed joint gives
nothing) returns None, and the general path answers.
"""

from __future__ import annotations

import importlib.util
import math
import time

from . import analytic as _an
from ._plans import _kernel_params

__all__ = ["one_pose", "solve_all"]

_STATE: dict = {}
_KEYS = tuple((i, j) for i in range(4) for j in range(4))


def _src():
    """The pure-Python copy of ``_analytic_kernels`` (never compiled; its own module object)."""
    mod = _STATE.get("mod")
    if mod is None:
        from . import _analytic_kernels

        spec = importlib.util.spec_from_file_location("kinchain.ik._analytic_scalar", _analytic_kernels.__file__)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _STATE["mod"] = mod
    return mod


def _params(plan, qlim):
    """The packed kernel parameters as a list of floats (cached on the plan per limits array)."""
    G = _kernel_params(plan, qlim, None)
    last = plan.data.get("G_list")
    if last is None or last[0] is not G:
        last = plan.data["G_list"] = (G, G.tolist())
    return last[1]


def _candidates(m, code, G, Td, fval):
    """The kernel's 8 candidates: (V8, C8, S8, Z8, idx) dicts/lists, or None (T not rigid)."""
    V8: dict = {}
    C8: dict = {}
    S8: dict = {}
    Z8 = [False] * 8
    P = [0.0] * 12
    if code == 3:
        idx = [0] * 6
        if m._free_core(G, Td, fval, P, {}, {}, [0.0] * 6, idx, V8, C8, S8, Z8):
            return None
        return V8, C8, S8, Z8, idx
    P, status = m._target_m(G[40:52], Td, P)
    if status:
        return None
    if code == 2:
        m._ur_core(G, P, V8, C8, S8, Z8)
    else:
        m._pieper_core((G[4], G[5], G[6]), (G[7], G[8], G[9]), (G[10], G[11], G[12]), (G[13], G[14], G[15]),
                       (G[16], G[17], G[18]), (G[19], G[20], G[21]), (G[28], G[29], G[30]), (G[64], G[65], G[66]),
                       (G[67], G[68], G[69]), (G[94], G[95], G[96]), G[70:76], G[1] == 1.0, G[2], P, G[101:105],
                       V8, C8, S8, Z8)
    return V8, C8, S8, Z8, None


def _slot(m, code, G, cand, k, n, fval):
    """Slot k as (V, C, S) lists of the n joints, or None when it holds no candidate."""
    V8, C8, S8, _, idx = cand
    if code == 3:
        V, C, S = [0.0] * n, [0.0] * n, [0.0] * n
        m._free_slot(G, V8, C8, S8, k, idx, fval, V, C, S)
    else:
        V = [V8[k, i] for i in range(6)]
        C = [C8[k, i] for i in range(6)]
        S = [S8[k, i] for i in range(6)]
    for v in V:
        if math.isnan(v):
            return None
    return V, C, S


def _check(m, code, G, Td, slot, sing, n, k, Q, F, B, prune):
    """The kernel's FK re-check of one slot into the dicts Q, F, B; its status (4: a near miss)."""
    V, C, S = slot
    if code == 3:
        return m._finish_n(G, n, Td, V, C, S, sing, 1e-9, Q, F, B, 0, k, prune)
    return m._finish(G, Td, V, C, S, sing, 1e-9, Q, F, B, 0, k, None)


def _offsets(code):
    """Where the kernel layout keeps q = 0 values, limits and revolute flags: (default, qlim, revolute) offsets."""
    return (76, 83, 97) if code == 3 else (70, 76, 88)


def _sub_plan(plan):
    """(plan the kernel solves, kernel code, fixed joint or None, its joint-value offset)."""
    fast = plan.data.get("scalar")
    if fast is None:
        sub = plan.data["free"][plan.data["default_free"]] if plan.family == "seven" else plan
        j = sub.data.get("j")
        fast = plan.data["scalar"] = (sub, sub.data.get("kernel"), j, 0.0 if j is None else float(sub.geo.default[j]))
    return fast


def one_pose(plan, robot, T, start, tol_pos, tol_rot):
    """``out`` (1, n + 5) in `IKResult`'s layout for one target T (4, 4) from the nearest valid in-limit
    closed-form solution to `start` (n,), with success against tol_pos/tol_rot; None if the general path
    must answer (see the module docstring). A 7-joint arm tries its fixed joint at the start's value,
    then the sweep values in the kernel's order (``_sweep.py``), the first with a usable solution.

    Examples
    --------
    >>> import numpy as np
    >>> from kinchain import models
    >>> from kinchain.ik._families import _plan
    >>> puma = models.puma560()
    >>> q = np.array([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
    >>> out = one_pose(_plan(puma.chain), puma, puma.fk(q), q + 0.01, 1e-9, 1e-9)
    >>> bool(np.allclose(out[0, :6], q)), bool(out[0, 8])       # the branch q came from; success
    (True, True)
    """
    if _an._SPENT[0] > _an.NUMBA_AFTER_SECONDS:
        return None                  # time to load the compiled kernels: the general path does
    t0 = time.perf_counter()
    sub, code, j, offset = _sub_plan(plan)
    if not code:
        return None
    m = _src()
    G = _params(sub, robot.qlim)
    Td = dict(zip(_KEYS, T.ravel().tolist()))
    s = start.tolist()
    if j is None:
        row = _nearest(m, code, G, Td, 0.0, s, robot.n)
    else:
        row = _nearest(m, code, G, Td, s[j] + offset, s, robot.n)
        if row is False:             # the sweep of the fixed joint, as the kernel orders it
            from ._sweep import _sweep_grid, _sweep_order

            grid, fine = _sweep_grid(plan, robot.qlim, j), _sweep_grid(plan, robot.qlim, j, True)
            values = grid[_sweep_order(grid, s[j])].tolist() + fine[_sweep_order(fine, s[j], None)].tolist()
            for f in values:
                row = _nearest(m, code, G, Td, f + offset, s, robot.n)
                if row is not False:
                    break
    _an._SPENT[0] += time.perf_counter() - t0
    if not row:
        return None
    pos, rot = row[-2], row[-1]
    row[-3] = 1.0 if (pos <= tol_pos and rot <= tol_rot) else 0.0
    import numpy as np

    return np.array([row])


def _joints(code, G, n):
    """Per joint (value meaning q = 0, lower, upper limit, revolute) from the kernel layout, cached per G."""
    last = _STATE.get("joints")
    if last is None or last[0] is not G:
        d0, l0, r0 = _offsets(code)
        last = _STATE["joints"] = (G, [(G[d0 + i], G[l0 + 2 * i], G[l0 + 1 + 2 * i], G[r0 + i] == 1.0)
                                       for i in range(n)])
    return last[1]


def _values(code, G, cand, k, n, fval):
    """The n joint values of slot k (no cosines and sines: those only for the slots re-checked)."""
    V8 = cand[0]
    if code != 3:
        return [V8[k, 0], V8[k, 1], V8[k, 2], V8[k, 3], V8[k, 4], V8[k, 5]]
    idx, sign = cand[4], -1.0 if G[5] == 1.0 else 1.0
    V = [fval] * n                   # (the fixed joint keeps fval; a 6-joint chain has no fixed joint)
    for i in range(6):
        V[idx[i]] = sign * V8[k, i]
    return V


_PI, _TWO_PI = math.pi, 2.0 * math.pi


def _nearest(m, code, G, Td, fval, s, n):
    """The row (q toward s, 0, 0, success placeholder, position and rotation error) of the valid in-limit
    candidate nearest to s for the fixed joint value fval; False if there is none; None if the general
    path must answer (a near miss to polish, T not rigid, fval not finite; kernel 3, the sweep's, skips
    near misses as the compiled sweep does). The wrap and the turn toward s are the kernel's `_wrap1` and
    `_toward` written out (the same operations in the same order)."""
    if not math.isfinite(fval):
        return None
    cand = _candidates(m, code, G, Td, fval)
    if cand is None:
        return None
    joints = _joints(code, G, n)
    order = []
    for k in range(8):
        V = _values(code, G, cand, k, n, fval)
        dist = 0.0
        row = []
        for (d, lo, hi, rev), v, si in zip(joints, V, s):
            q = v - d
            if rev:
                if not -_PI < q <= _PI:
                    q = m._wrap_pi(q)
                if not lo <= q <= hi:
                    if lo <= q + _TWO_PI <= hi:
                        q += _TWO_PI
                    elif lo <= q - _TWO_PI <= hi:
                        q -= _TWO_PI
            if not lo <= q <= hi:    # (False for NaN too: an unreachable root)
                break
            if rev:
                alt = q + _TWO_PI * math.floor((si - q) / _TWO_PI + 0.5)
                if lo <= alt <= hi:
                    q = alt
            row.append(q)
            e = abs(q - si)
            if e > dist:
                dist = e
        else:
            order.append((dist, k, row))
    order.sort(key=lambda e: (e[0], e[1]))
    Q: dict = {}
    F: dict = {}
    B: dict = {}
    for _, k, row in order:
        slot = _slot(m, code, G, cand, k, n, fval)
        if _check(m, code, G, Td, slot, cand[3][k], n, k, Q, F, B, True) and code != 3:
            return None              # a near miss: the general path polishes it (the 7R sweep kernel does not)
        if B[0, k, 0]:
            return row + [0.0, 0.0, 0.0, F[0, k, 0], F[0, k, 1]]
    return False


def _toward(x, s, lo, hi, rev):
    """The kernel's `_toward`: x turned by whole turns towards s where that stays inside [lo, hi]."""
    if rev:
        alt = x + 2.0 * math.pi * math.floor((s - x) / (2.0 * math.pi) + 0.5)
        if lo <= alt <= hi:
            return alt
    return x


def solve_all(plan, qlim, T, free=None):
    """Every candidate of one target T (4, 4) as the kernel fills them: (Q, F, B) arrays (1, 8, n), (1, 8, 3),
    (1, 8, 3); `free` the fixed joint's q for a 7-joint arm (default: as `ik_all`). None if T is not rigid.

    Examples
    --------
    >>> import numpy as np
    >>> from kinchain import models
    >>> from kinchain.ik._families import _plan
    >>> ur5 = models.ur5()
    >>> Q, F, B = solve_all(_plan(ur5.chain), ur5.qlim, ur5.fk([0.3, -1.0, 1.2, -0.4, 0.9, 0.2]))
    >>> int(B[0, :, 0].sum())                                      # the UR family's 8 branches
    8
    """
    import numpy as np

    sub, code, j, offset = _sub_plan(plan)
    m = _src()
    n = len(plan.geo.default)
    G = _params(sub, qlim)
    Td = dict(zip(_KEYS, np.asarray(T, dtype=float).ravel().tolist()))
    fval = 0.0 if j is None else (_an._middle(qlim[j]) if free is None else float(free)) + offset
    cand = _candidates(m, code, G, Td, fval)
    if cand is None:
        return None
    Qd: dict = {}
    F: dict = {}
    B: dict = {}
    for k in range(8):
        slot = _slot(m, code, G, cand, k, n, fval)
        if slot is None:
            for i in range(n):
                Qd[0, k, i] = math.nan
            F[0, k, 0] = F[0, k, 1] = F[0, k, 2] = math.nan
            B[0, k, 0] = B[0, k, 1] = B[0, k, 2] = False
        else:
            _check(m, code, G, Td, slot, cand[3][k], n, k, Qd, F, B, False)
    return (np.array([[[Qd[0, k, i] for i in range(n)] for k in range(8)]]),
            np.array([[[F[0, k, c] for c in range(3)] for k in range(8)]]),
            np.array([[[B[0, k, c] for c in range(3)] for k in range(8)]], dtype=bool))
