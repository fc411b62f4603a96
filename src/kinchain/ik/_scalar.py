"""``robot.ik``'s single-target closed form without Numba: the kernels' own source run on plain floats.

A process that has not loaded Numba (the NumPy tier: a script solving a few poses, the
``kinchain ik`` command) used to solve one target through the batched NumPy subproblems,
hundreds of small array operations (~3 ms). The Numba kernels in ``_analytic_kernels.py``
are scalar Python on tuples of floats before they are compiled, so this module binds their
code to a second, never-compiled module (`_src`) and runs it on Python floats: lists and
dicts keyed by index tuples stand in for the arrays (``V8[k, i]`` works on both). Same
source, same subproblems, same root order: the answers are the kernels' to rounding.

For ``robot.ik`` not all eight candidates are made: the kernel's pick (`_pick`: the valid
in-limit solution with the smallest largest joint difference to q0, ties to the lower slot)
is found by a best-first search over the core's branches (`_nearest`, `_search`: a branch's
bound is the largest difference of the joints it has fixed), which FK-checks candidates in
the order of their distance until one is valid and computes only the branches that can
still hold a nearer one; the same floats as the full enumeration (`_nearest_all`, kept as
the tests' reference). Anything unusual (a near miss to polish, a target that is not
rigid, no usable candidate, a 7-joint arm whose q0 value of the fixed joint and sweep give
nothing) returns None, and the general path answers.
"""

from __future__ import annotations

import heapq
import math
import time
import types

from . import analytic as _an
from ._analytic_kernels import POLISH_MAX
from ._plans import _kernel_params

__all__ = ["one_pose", "solve_all"]

_STATE: dict = {}
_KEYS = tuple((i, j) for i in range(4) for j in range(4))


