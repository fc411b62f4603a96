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

from ._checks import as_float_array, writable

__all__ = ["PathPoly", "path_from", "resolve_limits", "waypoint_law", "grid_law", "timed_eval", "polygon_path"]

GRID = 1000          # default number of grid intervals of the reachability pass
FIRST = 5            # the first (density-finding) pass has grid // FIRST intervals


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
    """A scipy PPoly's pieces (descending powers) as ascending coefficients; zero-length pieces dropped."""
    c = np.asarray(c, dtype=np.float64)
    xb = np.asarray(xb, dtype=np.float64)
    if c.ndim == 2:
        c = c[:, :, None]
    c = c.reshape(c.shape[0], c.shape[1], -1)
    keep = np.diff(xb) > 0
    if xb.shape[0] >= 2 and not np.all(keep):
        c = c[:, keep]
        xb = np.concatenate([xb[:-1][keep], xb[-1:]])
    return PathPoly(xb, np.ascontiguousarray(np.transpose(c[::-1], (1, 0, 2))))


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


def polygon_path(P: np.ndarray, blend: float, smooth: bool = False) -> tuple[PathPoly, np.ndarray]:
    """Straight segments between waypoints, corners rounded within `blend` of the polygon.

    A corner between unit directions u1, u2 (turning angle theta) is cut at half-length l
    from the waypoint: ``smooth=False`` by the quadratic Bezier (A, P, B), which leaves the
    polygon by l sin(theta) / 4; ``smooth=True`` by the quartic Bezier (A, (A + P) / 2, P,
    (P + B) / 2, B), whose curvature is zero at both ends (a C2 path, for jerk limits), by
    3 l sin(theta) / 16. l is the largest that keeps that within `blend` and half of
    either segment. Returns the path (parameter = arc length on the straight parts, unit
    speed at every blend's ends) and the half-lengths. Reversals are not rounded.
    """
    seg = np.diff(P, axis=0)
    L = np.linalg.norm(seg, axis=1)
    E = seg / np.where(L > 0, L, 1.0)[:, None]
    m = L.shape[0]
    lens = np.zeros(m + 1)            # blend half-length at each point (0 at the ends)
    dev = 3.0 / 16.0 if smooth else 0.25
    for i in range(1, m):
        c = float(np.clip(E[i - 1] @ E[i], -1.0, 1.0))
        sin = math.sqrt(max(0.0, 1.0 - c * c))
        if blend <= 0 or c < -1.0 + 5e-13 or sin < 1e-15:
            continue
        lens[i] = min(0.5 * L[i - 1], 0.5 * L[i], blend / (dev * sin))
    xb, coefs = [0.0], []
    n = P.shape[1]
    K = 5 if smooth else 3
    for i in range(m):
        a = P[i] + lens[i] * E[i]
        straight = L[i] - lens[i] - lens[i + 1]
        if straight > 1e-15 * max(1.0, L[i]):
            C = np.zeros((K, n))
            C[0], C[1] = a, E[i]
            coefs.append(C)
            xb.append(xb[-1] + straight)
        if i + 1 < m and lens[i + 1] > 0:
            l = lens[i + 1]
            du = E[i + 1] - E[i]
            C = np.zeros((K, n))
            C[0] = P[i + 1] - l * E[i]
            C[1] = E[i]
            if smooth:
                C[3] = du / (4.0 * l * l)
                C[4] = -du / (16.0 * l**3)
            else:
                C[2] = du / (4.0 * l)
            coefs.append(C)
            xb.append(xb[-1] + 2.0 * l)
    return PathPoly(np.array(xb), np.ascontiguousarray(np.array(coefs))), lens


# -- limits --------------------------------------------------------------------------------------------

def _limit(value, name: str, n: int, default) -> np.ndarray:
    if value is None:        # robot.vlim is frozen; the kernels take writeable arrays (one signature)
        return np.array(default, dtype=np.float64) if default is not None else np.full(n, np.inf)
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


def _grid(pp: PathPoly, s: np.ndarray) -> np.ndarray:
    """Grid nodes s plus every breakpoint, without near-duplicates, ending exactly at the path's end."""
    xb = pp.xb
    s = np.union1d(s, xb)
    s = s[np.concatenate([[True], np.diff(s) > 1e-12 * max(1.0, abs(xb[-1] - xb[0]))])]
    s[-1] = xb[-1]
    return s


