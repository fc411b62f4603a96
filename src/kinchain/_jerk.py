"""Jerk-limited state-to-state motion: the machinery behind `kinchain.traj.jerk_limited`.

A profile is, per joint, a list of phases with constant jerk: phase start times
``T (..., n, P + 1)``, the jerk ``j (..., n, P)`` and the state (position,
velocity, acceleration) at each phase start. `profile_eval` evaluates it exactly
(cubic per phase).

Rest-to-rest moves (all boundary velocities and accelerations zero) are
solved here in closed form, batched: per joint the classic seven-phase
S-curve (jerk up, constant acceleration, jerk down, cruise, and mirrored) at
the limits, the joints synchronised to the slowest by scaling time (velocity,
acceleration, jerk shrink by c, c^2, c^3). The duration is then the slowest
joint's minimum time, which is Ruckig's: for rest-to-rest moves no duration
above a joint's minimum is blocked. Moves with nonzero boundary states go to
Ruckig (PyPI ``ruckig``, the ``timing`` extra), whose profiles are read back
into the same form.
"""

from __future__ import annotations

import numpy as np

from ._checks import writable

__all__ = ["scurve_rest", "rest_profiles", "ruckig_profiles", "profile_eval", "integrate_phases", "rest_move",
           "rest_batch"]


