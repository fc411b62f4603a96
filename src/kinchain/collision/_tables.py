"""Distance tables for link pairs one or two joints apart (the sphere model is too coarse for them).

Two links whose frames are one or two joint motions apart (the Panda's wrist: ``panda_link5`` and
``panda_link7``, 2.2 cm apart whatever the joints do) move relative to each other through those
joint values only. The exact (coal) distance is tabulated on a grid over their limits, and a query
uses the nearest node minus a Lipschitz bound on how far any point of the second link can move
between the node and the query:

    d(v) >= d(node) - L1 |v1 - node1| - L2 |v2 - node2|

with L2 the largest distance of the second link's geometry from the second joint's axis (its
covering spheres bound it) and L1 the largest distance from the first joint's axis over every value of
the second joint (1 for a prismatic joint: its motion is a unit translation); see `lipschitz`. The
stored value of a node is its exact distance or a lower bound of it (`_compute`: coal is only called
where the links come close, coarse to fine), so "free" from a table is still conservative: a
collision would have made the bound <= 0.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from . import _fit

__all__ = ["pair_tables"]

TABLE_VERSION = "kinchain-pair-tables-3"
MARGIN = 0.0125   # the bound's largest loss at the middle of a cell, as a fraction of the second link's size
MAX_NODES = 257   # per joint (coarse to fine: coal only where the links come close; a call costs ~0.15 ms)
COARSE = 16       # the first lattice's cells per joint
SOLID = 4         # cells this many nodes wide whose corners all touch are taken as touching (stored 0)
OFTEN = 0.05      # only pairs whose spheres touch in more than this fraction of random configurations


def pair_tables(scene):
    """(records (T, 12) float, flat table values, ptab (P,) int64 per checked pair: record or -1).

    A record: motion indices j1, j2, then per joint (lowest node, step, nodes, Lipschitz constant),
    the distance a hit needs (2 x padding) and the offset of its values in the flat array; a pair one
    joint apart has j1 == j2 and one node in the first dimension.
    """
    robot = scene.robot
    chain = robot.chain
    pairs = scene.self_pairs
    ptab = np.full(len(pairs), -1, dtype=np.int64)
    records, flat = [], []
    if chain.coupling is not None:
        return np.zeros((0, 12)), np.zeros(0), ptab
    sph = scene._link_spheres()
    often = _often(scene, pairs)
    for p, (a, b) in enumerate(pairs):
        if not often[p]:
            continue
        fa, fb = scene._frame[a], scene._frame[b]
        if fa > fb:
            a, b, fa, fb = b, a, fb, fa
        gap = fb - fa
        if gap not in (1, 2):
            continue
        joints = list(range(fa, fb))           # motion indices between the two frames
        lim = robot.qlim[joints]
        if not np.all(np.isfinite(lim)):
            continue
        rec = _table(scene, a, b, fa, fb, joints, lim, sph[b])
        if rec is None:
            continue
        head, values = rec
        head[10] = 2.0 * scene.padding
        head[11] = float(sum(len(v) for v in flat))
        ptab[p] = len(records)
        records.append(head)
        flat.append(values)
    if not records:
        return np.zeros((0, 12)), np.zeros(0), ptab
    return np.array(records), np.concatenate(flat), ptab


def _often(scene, pairs):
    """Per checked pair: do its spheres touch in more than OFTEN of 2,000 random configurations?

    Cached on disk (keyed by the spheres, the pairs, the chain and the padding): a cached scene build
    then needs neither the compiled kernels nor coal.
    """
    from . import _kernels

    chain = scene.robot.chain
    h = hashlib.sha256(repr((TABLE_VERSION, OFTEN, list(pairs), scene.padding, scene.robot.qlim.tolist(),
                             [np.round(x, 12).tolist() for x in (chain.base, chain.tool, chain.pre, chain.post,
                                                                chain.axis, chain.qoffset)] + [list(chain.prismatic)],
                             sorted(scene._frame.items()))).encode())
    for k, S in sorted(scene._link_spheres().items()):
        h.update(k.encode() + np.ascontiguousarray(S, dtype=float).tobytes())
    path = os.path.join(_fit.cache_dir(), "often-" + h.hexdigest()[:32] + ".npy")
    if os.path.isfile(path):
        try:
            got = np.load(path)
            if got.shape == (len(pairs),):
                return got
        except (OSError, ValueError):
            pass
    often = _often_now(scene, pairs, _kernels)
    _save(path, often)
    return often


def _save(path, values):
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = path + f".{os.getpid()}.tmp.npy"
        np.save(tmp, values)
        os.replace(tmp, path)
    except OSError:
        pass


def _often_now(scene, pairs, _kernels):
    model = scene._kernel_model(tables=False)
    k = _kernels.load() or _kernels
    counts = np.zeros(model[9].shape[0] + model[7].shape[0] * model[8].shape[0], dtype=np.int64)
    Q = scene.robot.random_q(2000, rng=np.random.default_rng(0))
    Q = np.ascontiguousarray(np.nan_to_num(Q), dtype=float)
    k.hits_batch(model, Q, counts)
    return counts[:len(pairs)] > OFTEN * len(Q)


def _table(scene, a, b, fa, fb, joints, lim, S_b):
    """(record, values) for the pair (a on frame fa, b on frame fb); None when coal is missing (and the
    table is not cached)."""
    chain = scene.robot.chain
    L = lipschitz(chain, joints, lim, S_b)
    size = float(S_b[:, 3].max() + np.ptp(S_b[:, :3], axis=0).max() / 2)
    eps = MARGIN * size
    n = [_nodes((hi - lo) * Lj / eps) for (lo, hi), Lj in zip(lim, L)]
    key = hashlib.sha256(repr((TABLE_VERSION, MARGIN, MAX_NODES, COARSE, SOLID, n, lim.tolist(), L, scene.padding,
                               [np.round(x, 12).tolist() for x in (chain.pre[joints], chain.post[joints],
                                                                  chain.axis[joints], chain.qoffset[joints])],
                               [_fit._link_key(scene._cols[k]) for k in (a, b)],
                               # the spheres bound L and give cheap lower bounds: tables built on other spheres
                               [hashlib.sha256(np.ascontiguousarray(scene._link_spheres()[k], dtype=float).tobytes())
                                .hexdigest() for k in (a, b)])).encode()).hexdigest()[:32]
    path = os.path.join(_fit.cache_dir(), "table-" + key + ".npy")
    grids = [np.linspace(lo, hi, k) for (lo, hi), k in zip(lim, n)]
    values = None
    if os.path.isfile(path):
        try:
            values = np.load(path)
        except (OSError, ValueError):
            values = None
    if values is None or values.size != int(np.prod(n)):
        try:
            import coal  # noqa: F401
        except ImportError:
            return None
        loss = sum(Lj * _step(g) / 2 for Lj, g in zip(L, grids))
        values = _compute(scene, a, b, joints, grids, L, loss + 2.0 * scene.padding)
        _save(path, values)
    head = np.zeros(12)
    if len(joints) == 2:
        head[:6] = joints[0], joints[1], grids[0][0], _step(grids[0]), n[0], L[0]
        head[6:11] = grids[1][0], _step(grids[1]), n[1], L[1], 0.0
    else:
        head[:6] = joints[0], joints[0], 0.0, 1.0, 1, 0.0
        head[6:11] = grids[0][0], _step(grids[0]), n[0], L[0], 0.0
    return head, values.reshape(-1)


def _nodes(x):
    """Nodes for a joint needing about x cells: COARSE * 2^k + 1 (the refinement's lattices nest), at most MAX_NODES."""
    k = COARSE
    while k + 1 < min(MAX_NODES, max(2.0, np.ceil(x) + 1)):
        k *= 2
    return int(min(k, MAX_NODES - 1)) + 1


def _axis_reach(P, r, axis):
    """Largest distance from the line through the origin along unit `axis` of the balls (P (k, 3), r (k,))."""
    return float((np.linalg.norm(np.cross(P, axis), axis=1) + r).max())


def lipschitz(chain, joints, lim, S_b):
    """Per joint of `joints` a bound on how fast (model unit per rad, or 1 per unit of a prismatic joint)
    any point of the balls S_b (link b's covering spheres, in b's frame) moves relative to link a when that
    joint moves: the largest distance of the balls from the joint's axis, over every value of the later joint
    (`lim`: the joints' limits, finite).

    For the first of two joints the later joint's rotation sweeps each centre along a circle; the circle is
    sampled every 2 pi / 720 and its radius times pi / 720 added (the distance to the axis changes at most
    that fast along the circle), so the bound holds between the samples too.
    """
    m = chain.n_motions
    last = joints[-1]
    post_last = chain.post[last] @ chain.tool if last == m - 1 else chain.post[last]
    C = S_b[:, :3] @ post_last[:3, :3].T + post_last[:3, 3]      # b's centres right after the last motion
    r = S_b[:, 3]
    L = [1.0 if chain.prismatic[last] else _axis_reach(C, r, chain.axis[last])]
    if len(joints) == 2:
        j1 = joints[0]
        if chain.prismatic[j1]:
            return [1.0, *L]
        between = chain.post[j1] @ chain.pre[last]
        if chain.prismatic[last]:   # the later joint slides the balls along its axis: a segment's distance
            lo, hi = lim[-1]          # to a line is convex along it, so largest at an end of the limits
            P = np.concatenate([C + t * np.asarray(chain.axis[last]) for t in (lo, hi)])
            P = P @ between[:3, :3].T + between[:3, 3]
            return [_axis_reach(P, np.tile(r, 2), chain.axis[j1]), *L]
        ax = np.asarray(chain.axis[last], dtype=float)
        ang = 2 * np.pi * np.arange(720) / 720
        c, s = np.cos(ang), np.sin(ang)
        # Rodrigues: R(t) p = c p + s (ax x p) + (1 - c) (ax . p) ax
        axp = np.cross(ax, C)
        dot = (C @ ax)[:, None, None] * ax
        Pt = c[None, :, None] * C[:, None] + s[None, :, None] * axp[:, None] + (1 - c)[None, :, None] * dot
        P = Pt.reshape(-1, 3) @ between[:3, :3].T + between[:3, 3]
        rho = np.linalg.norm(axp, axis=1)                               # each centre's circle radius
        slack = np.repeat(r + rho * np.pi / 720, 720)
        L.insert(0, _axis_reach(P, slack, chain.axis[j1]))
    return L


def _step(g):
    return float(g[1] - g[0]) if len(g) > 1 else 1.0


def _compute(scene, a, b, joints, grids, L, enough):
    """Lower bounds of the distance between links a and b on the grid (other joints at rest: they do not matter).

    Coarse to fine: exact coal distances on a lattice COARSE nodes wide, then on lattices twice as fine,
    each time only at the nodes still unresolved. A node is resolved when a lower bound of its distance
    exceeds `enough` (the grid's largest Lipschitz loss + 2 x padding: no query near it can be a hit),
    the bound being the best over the corners of its lattice cell of (their value - the Lipschitz
    bound over the offset), or the distance between the two links' sphere covers; it stores that bound
    (a lower bound, as the table needs). A node still unresolved at the finest lattice stores its exact
    distance. So every stored value is at most the node's exact distance.
    """
    ex = scene._exact()
    robot = scene.robot
    shape = [len(g) for g in grids]
    G = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, len(grids))
    idx = np.stack(np.meshgrid(*[np.arange(k) for k in shape], indexing="ij"), axis=-1).reshape(-1, len(grids))
    value = np.full(len(G), -np.inf)
    exact = np.zeros(len(G), dtype=bool)
    open_ = np.ones(len(G), dtype=bool)
    Lv = np.asarray(L, dtype=float)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    rest = np.where(np.isfinite(lo) & np.isfinite(hi), np.clip(0.0, lo, hi), 0.0)
    sph = scene._link_spheres()
    stride = max(1, (max(shape) - 1) // COARSE)
    while True:
        on = open_ & np.all((idx % stride == 0) | (idx == np.array(shape) - 1), axis=1)
        todo = np.flatnonzero(on & ~exact)
        if len(todo):
            Q = np.tile(rest, (len(todo), 1))
            Q[:, joints] = G[todo]
            F = np.asarray(robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)
            Wa, Wb = (np.einsum("nij,sj->nsi", F[:, scene._frame[k], :3, :3], sph[k][:, :3])
                      + F[:, scene._frame[k], None, :3, 3] for k in (a, b))
            gap = (np.sqrt(((Wa[:, :, None] - Wb[:, None]) ** 2).sum(-1)) - sph[a][None, :, None, 3]
                   - sph[b][None, None, :, 3]).min((1, 2))
            for i, t in enumerate(todo):
                if gap[i] > enough:
                    value[t] = gap[i]
                else:
                    value[t] = ex.table_distance(F[i], a, b)
                    exact[t] = True
        open_ &= ~(value > enough)
        if stride == 1 or not open_.any():
            break
        # bound the open nodes from the corners of their lattice cell (every corner has a valid value now)
        rows = np.flatnonzero(open_)
        best = value[rows].copy()
        base = (idx[rows] // stride) * stride
        inside = np.ones(len(rows), dtype=bool)
        for corner in np.ndindex(*([2] * len(grids))):
            ci = np.minimum(base + np.array(corner) * stride, np.array(shape) - 1)
            flat = np.ravel_multi_index(ci.T, shape)
            bound = value[flat] - (np.abs(G[rows] - G[flat]) * Lv).sum(1)
            best = np.maximum(best, bound)
            inside &= exact[flat] & (value[flat] <= 0.0)
        value[rows] = best
        if stride <= SOLID:           # inside a small cell whose corners all touch: store 0 (a lower bound)
            value[rows[inside]] = np.maximum(value[rows[inside]], 0.0)
            open_[rows[inside]] = False
        open_ &= ~(value > enough)
        stride //= 2
    return np.maximum(value, 0.0).reshape(shape)
