"""Time-optimal timing along a geometric path: the machinery behind `kinchain.traj.time_optimal`.

A path becomes a piecewise polynomial q(s) (`PathPoly`: breakpoints, ascending
coefficients per piece). A time law is a list of intervals in time, each with
its start (t, s, sd, sdd) and a constant third derivative of s; `timed_eval`
turns both into the exact evaluator of a `Trajectory` (q, qd, qdd, [qddd], s
at any time, by the chain rule through the path's own polynomial pieces).

Waypoints with ``blend=0`` are timed in closed form (per straight segment the
bang-bang profile of the tightest joint, at rest at each corner); every other
path goes through the compiled reachability kernel (`_topp_kernels.topp2`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._checks import as_float_array

__all__ = ["PathPoly", "path_from", "resolve_limits", "waypoint_law", "grid_law", "timed_eval", "polygon_path"]

GRID = 1000          # default number of grid intervals of the reachability pass


@dataclasses.dataclass(frozen=True)
class PathPoly:
    """q(s) = sum_i coef[p, i] (s - xb[p])^i on [xb[p], xb[p + 1]]; `corner[p]`: q' jumps at xb[p] (interior)."""

    xb: np.ndarray       # (P + 1,)
    coef: np.ndarray     # (P, K, n)

    @property
    def n(self) -> int:
        return self.coef.shape[2]

    def derivs(self, s: np.ndarray, piece: np.ndarray, order: int) -> list[np.ndarray]:
        """[q, q', ..., q^(order)] at s (M,), each from the piece `piece` (M,) (one-sided where q' jumps)."""
        D = self.coef[piece]                       # (M, K, n)
        loc = (s - self.xb[piece])[:, None]
        out = []
        for _ in range(order + 1):
            acc = np.zeros((s.shape[0], self.n))
            for i in range(D.shape[1] - 1, -1, -1):
                acc = acc * loc + D[:, i]
            out.append(acc)
            D = D[:, 1:] * np.arange(1, D.shape[1])[None, :, None] if D.shape[1] > 1 else np.zeros_like(D[:, :1])
        return out

    def piece_of(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.xb, s, side="right") - 1, 0, self.xb.shape[0] - 2)


# -- paths -------------------------------------------------------------------------------------------

def _from_ppoly(xb, c) -> PathPoly:
    c = np.asarray(c, dtype=np.float64)
    if c.ndim == 2:
        c = c[:, :, None]
    return PathPoly(np.asarray(xb, dtype=np.float64), np.ascontiguousarray(np.transpose(c[::-1], (1, 0, 2))))


def _from_derivatives(fn, xb, K) -> PathPoly:
    """Taylor coefficients at each piece start from fn(s, nu), checked at two interior points per piece."""
    starts = xb[:-1]
    cols = [np.asarray(fn(starts, nu), dtype=np.float64).reshape(starts.shape[0], -1) / math.factorial(nu)
            for nu in range(K)]
    coef = np.ascontiguousarray(np.stack(cols, axis=1))        # (P, K, n)
    pp = PathPoly(np.asarray(xb, dtype=np.float64), coef)
    for frac in (0.37, 0.81):
        s = starts + frac * np.diff(xb)
        want = np.asarray(fn(s, 0), dtype=np.float64).reshape(s.shape[0], -1)
        got = pp.derivs(s, np.arange(s.shape[0]), 0)[0]
        scale = 1.0 + np.max(np.abs(want))
        if not np.all(np.abs(got - want) <= 1e-8 * scale):
            raise ValueError("`path` must be a polynomial of degree <= 5 between its breakpoints `path.x` "
                             "(a scipy CubicSpline, PPoly or BSpline); sampled values disagree.")
    return pp


