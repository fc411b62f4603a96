"""Geometric Jacobian of a compiled `Chain`, manipulability, condition and a singularity test.

Rows are ``[vx, vy, vz, wx, wy, wz]``: the linear velocity of the tool point and
the angular velocity of the tool frame. ``frame="base"`` expresses both in the
frame `fk` returns poses in (base-frame coordinates, the chain's ``base``
transform included); ``frame="tool"`` rotates both into the tool frame
(``J_tool = blockdiag(R^T, R^T) J_base`` with R the tool orientation).

For joint motion ``i`` with unit axis ``z_i`` (base coordinates) through the
point ``o_i``: a revolute column is ``[z_i x (p_tool - o_i), z_i]``, a prismatic
one ``[z_i, 0]``. With a `coupling` matrix C (mimic joints) the Jacobian with
respect to the independent variables is ``J_motions @ C``.

The compiled kernel (``_jac_kernels``, numba) is used when numba is installed;
the NumPy path gives the same numbers and is the fallback. `fk_manipulability`
(``robot.manipulability``, workspace maps) runs the FK kernels' one-pass
``fk_manip_batch`` instead: pose, Jacobian columns and the QR's diagonal per
configuration at about twice the cost of FK, against 30-50x for an SVD per sample.
"""

from __future__ import annotations

import weakref

import numpy as np

from . import fk as _fk
from ._jit import run_split
from .chain import Chain, joint_motion

__all__ = ["jacobian", "fk_jacobian_numpy", "fk_manipulability", "singular_values", "manipulability", "condition",
           "is_singular", "packed"]

_PACKED: "weakref.WeakKeyDictionary[Chain, np.ndarray]" = weakref.WeakKeyDictionary()
_K: list = [None]  # the compiled kernel module, False without numba
BATCH_PARALLEL = 64  # batches at least this large are split over threads (nogil kernel)


def packed(chain: Chain):
    """(kernels, P): the numba kernel namespace (None without numba) and the packed chain.

    Examples
    --------
    >>> from kinchain import models
    >>> K, P = packed(models.planar(2).chain)
    >>> (K is None) == (P is None)                                     # both None without Numba
    True
    """
    K = _K[0]
    if K is None:
        from . import _jac_kernels
        K = _K[0] = _jac_kernels.kernels() or False
    if K is False:
        return None, None
    P = _PACKED.get(chain)
    if P is None:
        P = _PACKED[chain] = K.pack_chain(chain)  # type: ignore[union-attr]  # K is the module here
    return K, P