def _solve(mod, pp: PathPoly, s: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
           corners: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(sd^2 at the grid nodes s, path piece per interval) by the reachability kernel; ValueError when
    infeasible or at a cusp. `corners`: `_corner_s(pp)` when the caller has it.
    """
    corners = _corner_s(pp) if corners is None else corners
    work = np.empty((4, s.shape[0]))
    piece = np.empty(s.shape[0] - 1, np.int64)
    status = mod.topp2_grid(pp.coef, pp.xb, s, corners, writable(vmax), writable(amax), work, piece)
    xcap, x, speed2 = work[0], work[2], work[3, :-1]
    _cusps(s, speed2, xcap)
    if status:
        raise ValueError(f"no feasible timing along `path` near s = {s[status - 1]:g} (the limits cannot be met).")
    return x, piece


def grid_law(pp: PathPoly, vmax: np.ndarray, amax: np.ndarray, grid: int = GRID) -> TimeLaw:
    """Reachability analysis with sdd constant per grid interval, on a grid adapted to the solution.

    A first pass on `grid` / 5 even intervals finds where the path acceleration sdd
    changes fastest (there the constant-sdd intervals lose most time); the second
    pass puts `grid` / 2 intervals with a density of 0.2 + 0.8 |jump of sdd| (relative
    to its mean). Every breakpoint of the path is a grid node in both passes.
    """
    from . import _topp_kernels as K

    mod = K.load() or K
    xb = pp.xb
    s1 = _grid(pp, np.linspace(xb[0], xb[-1], max(grid // FIRST, 8) + 1))
    corners = _corner_s(pp)
    x1, _ = _solve(mod, pp, s1, vmax, amax, corners)
    u = np.diff(x1) / (2.0 * np.diff(s1))
    jump = np.abs(np.diff(u))
    w = np.zeros(u.shape[0])
    w[:-1] += jump
    w[1:] += jump
    w = w * np.diff(s1)                                   # weight per unit length -> per interval mass
    mean = w.sum()
    dens = 0.2 * np.diff(s1) / (xb[-1] - xb[0]) + (0.8 * w / mean if mean > 0 else 0.8 * np.diff(s1) / (xb[-1] - xb[0]))
    cum = np.concatenate([[0.0], np.cumsum(dens)])
    s = _grid(pp, np.interp(np.linspace(0.0, cum[-1], max(grid // 2, 8) + 1), cum, s1))
    x, piece = _solve(mod, pp, s, vmax, amax, corners)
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


def _corner_s(pp: PathPoly) -> np.ndarray:
    """The interior breakpoints where q' jumps (a corner: the motion must stop there), sorted."""
    xb = pp.xb
    if xb.shape[0] <= 2:
        return np.empty(0)
    inner = xb[1:-1]
    p = np.arange(1, xb.shape[0] - 1)
    right = pp.derivs(inner, p, 1)[1]
    left = pp.derivs(inner, p - 1, 1)[1]
    scale = np.maximum(np.linalg.norm(right, axis=1), np.linalg.norm(left, axis=1))
    jump = np.linalg.norm(right - left, axis=1) > 1e-9 * np.maximum(scale, 1e-300)
    return np.ascontiguousarray(inner[jump])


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

def timed_eval(pp: PathPoly, law: TimeLaw, t0: float, jerk: bool, compiled: bool = True):
    """ev(times) -> (q, qd, qdd, qddd or None, s): exact along the path's pieces (`compiled`: by the kernel)."""
    T = law.t
    from . import _topp_kernels

    K = _topp_kernels.load() if compiled else None
    if K is not None:
        xb = np.ascontiguousarray(pp.xb)
        arrays = [np.ascontiguousarray(x) for x in (law.t, law.s, law.sd, law.sdd, law.sddd)]
        piece = np.ascontiguousarray(law.piece, dtype=np.int64)

        def ev_kernel(tn):
            tt = writable(np.ascontiguousarray(tn, dtype=np.float64))     # e.g. a trajectory's frozen t
            out = np.empty((4, tt.shape[0], pp.n))
            s = np.empty(tt.shape[0])
            K.law_samples(pp.coef, xb, *arrays, piece, tt, float(t0), out, s)
            return out[0], out[1], out[2], out[3] if jerk else None, s

        return ev_kernel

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
        free = piece < 0
        if np.any(free):
            s = np.clip(s, pp.xb[0], pp.xb[-1])
            piece = np.where(free, pp.piece_of(s), piece)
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
    """A Trajectory's own geometry as q(t): its generator's pieces (``_knots``) or its samples' intervals.

    A trajectory made by `time_optimal` brings its path along (``_geometry``) and is retimed on that.
    """
    geometry = getattr(tr, "_geometry", None)
    if geometry is not None:
        return geometry, "Trajectory"
    knots = getattr(tr, "_knots", None)
    xb = np.asarray(knots if knots is not None else tr.t, dtype=np.float64)
    xb = xb[np.concatenate([[True], np.diff(xb) > 0])]
    if xb.shape[0] < 2:
        raise ValueError("`path` (Trajectory) spans no time.")
    fn = lambda s: tr(np.clip(s, tr.t[0], tr.t[-1])).q      # noqa: E731
    return _check_poly(fit_pieces(fn, xb)), "Trajectory"


def polygon_jerk_law(P: np.ndarray, vmax, amax, jmax) -> tuple[PathPoly, TimeLaw]:
    """Closed-form jerk-limited optimum along the polygon (blend = 0): per segment the rest-to-rest S-curve."""
    from ._jerk import scurve_rest

    pp, _ = polygon_path(P, 0.0)
    E = np.abs(pp.coef[:, 1, :])
    L = np.diff(pp.xb)
    with np.errstate(divide="ignore"):
        lim = [np.min(np.where(E > 0, x[None, :] / E, np.inf), axis=1) * (1.0 - 1e-12) for x in (vmax, amax, jmax)]
    dur, _ = scurve_rest(L, lim[0], lim[1], lim[2])                      # (m, 7)
    signs = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])
    jerk = lim[2][:, None] * signs[None, :]
    m = L.shape[0]
    s0 = np.empty((m, 7))
    sd0 = np.empty((m, 7))
    sdd0 = np.empty((m, 7))
    sv, vv, av = pp.xb[:-1].copy(), np.zeros(m), np.zeros(m)
    for k in range(7):
        s0[:, k], sd0[:, k], sdd0[:, k] = sv, vv, av
        h, jk = dur[:, k], jerk[:, k]
        sv = sv + vv * h + av * h * h / 2 + jk * h**3 / 6
        vv = vv + av * h + jk * h * h / 2
        av = av + jk * h
    keep = (dur > 0).reshape(-1)
    t = np.concatenate([[0.0], np.cumsum(dur.reshape(-1)[keep])])
    piece = np.repeat(np.arange(m), 7)[keep]
    return pp, TimeLaw(t, s0.reshape(-1)[keep], sd0.reshape(-1)[keep], sdd0.reshape(-1)[keep],
                       jerk.reshape(-1)[keep], piece)


