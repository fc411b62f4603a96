"""`plan.motion`: RRT-Connect in joint space on a `collision.Scene`, and the `MotionPlan` it returns.

The search and the shortcutting run in the compiled kernels of ``plan/_kernels.py`` on the
scene's sphere model (``scene._kernel_model()``, checked by the collision kernels
``config_free`` / ``motion_free``); the exact geometry decides what counts as "in
collision" for the start and the goals (docs/plan.md), and a start or goal that only the
conservative spheres flag is joined to the sphere-free space by a short segment that is
checked exactly. docs/plan.md describes the algorithm and how it is checked.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..collision.scene import DEFAULT_RESOLUTION  # the scene's edge resolution, one source
from . import _search

__all__ = ["MotionPlan", "motion", "DEFAULT_RESOLUTION"]

REACH_FRACTION = 0.05  # RRT extension length: this fraction of the diagonal of the sampled box (0.62 rad on the
# Panda). OMPL's default is 0.2; with the lazy edge checks (plan/_search.py) short edges were faster: on 90
# development problems (30 per MBM scenario) the median went 5.3 ms (1.2 rad) -> 4.0 (0.5) -> 3.9 (0.3), load ~4
EXACT_FACTOR = 4  # exact checks of bridge segments run at resolution / EXACT_FACTOR
BRIDGE_TRIES = 48  # random candidates per radius for a bridge out of a sphere-only contact
BRIDGE_RADII = (0.05, 0.1, 0.2, 0.4, 0.8)


@dataclass(frozen=True)
class MotionPlan:
    """Outcome of `motion`: a joint-space path (or why there is none) and what it cost.

    Attributes
    ----------
    success : bool
        True when `path` runs from the start to a goal and every segment is free.
    path : ndarray, shape (m, n)
        Waypoints, start first, goal last (the simplified path when ``simplify=True``);
        shape (0, n) on failure. Straight joint-space segments between them.
    planning_time : float
        Seconds to the first path found (checks of start and goal, goal IK and the search;
        VAMP's and OMPL's benchmarks count the same; the scene's one-time sphere fit and the
        kernels' first compile come before the clock starts, and `time_limit` is on this clock). The shortcutting
        after it is ``simplify_time``; the call took their sum.
    iterations : int
        RRT-Connect iterations (0 when the direct segment was free).
    message : str
        "solved" or the reason for the failure.
    simplify_time : float
        Seconds spent shortcutting.
    initial_length, length : float
        Joint-space length (sum of segment norms, rad) of the raw and the returned path.
    raw_path : ndarray, shape (k, n)
        The path as the search found it.
    goal_index : int
        Row of the goal set that was reached (-1 on failure).
    """

    success: bool
    path: np.ndarray
    planning_time: float
    iterations: int
    message: str
    simplify_time: float = 0.0
    initial_length: float = float("nan")
    length: float = float("nan")
    raw_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    goal_index: int = -1
    nodes: int = 0
    resolution: float = DEFAULT_RESOLUTION
    scene: object = field(default=None, repr=False, compare=False)

    def trajectory(self, **limits):
        """Time the path as fast as the robot's limits allow (`traj.time_optimal`).

        Parameters
        ----------
        **limits
            Passed to `traj.time_optimal` (``vmax``, ``amax``, ``jmax``, ``blend``); the
            defaults come from the scene's robot (``robot.vlim`` / ``alim`` / ``jlim``).
            With ``blend > 0`` the rounded corners are re-checked on the scene; where a
            blend would collide the corner is taken with half the blend, down to 0
            (stopping at the corner, exactly the checked polygon).

        Returns
        -------
        Trajectory
            ``t``, ``q``, ``qd``, ``qdd`` and ``s`` (the path parameter).

        Examples
        --------
        >>> import numpy as np
        >>> from kinchain import plan
        >>> res = plan.MotionPlan(False, np.zeros((0, 2)), 0.0, 0, "start in collision")
        >>> res.trajectory()
        Traceback (most recent call last):
        ...
        ValueError: `trajectory` needs a successful plan; this one failed: start in collision
        """
        if not self.success:
            raise ValueError(f"`trajectory` needs a successful plan; this one failed: {self.message}")
        from .. import traj

        robot = getattr(self.scene, "robot", None)
        blend = float(limits.pop("blend", 0.0))
        while True:
            tr = traj.time_optimal(self.path, robot=robot, blend=blend, **limits)
            if blend <= 0.0 or self.scene is None:
                return tr
            q = np.ascontiguousarray(tr.q)  # the rounded corners: every step between samples, checked
            if bool(np.all(self.scene.check_motion(q[:-1], q[1:], resolution=self.resolution))):
                return tr
            blend = blend / 2 if blend > 1e-4 else 0.0


def _fail(t0: float, message: str, n: int, iterations: int = 0, scene=None) -> MotionPlan:
    return MotionPlan(False, np.zeros((0, n)), time.perf_counter() - t0, iterations, message, scene=scene)


def sample_box(robot) -> tuple[np.ndarray, np.ndarray]:
    """Where the planner samples: the joint limits, (-pi, pi] for an unlimited revolute joint."""
    qlim = np.asarray(robot.qlim, dtype=np.float64)
    lo, hi = qlim[:, 0].copy(), qlim[:, 1].copy()
    lo[~np.isfinite(lo)] = -np.pi
    hi[~np.isfinite(hi)] = np.pi
    return lo, hi


def _as_goals(robot, goal) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(goal set (k, n), pose (4, 4)): exactly one is not None."""
    n = robot.n
    g = np.asarray(goal, dtype=np.float64)
    is_pose = g.shape == (4, 4) and (n != 4 or np.allclose(g[3], [0.0, 0.0, 0.0, 1.0]))
    if is_pose:
        return None, g
    if g.shape == (n,):
        g = g[None]
    if g.ndim != 2 or g.shape[1] != n or g.shape[0] == 0:
        raise ValueError(f"`goal` must be a configuration ({n},), a set of them (k, {n}) or a pose (4, 4); "
                         f"got shape {g.shape}.")
    if not np.isfinite(g).all():
        raise ValueError("`goal` must be finite.")
    return g, None


def _spread(k: int) -> np.ndarray:
    """0..k-1 with the ends first, then midpoints in bisection order (a collision shows early)."""
    order, seen, stride = [0, k - 1], {0, k - 1}, 1
    while stride * 2 < k - 1:
        stride *= 2
    while stride >= 1:
        for i in range(stride, k - 1, 2 * stride):
            if i not in seen:
                seen.add(i)
                order.append(i)
        stride //= 2
    return np.array(order[:k])


def _exactly_free_segment(scene, a: np.ndarray, b: np.ndarray, fine: float, chunk: int = 8) -> bool:
    """States of a -> b at most `fine` apart all free under the exact geometry (ends first, early exit).

    The conservative sphere model screens them first in one compiled batch (what it passes is free);
    only the states it flags go to the exact geometry.
    """
    k = max(2, int(np.ceil(np.linalg.norm(b - a) / fine)) + 1)
    states = a + np.linspace(0.0, 1.0, k)[_spread(k), None] * (b - a)
    flagged = states[np.asarray(scene.in_collision(states), dtype=np.bool_).reshape(-1)]
    return not any(np.asarray(scene.in_collision(flagged[i:i + chunk], exact=True)).any()
                   for i in range(0, len(flagged), chunk))


def _bridge(scene, q: np.ndarray, toward: np.ndarray, lo, hi, step: float, rng,
            deadline: float | None = None) -> np.ndarray | None:
    """Exactly free states from `q` (free only under the exact geometry) to a sphere-free one, (k, n), q first.

    Straight first: candidates at growing distances, on the line towards `toward` (the other end of
    the problem) and at random around `q`, nearest first; the first whose segment from `q` is free
    under the exact geometry (states `step` / EXACT_FACTOR apart) is the whole bridge. When none is
    (a goal deep in a shelf), a small RRT grows from `q` under the exact geometry (`_exact_tree`)
    until `deadline` (``time.perf_counter()``; None: no tree).
    """
    n = q.shape[0]
    fine = step / EXACT_FACTOR
    d = toward - q
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    for radius in BRIDGE_RADII:
        rand = q + rng.uniform(-radius, radius, size=(BRIDGE_TRIES, n))
        rand = rand[np.argsort(np.linalg.norm(rand - q, axis=1))]
        cand = np.clip(np.vstack([q + radius * d, rand]), lo, hi)
        free = ~np.asarray(scene.in_collision(cand), dtype=bool)
        for c in cand[free][:8]:
            if _exactly_free_segment(scene, q, c, fine):
                return np.stack([q, c])
    return None if deadline is None else _exact_tree(scene, q, toward, lo, hi, fine, rng, deadline)


EXACT_TREE_NODES = 200  # extensions of the exact-geometry bridge tree (each a segment of <= EXACT_REACH)
EXACT_REACH = 0.2  # rad
EXACT_TREE_GOALS = 3  # goals of a set that get a tree when no goal has a straight bridge


def _exact_tree(scene, q: np.ndarray, toward: np.ndarray, lo, hi, fine: float, rng,
                deadline: float) -> np.ndarray | None:
    """An RRT from `q` whose states and edges are free under the exact geometry, grown until a node is
    sphere-free (the path to it, q first) or EXACT_TREE_NODES extensions or the time to `deadline`
    are spent (None).

    Samples: every fourth `toward`, the others uniform in a box around `q` that widens with the
    tree (its half-width the tree's reach plus 0.5 rad). The sphere model screens every state first:
    only what it flags goes to the exact geometry.
    """
    n = q.shape[0]
    nodes, parent = [q], [-1]
    reach = 0.0
    for it in range(EXACT_TREE_NODES):
        if time.perf_counter() >= deadline:
            return None
        half = reach + 0.5
        x = toward if it % 4 == 3 else np.clip(q + rng.uniform(-half, half, n), lo, hi)
        arr = np.asarray(nodes)
        i = int(np.argmin(((arr - x) ** 2).sum(axis=1)))
        v = x - arr[i]
        dist = float(np.linalg.norm(v))
        if dist < 1e-9:
            continue
        c = arr[i] + v * min(1.0, EXACT_REACH / dist)
        if not _exactly_free_segment(scene, arr[i], c, fine):
            continue
        nodes.append(c)
        parent.append(i)
        reach = max(reach, float(np.abs(c - q).max()))
        if not bool(scene.in_collision(c)):
            path, j = [], len(nodes) - 1
            while j >= 0:
                path.append(nodes[j])
                j = parent[j]
            return np.array(path[::-1])
    return None


def motion(scene, start, goal, *, time_limit: float = 1.0, seed: int = 0, simplify: bool = True,
           resolution: float | None = None, reach: float | None = None) -> MotionPlan:
    """Plan a collision-free joint-space path in `scene` with RRT-Connect.

    Parameters
    ----------
    scene : collision.Scene
        The robot, its obstacles and the checked pairs.
    start : array_like, shape (n,)
        Start configuration.
    goal : array_like, shape (n,), (k, n) or (4, 4)
        A goal configuration, a set of them (any one will do; the search grows one tree
        from all of them) or a tool pose (its collision-free IK solutions, `plan.ik_all`
        with a sweep of a 7-joint arm's free joint, form the goal set).
    time_limit : float
        Seconds for the whole call (checked between chunks of iterations); when it runs
        out the plan fails with a message.
    seed : int
        Seeds the sampling and the shortcutting: the same seed gives the same path.
    simplify : bool
        Shortcut the path (vertex reduction and random shortcuts, every new segment
        checked); the raw path stays in ``raw_path``.
    resolution : float, optional
        Largest joint-space distance (rad) between the checked states of an edge
        (default ``collision.scene.DEFAULT_RESOLUTION``, 0.03, as ``scene.check_motion``).
    reach : float, optional
        Longest RRT extension (rad; default 0.05 of the diagonal of the sampled box).

    Returns
    -------
    MotionPlan
        ``success``, ``path (m, n)``, ``planning_time``, ``iterations``, ``message`` and more.
        A start or goal in collision (exact geometry), outside the limits, or no path in
        time: ``success=False``, never an exception.

    Examples
    --------
    >>> import numpy as np
    >>> from kinchain import plan
    >>> from kinchain.plan import _demo
    >>> scene = _demo.scene()                  # a planar 3R arm with capsules; a post blocks the direct sweep
    >>> a, b = _demo.START, _demo.GOAL
    >>> bool(scene.check_motion(a, b))
    False
    >>> res = plan.motion(scene, a, b, time_limit=30.0)
    >>> res.success, bool(np.allclose(res.path[0], a) and np.allclose(res.path[-1], b))
    (True, True)
    >>> bool(scene.check_motion(res.path[:-1], res.path[1:]).all())
    True
    """
    robot = getattr(scene, "robot", None)
    if robot is None or not hasattr(scene, "_kernel_model"):
        raise TypeError(f"`scene` must be a kinchain.collision.Scene; got {type(scene).__name__}.")
    from . import _loader

    model = scene._kernel_model()  # one-time set-up outside the clock: the sphere fit (cached on disk), the
    _loader.kernels()              # kernels' compile (cached) - as OMPL and VAMP time only the planning
    t0 = time.perf_counter()
    n = robot.n
    start = np.asarray(start, dtype=np.float64)
    if start.shape != (n,) or not np.isfinite(start).all():
        raise ValueError(f"`start` must be a finite configuration of shape ({n},); got shape {start.shape}.")
    goals, pose = _as_goals(robot, goal)
    step = DEFAULT_RESOLUTION if resolution is None else float(resolution)
    if not step > 0:
        raise ValueError(f"`resolution` must be positive; got {resolution!r}.")
    if not time_limit > 0:
        raise ValueError(f"`time_limit` must be positive; got {time_limit!r}.")
    lo, hi = sample_box(robot)
    qlim = np.asarray(robot.qlim, dtype=np.float64)
    if not _inside(qlim, start[None])[0]:
        return _fail(t0, "start outside the joint limits", n, scene=scene)
    if pose is not None:
        from ._ik import goal_set

        goals = goal_set(scene, pose, start)
    goals = np.asarray(goals, dtype=np.float64)
    if pose is not None:
        if goals.shape[0] == 0:
            return _fail(t0, "goal pose: no collision-free IK solution within the limits", n, scene=scene)
    index = np.flatnonzero(_inside(qlim, goals))
    if index.size == 0:
        return _fail(t0, "goal outside the joint limits", n, scene=scene)
    # the sphere model is conservative: what it passes is free; only what it flags needs the exact check
    hit = _sphere_hits(model, np.vstack([start[None], goals[index]]))
    if hit[0] and scene.in_collision(start, exact=True):
        return _fail(t0, f"start in collision: {_pairs(scene, start)}", n, scene=scene)
    ghit = hit[1:]
    if ghit.any():
        keep = np.logical_not(ghit)
        keep[ghit] = np.logical_not(np.asarray(scene.in_collision(goals[index[ghit]], exact=True)).reshape(-1))
        if not keep.any():
            return _fail(t0, f"goal in collision: {_pairs(scene, goals[index[0]])}", n, scene=scene)
        index, ghit = index[keep], ghit[keep]
    chk = _search.Checker(model)
    rng = _LazyRng(seed)  # a Generator only when a bridge needs one (~35 us to make)
    head = None  # the bridge from a start only the spheres flag, start first, without its last state
    s = start
    if hit[0]:  # only the spheres object: exactly checked states to the sphere-free space
        bridge = _bridge(scene, start, goals[index[0]], lo, hi, step, rng, deadline=t0 + time_limit)
        if bridge is None:
            return _fail(t0, "start: the sphere model collides near it and no exactly free way out was found",
                         n, scene=scene)
        head, s = bridge[:-1], bridge[-1]
    roots, ends, rows = [], [], []
    for grow in (False, True):  # straight bridges for every goal; exact trees only when none has one
        for gi, flagged in list(zip(index, ghit))[:(None if not grow else EXACT_TREE_GOALS)]:
            g = goals[gi]
            bridge = _bridge(scene, g, s, lo, hi, step, rng, deadline=t0 + time_limit if grow else None) \
                if flagged else None
            if bridge is not None or not flagged and not grow:
                roots.append(bridge[-1] if bridge is not None else g)
                ends.append(bridge[:-1][::-1] if bridge is not None else None)  # root side first, the goal last
                rows.append(int(gi))
        if roots:
            break
    if not roots:
        return _fail(t0, "goal: the sphere model collides near every goal and no exactly free way in was found",
                     n, scene=scene)
    roots_a = np.array(roots)
    r = float(reach) if reach is not None else REACH_FRACTION * float(np.linalg.norm(hi - lo))
    raw, iterations, nodes = _search.search(chk, s, roots_a, lo, hi, reach=r, step=step,
                                            time_limit=time_limit, seed=seed, t0=t0)
    if raw is None:
        return MotionPlan(False, np.zeros((0, n)), time.perf_counter() - t0, iterations,
                          f"no path found within the time limit ({time_limit:g} s)", nodes=nodes, resolution=step,
                          scene=scene)
    hit_root = int(np.argmin(np.abs(roots_a - raw[-1]).max(axis=1)))
    t1 = time.perf_counter()
    path = _search.simplify(chk, raw, step=step, seed=seed) if simplify else raw
    t2 = time.perf_counter()
    end = ends[hit_root]
    pieces = ([head] if head is not None else []) + [path] + ([end] if end is not None else [])
    raw_pieces = ([head] if head is not None else []) + [raw] + ([end] if end is not None else [])
    path, raw = np.concatenate(pieces), np.concatenate(raw_pieces)
    return MotionPlan(True, path, t1 - t0, iterations, "solved", simplify_time=t2 - t1,
                      initial_length=_search.length(raw), length=_search.length(path), raw_path=raw,
                      goal_index=rows[hit_root], nodes=nodes, resolution=step, scene=scene)


def _inside(qlim: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(k,) bool: rows of Q (k, n) within `qlim` (n, 2), limits included (``robot.within_limits``, tol 0)."""
    return np.all((Q >= qlim[:, 0]) & (Q <= qlim[:, 1]), axis=1)


def _sphere_hits(model: tuple, Q: np.ndarray) -> np.ndarray:
    """(k,) bool: the sphere model flags row i of Q (finite, (k, n)); ``scene.in_collision`` on one thread,
    without its argument checks (the rows are checked here already)."""
    from ..collision import _kernels as ck

    free = np.zeros(len(Q), dtype=np.bool_)
    ck.load().free_batch(model, np.ascontiguousarray(Q, dtype=np.float64), free)
    return ~free


class _LazyRng:
    """``np.random.default_rng(seed)``, made on first use."""

    def __init__(self, seed: int):
        self.seed, self.g = seed, None

    def uniform(self, *args, **kwargs):
        if self.g is None:
            self.g = np.random.default_rng(self.seed)
        return self.g.uniform(*args, **kwargs)


def _pairs(scene, q) -> str:
    try:
        pairs = scene.colliding_pairs(q)
    except Exception:  # noqa: BLE001 - the message only
        return "(pairs unknown)"
    return ", ".join(f"{a}-{b}" for a, b in pairs[:4]) or "(exact check)"