def path_from(path) -> tuple[PathPoly, str]:
    """(PathPoly, kind) for a spline object; kind names it in messages."""
    from scipy.interpolate import BSpline, PPoly

    if isinstance(path, PPoly):
        return _check_poly(_from_ppoly(path.x, path.c)), type(path).__name__
    if isinstance(path, BSpline):
        k = int(path.k)
        t = np.asarray(path.t, dtype=np.float64)
        xb = np.unique(t[k:t.shape[0] - k])
        if xb.shape[0] < 2:
            raise ValueError("`path` (BSpline) has an empty domain.")
        return _check_poly(_from_derivatives(path, xb, k + 1)), "BSpline"
    xb = getattr(path, "x", None)
    if not callable(path) or xb is None:
        raise TypeError("`path` must be waypoints (m, n), a Trajectory, or a spline callable as path(s, nu) "
                        f"with breakpoints path.x; got {type(path).__name__}.")
    xb = np.asarray(as_float_array(xb, "path.x"), dtype=np.float64)
    if xb.ndim != 1 or xb.shape[0] < 2 or not np.all(np.diff(xb) > 0):
        raise ValueError("`path.x` must be strictly increasing breakpoints (at least 2).")
    return _check_poly(_from_derivatives(path, xb, 6)), type(path).__name__


def _check_poly(pp: PathPoly) -> PathPoly:
    if not np.all(np.isfinite(pp.coef)) or not np.all(np.isfinite(pp.xb)):
        raise ValueError("`path` must be finite; got NaN or inf coefficients.")
    if pp.xb.shape[0] < 2 or not np.all(np.diff(pp.xb) > 0):
        raise ValueError("`path` breakpoints must be strictly increasing.")
    return pp


def polygon_path(P: np.ndarray, blend: float) -> tuple[PathPoly, np.ndarray]:
    """Straight segments between waypoints, corners rounded by quadratic Beziers within `blend`.

    Returns the path (parameter = arc length on the straight parts, unit speed at
    every blend's ends) and the waypoint indices kept (repeated points dropped).
    Corners whose direction reverses (within 1e-6 rad of 180 deg) are not rounded.
    """
    seg = np.diff(P, axis=0)
    L = np.linalg.norm(seg, axis=1)
    E = seg / np.where(L > 0, L, 1.0)[:, None]
    m = L.shape[0]
    lens = np.zeros(m + 1)            # blend half-length at each point (0 at the ends)
    for i in range(1, m):
        c = float(np.clip(E[i - 1] @ E[i], -1.0, 1.0))
        sin = math.sqrt(max(0.0, 1.0 - c * c))
        if blend <= 0 or c < -1.0 + 5e-13 or sin < 1e-15:
            continue
        lens[i] = min(0.5 * L[i - 1], 0.5 * L[i], blend / (0.25 * sin))
    xb, coefs = [0.0], []
    n = P.shape[1]
    for i in range(m):
        a = P[i] + lens[i] * E[i]
        straight = L[i] - lens[i] - lens[i + 1]
        if straight > 1e-15 * max(1.0, L[i]):
            C = np.zeros((3, n))
            C[0], C[1] = a, E[i]
            coefs.append(C)
            xb.append(xb[-1] + straight)
        if i + 1 < m and lens[i + 1] > 0:
            l = lens[i + 1]
            C = np.zeros((3, n))
            C[0] = P[i + 1] - l * E[i]
            C[1] = E[i]
            C[2] = (E[i + 1] - E[i]) / (4.0 * l)
            coefs.append(C)
            xb.append(xb[-1] + 2.0 * l)
    return PathPoly(np.array(xb), np.ascontiguousarray(np.array(coefs))), lens


# -- limits --------------------------------------------------------------------------------------------

def _limit(value, name: str, n: int, default) -> np.ndarray:
    if value is None:
        return np.asarray(default, dtype=np.float64) if default is not None else np.full(n, np.inf)
    arr = as_float_array(value, name)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"`{name}` must be a number or have shape ({n},) like the path's joints; got {arr.shape}.")
    if np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise ValueError(f"`{name}` must be > 0 (inf for no limit); got {np.atleast_1d(arr).tolist()}.")
    return np.array(np.broadcast_to(arr, (n,)), dtype=np.float64)


