"""Internal kernels of `kinchain.traj`: argument checks, polynomial and blend evaluators.

Every evaluator is a closure ``ev(times) -> arrays`` built once per trajectory and
called again by ``Trajectory.__call__``; all are vectorised over samples and joints.
Public documentation lives in `kinchain.traj` and docs/trajectories.md.
"""

from __future__ import annotations

import numbers

import numpy as np

from ._checks import as_batch, as_float_array, check_finite, check_positive

# relative safety margin so that round-off never pushes a designed peak past vmax / amax
_MARGIN = 1.0 - 1e-12


def _steps_or_times(t) -> tuple:
    """(N, None) for an int number of steps, (None, times) for a time vector."""
    if isinstance(t, numbers.Integral) and not isinstance(t, bool):
        if t < 2:
            raise ValueError(f"`t` as a number of steps must be >= 2; got {t}.")
        return int(t), None
    if isinstance(t, (bool, numbers.Real)):
        raise TypeError(f"`t` must be an int number of steps or a 1-D time vector; got {t!r}.")
    times = np.array(as_float_array(t, "t"), dtype=np.float64, copy=True)
    if times.ndim != 1 or times.shape[0] < 2:
        raise ValueError(f"`t` as a time vector must be 1-D with at least 2 entries; got shape {times.shape}.")
    if not (np.diff(times) > 0).all() or not np.isfinite(times[0] + times[-1]):   # NaN fails `> 0`
        check_finite(times, "t")
        raise ValueError("`t` must be strictly increasing.")
    return None, times


def _time_grid(t, duration, default: float = 1.0) -> tuple[np.ndarray, float, float]:
    """Sample times, start time and duration for generators with a fixed or default duration."""
    steps, times = _steps_or_times(t)
    if times is not None:
        if duration is not None:
            raise ValueError("`duration` can only be given with an int `t`; a time vector sets it.")
        return times, float(times[0]), float(times[-1] - times[0])
    T = default if duration is None else check_positive(duration, "duration")
    return np.linspace(0.0, T, steps), 0.0, T


def _vector(x, name: str) -> np.ndarray:
    arr = np.array(as_float_array(x, name), dtype=np.float64, copy=True, ndmin=1)
    if arr.ndim != 1:
        raise ValueError(f"`{name}` must have shape (n,); got {arr.shape}.")
    if not np.isfinite(arr).all():
        check_finite(arr, name)
    return arr


def _endpoints(q0, q1) -> list[np.ndarray]:
    q0, q1 = _vector(q0, "q0"), _vector(q1, "q1")
    if q1.shape != q0.shape:
        raise ValueError(f"`q1` must have shape {q0.shape} like `q0`; got {q1.shape}.")
    return [q0, q1]


def _like(x, name: str, n: int, *, positive: bool = False) -> np.ndarray:
    """A scalar or (n,) vector broadcast to (n,)."""
    if isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) and (not positive or x > 0):
        return np.full(n, float(x))     # fast path for the common scalar defaults
    arr = np.array(as_float_array(x, name), dtype=np.float64, copy=True)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, n)):
        raise ValueError(f"`{name}` must be a scalar or have shape ({n},); got {arr.shape}.")
    arr = np.broadcast_to(arr, (n,)).copy()
    if np.any(np.isnan(arr)):
        raise ValueError(f"`{name}` must not contain NaN.")
    if positive and np.any(~(arr > 0)):
        raise ValueError(f"`{name}` must be > 0 in every entry; got {arr.tolist()}.")
    if not positive:
        check_finite(arr, name)
    return arr


# Hermite bases: row k holds the tau^0..tau^d coefficients of the basis function that
# multiplies boundary value k; _POW[k] is the power of the duration T that value carries.
_CUBIC = np.array([[1, 0, -3, 2], [0, 1, -2, 1], [0, 0, 3, -2], [0, 0, -1, 1]], dtype=float)


_CUBIC_POW = np.array([0, 1, 0, 1])          # q0, T qd0, q1, T qd1


_QUINTIC = np.array([[1, 0, 0, -10, 15, -6], [0, 1, 0, -6, 8, -3], [0, 0, 0.5, -1.5, 1.5, -0.5],
                     [0, 0, 0, 10, -15, 6], [0, 0, 0, -4, 7, -3], [0, 0, 0, 0.5, -1, 0.5]])


_QUINTIC_POW = np.array([0, 1, 2, 0, 1, 2])  # q0, T qd0, T^2 qdd0, q1, T qd1, T^2 qdd1


def _derivative_bases(C):
    k = np.arange(C.shape[1], dtype=float)
    dC = C[:, 1:] * k[1:]               # first derivative coefficients (tau^0 .. tau^(d-2))
    return C, dC, dC[:, 1:] * k[1:-1]


