"""`allowed_collisions`: MoveIt Setup Assistant's disabled pairs, computed by sampling (batched).

Reasons, decided in this order: "Adjacent" (joined by one joint, or through links without geometry),
"Default" (colliding at `default_q`, exact geometry), "Always" (colliding in more than 95 % of the
samples, exact geometry on a subsample of the pairs the spheres flag that often), "Never" (no
collision in any sample). "Never" is decided on the fitted sphere model, which covers the geometry:
spheres that never touch mean the exact geometry never touched in those samples either, so the
usual bound holds: a pair colliding with probability p survives N samples with probability
(1 - p)^N, and p > 3/N would have shown up with 95 % confidence.
"""

from __future__ import annotations

import numpy as np

from .srdf import AllowedCollisions

__all__ = ["allowed_collisions"]

ALWAYS = 0.95
_CHUNK = 1 << 16


def _sample(robot, count, rng):
    lo, hi = robot.qlim[:, 0].copy(), robot.qlim[:, 1].copy()
    lo[~np.isfinite(lo)], hi[~np.isfinite(hi)] = -np.pi, np.pi
    return np.ascontiguousarray(lo + rng.random((count, robot.n)) * (hi - lo))


def allowed_collisions(robot, *, samples: int = 100_000, seed: int = 0, default_q=None) -> AllowedCollisions:
    """Disabled link pairs with MoveIt Setup Assistant's reasons, from `samples` random configurations.

    Parameters
    ----------
    robot : SerialRobot
        With collision geometry (``robot.collisions``).
    samples : int
        Random configurations (uniform within the joint limits; unlimited joints in [-pi, pi]).
        MoveIt's default is 10,000; 10^6 take a few seconds here.
    seed : int
    default_q : array_like (n,), optional
        The "Default" configuration (default: the middle of the limits). A colliding default
        disables real pairs (moveit2 #2772): choose one where the robot is free.

    Returns
    -------
    AllowedCollisions
        ``.samples`` = `samples`; ``.never_bound`` = 3 / samples.

    Examples
    --------
    >>> import kinchain
    >>> from kinchain.robot.collision_geometry import Collision
    >>> cols = [Collision(link=f"l{i}", frame=i, T_frame_collision=kinchain.se3.transl([0.5, 0, 0]) if i else
    ...                   np.eye(4), origin=np.eye(4), geometry="sphere", size=(0.1,), mesh=None, mesh_found=False,
    ...                   parent=f"l{i - 1}" if i else None) for i in range(3)]
    >>> arm = kinchain.SerialRobot.from_chain(kinchain.models.planar(2).chain, collisions=cols)
    >>> dict(allowed_collisions(arm, samples=1000).pairs)
    {('l0', 'l1'): 'Adjacent', ('l0', 'l2'): 'Never', ('l1', 'l2'): 'Adjacent'}
    """
    from . import _kernels
    from .scene import Scene

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"`samples` must be a positive int; got {samples!r}.")
    scene = Scene(robot)
    pairs: dict = {p: "Adjacent" for p in scene.adjacent_pairs}
    if default_q is None:
        lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
        finite = np.isfinite(lo) & np.isfinite(hi)
        default_q = np.where(finite, (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0)) / 2, 0.0)
    for a, b in scene.colliding_pairs(default_q):
        if b in scene.links:
            pairs[(a, b)] = "Default"
    checked = [p for p in scene.self_pairs if tuple(sorted(p)) not in pairs]
    work = Scene(robot, allowed=AllowedCollisions({p: "x" for p in pairs}))
    assert list(work.self_pairs) == checked
    model = work._kernel_model()
    P = model[9].shape[0]
    counts = np.zeros(P, dtype=np.int64)
    rng = np.random.default_rng(seed)
    k = _kernels.load() or _kernels
    from ..robot._jit import run_split, threads

    done = 0
    while done < samples:
        Q = _sample(robot, min(_CHUNK * threads(), samples - done), rng)
        parts = []

        def block(a, b, Q=Q):
            c = np.zeros(P, dtype=np.int64)
            k.hits_batch(model, Q[a:b], c)
            return c

        parts = run_split(block, len(Q), 4096)
        counts += np.sum(parts, axis=0)
        done += len(Q)
    often = [checked[i] for i in np.flatnonzero(counts > ALWAYS * samples)]
    if often:                                   # the spheres over-approximate: confirm on the geometry
        sub = _sample(robot, min(samples, 1000), rng)
        ex = work._exact()
        F = np.asarray(robot.fk_all(sub)).reshape(len(sub), -1, 4, 4)
        for a, b in often:
            hit = sum(ex.pair_collides(F[i], a, b, {}) for i in range(len(sub)))
            if hit > ALWAYS * len(sub):
                pairs[(a, b)] = "Always"
    for i in np.flatnonzero(counts == 0):
        pairs[checked[i]] = "Never"
    return AllowedCollisions(pairs, samples=int(samples), robot=robot.name)
