"""Forward kinematics on a compiled `Chain`: fk and fk_all, NumPy or Numba.

The NumPy reference lives in ``robot/chain.py`` (`fk_chain_numpy`); the
compiled kernels in ``robot/_kernels.py`` agree with it to 1e-12.

Backend choice (``backend="auto"``): Numba is optional (``pip install
kinchain[fast]``). Importing it and loading the cached kernels costs about
half a second, so a process that evaluates a few poses (the ``kinchain fk``
command) never pays for it. The kernels are loaded on `use_numba()`, when
Numba is already imported, for a batch of at least `NUMBA_MIN_BATCH`
configurations, or once the NumPy path has spent `NUMBA_AFTER_SECONDS` in
this process (so a long loop of single calls pays the load once, and at
most about twice what it would have cost without it); from then on every
call uses them. Batches of at least `PARALLEL_MIN_BATCH` configurations run
on all cores. Without Numba everything runs on the NumPy path.
``backend="numpy"`` or ``"numba"`` forces one. Both give the same poses to
1e-12. Until the kernels are loaded, a single configuration is evaluated by
the kernel code itself running in the interpreter on Python floats (several
times faster than NumPy's per-call overhead for one 4x4 chain).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from . import _kernels
from ._jit import run_split
from ._kernels import HEADER, REC
from .chain import Chain

__all__ = ["fk", "fk_all", "evaluate", "pack", "use_numba", "kernels",
           "NUMBA_MIN_BATCH", "NUMBA_AFTER_SECONDS", "PARALLEL_MIN_BATCH"]

NUMBA_MIN_BATCH = 10_000
NUMBA_AFTER_SECONDS = 0.25
PARALLEL_MIN_BATCH = 2048

# K: the loaded kernel module (False: Numba missing); spent: seconds the NumPy path has used so far
_state: dict = {"K": None, "spent": 0.0}


def use_numba() -> bool:
    """Load (compile or read from the disk cache) the Numba kernels now; False if Numba is missing.

    Examples
    --------
    >>> isinstance(use_numba(), bool)                                  # True where the `fast` extra is installed
    True
    """
    if _state["K"] is None:
        _state["K"] = _kernels.load() or False
    return bool(_state["K"])


def kernels():
    """The loaded kernel module (`robot._kernels`), or None when not loaded / Numba missing.

    Examples
    --------
    >>> K = kernels()
    >>> K is None or hasattr(K, "fk_batch")
    True
    """
    return _state["K"] or None


def pack(chain: Chain, qlim: np.ndarray | None = None) -> np.ndarray:
    """The chain (and optional (n, 2) joint limits) packed for the kernels; cached per chain without limits.

    Examples
    --------
    >>> from kinchain import models
    >>> chain = models.planar(2).chain
    >>> P = pack(chain)
    >>> P.dtype, P is pack(chain)                                      # cached per chain
    (dtype('float64'), True)
    """
    if qlim is not None:
        return _kernels.chain_arrays(chain, qlim)
    P = chain._cache.get("packed")
    if P is None:
        P = chain._cache["packed"] = _kernels.chain_arrays(chain)
    return P


def _pick(size: int, backend: str):
    if backend == "numpy":
        return None
    if backend not in ("auto", "numba"):
        raise ValueError(f"`backend` must be 'auto', 'numpy' or 'numba'; got {backend!r}.")
    K = _state["K"]
    if K is None:
        if (backend == "numba" or size >= NUMBA_MIN_BATCH or _state["spent"] > NUMBA_AFTER_SECONDS
                or "numba" in sys.modules):
            use_numba()
            K = _state["K"]
    if backend == "numba" and not K:
        raise ImportError("`backend='numba'` needs Numba: pip install 'kinchain[fast]'.")
    return K or None


_LISTS: dict[int, tuple[np.ndarray, list]] = {}


def _interpreted(P: np.ndarray, q: np.ndarray, all_frames: bool) -> tuple[np.ndarray, int]:
    """One configuration through the (not yet compiled) kernel code on Python floats."""
    hit = _LISTS.get(id(P))
    if hit is None or hit[0] is not P:
        if len(_LISTS) > 256:
            _LISTS.clear()
        hit = _LISTS[id(P)] = (P, P.tolist())
    Pl, ql = hit[1], q.tolist()
    out = np.empty((int(P[0]) + 1 if all_frames else 1, 4, 4))
    status = _kernels.check_q(Pl, ql)
    if status & 1:  # math.cos(inf) raises: NaN poses, as the other paths give
        out.fill(np.nan)
    else:
        _kernels.walk(Pl, ql, out)
    return (out if all_frames else out[0]), status


def _fixed_np(P: np.ndarray, o: int, kind: int, cols: list) -> list:
    """Columns of T @ F for the fixed transform at P[o:o + 12] (kind: 1 identity, 2 DH form, 0 general)."""
    x, y, z, p = cols
    if kind & 1:
        return cols
    if kind & 2:
        a, d, ca, sa = P[o + 3], P[o + 11], P[o + 5], P[o + 9]
        return [x, ca * y + sa * z, ca * z - sa * y, p + a * x + d * z]
    F = P[o:o + 12].reshape(3, 4)
    out = [x * F[0, j] + y * F[1, j] + z * F[2, j] for j in range(4)]
    out[3] += p
    return out


def _motion_np(P: np.ndarray, o: int, kind: int, v: np.ndarray, cols: list) -> list:
    """Columns of T @ M(v) for joint values v (...)."""
    x, y, z, p = cols
    ax, ay, az = P[o + 2], P[o + 3], P[o + 4]
    v = v[..., None]
    if kind & 1:
        return [x, y, z, p + v * (x * ax + y * ay + z * az)]
    c, s = np.cos(v), np.sin(v)
    if kind & 8:
        return [c * x + s * y, c * y - s * x, z, p]
    t = 1.0 - c
    M = ((t * ax * ax + c, t * ax * ay - s * az, t * ax * az + s * ay),
         (t * ax * ay + s * az, t * ay * ay + c, t * ay * az - s * ax),
         (t * ax * az - s * ay, t * ay * az + s * ax, t * az * az + c))
    return [x * M[0][j] + y * M[1][j] + z * M[2][j] for j in range(3)] + [p]


def _vectorized(P: np.ndarray, q: np.ndarray, all_frames: bool) -> np.ndarray:
    """The kernels' walk in vectorized NumPy: the columns of T are (..., 3) arrays; loops over joints only."""
    m, lead = int(P[0]), q.shape[:-1]
    cols = [np.broadcast_to(P[5 + j:17:4], lead + (3,)) for j in range(4)]
    if int(P[2]) & 1:
        v = q @ P[int(P[3]):int(P[4])].reshape(m, -1).T + P[HEADER + 1:HEADER + REC * m:REC]
    else:
        v = q + P[HEADER + 1:HEADER + REC * m:REC]
    frames = [cols]
    for i in range(m):
        o = HEADER + REC * i
        k = int(P[o])
        cols = _fixed_np(P, o + 5, ((k >> 1) & 1) | ((k >> 3) & 2), cols)
        cols = _motion_np(P, o, k, v[..., i], cols)
        frames.append(_fixed_np(P, o + 17, ((k >> 2) & 1) | ((k >> 4) & 2), cols))
        cols = frames[-1]
    frames[-1] = _fixed_np(P, 17, 1 if int(P[2]) & 4 else 0, cols)
    out = np.empty(lead + (len(frames) if all_frames else 1, 4, 4))
    for f, fcols in enumerate(frames if all_frames else frames[-1:]):
        for j in range(4):
            out[..., f, :3, j] = fcols[j]
    out[..., 3, :3], out[..., 3, 3] = 0.0, 1.0
    return out if all_frames else out[..., 0, :, :]


