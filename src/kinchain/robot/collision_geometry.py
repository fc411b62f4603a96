"""`Collision`: one piece of collision geometry attached to a frame of a robot (what collision checks use).

A URDF robot lists one `Collision` per ``<collision>`` element of the links on
(or hanging off) its chain (``robot.collisions``); a URDF without any
``<collision>`` falls back to its ``<visual>`` geometry (one warning); DH
robots have none. The geometry's pose in the robot's base frame at q is
``robot.fk_all(q)[..., c.frame, :, :] @ c.T_frame_collision``. Mesh files are
never read here (``kinchain.collision`` reads them with trimesh): a
`Collision` only names them. The fields mirror `kinchain.Visual`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .visual import check_attached, fields_equal, validate_attached

__all__ = ["COLLISION_GEOMETRIES", "Collision", "check_collisions"]

COLLISION_GEOMETRIES = ("box", "cylinder", "sphere", "capsule", "mesh")


@dataclass(frozen=True, eq=False)
class Collision:
    """Collision geometry of one URDF ``<collision>`` element, posed in a frame of the robot's chain.

    Parameters
    ----------
    link : str
        URDF link the ``<collision>`` belongs to.
    frame : int
        Index into ``robot.fk_all(q)[..., frame, :, :]`` the geometry moves with
        (0 = base frame, i = frame after joint motion i; ``-1`` means the last
        frame and is normalised by the robot).
    T_frame_collision : array_like, shape (4, 4)
        Pose of the geometry in that frame: the fixed joints between the chain
        frame and the link, then the ``<collision><origin>``.
    origin : array_like, shape (4, 4)
        The ``<collision><origin>`` as written in the file (T_link_collision).
    geometry : {"box", "cylinder", "sphere", "capsule", "mesh"}
    size : tuple of float
        box: (x, y, z) full edge lengths; cylinder and capsule: (radius, length)
        along the z axis (URDF convention; a capsule's length is that of its
        cylinder part, the caps add a radius at each end); sphere: (radius,);
        mesh: the scale (sx, sy, sz). Lengths in the robot's unit.
    mesh : str or None
        Mesh only: an absolute path when the URI was resolved, else the URI as written.
    mesh_found : bool
        True when `mesh` is an existing file (always False for primitives).
    name : str or None
        The ``<collision name="...">``, if any.
    parent : str or None
        The nearest link toward the URDF root that has collision geometry too (through links
        without any, such as the Panda's ``panda_link8``); None for the root. Links joined this way
        count as adjacent: a collision scene never checks them against each other (MoveIt's rule).

    Examples
    --------
    >>> c = Collision(link="hand", frame=-1, T_frame_collision=np.eye(4), origin=np.eye(4),
    ...               geometry="capsule", size=(0.04, 0.1), mesh=None, mesh_found=False)
    >>> c.geometry, c.size
    ('capsule', (0.04, 0.1))
    >>> c.T_frame_collision.flags.writeable
    False
    """

    link: str
    frame: int
    T_frame_collision: np.ndarray
    origin: np.ndarray
    geometry: str
    size: tuple[float, ...]
    mesh: str | None
    mesh_found: bool
    name: str | None = None
    parent: str | None = None

    def __post_init__(self):
        validate_attached(self, "T_frame_collision", COLLISION_GEOMETRIES)
        size = np.array(self.size)
        if self.geometry == "mesh":
            bad = not np.all(np.isfinite(size)) or np.any(size == 0)
        else:  # lengths: positive (a capsule's cylinder part may be 0: a sphere)
            bad = not np.all(np.isfinite(size)) or np.any(size < 0) or np.any(size[:None if self.geometry
                                                                                  != "capsule" else 1] == 0)
        if bad:
            what = "finite and non-zero" if self.geometry == "mesh" else "positive and finite"
            raise ValueError(f"`size` of a {self.geometry} must be {what}; got {self.size!r}.")

    def __eq__(self, other):
        return fields_equal(self, other)

    __hash__ = None  # type: ignore[assignment]


def check_collisions(collisions: Sequence[Collision], n_frames: int) -> tuple[Collision, ...]:
    """`collisions` as a tuple with ``frame`` in ``0 .. n_frames - 1`` (``-1`` -> last); TypeError/ValueError.

    Examples
    --------
    >>> c = Collision(link="tip", frame=-1, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="sphere",
    ...               size=(0.1,), mesh=None, mesh_found=False)
    >>> [w.frame for w in check_collisions([c], n_frames=3)]
    [2]
    """
    return check_attached(collisions, n_frames, Collision, "collisions")
