"""The planner's Python side: tree buffers, the time limit, path extraction, shortcutting.

`search` runs the compiled RRT-Connect of ``plan/_kernels.py`` in chunks of iterations
(Numba code cannot read a clock, so the time limit is checked between chunks, sized to
take about 5 ms each), grows the tree buffers when they fill, and returns the raw path;
`simplify` shortcuts it. Both work on a `Checker`: the bound collision kernels (a scene)
or any pair of Numba functions ``cf(model, q)`` / ``mf(model, q0, q1, step)`` (tests).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

CHUNK_SECONDS = 0.005


@dataclass(frozen=True)
class Checker:
    """Validity functions and their model; ``cf is None`` means the bound collision kernels."""

    model: tuple
    cf: Any = None
    mf: Any = None

    def rrt(self, *args):
        from . import _loader

        if self.cf is None:
            return _loader.kernels().rrt(self.model, *args)
        return _loader.generic(self.cf, self.mf)["rrt"](self.model, *args)

    def shortcut(self, *args):
        from . import _loader

        if self.cf is None:
            return _loader.kernels().shortcut(self.model, *args)
        return _loader.generic(self.cf, self.mf)["shortcut"](self.model, *args)

    def extract(self, nodes, parent, info, out) -> int:
        from . import _loader

        return int(_loader._helpers().extract(nodes, parent, info, out))

    def state_free(self, q: np.ndarray) -> bool:
        from . import _loader

        if self.cf is None:
            return bool(_loader.kernels().state_ok(self.model, q))
        return bool(self.cf(self.model, q))

    def segment_free(self, q0: np.ndarray, q1: np.ndarray, step: float) -> bool:
        from . import _loader

        if self.cf is None:
            return bool(_loader.kernels().segment_ok(self.model, q0, q1, step))
        return bool(self.mf(self.model, q0, q1, step))

    def first_blocked(self, path: np.ndarray, step: float) -> int:
        """Index of the first segment of `path` whose interior collides (vertices known free), or -1."""
        from . import _loader

        path = np.ascontiguousarray(path, dtype=np.float64)
        if self.cf is None:
            return int(_loader.kernels().interiors_free(self.model, path, len(path), step))
        return next((i for i in range(len(path) - 1) if not self.mf(self.model, path[i], path[i + 1], step)), -1)

    def path_free(self, path: np.ndarray, step: float) -> bool:
        from . import _loader

        path = np.ascontiguousarray(path, dtype=np.float64)
        if self.cf is None:
            return bool(_loader.kernels().edges_free(self.model, path, len(path), step))
        return all(self.mf(self.model, path[i], path[i + 1], step) for i in range(len(path) - 1))


@functools.lru_cache(maxsize=4096)
def _seed_ints(seed: int, stream: int) -> tuple[int, int]:
    s = np.random.SeedSequence([seed, stream]).generate_state(2, dtype=np.uint64)
    return 1 + int(s[0]) % 2147483562, 1 + int(s[1]) % 2147483398


def seed_state(seed: int, stream: int) -> np.ndarray:
    """Two nonzero int64 states of the kernels' generator from `seed` (one stream per use).

    A fresh array each call (the kernels advance it in place); the two integers are memoised
    (``SeedSequence`` costs ~35 us a call and a plan makes three).
    """
    return np.array(_seed_ints(int(seed), int(stream)), dtype=np.int64)


LAZY = 8  # the search checks edges LAZY times coarser; the path it returns is then checked at full resolution
# (an edge that fails there is repaired by a local full-resolution detour, `_repair`; only when that fails is
# the whole search run again at full resolution): most tree edges never make it into a path.
# Development problems (90, 30 per MBM scenario, reach 0.6, load ~4): median 8.8 ms (1) -> 5.0 (4) -> 3.9 (8).
# With the certified edge checks (collision/_kernels.py) a full-resolution edge costs only ~1.5x its 8x coarser
# scan, but 8 still wins (102 MBM problems, min of 6-10 per problem, load 3-6, medians: 0.77-0.81 ms with 8,
# 0.84-0.90 with 1, 0.80-0.90 with 4): the search kernel's time doubles at 1, more than the re-check saves


def search(chk: Checker, start: np.ndarray, goals: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, reach: float,
           step: float, time_limit: float, seed: int, t0: float, lazy: int = LAZY):
    """RRT-Connect from `start` to any row of `goals`: ``(path or None, iterations, nodes)``.

    Every segment of a returned path has passed the check at `step` (both ends free).
    """
    for g in goals:  # a direct segment first (cheap, and what a shortcut would end with anyway)
        if chk.path_free(np.stack([start, g]), step):
            return np.stack([start, g]), 0, 1 + len(goals)
    its = nodes = 0
    if time.perf_counter() - t0 >= time_limit:
        return None, 0, 1 + len(goals)
    for coarse in ((lazy, 1) if lazy > 1 else (1,)):
        path, i, k = _rrt_connect(chk, start, goals, lo, hi, reach=reach, step=step * coarse,
                                  time_limit=time_limit, seed=seed, t0=t0)
        its, nodes = its + i, nodes + k
        if path is None:
            return None, its, nodes
        if coarse == 1:
            return path, its, nodes
        fixed, i, k = _repair(chk, path, lo, hi, reach=reach, step=step, time_limit=time_limit, seed=seed, t0=t0)
        its, nodes = its + i, nodes + k
        if fixed is not None:
            return fixed, its, nodes
    return None, its, nodes


REPAIR_ITERATIONS = 256  # per blocked edge of a lazily found path; beyond that the search runs again at full
# resolution. On 102 MBM problems the full-resolution check rejected 43 lazily found paths (an edge clipping
# a corner between two coarse states), and searching again cost 3-10x the first search


def _repair(chk: Checker, path: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, reach: float, step: float,
            time_limit: float, seed: int, t0: float):
    """`path` (its vertices free, edges checked coarsely) with every edge blocked at `step` replaced by a
    full-resolution RRT-Connect detour between its two ends, sampled in the edge's box widened by
    max(reach, edge length): ``(path or None, iterations, nodes)``; None when a detour is not found
    within REPAIR_ITERATIONS."""
    out, its, nodes, i, k = [path[:1]], 0, 0, 0, 0
    while True:
        j = chk.first_blocked(path[i:], step)
        if j < 0:
            out.append(path[i + 1:])
            return np.concatenate(out), its, nodes
        out.append(path[i + 1:i + j + 1])
        a, b = path[i + j], path[i + j + 1]
        margin = max(reach, float(np.linalg.norm(b - a)))
        box_lo = np.maximum(lo, np.minimum(a, b) - margin)
        box_hi = np.minimum(hi, np.maximum(a, b) + margin)
        sub, si, sk = _rrt_connect(chk, a, b[None], box_lo, box_hi, reach=reach, step=step, time_limit=time_limit,
                                   seed=seed, t0=t0, stream=2 + k, max_iterations=REPAIR_ITERATIONS)
        its, nodes, k = its + si, nodes + sk, k + 1
        if sub is None:
            return None, its, nodes
        out.append(sub[1:])
        i += j + 1


def _rrt_connect(chk: Checker, start: np.ndarray, goals: np.ndarray, lo: np.ndarray, hi: np.ndarray, *,
                 reach: float, step: float, time_limit: float, seed: int, t0: float, stream: int = 0,
                 max_iterations: int | None = None):
    n = start.shape[0]
    cap = max(1024, 2 * len(goals) + 2)
    nodes = np.empty((2, cap, n))
    parent = np.full((2, cap), -1, dtype=np.int64)
    count = np.array([1, len(goals)], dtype=np.int64)
    nodes[0, 0] = start
    nodes[1, :len(goals)] = goals
    cols = np.empty((2, n, cap))  # the same nodes transposed, for the kernel's vectorised nearest-node scan
    cols[0, :, 0] = start
    cols[1, :, :len(goals)] = goals.T
    info = np.zeros(4, dtype=np.int64)
    rng = seed_state(seed, stream)
    budget = 64 if max_iterations is None else min(64, max_iterations)
    while True:
        status = chk.rrt(nodes, cols, parent, count, lo, hi, rng, reach, step, budget, info)
        if status == 1:
            break
        if status == 2:  # full: double the buffers, keep going
            cap *= 2
            grown = np.empty((2, cap, n))
            grown[:, :nodes.shape[1]] = nodes
            gp = np.full((2, cap), -1, dtype=np.int64)
            gp[:, :parent.shape[1]] = parent
            gc = np.empty((2, n, cap))
            gc[:, :, :cols.shape[2]] = cols
            nodes, parent, cols = grown, gp, gc
        elapsed = time.perf_counter() - t0
        left = None if max_iterations is None else max_iterations - int(info[1])
        if elapsed >= time_limit or (left is not None and left <= 0):
            return None, int(info[1]), int(count.sum())
        per_iter = elapsed / max(int(info[1]), 1)
        budget = int(max(16, min(CHUNK_SECONDS, time_limit - elapsed) / max(per_iter, 1e-7)))
        if left is not None:
            budget = min(budget, left)
    out = np.empty((int(count.sum()), n))
    m = chk.extract(nodes, parent, info, out)
    return out[:m], int(info[1]), int(count.sum())


SHORTCUT_TRIES, SHORTCUT_PATIENCE = 16, 8  # random shortcuts after the vertex reduction: on MBM's Panda the
# reduction alone took the length to 0.57 of the raw path in ~1 ms, 200 tries to 0.55 in ~45 ms


def simplify(chk: Checker, path: np.ndarray, *, step: float, seed: int, tries: int = SHORTCUT_TRIES,
             patience: int = SHORTCUT_PATIENCE) -> np.ndarray:
    """Shortcut `path` (endpoints kept); every new segment passed the checker's motion test."""
    m, n = path.shape
    buf = np.empty((m + 2 * tries + 2, n))
    buf[:m] = path
    k = chk.shortcut(buf, m, step, seed_state(seed, 1), tries, patience)
    return buf[:k].copy()


def length(path: np.ndarray) -> float:
    """Joint-space length of the polygon `path` (Euclidean per segment)."""
    d = path[1:] - path[:-1]
    return float(np.sqrt((d * d).sum(axis=1)).sum())
