"""What may touch what: a robot's collision model, a world of obstacles and batched checks.

``Scene(robot, ...)`` holds the robot (its ``robot.collisions``), a sphere model of it that provably
covers that geometry (fitted automatically and cached on disk, or read from a spherized URDF or an
SRDF), named obstacles and the allowed (disabled) link pairs. Two tiers answer "does q collide":
``scene.in_collision(q)`` on the spheres (compiled, batched, conservative: never "free" where the
exact geometry collides) and ``scene.in_collision(q, exact=True)`` / ``distance`` / ``colliding_pairs``
on the geometry itself through coal (extra ``collision``). ``allowed_collisions(robot)`` computes
MoveIt Setup Assistant's disabled pairs by sampling; ``read_srdf`` / ``AllowedCollisions.to_srdf``
speak MoveIt's SRDF. See docs/collision.md.
"""

from __future__ import annotations

from .allowed import allowed_collisions
from .scene import DEFAULT_RESOLUTION, Scene
from .srdf import REASONS, AllowedCollisions, read_srdf

__all__ = ["Scene", "AllowedCollisions", "allowed_collisions", "read_srdf", "REASONS", "DEFAULT_RESOLUTION"]
