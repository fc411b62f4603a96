"""The pure work of a map: grid, joint sampling, direction sets, and the chunk functions.

A chunk function takes (chunk index, task, robot) and returns integer counts and
maxima for that chunk only. It depends on nothing else (no globals, no engine),
so the local pool and Dask call the very same function and the reduction
(int64 sums, maxima, disjoint assignment) gives the same map for any engine,
number of workers or retries. Chunk i draws from
``np.random.SeedSequence(seed, spawn_key=(i,))``, which is exactly
``np.random.SeedSequence(seed).spawn(n)[i]`` for any n > i.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from .. import so3
from ..robot.fk import use_numba
from ..robot.jacobian import fk_manipulability
from ._scene import keep_free

# samples per inner FK block: bounds the memory of a chunk whatever its size
_BLOCK = 1 << 16
_BLOCK_DIRECTIONS = 1 << 13   # with direction bins the (block, K) score matrix must stay small


# -- geometry -------------------------------------------------------------------
def fibonacci_sphere(k: int) -> np.ndarray:
    """`k` near-uniform unit vectors (k, 3): the Fibonacci (golden-angle) sphere.

    Point j has z = 1 - (2 j + 1) / k and azimuth j * pi * (3 - sqrt(5)); every
    point stands for the same area 4 pi / k of the sphere.

    Examples
    --------
    >>> from kinchain import workspace
    >>> d = workspace.fibonacci_sphere(200)
    >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=1), 1.0)), float(d[0, 2])
    ((200, 3), True, 0.995)
    """
    j = np.arange(k, dtype=np.float64)
    z = 1.0 - (2.0 * j + 1.0) / k
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = j * (math.pi * (3.0 - math.sqrt(5.0)))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def frames_along(directions: np.ndarray, rolls: int) -> np.ndarray:
    """Rotations (k, rolls, 3, 3) whose z axis is ``directions[k]``, turned by 2 pi j / rolls about it.

    The roll-0 x axis is ``normalize(e x d)`` with e = (0, 0, 1), or e = (1, 0, 0)
    when ``|d_z| > 0.9``; y = z x x.
    """
    d = np.asarray(directions, dtype=np.float64)
    e = np.where(np.abs(d[:, 2:3]) > 0.9, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]])
    x = np.cross(e, d)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(d, x)
    R0 = np.stack([x, y, d], axis=-1)                        # columns x, y, z
    Rz = so3.rotz(2.0 * math.pi * np.arange(rolls) / rolls)  # (rolls, 3, 3)
    return R0[:, None] @ Rz[None]


@dataclass(frozen=True)
class Grid:
    origin: np.ndarray   # (3,) corner of voxel [0, 0, 0]
    voxel: float
    shape: tuple         # (nx, ny, nz)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def centres(self, flat: np.ndarray) -> np.ndarray:
        ijk = np.stack(np.unravel_index(flat, self.shape), axis=-1)
        return self.origin + (ijk + 0.5) * self.voxel

    def flat_index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(flat voxel index, inside mask) of points (N, 3)."""
        u = points - self.origin
        u *= 1.0 / self.voxel
        np.floor(u, out=u)
        ijk = u.astype(np.int64)
        nx, ny, nz = self.shape
        # a negative index viewed as uint64 is huge: one comparison per axis checks both ends
        inside = ((ijk[:, 0].view(np.uint64) < nx) & (ijk[:, 1].view(np.uint64) < ny)
                  & (ijk[:, 2].view(np.uint64) < nz))
        return ((ijk[:, 0] * ny + ijk[:, 1]) * nz + ijk[:, 2])[inside], inside


def reach(robot, q_lo: np.ndarray, q_hi: np.ndarray) -> float:
    """An upper bound of the tool's distance from the base origin (model unit).

    Sum of every fixed offset of the chain plus the largest travel of each
    prismatic joint motion (v = coupling q + qoffset, bounded by interval arithmetic).
    """
    ch = robot.chain
    L = (np.linalg.norm(ch.pre[:, :3, 3], axis=-1).sum() + np.linalg.norm(ch.post[:, :3, 3], axis=-1).sum()
         + np.linalg.norm(ch.tool[:3, 3]))
    C = np.eye(ch.n) if ch.coupling is None else ch.coupling
    top = np.maximum(C * q_lo, C * q_hi).sum(axis=1) + ch.qoffset
    bot = np.minimum(C * q_lo, C * q_hi).sum(axis=1) + ch.qoffset
    travel = np.maximum(np.abs(top), np.abs(bot))
    return float(L + travel[ch.prismatic].sum())


