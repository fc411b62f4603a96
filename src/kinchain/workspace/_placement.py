"""Base placement from a capability map: score floor poses (x, y, yaw) for world target poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._checks import as_batch, check_finite
from ._scene import at_base, check_scene, keep_free


@dataclass(frozen=True, eq=False)
class BasePlacement:
    """Candidate base poses, best first (`kinchain.workspace.base_placement`).

    Attributes
    ----------
    candidates : ndarray, shape (M, 3)
        ``(x, y, yaw)`` of the map's frame on the floor (yaw in rad), sorted by score.
    score : ndarray, shape (M,)
        Mean over the targets of the map's solved share (solved rolls / rolls)
        of the target's voxel and nearest direction; 0 outside the map.
    T_world_base : ndarray, shape (M, 4, 4)
        The candidates as transforms (z = the `z` argument).
    reached : ndarray of bool, shape (top, N), or None
        Exact IK of every target from each of the `top` best candidates (None without `robot`).
    q : ndarray, shape (top, N, n), or None
        A solution within the limits per reached target, NaN elsewhere.
    """

    candidates: np.ndarray
    score: np.ndarray
    T_world_base: np.ndarray
    reached: np.ndarray | None = None
    q: np.ndarray | None = None

    @property
    def best(self) -> np.ndarray:
        """(x, y, yaw) of the best candidate."""
        return self.candidates[0]


def _axis(values, name: str) -> np.ndarray:
    a = np.atleast_1d(np.asarray(values, dtype=np.float64))
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"`{name}` must be a non-empty 1-D sequence of values; got shape {a.shape}.")
    return check_finite(a, name)


def base_placement(cmap, targets: ArrayLike, *, x: ArrayLike, y: ArrayLike, yaw: ArrayLike | None = None,
                   z: float = 0.0, robot=None, top: int = 5, scene=None) -> BasePlacement:
    """Score base poses on a floor grid for reaching target tool poses, best verified by exact IK.

    The map's frame (the frame `robot.fk` returns poses in) is placed at
    ``T_world_base = Trans(x, y, z) Rz(yaw)`` for every combination of `x`,
    `y`, `yaw`; each target ``T_world_tool`` is looked up in `cmap` as
    ``inv(T_world_base) @ T_world_tool``: its voxel and the direction nearest
    to its z axis give the share of rolls solved there.

    Parameters
    ----------
    cmap : CapabilityMap
    targets : array_like, shape (N, 4, 4) or (4, 4)
        Tool poses in the world frame.
    x, y : array_like, 1-D
        Candidate positions of the base on the floor (model unit).
    yaw : array_like, 1-D, optional
        Candidate headings (rad); default 8 headings, 45 deg apart.
    z : float
        Height of the map's frame above the world origin.
    robot : SerialRobot, optional
        The map's robot (its chain hash is checked): verify the `top` best with
        `robot.ik_all` (closed-form maps) or `robot.ik`.
    top : int
        Candidates to verify.
    scene : kinchain.collision.Scene, optional
        Obstacles in the world frame (the scene built on the map's robot
        standing at the world origin; `robot` defaults to ``scene.robot``).
        Candidates are verified in score order with the robot moved to their
        ``T_world_base`` (``scene.in_collision``, sphere tier): a target counts
        as reached only by a collision-free solution (the first free one in
        `q`). A placement whose solutions collide is passed over: verification
        goes on down the list until `top` candidates reach every target freely
        (or the candidates scored above 0 run out), and the first `top` rows are
        the verified ones that reach the most targets (ties by score).

    Returns
    -------
    BasePlacement

    Examples
    --------
    >>> from kinchain import models, se3, workspace
    >>> puma = models.puma560()
    >>> cmap = workspace.capability(puma, voxel=0.15, directions=20, rolls=4, envelope=50_000, workers=1)
    >>> T_world_tool = se3.from_rt(se3.rotx(np.pi)[:3, :3], [2.0, 1.0, 0.3])   # tool pointing down
    >>> plan = workspace.base_placement(cmap, T_world_tool, x=np.linspace(1.0, 3.0, 9),
    ...                                 y=np.linspace(0.0, 2.0, 9), robot=puma, top=3)
    >>> bool(plan.score[0] > 0), bool(plan.reached[0, 0])
    (True, True)
    >>> T = plan.T_world_base[0] @ puma.fk(plan.q[0, 0])
    >>> bool(np.allclose(T, T_world_tool, atol=1e-6))
    True
    """
    T_w_t = as_batch(targets, "targets", (4, 4)).reshape(-1, 4, 4)
    check_finite(T_w_t, "targets")
    xs, ys = _axis(x, "x"), _axis(y, "y")
    yaws = np.arange(8) * (np.pi / 4) if yaw is None else _axis(yaw, "yaw")
    z = float(check_finite(np.asarray(z, dtype=np.float64), "z"))
    if isinstance(top, bool) or not isinstance(top, (int, np.integer)) or top < 0:
        raise ValueError(f"`top` must be an int >= 0; got {top!r}.")
    if robot is None and scene is not None:
        robot = scene.robot
    if robot is not None:
        cmap._check_robot(robot)
    if scene is not None:
        check_scene(scene, robot)
    X, Y, W = np.meshgrid(xs, ys, yaws, indexing="ij")
    cand = np.stack([X.ravel(), Y.ravel(), W.ravel()], axis=-1)          # (M, 3)
    T_w_b = se3.rotz(cand[:, 2])
    T_w_b[:, 0, 3], T_w_b[:, 1, 3], T_w_b[:, 2, 3] = cand[:, 0], cand[:, 1], z
    T_b_t = se3.inv(T_w_b)[:, None] @ T_w_t[None]                        # (M, N, 4, 4)
    ijk = cmap.index_of(T_b_t[..., :3, 3])
    inside = np.all((ijk >= 0) & (ijk < np.asarray(cmap.shape)), axis=-1)
    k = np.argmax(T_b_t[..., :3, 2] @ cmap.directions.T, axis=-1)
    ijk = np.where(inside[..., None], ijk, 0)
    share = cmap.solved[ijk[..., 0], ijk[..., 1], ijk[..., 2], k] / float(cmap.rolls)
    score = np.where(inside, share, 0.0).mean(axis=-1)
    order = np.argsort(-score, kind="stable")
    cand, score, T_w_b, T_b_t = cand[order], score[order], T_w_b[order], T_b_t[order]
    reached = q = None
    if robot is not None:
        if scene is None:
            reached, q = _verify(cmap, robot, T_b_t[:top])
        else:
            head, reached, q = _verify_in_scene(cmap, robot, scene, T_b_t, T_w_b, score, top)
            rest = np.setdiff1d(np.arange(len(cand)), head, assume_unique=True)      # stays in score order
            order = np.r_[head, rest].astype(np.int64)
            cand, score, T_w_b = cand[order], score[order], T_w_b[order]
    return BasePlacement(cand, score, T_w_b, reached, q)


def _verify_in_scene(cmap, robot, scene, T_b_t, T_w_b, score, top):
    """Verify candidates in score order, each with the robot moved there, until `top` reach every target
    collision-free (or the candidates the map scores above 0 run out); the verified ones ordered by the
    targets they reach freely, ties by score. Returns (their indices (top,), reached, q)."""
    done, full = [], 0
    for c in range(len(T_b_t)):
        if full >= top or (score[c] <= 0.0 and len(done) >= top):
            break
        r, q = _verify(cmap, robot, T_b_t[c:c + 1], at_base(scene, T_w_b[c]))
        done.append((c, r[0], q[0]))
        full += bool(r[0].all())
    done.sort(key=lambda d: -int(d[1].sum()))             # stable: ties keep the score order
    done = done[:top]
    n_t = T_b_t.shape[1]
    if not done:
        return np.zeros(0, np.int64), np.zeros((0, n_t), bool), np.zeros((0, n_t, robot.n))
    return (np.array([d[0] for d in done], dtype=np.int64), np.stack([d[1] for d in done]),
            np.stack([d[2] for d in done]))


def _verify(cmap, robot, T_b_t: np.ndarray, scene=None):
    """(reached (c, N), q (c, N, n)) for the targets in the frames of c candidates; `scene`: only free solutions."""
    shape = T_b_t.shape[:2]
    Tf = T_b_t.reshape(-1, 4, 4)
    if cmap.method == "ik_all":
        free = cmap.params.get("free_samples")
        if free is not None and robot.n == 7 and scene is not None:
            from . import _free_values     # a 7-joint map: sweep the free joint as the map did

            sol = robot.ik_all(Tf[:, None], free=np.asarray(_free_values(robot, "ik_all", free)))
            ok = keep_free(sol.within_limits, sol.q, scene).reshape(len(Tf), -1)
            Q = sol.q.reshape(len(Tf), -1, robot.n)
        else:
            sol = robot.ik_all(Tf)
            ok, Q = keep_free(sol.within_limits, sol.q, scene), sol.q
        first = np.argmax(ok, axis=-1)
        q = np.take_along_axis(Q, first[:, None, None], axis=1)[:, 0]
        reached = np.asarray(ok.any(axis=-1))
    else:
        res = robot.ik(Tf, **dict(cmap.params.get("ik_options", {})), rng=cmap.seed, progress=False)
        q = np.asarray(res.q).reshape(-1, robot.n)
        reached = keep_free(np.asarray(res.success).reshape(-1), q, scene)
    q = np.where(reached[:, None], q, np.nan)
    return reached.reshape(shape), q.reshape(shape + (robot.n,))
