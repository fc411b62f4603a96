"""OMPL on kinchain scenes: the joint space, a state validity checker and a batched motion validator.

OMPL 2.0's Python bindings (PyPI ``ompl``, extra ``plan``) are imported here only. The
validity checker calls the compiled sphere check of one state (and, near the start and the
goal, where the spheres flag it, the exact geometry: as `plan.motion`, whose trees live in the
sphere-free space and reach a start or goal only the spheres flag by exactly checked states); the motion validator
(``motion="batched"``, the default) checks a whole edge in one compiled call
(``onward_free_ws``: certified stretches instead of every state, early exit), where OMPL's own
``DiscreteMotionValidator`` (``motion="per_state"``) calls the Python checker once per
state. Both decide the same thing: s2 and the states between s1 and s2 at most `resolution`
apart (joint space, rad) free in the sphere model (s1 is valid by OMPL's contract). The callbacks read
OMPL's states through OMPL's own ``serialize`` into preallocated arrays (`_Reader`) and call
the compiled checks bound to the model (`functools.partial`, no Python frame between): a
batched run is then mostly the compiled checks' own work (docs/plan.md, the OMPL section).
"""

from __future__ import annotations

import ctypes
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from . import _search
from ._motion import DEFAULT_RESOLUTION, MotionPlan, sample_box

__all__ = ["OMPLSpace", "ompl_space"]


def _state_array(s, n: int) -> np.ndarray:
    return np.array([s[i] for i in range(n)])


_NB_HANDLE = b"nb_handle"  # the capsule name nanobind passes as a C++ `void *` (kept alive: the capsule
# holds a pointer to these bytes)