def scurve_rest(D: np.ndarray, v: np.ndarray, a: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-time rest-to-rest S-curve over distances D >= 0: (phase durations (..., 7), total time (...)).

    Phases: +j, 0, -j, 0 (cruise), -j, 0, +j with durations t1, t2, t1, t4, t1, t2, t1.
    """
    D, v, a, j = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (D, v, a, j)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        vr = a * a / j                                     # velocity gained while the acceleration ramps to a and back

        def accel(vp):                                     # (t1, t2) to reach vp from rest
            ramp = vp >= vr
            t1 = np.where(ramp, a / j, np.sqrt(vp / j))
            t2 = np.where(ramp, vp / a - a / j, 0.0)
            return t1, t2

        t1, t2 = accel(v)
        dacc = v * (2 * t1 + t2) / 2
        cruise = (2 * dacc <= D) & np.isfinite(v)
        t4 = np.where(cruise, (D - 2 * dacc) / np.where(cruise, v, 1.0), 0.0)
        vp1 = a / 2 * (-a / j + np.sqrt((a / j) ** 2 + 4 * D / a))
        vp = np.where(vp1 >= vr, vp1, np.cbrt(D * D * j / 4))
        vp = np.where(cruise, v, vp)
        t1, t2 = accel(vp)
        t4 = np.where(cruise, t4, 0.0)
    zero = D <= 0
    t1, t2, t4 = (np.where(zero, 0.0, x) for x in (t1, t2, t4))
    dur = np.stack([t1, t2, t1, t4, t1, t2, t1], axis=-1)
    return dur, dur.sum(axis=-1)


_SIGNS = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])


def integrate_phases(p0, v0, a0, dur, jerk):
    """States at every phase start (and the end) from the start state: arrays (..., P + 1) each."""
    P = dur.shape[-1]
    shape = dur.shape[:-1] + (P + 1,)
    p, v, a = np.empty(shape), np.empty(shape), np.empty(shape)
    p[..., 0], v[..., 0], a[..., 0] = p0, v0, a0
    for k in range(P):
        h, jk = dur[..., k], jerk[..., k]
        a[..., k + 1] = a[..., k] + jk * h
        v[..., k + 1] = v[..., k] + a[..., k] * h + jk * h * h / 2
        p[..., k + 1] = p[..., k] + v[..., k] * h + a[..., k] * h * h / 2 + jk * h**3 / 6
    return p, v, a


def rest_profiles(q0, q1, vmax, amax, jmax):
    """Synchronised rest-to-rest profiles, batched over leading dims: (T (..., n, 8), j (..., n, 7), duration (...)).

    Each joint's S-curve is stretched in time by c = duration / its own minimum time.
    """
    dq = q1 - q0
    D = np.abs(dq)
    dur, Tmin = scurve_rest(D, vmax, amax, jmax)
    total = Tmin.max(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(Tmin > 0, total[..., None] / np.where(Tmin > 0, Tmin, 1.0), 1.0)
    dur = dur * c[..., None]
    with np.errstate(invalid="ignore"):
        jerk = np.sign(dq)[..., None] * (jmax / c**3)[..., None] * _SIGNS
    jerk = np.where(D[..., None] > 0, jerk, 0.0)
    T = np.concatenate([np.zeros(dur.shape[:-1] + (1,)), np.cumsum(dur, axis=-1)], axis=-1)
    T[..., -1] = total[..., None]           # every joint ends exactly at the common duration
    return T, jerk, total


def ruckig_profiles(q0, q1, qd0, qdd0, qd1, qdd1, vmax, amax, jmax):
    """One problem through Ruckig: (T (n, P + 1), jerk (n, P), p, v, a at phase starts (n, P + 1), duration)."""
    try:
        from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory
    except ImportError:   # pragma: no cover - the timing extra
        raise ImportError("jerk_limited with nonzero boundary velocities or accelerations needs PyPI `ruckig` "
                          "(pip install 'kinchain[timing]').") from None
    n = q0.shape[0]
    inp = InputParameter(n)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity, inp.target_velocity = qd0.tolist(), qd1.tolist()
    inp.current_acceleration, inp.target_acceleration = qdd0.tolist(), qdd1.tolist()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax.tolist(), amax.tolist(), jmax.tolist()
    tr = Trajectory(n)
    try:
        res = Ruckig(n).calculate(inp, tr)
    except RuckigError as exc:        # invalid input: invalid input, e.g. a target state beyond the limits
        msg = " ".join(str(exc).replace("[ruckig]", "").split())
        raise ValueError(f"no jerk-limited motion between these states: {msg}") from None
    if res not in (Result.Working, Result.Finished):
        raise ValueError(f"no jerk-limited motion between these states within the limits (Ruckig: {res.name}); "
                         "a boundary state outside `vmax`/`amax` cannot be reached or left.")
    rows = []
    for prof in tr.profiles[0]:
        b = prof.brake
        bt = [t for t in b.t if t > 0] if b.duration > 0 else []
        nb = len(bt)
        dur = list(bt) + list(prof.t)
        jer = list(b.j[:nb]) + list(prof.j)
        rows.append((dur, jer, (b.p[0], b.v[0], b.a[0]) if nb else (prof.p[0], prof.v[0], prof.a[0])))
    P = max(len(r[0]) for r in rows)
    dur = np.zeros((n, P))
    jerk = np.zeros((n, P))
    start = np.zeros((3, n))
    for i, (d, jr, st) in enumerate(rows):
        dur[i, P - len(d):], jerk[i, P - len(d):] = d, jr     # pad with empty phases in front
        start[:, i] = st
    p, v, a = integrate_phases(start[0], start[1], start[2], dur, jerk)
    T = np.concatenate([np.zeros((n, 1)), np.cumsum(dur, axis=-1)], axis=-1)
    total = float(tr.duration)
    T[:, -1] = total                      # the joints end together (Ruckig's profiles agree to round-off)
    p[:, -1], v[:, -1], a[:, -1] = q1, qd1, qdd1
    return T, jerk, p, v, a, total


def profile_eval(T, jerk, p, v, a, K=None):
    """ev(times) -> (q, qd, qdd, qddd), exact, for one problem: T (n, P + 1), jerk (n, P), states (n, P + 1).

    `K`: the compiled kernel module (`_topp_kernels`), or None for the NumPy version.
    """
    n, P = jerk.shape

    def ev_kernel(tn):
        tt = np.ascontiguousarray(tn, dtype=np.float64)
        out = [np.empty((tt.shape[0], n)) for _ in range(4)]
        K.eval_phases(T, jerk, p, v, a, tt, *out)
        return tuple(out)

    def ev(tn):
        tt = np.asarray(tn, dtype=np.float64)
        out = [np.empty((tt.shape[0], n)) for _ in range(4)]
        for i in range(n):
            k = np.clip(np.searchsorted(T[i], tt, side="right") - 1, 0, P - 1)
            h = np.clip(tt - T[i, k], 0.0, None)
            after = tt >= T[i, -1]
            jk = np.where(after, 0.0, jerk[i, k])
            h = np.where(after, 0.0, h)
            kk = np.where(after, P, k)
            pa, va, aa = p[i, kk], v[i, kk], a[i, kk]
            out[0][:, i] = pa + va * h + aa * h * h / 2 + jk * h**3 / 6
            out[1][:, i] = va + aa * h + jk * h * h / 2
            out[2][:, i] = aa + jk * h
            out[3][:, i] = jk
        return tuple(out)

    return ev_kernel if K is not None else ev


def rest_move(q0, q1, v, a, j, K=None):
    """One synchronised rest-to-rest move: (T, jerk, p, v, a, duration), compiled when `K` is given."""
    n = q0.shape[0]
    if K is not None:
        T, jerk = np.empty((n, 8)), np.empty((n, 7))
        total = K.scurve_sync(q0, q1, v, a, j, T, jerk, np.empty(n), np.empty((n, 7)))
        P, V, A = np.empty((n, 8)), np.empty((n, 8)), np.empty((n, 8))
        K.phase_states(q0, T, jerk, q1, P, V, A)
        return T, jerk, P, V, A, total
    T, jerk, total = rest_profiles(q0, q1, v, a, j)
    P, V, A = integrate_phases(q0, 0.0, 0.0, np.diff(T, axis=-1), jerk)
    P[:, -1], V[:, -1], A[:, -1] = q1, 0.0, 0.0
    return T, jerk, P, V, A, float(total)


def rest_batch(Q0, Q1, v, a, j, K=None):
    """rest_profiles over a batch (B, n), compiled and split over threads when `K` is given."""
    if K is None:
        return rest_profiles(Q0, Q1, v, a, j)
    from .robot._jit import run_split

    shape = Q0.shape[:-1]
    n = Q0.shape[-1]
    A = writable(np.ascontiguousarray(Q0.reshape(-1, n)))     # frozen inputs: one kernel signature
    B = writable(np.ascontiguousarray(Q1.reshape(-1, n)))
    rows = A.shape[0]
    T, jerk, total = np.empty((rows, n, 8)), np.empty((rows, n, 7)), np.empty(rows)
    run_split(lambda lo, hi: K.scurve_batch(A, B, v, a, j, T, jerk, total, lo, hi), rows, 5000)
    return T.reshape(shape + (n, 8)), jerk.reshape(shape + (n, 7)), total.reshape(shape)
