"""Inverse kinematics: closed forms first, then a numerical solver, each checked by a fresh FK.

The lecture's order is model, forward, inverse: `kinchain.robot` holds the model
with its FK and Jacobian, this package solves the inverse problem on top of them.
`SerialRobot`'s ``ik``, ``ik_all`` and ``ik_path`` delegate here; the modules:

- `numerical`: ``ik`` (the entry point behind ``robot.ik``: closed form first, then
  damped least squares with hard limits and restarts), ``ik_path``, `IKResult`;
  ``_lm_kernels`` are its Numba kernels;
- `analytic`: family detection from the chain, subproblem plans, ``ik_all``
  (`IKSolutions`), the 7-joint sweep and the nearest-solution pick behind
  ``robot.ik``; ``_subproblems`` (NumPy) and ``_analytic_kernels`` (Numba) solve
  the subproblems.

Examples
--------
>>> from kinchain import ik, models
>>> puma = models.puma560()
>>> res = ik.ik(puma, puma.fk(puma.configs["ready"]))
>>> bool(res.success)
True
"""

from __future__ import annotations

from ._nearest import nearest
from .analytic import IKSolutions, default_free_joint, family, ik_all, supported
from .numerical import IKResult, ik, ik_path

__all__ = ["IKResult", "IKSolutions", "default_free_joint", "family", "ik", "ik_all", "ik_path", "nearest",
           "supported"]