_DERIVS = {C.shape[1]: _derivative_bases(C) for C in (_CUBIC, _QUINTIC)}


def _scaled_basis(q0, q1):
    """(4, 3n) matrix B with [1, s, s_dot, s_ddot] @ B = [q0 + s D, s_dot D, s_ddot D], D = q1 - q0."""
    n, D = q0.shape[0], q1 - q0
    big = np.zeros((4, 3 * n))
    big[0, :n], big[1, :n], big[2, n:2 * n], big[3, 2 * n:] = q0, D, D, D
    return big


def _scaled(S, big, q1):
    """q, qd, qdd from S = [1, s, s_dot, s_ddot] (M, 4) in one matrix product.

    With s in [0, 1] the result never leaves [q0, q1] (one rounding per entry) and
    rows with s == 1 are q1 exactly.
    """
    n = q1.shape[0]
    out = S @ big
    q = out[:, :n]
    q[S[:, 1] == 1.0] = q1
    return q, out[:, n:2 * n], out[:, 2 * n:]


def _poly_eval(C, P, values, t0, T, at_rest, raw=False):
    """Evaluator for q(t) = sum_k basis_k(tau) T^P[k] values[k], tau = (t - t0) / T in [0, 1].

    One matrix product per derivative on the per-joint coefficients; at tau = 0
    and tau = 1 the prescribed boundary values are returned exactly.
    """
    d, n = C.shape[1], values.shape[1]
    m = d // 2                          # boundary conditions per end: q, qd (, qdd)
    if at_rest:                         # q = q0 + s(tau) D: only the scalar s, s_dot, s_ddot per sample
        coefs = np.zeros((d, 4))         # columns 1, s, s_dot, s_ddot
        coefs[0, 0] = 1.0
        for j, B in enumerate(_DERIVS[d]):
            coefs[: d - j, j + 1] = B[m] / T ** j
        big = _scaled_basis(values[0], values[m])
    else:                               # q, qd, qdd side by side: one matrix product per call
        coefs = np.zeros((d, 3 * n))
        for j, B in enumerate(_DERIVS[d]):
            coefs[: d - j, j * n:(j + 1) * n] = B.T @ (values * T ** (P - j)[:, None])

    def ev(times):
        tau = np.clip((times - t0) / T, 0.0, 1.0)
        powers = np.empty((d, tau.shape[0]))             # rows 1, tau, tau^2, ...
        powers[0], powers[1] = 1.0, tau
        for j in range(2, d):
            np.multiply(powers[j - 1], tau, out=powers[j])
        allq = powers.T @ coefs
        if at_rest:                     # s kept in [0, 1]
            np.clip(allq[:, 1], 0.0, 1.0, out=allq[:, 1])
            return allq if raw else _scaled(allq, big, values[m])
        out = [allq[:, :n], allq[:, n:2 * n], allq[:, 2 * n:]]
        for end, rows in ((0, tau == 0.0), (m, tau == 1.0)):
            if rows.any():
                for j in range(m):
                    out[j][rows] = values[end + j]
        return tuple(out)

    return ev


def _lspb_scaling(t0, T, V, tb):
    """Evaluator of S = [1, s, s_dot, s_ddot] (M, 4): blend A t^2 / 2, line V (t - tb / 2), blend to 1."""
    A = V / tb if tb > 0 else 0.0

    def ev(times):
        S = np.zeros((times.shape[0], 4))
        S[:, 0] = 1.0
        if T == 0.0:                    # no motion: already there
            S[:, 1] = 1.0
            return S
        tt = np.clip(times - t0, 0.0, T)
        rest = T - tt
        first, last = tt < tb, tt > T - tb
        S[:, 1] = np.where(first, 0.5 * A * tt ** 2, np.where(last, 1.0 - 0.5 * A * rest ** 2, V * (tt - 0.5 * tb)))
        np.clip(S[:, 1], 0.0, 1.0, out=S[:, 1])
        S[:, 2] = np.where(first, A * tt, np.where(last, A * rest, V))
        S[:, 3] = np.where(first, A, np.where(last, -A, 0.0))
        return S

    return ev


def _lspb_eval(q0, q1, t0, T, V, tb):
    """Evaluator for q = q0 + s(t) (q1 - q0) with the LSPB scaling."""
    scaling, big = _lspb_scaling(t0, T, V, tb), _scaled_basis(q0, q1)

    def ev(times):
        return _scaled(scaling(times), big, q1)

    return ev


