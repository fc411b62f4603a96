"""Scenes in the workspace maps: keep only collision-free IK solutions; a scene seen from a moved base.

A scene is duck-typed (``kinchain.collision.Scene`` or anything with the same
methods): ``scene.robot`` and the batched ``scene.in_collision(q)`` (the
conservative sphere tier: a solution it calls free touches nothing under the
exact geometry), and for base placement ``scene.at_base(T)``. Nothing here
imports `kinchain.collision`.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from ._maps import chain_hash


def check_scene(scene, robot) -> str | None:
    """None for no scene; else a short fingerprint of its obstacles (part of a map's parameters)."""
    if scene is None:
        return None
    if not (hasattr(scene, "in_collision") and hasattr(scene, "robot")):
        raise TypeError(f"`scene` must be a kinchain.collision.Scene (with .robot and .in_collision); "
                        f"got {type(scene).__name__}.")
    if chain_hash(scene.robot) != chain_hash(robot):
        raise ValueError(f"`scene` is built for robot {scene.robot.name!r}, whose chain differs from "
                         f"{robot.name!r}'s; build the scene on the same robot.")
    described = scene.to_dict() if hasattr(scene, "to_dict") else {"repr": repr(scene)}
    described = {k: described[k] for k in ("obstacles", "padding", "pairs") if k in described} or described
    return hashlib.sha256(json.dumps(described, sort_keys=True, default=str).encode()).hexdigest()[:16]


def keep_free(ok: np.ndarray, q: np.ndarray, scene) -> np.ndarray:
    """`ok` (...) with the solutions q (..., n) that collide in `scene` switched off (NaN rows never checked)."""
    if scene is None or not ok.any():
        return ok
    out = ok.copy()
    out[out] = ~np.asarray(scene.in_collision(q[out]), dtype=bool)
    return out


def at_base(scene, T_world_base: np.ndarray):
    """The scene with its robot standing at `T_world_base` (the obstacles stay): ``scene.at_base(T)``."""
    hook = getattr(scene, "at_base", None)
    if not callable(hook):
        raise TypeError(f"`scene` must offer at_base(T) (a kinchain.collision.Scene) for base placement; "
                        f"got {type(scene).__name__}.")
    return hook(T_world_base)
