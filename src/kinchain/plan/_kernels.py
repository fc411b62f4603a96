"""Numba kernels of the planner: RRT-Connect and path shortcutting over a validity checker.

Plain Python at import (nothing here imports numba); `plan/_loader.py` compiles them.
The checker is a pair of Numba functions ``cf(model, q) -> bool`` (the configuration is
free) and ``mf(model, q0, q1, step) -> bool`` (the straight joint-space segment is free,
states at most ``step`` apart), ``model`` one tuple of arrays (interface of
``collision/_kernels.py``). The search kernels (``rrt``, ``reduce``, ``shortcut``) call the
checks by the global names ``state_free(model, ws, q)``, ``edge_free(model, ws, q0, q1, step)``,
``segment_free(...)`` with ``ws = scratch(model)`` made once per kernel call (the collision
kernels' buffers: no allocation per checked state, and the pair that collided last is tried
first across states): the loader binds
them to the collision kernels before compiling (disk-cached under a key that includes the
collision kernels' source), and compiles copies of the same code with other checks in
those names for the tests (joint-space boxes; never disk-cached). Passing the checks as
function arguments instead would make every caller uncacheable in Numba.

Trees live in caller-owned arrays so a run resumes: ``nodes (2, cap, n)``, ``parent
(2, cap)`` (-1 for a root), ``count (2,)``; tree 0 grows from the start, tree 1 from
every goal. ``info (4,) int64``: [side to extend next, iterations so far, node of tree 0,
node of tree 1 where they connected]. Random numbers: L'Ecuyer's combined multiplicative
generator on two int64 states (exact in Numba and in plain Python alike).
"""

from __future__ import annotations

import numpy as np

config_free = None  # bound by the loader to collision/_kernels.py's config_free_ws
motion_free = None  # ... and motion_free_ws
scratch = None  # ... and scratch
interior = None  # ... and interior_free_ws
onward = None  # ... and onward_free_ws
# the checks the search calls, by global name: the loader binds them to config_free_ws, interior_free (below)
# and full_free (motion_free_ws); `_loader.generic` compiles copies of the search with other functions
# in their place
state_free = edge_free = segment_free = None

RUNNING, CONNECTED, FULL = 0, 1, 2


def rand01(rng):
    """Uniform in (0, 1) from the two-state generator `rng` (int64 (2,)), advanced in place."""
    s1 = (40014 * rng[0]) % 2147483563
    s2 = (40692 * rng[1]) % 2147483399
    rng[0] = s1
    rng[1] = s2
    z = (s1 - s2) % 2147483562
    return (z + 1) / 2147483563.0


def nearest_soa(X, k, q, D):
    """Index of the column among ``X[:, :k]`` (n, cap: one row per joint) closest to `q`; `D` (>= k) scratch.

    Squared Euclidean, first minimum. On the transposed layout the loops over nodes run over
    contiguous memory without a branch and vectorise: on 1,000 Panda nodes ~40x faster than
    the row-wise scan with an early exit per node that it replaced.
    """
    n = q.shape[0]
    for i in range(k):
        D[i] = 0.0
    for j in range(n):
        qj = q[j]
        for i in range(k):
            e = X[j, i] - qj
            D[i] += e * e
    best = 0
    bd = np.inf
    for i in range(k):
        if D[i] < bd:
            bd = D[i]
            best = i
    return best


def steer(a, b, reach, out):
    """`out` = the point at most `reach` from `a` towards `b`; True when that is `b` itself."""
    n = a.shape[0]
    d = 0.0
    for j in range(n):
        d += (b[j] - a[j]) ** 2
    d = np.sqrt(d)
    if d <= reach:
        for j in range(n):
            out[j] = b[j]
        return True
    f = reach / d
    for j in range(n):
        out[j] = a[j] + f * (b[j] - a[j])
    return False