def _lspb_fixed(T, vs, as_):
    """Cruise speed V of the scaling for a given duration; vs, as_ are the scaled limits."""
    V_lo = 2.0 / (T + np.sqrt(max(T * T - 4.0 / as_, 0.0)))   # smallest V with accel <= as_
    if vs <= 1.0 / T:
        raise ValueError("`vmax` is too small for the duration: the slowest joint needs a peak speed "
                         f"above {1.0 / (T * vs):.6g} x vmax to arrive in {T:g} s.")
    if as_ < 4.0 / T ** 2:
        raise ValueError("`amax` is too small for the duration: arriving in "
                         f"{T:g} s needs {4.0 / (T * T * as_):.6g} x amax.")
    if V_lo > vs:
        raise ValueError(f"`vmax` and `amax` together are too small for the duration {T:g} s: "
                         "raise either limit or the duration.")
    return float(np.clip(1.5 / T, V_lo, min(vs, 2.0 / T)))


def _lspb_min_time(vs, as_):
    """Duration and cruise speed of the fastest scaling within the scaled limits."""
    if np.isinf(vs) and np.isinf(as_):
        return 0.0, np.inf
    if np.isinf(as_):                    # only vmax: blends of a third of the duration
        return 1.5 / vs, vs
    if np.isinf(vs):                     # only amax: same shape, accel at the limit
        T = np.sqrt(4.5 / as_)
        return T, 1.5 / T
    if vs * vs >= as_:                   # vmax not reachable: triangular profile
        V = np.sqrt(as_)
        return 2.0 / V, V
    return 1.0 / vs + vs / as_, vs


def _via_eval(P, a, b, vel, t0):
    """Evaluator for lines L_k(t) = P[k] + vel[k] (t - a[k]) joined by blends of width b centred at a.

    `vel` is (K + 2, n) with zero rows first and last (standing before and after);
    line k of the motion is row k + 1. Blend k turns vel[k] into vel[k + 1].
    """
    K = a.shape[0] - 1
    starts, ends = a - 0.5 * b, a + 0.5 * b
    dv = np.diff(vel, axis=0)                                   # (K + 1, n)
    acc = np.divide(dv, b[:, None], out=np.zeros_like(dv), where=b[:, None] > 0)
    anchor_t = np.concatenate([[a[0]], a])                      # line k-1 passes P[max(k-1, 0)] at anchor
    anchor_p = np.concatenate([P[:1], P])

    def ev(times):
        tt = np.clip(times - t0, 0.0, ends[-1])
        i = np.clip(np.searchsorted(starts, tt, side="right") - 1, 0, K)   # last blend started
        blend = (tt < ends[i]) | (i == K)
        last = i == K
        # line before blend i (index i in vel); for the last blend, write it from its end instead
        line_q = anchor_p[i] + vel[i] * (tt - anchor_t[i])[:, None]
        du = (tt - starts[i])[:, None]
        q_prev = line_q + 0.5 * acc[i] * du ** 2
        ue = (ends[K] - tt)[:, None]
        q_last = P[K] + 0.5 * acc[K] * ue ** 2
        on_line = anchor_p[i + 1] + vel[i + 1] * (tt - anchor_t[i + 1])[:, None]
        q = np.where(blend[:, None], np.where(last[:, None], q_last, q_prev), on_line)
        qd_blend = np.where(last[:, None], 0.0 - acc[K] * ue, vel[i] + acc[i] * du)
        qd = np.where(blend[:, None], qd_blend, vel[i + 1])
        qdd = np.where(blend[:, None], acc[i], 0.0)
        return q, qd, qdd

    return ev


def _via_layout(P, durations, vmax, amax, blend):
    """Anchor times a (K + 1,), blend widths b (K + 1,) and line velocities (K, n)."""
    K, n = P.shape[0] - 1, P.shape[1]
    dP = np.diff(P, axis=0)
    if durations is not None:
        if vmax is not None or amax is not None:
            raise ValueError("give either `durations` (with optional `blend`) or `vmax` "
                             "(with optional `amax` or `blend`), not both.")
        d = _like(durations, "durations", K, positive=True)
        check_finite(d, "durations")
        b = _like(0.2 * d.min() if blend is None else blend, "blend", K + 1, positive=True)
        a = np.concatenate([[0.0], np.cumsum(d)])
        a[0], a[-1] = 0.5 * b[0], a[-1] - 0.5 * b[-1]
        g = np.diff(a)
    else:
        if vmax is None:
            raise ValueError("`via_points` needs `durations` or `vmax`.")
        vm = _like(vmax, "vmax", n, positive=True) * _MARGIN
        g = np.max(np.abs(dP) / vm, axis=1)
        if np.any(g == 0) or not np.all(np.isfinite(g)):
            k = int(np.flatnonzero(~(np.isfinite(g) & (g > 0)))[0])
            raise ValueError(f"`points` {k} and {k + 1} are equal (or `vmax` is inf): with `vmax` that segment "
                             "takes no time; give `durations` instead.")
        if amax is not None:
            if blend is not None:
                raise ValueError("give `amax` or `blend`, not both.")
            am = _like(amax, "amax", n, positive=True) * _MARGIN
            vel = np.vstack([np.zeros(n), dP / g[:, None], np.zeros(n)])
            b = np.max(np.abs(np.diff(vel, axis=0)) / am, axis=1)
            lam = np.sqrt(max(1.0, np.max((b[:-1] + b[1:]) / (2.0 * g)))) * (1.0 + 1e-12)
            g, b = g * lam, b / lam          # uniform slow-down until the blends fit
        else:
            b = _like(0.2 * g.min() if blend is None else blend, "blend", K + 1, positive=True)
        a = 0.5 * b[0] + np.concatenate([[0.0], np.cumsum(g)])
    over = (b[:-1] + b[1:]) / 2.0 - g
    if np.any(g <= 0) or np.any(over > 1e-12 * np.abs(g)):
        k = int(np.argmax(over))
        raise ValueError(f"`blend` is too long: the blends at points {k} and {k + 1} overlap in segment {k}; "
                         "shorten `blend` or lengthen `durations`.")
    return a, b, dP / g[:, None]