def _capsule(buf: np.ndarray):
    """A capsule on the memory of the float64 array `buf`, in the form nanobind takes for a `void *`."""
    new = ctypes.pythonapi.PyCapsule_New
    new.restype, new.argtypes = ctypes.py_object, [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    return new(buf.ctypes.data, _NB_HANDLE, None)


@dataclass(eq=False)
class _Reader:
    """Reading OMPL states into NumPy without a Python call per joint.

    ``read(cap, state)`` is OMPL's ``RealVectorStateSpace::serialize``: a copy of the n values into
    the memory of ``views[i][0]`` through its capsule ``views[i][1]`` (0.17 us for 7 joints, where
    ``np.fromiter`` over ``state[i]`` took 2.3 us and allocated). The views belong to the thread
    that built the space (``owner``): the compiled checks release the GIL, so a second planner
    thread gets fresh arrays from ``vec`` instead. When these bindings do not take the capsule
    (checked on a state when built), ``read`` falls back to indexing.
    """

    read: Callable
    vec: Callable
    views: tuple
    owner: int


def _reader(space, n: int) -> _Reader:
    idx = range(n)

    def vec(s):
        return np.fromiter(map(s.__getitem__, idx), np.float64, n)

    arrays = [np.empty(n) for _ in range(3)]
    views = tuple((a, _capsule(a)) for a in arrays)
    read = space.serialize
    probe = space.allocState()
    for i in range(n):
        probe[i] = 0.5 + i
    try:
        read(views[0][1], probe)
        ok = bool(np.array_equal(views[0][0], vec(probe)))
    except (TypeError, ValueError, RuntimeError):
        ok = False
    if not ok:
        def read(cap, s, _views={id(c): a for a, c in views}):
            _views[id(cap)][:] = vec(s)
    return _Reader(read, vec, views, threading.get_ident())


@dataclass(eq=False)
class OMPLSpace:
    """OMPL's `SpaceInformation` for a scene, with conversions and a one-call `solve`.

    Attributes
    ----------
    si : ompl.base.SpaceInformation
        Set up: bounds = the planner's sampling box, validity checker, motion validator.
    space : ompl.base.RealVectorStateSpace
    n : int
    resolution : float
        Joint-space distance between checked states of an edge (rad).
    motion : str
        "batched" (kinchain's compiled edge check) or "per_state" (OMPL's discrete validator).
    """

    si: object
    space: object
    n: int
    resolution: float
    motion: str
    scene: object = None
    _keep: tuple = ()

    def state(self, q):
        """An OMPL state holding the configuration `q` (n,).

        Examples
        --------
        >>> from kinchain import plan
        >>> from kinchain.plan import _demo
        >>> sp = plan.ompl_space(_demo.scene())
        >>> float(sp.state([0.1, 0.2, 0.3])[2])
        0.3
        """
        s = self.si.allocState()
        for i, v in enumerate(np.asarray(q, dtype=np.float64).reshape(self.n)):
            s[i] = float(v)
        return s

    def endpoints(self, qs) -> None:
        """Register the start and goal states (rows of `qs`) whose neighbourhood gets the exact check.

        Within ``ENDPOINT_ZONE`` (rad) of those the conservative sphere model flags, a state
        it flags is valid when the exact geometry finds it free (`solve` registers its start
        and goal; call this before running an OMPL planner on ``si`` yourself). Replaces the
        previous registration.

        Examples
        --------
        >>> from kinchain import plan
        >>> from kinchain.plan import _demo
        >>> sp = plan.ompl_space(_demo.scene())
        >>> sp.endpoints([_demo.START, _demo.GOAL])
        """
        Q = np.array(qs, dtype=np.float64).reshape(-1, self.n)
        scene: Any = self.scene
        if scene is not None:  # only those the spheres flag need the exception
            Q = Q[np.asarray(scene.in_collision(Q), dtype=np.bool_).reshape(-1)]
        self._keep[-1][:] = [Q] if len(Q) else []

    def path(self, geometric_path) -> np.ndarray:
        """The waypoints of an OMPL ``PathGeometric`` as an array (m, n).

        Examples
        --------
        >>> from ompl import geometric as og
        >>> from kinchain import plan
        >>> from kinchain.plan import _demo
        >>> sp = plan.ompl_space(_demo.scene())
        >>> p = og.PathGeometric(sp.si)
        >>> p.append(sp.state([0.0] * 3)); p.append(sp.state([0.1] * 3))
        >>> sp.path(p).shape
        (2, 3)
        """
        return np.array([_state_array(geometric_path.getState(i), self.n)
                         for i in range(geometric_path.getStateCount())]).reshape(-1, self.n)

    def solve(self, start, goal, *, planner: str = "RRTConnect", time_limit: float = 1.0, simplify: bool = True,
              reach: float | None = None, seed: int | None = None) -> MotionPlan:
        """Plan from `start` to the configuration `goal` with an OMPL planner, as a `MotionPlan`.

        `planner` names a class of ``ompl.geometric`` ("RRTConnect", "RRTstar", "BITstar",
        "PRM", ...); asymptotically optimal ones get OMPL's path-length objective and use the
        whole `time_limit`. ``simplify`` runs OMPL's ``simplifySolution``. ``seed`` (int >= 0)
        reseeds OMPL's process-wide generator (to ``seed + 1``: OMPL reserves 0) before the
        planner is built, so the same seed gives the same search, whichever motion validator
        (both check the same states, so they then grow the same trees).

        Examples
        --------
        >>> from kinchain import plan
        >>> from kinchain.plan import _demo
        >>> scene = _demo.scene()
        >>> sp = plan.ompl_space(scene)
        >>> res = sp.solve(_demo.START, _demo.GOAL, time_limit=5.0)
        >>> res.success, bool(scene.check_motion(res.path[:-1], res.path[1:]).all())
        (True, True)
        """
        from ompl import base as ob
        from ompl import geometric as og

        if seed is not None:
            from ompl import util as ou

            if not int(seed) >= 0:
                raise ValueError(f"`seed` must be an int >= 0; got {seed!r}.")
            level = ou.getLogLevel()
            ou.setLogLevel(ou.LOG_NONE)  # OMPL logs that reseeding after the first sample is not deterministic;
            ou.RNG.setSeed(int(seed) + 1)  # for the generators created after it (the planner's) it is
            ou.setLogLevel(level)
        t0 = time.perf_counter()
        self.endpoints([start, goal])
        ss = og.SimpleSetup(self.si)
        ss.setStartAndGoalStates(self.state(start), self.state(goal))
        pl = getattr(og, planner)(self.si)
        if reach is not None and hasattr(pl, "setRange"):
            pl.setRange(float(reach))
        optimizing = planner in ("RRTstar", "BITstar", "InformedRRTstar", "SORRTstar", "PRMstar", "AORRTC")
        if optimizing:
            ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(self.si))
        ss.setPlanner(pl)
        status = ss.solve(float(time_limit))
        t1 = time.perf_counter()
        solved = bool(status) and str(status) == "Exact solution"
        if not solved:
            return MotionPlan(False, np.zeros((0, self.n)), t1 - t0, 0, f"OMPL {planner}: {status}",
                              resolution=self.resolution, scene=self.scene)
        raw = self.path(ss.getSolutionPath())
        if simplify:
            ss.simplifySolution()
        t2 = time.perf_counter()
        path = self.path(ss.getSolutionPath())
        return MotionPlan(True, path, t2 - t0, 0, "solved", simplify_time=t2 - t1,
                          initial_length=_search.length(raw), length=_search.length(path), raw_path=raw,
                          goal_index=0, resolution=self.resolution, scene=self.scene)


