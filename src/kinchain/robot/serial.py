"""`SerialRobot`: holds a compiled chain plus names, limits and configurations; delegates.

The robot is frozen after construction. Every method recomputes what it
needs; nothing depends on another method having been called first.
"""

from __future__ import annotations

import dataclasses
import types
import warnings
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._checks import as_batch, as_float_array, check_choice, check_finite, check_positive
from .. import se3
from ..ik import analytic as _analytic
from ..ik import numerical as _ik
from . import fk as _fk
from . import jacobian as _jacobian
from .chain import Chain, chain_from_dh
from .dh import dh_from_chain
from .link import Link
from .collision_geometry import Collision, check_collisions
from .visual import Visual, check_visuals

__all__ = ["SerialRobot", "JointLimitWarning"]

UNITS = ("m", "mm", "cm", "in", "ft")
_F64 = np.dtype(np.float64)


class JointLimitWarning(UserWarning):
    """`fk`/`fk_all` got joint values outside `qlim` (the pose is still computed)."""


class SerialRobot:
    """A serial manipulator compiled to one chain representation (robot/chain.py).

    Parameters
    ----------
    links : sequence of Link
        DH rows, base to tip.
    convention : {"standard", "modified"}
        "standard": A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha) (the lecture's);
        "modified" (Craig): A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d).
    base, tool : array_like, shape (4, 4), optional
        T_world_base0 and T_linkn_tool (identity when omitted).
    name : str
    unit : str
        Length unit of a, d, prismatic joints and poses ("m", "mm", ...).
    configs : mapping of str to array_like (n,), optional
        Named configurations (rad / length unit).
    vlim, alim, jlim : float or array_like (n,), optional
        Joint velocity, acceleration and jerk limits (rad/s, rad/s^2, rad/s^3;
        length unit per s, s^2, s^3 for prismatic joints), > 0; ``inf`` (the default)
        where unknown. A scalar applies to every joint.

    Examples
    --------
    >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
    >>> arm.fk([0.0, np.pi / 2])[:3, 3].round(12) + 0.0
    array([1., 1., 0.])
    """

    __slots__ = ("_chain", "_links", "_convention", "_name", "_unit", "_qlim",
                 "_joint_names", "_configs", "_visuals", "_collisions", "_frozen", "_packed", "_qshape", "_vlim",
                 "_alim", "_jlim", "__weakref__")
    # the slots' types, for mypy (set once in _setup through object.__setattr__)
    _chain: Chain
    _links: tuple[Link, ...] | None
    _convention: str | None
    _name: str
    _unit: str
    _qlim: np.ndarray
    _joint_names: tuple[str, ...]
    _configs: Mapping[str, np.ndarray]
    _visuals: tuple[Visual, ...]
    _collisions: tuple[Collision, ...]
    _frozen: bool
    _packed: np.ndarray
    _qshape: tuple[int, ...]
    _vlim: np.ndarray
    _alim: np.ndarray
    _jlim: np.ndarray

    def __init__(self, links: Sequence[Link], convention: str = "standard", base: ArrayLike | None = None,
                 tool: ArrayLike | None = None, name: str = "", unit: str = "m",
                 configs: Mapping[str, ArrayLike] | None = None, *, vlim: ArrayLike | None = None,
                 alim: ArrayLike | None = None, jlim: ArrayLike | None = None):
        links = tuple(links)
        if not links:
            raise ValueError("`links` must hold at least one Link; got none.")
        for i, lk in enumerate(links):
            if not isinstance(lk, Link):
                raise TypeError(f"`links[{i}]` must be a kinchain.Link; got {type(lk).__name__}.")
        check_choice(convention, "convention", ("standard", "modified"))
        base = _check_pose(base, "base")
        tool = _check_pose(tool, "tool")
        chain = chain_from_dh(links, convention, base=base, tool=tool)
        qlim = np.array([lk.qlim if lk.qlim is not None else (-np.inf, np.inf) for lk in links], dtype=float)
        names = tuple(lk.name if lk.name else f"q{i + 1}" for i, lk in enumerate(links))
        self._setup(chain, qlim, names, name, unit, configs, links, convention, limits=(vlim, alim, jlim))

    @classmethod
    def from_chain(cls, chain: Chain, *, qlim: ArrayLike | None = None, joint_names: Sequence[str] | None = None,
                   name: str = "", unit: str = "m", configs: Mapping[str, ArrayLike] | None = None,
                   visuals: Sequence[Visual] = (), collisions: Sequence[Collision] = (),
                   vlim: ArrayLike | None = None, alim: ArrayLike | None = None,
                   jlim: ArrayLike | None = None) -> "SerialRobot":
        """Build a robot directly from a compiled `Chain` (URDF import, conversions).

        `visuals` (`kinchain.Visual`, e.g. from a URDF file) is kept as `robot.visuals`,
        `collisions` (`kinchain.Collision`) as `robot.collisions`; `vlim`, `alim`, `jlim` as for
        `SerialRobot`.

        Examples
        --------
        >>> from kinchain import models
        >>> puma = models.puma560()
        >>> copy = SerialRobot.from_chain(puma.chain, qlim=puma.qlim, name="puma copy")
        >>> bool(np.allclose(copy.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), puma.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])))
        True
        >>> copy.links is None                                    # built from a chain, not from DH rows
        True
        """
        if not isinstance(chain, Chain):
            raise TypeError(f"`chain` must be a kinchain.robot.chain.Chain; got {type(chain).__name__}.")
        n = chain.n
        qlim = np.tile([-np.inf, np.inf], (n, 1)) if qlim is None else as_batch(qlim, "qlim", (2,))
        if qlim.shape != (n, 2):
            raise ValueError(f"`qlim` must have shape ({n}, 2); got {qlim.shape}.")
        names = tuple(joint_names) if joint_names is not None else tuple(f"q{i + 1}" for i in range(n))
        self = object.__new__(cls)
        self._setup(chain, qlim, names, name, unit, configs, None, None, visuals, collisions,
                    limits=(vlim, alim, jlim))
        return self

    @classmethod
    def from_dh_table(cls, rows: Sequence[Mapping], *, convention: str = "standard", angles: str = "rad",
                      unit: str = "m", base: ArrayLike | None = None, tool: ArrayLike | None = None,
                      name: str = "", configs: Mapping[str, ArrayLike] | None = None) -> "SerialRobot":
        """Build a robot from DH rows as written in a robot file (docs/robot-files.md).

        Parameters
        ----------
        rows : sequence of mapping
            One mapping per joint with ``a, alpha, d, theta, joint`` and
            optional ``offset, qlim, name``.
        convention : {"standard", "modified"}
        angles : {"rad", "deg"}
            Unit of alpha, theta, revolute offsets, revolute limits and the
            revolute entries of `configs`.
        unit, base, tool, name, configs
            As for `SerialRobot`.

        Examples
        --------
        >>> rows = [{"a": 1, "alpha": 0, "d": 0, "theta": 0, "joint": "revolute", "qlim": [-90, 90]}]
        >>> SerialRobot.from_dh_table(rows, angles="deg").qlim.round(4)
        array([[-1.5708,  1.5708]])
        """
        from ..io import robot_from_rows

        return robot_from_rows(rows, convention=convention, angles=angles, unit=unit, base=base,
                               tool=tool, name=name, configs=configs)

    def _setup(self, chain, qlim, names, name, unit, configs, links, convention, visuals=(), collisions=(),
               limits=(None,) * 3):
        set_ = object.__setattr__
        if not isinstance(name, str):
            raise TypeError(f"`name` must be a str; got {type(name).__name__}.")
        check_choice(unit, "unit", UNITS)
        n = chain.n
        if len(names) != n or len(set(names)) != n:
            raise ValueError(f"`joint_names` must be {n} distinct names; got {names!r}.")
        qlim = np.array(qlim, dtype=float)
        if np.any(np.isnan(qlim)) or np.any(qlim[:, 0] > qlim[:, 1]):
            raise ValueError(f"`qlim` must have lower <= upper in every row; got {qlim.tolist()}.")
        qlim.setflags(write=False)
        cfg = {}
        for key, val in (configs or {}).items():
            v = np.array(as_batch(val, f"configs[{key!r}]", (n,)), dtype=float)
            check_finite(v, f"configs[{key!r}]")
            v.setflags(write=False)
            cfg[str(key)] = v
        visuals = check_visuals(visuals, chain.n_motions + 1)
        collisions = check_collisions(collisions, chain.n_motions + 1)
        rates = [rate_limits(v, k, n) for v, k in zip(limits, ("vlim", "alim", "jlim"))]
        for attr, val in (("_vlim", rates[0]), ("_alim", rates[1]), ("_jlim", rates[2]),
                          ("_chain", chain), ("_links", links), ("_convention", convention), ("_name", name),
                          ("_unit", unit), ("_qlim", qlim), ("_joint_names", names),
                          ("_configs", types.MappingProxyType(cfg)), ("_visuals", visuals),
                          ("_collisions", collisions),
                          ("_packed", _fk.pack(chain, qlim)),
                          ("_qshape", (n,)), ("_frozen", True)):
            set_(self, attr, val)

    def __setattr__(self, key, value):
        raise AttributeError(f"SerialRobot is frozen; cannot set {key!r}. Build a new robot instead.")

    def __reduce__(self):  # pickle / copy / multiprocessing: rebuild through _setup
        return (_restore, (self._chain, self._qlim, self._joint_names, self._name, self._unit, dict(self._configs),
                           self._links, self._convention, self._visuals, self._collisions,
                           (self._vlim, self._alim, self._jlim)))

    # -- description -------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of (independent) joint variables."""
        return self._chain.n

    @property
    def chain(self) -> Chain:
        """The compiled chain every kernel works on."""
        return self._chain

    @property
    def links(self) -> tuple[Link, ...] | None:
        """The DH table the robot was built from (None for a chain built otherwise, e.g. URDF)."""
        return self._links

    @property
    def convention(self) -> str | None:
        """"standard" or "modified" for DH-built robots, else None."""
        return self._convention

    @property
    def name(self) -> str:
        return self._name

    @property
    def unit(self) -> str:
        """Length unit of poses and prismatic joints."""
        return self._unit

    @property
    def qlim(self) -> np.ndarray:
        """(n, 2) array of [lower, upper]; -inf/inf where unlimited (read-only)."""
        return self._qlim

    @property
    def vlim(self) -> np.ndarray:
        """(n,) joint velocity limits (rad/s; length unit/s for prismatic joints), inf where unknown (read-only)."""
        return self._vlim

    @property
    def alim(self) -> np.ndarray:
        """(n,) joint acceleration limits (per s^2), inf where unknown (read-only)."""
        return self._alim

    @property
    def jlim(self) -> np.ndarray:
        """(n,) joint jerk limits (per s^3), inf where unknown (read-only)."""
        return self._jlim

    def with_limits(self, vlim: ArrayLike | None = None, alim: ArrayLike | None = None,
                    jlim: ArrayLike | None = None, qlim: ArrayLike | None = None) -> "SerialRobot":
        """A copy of the robot with new velocity, acceleration, jerk or position limits.

        Parameters
        ----------
        vlim, alim, jlim : float or array_like, shape (n,), optional
            New limits (> 0, ``inf`` for none; a scalar applies to every joint).
            None keeps the robot's.
        qlim : array_like, shape (n, 2), optional
            New position limits [lower, upper]; None keeps the robot's.

        Returns
        -------
        SerialRobot
            Everything else (chain, names, configurations, geometry) is shared.

        Raises
        ------
        ValueError
            For a limit <= 0 or NaN, or a wrong shape, naming the parameter.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> arm.vlim
        array([inf, inf])
        >>> fast = arm.with_limits(vlim=[2.0, 3.0], alim=10.0)
        >>> fast.vlim, fast.alim, fast.jlim
        (array([2., 3.]), array([10., 10.]), array([inf, inf]))
        """
        n = self.n
        rates = tuple(cur if v is None else rate_limits(v, k, n) for v, k, cur in
                      ((vlim, "vlim", self._vlim), (alim, "alim", self._alim), (jlim, "jlim", self._jlim)))
        links, ql = self._links, self._qlim
        if qlim is not None:
            ql = as_batch(qlim, "qlim", (2,))
            if ql.shape != (n, 2):
                raise ValueError(f"`qlim` must have shape ({n}, 2); got {ql.shape}.")
            if links is not None:
                links = tuple(dataclasses.replace(lk, qlim=None if np.all(np.isinf(q)) else tuple(q))
                              for lk, q in zip(links, ql.tolist()))
        robot = object.__new__(SerialRobot)
        robot._setup(self._chain, ql, self._joint_names, self._name, self._unit, dict(self._configs), links,
                     self._convention, self._visuals, self._collisions, limits=rates)
        return robot

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._joint_names

    @property
    def configs(self) -> Mapping[str, np.ndarray]:
        """Named configurations (read-only mapping of name -> (n,) array)."""
        return self._configs

    @property
    def visuals(self) -> tuple[Visual, ...]:
        """Visual geometry for viewers (`kinchain.Visual`): one per URDF ``<visual>``; ``()`` for DH robots.

        World pose at q: ``robot.fk_all(q)[..., v.frame, :, :] @ v.T_frame_visual`` (docs/urdf.md#visual-geometry).
        """
        return self._visuals

    @property
    def collisions(self) -> tuple[Collision, ...]:
        """Collision geometry (`kinchain.Collision`): one per URDF ``<collision>``; ``()`` for DH robots.

        World pose at q: ``robot.fk_all(q)[..., c.frame, :, :] @ c.T_frame_collision``; `kinchain.collision`
        builds its checks from these (docs/collision.md).

        Examples
        --------
        >>> from kinchain import models
        >>> models.puma560().collisions
        ()
        """
        return self._collisions

    @property
    def revolute(self) -> np.ndarray:
        """(n,) bool: True where the independent variable drives a revolute joint."""
        ch = self._chain
        if ch.coupling is None:
            return ~ch.prismatic
        driven = np.abs(ch.coupling) > 0
        return ~np.any(driven & ch.prismatic[:, None], axis=0)

    def __repr__(self) -> str:
        kind = f"{self._convention} DH" if self._convention else "chain"
        return f"SerialRobot(name={self._name!r}, n={self.n}, {kind}, unit={self._unit!r})"

    # -- pictures ---------------------------------------------------------------
    def plot(self, q: ArrayLike, **kwargs):
        """Draw the robot at `q` with matplotlib; returns the Axes (`kinchain.plot.robot`).

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt
        >>> ax = SerialRobot([Link(a=1.0), Link(a=1.0)]).plot([0.3, 0.6])
        >>> ax.name
        '3d'
        >>> plt.close("all")
        """
        from .. import plot as _plot

        return _plot.robot(self, q, **kwargs)

    # -- kinematics ----------------------------------------------------------
    def _q(self, q: ArrayLike, degrees: bool = False, finite: bool = True) -> np.ndarray:
        """Validated float64 q (..., n), revolute entries converted from deg; finite unless ``finite=False``."""
        q = as_float_array(q, "q")
        q = as_batch(q if q.ndim else q[None], "q", (self.n,))
        if not isinstance(degrees, (bool, np.bool_)):
            raise TypeError(f"`degrees` must be True or False; got {type(degrees).__name__}.")
        if degrees:
            q = np.where(self.revolute, np.deg2rad(q), q)
        if finite and not np.all(np.isfinite(q)):
            check_finite(q, "q")
        return q

    def fk(self, q: ArrayLike, *, degrees: bool = False) -> np.ndarray:
        """Tool pose in the base frame, T_base_tool = base @ A_1(q1) ... A_n(qn) @ tool.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint values: rad for revolute joints (deg with ``degrees=True``,
            which converts the revolute entries only), `self.unit` for
            prismatic ones. Any leading batch shape.

        Returns
        -------
        T_base_tool : ndarray, shape (..., 4, 4)

        Raises
        ------
        ValueError
            If `q` has the wrong last dimension or holds NaN or inf.

        Warns
        -----
        JointLimitWarning
            If a value lies outside `qlim`; the pose is still returned.
            `within_limits` tells which configurations are inside.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> arm.fk([[0.0, 0.0], [0.0, 90.0]], degrees=True)[:, :3, 3].round(12) + 0.0
        array([[2., 0., 0.],
               [1., 1., 0.]])
        """
        K = _fk._state["K"]
        if (K and type(q) is np.ndarray and q.shape == self._qshape and q.dtype is _F64 and q.flags.carray
                and not degrees):
            out = np.empty((4, 4))  # fast path: one configuration, kernels loaded
            status = K.fk_one(self._packed, q, out)
            if status:
                self._report(status, q)
            return out
        T, status = _fk.evaluate(self._packed, self._chain, self._q(q, degrees, finite=False))
        if status:
            self._report(status, q)
        return T

    def fk_all(self, q: ArrayLike, *, degrees: bool = False) -> np.ndarray:
        """Poses of the base and every link frame, in the base frame.

        Parameters
        ----------
        q : array_like, shape (..., n)
            As for `fk` (same errors and `JointLimitWarning`).

        Returns
        -------
        T_base_link : ndarray, shape (..., n + 1, 4, 4)
            Index 0 is the base; the tool belongs to the last link, so
            ``fk_all(q)[..., -1, :, :] == fk(q)``.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> arm.fk_all([0.0, 0.0])[-1, :3, 3]
        array([2., 0., 0.])
        """
        T, status = _fk.evaluate(self._packed, self._chain, self._q(q, degrees, finite=False), all_frames=True)
        if status:
            self._report(status, q)
        return T

    def _report(self, status: int, q) -> None:
        """Raise for non-finite q (status bit 1), warn for q outside the limits (bit 2)."""
        if status & 1:
            check_finite(np.asarray(q, dtype=float), "q")
        if status & 2:
            warnings.warn(f"`q` is outside the joint limits `qlim` of {self._name or 'the robot'}; "
                          "the pose is computed anyway (see `within_limits`).", JointLimitWarning, stacklevel=3)

    def within_limits(self, q: ArrayLike, *, degrees: bool = False, tol: float = 0.0) -> np.ndarray | bool:
        """Whether every joint value lies in ``[lower - tol, upper + tol]`` of `qlim`.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint values (rad, or deg with ``degrees=True`` for the revolute entries).
        tol : float, default 0.0
            Slack added to both sides of every limit (rad / length unit).

        Returns
        -------
        bool or ndarray of bool, shape (...)
            False where any value is outside or NaN.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0, qlim=(-1.0, 1.0)), Link(a=1.0)])
        >>> arm.within_limits([[0.5, 9.0], [1.5, 0.0]])
        array([ True, False])
        """
        tol = check_positive(tol, "tol", strict=False)
        q = self._q(q, degrees, finite=False)
        ok = np.all((q >= self._qlim[:, 0] - tol) & (q <= self._qlim[:, 1] + tol), axis=-1)
        return bool(ok) if ok.ndim == 0 else ok

    def random_q(self, count: int | tuple[int, ...] | None = None,
                 rng: np.random.Generator | int | None = None) -> np.ndarray:
        """Joint values drawn uniformly within the limits, shape ``(count, n)`` (``(n,)`` without `count`).

        Unlimited revolute joints draw from [-pi, pi] (a one-sided limit spans
        2 pi from its finite side). Prismatic joints need finite limits.

        Parameters
        ----------
        count : int or tuple of int, optional
            Number of configurations (or a batch shape); None (the default):
            one configuration, shape ``(n,)``.
        rng : numpy.random.Generator, int or None
            Random generator or seed.

        Returns
        -------
        q : ndarray, shape (count, n), or (n,) when `count` is None

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0, qlim=(0.0, 0.5)), Link(a=1.0)])
        >>> q = arm.random_q(100, rng=0)
        >>> q.shape, bool(arm.within_limits(q).all())
        ((100, 2), True)
        >>> arm.random_q(rng=0).shape
        (2,)
        """
        shape = () if count is None else _count_shape(count)
        lo, hi = self._qlim[:, 0].copy(), self._qlim[:, 1].copy()
        bad = [nm for nm, r, a, b in zip(self._joint_names, self.revolute, lo, hi)
               if not r and not (np.isfinite(a) and np.isfinite(b))]
        if bad:
            raise ValueError(f"random_q needs finite `qlim` for prismatic joints; {', '.join(bad)} "
                             "unlimited (give the Link a qlim).")
        both = ~np.isfinite(lo) & ~np.isfinite(hi)
        lo, hi = np.where(both, -np.pi, lo), np.where(both, np.pi, hi)
        lo = np.where(np.isfinite(lo), lo, hi - 2 * np.pi)
        hi = np.where(np.isfinite(hi), hi, lo + 2 * np.pi)
        return np.random.default_rng(rng).uniform(lo, hi, size=shape + (self.n,))

    # -- differential kinematics and numerical IK (robot/jacobian.py, kinchain/ik/) ------------------
    def jacobian(self, q: ArrayLike, frame: str = "base", *, degrees: bool = False) -> np.ndarray:
        """Geometric Jacobian, rows [vx vy vz wx wy wz] (`kinchain.robot.jacobian`).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint values (``degrees=True`` converts the revolute entries; the
            columns stay per rad).
        frame : {"base", "tool"}
            "base": tool-point velocity and angular velocity in the frame `fk`
            returns poses in; "tool": both rotated into the tool frame.

        Returns
        -------
        J : ndarray, shape (..., 6, n)

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> arm.jacobian([0.0, 0.0])[[1, 5]]
        array([[2., 1.],
               [1., 1.]])
        """
        if frame != "base" and frame != "tool":
            check_choice(frame, "frame", ("base", "tool"))
        if type(q) is np.ndarray and q.shape == self._qshape and q.dtype is _F64 and not degrees:
            return _jacobian.jacobian(self._chain, q, frame)
        return _jacobian.jacobian(self._chain, self._q(q, degrees), frame)

    def manipulability(self, q: ArrayLike, *, degrees: bool = False, mask: ArrayLike | None = None) -> np.ndarray:
        """Yoshikawa's manipulability: product of the singular values of J (base frame).

        That is ``sqrt(det(J J^T))`` for 6 (or more) joints and ``sqrt(det(J^T J))`` for
        fewer. `mask` (6 bools / weights, nonzero = kept) selects task rows, e.g.
        ``[1, 1, 1, 0, 0, 0]`` for the translational measure (units of length^k: the
        rows mix length and angle otherwise). Shape (...).

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])            # planar 2R: a1 a2 |sin q2| in the plane
        >>> arm.manipulability([[0.3, np.pi / 2], [0.3, np.pi / 6]], mask=[1, 1, 0, 0, 0, 0]).round(12)
        array([1. , 0.5])
        """
        return _jacobian.manipulability(self.jacobian(q, degrees=degrees), _task_rows(mask))

    def condition(self, q: ArrayLike, *, degrees: bool = False, mask: ArrayLike | None = None) -> np.ndarray:
        """Condition number of J (largest / smallest singular value; inf when singular), (...).

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> golden = (1 + np.sqrt(5)) / 2                          # J = [[-1, -1], [1, 0]] at q = (0, 90 deg)
        >>> bool(np.isclose(arm.condition([0.0, np.pi / 2], mask=[1, 1, 0, 0, 0, 0]), golden**2))
        True
        """
        return _jacobian.condition(self.jacobian(q, degrees=degrees), _task_rows(mask))

    def is_singular(self, q: ArrayLike, *, tol: float = 1e-6, degrees: bool = False,
                    mask: ArrayLike | None = None) -> np.ndarray:
        """True where ``sigma_min(J) <= tol * sigma_max(J)`` (inverse condition below `tol`), (...).

        Robots with fewer than 6 joints use the singular values of their n columns, so the
        4-joint lecture arm is singular only where its own columns are dependent; `mask`
        restricts to task rows as in `manipulability`.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> arm.is_singular([[0.3, 0.0], [0.3, 1.0]], mask=[1, 1, 0, 0, 0, 0])   # stretched out / bent
        array([ True, False])
        """
        tol = check_positive(tol, "tol")
        return _jacobian.is_singular(self.jacobian(q, degrees=degrees), tol, _task_rows(mask))

    def ik(self, T: ArrayLike, q0: ArrayLike | None = None, **options):
        """IK, closed form first, with hard joint limits (`kinchain.ik.numerical`); returns an `IKResult`.

        On chains with a closed form (see `ik_all`; 7-joint arms with their free joint
        at q0's value) each target gets the valid in-limit closed-form solution nearest
        to `q0`, verified by FK like every result; targets where that gives nothing, and
        chains without a closed form, get the numerical solver (damped least squares,
        started from the closed-form solution when there is one). See docs/ik.md.

        Parameters
        ----------
        T : array_like, shape (..., 4, 4)
            Target poses T_base_tool (rigid transforms). A batch is solved at once.
        q0 : array_like, shape (n,) or broadcastable to (..., n), optional
            Start; default the middle of the joint limits (0 where unlimited).
        **options
            Keyword-only: ``mask`` (6 weights/bools for [vx vy vz wx wy wz]; default all 1),
            ``mask_frame="base"`` (or "tool": the masked error components are taken in the
            tool frame, e.g. ``mask=[1, 1, 1, 1, 1, 0]`` = position plus approach axis), ``tol_pos=1e-9``
            (length unit), ``tol_rot=1e-9`` (rad),
            ``max_iter=60`` (per attempt), ``restarts=250`` (random in-limit restarts),
            ``rng=None``, ``joint_limits=True``, ``progress=None`` (tqdm bar: True,
            False, or None = only for >= 10,000 targets on a terminal),
            ``backend=None`` ("numba" / "numpy"), ``damping=1e-9`` (LM floor w_n),
            ``method="auto"`` ("analytic": the closed form only, NotImplementedError without
            one; "numerical" or "numeric": the numerical solver only),
            ``degrees=False`` (True: `q0` and the returned ``q`` in deg for revolute joints).

        Returns
        -------
        IKResult
            ``q``, ``success``, ``iterations``, ``position_error``, ``rotation_error``,
            ``restarts_used``, ``status``. ``success`` comes from a fresh FK of ``q``;
            ``iterations == 0`` where the closed form answered.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> res = arm.ik(arm.fk([0.3, 0.8]), mask=[1, 1, 0, 0, 0, 0], rng=0)
        >>> bool(res.success), bool(np.allclose(arm.fk(res.q)[:2, 3], arm.fk([0.3, 0.8])[:2, 3]))
        (True, True)
        """
        return _ik.ik(self, T, q0, **options)

    def ik_path(self, T_path: ArrayLike, q0: ArrayLike, **options):
        """One IK solution per pose of a path, staying on q0's branch (`kinchain.ik.numerical.ik_path`).

        Each pose is solved warm-started from the previous solution (no random restarts by
        default, so the solver cannot hop to another branch); `IKResult.status` names where
        that failed: "not_converged", "jump" (a joint moved more than ``max_step``, default
        0.5 rad), "limit", "singular" (``singular_tol=1e-3`` on the inverse condition, or
        det J changing sign). Other options as for `ik`.

        Examples
        --------
        >>> from kinchain import models
        >>> puma = models.puma560()
        >>> q_path = np.linspace([0.1, -0.6, 0.2, 0.3, 0.5, 0.1], [0.3, -0.4, 0.4, 0.2, 0.7, 0.3], 8)
        >>> res = puma.ik_path(puma.fk(q_path), q_path[0])
        >>> bool(res.success.all()), bool(np.allclose(res.q, q_path, atol=1e-6))   # stays on q0's branch
        (True, True)
        """
        return _ik.ik_path(self, T_path, q0, **options)

    def follow(self, path, q0: ArrayLike, **options):
        """Joint trajectory that follows a Cartesian path (`kinchain.traj.follow`, via `ik_path`).

        `path` is a `kinchain.traj.CartesianTrajectory`; the result reports where the
        robot could not stay on q0's branch or within its limits.

        Examples
        --------
        >>> from kinchain import models, traj
        >>> puma = models.puma560()
        >>> q0 = np.array([0.1, -0.6, 0.2, 0.3, 0.5, 0.1])
        >>> path = traj.cartesian(puma.fk(q0), puma.fk(q0 + 0.05), 10)    # a straight line in space
        >>> res = puma.follow(path, q0)
        >>> res.ok, res.traj.q.shape
        (True, (10, 6))
        """
        from .. import traj as _traj

        return _traj.follow(self, path, q0, **options)

    def ik_all(self, T: ArrayLike, free: ArrayLike | None = None, free_joint: int | str | None = None, *,
               degrees: bool = False, tol: float = 1e-9, position_only: bool = False):
        """Every closed-form IK solution for target poses T (`kinchain.ik.analytic`).

        The family is detected from the chain, never from the model's name: 6
        joints with a spherical wrist (Pieper: Puma 560, Stanford, ...) or a
        spherical shoulder (axes 1-3 through one point, solved through the
        inverse chain), 6 revolute joints with axes 2-4 parallel and axes 5, 6
        intersecting (UR family), planar 2R/3R, and 7 revolute joints of which
        one, held fixed, leaves one of these (Franka Panda with q7 fixed, KUKA
        iiwa and other SRS arms with q3 fixed). See docs/ik.md.

        Parameters
        ----------
        T : array_like, shape (..., 4, 4)
            Target poses T_base_tool (rigid transforms).
        free : array_like, shape broadcastable with T's batch, optional
            7-joint arms only: the value(s) of the fixed joint (rad, or deg with
            ``degrees=True``; a sweep over the self-motion if an array). The batch
            of the result is ``np.broadcast_shapes(T.shape[:-2], np.shape(free))``:
            one pose and ``free`` of shape (F,) give ``q`` of shape (F, k, 7);
            ``T[:, None]`` (N, 1, 4, 4) with (F,) gives (N, F, k, 7). Default: the
            middle of the fixed joint's limits (0 where unlimited).
        free_joint : int or str, optional
            7-joint arms only: the joint held fixed, as an index into ``q``
            (0-based: 6 is q7) or a name from `joint_names`. Default: the first of
            q3, q7, q1, q2, q4, q5, q6 that leaves a closed-form six-joint chain
            (q3 is the usual redundancy parameter of SRS arms, q7 that of the Panda).
        degrees : bool, default False
            Return revolute joints in degrees (and read `free` in degrees).
        tol : float, default 1e-9
            A candidate is valid when its FK position error is at most
            ``tol * length_scale`` and its rotation error at most ``tol`` rad.
        position_only : bool, default False
            Planar 2R arms only: check the tool position, not its orientation
            (both elbow branches then solve a reachable point).

        Returns
        -------
        IKSolutions
            ``q`` (..., k, n) NaN where not ``valid``, ``valid``,
            ``within_limits``, ``singular``, ``residual``, ``position_error``,
            ``rotation_error`` (..., k), ``branch`` (k labels); for 7-joint arms
            ``free_joint`` and ``free`` (the fixed values, broadcast to the batch).

        Notes
        -----
        Branch labels (one per slot, the same for every pose): Pieper arms
        ``"shoulder=left|right elbow=up|down wrist=noflip|flip"`` (for the
        Puma 560 these are Corke's ``ikine_a`` letters l/r, u/d, n/f;
        a prismatic joint 3 gives ``reach=far|near``, parallel axes 1, 2 give
        ``lift=a|b``, general axes 1-3 ``arm=1..4`` in increasing joint-3
        angle); spherical-shoulder arms (and the Panda with q7 fixed)
        ``"shoulder=noflip|flip elbow=up|down wrist=left|right"`` (the words of
        the inverse chain, whose wrist is the arm's shoulder); UR family
        ``"shoulder=left|right wrist=noflip|flip elbow=up|down"``; planar
        ``"elbow=up|down"`` (up: the elbow joint turns negatively about its
        axis, e.g. q2 < 0 for `models.planar`). Other words name the
        first/second root of the subproblem that fixes that joint
        (`kinchain.ik.analytic`).

        Revolute angles are wrapped to (-pi, pi]; when that is outside the
        joint's limits but the value +- 2 pi is inside, that one is returned.
        A joint the pose leaves undetermined (a singularity, e.g. the wrist
        with axes 4 and 6 aligned) is set to q = 0 and its solutions are
        flagged ``singular``. Chains of no supported family raise
        NotImplementedError naming the geometry found; use `ik` for them.

        Examples
        --------
        >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)])
        >>> sol = arm.ik_all(arm.fk([0.3, 0.8]), position_only=True)
        >>> sol.branch
        ('elbow=up', 'elbow=down')
        >>> sol.q.round(6) + 0.0
        array([[ 1.1, -0.8],
               [ 0.3,  0.8]])

        A 7-joint arm with one joint held fixed, swept over three values:

        >>> from kinchain import models
        >>> panda = models.panda()
        >>> q = panda.configs["ready"]
        >>> sol = panda.ik_all(panda.fk(q), free=[q[6] - 0.2, q[6], q[6] + 0.2])
        >>> sol.free_joint, sol.q.shape
        (6, (3, 8, 7))
        >>> bool(np.any(np.all(np.abs(sol.q[1] - q) < 1e-9, axis=-1)))
        True
        """
        if isinstance(free_joint, str):
            if free_joint not in self._joint_names:
                raise ValueError(f"`free_joint` must be a joint index or one of {self._joint_names}; "
                                 f"got {free_joint!r}.")
            free_joint = self._joint_names.index(free_joint)
        return _analytic.ik_all(self._chain, T, qlim=self._qlim, degrees=degrees, tol=tol,
                               position_only=position_only, free=free, free_joint=free_joint)

    # -- files and symbolic form ---------------------------------------------
    def save(self, path, *, angles: str | None = None):
        """Write the DH table to a .yaml/.json file (`kinchain.io.save_robot`); returns the path.

        ``kinchain.load_robot(robot.save(path))`` rebuilds an identical robot.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from kinchain import load_robot, models
        >>> arm = models.lecture_arm()
        >>> path = arm.save(pathlib.Path(tempfile.mkdtemp()) / "arm.yaml")
        >>> bool(np.allclose(load_robot(path).fk([0.1, 0.2, 0.3, 0.4]), arm.fk([0.1, 0.2, 0.3, 0.4])))
        True
        """
        from ..io import save_robot

        return save_robot(self, path, angles=angles)

    def fk_symbolic(self, *, simplify: bool = True):
        """T_base_tool as a sympy Matrix in q1..qn (`kinchain.symbolic.fk_symbolic`).

        Examples
        --------
        >>> SerialRobot([Link(a=1.0), Link(a=1.0)]).fk_symbolic()[0, 3]
        cos(q1) + cos(q1 + q2)
        """
        from .symbolic import fk_symbolic

        return fk_symbolic(self, simplify=simplify)

    def to_urdf(self, path) -> None:
        """Write the chain as a URDF file, lengths in m (`kinchain.io.urdf.to_urdf`).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> from kinchain import load_robot, models
        >>> puma = models.puma560()
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "puma.urdf"
        >>> puma.to_urdf(path)
        >>> q = puma.random_q(5, rng=0)
        >>> bool(np.allclose(load_robot(path).fk(q), puma.fk(q)))
        True
        """
        from ..io.urdf import to_urdf

        to_urdf(self, path)

    @classmethod
    def from_chain_dh(cls, robot: "SerialRobot", convention: str = "standard", *,
                      tol: float = 1e-9) -> "SerialRobot":
        """A DH-table robot (plus base/tool) with `robot`'s FK (`kinchain.robot.dh.dh_from_chain`).

        Names, limits, unit and configs carry over. Raises ValueError naming the joints when a
        joint is coupled (mimic).

        Examples
        --------
        >>> from kinchain import models
        >>> ur5 = models.ur5()
        >>> from_chain = SerialRobot.from_chain(ur5.chain)                 # no DH table, e.g. from a URDF
        >>> dh = SerialRobot.from_chain_dh(from_chain, "modified")
        >>> q = ur5.random_q(5, rng=0)
        >>> dh.convention, bool(np.allclose(dh.fk(q), ur5.fk(q)))
        ('modified', True)
        """
        links, base, tool = dh_from_chain(robot.chain, convention, qlim=robot.qlim, joint_names=robot.joint_names,
                                          tol=tol)
        return cls(links, convention=convention, base=base, tool=tool, name=robot.name, unit=robot.unit,
                   configs=robot.configs)


