"""A small scene for the examples: a planar 3R arm (unit links, capsules) and a post beside it.

Rotating the stretched arm from q = (0.8, 0, 0) to (-0.8, 0, 0) about the base sweeps it through
the post at x = 2.2; the arm has to fold its elbow to pass.
"""

from __future__ import annotations

import numpy as np

START = np.array([0.8, 0.0, 0.0])
GOAL = np.array([-0.8, 0.0, 0.0])


def scene():
    """The planar 3R arm with a capsule per link and a post (box) at x = 2.2.

    Examples
    --------
    >>> from kinchain.plan import _demo
    >>> s = _demo.scene()
    >>> s.names, bool(s.check_motion(_demo.START, _demo.GOAL))
    (('post',), False)
    """
    from .. import SerialRobot, collision, models, se3
    from ..robot.collision_geometry import Collision

    arm = models.planar(3)
    # link i's frame sits at its far end with x along the link: a capsule from -0.9 to -0.1 along x
    T = se3.from_rt(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]), [-0.5, 0.0, 0.0])
    parts = [Collision(link=f"link{i}", frame=i, T_frame_collision=T, origin=T, geometry="capsule",
                       size=(0.08, 0.6), mesh=None, mesh_found=False) for i in (1, 2, 3)]
    robot = SerialRobot.from_chain(arm.chain, qlim=arm.qlim, name="planar3_capsules", collisions=parts)
    s = collision.Scene(robot)
    s.add_box("post", [2.2, 0.0, 0.0], [0.3, 0.3, 1.0])
    return s
