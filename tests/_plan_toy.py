"""A joint-space toy checker for the planner machinery: axis-aligned boxes in q-space are obstacles.

``model = (lo (b, n), hi (b, n))``; a state is free when it lies in no box (closed boxes).
Independent of the sphere kernels so the RRT, the shortcutting and the time limit are tested alone.
"""

from __future__ import annotations

import numpy as np
import pytest

numba = pytest.importorskip("numba")


@numba.njit(nogil=True, cache=False)
def box_free(model, q):
    lo, hi = model
    for b in range(lo.shape[0]):
        inside = True
        for j in range(q.shape[0]):
            if q[j] < lo[b, j] or q[j] > hi[b, j]:
                inside = False
                break
        if inside:
            return False
    return True


@numba.njit(nogil=True, cache=False)
def box_motion_free(model, q0, q1, step):
    d = np.sqrt(np.sum((q1 - q0) ** 2))
    k = int(np.ceil(d / step)) + 1
    x = np.empty(q0.shape[0])
    for i in range(k):
        t = i / (k - 1) if k > 1 else 1.0
        for j in range(q0.shape[0]):
            x[j] = q0[j] + t * (q1[j] - q0[j])
        if not box_free(model, x):
            return False
    return True


def dense_free(model, path, step):
    """Numpy re-check of every segment at `step` (independent of the kernels)."""
    lo, hi = model
    for a, b in zip(path[:-1], path[1:]):
        k = int(np.ceil(np.linalg.norm(b - a) / step)) + 1
        s = np.linspace(0.0, 1.0, max(k, 2))[:, None]
        x = a + s * (b - a)
        inside = ((x[:, None, :] >= lo) & (x[:, None, :] <= hi)).all(-1).any(-1)
        if inside.any():
            return False
    return True