def resolve_limits(n: int, vmax, amax, jmax, robot) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Per-joint (vmax, amax, jmax or None) from the arguments, else the robot's limits."""
    if robot is not None:
        if getattr(robot, "n", None) != n:
            raise ValueError(f"`robot` has {getattr(robot, 'n', '?')} joints but the path has {n}.")
    v = _limit(vmax, "vmax", n, None if robot is None else robot.vlim)
    a = _limit(amax, "amax", n, None if robot is None else robot.alim)
    j = None
    if jmax is not None:
        j = _limit(jmax, "jmax", n, None)
    if not np.all(np.isfinite(a)):
        where = "`amax`" if amax is not None or robot is None else "`robot.alim`"
        if jmax is not None:
            raise ValueError(f"`jmax` needs an acceleration limit: {where} is inf for joint(s) "
                             f"{(np.flatnonzero(~np.isfinite(a)) + 1).tolist()}; pass `amax`.")
        raise ValueError(f"time_optimal needs a finite acceleration limit per joint; {where} is inf for joint(s) "
                         f"{(np.flatnonzero(~np.isfinite(a)) + 1).tolist()} (pass `amax`).")
    if j is not None and not np.all(np.isfinite(j)):
        raise ValueError("`jmax` must be finite for every joint (or None for no jerk limit).")
    return v, a, j


