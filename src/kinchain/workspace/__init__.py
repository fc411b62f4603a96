"""Where can the arm reach, and with which orientations: reachability and capability maps.

`reachability` samples joint values uniformly within the limits and counts the
tool positions per voxel (FK mode); `capability` is Zacharias' capability map
(IK mode: per voxel centre, poses whose tool z axis runs along each of
`directions` near-uniform unit vectors, `rolls` rotations about it); and
`base_placement` scores base poses on a floor grid for target poses with a
capability map. The work is split into chunks whose results depend only on the
parameters and the seed, run in this process, on a local process pool, or as
Dask tasks (``client=``, extra ``dask``): the map is identical in every case.
See docs/workspace.md for the definitions, pictures, speed and cluster use.
"""

from __future__ import annotations

import functools
import json
import numbers
import os
import time
import warnings
from typing import Any, Callable, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

from .._checks import check_positive
from . import _chunks, _engine
from ._maps import CapabilityMap, WorkspaceMap, chain_hash
from ._placement import BasePlacement, base_placement
from ._scene import check_scene

__all__ = [
    "BasePlacement",
    "CapabilityMap",
    "WorkspaceMap",
    "base_placement",
    "capability",
    "fibonacci_sphere",
    "reachability",
]

fibonacci_sphere = _chunks.fibonacci_sphere
SAVE_EVERY = 30.0   # seconds between partial writes of the output file during a run


def _count(value, name: str, *, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"`{name}` must be an int >= {minimum}; got {value!r}.")
    return int(value)


def _bounds(bounds) -> np.ndarray | None:
    if bounds is None:
        return None
    b = np.asarray(bounds, dtype=np.float64)
    if b.shape != (3, 2) or not np.all(np.isfinite(b)) or np.any(b[:, 0] >= b[:, 1]):
        raise ValueError("`bounds` must be [[xmin, xmax], [ymin, ymax], [zmin, zmax]], finite, min < max; "
                         f"got {np.asarray(bounds).tolist()}.")
    return b


def _version() -> str:
    from .. import __version__
    return __version__


def _same(a: dict, b: dict) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(json.loads(json.dumps(b)), sort_keys=True)


class _Run:
    """Reduce chunk results into arrays; write partial files; resume from them."""

    def __init__(self, cls, robot, params, nchunks, arrays, path, resume):
        self.cls, self.robot, self.params, self.arrays = cls, robot, params, arrays
        self.done = np.zeros(nchunks, bool)
        self.path, self.last = (None if path is None else os.fspath(path)), time.monotonic()
        self.finished = None
        if resume and self.path is not None and os.path.exists(self.path):
            old = cls.load(self.path, robot=robot, partial=True)
            if not _same(old.params, params) or old.done.size != nchunks:
                raise ValueError(f"{self.path} was made with other parameters ({old.params}); "
                                 "remove it or pass the same parameters to resume.")
            if old.complete:
                self.finished = old
            self.done = old.done.copy()
            for k in arrays:
                arrays[k] = np.array(getattr(old, k))

    def todo(self):
        return np.flatnonzero(~self.done).tolist()

    def mark(self, i, make) -> None:
        self.done[i] = True
        if self.path is not None and time.monotonic() - self.last > SAVE_EVERY:
            make().save(self.path)
            self.last = time.monotonic()

    def execute(self, fn, task, make, **engine):
        if self.finished is not None:
            return self.finished
        try:
            _engine.run(fn, task, self.robot, self.todo(), engine.pop("collect"), **engine)
        except BaseException:
            if self.path is not None and self.done.any():
                make().save(self.path)     # keep what is done: resume=True continues from here
            raise
        result = make()
        if self.path is not None:
            result.save(self.path)
        return result


REMOVAL = "0.4.0"   # kinchain version that drops the positional `voxel` of the 0.2 signatures

_F = TypeVar("_F", bound=Callable[..., Any])


def _voxel_keyword(before: tuple[str, ...]) -> Callable[[_F], _F]:
    """Let the old positional `voxel` (after `before`) through with a DeprecationWarning naming `REMOVAL`.

    `reachability(robot, samples, voxel)` and `capability(robot, voxel)` put their one common
    parameter at different places; both now take it as a keyword (``voxel=``).
    """
    def wrap(fn: _F) -> _F:
        name = fn.__name__
        shown = ", ".join(("robot",) + before)

        @functools.wraps(fn)
        def call(robot, *args, **kwargs):
            if len(args) > len(before):
                if len(args) > len(before) + 1:
                    raise TypeError(f"{name}() takes at most {len(before) + 2} positional arguments "
                                    f"({shown}, voxel); got {len(args) + 1}.")
                if "voxel" in kwargs:
                    raise TypeError(f"{name}() got `voxel` both positionally and as a keyword.")
                kwargs["voxel"] = args[-1]
                args = args[:-1]
                warnings.warn(f"{name}({shown}, voxel): pass `voxel` as a keyword ({name}({shown}, "
                              f"voxel={kwargs['voxel']!r})); the positional form is deprecated and will be "
                              f"removed in kinchain {REMOVAL}.", DeprecationWarning, stacklevel=2)
            return fn(robot, *args, **kwargs)

        return cast(_F, call)
    return wrap