def _restore(chain, qlim, names, name, unit, configs, links, convention, visuals=(), collisions=(),
             limits=(None,) * 3) -> SerialRobot:
    robot = object.__new__(SerialRobot)
    robot._setup(dataclasses.replace(chain), qlim, names, name, unit, configs, links, convention, visuals,
                 collisions, limits=limits)
    return robot


def rate_limits(value, name: str, n: int) -> np.ndarray:
    """(n,) read-only float array of a velocity/acceleration/jerk limit: > 0, inf allowed, scalars broadcast."""
    if value is None:
        arr = np.full(n, np.inf)
    else:
        arr = as_float_array(value, name)
        if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
            raise ValueError(f"`{name}` must be a number or have shape ({n},); got {arr.shape}.")
        if np.any(np.isnan(arr)) or np.any(arr <= 0):
            raise ValueError(f"`{name}` must be > 0 (inf for no limit) in every joint; got {arr.tolist()}.")
        arr = np.array(np.broadcast_to(arr, (n,)), dtype=np.float64)
    arr.setflags(write=False)
    return arr


def _count_shape(count) -> tuple[int, ...]:
    shape = count if isinstance(count, tuple) else (count,)
    for c in shape:
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0:
            raise ValueError(f"`count` must be a non-negative int or a tuple of them; got {count!r}.")
    return tuple(int(c) for c in shape)


def _task_rows(mask):
    if mask is None:
        return None
    return _ik.parse_mask(mask) > 0


def _check_pose(T, name):
    if T is None:
        return None
    T = as_batch(T, name, (4, 4))
    if T.shape != (4, 4):
        raise ValueError(f"`{name}` must have shape (4, 4); got {T.shape}.")
    if not se3.is_transform(T):
        raise ValueError(f"`{name}` must be a rigid transform (orthonormal R, last row 0 0 0 1).")
    return T