def _status_numpy(P: np.ndarray, q: np.ndarray) -> int:
    finite = np.isfinite(q)
    status = 0 if finite.all() else 1
    lim = P[int(P[4]):].reshape(-1, 2)
    if np.isfinite(lim).any() and np.any((q < lim[:, 0]) | (q > lim[:, 1])):
        status |= 2
    return status


def evaluate(P: np.ndarray, chain: Chain, q: np.ndarray, all_frames: bool = False,
             backend: str = "auto") -> tuple[np.ndarray, int]:
    """FK of validated float64 q (..., n) plus status bits (1: non-finite q, 2: q outside the packed limits).

    ``P = pack(chain, qlim)``. Returns ``(T, status)`` with T (..., 4, 4), or
    (..., m + 1, 4, 4) with ``all_frames``.

    Examples
    --------
    >>> from kinchain import models
    >>> arm = models.planar(2)
    >>> T, status = evaluate(pack(arm.chain, arm.qlim), arm.chain, np.array([0.0, np.pi / 2]))
    >>> T[:3, 3].round(12), status
    (array([1., 1., 0.]), 0)
    """
    lead = q.shape[:-1]
    size = math.prod(lead)
    K = _pick(size, backend)
    if K is None:
        t0 = time.perf_counter()
        if size == 1 and backend == "auto" and not _kernels.loaded():
            T, status = _interpreted(P, q.reshape(-1), all_frames)
            T = T.reshape(lead + T.shape)
        else:
            with np.errstate(invalid="ignore"):  # inf in q: NaN poses, reported by the status bits
                T, status = _vectorized(P, q, all_frames), _status_numpy(P, q)
        _state["spent"] += time.perf_counter() - t0
        return T, status
    F = chain.n_motions + 1 if all_frames else 1
    Q = np.ascontiguousarray(q.reshape(size, q.shape[-1]), dtype=np.float64)
    if not Q.flags.writeable:  # one compiled signature: C-contiguous, writeable float64
        Q = Q.copy()
    out = np.empty((size, F, 4, 4))
    status = 0
    for bits in run_split(lambda a, b: K.fk_batch(P, Q[a:b], out[a:b]), size, PARALLEL_MIN_BATCH // 2):
        status |= bits
    return out.reshape(lead + ((F, 4, 4) if all_frames else (4, 4))), status


def fk(chain: Chain, q: np.ndarray, *, backend: str = "auto") -> np.ndarray:
    """Tool pose (..., 4, 4) for validated float64 q (..., n); no limit or NaN checks.

    Examples
    --------
    >>> from kinchain.robot.chain import chain_from_dh
    >>> from kinchain.robot.link import Link
    >>> chain = chain_from_dh([Link(a=1.0), Link(a=1.0)], "standard")
    >>> fk(chain, np.array([0.0, 0.0]))[:3, 3]
    array([2., 0., 0.])
    """
    return evaluate(pack(chain), chain, q, False, backend)[0]


def fk_all(chain: Chain, q: np.ndarray, *, backend: str = "auto") -> np.ndarray:
    """Base and every link frame (..., m + 1, 4, 4) for validated float64 q (..., n).

    Examples
    --------
    >>> from kinchain import models
    >>> arm = models.planar(2)
    >>> fk_all(arm.chain, np.array([0.0, np.pi / 2]))[:, :3, 3].round(12)
    array([[0., 0., 0.],
           [1., 0., 0.],
           [1., 1., 0.]])
    """
    return evaluate(pack(chain), chain, q, True, backend)[0]
