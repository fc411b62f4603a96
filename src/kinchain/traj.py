"""Trajectories in joint space and Cartesian space (the lecture's "Bahnplanung").

Every generator returns a :class:`Trajectory` (``t (N,)``, ``q``, ``qd``,
``qdd`` ``(N, n)``) or, for :func:`cartesian`, a :class:`CartesianTrajectory`.
Time argument ``t`` (all generators):

- an ``int`` ``N >= 2``: N samples, evenly spaced from 0 to the duration
  (``duration=`` keyword; 1.0 s when omitted, or, for :func:`trapezoidal`
  with limits, the shortest duration the limits allow);
- a 1-D time vector, strictly increasing, starting anywhere: the motion starts
  at ``t[0]`` and ends at ``t[-1]``.

Sampling a trajectory at new times, ``traj(t_new)``, re-evaluates the
underlying polynomial, blend segments or spline exactly (no interpolation of
the stored samples) for times within ``[t[0], t[-1]]``. Everything is
vectorised over samples and joints; only via-point segments are looped over
when they are built. See docs/trajectories.md.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from ._checks import as_batch, as_float_array, check_choice, check_finite, check_positive, writable
from ._traj_kernels import (_CUBIC, _CUBIC_POW, _QUINTIC, _QUINTIC_POW, _MARGIN, _check_degree, _endpoints,
                            _hermite_eval, _like, _lspb_eval, _lspb_fixed, _lspb_min_time, _poly_eval, _pose,
                            _rotvec, _scaling_eval, _steps_or_times, _time_grid, _via_eval, _via_layout)

__all__ = ["Trajectory", "CartesianTrajectory", "FollowResult", "cubic", "quintic", "trapezoidal",
           "via_points", "bspline", "cartesian", "follow", "time_optimal", "jerk_limited", "jerk_limited_batch",
           "JerkProfiles"]


# -- result types ----------------------------------------------------------------------------

def _frozen_array(x, name: str, ndim: int) -> np.ndarray:
    arr = np.array(as_float_array(x, name), dtype=np.float64, copy=True)
    if arr.ndim != ndim:
        want = "(N,)" if ndim == 1 else "(N, n)"
        raise ValueError(f"`{name}` must have shape {want}; got {arr.shape}.")
    arr.setflags(write=False)
    return arr


def _sample_times(t) -> np.ndarray:
    """Read-only float copy of a trajectory's sample times, shape (N,), finite and non-decreasing."""
    t = _frozen_array(t, "t", 1)
    if np.any(np.diff(t) < 0) or not np.all(np.isfinite(t)):
        raise ValueError("`t` must be finite and non-decreasing.")
    return t


def _check_times_new(t_new, t: np.ndarray) -> np.ndarray:
    tn = as_float_array(t_new, "t_new")
    if tn.ndim > 1:
        raise ValueError(f"`t_new` must be a scalar or 1-D; got shape {tn.shape}.")
    tn = np.atleast_1d(tn)
    check_finite(tn, "t_new")
    slack = 1e-12 * max(1.0, abs(t[-1]), abs(t[0]))
    if tn.size and (tn.min() < t[0] - slack or tn.max() > t[-1] + slack):
        raise ValueError(f"`t_new` must lie within [{t[0]:g}, {t[-1]:g}] (the trajectory's time span); "
                         f"got values in [{tn.min():g}, {tn.max():g}].")
    return np.clip(tn, t[0], t[-1])


def _wrap(cls, ev, **arrays):
    self = object.__new__(cls)
    for name, arr in arrays.items():
        arr.setflags(write=False)
        object.__setattr__(self, name, arr)
    object.__setattr__(self, "_eval", ev)
    return self


@dataclasses.dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint trajectory: samples of position, velocity and acceleration.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s), non-decreasing.
    q, qd, qdd : array_like, shape (N, n)
        Joint positions (rad or model length unit), velocities (per s) and
        accelerations (per s^2) at `t`.
    qddd : array_like, shape (N, n), optional
        Jerk (per s^3), where the generator defines it (None otherwise):
        :func:`time_optimal` with `jmax`, :func:`jerk_limited`.
    s : array_like, shape (N,), optional
        Path parameter at `t` for a trajectory timed along a path
        (:func:`time_optimal`); None otherwise.

    Notes
    -----
    The arrays are read-only copies. ``traj(t_new)`` re-evaluates the generator
    exactly; a trajectory built by hand (or by :func:`follow`) is resampled by
    piecewise cubic Hermite interpolation of ``q`` and ``qd``.

    Examples
    --------
    >>> tr = quintic([0.0, 1.0], [1.0, 3.0], 5)
    >>> len(tr), tr.q.shape
    (5, (5, 2))
    >>> tr(0.5).q
    array([[0.5, 2. ]])
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    qddd: np.ndarray | None = None
    s: np.ndarray | None = None
    _eval: Callable | None = dataclasses.field(default=None, repr=False, compare=False)

    def __post_init__(self):
        t = _sample_times(self.t)
        object.__setattr__(self, "t", t)
        shape = None
        for name in ("q", "qd", "qdd", "qddd"):
            if getattr(self, name) is None and name == "qddd":
                continue
            arr = _frozen_array(getattr(self, name), name, 2)
            shape = arr.shape if shape is None else shape
            if arr.shape[0] != t.shape[0] or arr.shape != shape:
                raise ValueError(f"`{name}` must have shape ({t.shape[0]}, n) like `q`; got {arr.shape}.")
            object.__setattr__(self, name, arr)
        if self.s is not None:
            arr = _frozen_array(self.s, "s", 1)
            if arr.shape != t.shape:
                raise ValueError(f"`s` must have shape ({t.shape[0]},) like `t`; got {arr.shape}.")
            object.__setattr__(self, "s", arr)

    @classmethod
    def _make(cls, ev, t, q, qd, qdd, qddd=None, s=None, *, knots=None) -> "Trajectory":
        """Internal: wrap freshly computed arrays without re-validating or copying them.

        `knots`: the generator's piece boundaries in time (q is a polynomial between them), for
        :func:`time_optimal` to take the geometry apart exactly.
        """
        self = _wrap(cls, ev, t=t, q=q, qd=qd, qdd=qdd)
        for name, arr in (("qddd", qddd), ("s", s)):
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "_knots", knots)
        return self

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """t[-1] - t[0] (s)."""
        return float(self.t[-1] - self.t[0])

    def __call__(self, t_new: ArrayLike) -> "Trajectory":
        """The same motion sampled at `t_new` (scalar or 1-D).

        Times outside ``[t[0], t[-1]]`` raise ValueError (no extrapolation).
        """
        tn = _check_times_new(t_new, self.t)
        ev = self._eval if self._eval is not None else _hermite_eval(self.t, self.q, self.qd)
        out = Trajectory._make(ev, tn, *ev(tn), knots=getattr(self, "_knots", None))
        geometry = getattr(self, "_geometry", None)
        if geometry is not None:
            object.__setattr__(out, "_geometry", geometry)
        return out

    def to_csv(self, path) -> None:
        """Write columns t, q1..qn, qd1..qdn, qdd1..qddn (then qddd1..qdddn and s where defined) with a header.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "motion.csv"
        >>> quintic([0.0, 0.0], [1.0, 2.0], 5).to_csv(path)
        >>> path.read_text().splitlines()[0]
        't,q1,q2,qd1,qd2,qdd1,qdd2'
        >>> np.loadtxt(path, delimiter=",", skiprows=1)[-1, :3]          # last sample: t = 1, q = q1
        array([1., 1., 2.])
        """
        n = self.n
        kinds = ("q", "qd", "qdd") + (("qddd",) if self.qddd is not None else ())
        names = ["t"] + [f"{k}{i + 1}" for k in kinds for i in range(n)] + (["s"] if self.s is not None else [])
        header = ",".join(names)
        cols = [self.t] + [getattr(self, k) for k in kinds] + ([self.s] if self.s is not None else [])
        data = np.column_stack(cols) + 0.0   # no "-0"
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