def make_grid(robot, voxel: float, bounds, q_lo, q_hi) -> Grid:
    """Bounds given: the box from its lower corner, rounded up to whole voxels.
    None: a cube around the base origin covering `reach`, the origin at a voxel centre."""
    if bounds is None:
        c = robot.chain.base[:3, 3]
        k = max(0, math.ceil(reach(robot, q_lo, q_hi) / voxel - 0.5))
        return Grid(c - (k + 0.5) * voxel, voxel, (2 * k + 1,) * 3)
    lo, hi = bounds[:, 0], bounds[:, 1]
    shape = tuple(int(max(1, math.ceil((h - a) / voxel - 1e-9))) for a, h in zip(lo, hi))
    return Grid(lo.copy(), voxel, shape)


def sampling_range(robot, bounds) -> tuple[np.ndarray, np.ndarray]:
    """Per joint [lo, hi) as `robot.random_q` draws; unlimited prismatic joints need `bounds`."""
    lo, hi = robot.qlim[:, 0].copy(), robot.qlim[:, 1].copy()
    rev = np.asarray(robot.revolute, dtype=bool)
    open_p = ~rev & ~(np.isfinite(lo) & np.isfinite(hi))
    if np.any(open_p):
        names = ", ".join(nm for nm, o in zip(robot.joint_names, open_p) if o)
        if bounds is None:
            raise ValueError(f"prismatic joint(s) {names} of {robot.name or 'the robot'} have no (finite) qlim; "
                             "give `bounds` (the map's box) or joint limits.")
        # any travel beyond the box's farthest corner plus every fixed offset puts the tool outside it
        base = robot.chain.base[:3, 3]
        corners = np.stack(np.meshgrid(*bounds, indexing="ij"), axis=-1).reshape(-1, 3)
        fixed = reach(robot, np.where(open_p, 0.0, np.nan_to_num(lo)), np.where(open_p, 0.0, np.nan_to_num(hi)))
        D = float(np.max(np.linalg.norm(corners - base, axis=-1))) + fixed
        lo = np.where(open_p & ~np.isfinite(lo), -D, lo)
        hi = np.where(open_p & ~np.isfinite(hi), D, hi)
    both = rev & ~np.isfinite(lo) & ~np.isfinite(hi)
    lo, hi = np.where(both, -np.pi, lo), np.where(both, np.pi, hi)
    lo = np.where(np.isfinite(lo), lo, hi - 2 * np.pi)
    hi = np.where(np.isfinite(hi), hi, lo + 2 * np.pi)
    return lo, hi