def _src():
    """The pure-Python copy of ``_analytic_kernels``: its functions' code objects (a compiled kernel's
    ``py_func``'s) bound to a module of their own, so that they call one another uncompiled whether or not
    Numba has compiled the original (no second compile of the source: that cost ~20 ms without .pyc files)."""
    mod = _STATE.get("mod")
    if mod is None:
        from . import _analytic_kernels as kernels

        mod = types.ModuleType("kinchain.ik._analytic_scalar")
        g = mod.__dict__
        for name, value in list(vars(kernels).items()):
            if name.startswith("__"):
                continue
            f = getattr(value, "py_func", value)
            if isinstance(f, types.FunctionType) and f.__module__ == kernels.__name__:
                value = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
            g[name] = value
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
    >>> _an._SPENT[0] = 0.0           # (after 0.25 s spent on NumPy in this process it defers to the kernels)
    >>> out = one_pose(_plan(puma.chain), puma, puma.fk(q), q + 0.01, 1e-9, 1e-9)
    >>> bool(np.allclose(out[0, :6], q)), bool(out[0, 8])       # the branch q came from; success
    (True, True)
    """
    if _an._SPENT[0] > _an.NUMBA_AFTER_SECONDS:
        return None                  # time to load the compiled kernels: the general path does
    t0 = time.perf_counter()
    qlim = robot.qlim
    fast = plan.data.get("scalar_one")
    if fast is None or fast[0] is not qlim:    # (cached per read-only limits array: the same robot again)
        sub, code, j, offset = _sub_plan(plan)
        if not code:
            return None
        G = _params(sub, qlim)
        fast = (qlim, sub, code, j, offset, G, _context(sub, G, code, robot.n))
        if not qlim.flags.writeable:
            plan.data["scalar_one"] = fast
    _, sub, code, j, offset, G, ctx = fast
    Tl = T.ravel().tolist()
    target = _target(ctx[0], Tl)
    if target[1]:
        row = None                   # not a rigid transform: the general path says so
    else:
        s = start.tolist()
        row = _nearest(ctx, code, G, target, Tl, 0.0 if j is None else s[j] + offset, s)
        if row is False and j is not None:   # the sweep of the fixed joint, as the kernel orders it
            from ._sweep import _sweep_grid, _sweep_order

            grid, fine = _sweep_grid(plan, robot.qlim, j), _sweep_grid(plan, robot.qlim, j, True)
            values = grid[_sweep_order(grid, s[j])].tolist() + fine[_sweep_order(fine, s[j], None)].tolist()
            for f in values:
                row = _nearest(ctx, code, G, target, Tl, f + offset, s)
                if row is not False:
                    break
    _an._SPENT[0] += time.perf_counter() - t0
    if not row:
        return None
    pos, rot = row[-2], row[-1]
    row[-3] = 1.0 if (pos <= tol_pos and rot <= tol_rot) else 0.0
    import numpy as np

    return np.array([row])


def _context(sub, G, code, n):
    """What `_nearest` needs of a plan besides the target, cached per packed parameters G: (inv(M) rows,
    FK joints and tool for `_fk_error`, per joint (q = 0 value, lower, upper, revolute), core arguments
    (kernels 1, 2: `_pieper_core`'s constant ones; kernel 3: `_arrange_base`'s constant part of the arrangement
    and the whole arrangement if the fixed joint moves no axis, else None), the source module)."""
    last = sub.data.get("scalar_context")
    if last is not None and last[0] is G:
        return last[1]
    m = _src()
    if code == 3:
        fk = ([((G[10 + 3 * i], G[11 + 3 * i], G[12 + 3 * i]), (G[31 + 3 * i], G[32 + 3 * i], G[33 + 3 * i]), False)
               for i in range(n)], tuple(G[64:76]))
        j, side = int(G[3]), G[4]
        moving = j >= 0 and any((side == 0.0 and i > j) or (side == 1.0 and i < j) for i in range(n) if i != j)
        base = _arrange_base(m, G, n, j, side)
        args = (base, None if moving else _arrange(m, base, None))    # the fixed joint moves no axis: once
    else:
        fk = ([((G[4 + 3 * i], G[5 + 3 * i], G[6 + 3 * i]), (G[22 + 3 * i], G[23 + 3 * i], G[24 + 3 * i]),
                G[1] == 1.0 and i == 2) for i in range(6)], tuple(G[52:64]))
        args = ((G[4], G[5], G[6]), (G[7], G[8], G[9]), (G[10], G[11], G[12]), (G[13], G[14], G[15]),
                (G[16], G[17], G[18]), (G[19], G[20], G[21]), (G[28], G[29], G[30]), (G[64], G[65], G[66]),
                (G[67], G[68], G[69]), (G[94], G[95], G[96]), G[70:76], G[1] == 1.0, G[2])
    d0, l0, r0 = _offsets(code)
    joints = [(G[d0 + i], G[l0 + 2 * i], G[l0 + 1 + 2 * i], G[r0 + i] == 1.0) for i in range(n)]
    ctx = (G[52:64] if code == 3 else G[40:52], fk, joints, args, m)
    sub.data["scalar_context"] = (G, ctx)
    return ctx


def _arrange_base(m, G, n, j, side):
    """The constant part of `_free_core`'s arrangement of the six joints other than the fixed joint j: per
    core slot (axis w, point r, whether joint j moves it), the q = 0 values d and the joint of each slot, and
    s (the closest point of slots 0 and 1) where joint j moves neither (else None)."""
    rev = G[5] == 1.0
    slots, D, idx = [None] * 6, [0.0] * 6, [0] * 6
    k = 0
    for i in range(n):
        if i == j:
            continue
        mm = 5 - k if rev else k
        moves = j >= 0 and ((side == 0.0 and i > j) or (side == 1.0 and i < j))
        slots[mm] = (m._v(G, 10 + 3 * i), m._v(G, 31 + 3 * i), moves)
        D[mm], idx[mm] = -G[76 + i] if rev else G[76 + i], i
        k += 1
    s = None if slots[0][2] or slots[1][2] else m._closest(slots[0][0], slots[0][1], slots[1][0], slots[1][1])
    return slots, D, idx, s


def _arrange(m, base, E):
    """`_free_core`'s arrangement (`_arrange_base`; E: the fixed joint's motion as it applies to the axes it
    moves): (axes w, points r, q = 0 values d, joint of each core slot, s, c, x6), the same floats."""
    slots, D, idx, s = base
    W, R = [None] * 6, [None] * 6
    for mm in range(6):
        wi, ri, moves = slots[mm]
        if moves:                    # `_mv(E, wi)`, `_pt(E, ri)` written out
            e0, e1, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11 = E
            x0, x1, x2 = wi
            W[mm] = (e0 * x0 + e1 * x1 + e2 * x2, e4 * x0 + e5 * x1 + e6 * x2, e8 * x0 + e9 * x1 + e10 * x2)
            x0, x1, x2 = ri
            R[mm] = (e0 * x0 + e1 * x1 + e2 * x2 + e3, e4 * x0 + e5 * x1 + e6 * x2 + e7,
                     e8 * x0 + e9 * x1 + e10 * x2 + e11)
        else:
            W[mm], R[mm] = wi, ri
    if s is None:
        s = m._closest(W[0], R[0], W[1], R[1])
    return W, R, D, idx, s, m._closest(W[3], R[3], W[4], R[4]), m._unit_perp(W[5])


def _free_args(m, G, n, P, fval, fixed):
    """`_free_core` up to its `_pieper_core` call: that call's arguments (without its outputs) and the joint of
    each core slot, for P = T @ inv(M) (12 floats) and the fixed joint's value fval (`fixed`: `_arrange_base`'s
    constant part and the whole arrangement when the fixed joint moves no axis, else None, as `_context` keeps
    them)."""
    j, side = int(G[3]), G[4]
    Pt = tuple(P)
    E = None
    if j >= 0:
        E = m._motion(m._v(G, 10 + 3 * j), m._v(G, 31 + 3 * j), fval, False)
        if side == 0.0:
            Pt = m._compose(Pt, m._inv12(E))
        else:
            E = m._inv12(E)
            Pt = m._compose(E, Pt)
    W, R, D, idx, s, c, x6 = _arrange(m, fixed[0], E) if fixed[1] is None else fixed[1]
    if G[5] == 1.0:
        Pt = m._inv12(Pt)
    return (W[0], W[1], W[2], W[3], W[4], W[5], R[2], c, s, x6, D, False, G[2], Pt, G[6:10]), idx


def _nearest(ctx, code, G, target, T, fval, s):
    """`_nearest_all`'s row by the search of the branches (`_search`): the same row, False or None."""
    if not math.isfinite(fval):
        return None
    Mi, fk, joints, args, m = ctx
    n = len(joints)
    qs = [0.0] * n
    if code == 3:
        j, sign = int(G[3]), -1.0 if G[5] == 1.0 else 1.0
        bound = 0.0
        if j >= 0:                   # the fixed joint: the same distance for every candidate
            d, lo, hi, rev = joints[j]
            node = _child(0.0, qs, ((fval, (j, 1.0, d, lo, hi, rev, s[j])),))
            if node is None:
                return False
            bound, qs = node
        if target[1]:
            return None
        args, idx = _free_args(m, G, n, target[0], fval, args)
        cols = [(i, sign) + joints[i] + (s[i],) for i in idx]
        expand = _pieper_tree(m, args, cols)
        cf, sf = (math.cos(fval), math.sin(fval)) if j >= 0 else (0.0, 0.0)

        def check(leaf):             # `_free_slot`, then `_finish_n`'s re-check (no near-miss exit: the sweep's)
            C, Sn = [cf] * n, [sf] * n
            for i in range(6):
                C[idx[i]] = leaf[2][i]
                Sn[idx[i]] = -leaf[3][i] if sign < 0.0 else leaf[3][i]
            pos, rot = _fk_error(m._compose, fk, C, Sn, C, T)     # (V unused: no prismatic joint)
            return (pos, rot) if max(pos / G[2], rot) <= 1e-9 else False
    else:
        cols = [(i, 1.0) + joints[i] + (s[i],) for i in range(6)]
        if code == 2:
            expand = _ur_tree(m, G, target[0], cols)
        else:
            expand = _pieper_tree(m, args + (target[0], G[101:105]), cols)

        def check(leaf):             # `_finish`'s re-check; a near miss: the general path polishes it
            pos, rot = _fk_error(m._compose, fk, leaf[2], leaf[3], leaf[1], T)
            res = max(pos / G[2], rot)
            if 1e-12 < res < POLISH_MAX:
                return None
            return (pos, rot) if res <= 1e-9 else False
    return _search((bound if code == 3 else 0.0, 0, expand, None, qs), check)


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


