"""A detected plan turned into numbers: packed for the Numba kernels, or solved on NumPy (the reference)."""

from __future__ import annotations

import numpy as np

from ._families import _detect_geometry, _Geometry, _sub_geometry
from ._subproblems import _perp, _pieper_order, _unit_perp


def _kernel_params(plan, qlim, revolute):
    """Packed parameter vector for robot/_analytic_kernels.py (cached per limits)."""
    last = plan.data.get("G_last")
    if last is not None and last[0] is qlim:          # the same robot calling again
        return last[1]
    key = (np.asarray(qlim).tobytes(), None if revolute is None else np.asarray(revolute).tobytes())
    cache = plan.data.setdefault("G", {})
    if key not in cache:
        revolute = ~plan.geo.prismatic if revolute is None else revolute
        cache[key] = _pack_free(plan, qlim, revolute) if plan.data["kernel"] == 3 else _pack(plan, qlim, revolute)
        cache[key].setflags(write=False)
    if isinstance(qlim, np.ndarray) and not qlim.flags.writeable:
        plan.data["G_last"] = (qlim, cache[key])
    return cache[key]


def _pack(plan, qlim, revolute):
    geo, w, r = plan.geo, plan.geo.w, plan.geo.r
    G = np.zeros(105)
    G[0], G[1], G[2] = plan.data["kernel"], float(geo.prismatic[2]), geo.scale
    G[4:22], G[22:40] = w.reshape(-1), r.reshape(-1)
    G[40:52], G[52:64] = geo.Minv[:3].reshape(-1), geo.M[:3].reshape(-1)
    G[64:67] = plan.data["c"] if plan.data["kernel"] == 1 else plan.data["o"]
    if plan.data["kernel"] == 1:
        G[67:70] = plan.data["s"]
        for slot, (e, s_) in enumerate(_pieper_order(geo)):
            G[101 + 2 * e + s_] = slot
    G[70:76], G[76:88], G[88:94] = geo.default, np.asarray(qlim).reshape(-1), np.asarray(revolute)
    G[94:97], G[97:100] = _unit_perp(w[5]), _unit_perp(w[3])
    G[100] = float(np.sum(_perp(w[1], r[2] - r[1]) ** 2) + np.sum(_perp(w[1], r[3] - r[2]) ** 2))
    return G


def _pack_free(plan, qlim, revolute):
    """Kernel 3 (robot/_analytic_kernels.py): a Pieper chain with a spherical wrist or shoulder, 6 or 7 joints."""
    geo = plan.geo
    n = len(geo.w)
    G = np.zeros(104)
    G[0], G[1], G[2] = 3.0, n, geo.scale
    G[3], G[4] = plan.data.get("j", -1), plan.data.get("side", 0)
    G[5] = float(plan.family == "pieper_shoulder")
    for slot, (e, s_) in enumerate(_pieper_order(_Geometry(geo.w, geo.r, geo.M, geo.Minv, np.zeros(6, bool),
                                                           geo.default, geo.scale))):
        G[6 + 2 * e + s_] = slot
    G[10:10 + 3 * n], G[31:31 + 3 * n] = geo.w.reshape(-1), geo.r.reshape(-1)
    G[52:64], G[64:76] = geo.Minv[:3].reshape(-1), geo.M[:3].reshape(-1)
    G[76:76 + n], G[83:83 + 2 * n], G[97:97 + n] = geo.default, np.asarray(qlim).reshape(-1), np.asarray(revolute)
    return G


def _solve_plan(plan, P):
    """Joint values V (N, k, n) and singular flags of a 2-, 3- or 6-joint plan for P = e_1 ... e_n (N, 4, 4)."""
    inner = plan.data.get("inner")
    if inner is None:
        return plan.solver(plan, P[:, :3, :3], P[:, :3, 3])
    R_inv = np.swapaxes(P[:, :3, :3], -1, -2)           # the inverse chain solves P^-1
    V, S = inner.solver(inner, R_inv, -_mv(R_inv, P[:, :3, 3]))
    return -V[..., ::-1], S


def _mv(R, x):
    return np.einsum("...ij,...j->...i", R, x)


def _solve_seven(sub, P, vfree):
    """7-joint arm, joint ``sub.data["j"]`` at joint values vfree (N,): V (N, k, 7) and singular flags.

    The NumPy reference loops over the distinct fixed values (each gives its own six-joint
    geometry) and is batched over the poses sharing one; the Numba kernel needs no loop."""
    geo, j, side = sub.geo, sub.data["j"], sub.data["side"]
    N, k = P.shape[0], len(sub.branch)
    V, S = np.full((N, k, 7), np.nan), np.zeros((N, k), dtype=bool)
    keep = np.arange(7) != j
    vals, inv = np.unique(vfree, return_inverse=True)
    for u, val in enumerate(vals):
        sel = inv.reshape(-1) == u
        geo6, L, Rm = _sub_geometry(geo, j, val, side)
        V6, S6 = _solve_plan(_detect_geometry(geo6), L @ P[sel] @ Rm)
        Vs = np.empty(V6.shape[:-1] + (7,))
        Vs[..., keep], Vs[..., j] = V6, val
        V[sel], S[sel] = Vs, S6
    return V, S