def _law_at(law: TimeLaw, tq: np.ndarray, S0: np.ndarray):
    """(integral of s from the law's start, s, sd, sdd right-limit) at times tq, held constant outside the law."""
    T = law.t
    k = np.clip(np.searchsorted(T, tq, side="right") - 1, 0, T.shape[0] - 2)
    h = np.clip(tq - T[k], 0.0, T[k + 1] - T[k])
    u = law.sdd[k]
    s = law.s[k] + law.sd[k] * h + u * h * h / 2
    sd = law.sd[k] + u * h
    S = S0[k] + law.s[k] * h + law.sd[k] * h * h / 2 + u * h**3 / 6
    before, after = tq < T[0], tq >= T[-1]
    S = np.where(before, law.s[0] * (tq - T[0]), S)
    end_s = law.s[-1] + law.sd[-1] * (T[-1] - T[-2]) + law.sdd[-1] * (T[-1] - T[-2]) ** 2 / 2
    S = np.where(after, S0[-1] + end_s * (tq - T[-1]), S)
    s = np.where(before, law.s[0], np.where(after, end_s, s))
    sd = np.where(before | after, 0.0, sd)
    u = np.where(before | after, 0.0, u)
    return S, s, sd, u


def filter_law(law: TimeLaw, tau: float) -> TimeLaw:
    """The time law averaged over a moving window of `tau` (s(t) -> mean of s over [t - tau, t]).

    Velocity and acceleration along the path become window means of the old ones, and the path jerk
    (sdd(t) - sdd(t - tau)) / tau is finite and piecewise constant. The motion takes tau longer.
    """
    T = law.t
    h = np.diff(T)
    S0 = np.concatenate([[0.0], np.cumsum(law.s * h + law.sd * h * h / 2 + law.sdd * h**3 / 6)])
    knots = np.unique(np.concatenate([T, T + tau]))
    a = knots[:-1]
    S1, s1, sd1, u1 = _law_at(law, a, S0)
    S2, s2, sd2, u2 = _law_at(law, a - tau, S0)
    t = knots - T[0]
    return TimeLaw(t, (S1 - S2) / tau, (s1 - s2) / tau, (sd1 - sd2) / tau, (u1 - u2) / tau,
                   np.full(a.shape[0], -1, np.int64))