def ompl_space(scene, *, resolution: float | None = None, motion: str = "batched") -> OMPLSpace:
    """OMPL's space information for `scene`: its validity checks, kinchain's compiled kernels.

    Parameters
    ----------
    scene : collision.Scene
        The robot and its obstacles (checked with the sphere model).
    resolution : float, optional
        Joint-space distance between checked states of an edge (rad; default 0.03, as
        `plan.motion` and ``scene.check_motion``).
    motion : {"batched", "per_state"}
        "batched": a motion validator checking each edge in one compiled call;
        "per_state": OMPL's ``DiscreteMotionValidator`` calling the state checker per state.

    Returns
    -------
    OMPLSpace
        ``.si`` for any OMPL planner; ``.solve(start, goal, planner=...)`` for one call.

    Examples
    --------
    >>> from kinchain import plan
    >>> from kinchain.plan import _demo
    >>> sp = plan.ompl_space(_demo.scene())
    >>> sp.si.isValid(sp.state(_demo.START)), sp.si.isValid(sp.state([0.0, 0.0, 0.0]))   # the post at x = 2.2
    (True, False)
    """
    try:
        import ompl  # noqa: F401
    except ImportError as exc:
        raise ImportError("`plan.ompl_space` needs OMPL's Python bindings (pip install kinchain[plan]).") from exc
    if motion not in ("batched", "per_state"):
        raise ValueError(f"`motion` must be 'batched' or 'per_state'; got {motion!r}.")
    robot = getattr(scene, "robot", None)
    if robot is None or not hasattr(scene, "_kernel_model"):
        raise TypeError(f"`scene` must be a kinchain.collision.Scene; got {type(scene).__name__}.")
    step = DEFAULT_RESOLUTION if resolution is None else float(resolution)
    if not step > 0:
        raise ValueError(f"`resolution` must be positive; got {resolution!r}.")
    return build(robot.n, *sample_box(robot), _search.Checker(scene._kernel_model()), step, motion, scene)


ENDPOINT_ZONE = 0.4  # rad (joint-space Euclidean): around the start and goal states of `solve` (or of
# `OMPLSpace.endpoints`), a state the conservative spheres flag is asked of the exact geometry; elsewhere the
# sphere verdict stands. Asking the exact geometry everywhere made ~30 % of OMPL's random states cost a Python
# coal check (~0.3 ms) and both validators slower than the states they saved (0.6x batched vs per state)