@dataclasses.dataclass(frozen=True, eq=False)
class CartesianTrajectory:
    """Tool poses along a path with their velocity.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times (s).
    T : array_like, shape (N, 4, 4)
        Poses T_base_tool, in the base (world) frame of `T0`/`T1`.
    v : array_like, shape (N, 3)
        Linear velocity of the frame origin, in the base frame (length unit per s).
    w : array_like, shape (N, 3)
        Angular velocity, expressed in the base frame (rad/s). Together
        ``[v, w]`` is the twist a base-frame Jacobian maps ``qd`` to.
    """

    t: np.ndarray
    T: np.ndarray
    v: np.ndarray
    w: np.ndarray
    _eval: Callable | None = dataclasses.field(default=None, repr=False, compare=False)

    def __post_init__(self):
        t = _sample_times(self.t)
        object.__setattr__(self, "t", t)
        for name, tail in (("T", (4, 4)), ("v", (3,)), ("w", (3,))):
            arr = np.array(as_batch(getattr(self, name), name, tail), dtype=np.float64, copy=True)
            if arr.shape != (t.shape[0],) + tail:
                raise ValueError(f"`{name}` must have shape {(t.shape[0],) + tail}; got {arr.shape}.")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return self.t.shape[0]

    @classmethod
    def _make(cls, ev, t, T, v, w) -> "CartesianTrajectory":
        """Internal: wrap freshly computed arrays without re-validating or copying them."""
        return _wrap(cls, ev, t=t, T=T, v=v, w=w)

    def __call__(self, t_new: ArrayLike) -> "CartesianTrajectory":
        """The same path sampled at `t_new` (scalar or 1-D, within the time span)."""
        if self._eval is None:
            raise NotImplementedError("this CartesianTrajectory was built by hand and cannot be resampled.")
        tn = _check_times_new(t_new, self.t)
        return CartesianTrajectory._make(self._eval, tn, *self._eval(tn))

    def to_csv(self, path) -> None:
        """Write columns t, x, y, z, r11..r33 (rotation row by row), vx, vy, vz, wx, wy, wz.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "path.csv"
        >>> T1 = np.eye(4)
        >>> T1[:3, 3] = [1.0, 0.0, 0.0]
        >>> cartesian(np.eye(4), T1, 5).to_csv(path)
        >>> path.read_text().splitlines()[0]
        't,x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33,vx,vy,vz,wx,wy,wz'
        >>> np.loadtxt(path, delimiter=",", skiprows=1)[-1, 1:4]
        array([1., 0., 0.])
        """
        rot = [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
        header = ",".join(["t", "x", "y", "z"] + rot + ["vx", "vy", "vz", "wx", "wy", "wz"])
        data = np.column_stack([self.t, self.T[:, :3, 3], self.T[:, :3, :3].reshape(-1, 9), self.v, self.w]) + 0.0
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


# -- polynomials (cubic, quintic) -------------------------------------------------------------


def _poly(C, P, bounds, names, t, duration):
    times, t0, T = _time_grid(t, duration)
    q0, q1 = _endpoints(bounds[0], bounds[1])
    m = len(bounds) // 2
    V = np.empty((2 * m, q0.shape[0]))                    # rows (q0, v0, [a0,] q1, v1, [a1])
    V[0], V[m] = q0, q1
    for i, (b, name) in enumerate(zip(bounds[2:], names[2:])):
        row = 1 + i // 2 + (i % 2) * m                   # qd0 -> 1, qd1 -> m + 1, qdd0 -> 2, ...
        V[row] = b if isinstance(b, float) and np.isfinite(b) else _like(b, name, q0.shape[0])
    at_rest = not V[P != 0].any()
    ev = _poly_eval(C, P, V, t0, T, at_rest)
    return Trajectory._make(ev, times, *ev(times), knots=np.array([t0, t0 + T]))


def cubic(q0: ArrayLike, q1: ArrayLike, t, *, qd0: ArrayLike = 0.0, qd1: ArrayLike = 0.0,
          duration: float | None = None) -> Trajectory:
    """Third-order polynomial from `q0` to `q1` with given boundary velocities.

    Parameters
    ----------
    q0, q1 : array_like, shape (n,)
        Start and goal joint values.
    t : int or array_like, shape (N,)
        Number of samples, or sample times (see the module docstring).
    qd0, qd1 : float or array_like, shape (n,), default 0
        Boundary velocities (per s).
    duration : float, optional
        Motion time when `t` is an int (default 1.0 s).

    Returns
    -------
    Trajectory
        ``q(tau) = a0 + a1 tau + a2 tau^2 + a3 tau^3`` on ``tau = (t - t[0]) / T``; the boundary
        values are met exactly. With zero boundary velocities the motion is monotone
        and stays between `q0` and `q1`.

    Examples
    --------
    >>> cubic(0.0, 2.0, [0.0, 0.5, 1.0]).q[:, 0]
    array([0., 1., 2.])
    """
    return _poly(_CUBIC, _CUBIC_POW, (q0, q1, qd0, qd1), ("q0", "q1", "qd0", "qd1"), t, duration)


def quintic(q0: ArrayLike, q1: ArrayLike, t, *, qd0: ArrayLike = 0.0, qd1: ArrayLike = 0.0,
            qdd0: ArrayLike = 0.0, qdd1: ArrayLike = 0.0, duration: float | None = None) -> Trajectory:
    """Fifth-order polynomial with given boundary velocities and accelerations.

    Parameters are as for :func:`cubic`, plus `qdd0`, `qdd1` (boundary
    accelerations, per s^2, default 0). With all boundary derivatives zero this
    is the classic ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` scaling (as in
    robotics-toolbox's ``jtraj``), and ``s`` stays in [0, 1].

    Examples
    --------
    >>> tr = quintic([0.0], [1.0], 3)
    >>> tr.q[:, 0], tr.qd[:, 0]
    (array([0. , 0.5, 1. ]), array([0.   , 1.875, 0.   ]))
    """
    return _poly(_QUINTIC, _QUINTIC_POW, (q0, q1, qd0, qd1, qdd0, qdd1),
                 ("q0", "q1", "qd0", "qd1", "qdd0", "qdd1"), t, duration)


# -- trapezoidal velocity (LSPB) ------------------------------------------------------------------


def trapezoidal(q0: ArrayLike, q1: ArrayLike, t, *, vmax: ArrayLike | None = None,
                amax: ArrayLike | None = None, duration: float | None = None) -> Trajectory:
    """Linear segment with parabolic blends (LSPB), synchronised across joints.

    All joints share one scaling ``s(t)`` from 0 to 1, ``q = (1 - s) q0 + s q1``,
    so they start and arrive together and move along the straight joint-space
    line; the joint with the largest move relative to its limit sets the pace.

    Parameters
    ----------
    q0, q1 : array_like, shape (n,)
        Start and goal (equal is allowed: the trajectory stands still).
    t : int or array_like, shape (N,)
        Number of samples, or sample times (see the module docstring).
    vmax, amax : float or array_like, shape (n,), optional
        Velocity and acceleration limits (> 0; ``inf`` means none), never exceeded.
    duration : float, optional
        Motion time when `t` is an int. When omitted: the shortest duration within
        the given limits, or 1.0 s without limits.

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        If the limits cannot be met in the duration fixed by `duration` or a time vector.

    Notes
    -----
    With a fixed duration T the blend time is ``tb = T / 3`` (cruise ``V = 1.5 D / T``,
    the literature's ``tb = (q0 - q1 + V T) / V``) unless a limit asks for another
    feasible V. Without a duration, both limits give the minimum-time profile
    (triangular when vmax is not reachable); one limit scales the ``tb = T / 3``
    profile until it touches that limit.

    Examples
    --------
    >>> tr = trapezoidal([0.0, 0.0], [1.0, -2.0], 4, duration=3.0)
    >>> tr.q
    array([[ 0.  ,  0.  ],
           [ 0.25, -0.5 ],
           [ 0.75, -1.5 ],
           [ 1.  , -2.  ]])
    >>> float(trapezoidal([0.0], [1.0], 5, vmax=1.0, amax=2.0).t[-1])  # 1/V + V/A
    1.5
    """
    q0, q1 = _endpoints(q0, q1)
    n = q0.shape[0]
    vm = np.full(n, np.inf) if vmax is None else _like(vmax, "vmax", n, positive=True)
    am = np.full(n, np.inf) if amax is None else _like(amax, "amax", n, positive=True)
    D = np.abs(q1 - q0)
    with np.errstate(divide="ignore", over="ignore"):
        vs = float(np.min(np.where(D > 0, vm / D, np.inf))) * _MARGIN   # limits on ds/dt, d2s/dt2
        as_ = float(np.min(np.where(D > 0, am / D, np.inf))) * _MARGIN
    steps, times = _steps_or_times(t)
    if times is not None and duration is not None:
        raise ValueError("`duration` can only be given with an int `t`; a time vector sets it.")
    if times is None and duration is None and (vmax is not None or amax is not None):
        T, V = _lspb_min_time(vs, as_)
        if T == 0.0 and np.any(D > 0):
            raise ValueError("`q1` - `q0` is too small to time against `vmax`/`amax` (the ratio overflows).")
        times = np.linspace(0.0, T, steps)
    else:
        if times is None:
            times = np.linspace(0.0, 1.0 if duration is None else check_positive(duration, "duration"), steps)
        T = float(times[-1] - times[0])
        V = _lspb_fixed(T, vs, as_)
    tb = 0.0 if T == 0.0 else max(T - 1.0 / V, V / as_)   # V / as_: no cancellation when amax binds
    ev = _lspb_eval(q0, q1, float(times[0]), T, V, tb)
    t0 = float(times[0])
    return Trajectory._make(ev, times, *ev(times), knots=np.unique([t0, t0 + tb, t0 + T - tb, t0 + T]))


# -- via points: linear segments with parabolic blends ----------------------------------------------


def via_points(points: ArrayLike, *, durations: ArrayLike | None = None, vmax: ArrayLike | None = None,
               amax: ArrayLike | None = None, blend: ArrayLike | None = None, t=100, optimal: bool = False,
               corner: float = 0.0, jmax: ArrayLike | None = None, robot=None) -> Trajectory:
    """Multi-segment motion through (near) via points: lines joined by parabolic blends.

    The path starts at rest at ``points[0]``, ends at rest at ``points[-1]`` (both
    exactly) and passes near the interior points: each interior blend is centred
    on the via time and cuts the corner by ``|dv| b / 8``. Velocity is
    continuous, acceleration piecewise constant (Craig, ch. 7, "linear function
    with parabolic blends", with one blend time shared by all joints).

    Parameters
    ----------
    points : array_like, shape (K + 1, n)
        Start, via points, goal (K >= 1 segments).
    durations : float or array_like, shape (K,), optional
        Time of each segment between via times (s).
    vmax : float or array_like, shape (n,), optional
        Instead of `durations`: each segment takes the time its slowest joint
        needs at `vmax`; never exceeded.
    amax : float or array_like, shape (n,), optional
        With `vmax`: blend widths from the acceleration limit (never exceeded);
        if the blends would overlap, the whole motion is slowed down uniformly.
    blend : float or array_like, shape (K + 1,), optional
        Blend widths (s) at each point, including start and goal. Default
        ``0.2 x`` the shortest segment.
    t : int or array_like, default 100
        Number of samples over the whole motion, or sample times (the motion
        starts at ``t[0]``; times past its end are not allowed).
    optimal : bool, default False
        Instead: the time-optimal motion through the points within `vmax`,
        `amax` (and `jmax`; defaults from `robot`), :func:`time_optimal` on the
        waypoints, each corner rounded within `corner` (joint-space distance;
        0: at rest at every point). `durations` and `blend` do not apply.
    corner, jmax, robot
        For ``optimal=True`` only.

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> fast = via_points([[0.0], [1.0], [3.0]], vmax=1.0, amax=2.0, optimal=True, t=5)
    >>> round(fast.duration, 6)                     # 1.5 s + 2.5 s at rest in between
    4.0
    >>> tr = via_points([[0.0], [1.0], [1.0]], durations=1.0, blend=0.5, t=5)
    >>> tr.t[-1], tr.q[[0, -1], 0], tr.qd[[0, -1], 0]
    (np.float64(2.0), array([0., 1.]), array([0., 0.]))
    """
    P = np.array(as_float_array(points, "points"), dtype=np.float64, copy=True)
    if P.ndim != 2 or P.shape[0] < 2:
        raise ValueError(f"`points` must have shape (K + 1, n) with K >= 1; got {P.shape}.")
    check_finite(P, "points")
    if optimal:
        if durations is not None or blend is not None:
            raise ValueError("`durations` and `blend` do not apply with `optimal=True` (use `corner`).")
        return time_optimal(P, vmax=vmax, amax=amax, jmax=jmax, robot=robot, blend=corner, t=t)
    if jmax is not None or robot is not None or corner:
        raise ValueError("`jmax`, `robot` and `corner` apply with `optimal=True` only.")
    a, b, v = _via_layout(P, durations, vmax, amax, blend)
    total = float(a[-1] + 0.5 * b[-1])
    K, n = v.shape
    vel = np.vstack([np.zeros((1, n)), v, np.zeros((1, n))])
    steps, times = _steps_or_times(t)
    if times is None:
        times = np.linspace(0.0, total, steps)
    elif times[-1] - times[0] > total * (1 + 1e-12):
        raise ValueError(f"`t` spans {times[-1] - times[0]:g} s but the motion takes {total:g} s.")
    ev = _via_eval(P, a, b, vel, float(times[0]))
    knots = float(times[0]) + np.unique(np.clip(np.concatenate([a - 0.5 * b, a + 0.5 * b]), 0.0, total))
    return Trajectory._make(ev, times, *ev(times), knots=knots)


# -- B-splines ---------------------------------------------------------------------------------------


def bspline(points: ArrayLike, t, *, degree: int = 3, interpolate: bool = True, rest: bool = True,
            duration: float | None = None, optimal: bool = False, vmax: ArrayLike | None = None,
            amax: ArrayLike | None = None, jmax: ArrayLike | None = None, robot=None) -> Trajectory:
    """B-spline through (or guided by) joint-space points, with its derivatives.

    Parameters
    ----------
    points : array_like, shape (M, n)
        With ``interpolate=True``: waypoints the spline passes through, at
        evenly spaced times from start to end. Otherwise: control points of a
        clamped B-spline with uniform knots, which passes through the first and
        last point and is pulled towards the others.
    t : int or array_like, shape (N,)
        Number of samples, or sample times (see the module docstring).
    degree : int, default 3
        Spline degree, 1 to 5.
    interpolate : bool, default True
    rest : bool, default True
        Start and end at rest: derivatives of order 1 .. (degree - 1) / 2 are
        zero at both ends (needs an odd degree). With ``interpolate=False`` this
        repeats the end control points. ``rest=False`` leaves the end derivatives
        free (scipy's not-a-knot condition when interpolating).
    duration : float, optional
        Motion time when `t` is an int (default 1.0 s).
    optimal : bool, default False
        Keep the spline's geometry but time it as fast as `vmax`, `amax` (and
        `jmax`; defaults from `robot`) allow (:func:`time_optimal` along it);
        `t` is then a number of samples (or None for the time law's own).
    vmax, amax, jmax, robot
        For ``optimal=True`` only.

    Returns
    -------
    Trajectory
        ``qd`` and ``qdd`` are the spline's exact derivatives (scipy
        ``make_interp_spline`` / ``BSpline``, imported on first use).

    Examples
    --------
    >>> tr = bspline([[0.0], [1.0], [0.0]], 5)
    >>> tr.q[:, 0].round(12) + 0.0
    array([0. , 0.5, 1. , 0.5, 0. ])
    """
    from scipy.interpolate import BSpline, make_interp_spline

    k = _check_degree(degree)
    P = np.array(as_float_array(points, "points"), dtype=np.float64, copy=True)
    if P.ndim != 2 or P.shape[0] < 2:
        raise ValueError(f"`points` must have shape (M, n) with M >= 2; got {P.shape}.")
    check_finite(P, "points")
    samples = t
    if optimal:
        if t is not None and not isinstance(t, (int, np.integer)):
            raise ValueError("with `optimal=True`, `t` must be a number of samples (or None).")
        t = 2
    elif vmax is not None or amax is not None or jmax is not None or robot is not None:
        raise ValueError("`vmax`, `amax`, `jmax` and `robot` apply with `optimal=True` only.")
    if rest and k % 2 == 0:
        raise ValueError(f"`rest=True` needs an odd `degree` (1, 3 or 5); got {k}. Pass rest=False.")
    times, t0, T = _time_grid(t, duration)
    x0, x1 = float(times[0]), float(times[-1])
    m = (k - 1) // 2 if rest else 0
    if interpolate:
        if not rest and P.shape[0] < k + 1:
            raise ValueError(f"`points` needs at least {k + 1} rows for degree {k} without `rest`; got {P.shape[0]}.")
        bc = [(j, np.zeros(P.shape[1])) for j in range(1, m + 1)] if m else None
        x = np.linspace(x0, x1, P.shape[0])
        spl = make_interp_spline(x, P, k=k, bc_type=None if bc is None else (bc, bc))
    else:
        C = np.concatenate([P[:1].repeat(m, 0), P, P[-1:].repeat(m, 0)])
        if C.shape[0] < k + 1:
            raise ValueError(f"`points` needs at least {k + 1 - 2 * m} rows for degree {k}; got {P.shape[0]}.")
        inner = np.linspace(x0, x1, C.shape[0] - k + 1)[1:-1]
        spl = BSpline(np.concatenate([[x0] * (k + 1), inner, [x1] * (k + 1)]), C, k)
    if optimal:
        return time_optimal(spl, vmax=vmax, amax=amax, jmax=jmax, robot=robot, t=samples)
    d1 = spl.derivative(1)
    d2 = spl.derivative(2) if k >= 2 else None

    def ev(tn):
        q = spl(tn)
        q[tn == x0], q[tn == x1] = P[0], P[-1]      # the end values are known exactly
        qdd = d2(tn) if d2 is not None else np.zeros_like(q)
        return q, d1(tn), qdd

    return Trajectory._make(ev, times, *ev(times), knots=np.unique(spl.t))


# -- Cartesian straight lines ----------------------------------------------------------------------


def cartesian(T0: ArrayLike, T1: ArrayLike, t, *, scaling: str = "trapezoidal",
              duration: float | None = None) -> CartesianTrajectory:
    """Straight line in position and slerp in orientation from pose `T0` to `T1`.

    ``p(s) = (1 - s) p0 + s p1`` and ``R(s) = R0 exp(s log(R0^T R1))`` with one
    scaling ``s(t)`` from 0 to 1 (in [0, 1] at every sample).

    Parameters
    ----------
    T0, T1 : array_like, shape (4, 4)
        Start and goal poses in the base (world) frame.
    t : int or array_like, shape (N,)
        Number of samples, or sample times (see the module docstring).
    scaling : {"trapezoidal", "quintic"}, default "trapezoidal"
        Time scaling of ``s``: LSPB with blends of a third of the duration, or
        the quintic ``10 tau^3 - 15 tau^4 + 6 tau^5``.
    duration : float, optional
        Motion time when `t` is an int (default 1.0 s).

    Returns
    -------
    CartesianTrajectory
        ``T`` (N, 4, 4) equal to `T0` and `T1` exactly at the ends; ``v = s_dot (p1 - p0)``
        and ``w = s_dot R0 log(R0^T R1)``, both in the base frame and exact (not
        finite differences).

    Examples
    --------
    >>> from kinchain import se3
    >>> path = cartesian(se3.transl([0, 0, 0]), se3.transl([1, 0, 0]) @ se3.rotz(np.pi / 2), 3)
    >>> path.T[1, :3, 3], path.w[1].round(4)
    (array([0.5, 0. , 0. ]), array([0.    , 0.    , 2.3562]))
    """
    check_choice(scaling, "scaling", ("trapezoidal", "quintic"))
    T0, T1 = _pose(T0, "T0"), _pose(T1, "T1")
    times, t0, dur = _time_grid(t, duration)
    R0, p0, p1 = T0[:3, :3], T0[:3, 3], T1[:3, 3]
    rotvec = _rotvec(R0.T @ T1[:3, :3])                 # in T0's frame
    angle = float(np.linalg.norm(rotvec))
    K = np.zeros((3, 3))
    if angle > 0:
        k = rotvec / angle
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    # T(s) flattened = [1, sin(s angle), 1 - cos(s angle), s] @ basis: one matrix product
    basis = np.zeros((4, 4, 4))
    basis[0] = T0
    basis[1, :3, :3], basis[2, :3, :3] = R0 @ K, R0 @ K @ K
    basis[3, :3, 3] = p1 - p0
    basis = basis.reshape(4, 16)
    w_base = R0 @ rotvec
    s_ev = _scaling_eval(scaling, t0, dur)

    def ev(tn):
        S = s_ev(tn)
        s, sd = S[:, 1], S[:, 2:3]
        th = s * angle
        F = np.empty((tn.shape[0], 4))
        F[:, 0] = 1.0
        F[:, 1] = np.sin(th)
        F[:, 2] = 2.0 * np.sin(0.5 * th) ** 2
        F[:, 3] = s
        T = (F @ basis).reshape(-1, 4, 4)
        T[s == 1.0] = T1
        T[s == 0.0] = T0
        return T, sd * (p1 - p0), sd * w_base

    return CartesianTrajectory._make(ev, times, *ev(times))


# -- following a Cartesian path with a robot ---------------------------------------------------------

@dataclasses.dataclass(frozen=True, eq=False)
class FollowResult:
    """Joint trajectory for a Cartesian path, and where following it went wrong.

    Attributes
    ----------
    traj : Trajectory
        ``q`` from ``robot.ik_path``; ``qd`` by finite differences or from the
        Jacobian (see :func:`follow`), ``qdd`` by finite differences of ``qd``.
    ik : IKResult
        What ``robot.ik_path`` returned (errors per sample).
    success : ndarray of bool, shape (N,)
        The IK reached the pose at that sample.
    within_limits : ndarray of bool, shape (N,)
        The joint values respect ``robot.qlim``.
    jump : ndarray of bool, shape (N,)
        The step into this sample exceeded `max_step` in some joint: the
        solution left its branch.
    singular : ndarray of bool, shape (N,)
        ``ik_path`` found the arm at or across a singularity there.
    collides : ndarray of bool, shape (N,)
        With ``follow(..., scene=)``: the solution collides in the scene (exact geometry);
        None without a scene.
    too_fast : ndarray of bool, shape (N,)
        Some joint speed ``|qd|`` exceeds ``robot.vlim`` there (all False when the robot has no
        speed limits); :meth:`retime` gives the path a timing within the limits.
    at_limit : tuple of str, length N
        For a sample IK did not reach: the names of the joints at a limit there
        ("" where none, or where the sample was reached).
    """

    traj: Trajectory
    ik: object
    success: np.ndarray
    within_limits: np.ndarray
    jump: np.ndarray
    singular: np.ndarray
    collides: np.ndarray | None = None
    too_fast: np.ndarray | None = None
    at_limit: tuple = ()

    @property
    def first_collision(self) -> int | None:
        """Index of the first sample whose solution collides in the scene, or None."""
        idx = np.flatnonzero(self.collides) if self.collides is not None else np.zeros(0, int)
        return int(idx[0]) if idx.size else None

    @property
    def ok(self) -> bool:
        """True when every sample succeeded, within limits (position and speed), without a jump and
        (with a scene) free."""
        fast = self.too_fast is not None and bool(np.any(self.too_fast))
        return bool(np.all(self.success) and np.all(self.within_limits)
                    and not np.any(self.jump) and not np.any(self.singular) and not fast
                    and (self.collides is None or not np.any(self.collides)))

    def retime(self, *, vmax: ArrayLike | None = None, amax: ArrayLike | None = None,
               jmax: ArrayLike | None = None, tool_speed: float | None = None, t=None) -> Trajectory:
        """The followed joint path timed as fast as the joint limits (and a tool speed) allow.

        Parameters
        ----------
        vmax, amax, jmax : float or array_like (n,), optional
            Joint limits; default the robot's (``amax`` must end up finite).
        tool_speed : float, optional
            Largest speed of the tool point along the Cartesian path (model length unit per s).
            Imposed on the path's own positions and velocities at its samples (cubic Hermite
            between them): along the chord for a straight line, per axis at ``tool_speed / sqrt(3)``
            otherwise (a safe bound).
        t : int or array_like, optional
            Samples, as for :func:`time_optimal`.

        Returns
        -------
        Trajectory
            :func:`time_optimal` along ``self.traj`` (its q and qd samples, cubic Hermite between).

        Examples
        --------
        >>> from kinchain import models
        >>> ur5 = models.ur5()
        >>> q0 = np.array([0.1, -1.2, 1.1, -1.3, -1.5, 0.2])
        >>> res = follow(ur5, cartesian(ur5.fk(q0), ur5.fk(q0 + 0.3), 30, duration=0.1), q0)
        >>> res.ok, bool(res.too_fast.any())                        # 0.3 rad in 0.1 s: too fast for the UR5
        (False, True)
        >>> tr = res.retime(amax=5.0)
        >>> bool(np.all(np.abs(tr.qd) <= ur5.vlim * (1 + 1e-9))), tr.duration > 0.1
        (True, True)
        """
        robot, path = getattr(self, "_robot", None), getattr(self, "_path", None)
        src = self.traj
        if tool_speed is None or path is None:
            return time_optimal(src, vmax=vmax, amax=amax, jmax=jmax, robot=robot, t=t)
        vt = check_positive(tool_speed, "tool_speed")
        n = src.n
        p, v = path.T[:, :3, 3], path.v
        chord = p[-1] - p[0]
        L = float(np.linalg.norm(chord))
        R = np.eye(3)
        if L > 0:                                           # first axis along the chord
            R = np.linalg.qr(np.column_stack([chord / L, np.eye(3)]))[0][:, :3].T
            R[0] *= np.sign(R[0] @ chord)
        pl, vl = p @ R.T, v @ R.T
        straight = np.ptp(pl[:, 1:], axis=0).max() <= 1e-12 * max(1.0, L)
        extra_v = np.array([vt, np.inf, np.inf]) if straight else np.full(3, vt / np.sqrt(3.0))
        from ._timing import resolve_limits

        vq, aq, jq = resolve_limits(n, vmax, amax, jmax, robot)
        big = np.full(3, 1e300)
        both = Trajectory(src.t, np.hstack([src.q, pl]), np.hstack([src.qd, vl]), np.hstack([src.qdd, 0 * vl]))
        out = time_optimal(both, vmax=np.concatenate([vq, extra_v]), amax=np.concatenate([aq, big]),
                           jmax=None if jq is None else np.concatenate([jq, big]), t=t)
        ev = out._eval
        assert ev is not None

        def ev_joints(tn):
            res = ev(tn)
            return tuple(None if a is None else (a[:, :n] if a.ndim == 2 else a) for a in res)

        q, qd, qdd, qddd, s_ = ev_joints(out.t)
        return Trajectory._make(ev_joints, out.t, q, qd, qdd, qddd, s_)

    def problems(self) -> list[str]:
        """One line per kind of problem, naming the sample indices and times.

        Examples
        --------
        >>> from kinchain import models
        >>> arm = models.planar(2)
        >>> T_far = np.eye(4)
        >>> T_far[:3, 3] = [3.0, 0.0, 0.0]                               # out of reach: 2 unit links
        >>> res = follow(arm, cartesian(arm.fk([0.3, 0.6]), T_far, 4), [0.3, 0.6])
        >>> res.ok
        False
        >>> res.problems()[0]
        'unreachable (no IK solution) at 3 sample(s): 1 (t=0.333333), 2 (t=0.666667), 3 (t=1)'
        """
        status = getattr(self.ik, "status", None)
        failed = ~self.success
        why = np.broadcast_to(np.asarray(status), failed.shape) if status is not None else np.full(failed.shape, "")
        limit = np.array(self.at_limit if len(self.at_limit) == failed.size else [""] * failed.size, dtype=object)
        groups = [(failed & (why == "unreachable"), "unreachable (no IK solution)"),
                  (failed & (why == "limit"), "stopped by a joint limit on the followed branch"),
                  (failed & (why == "singular"), "stopped next to a singularity on the followed branch"),
                  (failed & ~np.isin(why, ("unreachable", "limit", "singular")), "IK did not converge"),
                  (~self.within_limits, "joint limits violated"), (self.jump, "left the branch (joint jump)"),
                  (self.singular & self.success, "at or across a singularity")]
        out = []
        fast = np.zeros_like(self.success) if self.too_fast is None else self.too_fast
        groups.append((fast, "joint speed above robot.vlim (see FollowResult.retime)"))
        if self.collides is not None:
            groups.append((self.collides, "in collision (exact geometry)"))
        for mask, what in groups:
            idx = np.flatnonzero(mask)
            if idx.size:
                shown = ", ".join(f"{i} (t={self.traj.t[i]:g})" + (f": {limit[i]}" if limit[i] else "")
                                  for i in idx[:5]) + (" ..." if idx.size > 5 else "")
                out.append(f"{what} at {idx.size} sample(s): {shown}")
        return out


def follow(robot, path: CartesianTrajectory, q0: ArrayLike, *, max_step: float | None = None,
           velocity: str = "differences", scene=None, **ik_options) -> FollowResult:
    """Turn a Cartesian path into a joint trajectory with ``robot.ik_path`` (the same as ``robot.follow``).

    Parameters
    ----------
    robot : SerialRobot
    path : CartesianTrajectory
        Tool poses in the robot's base frame (as :meth:`SerialRobot.fk` returns them).
    q0 : array_like, shape (n,)
        Start configuration; fixes the IK branch followed along the path.
    max_step : float, optional
        Largest joint step between samples not reported as a jump (passed to
        ``ik_path``, whose default is 0.5 rad for revolute joints).
    velocity : {"differences", "jacobian"}, default "differences"
        How ``qd`` is found: second-order finite differences of ``q`` over
        ``t`` (``np.gradient``), or ``qd = pinv(J(q)) [v, w]`` with the
        base-frame Jacobian and the path's exact twist (exact away from
        singularities). ``qdd`` is always the finite difference of ``qd``.
    scene : collision.Scene, optional
        Check every solution in this scene (exact geometry): ``.collides``,
        ``.first_collision`` and a line of ``.problems()`` report where the arm hits.
    **ik_options
        Passed to ``robot.ik_path`` (e.g. ``tol_pos``, ``max_iter``, ``singular_tol``).

    Returns
    -------
    FollowResult
        ``.traj`` is the joint trajectory; ``.ok`` and ``.problems()`` report
        samples where IK failed, limits were violated or the branch was left.

    Examples
    --------
    >>> from kinchain import models
    >>> puma = models.puma560()
    >>> q0 = np.array([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
    >>> res = follow(puma, cartesian(puma.fk(q0), puma.fk(q0 + 0.05), 10), q0)
    >>> res.ok, res.problems()
    (True, [])
    >>> bool(np.allclose(puma.fk(res.traj.q[-1]), puma.fk(q0 + 0.05)))
    True
    """
    check_choice(velocity, "velocity", ("differences", "jacobian"))
    if not isinstance(path, CartesianTrajectory):
        raise TypeError(f"`path` must be a CartesianTrajectory; got {type(path).__name__}.")
    if len(path) < 2:
        raise ValueError(f"`path` must have at least 2 samples; got {len(path)}.")
    if max_step is not None:
        ik_options["max_step"] = check_positive(max_step, "max_step")
    if scene is not None:
        ik_options["scene"] = scene
    res = robot.ik_path(path.T, q0, **ik_options)
    N, t = len(path), path.t
    q = np.asarray(res.q, dtype=np.float64).reshape(N, robot.n)
    if velocity == "jacobian":
        twist = np.concatenate([path.v, path.w], axis=1)
        qd = np.einsum("nij,nj->ni", np.linalg.pinv(robot.jacobian(q, "base")), twist)
    else:
        qd = np.asarray(np.gradient(q, t, axis=0, edge_order=2 if N > 2 else 1))
    qdd = np.gradient(qd, t, axis=0, edge_order=2 if N > 2 else 1)
    code = getattr(res, "code", None)
    if code is not None:                 # ik_path's own verdict (ik/numerical.py STATUS codes)
        code = np.asarray(code).reshape(N)
        jump, singular = code == 4, code == 2
        collides = code == 6 if scene is not None else None
    else:
        step = np.max(np.abs(np.diff(q, axis=0)), axis=1)
        jump = np.concatenate([[False], step > (0.5 if max_step is None else max_step)])
        singular = np.zeros(N, bool)
        collides = None if scene is None else np.asarray(scene.in_collision(q, exact=True), dtype=bool).reshape(N)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    within = np.all((q >= lo) & (q <= hi), axis=1)
    success = np.broadcast_to(np.asarray(res.success, dtype=bool), (N,)).copy()
    names = getattr(robot, "joint_names", None) or tuple(f"q{i + 1}" for i in range(robot.n))
    near = (np.abs(q - lo) <= 1e-6) | (np.abs(hi - q) <= 1e-6)
    at_limit = tuple("" if ok else ", ".join(f"{names[j]} at its limit" for j in np.flatnonzero(row))
                     for ok, row in zip(success, near))
    vlim = getattr(robot, "vlim", np.full(robot.n, np.inf))
    too_fast = np.any(np.abs(qd) > vlim, axis=1)
    out = FollowResult(Trajectory(t, q, qd, qdd), res, success, within, jump, singular, collides=collides,
                       too_fast=too_fast, at_limit=at_limit)
    object.__setattr__(out, "_robot", robot)
    object.__setattr__(out, "_path", path)
    return out




# -- time along a path (kinchain/_timing.py, _topp_kernels.py) ------------------------------------------


def time_optimal(path, *, vmax: ArrayLike | None = None, amax: ArrayLike | None = None,
                 jmax: ArrayLike | None = None, robot=None, blend: float = 0.0, t=None,
                 grid: int | None = None) -> Trajectory:
    """The fastest timing along a geometric path within per-joint velocity and acceleration limits.

    Parameters
    ----------
    path : array_like (m, n), spline or Trajectory
        Waypoints (the straight joint-space segments between them), a spline
        callable as ``path(s, nu)`` with breakpoints ``path.x`` (scipy
        ``CubicSpline``, ``PPoly``; ``BSpline`` by its knots), or a
        :class:`Trajectory` (retimed along its own geometry, its time as the
        path parameter).
    vmax, amax : float or array_like, shape (n,), optional
        Joint velocity and acceleration limits (> 0; ``vmax`` may be inf).
        Default: ``robot.vlim`` and ``robot.alim``. Every joint needs a finite
        acceleration limit.
    jmax : float or array_like, shape (n,), optional
        Joint jerk limits: the timing then keeps jerk within them too (``qddd``).
    robot : SerialRobot, optional
        Supplies the limits not given.
    blend : float, default 0
        Waypoints only: round each corner by a quadratic blend that leaves the
        polygon by at most `blend` (joint-space distance); 0 stops at each corner.
    t : int or array_like, optional
        Samples of the result: a count over the whole motion, or times from 0.
        Default: every switching time of the time law plus 200 evenly spaced times.
    grid : int, optional
        Grid intervals of the reachability pass for curved paths (default 1000,
        plus every breakpoint of the path).

    Returns
    -------
    Trajectory
        Starts at 0 and at rest, ends at rest, ``tr.s`` holds the path
        parameter (waypoints: arc length in joint space along the straight parts),
        ``tr(t)`` evaluates the path's own polynomial pieces at the exact time
        law (no refit).

    Notes
    -----
    Straight segments (``blend=0``) are timed in closed form: per segment the
    bang-bang profile of its tightest joint, which is the optimum. Curved paths
    use reachability analysis (TOPP-RA) in a compiled kernel with ``sdd``
    constant per grid interval; the velocity and acceleration constraints are
    imposed at both ends of every interval with a remainder bound for the
    inside, so the limits hold at every instant, not only at grid points (a
    relative margin of 1e-9 covers round-off). At the default grid the duration
    is at most 0.5 % longer than the true optimum (bench/timing.py measures it
    against a 20,000-point reference).

    Examples
    --------
    >>> tr = time_optimal([[0.0, 0.0], [1.0, 0.5]], vmax=1.0, amax=2.0)
    >>> round(tr.duration, 6)                              # 1/V + V/A for the tighter joint
    1.5
    >>> bool(np.all(np.abs(tr.qd) <= 1.0)), tr.qd[[0, -1]].tolist()
    (True, [[0.0, 0.0], [0.0, 0.0]])
    """
    from . import _timing

    tr_in = path if isinstance(path, Trajectory) else None
    if tr_in is None and not callable(path):
        P = np.array(as_float_array(path, "path"), dtype=np.float64, copy=True)
        if P.ndim != 2 or P.shape[0] < 2:
            raise ValueError(f"`path` as waypoints must have shape (m, n) with m >= 2; got {P.shape}.")
        check_finite(P, "path")
        n = P.shape[1]
    else:
        pp, _kind = _timing.trajectory_path(tr_in) if tr_in is not None else _timing.path_from(path)
        n = pp.n
        P = None
    v, a, j = _timing.resolve_limits(n, vmax, amax, jmax, robot)
    b = check_positive(blend, "blend", strict=False)
    if b > 0 and P is None:
        raise ValueError("`blend` applies to waypoints only; a spline or Trajectory path is timed as it is.")
    g = _timing.GRID if grid is None else int(check_positive(grid, "grid"))
    if P is not None:
        if not np.any(np.abs(np.diff(P, axis=0)) > 0):
            raise ValueError("`path` waypoints are all equal: there is nothing to time.")
        if b == 0:
            pp, law = _timing.waypoint_law(P, v, a) if j is None else _timing.polygon_jerk_law(P, v, a, j)
        else:
            pp, _ = _timing.polygon_path(P, b, smooth=j is not None)
            law = _timing.grid_law(pp, v, a, g) if j is None else _timing.jerk_law(pp, v, a, j, g)
    else:
        law = _timing.grid_law(pp, v, a, g) if j is None else _timing.jerk_law(pp, v, a, j, g)
    ev = _timing.timed_eval(pp, law, 0.0, jerk=j is not None)
    times = _timing.sample_times(law, t)
    q, qd, qdd, qddd, s = ev(times)
    out = Trajectory._make(ev, times, q, qd, qdd, qddd, s)
    object.__setattr__(out, "_geometry", pp)
    return out


def _jerk_limits(n, vmax, amax, jmax):
    out = []
    for value, name in ((vmax, "vmax"), (amax, "amax"), (jmax, "jmax")):
        arr = value if isinstance(value, np.ndarray) and value.dtype == np.float64 else as_float_array(value, name)
        if arr.shape != (n,):
            if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
                raise ValueError(f"`{name}` must be a number or have shape ({n},) like `q0`; got {arr.shape}.")
            arr = np.full(n, float(arr))
        lo, hi = arr.min(), arr.max()
        if not (lo > 0 and hi < np.inf):       # NaN fails both
            raise ValueError(f"`{name}` must be finite and > 0; got {np.atleast_1d(arr).tolist()}.")
        out.append(writable(np.ascontiguousarray(arr)))   # robot.vlim etc. are frozen: one kernel signature
    return out


def _state_vector(x, name, n):
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        if not np.isfinite(x):
            raise ValueError(f"`{name}` must be finite; got {x!r}.")
        return None if x == 0 else np.full(n, float(x))
    return _like(x, name, n)


_NUM = (float, int)
_FAST: list = []          # (compiled kernels or None, _jerk.profile_eval) once looked up


def _fast_kernels() -> list:
    from . import _jerk, _topp_kernels

    _FAST[:] = [_topp_kernels.load(), _jerk.profile_eval]
    return _FAST


def _rest_fast(q0, q1, vmax, amax, jmax) -> Trajectory | None:
    """jerk_limited's single-call path for a rest-to-rest move with float64 vectors or plain numbers.

    One compiled call does the checks, the profiles and the default samples; None (the caller takes
    the general path, which also words any error) for other inputs or when a check fails.
    """
    if type(q0) is not np.ndarray or type(q1) is not np.ndarray or q0.dtype != np.float64 \
            or q1.dtype != np.float64 or q0.ndim != 1 or q0.shape != q1.shape:
        return None
    K, profile_eval = _FAST or _fast_kernels()
    if K is None:
        return None
    n = q0.shape[0]
    q0, q1 = writable(q0), writable(q1)        # e.g. robot.configs values
    lim = []
    for x in (vmax, amax, jmax):
        if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == q0.shape:
            lim.append(writable(x))            # robot.vlim etc. are frozen: one kernel signature
        elif type(x) in _NUM:
            lim.append(np.full(n, float(x)))
        else:
            return None
    T, P, V, A = np.empty((4, n, 8))
    jerk = np.empty((n, 7))
    M = 8 * n + 101
    times = np.empty(M)
    out = np.empty((4, M, n))
    total = K.rest_sampled(q0, q1, lim[0], lim[1], lim[2], 101, T, jerk, P, V, A, times, out)
    if total < 0.0:
        return None
    q, qd, qdd, qddd = out
    return Trajectory._make(profile_eval(T, jerk, P, V, A, K), times, q, qd, qdd, qddd)


def jerk_limited(q0: ArrayLike, q1: ArrayLike, *, vmax: ArrayLike, amax: ArrayLike, jmax: ArrayLike,
                 qd0: ArrayLike = 0.0, qdd0: ArrayLike = 0.0, qd1: ArrayLike = 0.0, qdd1: ArrayLike = 0.0,
                 t=None) -> Trajectory:
    """The time-optimal jerk-limited motion from one joint state to another, all joints arriving together.

    Parameters
    ----------
    q0, q1 : array_like, shape (n,)
        Start and goal positions.
    vmax, amax, jmax : float or array_like, shape (n,)
        Velocity, acceleration and jerk limits (finite, > 0).
    qd0, qdd0, qd1, qdd1 : float or array_like, shape (n,), default 0
        Start and goal velocities and accelerations.
    t : int or array_like, optional
        Samples: a count over the motion or times from 0. Default: every
        phase switch of every joint plus 101 evenly spaced times.

    Returns
    -------
    Trajectory
        With ``qddd`` (piecewise constant); ``tr(t)`` evaluates the phases exactly.

    Notes
    -----
    The duration is Ruckig's (time synchronisation: the smallest duration every
    joint can meet). Rest-to-rest moves are solved in closed form (per joint the
    seven-phase S-curve; the joints that could be faster are stretched in
    time), compiled with Numba when the ``fast`` extra is installed; other
    boundary states are solved by Ruckig (PyPI ``ruckig``, the ``timing``
    extra). :func:`jerk_limited_batch` solves many rest-to-rest moves at once.

    Examples
    --------
    >>> tr = jerk_limited([0.0, 0.0], [1.0, 0.5], vmax=1.0, amax=2.0, jmax=10.0)
    >>> round(tr.duration, 6)                       # 1/v + v/a + a/j for the first joint
    1.7
    >>> tr.q[-1].tolist(), tr.qd[-1].tolist()
    ([1.0, 0.5], [0.0, 0.0])
    >>> bool(np.all(np.abs(tr.qddd) <= 10.0))
    True
    """
    if t is None and type(qd0) in _NUM and type(qdd0) in _NUM and type(qd1) in _NUM and type(qdd1) in _NUM \
            and qd0 == 0.0 and qdd0 == 0.0 and qd1 == 0.0 and qdd1 == 0.0:
        fast = _rest_fast(q0, q1, vmax, amax, jmax)
        if fast is not None:
            return fast
    from . import _jerk, _topp_kernels

    q0, q1 = _endpoints(q0, q1)
    n = q0.shape[0]
    v, a, j = _jerk_limits(n, vmax, amax, jmax)
    states = [_state_vector(x, name, n) for x, name in ((qd0, "qd0"), (qdd0, "qdd0"), (qd1, "qd1"), (qdd1, "qdd1"))]
    K = _topp_kernels.load()
    if all(x is None or not x.any() for x in states):
        T, jerk, p, vv, aa, total = _jerk.rest_move(q0, q1, v, a, j, K)
    else:
        z = np.zeros(n)
        qd0_, qdd0_, qd1_, qdd1_ = (z if x is None else x for x in states)
        T, jerk, p, vv, aa, total = _jerk.ruckig_profiles(q0, q1, qd0_, qdd0_, qd1_, qdd1_, v, a, j)
    total = float(total)
    ev = _jerk.profile_eval(T, jerk, p, vv, aa, K)
    if t is None:
        times = np.sort(np.concatenate([T.reshape(-1), np.linspace(0.0, total, 101)]))
    else:
        steps, times = _steps_or_times(t)
        if times is None:
            times = np.linspace(0.0, total, steps)
        elif times[0] < 0 or times[-1] > total * (1 + 1e-12):
            raise ValueError(f"`t` must lie within [0, {total:g}] (the motion's duration).")
    q, qd, qdd, qddd = ev(times)
    return Trajectory._make(ev, times, q, qd, qdd, qddd)


@dataclasses.dataclass(frozen=True, eq=False)
class JerkProfiles:
    """Many synchronised rest-to-rest jerk-limited moves (:func:`jerk_limited_batch`).

    Attributes
    ----------
    duration : ndarray, shape (...)
        Time of each move (s).
    T : ndarray, shape (..., n, 8)
        Phase start times per joint (the last entry is the move's end).
    jerk : ndarray, shape (..., n, 7)
        Constant jerk of each phase.
    q0, q1 : ndarray, shape (..., n)
    """

    duration: np.ndarray
    T: np.ndarray
    jerk: np.ndarray
    q0: np.ndarray
    q1: np.ndarray

    def trajectory(self, index=(), t=None) -> Trajectory:
        """Move `index` (an index into the batch shape) as a Trajectory (as :func:`jerk_limited` returns it).

        Examples
        --------
        >>> batch = jerk_limited_batch([[0.0], [0.0]], [[1.0], [2.0]], vmax=1.0, amax=2.0, jmax=10.0)
        >>> round(batch.trajectory(1).duration, 6) == round(float(batch.duration[1]), 6)
        True
        """
        from . import _jerk, _topp_kernels

        T, jerk, q0, q1 = self.T[index], self.jerk[index], self.q0[index], self.q1[index]
        if T.ndim != 2:
            raise ValueError(f"`index` must select one move of the batch shape {self.duration.shape}.")
        K = _topp_kernels.load()
        T, jerk, q0, q1 = (np.ascontiguousarray(x) for x in (T, jerk, q0, q1))
        P, V, A = (np.empty_like(T) for _ in range(3))
        if K is not None:
            K.phase_states(q0, T, jerk, q1, P, V, A)
        else:
            P, V, A = _jerk.integrate_phases(q0, 0.0, 0.0, np.diff(T, axis=-1), jerk)
            P[:, -1], V[:, -1], A[:, -1] = q1, 0.0, 0.0
        ev = _jerk.profile_eval(T, jerk, P, V, A, K)
        total = float(self.duration[index])
        times = np.sort(np.concatenate([T.reshape(-1), np.linspace(0.0, total, 101)])) if t is None \
            else np.linspace(0.0, total, int(t))
        q, qd, qdd, qddd = ev(times)
        return Trajectory._make(ev, times, q, qd, qdd, qddd)


def jerk_limited_batch(q0: ArrayLike, q1: ArrayLike, *, vmax: ArrayLike, amax: ArrayLike,
                       jmax: ArrayLike) -> JerkProfiles:
    """:func:`jerk_limited` for many rest-to-rest moves at once (closed form, no loop over the batch).

    Parameters
    ----------
    q0, q1 : array_like, shape (..., n)
        Start and goal positions (broadcast against each other).
    vmax, amax, jmax : float or array_like, shape (n,)

    Returns
    -------
    JerkProfiles

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> batch = jerk_limited_batch(rng.uniform(-1, 1, (1000, 7)), rng.uniform(-1, 1, (1000, 7)),
    ...                            vmax=2.0, amax=10.0, jmax=1000.0)
    >>> batch.duration.shape, bool(np.all(batch.duration > 0))
    ((1000,), True)
    """
    from . import _jerk

    A = as_float_array(q0, "q0")
    B = as_float_array(q1, "q1")
    if A.ndim < 1 or B.ndim < 1 or A.shape[-1] != B.shape[-1]:
        raise ValueError(f"`q0` and `q1` must have shape (..., n) with the same n; got {A.shape} and {B.shape}.")
    A, B = np.broadcast_arrays(A, B)
    check_finite(A, "q0")
    check_finite(B, "q1")
    v, a, j = _jerk_limits(A.shape[-1], vmax, amax, jmax)
    from . import _topp_kernels

    T, jerk, total = _jerk.rest_batch(A, B, v, a, j, _topp_kernels.load())
    return JerkProfiles(total, T, jerk, np.array(A), np.array(B))
