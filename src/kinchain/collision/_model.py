"""Scene internals: obstacles as kernel rows, spherized-URDF spheres, and the kernel model tuple."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np

from .. import se3
from .._checks import writable
from . import _fit

__all__ = ["kernel_model"]

_OBS_TYPES = {"sphere": 0.0, "box": 1.0, "cylinder": 2.0, "capsule": 3.0}
BOX_PAD = 1e-9    # obstacles' world boxes grow by BOX_PAD * (1 + their largest coordinate); rounding: ~1e-16 of it


class _Obstacle:
    """One named obstacle: kind, pose, sizes, the kernel rows (sphere covers for meshes and points)."""

    __slots__ = ("name", "kind", "T", "size", "rows", "mesh", "points", "source")

    def __init__(self, name, kind, T, size, rows, mesh=None, points=None, source=None):
        self.name, self.kind, self.T, self.size, self.rows = name, kind, T, size, rows
        self.mesh, self.points, self.source = mesh, points, source

    def to_dict(self) -> dict:
        d = {"name": self.name, "type": self.kind, "pose": self.T.tolist(), "size": list(self.size)}
        if self.kind == "points":
            d["points"] = self.points.tolist()
        if self.kind == "mesh":
            d["spheres"] = [[r[1], r[2], r[3], r[13]] for r in self.rows.tolist()]
            d["mesh"] = self.source
        return d


def _row(kind, T, params):
    r = np.zeros(16)
    r[0] = _OBS_TYPES[kind]
    r[1:4] = T[:3, 3]
    r[4:13] = T[:3, :3].reshape(9)
    r[13:13 + len(params)] = params
    return r


def _pose(pose, name="pose") -> np.ndarray:
    arr = np.asarray(pose, dtype=float)
    if arr.shape == (3,):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"`{name}` must be finite.")
        return se3.transl(arr)
    if arr.shape != (4, 4):
        raise ValueError(f"`{name}` must be a (4, 4) pose or a (3,) position; got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)) or not se3.is_transform(arr, tol=1e-6):
        raise ValueError(f"`{name}` must be a rigid transform (orthonormal R, last row 0 0 0 1).")
    return arr.copy()


def _positive(value, name) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be a number; got {type(value).__name__}.") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"`{name}` must be positive and finite; got {value!r}.")
    return v


def kernel_model(scene, tables: bool = True) -> tuple:
    """The one tuple of contiguous arrays the sphere kernels take (layout: collision/_kernels.py)."""
    chain = scene._robot.chain
    m, n = chain.n_motions, chain.n
    base = np.ascontiguousarray(chain.base[:3].reshape(12))
    mot = np.zeros((m, 30))
    for i in range(m):
        post = chain.post[i] @ chain.tool if i == m - 1 else chain.post[i]
        mot[i, :12], mot[i, 12:24] = chain.pre[i][:3].reshape(12), post[:3].reshape(12)
        mot[i, 24:27], mot[i, 27] = chain.axis[i], float(chain.prismatic[i])
        mot[i, 28], mot[i, 29] = float(np.array_equal(chain.pre[i], np.eye(4))), float(np.array_equal(post,
                                                                                                     np.eye(4)))
    cpl = np.ascontiguousarray(chain.coupling if chain.coupling is not None else np.eye(n))
    qoff = np.ascontiguousarray(chain.qoffset, dtype=float)
    sph = scene._link_spheres()
    rows, lstart, lframe, lbs = [], [0], [], []
    for k in scene._links:
        S = sph[k].copy()
        S[:, 3] += scene._padding
        rows.append(S)
        lstart.append(lstart[-1] + len(S))
        lframe.append(scene._frame[k])
        c = _fit._centres(np.repeat(S[:, None, :3], 2, axis=1), np.arange(len(S)) * 0)[0] if len(S) > 1 \
            else S[0, :3]
        lbs.append((*c, float((np.sqrt(((S[:, :3] - c) ** 2).sum(-1)) + S[:, 3]).max()) * (1 + 1e-12)))
    obs_rows, lomask_cols = [], []
    for ob in scene._obstacles.values():
        obs_rows.append(ob.rows)
        on = np.array([0 if scene._allowed.disabled(k, ob.name) else 1 for k in scene._links], dtype=np.uint8)
        lomask_cols.append(np.repeat(on[:, None], len(ob.rows), axis=1))
    index = {k: i for i, k in enumerate(scene._links)}
    pairs = np.array([(index[a], index[b]) for a, b in scene.self_pairs], dtype=np.int64).reshape(-1, 2)
    L = len(scene._links)
    from ._tables import pair_tables

    trec, tval, ptab = pair_tables(scene) if scene._tables and tables else (
        np.zeros((0, 12)), np.zeros(0), np.full(len(pairs), -1, dtype=np.int64))
    model = (base, mot, cpl, qoff, np.ascontiguousarray(np.concatenate(rows)),
                   np.array(lstart, dtype=np.int64), np.array(lframe, dtype=np.int64), np.array(lbs, dtype=float),
                   np.ascontiguousarray(np.concatenate(obs_rows)) if obs_rows else np.zeros((0, 16)),
                   pairs, np.ascontiguousarray(np.concatenate(lomask_cols, axis=1)) if lomask_cols
                   else np.zeros((L, 0), dtype=np.uint8),
                   ptab, np.ascontiguousarray(trec, dtype=float), np.ascontiguousarray(tval, dtype=float))
    # the chain's arrays (base, coupling, qoffset) and cached tables are frozen: copy those so that every kernel
    # has one compiled signature (writeable arrays), whichever arrays the other callers pass
    lo, hi = (np.asarray(scene._robot.qlim, dtype=float)[:, i] for i in (0, 1))
    return tuple(writable(a) for a in model + (_world_boxes(model[8]), _plain_joints(cpl),
                                               link_speeds(mot, cpl, qoff, model[4], model[5], model[6], model[7],
                                                           lo, hi)))


UNBOUNDED = 1e30  # a speed bound where a prismatic joint's travel is unlimited (finite: 0 x bound stays 0)


def link_speeds(mot, cpl, qoff, sph, lstart, lframe, lbs, lo, hi) -> np.ndarray:
    """(L, m): per link l and joint motion r a bound on how fast (model unit per unit of the motion's value
    v_r) any sphere centre of link l, and the centre of its bounding sphere, moves relative to motion r's
    axis when v_r changes, whatever the other joints (0 for the motions after link l's frame).

    A point p fixed in frame f (link l's) is, for a motion r < f (``fk_all`` frame f follows motions 0..f-1),
    ``A_r M_r(v_r) y_r`` with A_r the pose of motion r's axis (rigid: it keeps distances) and
    ``y_r = post_r pre_{r+1} M_{r+1}(v_{r+1}) ... post_{f-1} p``. Its speed per unit v_r is 1 for a prismatic
    motion (a unit translation) and its distance from the axis |P y_r| (P projects across the unit axis)
    for a revolute one. For r = f - 1, y_r = post_r p is fixed: the bound is exact. Above it,
    ``y_r = t + R M_{r+1}(y_{r+1})`` (t, R: the fixed part post_r pre_{r+1}) gives
    ``|P y_r| <= |P t| + |M_{r+1}(y_{r+1})|`` and ``|y_r| <= |t| + |M_{r+1}(y_{r+1})|``, where the rotation
    keeps |y_{r+1}| and a translation adds at most the travel |v_{r+1}| (from the limits of the q it couples).
    Along a joint-space segment (v = cpl q + qoff moves by dv = cpl dq) the point's path is then at most
    sum_r bound_r |dv_r| long (the line integral of its speed), and relative to a link of frame fa < f
    at most sum_{r >= fa} bound_r |dv_r| (the motions before fa move both rigidly), which is what the
    certified edge checks of collision/_kernels.py rely on.
    """
    m = cpl.shape[0]
    L = len(lframe)
    lim = np.maximum(np.abs(lo), np.abs(hi))
    free = ~np.isfinite(lim)                                      # an unlimited joint counts where it is coupled
    travel = np.abs(qoff) + np.abs(cpl) @ np.where(free, 0.0, lim)   # largest |v_r| within the limits
    travel = np.where(((cpl != 0.0) & free).any(axis=1) | ~np.isfinite(travel), UNBOUNDED, travel)
    out = np.zeros((L, m))
    for l in range(L):
        f = int(lframe[l])
        if f == 0:
            continue
        P = np.vstack([sph[lstart[l]:lstart[l + 1], :3], lbs[l:l + 1, :3]])
        post = _rigid(mot[f - 1, 12:24])
        y = P @ post[:3, :3].T + post[:3, 3]                                     # post_{f-1} p
        norm = float(np.linalg.norm(y, axis=1).max())
        out[l, f - 1] = 1.0 if mot[f - 1, 27] else _across(y, mot[f - 1, 24:27])
        for r in range(f - 2, -1, -1):
            A = _rigid(mot[r, 12:24]) @ _rigid(mot[r + 1, :12])
            after = norm + (travel[r + 1] if mot[r + 1, 27] else 0.0)          # |M_{r+1}(y_{r+1})|
            out[l, r] = 1.0 if mot[r, 27] else _across(A[None, :3, 3], mot[r, 24:27]) + after
            norm = float(np.linalg.norm(A[:3, 3])) + after
    return np.ascontiguousarray(np.minimum(out * (1 + 1e-12), UNBOUNDED))


def _rigid(row12) -> np.ndarray:
    T = np.eye(4)
    T[:3] = np.asarray(row12, dtype=float).reshape(3, 4)
    return T


def _across(Y, axis) -> float:
    """Largest distance of the points Y (k, 3) from the line through the origin along the unit `axis`."""
    a = np.asarray(axis, dtype=float)
    return float(np.linalg.norm(Y - np.outer(Y @ a, a), axis=1).max())


def _world_boxes(obs: np.ndarray) -> np.ndarray:
    """(K, 6) lo, hi of a world axis-aligned box around each obstacle row (see BOX_PAD)."""
    t, R = obs[:, 1:4], obs[:, 4:13].reshape(-1, 3, 3)
    kind = obs[:, 0]
    ext = np.where((kind == 0.0)[:, None], obs[:, 13:14], 0.0)                       # sphere
    ext = np.where((kind == 1.0)[:, None], np.einsum("kij,kj->ki", np.abs(R), obs[:, 13:16]), ext)  # box
    axial = np.abs(R[:, :, 2]) * obs[:, 14:15] + obs[:, 13:14]                      # cylinder / capsule: the
    ext = np.where((kind >= 2.0)[:, None], axial, ext)                              # capsule's box holds both
    pad = BOX_PAD * (1.0 + np.abs(t).max(axis=1, initial=0.0) + ext.max(axis=1, initial=0.0))[:, None]
    return np.ascontiguousarray(np.concatenate([t - ext - pad, t + ext + pad], axis=1).reshape(-1, 6))


def _plain_joints(cpl: np.ndarray) -> np.ndarray:
    """(m,) int64: j where row i of the coupling is exactly the unit vector e_j, else -1."""
    eye = np.eye(cpl.shape[1])
    return np.array([int(np.argmax(r)) if any(np.array_equal(r, e) for e in eye) else -1 for r in cpl],
                    dtype=np.int64)


def _spherized_urdf(path) -> dict:
    """{link: (k, 4)} sphere centres (link frame) and radii of every <collision><sphere> in a URDF."""
    src = os.path.basename(os.fspath(path))
    try:
        root = ET.parse(os.fspath(path)).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ValueError(f"{src}: cannot read the spherized URDF: {exc}.") from None
    out: dict = {}
    for link in root.iter("link"):
        rows = []
        for col in link.iter("collision"):
            sp = col.find("geometry/sphere")
            if sp is None:
                continue
            org = col.find("origin")
            xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
            rows.append((*xyz, float(sp.get("radius", "nan"))))
        if rows:
            out[link.get("name")] = np.array(rows)
    if not out:
        raise ValueError(f"{src}: no <collision><sphere> elements (not a spherized URDF).")
    return out
