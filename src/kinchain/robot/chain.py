"""The one chain representation every robot source compiles into.

A robot is ``base``, then for each joint ``i`` a fixed transform ``pre[i]``, a
joint motion (rotation about, or translation along, the unit vector
``axis[i]`` by the joint value), a fixed transform ``post[i]``, and finally
``tool``::

    T_base_link_i = T_base_link_{i-1} @ pre[i] @ M_i(v_i) @ post[i]
    fk(q) = base @ (product over i) @ tool,   with fk_all index 0 = base

The joint values are ``v = q @ coupling.T + qoffset`` (``coupling`` None means
identity): that is where DH ``theta``/``d`` constants and offsets go, and how
URDF mimic joints follow their master. Standard DH, modified DH and URDF all
compile to this, so one kernel serves FK, Jacobians and IK for all of them.

`fk_chain_numpy` is the plain-NumPy reference; the compiled kernels in
``robot/fk.py`` must agree with it to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import se3

__all__ = ["Chain", "chain_from_dh", "joint_motion", "fk_chain_numpy"]


@dataclass(frozen=True, eq=False)
class Chain:
    """Compiled kinematic chain (arrays are read-only).

    Attributes
    ----------
    base, tool : ndarray, shape (4, 4)
    pre, post : ndarray, shape (m, 4, 4)
        Fixed transforms before and after each of the m joint motions.
    axis : ndarray, shape (m, 3)
        Unit joint axes in the joint's frame (after ``pre``).
    prismatic : ndarray of bool, shape (m,)
    qoffset : ndarray, shape (m,)
        Added to the joint value (DH theta/d constants plus the link offset).
    coupling : ndarray, shape (m, n), or None
        Joint values from the n independent variables; None means identity (m == n).
    """

    base: np.ndarray
    pre: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    qoffset: np.ndarray
    post: np.ndarray
    tool: np.ndarray
    coupling: np.ndarray | None = None
    # kernel-side caches derived from the (read-only) arrays, e.g. the packed kernel vector
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        m = self.pre.shape[0]
        shapes = {"base": (4, 4), "tool": (4, 4), "pre": (m, 4, 4), "post": (m, 4, 4),
                  "axis": (m, 3), "prismatic": (m,), "qoffset": (m,)}
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=bool if name == "prismatic" else np.float64)
            if arr.shape != shape:
                raise ValueError(f"Chain `{name}` must have shape {shape}; got {arr.shape}.")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        norms = np.linalg.norm(self.axis, axis=-1)
        if np.any(np.abs(norms - 1.0) > 1e-9):
            raise ValueError(f"Chain `axis` rows must be unit vectors; got norms {norms}.")
        if self.coupling is not None:
            c = np.array(self.coupling, dtype=np.float64)
            if c.ndim != 2 or c.shape[0] != m:
                raise ValueError(f"Chain `coupling` must have shape ({m}, n); got {c.shape}.")
            c.setflags(write=False)
            object.__setattr__(self, "coupling", c)

    @property
    def n_motions(self) -> int:
        """Number of joint motions m (physical joints, mimic ones included)."""
        return self.pre.shape[0]

    @property
    def n(self) -> int:
        """Number of independent joint variables."""
        return self.n_motions if self.coupling is None else self.coupling.shape[1]

    @property
    def length_scale(self) -> float:
        """Characteristic length: the sum of the fixed offsets (pre, post, tool); 1 if none.

        Position tolerances of IK (`robot.ik`, `robot.ik_all`) are relative to it.
        """
        L = (np.linalg.norm(self.pre[:, :3, 3], axis=-1).sum()
             + np.linalg.norm(self.post[:, :3, 3], axis=-1).sum() + np.linalg.norm(self.tool[:3, 3]))
        return float(L) if L > 0 else 1.0

    def joint_values(self, q: np.ndarray) -> np.ndarray:
        """v (..., m) = q @ coupling.T + qoffset.

        Examples
        --------
        >>> from kinchain import models
        >>> models.planar(2).chain.joint_values(np.array([0.1, 0.2]))    # no coupling, no offsets
        array([0.1, 0.2])
        """
        v = q if self.coupling is None else q @ self.coupling.T
        return v + self.qoffset


def chain_from_dh(links, convention: str, base=None, tool=None) -> Chain:
    """Compile DH rows (objects with a, alpha, d, theta, joint, offset) into a Chain.

    Examples
    --------
    >>> from kinchain import Link
    >>> chain = chain_from_dh([Link(a=1.0), Link(a=1.0)], "standard")
    >>> chain.n, fk_chain_numpy(chain, np.array([0.0, np.pi / 2]))[:3, 3].round(12)
    (2, array([1., 1., 0.]))
    """
    m = len(links)
    pre = np.tile(np.eye(4), (m, 1, 1))
    post = np.tile(np.eye(4), (m, 1, 1))
    prismatic = np.array([lk.joint == "prismatic" for lk in links], dtype=bool)
    qoffset = np.zeros(m)
    for i, lk in enumerate(links):
        if convention == "standard":
            # A = Rz(theta) Tz(d) Tx(a) Rx(alpha); Rz and Tz commute
            if prismatic[i]:
                pre[i] = se3.rotz(lk.theta)
                qoffset[i] = lk.d + lk.offset
                post[i] = se3.from_dh(theta=0.0, d=0.0, a=lk.a, alpha=lk.alpha)
            else:
                qoffset[i] = lk.theta + lk.offset
                post[i] = se3.from_dh(theta=0.0, d=lk.d, a=lk.a, alpha=lk.alpha)
        else:
            # A = Rx(alpha) Tx(a) Rz(theta) Tz(d)
            if prismatic[i]:
                pre[i] = se3.from_mdh(alpha=lk.alpha, a=lk.a, theta=lk.theta, d=0.0)
                qoffset[i] = lk.d + lk.offset
            else:
                pre[i] = se3.from_mdh(alpha=lk.alpha, a=lk.a, theta=0.0, d=0.0)
                qoffset[i] = lk.theta + lk.offset
                post[i] = se3.transl([0.0, 0.0, lk.d])
    axis = np.tile([0.0, 0.0, 1.0], (m, 1))
    return Chain(base=np.eye(4) if base is None else base, pre=pre, axis=axis,
                 prismatic=prismatic, qoffset=qoffset, post=post,
                 tool=np.eye(4) if tool is None else tool)


def joint_motion(axis: np.ndarray, prismatic: bool, v: np.ndarray) -> np.ndarray:
    """Motion transforms (..., 4, 4) for joint values v (...) about/along a unit axis.

    Examples
    --------
    >>> M = joint_motion(np.array([0.0, 0.0, 1.0]), False, np.array(np.pi / 2))
    >>> bool(np.allclose(M, se3.rotz(np.pi / 2)))
    True
    >>> joint_motion(np.array([1.0, 0.0, 0.0]), True, np.array([0.5, 2.0]))[:, :3, 3]
    array([[0.5, 0. , 0. ],
           [2. , 0. , 0. ]])
    """
    M = np.zeros(v.shape + (4, 4))
    M[..., 3, 3] = 1.0
    if prismatic:
        M[..., 0, 0] = M[..., 1, 1] = M[..., 2, 2] = 1.0
        M[..., :3, 3] = v[..., None] * axis
        return M
    x, y, z = axis
    c, s = np.cos(v), np.sin(v)
    t = 1.0 - c
    M[..., 0, 0], M[..., 0, 1], M[..., 0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    M[..., 1, 0], M[..., 1, 1], M[..., 1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    M[..., 2, 0], M[..., 2, 1], M[..., 2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    return M


def fk_chain_numpy(chain: Chain, q: np.ndarray, all_frames: bool = False) -> np.ndarray:
    """Plain-NumPy FK: (..., 4, 4), or (..., m + 1, 4, 4) with ``all_frames``.

    q has shape (..., n) and is already validated. Loops over joints only.

    Examples
    --------
    >>> from kinchain import Link
    >>> chain = chain_from_dh([Link(a=1.0), Link(a=1.0)], "standard")
    >>> fk_chain_numpy(chain, np.array([[0.0, 0.0], [np.pi / 2, 0.0]]))[:, :3, 3].round(12)
    array([[2., 0., 0.],
           [0., 2., 0.]])
    >>> fk_chain_numpy(chain, np.zeros(2), all_frames=True).shape     # base + one frame per motion
    (3, 4, 4)
    """
    v = chain.joint_values(q)
    T = np.broadcast_to(chain.base, q.shape[:-1] + (4, 4))
    frames = [T]
    m = chain.n_motions
    for i in range(m):
        T = T @ chain.pre[i] @ joint_motion(chain.axis[i], bool(chain.prismatic[i]), v[..., i]) @ chain.post[i]
        frames.append(T)
    if not all_frames:
        return T @ chain.tool
    frames[-1] = T @ chain.tool
    return np.stack(frames, axis=-3)