def build(n: int, lo: np.ndarray, hi: np.ndarray, chk: _search.Checker, step: float, motion: str,
          scene=None) -> OMPLSpace:
    """`OMPLSpace` over the box [lo, hi] with the checks of `chk` (any `Checker`, also a test's).

    Validity: the sphere model's verdict, except within `ENDPOINT_ZONE` of a registered endpoint
    (``sp.endpoints``, set by `solve`), where a state the spheres flag is free when the exact
    geometry says so (MotionBenchMaker's starts and goals often touch the conservative spheres
    only). The batched motion validator applies the same rule to every state of an edge: one
    compiled sphere call for the edge, and only when it fails with an end in a zone the flagged
    states go to the exact geometry (one batched call).
    """
    from ompl import base as ob

    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    sphere_free, segment_free = chk.state_free, chk.segment_free
    onward_free = segment_free  # s1 known valid (OMPL's contract): s2 and the states between
    if chk.cf is None:  # the compiled entries themselves, bound to the model: no Python frame between
        from . import _loader

        k = _loader.kernels()
        sphere_free, segment_free = partial(k.state_ok, chk.model), partial(k.segment_ok, chk.model)
        onward_free = partial(k.onward_ok, chk.model)

    ends: list = []  # the registered endpoints (rows), filled by OMPLSpace.solve / .endpoints

    def near_end(q) -> bool:
        return bool(ends) and bool((((ends[0] - q) ** 2).sum(axis=1) <= ENDPOINT_ZONE ** 2).any())

    def exact_free(q) -> bool:  # a state the spheres flag: free when in a zone and the exact geometry agrees
        return scene is not None and near_end(q) and not bool(scene.in_collision(q, exact=True))

    cut = _compiled_zone_cut() if chk.cf is None else None  # the zone intervals compiled, with the kernels

    def exact_segment(q0, q1) -> bool:  # an edge the spheres reject: its zone states exactly (_zone_segment)
        if scene is None or not ends:
            return False
        E = ends[0]
        if cut is None:
            return _zone_segment(scene, q0, q1, step, E, segment_free)
        out = np.empty((len(E), 2))
        m = cut(q0, q1, E, ENDPOINT_ZONE ** 2, out)
        return m > 0 and _zone_segment(scene, q0, q1, step, E, segment_free, out[:m].tolist())

    rd = _reader(space, n)
    (qv, cv), (qa, ca), (qb, cb) = rd.views
    read, vec, owner, ident = rd.read, rd.vec, rd.owner, threading.get_ident

    def valid(s) -> bool:  # the buffers are the building thread's; another thread gets fresh arrays
        if ident() == owner:
            read(cv, s)
            q = qv
        else:
            q = vec(s)
        return bool(sphere_free(q)) or exact_free(q)

    si.setStateValidityChecker(valid)
    si.setStateValidityCheckingResolution(step / space.getMaximumExtent())
    keep: tuple = (valid, rd)
    if motion == "batched":
        class BatchedMotionValidator(ob.MotionValidator):
            def checkMotion(self, s1, s2, *last) -> bool:
                if ident() == owner:
                    read(ca, s1)
                    read(cb, s2)
                    a, b = qa, qb
                else:
                    a, b = vec(s1), vec(s2)
                return bool(onward_free(a, b, step)) or exact_segment(a, b)

        mv = BatchedMotionValidator(si)
        si.setMotionValidator(mv)
        keep = keep + (mv, BatchedMotionValidator)
    si.setup()
    return OMPLSpace(si, space, n, step, motion, scene, keep + (ends,))


def _zone_intervals(a: np.ndarray, b: np.ndarray, E: np.ndarray) -> list[tuple[float, float]]:
    """The parameter intervals (sorted, merged) where a + t (b - a), t in [0, 1], is within the zone of a row of E."""
    out = np.empty((len(E), 2))
    m = _zone_cut(np.asarray(a, dtype=float), np.asarray(b, dtype=float), np.asarray(E, dtype=float),
                  ENDPOINT_ZONE ** 2, out)
    return [(float(t0), float(t1)) for t0, t1 in out[:m]]


