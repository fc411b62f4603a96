"""kinchain: robot kinematics that is correct, clear about its conventions, and fast.

Modules: ``so3`` (rotations), ``se3`` (homogeneous transforms), ``FrameTree``
(named frames), ``Link``/``SerialRobot`` (DH and URDF chains: FK, Jacobians,
IK), ``models`` (the lecture arm and classic industrial arms), ``traj``
(trajectories), ``plot`` (matplotlib pictures). Heavy dependencies (scipy,
sympy, matplotlib, numba) load only when a function needs them.
"""

from __future__ import annotations

import importlib

from . import se3, so3

__version__ = "0.1.0"

__all__ = ["so3", "se3", "FrameTree", "UnknownFrameError", "Link", "SerialRobot", "IKResult",
           "IKSolutions", "JointLimitWarning", "Visual", "load_robot", "models", "traj", "symbolic", "__version__"]

# name -> (module, attribute or None for the module itself); resolved on first access
_LAZY = {
    "FrameTree": ("kinchain.frames", "FrameTree"),
    "UnknownFrameError": ("kinchain.frames", "UnknownFrameError"),
    "Link": ("kinchain.robot.link", "Link"),
    "SerialRobot": ("kinchain.robot.serial", "SerialRobot"),
    "JointLimitWarning": ("kinchain.robot.serial", "JointLimitWarning"),
    "IKResult": ("kinchain.robot.ik", "IKResult"),
    "IKSolutions": ("kinchain.robot.analytic", "IKSolutions"),
    "Visual": ("kinchain.robot.visual", "Visual"),
    "load_robot": ("kinchain.io", "load_robot"),
    "models": ("kinchain.models", None),
    "traj": ("kinchain.traj", None),
    "symbolic": ("kinchain.symbolic", None),
}


def __getattr__(name: str):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'kinchain' has no attribute {name!r}") from None
    mod = importlib.import_module(module)
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
