"""Collision-free IK on a scene: `plan.ik` and `plan.ik_all`.

Closed-form arms: every closed-form solution (7-joint arms: the free joint at q0's value
first, then swept over its range) is a candidate; candidates within the limits are ranked
by their largest joint difference to q0 (as ``robot.ik`` ranks them), screened with the
conservative sphere model (batched, compiled), and the nearest one that passes is
confirmed with the exact geometry; candidates only the spheres reject are tried exactly
next. Anything left (or a chain without a closed form) goes to ``robot.ik`` with random
restarts, answers that collide are rejected and retried from a new random start.
"""

from __future__ import annotations

import functools

import numpy as np

from ..ik import analytic as _analytic
from ..ik._families import default_free_joint, supported
from ..ik.analytic import IKSolutions

__all__ = ["ik", "ik_all", "SceneIKSolutions"]

SWEEP = 32  # values of a 7-joint arm's free joint tried after q0's own value (in levels, coarse to fine)
EXACT_TRIES = 8  # sphere-rejected candidates per target checked with the exact geometry


class SceneIKSolutions(IKSolutions):
    """`IKSolutions` with ``collision_free (..., k)``: valid and free in the scene (exact geometry).

    Examples
    --------
    >>> import kinchain
    >>> from kinchain import plan
    >>> issubclass(plan.SceneIKSolutions, kinchain.IKSolutions)
    True
    """

    __slots__ = ("_C",)
    _C: np.ndarray

    @property
    def collision_free(self) -> np.ndarray:
        return self._C.reshape(self._shape)


def _robot(scene):
    robot = getattr(scene, "robot", None)
    if robot is None or not hasattr(scene, "in_collision"):
        raise TypeError(f"`scene` must be a kinchain.collision.Scene; got {type(scene).__name__}.")
    return robot


def _exact_free(scene, q: np.ndarray) -> np.ndarray:
    """Exact check of the rows of `q` (…, n): True = free."""
    if q.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return ~np.asarray(scene.in_collision(q, exact=True), dtype=bool)


def ik_all(scene, T, free=None, free_joint=None) -> SceneIKSolutions:
    """Every closed-form IK solution of `T`, with which of them are free in `scene`.

    Parameters
    ----------
    scene : collision.Scene
        The robot and its obstacles.
    T : array_like, shape (..., 4, 4)
        Target tool poses in the base frame.
    free, free_joint :
        As ``robot.ik_all`` (7-joint arms: the fixed joint's value(s) and index).

    Returns
    -------
    SceneIKSolutions
        ``robot.ik_all``'s solutions plus ``collision_free (..., k)``: valid and free under
        the exact geometry (joint limits are ``within_limits``, separately).

    Examples
    --------
    >>> from kinchain import plan
    >>> from kinchain.plan import _demo
    >>> scene = _demo.scene()                          # a planar 3R arm with capsules, a post
    >>> sols = plan.ik_all(scene, scene.robot.fk([0.3, 0.5, -0.4]))
    >>> sols.collision_free.tolist(), bool((sols.collision_free <= sols.valid).all())
    ([True, True], True)
    """
    robot = _robot(scene)
    kw = {} if free is None and free_joint is None else {"free": free, "free_joint": free_joint}
    sols = robot.ik_all(T, **kw)
    valid = sols._B[..., 0]
    cf = np.zeros(valid.shape, dtype=bool)
    cf[valid] = _exact_free(scene, sols._Q[valid])
    out = SceneIKSolutions.__new__(SceneIKSolutions)
    for name in IKSolutions.__slots__:
        setattr(out, name, getattr(sols, name))
    out._C = cf
    return out


def _rank(cand: np.ndarray, ok: np.ndarray, q0: np.ndarray, level: np.ndarray | None = None) -> np.ndarray:
    """Candidate order per target (N, k): by `level` (k,) when given (a 7-joint arm's sweep: q0's free
    value, then coarse to fine), then by max-joint distance to q0; unusable ones last in their level."""
    d = np.abs(cand - q0[:, None, :]).max(axis=-1)
    d[~ok] = np.inf
    if level is None:
        return np.argsort(d, axis=1, kind="stable")
    return np.lexsort((d, np.broadcast_to(level, d.shape)), axis=-1)