def _nearest_all(m, code, G, Td, fval, s, n):
    """The row (q toward s, 0, 0, success placeholder, position and rotation error) of the valid in-limit
    candidate nearest to s for the fixed joint value fval; False if there is none; None if the general
    path must answer (a near miss to polish, T not rigid, fval not finite; kernel 3, the sweep's, skips
    near misses as the compiled sweep does). The wrap and the turn toward s are the kernels' `_wrap1` and
    turn (`_sweep_kernels._distance`) written out (the same operations in the same order)."""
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
            q = _into_limits(v - d, lo, hi, si, rev, m)
            if q is None:
                break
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


# -- robot.ik's search: only the branches that can hold the nearest candidate ------------------------------
#
# The cores compute all 8 candidates; the pick (the nearest in-limit one to s: smallest largest joint
# difference, ties to the lower slot) needs few of them. A core is a tree of 2-way choices, Pieper q3 -> (q1,
# q2) -> (q4, q5, q6), UR q1 -> (q5, q6) -> (q3, q2, q4); a node's bound is the largest difference of the
# joints it has fixed (each joint turned and wrapped as `_nearest_all` does, a joint outside its limits
# prunes the node), which no candidate below it beats. Nodes leave a heap by (bound, lowest slot below),
# so candidates leave it in `_nearest_all`'s order (distance, slot) and only those are FK-checked. Each node
# evaluates the core's own expressions with the core's helpers: the floats of the full enumeration
# (tests/test_ik_scalar.py compares both).


