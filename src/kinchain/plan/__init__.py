"""Collision-free IK and motion planning on a `collision.Scene` (API.md "kinchain.plan").

``plan.motion(scene, start, goal)`` plans a joint-space path with RRT-Connect in compiled
kernels on the scene's sphere model (the goal a configuration, a set of them or a pose),
shortcuts it and returns a `MotionPlan` (``res.trajectory()`` times it);
``plan.ik(scene, T)`` / ``plan.ik_all(scene, T)`` are IK that sees the scene;
``plan.ompl_space(scene)`` hands the scene's checks to OMPL's planners. docs/plan.md.

Examples
--------
>>> from kinchain import plan
>>> sorted(plan.__all__)[:3]
['MotionPlan', 'SceneIKSolutions', 'ik']
"""

from __future__ import annotations

from ._ik import SceneIKSolutions, ik, ik_all
from ._motion import MotionPlan, motion

__all__ = ["MotionPlan", "SceneIKSolutions", "ik", "ik_all", "motion", "ompl_space"]


def ompl_space(scene, **options):
    """OMPL (2.0 Python bindings) space information backed by `scene`'s checks; see `plan._ompl`.

    Examples
    --------
    >>> from kinchain import plan
    >>> callable(plan.ompl_space)
    True
    """
    from ._ompl import ompl_space as build

    return build(scene, **options)