def extract(nodes, parent, info, out):
    """The path through the connected trees into `out` (start first, the meeting state once); its row count."""
    n = nodes.shape[2]
    k = 0
    i = info[2]
    while i >= 0:             # tree 0: meeting state back to the start
        for j in range(n):
            out[k, j] = nodes[0, i, j]
        k += 1
        i = parent[0, i]
    for r in range(k // 2):   # reversed: start first
        for j in range(n):
            t = out[r, j]
            out[r, j] = out[k - 1 - r, j]
            out[k - 1 - r, j] = t
    i = parent[1, info[3]]    # tree 1 after the meeting state, to its root (a goal)
    while i >= 0:
        for j in range(n):
            out[k, j] = nodes[1, i, j]
        k += 1
        i = parent[1, i]
    return k


def rrt(model, nodes, cols, parent, count, lo, hi, rng, reach, step, budget, info):
    """Run RRT-Connect for at most `budget` more iterations; RUNNING, CONNECTED or FULL.

    ``cols (2, n, cap)`` holds the same nodes transposed (kept in step here) for `nearest_soa`.

    One iteration: sample uniformly in [lo, hi], extend the tree on ``info[0]`` by at most
    `reach` (rejected unless the new state and the edge are free), then grow the other tree
    towards the new state in steps of `reach` until it gets there (CONNECTED, the two node
    indices in ``info[2:4]``) or is blocked; then the trees swap roles.
    """
    n = lo.shape[0]
    cap = nodes.shape[1]
    qr = np.empty(n)
    qn = np.empty(n)
    D = np.empty(cap)
    ws = scratch(model)
    for _ in range(budget):
        if count[0] >= cap - 1 or count[1] >= cap - 1:
            return FULL
        a = info[0]
        b = 1 - a
        info[1] += 1
        info[0] = b
        for j in range(n):
            qr[j] = lo[j] + (hi[j] - lo[j]) * rand01(rng)
        ia = nearest_soa(cols[a], count[a], qr, D)
        steer(nodes[a, ia], qr, reach, qn)
        if not state_free(model, ws, qn) or not edge_free(model, ws, nodes[a, ia], qn, step):
            continue
        na = count[a]
        for j in range(n):
            nodes[a, na, j] = qn[j]
            cols[a, j, na] = qn[j]
        parent[a, na] = ia
        count[a] = na + 1
        ib = nearest_soa(cols[b], count[b], qn, D)
        while count[b] < cap - 1:
            reached = steer(nodes[b, ib], qn, reach, qr)
            if not reached and not state_free(model, ws, qr):
                break
            if not edge_free(model, ws, nodes[b, ib], qr, step):
                break
            nb = count[b]
            for j in range(n):
                nodes[b, nb, j] = qr[j]
                cols[b, j, nb] = qr[j]
            parent[b, nb] = ib
            count[b] = nb + 1
            ib = nb
            if reached:
                info[2 + a] = na
                info[2 + b] = nb
                return CONNECTED
    return RUNNING


def reduce(model, ws, path, m, step):
    """Drop waypoints greedily in place: from each kept one, jump to the farthest reachable; new m.

    Compaction by original indices: row ``k`` is only written after every row ``< j`` was read.
    """
    n = path.shape[1]
    k = 1
    i = 0
    while i < m - 1:
        j = m - 1
        while j > i + 1 and not segment_free(model, ws, path[i], path[j], step):
            j -= 1
        for c in range(n):
            path[k, c] = path[j, c]
        k += 1
        i = j
    return k


def shortcut(model, path, m, step, rng, tries, patience):
    """Shortcut `path` (rows ``[:m]``, capacity >= m + 2 * tries) in place; the new row count.

    Greedy vertex reduction first, then up to `tries` random shortcuts (two points on
    different segments joined straight when that segment is free; stops after `patience`
    failures in a row), then the reduction again. Every segment of the result is one that
    `mf` accepted or a piece of one.
    """
    n = path.shape[1]
    ws = scratch(model)
    m = reduce(model, ws, path, m, step)
    a = np.empty(n)
    b = np.empty(n)
    fails = 0
    for _ in range(tries):
        if m < 3 or fails >= patience:
            break
        # positions along the polygon by segment index + fraction
        u = rand01(rng) * (m - 1)
        v = rand01(rng) * (m - 1)
        if u > v:
            u, v = v, u
        i = int(u)
        jv = int(v)
        if jv >= m - 1:
            jv = m - 2
        if i >= m - 1:
            i = m - 2
        if jv - i < 1:
            fails += 1
            continue
        fu = u - i
        fv = v - jv
        for c in range(n):
            a[c] = path[i, c] + fu * (path[i + 1, c] - path[i, c])
            b[c] = path[jv, c] + fv * (path[jv + 1, c] - path[jv, c])
        if not segment_free(model, ws, a, b, step):
            fails += 1
            continue
        # new polygon: 0..i, a, b, jv+1..m-1  (rows i+1..jv are replaced by a, b)
        old = jv - i
        keep_tail = m - (jv + 1)
        shift = 2 - old
        if shift > 0:
            for r in range(keep_tail - 1, -1, -1):
                for c in range(n):
                    path[jv + 1 + shift + r, c] = path[jv + 1 + r, c]
        elif shift < 0:
            for r in range(keep_tail):
                for c in range(n):
                    path[jv + 1 + shift + r, c] = path[jv + 1 + r, c]
        for c in range(n):
            path[i + 1, c] = a[c]
            path[i + 2, c] = b[c]
        m += shift
        fails = 0
    return reduce(model, ws, path, m, step)


def interior_free(model, ws, q0, q1, step):
    """The states strictly between q0 and q1 (both known free) at most `step` apart: the collision kernels'
    certified edge check without its two ends (``interior_free_ws``).

    The collision kernels' ``motion_free`` re-checks both ends; the planner's edges always start
    at a tree node and end at a state it has just checked, so this saves two scans per edge.
    """
    return interior(model, ws, q0, q1, step)


def full_free(model, ws, q0, q1, step):
    """The collision kernels' certified `motion_free` at `step` (both ends too): the shortcutting's candidate
    segments and the direct segment. (A coarse pass first paid off while every state was scanned; the
    certified check rejects a blocked segment in a few scans anyway.)"""
    return motion_free(model, ws, q0, q1, step)


def edges_free(model, path, m, step):
    """True when every segment of ``path[:m]`` passes the collision kernels' motion check (`full_free`)."""
    ws = scratch(model)
    for i in range(m - 1):
        if not full_free(model, ws, path[i], path[i + 1], step):
            return False
    return True


def interiors_free(model, path, m, step):
    """Index of the first segment of ``path[:m]`` whose interior collides (vertices known free), or -1."""
    ws = scratch(model)
    for i in range(m - 1):
        if not interior_free(model, ws, path[i], path[i + 1], step):
            return i
    return -1


def state_ok(model, q):
    """The collision kernels' `config_free` with a CPython entry (OMPL's per-state checker)."""
    return config_free(model, scratch(model), q)


def segment_ok(model, q0, q1, step):
    """The collision kernels' `motion_free` with a CPython entry (pieces of edges near OMPL's endpoints)."""
    return motion_free(model, scratch(model), q0, q1, step)


def onward_ok(model, q0, q1, step):
    """The collision kernels' `onward_free_ws` (q0 known free) with a CPython entry: OMPL's batched motion
    validator, which checks what OMPL's ``DiscreteMotionValidator`` does (s2 and the states between)."""
    return onward(model, scratch(model), q0, q1, step)


HELPERS = ("rand01", "nearest_soa", "steer")  # internal: no CPython entry
PLAIN = ("extract",)
SEARCH = ("reduce", "rrt", "shortcut")  # call the checks through state_free / edge_free / segment_free
BOUND = ("interior_free", "full_free", "edges_free", "interiors_free", "state_ok", "segment_ok", "onward_ok")  # the
# collision kernels
