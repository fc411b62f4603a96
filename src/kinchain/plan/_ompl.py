"""OMPL on kinchain scenes: the joint space, a state validity checker and a batched motion validator.

OMPL 2.0's Python bindings (PyPI ``ompl``, extra ``plan``) are imported here only. The
validity checker calls the compiled sphere check of one state (and, where the spheres flag
it, the exact geometry: "in collision" is the exact verdict, as in `plan.motion`); the motion validator
(``motion="batched"``, the default) checks a whole edge in one compiled call
(``motion_free``: its states spread first, early exit), where OMPL's own
``DiscreteMotionValidator`` (``motion="per_state"``) calls the Python checker once per
state. Both check states at most `resolution` apart (joint space, rad).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import _search
from ._motion import DEFAULT_RESOLUTION, MotionPlan, sample_box

__all__ = ["OMPLSpace", "ompl_space"]


def _state_array(s, n: int) -> np.ndarray:
    return np.array([s[i] for i in range(n)])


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
              reach: float | None = None) -> MotionPlan:
        """Plan from `start` to the configuration `goal` with an OMPL planner, as a `MotionPlan`.

        `planner` names a class of ``ompl.geometric`` ("RRTConnect", "RRTstar", "BITstar",
        "PRM", ...); asymptotically optimal ones get OMPL's path-length objective and use the
        whole `time_limit`. ``simplify`` runs OMPL's ``simplifySolution``.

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

        t0 = time.perf_counter()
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


def build(n: int, lo: np.ndarray, hi: np.ndarray, chk: _search.Checker, step: float, motion: str,
          scene=None) -> OMPLSpace:
    """`OMPLSpace` over the box [lo, hi] with the checks of `chk` (any `Checker`, also a test's)."""
    from ompl import base as ob

    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    state_free, segment_free = chk.state_free, chk.segment_free
    if chk.cf is None:  # the compiled entries themselves: no lookup per call
        from . import _loader

        k, model = _loader.kernels(), chk.model
        state_ok, segment_ok = k.state_ok, k.segment_ok

        def state_free(q):
            return state_ok(model, q)

        def segment_free(q0, q1, step):
            return segment_ok(model, q0, q1, step)

    exact_segment: Callable[[np.ndarray, np.ndarray], bool] | None = None
    if scene is not None:  # "in collision" is the exact geometry's verdict (docs/plan.md):
        # ask it where the spheres object
        from ._motion import _exactly_free_segment

        sphere_free = state_free

        def state_free(q):
            return sphere_free(q) or not bool(scene.in_collision(q, exact=True))

        def exact_check(q0, q1) -> bool:  # at the adapter's resolution, like every other OMPL check
            return _exactly_free_segment(scene, q0, q1, step)

        exact_segment = exact_check

    def valid(s) -> bool:
        return state_free(np.array([s[i] for i in range(n)]))

    si.setStateValidityChecker(valid)
    si.setStateValidityCheckingResolution(step / space.getMaximumExtent())
    keep: tuple = (valid,)
    if motion == "batched":
        class BatchedMotionValidator(ob.MotionValidator):
            def checkMotion(self, s1, s2, *last) -> bool:
                a, b = np.array([s1[i] for i in range(n)]), np.array([s2[i] for i in range(n)])
                if segment_free(a, b, step):
                    return True
                # an end only the spheres flag (a start or goal touching nothing): that segment exactly
                return exact_segment is not None and not (sphere_free(a) and sphere_free(b)) and exact_segment(a, b)

        mv = BatchedMotionValidator(si)
        si.setMotionValidator(mv)
        keep = keep + (mv, BatchedMotionValidator)
    si.setup()
    return OMPLSpace(si, space, n, step, motion, scene, keep)