def _into_limits(q, lo, hi, si, rev, m):
    """Joint value q wrapped (revolute), turned by whole turns into [lo, hi] and toward the start si, as the
    kernels' `_wrap1` and `_sweep_kernels._distance` do (the same operations in the same order; m: `_src()`);
    None outside the limits (NaN too: an unreachable root)."""
    if rev:
        if not -_PI < q <= _PI:
            q = m._wrap_pi(q)
        if not lo <= q <= hi:
            if lo <= q + _TWO_PI <= hi:
                q += _TWO_PI
            elif lo <= q - _TWO_PI <= hi:
                q -= _TWO_PI
        if not lo <= q <= hi:
            return None
        alt = q + _TWO_PI * math.floor((si - q) / _TWO_PI + 0.5)
        return alt if lo <= alt <= hi else q
    return q if lo <= q <= hi else None


def _child(bound, qs, pairs):
    """(bound, qs) of a node that fixes the (value, column) pairs below a node of (bound, qs); None if pruned.
    (`_into_limits` written out: the same operations in the same order, without two calls per joint.)"""
    qs = list(qs)
    for v, (i, sign, d, lo, hi, rev, si) in pairs:
        q = sign * v - d
        if rev:
            if not -_PI < q <= _PI:
                q = _src()._wrap_pi(q)
            if not lo <= q <= hi:
                if lo <= q + _TWO_PI <= hi:
                    q += _TWO_PI
                elif lo <= q - _TWO_PI <= hi:
                    q -= _TWO_PI
                if not lo <= q <= hi:
                    return None
            alt = q + _TWO_PI * math.floor((si - q) / _TWO_PI + 0.5)
            if lo <= alt <= hi:
                q = alt
        elif not lo <= q <= hi:
            return None
        qs[i] = q
        e = abs(q - si)
        if e > bound:
            bound = e
    return bound, qs


def _search(root, check):
    """Best-first over the tree below `root` (a node: (bound, lowest slot, expand, data, qs)); expand(data, bound,
    qs) lists the children, leaves have expand None and are FK-checked by check(data): the row of the first
    valid one, False if none, None if a check says the general path must answer."""
    heap = [root]
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        bound, _, expand, data, qs = pop(heap)
        if expand is not None:
            for node in expand(data, bound, qs):
                push(heap, node)
            continue
        ok = check(data)
        if ok is None:
            return None
        if ok:
            return qs + [0.0, 0.0, 0.0, ok[0], ok[1]]
    return False