# -- tasks ------------------------------------------------------------------------
@dataclass(frozen=True)
class ReachTask:
    grid: Grid
    q_lo: np.ndarray
    q_hi: np.ndarray
    samples: int
    chunk: int
    seed: int
    directions: np.ndarray | None   # (K, 3) or None
    manipulability: bool

    @property
    def nchunks(self) -> int:
        return -(-self.samples // self.chunk)

    def size(self, i: int) -> int:
        return min(self.chunk, self.samples - i * self.chunk)


@dataclass(frozen=True)
class CapabilityTask:
    grid: Grid
    voxels: np.ndarray        # flat indices of the voxels to try, increasing
    per_chunk: int            # voxels per chunk
    seed: int
    directions: np.ndarray    # (K, 3)
    rolls: int
    method: str               # "ik_all" or "ik"
    ik_options: tuple         # sorted (key, value) pairs for robot.ik
    free: tuple | None = None  # 7-joint arms with method "ik_all": the swept values of the free joint
    scene: object = None       # count only solutions free in this scene (duck-typed kinchain.collision.Scene)

    @property
    def nchunks(self) -> int:
        return -(-len(self.voxels) // self.per_chunk)

    def size(self, i: int) -> int:
        """IK problems in chunk i."""
        v = min(self.per_chunk, len(self.voxels) - i * self.per_chunk)
        return v * len(self.directions) * self.rolls


def chunk_rng(seed: int, i: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))


def one_thread() -> None:
    """On a pool or Dask worker: one Numba thread per process (the engine supplies the parallelism)."""
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.set_num_threads(1)


# -- chunk functions (module level: Dask pickles them by reference) -----------------
def reach_chunk(i: int, task: ReachTask, robot, single_thread: bool = False) -> dict:
    """Counts (and maxima) of chunk i, sparse: flat voxel indices with their values."""
    if single_thread:
        one_thread()
    use_numba()        # the compiled FK in every process (where installed): the same numbers on every engine
    rng = chunk_rng(task.seed, i)
    grid, n_total = task.grid, task.size(i)
    counts = np.zeros(grid.size, np.int64)
    mmax = np.full(grid.size, -np.inf) if task.manipulability else None
    dkeys = []
    block = _BLOCK if task.directions is None else _BLOCK_DIRECTIONS
    span = task.q_hi - task.q_lo
    buf = np.empty((min(block, n_total), robot.n))
    for start in range(0, n_total, block):
        q = buf[:min(block, n_total - start)]
        rng.random(out=q)          # in place, the same numbers as rng.uniform(q_lo, q_hi)
        q *= span
        q += task.q_lo
        if mmax is None:
            T = robot.fk(q)
        else:              # pose and manipulability in one compiled pass (q is within the limits)
            T, w = fk_manipulability(robot.chain, q)
        flat, inside = grid.flat_index(T[:, :3, 3])
        counts += np.bincount(flat, minlength=grid.size)
        if mmax is not None:
            np.maximum.at(mmax, flat, w[inside])
        if task.directions is not None:
            k = np.argmax(T[inside, :3, 2] @ task.directions.T, axis=-1)
            dkeys.append(flat * len(task.directions) + k)
    nz = np.flatnonzero(counts)
    out = {"flat": nz, "counts": counts[nz]}
    if mmax is not None:
        out["mmax"] = mmax[nz]
    if task.directions is not None:
        keys, dcount = np.unique(np.concatenate(dkeys) if dkeys else np.zeros(0, np.int64), return_counts=True)
        out["dkeys"], out["dcounts"] = keys, dcount.astype(np.int64)
    return out


def capability_poses(task: CapabilityTask, flat: np.ndarray) -> np.ndarray:
    """Target poses (V, K, rolls, 4, 4) at the centres of voxels `flat`."""
    R = frames_along(task.directions, task.rolls)            # (K, r, 3, 3)
    p = task.grid.centres(flat)                              # (V, 3)
    T = np.zeros((len(flat),) + R.shape[:2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p[:, None, None, :]
    T[..., 3, 3] = 1.0
    return T


def capability_chunk(i: int, task: CapabilityTask, robot, single_thread: bool = False) -> dict:
    """Solved rolls per (voxel, direction) of chunk i's voxels."""
    if single_thread:
        one_thread()
    flat = task.voxels[i * task.per_chunk:(i + 1) * task.per_chunk]
    T = capability_poses(task, flat)
    K, r = len(task.directions), task.rolls
    Tf = T.reshape(-1, 4, 4)
    if task.method == "ik_all" and task.free is not None:   # 7 joints: a sweep over the self-motion
        sol = robot.ik_all(Tf[:, None], free=np.asarray(task.free))
        ok = np.any(keep_free(sol.within_limits, sol.q, task.scene), axis=(-2, -1))
    elif task.method == "ik_all":
        sol = robot.ik_all(Tf)
        ok = np.any(keep_free(sol.within_limits, sol.q, task.scene), axis=-1)
    else:
        opts = dict(task.ik_options)
        opts.setdefault("rng", chunk_rng(task.seed, i))
        opts.setdefault("progress", False)
        res = robot.ik(Tf, **opts)
        ok = keep_free(np.asarray(res.success), np.asarray(res.q), task.scene)
    solved = ok.reshape(len(flat), K, r).sum(axis=-1).astype(np.int32)
    return {"flat": flat, "solved": solved}
