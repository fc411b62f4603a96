"""Picking, per target, the usable closed-form solution nearest to a start (NumPy twin of the kernel's)."""

from __future__ import annotations

import numpy as np

from .analytic import _recheck


def _pick_numpy(Q, F, B, S, qlim, rev, joint_limits, tol_pos, tol_rot, out):
    """The NumPy twin of ``_analytic_kernels._pick`` (no Numba)."""
    n = Q.shape[-1]
    usable = B[..., 1] if joint_limits else B[..., 0]
    with np.errstate(invalid="ignore"):
        alt = Q + 2.0 * np.pi * np.floor((S[:, None, :] - Q) / (2.0 * np.pi) + 0.5)
        inside = (alt >= qlim[:, 0]) & (alt <= qlim[:, 1]) if joint_limits else np.isfinite(alt)
    Q = np.where(rev & inside, alt, Q)
    d = np.where(usable, np.abs(Q - S[:, None, :]).max(axis=-1), np.inf)
    best = np.argmin(d, axis=-1)
    rows = np.arange(Q.shape[0])
    found = usable[rows, best]
    out[:, :n] = np.where(found[:, None], Q[rows, best], np.nan)
    out[:, n:n + 2] = 0.0
    out[:, n + 3], out[:, n + 4] = F[rows, best, 0], F[rows, best, 1]
    ok = found & (out[:, n + 3] <= tol_pos) & (out[:, n + 4] <= tol_rot)
    out[:, n + 2] = ok
    return int(np.count_nonzero(~ok))


def _fill_missing(plan, robot, T, out, batch, S, seed, joint_limits, fill):
    """Targets without a usable solution: q0 (clipped) and its own FK errors (fill), else the seed (for the
    numerical solver: the sweep's candidate of least limit violation, clipped, where there is one) and NaN."""
    chain, qlim, n = robot.chain, robot.qlim, robot.n
    miss = np.isnan(out[:, 0])
    if not miss.any():
        return
    Sm = np.broadcast_to(S, (out.shape[0], n))[miss]
    q_miss = np.clip(Sm, qlim[:, 0], qlim[:, 1]) if joint_limits else Sm
    if fill:
        out[miss, :n] = q_miss
        Tm = np.broadcast_to(np.asarray(T, dtype=float), batch + (4, 4)).reshape(-1, 4, 4)[miss]
        out[miss, n + 3], out[miss, n + 4], _ = _recheck(chain, q_miss, Tm, plan.geo.scale, False)
    else:
        sd = None if seed is None else seed[miss]
        out[miss, :n] = q_miss if sd is None else np.where(np.isnan(sd[:, :1]), q_miss, sd)
