"""`Visual`: one piece of visual geometry attached to a frame of a robot (what viewers draw).

A URDF robot lists one `Visual` per ``<visual>`` element of the links on its
chain (``robot.visuals``); DH robots have none. The geometry's pose in the
robot's base frame at q is ``robot.fk_all(q)[..., v.frame, :, :] @ v.T_frame_visual``.
Mesh files are never read here: a `Visual` only names them. See docs/urdf.md#visual-geometry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["GEOMETRIES", "Visual", "check_visuals"]

GEOMETRIES = ("box", "cylinder", "sphere", "mesh")


def _pose(T, name: str) -> np.ndarray:
    arr = np.array(T, dtype=np.float64)
    if arr.shape != (4, 4):
        raise ValueError(f"`{name}` must have shape (4, 4); got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite.")
    arr.setflags(write=False)
    return arr


_SIZE_LEN = {"box": 3, "cylinder": 2, "sphere": 1, "capsule": 2, "mesh": 3}


def validate_attached(obj, pose_field: str, geometries: Sequence[str]) -> None:
    """Normalise and check the fields `Visual` and `kinchain.Collision` share (in place on a frozen dataclass)."""
    set_ = object.__setattr__
    if obj.geometry not in geometries:
        raise ValueError(f"`geometry` must be one of {', '.join(map(repr, geometries))}; got {obj.geometry!r}.")
    if isinstance(obj.frame, bool) or not isinstance(obj.frame, (int, np.integer)):
        raise TypeError(f"`frame` must be an int; got {type(obj.frame).__name__}.")
    set_(obj, "frame", int(obj.frame))
    set_(obj, pose_field, _pose(getattr(obj, pose_field), pose_field))
    set_(obj, "origin", _pose(obj.origin, "origin"))
    size = tuple(float(v) for v in obj.size)
    if len(size) != _SIZE_LEN[obj.geometry]:
        raise ValueError(f"`size` of a {obj.geometry} must have {_SIZE_LEN[obj.geometry]} numbers; got {size!r}.")
    set_(obj, "size", size)
    if obj.geometry != "mesh" and (obj.mesh is not None or obj.mesh_found):
        raise ValueError(f"a {obj.geometry} has no `mesh`; got mesh={obj.mesh!r}, mesh_found={obj.mesh_found}.")
    set_(obj, "mesh_found", bool(obj.mesh_found))


def fields_equal(a, b):
    """Dataclass equality with array fields compared by value (NotImplemented for another type)."""
    if type(a) is not type(b):
        return NotImplemented
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name))
               if isinstance(getattr(a, f.name), np.ndarray) else getattr(a, f.name) == getattr(b, f.name)
               for f in dataclasses.fields(a))


@dataclass(frozen=True, eq=False)
class Visual:
    """Visual geometry of one URDF ``<visual>`` element, posed in a frame of the robot's chain.

    Parameters
    ----------
    link : str
        URDF link the ``<visual>`` belongs to.
    frame : int
        Index into ``robot.fk_all(q)[..., frame, :, :]`` the geometry moves with
        (0 = base frame, i = frame after joint motion i; ``-1`` means the last
        frame and is normalised by the robot).
    T_frame_visual : array_like, shape (4, 4)
        Pose of the geometry in that frame: the fixed joints between the chain
        frame and the link, then the ``<visual><origin>``.
    origin : array_like, shape (4, 4)
        The ``<visual><origin>`` as written in the file (T_link_visual).
    geometry : {"box", "cylinder", "sphere", "mesh"}
    size : tuple of float
        box: (x, y, z) full edge lengths; cylinder: (radius, length) along its
        z axis (URDF convention); sphere: (radius,); mesh: the scale (sx, sy, sz).
        Lengths in the robot's unit.
    mesh : str or None
        Mesh only: an absolute path when the URI was resolved, else the URI as written.
    mesh_found : bool
        True when `mesh` is an existing file (always False for primitives).
    rgba : tuple of 4 floats or None
        The material colour, if any.
    name : str or None
        The ``<visual name="...">``, if any.

    Examples
    --------
    >>> v = Visual(link="hand", frame=-1, T_frame_visual=np.eye(4), origin=np.eye(4),
    ...            geometry="box", size=(0.1, 0.2, 0.05), mesh=None, mesh_found=False, rgba=None)
    >>> v.geometry, v.size
    ('box', (0.1, 0.2, 0.05))
    >>> v.T_frame_visual.flags.writeable
    False
    """

    link: str
    frame: int
    T_frame_visual: np.ndarray
    origin: np.ndarray
    geometry: str
    size: tuple[float, ...]
    mesh: str | None
    mesh_found: bool
    rgba: tuple[float, float, float, float] | None
    name: str | None = None

    def __post_init__(self):
        validate_attached(self, "T_frame_visual", GEOMETRIES)
        if self.rgba is not None:
            rgba = tuple(float(v) for v in self.rgba)
            if len(rgba) != 4:
                raise ValueError(f"`rgba` must have 4 numbers; got {rgba!r}.")
            object.__setattr__(self, "rgba", rgba)

    def __eq__(self, other):
        return fields_equal(self, other)

    __hash__ = None  # type: ignore[assignment]


def check_visuals(visuals: Sequence[Visual], n_frames: int) -> tuple[Visual, ...]:
    """`visuals` as a tuple with ``frame`` in ``0 .. n_frames - 1`` (``-1`` -> last); TypeError/ValueError.

    Examples
    --------
    >>> v = Visual(link="tip", frame=-1, T_frame_visual=np.eye(4), origin=np.eye(4), geometry="sphere",
    ...            size=(0.1,), mesh=None, mesh_found=False, rgba=None)
    >>> [w.frame for w in check_visuals([v], n_frames=3)]
    [2]
    """
    return check_attached(visuals, n_frames, Visual, "visuals")


def check_attached(items, n_frames: int, cls, what: str) -> tuple:
    """`items` (each a `cls`) as a tuple with ``frame`` normalised into ``0 .. n_frames - 1``."""
    if isinstance(items, (str, bytes)):
        raise TypeError(f"`{what}` must be a sequence of kinchain.{cls.__name__}; got a string.")
    out = []
    for i, v in enumerate(items):
        if not isinstance(v, cls):
            raise TypeError(f"`{what}[{i}]` must be a kinchain.{cls.__name__}; got {type(v).__name__}.")
        frame = v.frame + n_frames if v.frame < 0 else v.frame
        if not 0 <= frame < n_frames:
            raise ValueError(f"`{what}[{i}]` (link {v.link!r}) has frame {v.frame}; the robot has frames "
                             f"0..{n_frames - 1}.")
        out.append(v if frame == v.frame else dataclasses.replace(v, frame=frame))
    return tuple(out)