def _pk2_pair(m, w1, w2, u, v, d1, d2):
    """`_pk2cs` for sign +1 and -1 in one call: ((th1, c1, s1, th2, c2, s2) of each; the flags left out), with
    its two `_pk1cs` calls written out and what the signs share computed once (the same operations in the same
    order: the same floats)."""
    ax, ay, az = w1
    bx, by, bz = w2
    ux, uy, uz = u
    vx, vy, vz = v
    c12 = ax * bx + ay * by + az * bz
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    s2 = nx * nx + ny * ny + nz * nz
    w1v, w2u = ax * vx + ay * vy + az * vz, bx * ux + by * uy + bz * uz
    alpha = (w1v - c12 * w2u) / s2
    beta = (w2u - c12 * w1v) / s2
    uu = ux * ux + uy * uy + uz * uz
    g2 = (uu - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / s2
    scale = max(uu, 1e-300)
    gamma = math.sqrt(max(g2, 0.0)) if g2 >= -1e-9 * scale else math.nan
    tiny, atan2, sqrt = m._TINY, math.atan2, math.sqrt
    # th2 = _pk1cs(w2, u, z, d2): u's part (its w2 component is w2u) and th1 = _pk1cs(w1, z, v, d1): v's part
    px, py, pz = ux - bx * w2u, uy - by * w2u, uz - bz * w2u
    pp = px * px + py * py + pz * pz
    ox, oy, oz = vx - ax * w1v, vy - ay * w1v, vz - az * w1v
    oo = ox * ox + oy * oy + oz * oz
    vv = vx * vx + vy * vy + vz * vz
    out = []
    for sg in (gamma, -1.0 * gamma):
        zx, zy = ax * alpha + bx * beta + nx * sg, ay * alpha + by * beta + ny * sg
        zz = az * alpha + bz * beta + nz * sg
        z2 = zx * zx + zy * zy + zz * zz
        b = bx * zx + by * zy + bz * zz
        qx, qy, qz = zx - bx * b, zy - by * b, zz - bz * b
        if pp * (qx * qx + qy * qy + qz * qz) <= tiny * max(uu * z2, 1e-300):
            th2, ca, sa = d2, math.cos(d2), math.sin(d2)
        else:
            x = px * qx + py * qy + pz * qz
            y = (py * qz - pz * qy) * bx + (pz * qx - px * qz) * by + (px * qy - py * qx) * bz
            h = sqrt(x * x + y * y)
            th2, ca, sa = atan2(y, x), x / h, y / h
        a = ax * zx + ay * zy + az * zz
        rx, ry, rz = zx - ax * a, zy - ay * a, zz - az * a
        if (rx * rx + ry * ry + rz * rz) * oo <= tiny * max(z2 * vv, 1e-300):
            th1, cb, sb = d1, math.cos(d1), math.sin(d1)
        else:
            x = rx * ox + ry * oy + rz * oz
            y = (ry * oz - rz * oy) * ax + (rz * ox - rx * oz) * ay + (rx * oy - ry * ox) * az
            h = sqrt(x * x + y * y)
            th1, cb, sb = atan2(y, x), x / h, y / h
        out.append((th1, cb, sb, th2, ca, sa))
    return out


def _pieper_tree(m, args, cols):
    """`_pieper_core`'s candidates as a tree (its root's expand, see `_search`); args as `_pieper_core` takes
    them (without the outputs), cols[i] the column of the core's joint i. Leaves hold (slot, V, C, S)."""
    w1, w2, w3, w4, w5, w6, r3, c, s, x6, d, prism, scale, P, slots = args
    rotcs, pk1cs, sub = m._rotcs, m._pk1cs, m._sub
    pw = m._pt(P, c)
    D2 = m._dot(sub(pw, s), sub(pw, s))
    a, b = m._mv(P, w6), m._mv(P, x6)
    if prism:
        bb = m._dot(w3, sub(c, s))
        disc = bb * bb - m._dot(sub(c, s), sub(c, s)) + D2
        tolp = 1e-12 * scale * scale
        root = math.sqrt(max(disc, 0.0)) if disc >= -tolp else math.nan
        roots = ((-bb + root, 1.0, 0.0), (-bb - root, 1.0, 0.0))
    else:
        h = m._dot(w3, sub(c, s))
        v3a, c3a, s3a, v3b, c3b, s3b, _ = m._pk3cs(w3, sub(c, r3), sub(s, r3), D2 - h * h)
        roots = ((v3a, c3a, s3a), (v3b, c3b, s3b))
    c0, c1, c2, c3, c4, c5 = cols

    def last(data, bound, qs):       # node (slot k with q1..q5): q6 makes it a candidate
        k, arm, th4, c4_, s4_, th5, c5_, s5_, bw = data
        y = rotcs(w5, c5_, -s5_, rotcs(w4, c4_, -s4_, bw))
        th6, c6_, s6_, _ = pk1cs(w6, x6, y, d[5])
        node = _child(bound, qs, ((th6, c5),))
        if node is None:
            return ()
        th1, cb1, sb1, th2, ca2, sa2, v3, cs3, ss3 = arm
        return ((node[0], k, None, (k, (th1, th2, v3, th4, th5, th6), (cb1, ca2, cs3, c4_, c5_, c6_),
                                    (sb1, sa2, ss3, s4_, s5_, s6_)), node[1]),)

    def wrist(data, bound, qs):      # node (q3 root e, shoulder root g): q4, q5 of its two wrist roots
        e, g, arm = data
        th1, cb1, sb1, th2, ca2, sa2, v3, cs3, ss3 = arm
        aw = rotcs(w2, ca2, -sa2, rotcs(w1, cb1, -sb1, a))
        bw = rotcs(w2, ca2, -sa2, rotcs(w1, cb1, -sb1, b))
        if not prism:
            aw, bw = rotcs(w3, cs3, -ss3, aw), rotcs(w3, cs3, -ss3, bw)
        out = []
        for f, (th4, c4_, s4_, th5, c5_, s5_) in enumerate(_pk2_pair(m, w4, w5, w6, aw, d[3], d[4])):
            node = _child(bound, qs, ((th4, c3), (th5, c4)))
            if node is not None:
                k = int(slots[2 * e + g]) * 2 + f
                out.append((node[0], k, last, (k, arm, th4, c4_, s4_, th5, c5_, s5_, bw), node[1]))
        return out

    def shoulder(data, bound, qs):   # node (q3 root e): its two shoulder roots
        e, v3, cs3, ss3 = data
        Y = m._add(c, m._mul(w3, v3)) if prism else m._add(r3, rotcs(w3, cs3, ss3, sub(c, r3)))
        out = []
        for g, (th1, cb1, sb1, th2, ca2, sa2) in enumerate(_pk2_pair(m, w1, w2, sub(Y, s), sub(pw, s), d[0], d[1])):
            node = _child(bound, qs, ((th1, c0), (th2, c1)))
            if node is not None:
                out.append((node[0], int(slots[2 * e + g]) * 2, wrist,
                            (e, g, (th1, cb1, sb1, th2, ca2, sa2, v3, cs3, ss3)), node[1]))
        return out

    def elbow(data, bound, qs):      # the root: the two roots of q3
        out = []
        for e in range(2):
            v3, cs3, ss3 = roots[e]
            node = _child(bound, qs, ((v3, c2),))
            if node is not None:
                out.append((node[0], 2 * min(int(slots[2 * e]), int(slots[2 * e + 1])), shoulder, (e, v3, cs3, ss3),
                            node[1]))
        return out

    return elbow


def _ur_tree(m, G, P, cols):
    """`_ur_core`'s candidates as a tree (its root's expand), as `_pieper_tree`; leaves hold (slot, V, C, S), the
    cosines and sines as `_ur_core` spells them (``_rot(w, th, u)`` is ``_rotcs(w, cos th, sin th, u)``: each
    angle's cosine and sine taken once)."""
    w1, wp, w3, w4, w5, w6 = (G[4], G[5], G[6]), (G[7], G[8], G[9]), (G[10], G[11], G[12]), \
        (G[13], G[14], G[15]), (G[16], G[17], G[18]), (G[19], G[20], G[21])
    r1, r2, r3, r4, r5, r6 = (G[22], G[23], G[24]), (G[25], G[26], G[27]), (G[28], G[29], G[30]), \
        (G[31], G[32], G[33]), (G[34], G[35], G[36]), (G[37], G[38], G[39])
    o, d, x4 = (G[64], G[65], G[66]), G[70:76], (G[97], G[98], G[99])
    rotcs, sub, add, mtv, pk1, pk3 = m._rotcs, m._sub, m._add, m._mtv, m._pk1, m._pk3
    cos, sin = math.cos, math.sin
    pt_o = m._pt(P, o)
    th_a, th_b, _ = m._pk4(w1, sub(pt_o, r1), wp, m._dot(wp, sub(o, r1)), -d[0])
    g6 = m._mv(P, w6)
    pP = (P[3], P[7], P[11])
    c0, c1, c2, c3, c4, c5 = cols

    def last(data, bound, qs):       # node (slot k with q1, q5, q6, q3): q2, q4 make it a candidate
        k, v1, v5, v6, v3, cs, cm3, sm3, Y, q4, yq = data
        v2, _ = pk1(wp, sub(Y, r2), sub(q4, r2), d[1], m._TINY)
        cm2, sm2 = cos(-v2), sin(-v2)
        v4, _ = pk1(w4, x4, rotcs(w3, cm3, sm3, rotcs(wp, cm2, sm2, yq)), d[3], m._TINY)
        node = _child(bound, qs, ((v2, c1), (v4, c3)))
        if node is None:
            return ()
        c1_, s1_, cm5, sm5, cm6, sm6, c3_, s3_ = cs
        return ((node[0], k, None, (k, (v1, v2, v3, v4, v5, v6), (c1_, cm2, c3_, cos(v4), cm5, cm6),
                                    (s1_, -sm2, s3_, sin(v4), -sm5, -sm6)), node[1]),)

    def elbow(data, bound, qs):      # node (shoulder sh, wrist wr): q3 of its two elbow roots
        sh, wr, v1, c1_, s1_, cm1, sm1, v5, cm5, sm5, v6, x = data
        cm6, sm6 = cos(-v6), sin(-v6)
        x = add(r6, rotcs(w6, cm6, sm6, sub(x, r6)))
        q4 = add(r1, rotcs(w1, cm1, sm1, sub(m._pt(P, x), r1)))
        rad = m._perp(wp, sub(q4, r2))
        v3a, v3b, _ = pk3(w3, sub(r4, r3), sub(r2, r3), m._dot(rad, rad), False)
        yq = rotcs(w1, cm1, sm1, m._mv(P, rotcs(w6, cm6, sm6, rotcs(w5, cm5, sm5, x4))))
        out = []
        for el in range(2):
            v3 = v3a if el == 0 else v3b
            node = _child(bound, qs, ((v3, c2),))
            if node is not None:
                c3_, s3_ = cos(v3), sin(v3)
                Y = add(r3, rotcs(w3, c3_, s3_, sub(r4, r3)))
                k = sh * 4 + wr * 2 + el
                out.append((node[0], k, last, (k, v1, v5, v6, v3, (c1_, s1_, cm5, sm5, cm6, sm6, c3_, s3_),
                                               cos(-v3), sin(-v3), Y, q4, yq), node[1]))
        return out

    def wrist(data, bound, qs):      # node (shoulder sh): its two wrist roots
        sh, v1 = data
        c1_, s1_, cm1, sm1 = cos(v1), sin(v1), cos(-v1), sin(-v1)
        R1wp = rotcs(w1, c1_, s1_, wp)
        v5a, v5b, _ = m._pk4(w5, w6, wp, m._dot(R1wp, g6), d[4])
        X = mtv(P, R1wp)
        out = []
        for wr in range(2):
            v5 = v5a if wr == 0 else v5b
            cm5, sm5 = cos(-v5), sin(-v5)
            v6, f6 = pk1(w6, X, rotcs(w5, cm5, sm5, wp), d[5], m.TINY_Q6)
            x = add(r5, rotcs(w5, cm5, sm5, sub(r4, r5)))
            if f6:
                e1r2 = add(r1, rotcs(w1, c1_, s1_, sub(r2, r1)))
                line = mtv(P, sub(e1r2, pP))
                v6 = -pk3(w6, sub(x, r6), sub(line, r6), G[100], True)[0]
            node = _child(bound, qs, ((v5, c4), (v6, c5)))
            if node is not None:
                out.append((node[0], sh * 4 + wr * 2, elbow, (sh, wr, v1, c1_, s1_, cm1, sm1, v5, cm5, sm5, v6, x),
                            node[1]))
        return out

    def shoulder(data, bound, qs):   # the root: the two roots of q1
        out = []
        for sh in range(2):
            v1 = -(th_a if sh == 0 else th_b)
            node = _child(bound, qs, ((v1, c0),))
            if node is not None:
                out.append((node[0], sh * 4, wrist, (sh, v1), node[1]))
        return out

    return shoulder


def _target(Mi, T):
    """The kernels' `_target_m` on T as 16 floats (row-major): (P = T @ inv(M) as 12 floats, status)."""
    t00, t01, t02, t03, t10, t11, t12, t13, t20, t21, t22, t23, t30, t31, t32, t33 = T
    P = [t00 * Mi[0] + t01 * Mi[4] + t02 * Mi[8] + 0.0, t00 * Mi[1] + t01 * Mi[5] + t02 * Mi[9] + 0.0,
         t00 * Mi[2] + t01 * Mi[6] + t02 * Mi[10] + 0.0, t00 * Mi[3] + t01 * Mi[7] + t02 * Mi[11] + t03,
         t10 * Mi[0] + t11 * Mi[4] + t12 * Mi[8] + 0.0, t10 * Mi[1] + t11 * Mi[5] + t12 * Mi[9] + 0.0,
         t10 * Mi[2] + t11 * Mi[6] + t12 * Mi[10] + 0.0, t10 * Mi[3] + t11 * Mi[7] + t12 * Mi[11] + t13,
         t20 * Mi[0] + t21 * Mi[4] + t22 * Mi[8] + 0.0, t20 * Mi[1] + t21 * Mi[5] + t22 * Mi[9] + 0.0,
         t20 * Mi[2] + t21 * Mi[6] + t22 * Mi[10] + 0.0, t20 * Mi[3] + t21 * Mi[7] + t22 * Mi[11] + t23]
    if not all(map(math.isfinite, T)) or not (t30 == 0.0 and t31 == 0.0 and t32 == 0.0 and t33 == 1.0):
        return P, 1
    # rows orthonormal to 1e-6 (the six distinct products of the kernel's nine: a.b == b.a exactly)
    if not (abs(t00 * t00 + t01 * t01 + t02 * t02 - 1.0) <= 1e-6
            and abs(t10 * t10 + t11 * t11 + t12 * t12 - 1.0) <= 1e-6
            and abs(t20 * t20 + t21 * t21 + t22 * t22 - 1.0) <= 1e-6
            and abs(t00 * t10 + t01 * t11 + t02 * t12) <= 1e-6 and abs(t00 * t20 + t01 * t21 + t02 * t22) <= 1e-6
            and abs(t10 * t20 + t11 * t21 + t12 * t22) <= 1e-6):
        return P, 1
    det = t00 * (t11 * t22 - t12 * t21) - t01 * (t10 * t22 - t12 * t20) + t02 * (t10 * t21 - t11 * t20)
    return P, (1 if det < 0 else 0)


def _fk_error(compose, joints, C, S, V, T):
    """The kernels' FK re-check (`_finish`, `_finish_n`) written out: (position error, rotation angle) of the
    product of exponentials of `joints` ((w, r, prismatic) per joint, then the tool's 12 numbers) at the joint
    cosines C, sines S and values V (prismatic joints) against T (16 floats)."""
    A = None
    for (w, r, prism), c, s, v in zip(joints[0], C, S, V):
        x, y, z = w
        if prism:
            b00, b01, b02, b03, b10, b11, b12, b13, b20, b21, b22, b23 = \
                1.0, 0.0, 0.0, x * v, 0.0, 1.0, 0.0, y * v, 0.0, 0.0, 1.0, z * v
        else:
            t = 1.0 - c
            b00, b01, b02 = t * x * x + c, t * x * y - s * z, t * x * z + s * y
            b10, b11, b12 = t * x * y + s * z, t * y * y + c, t * y * z - s * x
            b20, b21, b22 = t * x * z - s * y, t * y * z + s * x, t * z * z + c
            b03 = r[0] - (b00 * r[0] + b01 * r[1] + b02 * r[2])
            b13 = r[1] - (b10 * r[0] + b11 * r[1] + b12 * r[2])
            b23 = r[2] - (b20 * r[0] + b21 * r[1] + b22 * r[2])
        if A is None:
            A = (b00, b01, b02, b03, b10, b11, b12, b13, b20, b21, b22, b23)
        else:                        # `_compose` written out (the same products in the same order)
            a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = A
            A = (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
                 a00 * b02 + a01 * b12 + a02 * b22, a00 * b03 + a01 * b13 + a02 * b23 + a03,
                 a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
                 a10 * b02 + a11 * b12 + a12 * b22, a10 * b03 + a11 * b13 + a12 * b23 + a13,
                 a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
                 a20 * b02 + a21 * b12 + a22 * b22, a20 * b03 + a21 * b13 + a22 * b23 + a23)
    A = compose(A, joints[1])
    pos = math.sqrt((A[3] - T[3]) ** 2 + (A[7] - T[7]) ** 2 + (A[11] - T[11]) ** 2)
    tr = A[0] * T[0] + A[4] * T[4] + A[8] * T[8]
    tr += A[1] * T[1] + A[5] * T[5] + A[9] * T[9]
    tr += A[2] * T[2] + A[6] * T[6] + A[10] * T[10]
    e01, e10 = A[0] * T[1] + A[4] * T[5] + A[8] * T[9], A[1] * T[0] + A[5] * T[4] + A[9] * T[8]
    e02, e20 = A[0] * T[2] + A[4] * T[6] + A[8] * T[10], A[2] * T[0] + A[6] * T[4] + A[10] * T[8]
    e12, e21 = A[1] * T[2] + A[5] * T[6] + A[9] * T[10], A[2] * T[1] + A[6] * T[5] + A[10] * T[9]
    vx, vy, vz = e21 - e12, e02 - e20, e10 - e01
    return pos, math.atan2(0.5 * math.sqrt(vx * vx + vy * vy + vz * vz), 0.5 * (tr - 1.0))