def _pick(scene, cand: np.ndarray, ok: np.ndarray, q0: np.ndarray, exact: bool, level: np.ndarray | None = None):
    """Nearest collision-free candidate per target: (q (N, n), found (N,)).

    The sphere model is conservative (what it passes is free under the exact geometry, the
    collision module's contract and tests); with `exact`, candidates only the spheres reject are
    then checked exactly, nearest first (`EXACT_TRIES` per target).
    """
    N, k, n = cand.shape
    order = _rank(cand, ok, q0, level)
    cand = np.take_along_axis(cand, order[..., None], axis=1)
    ok = np.take_along_axis(ok, order, axis=1)
    sphere_free = np.zeros((N, k), dtype=bool)
    sphere_free[ok] = ~np.asarray(scene.in_collision(cand[ok]), dtype=bool)
    q = np.zeros((N, n))
    found = np.asarray(sphere_free.any(axis=1), dtype=np.bool_)
    rows = np.flatnonzero(found)
    q[rows] = cand[rows, sphere_free[rows].argmax(axis=1)]
    if not exact:
        return q, found
    # the nearest EXACT_TRIES sphere-rejected candidates of the open targets (all of theirs are), in rounds
    # of 1, 1, 2, 4 per target, one exact call per round over every target still open: the nearest is
    # usually free, and a coal check costs ~0.1-1 ms in Python
    rank = np.cumsum(ok, axis=1)
    lo = 0
    for size in (1, 1, 2, 4, EXACT_TRIES):
        hi = min(lo + size, EXACT_TRIES)
        rows = np.flatnonzero(~found)
        if hi <= lo or rows.size == 0:
            break
        tried = ok[rows] & (rank[rows] > lo) & (rank[rows] <= hi)
        r, c = np.nonzero(tried)
        if r.size == 0:
            break
        good = np.zeros(tried.shape, dtype=bool)
        good[r, c] = _exact_free(scene, cand[rows[r], c])
        hit = good.any(axis=1)
        q[rows[hit]] = cand[rows[hit], good[hit].argmax(axis=1)]
        found[rows[hit]] = True
        lo = hi
    return q, found


def _free_grid(robot, fj: int, sweep: int) -> np.ndarray:
    """`sweep` values of the free joint `fj` inside its limits ((-pi, pi) when unlimited), coarse to fine.

    Cell midpoints in bit-reversed order, so any prefix of the array is spread over the range.
    """
    lo, hi = np.asarray(robot.qlim, dtype=float)[fj]
    lo, hi = (lo, hi) if np.isfinite(lo) and np.isfinite(hi) else (-np.pi, np.pi)
    return lo + (_bit_reversed(int(sweep)) + 0.5) * ((hi - lo) / sweep)


@functools.lru_cache(maxsize=8)
def _bit_reversed(sweep: int) -> np.ndarray:
    """0..sweep-1 in bit-reversed order (computed once per size: ~0.2 ms of string work)."""
    bits = max(1, int(np.ceil(np.log2(sweep))))
    rev = np.array([int(format(i, f"0{bits}b")[::-1], 2) for i in range(2 ** bits)])
    rev = rev[rev < sweep]
    rev.setflags(write=False)
    return rev


SCREEN_TOL = 1e-7  # candidates of the sweep are solved to this residual: the closed form's own answers are
# within ~1e-10 and skip the NumPy Gauss-Newton polish, which ran on nearly every candidate at the 1e-9
# default (its threshold is 1e-3 tol) and cost 3.8 of 4 ms per swept Panda target; the answer picked is then
# FK-checked at the caller's tolerances (1e-9 by default) and dropped to the numerical stage when it misses


def _solve_all(robot, T, free=None, free_joint=None, tol: float = SCREEN_TOL) -> IKSolutions:
    """``robot.ik_all`` on the compiled kernels whenever Numba is there (small batches included:
    the planner calls it per target, where NumPy's per-call overhead was ~4 ms on the Panda)."""
    import importlib.util

    backend = "numba" if importlib.util.find_spec("numba") is not None else "auto"
    return _analytic.ik_all(robot.chain, T, qlim=robot.qlim, revolute=robot.revolute, backend=backend, free=free,
                            free_joint=free_joint, tol=tol)


