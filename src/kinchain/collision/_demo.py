"""A one-link arm with one collision sphere: the robot of the `Scene` methods' examples."""

from __future__ import annotations

import numpy as np

__all__ = ["ball_arm"]


def ball_arm():
    """A planar 1R arm (unit link) whose link carries a sphere of radius 0.1 at its frame.

    Examples
    --------
    >>> arm = ball_arm()
    >>> arm.n, arm.collisions[0].geometry, arm.collisions[0].size
    (1, 'sphere', (0.1,))
    """
    from .. import models
    from ..robot.collision_geometry import Collision
    from ..robot.serial import SerialRobot

    ball = Collision(link="l", frame=1, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="sphere",
                     size=(0.1,), mesh=None, mesh_found=False)
    return SerialRobot.from_chain(models.planar(1).chain, collisions=[ball])