@_voxel_keyword(("samples",))
def reachability(robot, samples: int = 10**7, *, voxel: float = 0.05, bounds: ArrayLike | None = None,
                 seed: int = 0, directions: int = 0, chunk: int | None = None, client=None, progress=None,
                 manipulability: bool = True, workers: int | None = None, path=None,
                 resume: bool = False, connect_timeout: float = 10.0) -> WorkspaceMap:
    """Reachable workspace by FK sampling: tool positions counted per voxel.

    Parameters
    ----------
    robot : SerialRobot
    samples : int
        Joint configurations, uniform within `robot.qlim` (unlimited revolute
        joints: [-pi, pi]; an unlimited prismatic joint needs `bounds`).
        Memory is bounded by the chunk, never by `samples`.
    voxel : float
        Voxel edge (model unit), keyword-only as in `capability` (the 0.2
        positional form ``reachability(robot, samples, voxel)`` still works
        with a DeprecationWarning until kinchain 0.4.0).
    bounds : array_like, shape (3, 2), optional
        ``[[xmin, xmax], [ymin, ymax], [zmin, zmax]]`` in the base frame,
        rounded up to whole voxels from the lower corner. None: a cube around
        the base origin holding the arm's reach, the origin at a voxel centre.
    seed : int
        Chunk i draws from ``np.random.SeedSequence(seed).spawn(n)[i]``.
    directions : int
        K > 0 also counts the tool's z axis in K Fibonacci-sphere bins per voxel.
    chunk : int, optional
        Samples per task (part of the parameters: it fixes the random streams).
        Default 2**19 with `manipulability`, 2**22 without.
    client : dask.distributed.Client or str, optional
        Run the chunks as Dask tasks (a scheduler address connects for this run).
        None runs on this machine.
    progress : bool, optional
        tqdm bar; None shows one on a terminal for >= 10**6 samples.
    manipulability : bool, default True
        Keep the largest `robot.manipulability(q)` per voxel (computed in the
        same compiled pass as the pose: about half the FK throughput; False
        leaves `manipulability_max` NaN).
    workers : int, optional
        None (default): the chunks run on threads of this process, one per
        core, over the compiled ``nogil`` kernels; no second process starts,
        so a script needs no ``if __name__ == "__main__":`` guard. 1: one
        chunk after the other in this process. N > 1: a pool of N spawned
        processes (then the calling script needs that guard).
    path : str or path-like, optional
        Output .npz, also written during the run (every 30 s) with the chunks done so far.
    resume : bool
        Continue from the partial `path` of an interrupted run (same parameters).
    connect_timeout : float
        Seconds to wait for a scheduler given by address (then ConnectionError).

    Returns
    -------
    WorkspaceMap

    Examples
    --------
    >>> from kinchain import models, workspace
    >>> arm = models.planar(2, lengths=[1.0, 0.5])
    >>> m = workspace.reachability(arm, 20_000, voxel=0.25, manipulability=False, workers=1)
    >>> m.shape, bool(m.reachable[m.index_of([1.2, 0.0, 0.0])[0], m.index_of([1.2, 0.0, 0.0])[1], 6])
    ((13, 13, 13), True)
    >>> int(m.counts.sum())
    20000
    """
    samples = _count(samples, "samples")
    voxel = check_positive(voxel, "voxel")
    b = _bounds(bounds)
    seed = _count(seed, "seed", minimum=0)
    k = _count(directions, "directions", minimum=0)
    chunk = (2**19 if manipulability else 2**22) if chunk is None else _count(chunk, "chunk")
    q_lo, q_hi = _chunks.sampling_range(robot, b)
    grid = _chunks.make_grid(robot, voxel, b, q_lo, q_hi)
    dirs = _chunks.fibonacci_sphere(k) if k else None
    task = _chunks.ReachTask(grid, q_lo, q_hi, samples, chunk, seed, dirs, bool(manipulability))
    params = {"kind": "reachability", "unit": robot.unit, "samples": samples, "voxel": voxel,
              "bounds": None if b is None else b.tolist(), "seed": seed, "directions": k, "chunk": chunk,
              "manipulability": bool(manipulability), "shape": list(grid.shape), "origin": grid.origin.tolist()}
    arrays: dict[str, Any] = {"counts": np.zeros(grid.shape, np.int64),
              "manipulability_max": np.full(grid.shape, -np.inf if manipulability else np.nan),
              "direction_counts": np.zeros(grid.shape + (k,), np.int64) if k else None}
    run = _Run(WorkspaceMap, robot, params, task.nchunks, arrays, path, resume)
    counts, mmax, dcounts = arrays["counts"].reshape(-1), arrays["manipulability_max"].reshape(-1), None
    if k:
        dcounts = arrays["direction_counts"].reshape(-1)

    def collect(i, res):
        counts[res["flat"]] += res["counts"]
        if "mmax" in res:
            np.maximum.at(mmax, res["flat"], res["mmax"])
        if dcounts is not None:
            dcounts[res["dkeys"]] += res["dcounts"]
        run.mark(i, make)

    def make():
        return WorkspaceMap(origin=grid.origin.copy(), voxel=voxel, robot_name=robot.name, chain_hash=chain_hash(robot),
                            params=params, seed=seed, version=_version(), done=run.done.copy(),
                            counts=arrays["counts"].copy(), manipulability_max=arrays["manipulability_max"].copy(),
                            direction_counts=None if not k else arrays["direction_counts"].copy(), directions=dirs)

    return run.execute(_chunks.reach_chunk, task, make, collect=collect, client=client, workers=workers,
                       progress=progress, unit="sample", desc="reachability", connect_timeout=connect_timeout)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """Grow a 3-D bool mask by one voxel (26-neighbourhood)."""
    p = np.pad(mask, 1)
    out = np.zeros_like(mask)
    nx, ny, nz = mask.shape
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                out |= p[dx:dx + nx, dy:dy + ny, dz:dz + nz]
    return out


