"""Closed-form families from the chain's screw geometry: detection, branch labels, 7-joint sub-chains.

`_geometry` turns a compiled `Chain` into its zero-configuration screw axes;
`_detect` finds the family and returns a `_Plan` (the NumPy solver, branch
labels and the points the subproblems need), cached per chain (`_plan`). A
7-joint arm's plan holds, per joint that may be held fixed, the plan of the
six joints left (`_free_plan`, checked not to change with the held value).
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass

import numpy as np

from ..robot.chain import Chain
from ._subproblems import (_rotmat, _solve_parallel3, _solve_pieper_general, _solve_pieper_intersect,
                           _solve_pieper_parallel, _solve_planar)

__all__ = ["default_free_joint", "family", "supported"]


_GEOM_TOL = 1e-9       # relative tolerance of the structure tests (parallel, intersecting)


_SUPPORTED = ("6 joints with a spherical wrist or a spherical shoulder (Pieper), 6 revolute joints with axes "
              "2-4 parallel and axes 5, 6 intersecting (UR family), 2-3 parallel revolute joints (planar), or "
              "7 revolute joints of which one, held fixed, leaves one of these")


@dataclass(frozen=True, eq=False)
class _Geometry:
    w: np.ndarray          # (n, 3) joint axes at v = 0, base frame
    r: np.ndarray          # (n, 3) a point on each axis
    M: np.ndarray          # (4, 4) tool pose at v = 0
    Minv: np.ndarray
    prismatic: np.ndarray
    default: np.ndarray    # (n,) joint value v that means q = 0 (used for undetermined joints)
    scale: float


def _geometry(chain: Chain) -> _Geometry:
    T = np.array(chain.base, dtype=float)
    w, r = [], []
    for i in range(chain.n_motions):
        F = T @ chain.pre[i]
        w.append(F[:3, :3] @ chain.axis[i])
        r.append(F[:3, 3].copy())
        T = F @ chain.post[i]
    M = T @ chain.tool
    Minv = np.eye(4)
    Minv[:3, :3] = M[:3, :3].T
    Minv[:3, 3] = -M[:3, :3].T @ M[:3, 3]
    # the same length scale as ik/numerical.py, so tolerances agree
    return _Geometry(w=np.array(w), r=np.array(r), M=M, Minv=Minv, prismatic=chain.prismatic.copy(),
                     default=chain.qoffset.copy(), scale=chain.length_scale)


def _parallel(a, b):
    return float(np.linalg.norm(np.cross(a, b))) <= _GEOM_TOL


def _closest(w1, r1, w2, r2):
    """Closest points of two non-parallel lines and their distance."""
    d = r2 - r1
    c = w1 @ w2
    den = 1.0 - c * c
    t1 = (d @ w1 - c * (d @ w2)) / den
    t2 = (c * (d @ w1) - d @ w2) / den
    p1, p2 = r1 + t1 * w1, r2 + t2 * w2
    return p1, p2, float(np.linalg.norm(p1 - p2))


def _line_dist(w, r, p):
    d = p - r
    return float(np.linalg.norm(d - w * (d @ w)))


class _Plan:
    def __init__(self, family, solver, branch, geo, **data):
        self.family, self.solver, self.branch, self.geo, self.data = family, solver, branch, geo, data


def _detect(chain: Chain) -> _Plan:
    n = chain.n
    if chain.coupling is not None and not (chain.coupling.shape == (n, n)
                                           and np.array_equal(chain.coupling, np.eye(n))):
        raise NotImplementedError("ik_all: chains with coupled (mimic) joints have no closed form here; "
                                  "use robot.ik(T) (numerical).")
    geo = _geometry(chain)
    if n == 7:
        return _detect_seven(geo)
    return _detect_geometry(geo)


def _detect_geometry(geo: _Geometry, shoulder: bool = True) -> _Plan:
    """The closed-form family of a 2-, 3- or 6-joint screw geometry (NotImplementedError naming it if none)."""
    w, r, pr = geo.w, geo.r, geo.prismatic
    n = len(w)
    tol = _GEOM_TOL * geo.scale
    why = None
    if n in (2, 3) and not pr.any():
        if all(_parallel(w[0], w[i]) for i in range(1, n)):
            if n == 2 and _line_dist(w[1], r[1], geo.M[:3, 3]) <= tol:
                return _Plan("planar", _solve_planar, ("elbow=none",), geo, point_on_last=True)
            return _Plan("planar", _solve_planar, _labels(("elbow",)), geo)
        why = "its joint axes are not all parallel"
    elif n == 6:
        c = _meet3(geo, 3, tol)
        if c is not None:
            return _detect_pieper(geo, c)
        if (not pr.any() and _parallel(w[1], w[2]) and _parallel(w[1], w[3])
                and not _parallel(w[0], w[1]) and not _parallel(w[4], w[1]) and not _parallel(w[4], w[5])):
            o, _, dist = _closest(w[4], r[4], w[5], r[5])
            if dist <= tol and _line_dist(w[1], r[1], r[2]) > tol and _line_dist(w[2], r[2], r[3]) > tol:
                return _Plan("parallel3", _solve_parallel3, _labels(("shoulder", "wrist", "elbow")), geo, o=o,
                             kernel=2)
        if shoulder and _meet3(geo, 0, tol) is not None:
            inner = _detect_pieper(_reversed(geo), _meet3(geo, 0, tol))
            return _Plan("pieper_shoulder", None, tuple(_swap_words(b) for b in inner.branch), geo, inner=inner,
                         kernel=3 if inner.data.get("kernel") == 1 else None)
        why = ("it has no spherical wrist (axes 4-6 through one point), no spherical shoulder (axes 1-3 "
               "through one point) and not axes 2-4 parallel")
    else:
        why = f"it has {n} joints"
    raise NotImplementedError(f"ik_all: no closed-form solution for this chain: {why} "
                              f"(supported: {_SUPPORTED}); use robot.ik(T) (numerical).")


def _meet3(geo, i, tol):
    """The common point of revolute axes i, i+1, i+2 (no two parallel), or None."""
    w, r, pr = geo.w, geo.r, geo.prismatic
    if pr[i:i + 3].any() or _parallel(w[i], w[i + 1]) or _parallel(w[i + 1], w[i + 2]):
        return None
    c, _, dist = _closest(w[i], r[i], w[i + 1], r[i + 1])
    return c if dist <= tol and _line_dist(w[i + 2], r[i + 2], c) <= tol else None


def _reversed(geo: _Geometry) -> _Geometry:
    """The inverse chain: P^-1 = e_n(-v_n) ... e_1(-v_1), so axes in reverse order, joint values negated."""
    eye = np.eye(4)
    return _Geometry(w=geo.w[::-1].copy(), r=geo.r[::-1].copy(), M=eye, Minv=eye, prismatic=geo.prismatic[::-1].copy(),
                     default=-geo.default[::-1], scale=geo.scale)


def _swap_words(label):
    """Branch label of the inverse chain in the arm's own terms: its wrist is the arm's shoulder."""
    words = dict(w.split("=") for w in label.split())
    out = {"shoulder": words.pop("wrist", None)}
    rest = {k: v for k, v in words.items() if k != "shoulder"}
    out.update(rest)
    out["wrist"] = words.get("shoulder")
    return " ".join(f"{k}={v}" for k, v in out.items() if v is not None)


def _screw(w, r, v):
    """4x4 motion about the line (w, r) by v (product-of-exponentials factor)."""
    E = np.eye(4)
    E[:3, :3] = _rotmat(w, np.asarray(v, dtype=float))
    E[:3, 3] = r - E[:3, :3] @ r
    return E


def _inv4(E):
    out = np.eye(4)
    out[:3, :3] = E[:3, :3].T
    out[:3, 3] = -E[:3, :3].T @ E[:3, 3]
    return out


def _sub_geometry(geo: _Geometry, j: int, vj: float, side: int):
    """Six-joint geometry left when joint j is held at joint value vj, and the target maps (L, Rm).

    e_1 ... e_7 = P becomes e'_1 ... e'_6 = L P Rm: with ``side == 0`` the axes after j are moved by
    E = e_j(vj) and Rm = E^-1; with ``side == 1`` the axes before j by E^-1 and L = E^-1."""
    E = _screw(geo.w[j], geo.r[j], vj)
    A = E if side == 0 else _inv4(E)
    w, r = geo.w.copy(), geo.r.copy()
    moved = np.arange(len(w)) > j if side == 0 else np.arange(len(w)) < j
    w[moved] = w[moved] @ A[:3, :3].T
    r[moved] = r[moved] @ A[:3, :3].T + A[:3, 3]
    keep = np.arange(len(w)) != j
    eye = np.eye(4)
    sub = _Geometry(w=w[keep], r=r[keep], M=eye, Minv=eye, prismatic=geo.prismatic[keep],
                    default=geo.default[keep], scale=geo.scale)
    return sub, (eye if side == 0 else A), (_inv4(E) if side == 0 else eye)


_FREE_ORDER = (2, 6, 0, 1, 3, 4, 5)   # default free joint: q3 (SRS arms), then q7 (Panda-like), then the rest


def _detect_seven(geo: _Geometry) -> _Plan:
    """A 7-joint arm: which joints, held fixed, leave a closed-form six-joint chain (checked lazily)."""
    if geo.prismatic.any():
        raise NotImplementedError("ik_all: 7-joint arms with a prismatic joint have no closed form here; "
                                  "use robot.ik(T) (numerical).")
    plan = _Plan("seven", None, (), geo, free={})
    reasons = []
    for j in _FREE_ORDER:
        sub = _free_plan(plan, j)
        if isinstance(sub, _Plan):
            plan.data["default_free"] = j
            return plan
        reasons.append(f"q{j + 1} fixed: {sub}")
    raise NotImplementedError("ik_all: no closed-form solution for this 7-joint chain with any one joint fixed ("
                              + "; ".join(reasons) + "); use robot.ik(T) (numerical).")


def _free_plan(plan: _Plan, j: int):
    """The plan of the 7-joint arm with joint j fixed, or the reason (str) there is none; cached."""
    cache = plan.data["free"]
    if j not in cache:
        geo = plan.geo
        side = 1 if j < (len(geo.w) - 1) / 2 else 0
        subs = []
        why = None
        for dv in (0.0, 0.7, -1.9):   # the structure must not depend on the fixed value
            try:
                subs.append(_detect_geometry(_sub_geometry(geo, j, geo.default[j] + dv, side)[0]))
            except NotImplementedError as exc:
                why = str(exc).split(": ", 2)[-1].split(" (supported")[0]
                break
        if why is None and len({(s.family, s.branch, s.data.get("kernel")) for s in subs}) > 1:
            why = "the remaining chain changes family with the fixed joint's value"
        if why is None and subs[0].family == "planar":
            why = "planar remainder"
        if why is None:
            s0 = subs[0]
            kernel = 3 if (s0.data.get("kernel") == 1 or s0.data.get("kernel") == 3) else None
            cache[j] = _Plan(s0.family, None, s0.branch, geo, j=j, side=side, kernel=kernel)
        else:
            cache[j] = why
    return cache[j]


def _detect_pieper(geo, c):
    w, r, pr = geo.w, geo.r, geo.prismatic
    tol = _GEOM_TOL * geo.scale
    if pr[0] or pr[1]:
        raise NotImplementedError("ik_all: spherical-wrist arm with a prismatic joint 1 or 2 is not supported; "
                                  "use robot.ik(T) (numerical).")
    if _parallel(w[0], w[1]):
        if pr[2] or _parallel(w[2], w[0]):
            raise NotImplementedError("ik_all: spherical-wrist arm with axes 1-3 parallel or a prismatic joint 3 "
                                      "after parallel axes 1, 2 is not supported; use robot.ik(T) (numerical).")
        return _Plan("pieper", _solve_pieper_parallel, _labels(("lift", "elbow", "wrist")), geo, c=c)
    s, s2, dist = _closest(w[0], r[0], w[1], r[1])
    if dist <= tol and not pr[2] and (_line_dist(w[2], r[2], s) <= tol or _line_dist(w[2], r[2], c) <= tol):
        raise NotImplementedError("ik_all: axis 3 passes through the shoulder or the wrist centre, so joint 3 "
                                  "cannot change their distance (a degenerate arm)")
    if dist <= tol:
        kind = "reach" if pr[2] else "elbow"
        return _Plan("pieper", _solve_pieper_intersect, _labels(("shoulder", kind, "wrist")), geo, c=c, s=s,
                     kernel=1)
    if pr[2]:
        raise NotImplementedError("ik_all: spherical-wrist arm with a prismatic joint 3 needs axes 1 and 2 to "
                                  "intersect; use robot.ik(T) (numerical).")
    return _Plan("pieper", _solve_pieper_general, tuple(f"arm={i + 1} {x}" for i in range(4)
                                                         for x in ("wrist=noflip", "wrist=flip")),
                 geo, c=c, r1=s, r2=s2)


_WORDS = {"shoulder": ("left", "right"), "elbow": ("up", "down"), "wrist": ("noflip", "flip"),
          "reach": ("far", "near"), "lift": ("a", "b")}


def _labels(names):
    return tuple(" ".join(f"{nm}={_WORDS[nm][i]}" for nm, i in zip(names, idx))
                 for idx in itertools.product((0, 1), repeat=len(names)))


_CACHE: weakref.WeakKeyDictionary[Chain, object] = weakref.WeakKeyDictionary()


def _plan(chain: Chain) -> _Plan:
    plan = chain._cache.get("ik_all")          # the chain's own cache dict: a plain lookup per call
    if type(plan) is _Plan:
        return plan
    plan = _CACHE.get(chain)
    if plan is None:
        try:
            plan = _detect(chain)
        except NotImplementedError as exc:
            plan = exc
        _CACHE[chain] = plan
    if isinstance(plan, NotImplementedError):
        raise NotImplementedError(str(plan))
    chain._cache["ik_all"] = plan
    return plan  # type: ignore[return-value]


def supported(chain: Chain) -> bool:
    """True when `chain` has a closed form here (what ``method="auto"`` asks first); cached, a dict lookup.

    Examples
    --------
    >>> from kinchain import models
    >>> supported(models.puma560().chain), supported(models.planar(4).chain)
    (True, False)
    """
    known = chain._cache.get("ik_all_supported")
    if known is None:
        try:
            _plan(chain)
            known = True
        except NotImplementedError:
            known = False
        chain._cache["ik_all_supported"] = known
    return known


def family(chain: Chain, free_joint: int | None = None) -> str:
    """Name of the closed-form family of `chain`; NotImplementedError (pointing to robot.ik) if none.

    For a 7-joint chain: the family of the six joints left when `free_joint` (default
    `default_free_joint`) is held fixed.

    Examples
    --------
    >>> from kinchain import models
    >>> family(models.puma560().chain), family(models.ur5().chain)
    ('pieper', 'parallel3')
    >>> family(models.panda().chain) == family(models.panda().chain, free_joint=6)   # q7 held by default
    True
    """
    plan = _plan(chain)
    return _seven_plan(plan, free_joint).family if plan.family == "seven" else plan.family


def default_free_joint(chain: Chain) -> int | None:
    """7-joint chains: the index of the joint `ik_all` holds fixed by default; None for other chains.

    Examples
    --------
    >>> from kinchain import models
    >>> default_free_joint(models.panda().chain), default_free_joint(models.iiwa14().chain)   # q7, q3
    (6, 2)
    >>> default_free_joint(models.puma560().chain) is None
    True
    """
    plan = _plan(chain)
    return plan.data["default_free"] if plan.family == "seven" else None


def _seven_plan(plan: _Plan, free_joint) -> _Plan:
    if free_joint is None:
        return plan.data["free"][plan.data["default_free"]]
    if isinstance(free_joint, (bool, np.bool_)) or not isinstance(free_joint, (int, np.integer)):
        raise TypeError(f"`free_joint` must be a joint index (int) or name; got {type(free_joint).__name__}.")
    j = int(free_joint)
    if not 0 <= j < 7:
        raise ValueError(f"`free_joint` must be in 0..6 (an index into q); got {j}.")
    sub = _free_plan(plan, j)
    if isinstance(sub, str):
        raise NotImplementedError(f"ik_all: no closed form with q{j + 1} (free_joint={j}) fixed: {sub}; "
                                  f"free_joint={plan.data['default_free']} has one.")
    return sub