def _zone_cut(a, b, E, r2, out):
    """The merged zone intervals of a -> b into ``out`` (k, 2), their count (`_zone_intervals`' one
    implementation, in plain loops so that Numba compiles it).

    Compiled by `_compiled_zone_cut`: it runs on every edge the spheres reject once an endpoint is
    registered (~1 us, where the NumPy arithmetic per row took ~13 us).
    """
    n = a.shape[0]
    A = 0.0
    for j in range(n):
        A += (b[j] - a[j]) ** 2
    m = 0
    for i in range(E.shape[0]):
        wd = 0.0
        ww = 0.0
        for j in range(n):
            w = a[j] - E[i, j]
            wd += w * (b[j] - a[j])
            ww += w * w
        B, C = 2.0 * wd, ww - r2
        if A == 0.0:
            if C <= 0.0:
                out[m, 0], out[m, 1] = 0.0, 1.0
                m += 1
            continue
        disc = B * B - 4.0 * A * C
        if disc < 0.0:
            continue
        r = math.sqrt(disc)
        t0, t1 = max(0.0, (-B - r) / (2 * A)), min(1.0, (-B + r) / (2 * A))
        if t0 <= t1:
            k = m  # insertion, sorted by (t0, t1)
            while k > 0 and (out[k - 1, 0] > t0 or (out[k - 1, 0] == t0 and out[k - 1, 1] > t1)):
                out[k, 0], out[k, 1] = out[k - 1, 0], out[k - 1, 1]
                k -= 1
            out[k, 0], out[k, 1] = t0, t1
            m += 1
    if m == 0:
        return 0
    w = 0
    for i in range(1, m):
        if out[i, 0] <= out[w, 1]:
            out[w, 1] = max(out[w, 1], out[i, 1])
        else:
            w += 1
            out[w, 0], out[w, 1] = out[i, 0], out[i, 1]
    return w + 1


_CUT: dict = {}


def _compiled_zone_cut():
    """`_zone_cut` compiled (Numba, disk-cached: it calls nothing), or None without Numba."""
    if "f" not in _CUT:
        try:
            import numba
        except ImportError:
            _CUT["f"] = None
        else:
            _CUT["f"] = numba.njit(cache=True, nogil=True)(_zone_cut)
    return _CUT["f"]


def _zone_segment(scene, a: np.ndarray, b: np.ndarray, step: float, E: np.ndarray, segment_free,
                  zones: list | None = None) -> bool:
    """a -> b valid under `build`'s rule, states at most `step` apart: the pieces outside every endpoint
    zone by the compiled sphere edge check (early exit), then the states inside a zone: spheres first
    (one batch), the flagged ones by the exact geometry (batches of 4, early exit). `zones`: the
    edge's `_zone_intervals` when the caller has them."""
    if zones is None:
        zones = _zone_intervals(a, b, E)
    if not zones:
        return False  # the sphere check of the whole edge has failed already
    d = b - a
    outside, t = [], 0.0
    for t0, t1 in zones:
        if t0 > t:
            outside.append((t, t0))
        t = t1
    if t < 1.0:
        outside.append((t, 1.0))
    for t0, t1 in outside:
        if not segment_free(a + t0 * d, a + t1 * d, step):
            return False
    length = float(np.linalg.norm(d))
    inside = [a + u * d for t0, t1 in zones
              for u in np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) * length / step)) + 1))]
    states = np.array(inside)
    flagged = states[np.asarray(scene.in_collision(states), dtype=np.bool_).reshape(-1)]
    return not any(np.asarray(scene.in_collision(flagged[i:i + 4], exact=True)).any()  # early exit
                   for i in range(0, len(flagged), 4))