def _method(robot, method):
    if method is not None:
        if method not in ("ik_all", "ik"):
            raise ValueError(f"`method` must be 'ik_all' or 'ik'; got {method!r}.")
        return method
    if robot.n > 7:
        return "ik"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot.ik_all(robot.fk(np.zeros(robot.n)))
    except NotImplementedError:
        return "ik"
    return "ik_all"


def _free_values(robot, method, count):
    """The swept values of a 7-joint arm's free joint for method "ik_all" (None otherwise)."""
    if method != "ik_all" or robot.n != 7:
        return None
    from ..ik import analytic

    j = analytic.default_free_joint(robot.chain)
    lo, hi = robot.qlim[j]
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return tuple(np.linspace(-np.pi, np.pi, count, endpoint=False).tolist())
    return tuple(np.linspace(lo, hi, count).tolist())


@_voxel_keyword(())
def capability(robot, *, voxel: float = 0.05, directions: int = 200, rolls: int = 12,
               bounds: ArrayLike | None = None, seed: int = 0, client=None, progress=None, chunk: int | None = None,
               envelope: int = 10**6, method: str | None = None, ik_options: dict | None = None,
               workers: int | None = None, path=None, resume: bool = False,
               connect_timeout: float = 10.0, free_samples: int = 32, scene=None) -> CapabilityMap:
    """Zacharias' capability map: per voxel centre, the share of `directions` x `rolls` poses IK solves.

    Direction k is ``fibonacci_sphere(directions)[k]``; its poses have the tool
    z axis along it, rolled by 2 pi j / rolls (j = 0 .. rolls - 1) about it
    (docs/workspace.md gives the frame). Chains with a closed form use
    `robot.ik_all` (a pose counts as solved when a solution is valid and within
    the limits), others batched `robot.ik` (FK-verified, within limits).
    7-joint arms with a closed form (Panda, iiwa: `robot.ik_all(T, free=...)`)
    sweep their free joint over `free_samples` evenly spread values within its
    limits: a pose counts as solved when one of them gives a valid in-limit
    solution (a lower bound, as numerical IK's map is, at a small fraction of
    its cost). Voxels outside the FK envelope (`reachability` with `envelope` samples,
    dilated by one voxel) are not tried.

    Parameters
    ----------
    robot : SerialRobot
    voxel : float
        Voxel edge (model unit), keyword-only as in `reachability` (the 0.2
        positional form ``capability(robot, voxel)`` still works with a
        DeprecationWarning until kinchain 0.4.0).
    directions, rolls : int
        K tool z axes per voxel, rotations about each.
    bounds, seed, client, progress, workers, path, resume, connect_timeout
        As for `reachability` (the envelope uses the same seed).
    chunk : int, optional
        IK problems per task, rounded down to whole voxels (default 2**17 for
        `ik_all`, 2**12 for `ik`).
    envelope : int
        FK samples of the envelope (10**6).
    method : {"ik_all", "ik"}, optional
        Default `ik_all` when the chain has a closed form (6 joints or fewer, or
        7 joints with one held: swept, see `free_samples`).
    free_samples : int
        7-joint arms with ``method="ik_all"``: values of the free joint
        (``robot.ik_all``'s default one) tried per pose, endpoints of its limits
        included ([-pi, pi) when unlimited). One pose then costs `free_samples`
        closed-form problems; ``ik_tried`` still counts poses.
    ik_options : dict, optional
        Keywords for `robot.ik` (e.g. ``{"restarts": 20}``); its random restarts
        draw from the chunk's seed.
    scene : kinchain.collision.Scene, optional
        Count only solutions free in this scene (its obstacles in the robot's
        base frame): a pose is solved when one of its in-limit solutions passes
        ``scene.in_collision`` (the conservative sphere tier: never a colliding
        solution, possibly fewer free ones than the exact geometry allows). The
        scene must be built on `robot`; a fingerprint of its obstacles is part
        of the map's parameters (so `resume` refuses another scene).

    Returns
    -------
    CapabilityMap

    Examples
    --------
    >>> from kinchain import models, workspace
    >>> c = workspace.capability(models.puma560(), voxel=0.3, directions=8, rolls=2, envelope=20_000, workers=1)
    >>> c.method, c.index.shape, bool(0.0 <= c.index.min() and c.index.max() <= 1.0)
    ('ik_all', (7, 7, 7), True)
    >>> c.ik_tried == int(c.tried.sum()) * 16, c.ik_solved == int(c.solved.sum())
    (True, True)
    """
    voxel = check_positive(voxel, "voxel")
    k = _count(directions, "directions")
    r = _count(rolls, "rolls")
    seed = _count(seed, "seed", minimum=0)
    envelope = _count(envelope, "envelope")
    b = _bounds(bounds)
    method = _method(robot, method)
    opts = dict(ik_options or {})
    bad = sorted(set(opts) & {"rng", "progress", "degrees"})
    if bad:
        raise ValueError(f"`ik_options` may not set {', '.join(bad)} (the map seeds each chunk itself).")
    free = _free_values(robot, method, _count(free_samples, "free_samples"))
    scene_id = check_scene(scene, robot)
    if chunk is None:
        chunk = 2**12 if method == "ik" else 2**17 if free is None else max(2**18 // len(free), 1)
    else:
        chunk = _count(chunk, "chunk")
    own = False
    if client is not None:
        client, own = _engine.connect(client, connect_timeout)
    try:
        env = reachability(robot, envelope, voxel=voxel, bounds=b, seed=seed, manipulability=False, client=client,
                           workers=workers, progress=False)
        tried = _dilate(env.reachable)
        grid = _chunks.Grid(env.origin, voxel, env.shape)
        task = _chunks.CapabilityTask(grid, np.flatnonzero(tried), max(1, chunk // (k * r)), seed,
                                      _chunks.fibonacci_sphere(k), r, method, tuple(sorted(opts.items())), free,
                                      scene)
        params = {"kind": "capability", "unit": robot.unit, "voxel": voxel, "directions": k, "rolls": r,
                  "bounds": None if b is None else b.tolist(), "seed": seed, "chunk": chunk, "envelope": envelope,
                  "method": method, "ik_options": opts, "shape": list(grid.shape), "origin": grid.origin.tolist()}
        if free is not None:
            params["free_samples"] = len(free)
        if scene_id is not None:
            params["scene"] = scene_id
        arrays: dict[str, Any] = {"solved": np.zeros(grid.shape + (k,), np.int32)}
        run = _Run(CapabilityMap, robot, params, max(task.nchunks, 1), arrays, path, resume)
        if task.nchunks == 0:
            run.done[:] = True
        solved = arrays["solved"].reshape(-1, k)

        def collect(i, res):
            solved[res["flat"]] = res["solved"]
            run.mark(i, make)

        def make():
            return CapabilityMap(origin=grid.origin.copy(), voxel=voxel, robot_name=robot.name,
                                 chain_hash=chain_hash(robot), params=params, seed=seed, version=_version(),
                                 done=run.done.copy(), solved=arrays["solved"].copy(), tried=tried,
                                 directions=task.directions, rolls=r)

        return run.execute(_chunks.capability_chunk, task, make, collect=collect, client=client, workers=workers,
                           progress=progress, unit="pose", desc="capability")
    finally:
        if own:
            client.close()