def _split_at_stops(law: TimeLaw, pp: PathPoly) -> list[TimeLaw]:
    """The law cut at interior instants of rest on a corner (q' jumps there): each part is filtered on its own."""
    xb = pp.xb
    inner = xb[1:-1]
    if inner.size == 0:
        return [law]
    p = np.arange(1, xb.shape[0] - 1)
    right = pp.derivs(inner, p, 1)[1]
    left = pp.derivs(inner, p - 1, 1)[1]
    scale = np.maximum(np.linalg.norm(right, axis=1), np.linalg.norm(left, axis=1))
    corners = inner[np.linalg.norm(right - left, axis=1) > 1e-9 * np.maximum(scale, 1e-300)]
    cut = [0]
    for c in corners:
        k = int(np.argmin(np.abs(law.s - c)))
        if law.sd[k] == 0.0 and 0 < k:
            cut.append(k)
    cut.append(law.s.shape[0])
    parts = []
    for lo, hi in zip(cut[:-1], cut[1:]):
        parts.append(TimeLaw(law.t[lo:hi + 1] - law.t[lo], law.s[lo:hi], law.sd[lo:hi], law.sdd[lo:hi],
                             law.sddd[lo:hi], law.piece[lo:hi]))
    return parts


def _concat(parts: list[TimeLaw]) -> TimeLaw:
    t, off = [np.zeros(1)], 0.0
    for p in parts:
        t.append(p.t[1:] + off)
        off += p.t[-1]

    def cat(name):
        return np.concatenate([getattr(p, name) for p in parts])

    return TimeLaw(np.concatenate(t), cat("s"), cat("sd"), cat("sdd"), cat("sddd"), cat("piece"))