def _check_degree(degree) -> int:
    if isinstance(degree, bool) or not isinstance(degree, numbers.Integral):
        raise TypeError(f"`degree` must be an int; got {type(degree).__name__}.")
    if not 1 <= int(degree) <= 5:
        raise ValueError(f"`degree` must be 1, 2, 3, 4 or 5; got {degree}.")
    return int(degree)


def _scaling_eval(scaling: str, t0: float, T: float):
    """Evaluator of S = [1, s, s_dot, s_ddot] (M, 4), s from 0 to 1 and in [0, 1]."""
    if scaling == "quintic":
        V = np.zeros((6, 1))
        V[3] = 1.0
        return _poly_eval(_QUINTIC, _QUINTIC_POW, V, t0, T, True, raw=True)
    return _lspb_scaling(t0, T, 1.5 / T, T / 3.0)


def _pose(T, name):
    T = as_batch(T, name, (4, 4))
    if T.shape != (4, 4):
        raise ValueError(f"`{name}` must have shape (4, 4); got {T.shape}.")
    T = np.array(T, dtype=np.float64, copy=True)
    R = T[:3, :3]
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (np.isfinite(T).all() and abs(det - 1.0) <= 1e-6 and np.abs(R.T @ R - np.eye(3)).max() <= 1e-6
            and T[3].tolist() == [0.0, 0.0, 0.0, 1.0]):
        check_finite(T, name)
        raise ValueError(f"`{name}` must be a rigid transform (orthonormal R, det +1, last row 0 0 0 1).")
    return T


def _rotvec(R: np.ndarray) -> np.ndarray:
    """log of one rotation matrix as a rotation vector (closed form; robust near 0 and pi)."""
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    w = np.array([h - f, c - g, d - b])             # 2 sin(angle) axis
    cos = min(1.0, max(-1.0, 0.5 * (a + e + i - 1.0)))
    sin2 = float(np.sqrt(w @ w))                     # 2 sin(angle)
    angle = float(np.arctan2(0.5 * sin2, cos))
    if angle < 1e-6:
        return 0.5 * w * (1.0 + angle * angle / 6.0)
    if np.pi - angle > 1e-3:
        return w * (angle / sin2)
    S = 0.5 * (R + R.T) - cos * np.eye(3)            # (1 - cos) k k^T
    j = int(np.argmax(np.diag(S)))
    k = S[j] / np.sqrt(S[j, j] * (1.0 - cos))
    return angle * (k if k @ w >= 0 else -k)


def _hermite_eval(t, q, qd):
    """Piecewise cubic Hermite through samples (q, qd) at t: the resampler for hand-built trajectories."""
    def ev(tn):
        i = np.clip(np.searchsorted(t, tn, side="right") - 1, 0, t.shape[0] - 2)
        h = (t[i + 1] - t[i])[:, None]
        safe = np.where(h > 0, h, 1.0)
        u = np.where(h > 0, (tn[:, None] - t[i][:, None]) / safe, 0.0)
        h00, h10, h01, h11 = 1 - 3 * u**2 + 2 * u**3, u - 2 * u**2 + u**3, 3 * u**2 - 2 * u**3, u**3 - u**2
        d00, d10, d01, d11 = -6 * u + 6 * u**2, 1 - 4 * u + 3 * u**2, 6 * u - 6 * u**2, 3 * u**2 - 2 * u
        e00, e10, e01, e11 = -6 + 12 * u, -4 + 6 * u, 6 - 12 * u, 6 * u - 2
        q0, q1, v0, v1 = q[i], q[i + 1], qd[i], qd[i + 1]
        pos = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        vel = (d00 * q0 + d01 * q1) / safe + d10 * v0 + d11 * v1
        acc = (e00 * q0 + e01 * q1) / safe**2 + (e10 * v0 + e11 * v1) / safe
        return pos, vel, acc

    return ev
