"""kinchain: robot kinematics that is correct, clear about its conventions, and fast.

Modules: ``so3`` (rotations), ``se3`` (homogeneous transforms), ``FrameTree``
(named frames), ``Link``/``SerialRobot`` (DH and URDF chains: FK, Jacobians,
IK), ``models`` (the lecture arm and classic industrial arms), ``traj``
(trajectories), ``plot`` (matplotlib pictures), ``io`` (robot files),
``symbolic`` (sympy forms). Every public submodule is an attribute
(``kinchain.plot.robot(...)`` works after a bare ``import kinchain``), loaded
on first access; heavy dependencies (scipy, sympy, matplotlib, numba) load
only when a function needs them.

Examples
--------
>>> import kinchain
>>> kinchain.models.lecture_arm().n
4
>>> kinchain.plot.__name__      # a public submodule, imported on first access
'kinchain.plot'
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
from typing import Any

from . import se3, so3

# The one source of the version: pyproject.toml reads it (`dynamic = ["version"]`).
__version__ = "0.2.0.dev0"

__all__ = ["so3", "se3", "FrameTree", "UnknownFrameError", "Link", "SerialRobot", "IKResult",
           "IKSolutions", "JointLimitWarning", "Visual", "Collision", "load_robot", "load_limits", "models", "ik",
           "traj", "plot", "io", "symbolic", "view", "collision", "workspace", "plan", "__version__"]

# Names re-exported from a submodule: name -> (module, attribute); resolved on first access.
# Submodules themselves need no entry: any public `kinchain.<name>` module is found by name.
_LAZY = {
    "FrameTree": ("kinchain.frames", "FrameTree"),
    "UnknownFrameError": ("kinchain.frames", "UnknownFrameError"),
    "Link": ("kinchain.robot.link", "Link"),
    "SerialRobot": ("kinchain.robot.serial", "SerialRobot"),
    "JointLimitWarning": ("kinchain.robot.serial", "JointLimitWarning"),
    "IKResult": ("kinchain.ik.numerical", "IKResult"),
    "IKSolutions": ("kinchain.ik.analytic", "IKSolutions"),
    "Visual": ("kinchain.robot.visual", "Visual"),
    "Collision": ("kinchain.robot.collision_geometry", "Collision"),
    "load_robot": ("kinchain.io", "load_robot"),
    "load_limits": ("kinchain.io", "load_limits"),
}


def _public_submodules() -> list[str]:
    """Names of the public (no leading underscore) modules and packages directly under kinchain."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
    elif not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        # find_spec only looks the name up on kinchain's path; an import error *inside* the
        # submodule (say, a missing optional extra) propagates with its own message.
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module 'kinchain' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_public_submodules()))