def _bounds(pp: PathPoly, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """(4, M, n): bounds of the 1st to 4th derivative magnitudes on [s0, s1] per row (Taylor sums per piece)."""
    p0, p1 = pp.piece_of(s0), pp.piece_of(np.maximum(s1, s0))
    out = np.zeros((4, s0.shape[0], pp.n))
    for off in range(int(np.max(p1 - p0)) + 1 if s0.size else 0):
        p = np.minimum(p0 + off, p1)
        lo = np.maximum(s0, pp.xb[p])
        hi = np.minimum(np.maximum(s1, s0), pp.xb[p + 1])
        w = np.maximum(hi - lo, 0.0)[:, None]
        C = pp.coef[p]                                    # (M, K, n), local to the piece start
        K = C.shape[1]
        loc = (lo - pp.xb[p])[:, None]
        T = np.zeros_like(C)                              # Taylor coefficients at lo
        for i in range(K):
            for k in range(i, K):
                T[:, i] += math.comb(k, i) * C[:, k] * loc ** (k - i)
        for d in range(1, 5):
            acc = np.zeros((s0.shape[0], pp.n))
            for i in range(d, K):
                acc += np.abs(T[:, i]) * (math.factorial(i) / math.factorial(i - d)) * w ** (i - d)
            out[d - 1] = np.maximum(out[d - 1], acc)
    return out


def _interval_ratios(pp: PathPoly, h, s0, sd0, a0, j3, vmax, amax, jmax) -> np.ndarray:
    """(M, 3) rigorous upper bounds of max |qd| / vmax, |qdd| / amax, |qddd| / jmax over each interval."""
    s1 = s0 + sd0 * h + a0 * h * h / 2 + j3 * h**3 / 6
    sd1 = sd0 + a0 * h + j3 * h * h / 2
    a1 = a0 + j3 * h
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(j3 != 0, -a0 / np.where(j3 != 0, j3, 1.0), -1.0)
    inside = (tv > 0) & (tv < h)
    sdv = np.where(inside, sd0 + a0 * tv + j3 * tv * tv / 2, 0.0)
    sdM = np.maximum(np.maximum(np.abs(sd0), np.abs(sd1)), np.abs(sdv))[:, None]
    aM = np.maximum(np.abs(a0), np.abs(a1))[:, None]
    jM = np.abs(j3)[:, None]
    lo, hi = np.clip(np.minimum(s0, s1), pp.xb[0], pp.xb[-1]), np.clip(np.maximum(s0, s1), pp.xb[0], pp.xb[-1])
    Q = _bounds(pp, lo, hi)
    bj = Q[2] * sdM**3 + 3 * Q[1] * sdM * aM + Q[0] * jM
    bdj = Q[3] * sdM**4 + 6 * Q[2] * sdM**2 * aM + 3 * Q[1] * aM**2 + 4 * Q[1] * sdM * jM
    ends = []
    for s_, sd_, a_ in ((s0, sd0, a0), (s1, sd1, a1)):
        sc = np.clip(s_, pp.xb[0], pp.xb[-1])
        d = pp.derivs(sc, pp.piece_of(sc), 3)
        x, y = sd_[:, None], a_[:, None]
        ends.append((np.abs(d[1] * x), np.abs(d[2] * x * x + d[1] * y),
                     np.abs(d[3] * x**3 + 3 * d[2] * x * y + d[1] * j3[:, None])))
    H = h[:, None]
    v = np.maximum(ends[0][0], ends[1][0]) + H * H / 8 * bj
    a = np.maximum(ends[0][1], ends[1][1]) + H * H / 8 * bdj
    j = np.maximum(ends[0][2], ends[1][2]) + H / 2 * bdj
    return np.stack([np.max(v / vmax, axis=1), np.max(a / amax, axis=1), np.max(j / jmax, axis=1)], axis=1)


def verify_law(pp: PathPoly, law: TimeLaw, vmax, amax, jmax, depth: int = 4, split: int = 8) -> np.ndarray:
    """Upper bounds of max |qd| / vmax, |qdd| / amax, |qddd| / jmax over the whole motion, rigorous.

    Per interval: the exact values at both ends, plus (h^2 / 8) max |f''| (velocity, acceleration) or
    (h / 2) max |f'| (jerk), those maxima bounded by interval arithmetic on s, sd, sdd, sddd and the
    path's derivative bounds over the interval's stretch of path. Intervals whose bound exceeds 1 are
    split into `split` equal parts (their exact states at the new starts) and bounded again, `depth` times.
    """
    h = np.diff(law.t)
    s0, sd0, a0, j3 = law.s, law.sd, law.sdd, law.sddd
    vmax, amax, jmax = (writable(np.ascontiguousarray(x, dtype=np.float64)) for x in (vmax, amax, jmax))
    worst = np.zeros(3)
    from . import _topp_kernels as K

    mod = K.load()
    for level in range(depth + 1):
        if mod is not None:
            r = np.empty((h.shape[0], 3))
            mod.verify_intervals(pp.coef, pp.xb, np.ascontiguousarray(h), np.ascontiguousarray(s0),
                                 np.ascontiguousarray(sd0), np.ascontiguousarray(a0), np.ascontiguousarray(j3),
                                 vmax, amax, jmax, r)
        else:
            r = _interval_ratios(pp, h, s0, sd0, a0, j3, vmax, amax, jmax)
        bad = np.any(r > 1.0, axis=1)
        worst = np.maximum(worst, r[~bad].max(axis=0)) if np.any(~bad) else worst
        if not np.any(bad) or level == depth:
            return np.maximum(worst, r[bad].max(axis=0)) if np.any(bad) else worst
        hb = h[bad] / split
        k = np.arange(split)[None, :] * hb[:, None]                 # sub-interval starts (rows, split)
        sb, vb, ab, jb = (x[bad][:, None] for x in (s0, sd0, a0, j3))
        s0 = (sb + vb * k + ab * k * k / 2 + jb * k**3 / 6).reshape(-1)
        sd0 = (vb + ab * k + jb * k * k / 2).reshape(-1)
        a0 = (ab + jb * k).reshape(-1)
        j3 = np.broadcast_to(jb, k.shape).reshape(-1)
        h = np.repeat(hb, split)
    return worst


def jerk_law(pp: PathPoly, vmax, amax, jmax, grid: int = GRID) -> TimeLaw:
    """Jerk-limited timing: the second-order optimum with headroom, window-averaged, verified, adjusted.

    Starts from limits 1 % below vmax and amax and a window tau = 2 max(amax / jmax); while the
    verified bound of a limit is above 1, doubles the headroom (velocity, acceleration) or widens
    the window (jerk), and repeats.
    """
    eps = 0.01
    tau = 2.0 * float(np.max(amax / jmax))
    for _ in range(12):
        base = grid_law(pp, vmax * (1 - eps), amax * (1 - eps), grid)
        law = _concat([filter_law(part, tau) for part in _split_at_stops(base, pp)])
        r = verify_law(pp, law, vmax, amax, jmax)
        if np.all(r <= 1.0):
            return law
        if r[0] > 1.0 or r[1] > 1.0:
            eps = min(0.5, 2.0 * eps)
        if r[2] > 1.0:
            tau *= max(1.25, float(r[2]))
    raise ValueError("no jerk-limited timing found along `path` within the limits (the verification kept failing).")
