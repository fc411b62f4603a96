"""Distance tables for link pairs one or two joints apart (the sphere model is too coarse for them).

Two links whose frames are one or two joint motions apart (the Panda's wrist: ``panda_link5`` and
``panda_link7``, 2.2 cm apart whatever the joints do) move relative to each other through those
joint values only. The exact (coal) distance is tabulated on a grid over their limits, and a query
uses the nearest node minus a Lipschitz bound on how far any point of the second link can move
between the node and the query:

    d(v) >= d(node) - L1 |v1 - node1| - L2 |v2 - node2|

with L2 the largest distance of the second link's geometry from the second joint's frame origin
(its spheres bound it: they cover the geometry) and L1 <= L2 + the offset between the two joint
frames (1 for a prismatic joint: its motion is a unit translation). So "free" from a table is
still conservative: a collision would have made the bound <= 0.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from . import _fit

__all__ = ["pair_tables"]

TABLE_VERSION = "kinchain-pair-tables-2"
MARGIN = 0.05     # the bound's largest loss at the middle of a cell, as a fraction of the second link's size
MAX_NODES = 64    # per joint (a coal mesh-mesh distance costs ~0.5 ms: 4096 nodes ~2 s)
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
    """Per checked pair: do its spheres touch in more than OFTEN of 2,000 random configurations?"""
    from . import _kernels

    model = scene._kernel_model(tables=False)
    k = _kernels.load() or _kernels
    counts = np.zeros(model[9].shape[0] + model[7].shape[0] * model[8].shape[0], dtype=np.int64)
    Q = scene.robot.random_q(2000, rng=np.random.default_rng(0))
    Q = np.ascontiguousarray(np.nan_to_num(Q), dtype=float)
    k.hits_batch(model, Q, counts)
    return counts[:len(pairs)] > OFTEN * len(Q)


def _table(scene, a, b, fa, fb, joints, lim, S_b):
    """(record, values) for the pair (a on frame fa, b on frame fb); None when coal is missing."""
    try:
        import coal  # noqa: F401
    except ImportError:
        return None
    chain = scene.robot.chain
    m = chain.n_motions
    last = joints[-1]
    post_last = chain.post[last] @ chain.tool if last == m - 1 else chain.post[last]
    # b's spheres in the frame right after the last motion (before its post): c' = post_last @ c
    C = S_b[:, :3] @ post_last[:3, :3].T + post_last[:3, 3]
    Lb = float((np.linalg.norm(C, axis=1) + S_b[:, 3]).max())
    L = []
    if len(joints) == 2:
        j1 = joints[0]
        between = chain.post[j1] @ chain.pre[joints[1]]
        L.append(1.0 if chain.prismatic[j1] else Lb + float(np.linalg.norm(between[:3, 3])))
    L.append(1.0 if chain.prismatic[last] else Lb)
    size = float(S_b[:, 3].max() + np.ptp(S_b[:, :3], axis=0).max() / 2)
    eps = MARGIN * size
    n = [int(min(MAX_NODES, max(2, np.ceil((hi - lo) * Lj / eps) + 1))) for (lo, hi), Lj in zip(lim, L)]
    key = hashlib.sha256(repr((TABLE_VERSION, MARGIN, MAX_NODES, n, lim.tolist(), L,
                               [np.round(x, 12).tolist() for x in (chain.pre[joints], chain.post[joints],
                                                                  chain.axis[joints], chain.qoffset[joints])],
                               [_fit._link_key(scene._cols[k]) for k in (a, b)])).encode()).hexdigest()[:32]
    path = os.path.join(_fit.cache_dir(), "table-" + key + ".npy")
    grids = [np.linspace(lo, hi, k) for (lo, hi), k in zip(lim, n)]
    values = None
    if os.path.isfile(path):
        try:
            values = np.load(path)
        except (OSError, ValueError):
            values = None
    if values is None or values.size != int(np.prod(n)):
        loss = sum(Lj * _step(g) / 2 for Lj, g in zip(L, grids))
        values = _compute(scene, a, b, fa, joints, grids, loss + 2.0 * scene.padding)
        try:
            os.makedirs(_fit.cache_dir(), exist_ok=True)
            tmp = path + f".{os.getpid()}.tmp.npy"
            np.save(tmp, values)
            os.replace(tmp, path)
        except OSError:
            pass
    head = np.zeros(12)
    if len(joints) == 2:
        head[:6] = joints[0], joints[1], grids[0][0], _step(grids[0]), n[0], L[0]
        head[6:11] = grids[1][0], _step(grids[1]), n[1], L[1], 0.0
    else:
        head[:6] = joints[0], joints[0], 0.0, 1.0, 1, 0.0
        head[6:11] = grids[0][0], _step(grids[0]), n[0], L[0], 0.0
    return head, values.reshape(-1)


def _step(g):
    return float(g[1] - g[0]) if len(g) > 1 else 1.0


def _compute(scene, a, b, fa, joints, grids, enough):
    """Lower bounds of the distance between links a and b on the grid (other joints at 0: they do not matter).

    A node where the two sphere covers are more than `enough` apart stores that distance (a lower
    bound, and already enough for every query near it to count as free); the others the exact coal
    distance.
    """
    ex = scene._exact()
    robot = scene.robot
    mesh = np.meshgrid(*grids, indexing="ij")
    Q = np.zeros((mesh[0].size, robot.n))
    for j, g in zip(joints, mesh):
        Q[:, j] = g.reshape(-1)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    rest = np.where(np.isfinite(lo) & np.isfinite(hi), np.clip(0.0, lo, hi), 0.0)
    for j in range(robot.n):
        if j not in joints:
            Q[:, j] = rest[j]
    F = np.asarray(robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)
    sph = scene._link_spheres()
    Wa, Wb = (np.einsum("nij,sj->nsi", F[:, scene._frame[k], :3, :3], sph[k][:, :3]) + F[:, scene._frame[k], None,
                                                                                           :3, 3] for k in (a, b))
    gap = np.sqrt(((Wa[:, :, None] - Wb[:, None]) ** 2).sum(-1)) - sph[a][None, :, None, 3] - sph[b][None, None, :, 3]
    out = gap.min((1, 2))
    for i in np.flatnonzero(out <= enough):
        out[i] = ex.table_distance(F[i], a, b)
    return out.reshape([len(g) for g in grids])