def jacobian(chain: Chain, q: np.ndarray, frame: str = "base", *, backend: str | None = None) -> np.ndarray:
    """Geometric Jacobian (..., 6, n) for validated q (..., n); `frame` is "base" or "tool".

    Examples
    --------
    >>> from kinchain import models
    >>> J = jacobian(models.planar(2).chain, np.array([0.0, np.pi / 2]))
    >>> J[[0, 1, 5]].round(12)                                          # vx, vy, wz rows of the planar 2R
    array([[-1., -1.],
           [ 1.,  0.],
           [ 1.,  1.]])
    """
    tool = frame == "tool"
    K, P = packed(chain) if backend != "numpy" else (None, None)
    if K is None:
        return _jacobian_numpy(chain, q, tool)
    if not q.flags.writeable:  # one compiled signature: writeable float64 (robot.configs values are frozen)
        q = q.copy()
    if q.ndim == 1:
        return K.jac_one(P, np.ascontiguousarray(q), tool)
    flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]))
    out = np.empty((flat.shape[0], 6, chain.n))
    if flat.shape[0] >= BATCH_PARALLEL:
        run_split(lambda a, b: K.jac_batch(P, flat[a:b], tool, out[a:b]), flat.shape[0], BATCH_PARALLEL // 2)
    else:
        for k in range(flat.shape[0]):  # tiny batches: the serial kernel has no thread start-up
            out[k] = K.jac_one(P, flat[k], tool)
    return out.reshape(q.shape[:-1] + (6, chain.n))


def fk_jacobian_numpy(chain: Chain, q: np.ndarray):
    """NumPy reference: (T_base_tool (..., 4, 4), J_base (..., 6, n)); loops over joints only.

    Examples
    --------
    >>> from kinchain import models
    >>> chain = models.planar(2).chain
    >>> T, J = fk_jacobian_numpy(chain, np.array([0.0, np.pi / 2]))
    >>> T[:3, 3].round(12), bool(np.allclose(J, jacobian(chain, np.array([0.0, np.pi / 2]))))
    (array([1., 1., 0.]), True)
    """
    v = chain.joint_values(q)
    T = np.broadcast_to(chain.base, q.shape[:-1] + (4, 4))
    m = chain.n_motions
    Z = np.empty(q.shape[:-1] + (m, 3))
    O = np.empty(q.shape[:-1] + (m, 3))
    for i in range(m):
        F = T @ chain.pre[i]
        Z[..., i, :] = F[..., :3, :3] @ chain.axis[i]
        O[..., i, :] = F[..., :3, 3]
        T = F @ joint_motion(chain.axis[i], bool(chain.prismatic[i]), v[..., i]) @ chain.post[i]
    T = T @ chain.tool
    p = T[..., None, :3, 3]
    lin = np.where(chain.prismatic[:, None], Z, np.cross(Z, p - O))
    ang = np.where(chain.prismatic[:, None], 0.0, Z)
    J = np.concatenate([np.swapaxes(lin, -1, -2), np.swapaxes(ang, -1, -2)], axis=-2)
    if chain.coupling is not None:
        J = J @ chain.coupling
    return T, J


def fk_manipulability(chain: Chain, q: np.ndarray, mask=None, *,
                      backend: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """(T_base_tool (..., 4, 4), manipulability (...)) for validated q (..., n), in one pass per configuration.

    `mask` (6 bools or None: every row) selects the task rows as in `manipulability`. With the
    FK kernels loaded (the rules of `robot/fk.py`: big batches, Numba already imported) each
    configuration is one compiled walk that also collects the Jacobian's columns and
    multiplies the diagonal of their Householder QR; otherwise NumPy (`fk_jacobian_numpy`
    and the SVD). Both give the product of the singular values.

    Examples
    --------
    >>> from kinchain import models
    >>> T, w = fk_manipulability(models.planar(2).chain, np.array([[0.0, np.pi / 2], [0.0, 0.0]]),
    ...                          [1, 1, 0, 0, 0, 0])
    >>> T[:, :2, 3].round(12) + 0.0, w.round(12) + 0.0                  # a1 a2 |sin q2| in the plane
    (array([[1., 1.],
           [2., 0.]]), array([1., 0.]))
    """
    rows = np.arange(6) if mask is None else np.flatnonzero(np.asarray(mask, dtype=bool))
    lead = q.shape[:-1]
    size = int(np.prod(lead, dtype=np.int64))
    K = _fk._pick(size, backend)
    if K is None:
        T, J = fk_jacobian_numpy(chain, q)
        return T, manipulability(J, None if mask is None else np.asarray(mask, dtype=bool))
    Q = np.ascontiguousarray(q.reshape(size, q.shape[-1]), dtype=np.float64)
    if not Q.flags.writeable:  # one compiled signature: C-contiguous, writeable float64
        Q = Q.copy()
    P = _fk.pack(chain)
    out, w = np.empty((size, 4, 4)), np.empty(size)
    run_split(lambda a, b: K.fk_manip_batch(P, Q[a:b], rows, out[a:b], w[a:b]), size,
              _fk.PARALLEL_MIN_BATCH // 2)
    return out.reshape(lead + (4, 4)), w.reshape(lead)


def _jacobian_numpy(chain: Chain, q: np.ndarray, tool: bool) -> np.ndarray:
    T, J = fk_jacobian_numpy(chain, q)
    if tool:
        Rt = np.swapaxes(T[..., :3, :3], -1, -2)
        J = np.concatenate([Rt @ J[..., :3, :], Rt @ J[..., 3:, :]], axis=-2)
    return J


def _rows(J: np.ndarray, mask) -> np.ndarray:
    if mask is None:
        return J
    return J[..., np.asarray(mask, dtype=bool), :]


def singular_values(J: np.ndarray, mask=None) -> np.ndarray:
    """Singular values (..., min(k, n)) of the task rows of J (k rows selected by `mask`).

    Examples
    --------
    >>> J = np.zeros((6, 2))
    >>> J[0, 0], J[1, 1] = 3.0, 2.0
    >>> singular_values(J)
    array([3., 2.])
    """
    return np.linalg.svd(_rows(J, mask), compute_uv=False)


def manipulability(J: np.ndarray, mask=None) -> np.ndarray:
    """Yoshikawa's measure: product of the singular values of the (masked) Jacobian.

    Equals ``sqrt(det(J J^T))`` when the task rows k <= n (6-joint or redundant arms) and
    ``sqrt(det(J^T J))`` when k > n (e.g. the 4-joint lecture arm with all 6 rows).

    Examples
    --------
    >>> J = np.zeros((6, 2))
    >>> J[0, 0], J[1, 1] = 3.0, 2.0
    >>> float(manipulability(J))                                        # product of the singular values
    6.0
    """
    return np.prod(singular_values(J, mask), axis=-1)


def condition(J: np.ndarray, mask=None) -> np.ndarray:
    """Ratio of largest to smallest singular value (inf at a singularity).

    Examples
    --------
    >>> J = np.zeros((6, 2))
    >>> J[0, 0], J[1, 1] = 3.0, 2.0
    >>> float(condition(J))
    1.5
    """
    s = singular_values(J, mask)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s[..., -1] > 0, s[..., 0] / np.where(s[..., -1] > 0, s[..., -1], 1.0), np.inf)


def is_singular(J: np.ndarray, tol: float, mask=None) -> np.ndarray:
    """True where the smallest singular value is <= tol times the largest (inverse condition).

    Examples
    --------
    >>> J = np.zeros((2, 6, 2))
    >>> J[:, 0, 0] = 1.0
    >>> J[1, 1, 1] = 1.0                                                # first: rank 1, second: rank 2
    >>> is_singular(J, 1e-6)
    array([ True, False])
    """
    s = singular_values(J, mask)
    return s[..., -1] <= tol * s[..., 0]