def _errors(robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(position error, rotation error) (N, 2) of q (N, n) against T (N, 4, 4): a fresh FK, as robot.ik checks."""
    if q.shape[0] == 0:
        return np.zeros((0, 2))
    F = np.asarray(robot.fk(q)).reshape(-1, 4, 4)
    E = np.swapaxes(F[:, :3, :3], 1, 2) @ T[:, :3, :3]  # rotation error angle from its axis and trace
    vee = np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], axis=-1)
    rot = np.arctan2(0.5 * np.linalg.norm(vee, axis=-1), 0.5 * (np.trace(E, axis1=1, axis2=2) - 1.0))
    return np.column_stack([np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=-1), rot])


def _on_target(robot, q: np.ndarray, T: np.ndarray, tol_pos: float, tol_rot: float) -> np.ndarray:
    """Rows of q (N, n) whose FK reaches T (N, 4, 4) within the tolerances."""
    e = _errors(robot, q, T)
    return (e[:, 0] <= tol_pos) & (e[:, 1] <= tol_rot)


def _closed_form(scene, robot, Tf: np.ndarray, q0: np.ndarray, sweep: int):
    """Closed-form stage: (q (N, n), found (N,)) or None for a chain without a closed form.

    ``robot.ik``'s own pick first; for the targets where it collides (or fails) every closed-form
    candidate (7-joint arms: the free joint at q0's value and the whole sweep, in levels) ranked,
    screened by the spheres, and the nearest sphere-rejected ones checked exactly.
    """
    N, n = q0.shape
    if not supported(robot.chain):
        return None
    # robot.ik's own closed-form pick first (the in-limit branch nearest to q0; 7-joint arms: the free
    # joint at q0's value, then swept): one batched call, one batched sphere check, and what the
    # conservative spheres pass is free. On MBM's Panda scenes ~88 % of targets end here (~0.03 ms each)
    q = np.zeros((N, n))
    found = np.zeros(N, dtype=bool)
    try:
        first = robot.ik(Tf, q0, method="analytic")
    except (NotImplementedError, ValueError):
        first = None
    if first is not None:
        ok = np.asarray(first.success, dtype=bool).reshape(-1)
        rq = np.asarray(first.q, dtype=np.float64).reshape(-1, n)
        ok[ok] = ~np.asarray(scene.in_collision(rq[ok]), dtype=bool)
        q[ok], found[ok] = rq[ok], True
    rest = np.flatnonzero(~found)
    if rest.size == 0:
        return q, found
    fj = default_free_joint(robot.chain)
    if fj is None:
        sols = _solve_all(robot, Tf[rest])
        qr, fr = _pick(scene, sols.q, sols.within_limits, q0[rest], exact=True)
        q[rest[fr]], found[rest[fr]] = qr[fr], True
        return q, found
    # every other candidate in ONE closed-form call: q0's free value and the whole sweep, ranked by level
    # (q0's value, then 4, 4, 8, 16, ... sweep values, coarse to fine) and distance; one sphere call over
    # them, one exact call over the nearest sphere-rejected ones of targets the spheres leave open
    grid = _free_grid(robot, fj, sweep)
    free = np.hstack([q0[rest, fj:fj + 1], np.broadcast_to(grid, (rest.size, grid.size))])
    level = np.concatenate([[0], np.searchsorted(4 * 2 ** np.arange(32), np.arange(grid.size), side="right") + 1])
    s = _solve_all(robot, np.broadcast_to(Tf[rest, None], free.shape + (4, 4)), free=free, free_joint=fj)
    k = s.q.shape[-2]
    qi, fi = _pick(scene, s.q.reshape(rest.size, -1, n), s.within_limits.reshape(rest.size, -1), q0[rest],
                   exact=True, level=np.repeat(level, k))
    q[rest[fi]], found[rest[fi]] = qi[fi], True
    return q, found


def ik(scene, T, q0=None, *, rng=None, attempts: int = 6, sweep: int = SWEEP, **ik_options):
    """IK that is free in `scene`: like ``robot.ik``, success only for an exact-free answer.

    Parameters
    ----------
    scene : collision.Scene
        The robot and its obstacles.
    T : array_like, shape (..., 4, 4)
        Target tool poses in the base frame.
    q0 : array_like, shape (n,) or (..., n), optional
        Preferred configuration (default: the middle of the limits); closed-form arms
        return the collision-free solution nearest to it (largest joint difference).
    rng : numpy.random.Generator or int, optional
        Seeds the numerical restarts (deterministic for an int).
    attempts : int
        Numerical rounds: each retries, from a new random start, the targets whose answer
        failed or collided.
    sweep : int
        7-joint arms: values of the free joint tried (over its range) after q0's value.
    **ik_options
        Passed to ``robot.ik`` (``tol_pos``, ``tol_rot``, ``max_iter``, ``restarts``, ...).

    Returns
    -------
    IKResult
        As ``robot.ik``: ``q`` within the limits, ``success`` only where ``q`` reaches T
        (FK re-check) and is free under the exact geometry.

    Examples
    --------
    >>> from kinchain import plan
    >>> from kinchain.plan import _demo
    >>> scene = _demo.scene()                          # a planar 3R arm with capsules, a post
    >>> res = plan.ik(scene, scene.robot.fk([0.3, 0.5, -0.4]))
    >>> bool(res.success), bool(scene.in_collision(res.q, exact=True))
    (True, False)
    """
    import kinchain

    robot = _robot(scene)
    Tf = np.asarray(T, dtype=np.float64)
    if Tf.shape[-2:] != (4, 4):
        raise ValueError(f"`T` must have shape (..., 4, 4); got {Tf.shape}.")
    batch = Tf.shape[:-2]
    Tf = np.ascontiguousarray(Tf.reshape(-1, 4, 4))
    N, n = Tf.shape[0], robot.n
    if q0 is None:
        lo, hi = np.asarray(robot.qlim, dtype=float).T
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, 0.0)
        Q0 = np.broadcast_to(mid, (N, n)).copy()
    else:
        Q0 = np.broadcast_to(np.asarray(q0, dtype=np.float64), batch + (n,)).reshape(N, n).copy()
    out = np.zeros((N, n + 5))
    out[:, :n] = np.clip(Q0, robot.qlim[:, 0], robot.qlim[:, 1])
    numerical_only = ik_options.get("method") in ("numerical", "numeric") or ik_options.get("mask") is not None
    closed = None if numerical_only else _closed_form(scene, robot, Tf, Q0, sweep)
    if closed is not None:
        ik_options = {**ik_options, "method": "numerical"}  # the closed form's branches are all tried already
    found = np.zeros(N, dtype=bool)
    if closed is not None:
        q, found = closed
        rows = np.flatnonzero(found)  # the swept candidates were solved to SCREEN_TOL: confirm the tolerances
        e = _errors(robot, q[rows], Tf[rows])
        found[rows] = (e[:, 0] <= float(ik_options.get("tol_pos", 1e-9))) & \
            (e[:, 1] <= float(ik_options.get("tol_rot", 1e-9)))
        out[rows, n + 3:] = e
        out[found, :n] = q[found]
    known = found.copy()  # rows whose errors are in `out` already
    rest = np.flatnonzero(~found)
    gen = np.random.default_rng(rng) if rest.size else None
    start = Q0[rest]
    for _ in range(max(int(attempts), 0)):
        if rest.size == 0:
            break
        assert gen is not None
        res = robot.ik(Tf[rest], start, rng=int(gen.integers(2**31)), **ik_options)
        ok = np.asarray(res.success, dtype=bool).reshape(-1)
        rq = np.asarray(res.q).reshape(-1, n)
        ok[ok] = _exact_free(scene, rq[ok])
        out[rest[ok], :n] = rq[ok]
        out[rest[ok], n + 3] = np.asarray(res.position_error).reshape(-1)[ok]
        out[rest[ok], n + 4] = np.asarray(res.rotation_error).reshape(-1)[ok]
        known[rest[ok]] = True
        out[rest, n] += np.asarray(res.iterations).reshape(-1)
        found[rest[ok]] = True
        rest = rest[~ok]
        start = robot.random_q(rest.size, rng=gen).reshape(-1, n)
        out[rest, n + 1] += 1
    rows = np.flatnonzero(~known)
    out[rows, n + 3:] = _errors(robot, out[rows, :n], Tf[rows])
    out[:, n + 2] = found
    return kinchain.IKResult(out, n, batch)


def goal_set(scene, T, q0, *, sweep: int = SWEEP, limit: int = 64) -> np.ndarray:
    """Collision-free IK solutions of one pose `T` within the limits, nearest to `q0` first (k, n).

    Closed form: every branch (7-joint arms: the free joint swept as in `ik`); those the
    sphere model passes are free (it is conservative); when none does, the others are
    checked exactly. Without a closed form: `ik` from `q0` and from random starts.
    """
    robot = _robot(scene)
    n = robot.n
    T = np.asarray(T, dtype=np.float64).reshape(4, 4)
    try:
        s = robot.ik_all(T)
    except (NotImplementedError, ValueError):
        s = None
    if s is None:
        starts = np.vstack([q0, robot.random_q(limit - 1, rng=0).reshape(-1, n)])
        res = ik(scene, np.broadcast_to(T, (limit, 4, 4)), starts, rng=0, attempts=2)
        q = np.asarray(res.q)[np.asarray(res.success, dtype=bool)]
    else:
        if s.free_joint is not None:
            fj = s.free_joint
            free = np.concatenate([[q0[fj]], _free_grid(robot, fj, sweep)])
            s = _solve_all(robot, np.broadcast_to(T, (free.size, 4, 4)), free=free, free_joint=fj)
        q = s.q.reshape(-1, n)[s.within_limits.reshape(-1)]
        q = q[_on_target(robot, q, np.broadcast_to(T, (len(q), 4, 4)), 1e-9, 1e-9)]
        if q.shape[0]:
            ok = ~np.asarray(scene.in_collision(q), dtype=bool)
            if not ok.any():
                ok = _exact_free(scene, q[:limit])
                q = q[:limit]
            q = q[ok]
    q = q[np.argsort(np.abs(q - q0).max(axis=1), kind="stable")]
    return q[:limit]