# -- time laws ------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class TimeLaw:
    """Intervals in time: starts t (M + 1, last = end), and per interval s, sd, sdd at its start and sddd."""

    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    sddd: np.ndarray
    piece: np.ndarray        # path piece of each interval

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def waypoint_law(P: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> tuple[PathPoly, TimeLaw]:
    """Closed-form optimum along the polygon through P, at rest at every waypoint (blend = 0)."""
    pp, _ = polygon_path(P, 0.0)
    E = pp.coef[:, 1, :]                                 # unit directions (pieces = non-empty segments)
    L = np.diff(pp.xb)
    with np.errstate(divide="ignore"):
        ratio_v = np.where(np.abs(E) > 0, vmax[None, :] / np.abs(E), np.inf)
        ratio_a = np.where(np.abs(E) > 0, amax[None, :] / np.abs(E), np.inf)
    V = np.min(ratio_v, axis=1) * (1.0 - 1e-12)
    A = np.min(ratio_a, axis=1) * (1.0 - 1e-12)
    tri = L * A <= V * V                                 # triangular: the speed limit is never reached
    Vp = np.where(tri, np.sqrt(L * A), V)
    ta = Vp / A
    tc = np.where(tri, 0.0, L / np.where(V < np.inf, V, 1.0) - V / A)
    tc = np.maximum(tc, 0.0)
    m = L.shape[0]
    # three intervals per segment (accelerate, cruise, decelerate); a zero-length cruise is kept (dt = 0)
    dt = np.stack([ta, tc, ta], axis=1).reshape(-1)
    sdd = np.stack([A, np.zeros(m), -A], axis=1).reshape(-1)
    sd = np.stack([np.zeros(m), Vp, Vp], axis=1).reshape(-1)
    s0 = pp.xb[:-1]
    s = np.stack([s0, s0 + 0.5 * A * ta**2, s0 + L - 0.5 * A * ta**2], axis=1).reshape(-1)
    keep = dt > 0
    t = np.concatenate([[0.0], np.cumsum(dt[keep])])
    piece = np.repeat(np.arange(m), 3)[keep]
    return pp, TimeLaw(t, s[keep], sd[keep], sdd[keep], np.zeros(int(keep.sum())), piece)


def grid_law(pp: PathPoly, vmax: np.ndarray, amax: np.ndarray, grid: int = GRID) -> TimeLaw:
    """Reachability analysis on a grid of `grid` intervals (plus every breakpoint); constant sdd per interval."""
    from . import _topp_kernels as K

    mod = K.load() or K
    xb = pp.xb
    s = np.union1d(np.linspace(xb[0], xb[-1], grid + 1), xb)
    s = s[np.concatenate([[True], np.diff(s) > 1e-12 * max(1.0, abs(xb[-1] - xb[0]))])]
    s[-1] = xb[-1]
    piece = pp.piece_of(s[:-1]).astype(np.int64)
    xcap = np.full(s.shape[0], np.inf)
    _corners(pp, s, xcap)
    xmax = np.empty(s.shape[0])
    x = np.empty(s.shape[0])
    speed2 = np.empty(s.shape[0] - 1)
    status = mod.topp2(pp.coef, np.ascontiguousarray(xb[piece]), piece, s, xcap, vmax, amax, xmax, x, speed2)
    _cusps(s, speed2, xcap)
    if status:
        raise ValueError(f"no feasible timing along `path` near s = {s[status - 1]:g} (the limits cannot be met).")
    sd = np.sqrt(np.maximum(x, 0.0))
    D = np.diff(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = 2.0 * D / (sd[:-1] + sd[1:])
    if not np.all(np.isfinite(dt)):
        bad = int(np.flatnonzero(~np.isfinite(dt))[0])
        raise ValueError(f"`path` cannot be traversed near s = {s[bad]:g}: the limits allow no motion there.")
    u = (x[1:] - x[:-1]) / (2.0 * D)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return TimeLaw(t, s[:-1].copy(), sd[:-1].copy(), u, np.zeros(u.shape[0]), piece)


def _corners(pp: PathPoly, s: np.ndarray, xcap: np.ndarray) -> None:
    """Zero caps where q' jumps (a corner: the motion must stop there)."""
    xb = pp.xb
    if xb.shape[0] > 2:
        inner = xb[1:-1]
        p = np.arange(1, xb.shape[0] - 1)
        right = pp.derivs(inner, p, 1)[1]
        left = pp.derivs(inner, p - 1, 1)[1]
        scale = np.maximum(np.linalg.norm(right, axis=1), np.linalg.norm(left, axis=1))
        jump = np.linalg.norm(right - left, axis=1) > 1e-9 * np.maximum(scale, 1e-300)
        xcap[np.searchsorted(s, inner[jump])] = 0.0


def _cusps(s: np.ndarray, speed2: np.ndarray, xcap: np.ndarray) -> None:
    """ValueError at a cusp or standstill (q' = 0 at an interior grid point that is not a corner)."""
    big = float(np.max(speed2)) if speed2.size else 0.0
    if big == 0.0:
        raise ValueError("`path` does not move (dq/ds = 0 everywhere).")
    tiny = (speed2[1:] <= 1e-18 * big) & (xcap[1:-1] != 0.0)
    if np.any(tiny):
        at = s[1:-1][tiny][0]
        raise ValueError(f"`path` has a cusp or a standstill (dq/ds = 0) at s = {at:g}; split it there into "
                         "separate paths or waypoints.")


# -- evaluation -------------------------------------------------------------------------------------------

def timed_eval(pp: PathPoly, law: TimeLaw, t0: float, jerk: bool):
    """ev(times) -> (q, qd, qdd, qddd or None, s): exact along the path's pieces."""
    T = law.t

    def ev(tn):
        tt = np.asarray(tn, dtype=np.float64) - t0
        k = np.clip(np.searchsorted(T, tt, side="right") - 1, 0, T.shape[0] - 2)
        tau = np.clip(tt - T[k], 0.0, None)
        j3 = law.sddd[k]
        sdd = law.sdd[k] + j3 * tau
        sd = law.sd[k] + law.sdd[k] * tau + 0.5 * j3 * tau**2
        s = law.s[k] + law.sd[k] * tau + 0.5 * law.sdd[k] * tau**2 + j3 * tau**3 / 6.0
        end = tt >= T[-1]
        piece = law.piece[k]
        s = np.minimum(s, pp.xb[piece + 1])
        if np.any(end):
            s[end] = pp.xb[-1]
            sd[end] = 0.0
        d = pp.derivs(s, piece, 3 if jerk else 2)
        sd_, sdd_ = sd[:, None], sdd[:, None]
        qd = d[1] * sd_
        qdd = d[2] * sd_**2 + d[1] * sdd_
        qddd = None
        if jerk:
            qddd = d[3] * sd_**3 + 3.0 * d[2] * sd_ * sdd_ + d[1] * j3[:, None]
        return d[0], qd, qdd, qddd, s

    return ev


def sample_times(law: TimeLaw, t) -> np.ndarray:
    """The result's sample times: the law's switching times plus 200 even ones, a count, or given times."""
    T = law.duration
    if t is None:
        return law.t.copy() if law.t.shape[0] > 200 else np.union1d(law.t, np.linspace(0.0, T, 201))
    from ._traj_kernels import _steps_or_times

    steps, times = _steps_or_times(t)
    if times is None:
        return np.linspace(0.0, T, steps)
    if times[0] < 0 or times[-1] > T * (1 + 1e-12):
        raise ValueError(f"`t` must lie within [0, {T:g}] (the motion's duration); got [{times[0]:g}, {times[-1]:g}].")
    return np.minimum(times, T)


def fit_pieces(fn, xb: np.ndarray, degree: int = 5) -> PathPoly:
    """Polynomial pieces of degree `degree` through fn(s) -> (M, n) at Chebyshev points inside each piece.

    Exact (to round-off) for a function that is such a polynomial between consecutive `xb`;
    ValueError when two further interior points disagree by more than 1e-9 of its range.
    """
    k = degree + 1
    nodes = 0.5 - 0.5 * np.cos((2 * np.arange(k) + 1) * np.pi / (2 * k))       # in (0, 1)
    h = np.diff(xb)
    P = h.shape[0]
    s = (xb[:-1, None] + nodes[None, :] * h[:, None]).reshape(-1)
    Y = np.asarray(fn(s), dtype=np.float64).reshape(P, k, -1)
    V = np.vander(nodes, k, increasing=True)                                   # in the unit coordinate
    C = np.linalg.solve(V, Y.transpose(1, 0, 2).reshape(k, -1)).reshape(k, P, -1)
    C = C.transpose(1, 0, 2) / (h[:, None, None] ** np.arange(k)[None, :, None])  # back to s - xb[p]
    pp = PathPoly(np.asarray(xb, dtype=np.float64), np.ascontiguousarray(C))
    for frac in (0.29, 0.71):
        sc = xb[:-1] + frac * h
        want = np.asarray(fn(sc), dtype=np.float64).reshape(P, -1)
        got = pp.derivs(sc, np.arange(P), 0)[0]
        if not np.all(np.abs(got - want) <= 1e-9 * (1.0 + np.ptp(Y) + np.max(np.abs(Y)))):
            raise ValueError(f"`path` is not a polynomial of degree <= {degree} between its breakpoints.")
    return pp


def trajectory_path(tr) -> tuple[PathPoly, str]:
    """A Trajectory's own geometry as q(t): its generator's pieces (``_knots``) or its samples' intervals."""
    knots = getattr(tr, "_knots", None)
    xb = np.asarray(knots if knots is not None else tr.t, dtype=np.float64)
    xb = xb[np.concatenate([[True], np.diff(xb) > 0])]
    if xb.shape[0] < 2:
        raise ValueError("`path` (Trajectory) spans no time.")
    fn = lambda s: tr(np.clip(s, tr.t[0], tr.t[-1])).q      # noqa: E731
    return _check_poly(fit_pieces(fn, xb)), "Trajectory"


def jerk_law(pp, vmax, amax, jmax, grid):
    raise NotImplementedError("jerk-limited time_optimal is not built yet")
