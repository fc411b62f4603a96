"""`kinchain.symbolic`: the public home of the symbolic forms.

A thin re-export of `kinchain.robot.symbolic`, so that ``from kinchain.symbolic
import euler_matrix`` works under the short public name. sympy still loads only inside
the functions.

Examples
--------
>>> from kinchain.symbolic import euler_matrix
>>> euler_matrix("ZX'Z''")[2, :]
Matrix([[sin(phi)*sin(theta), sin(theta)*cos(phi), cos(theta)]])
"""

from __future__ import annotations

from .robot.symbolic import dh_matrix, euler_matrix, exact, fk_symbolic, joint_symbols

__all__ = ["dh_matrix", "euler_matrix", "fk_symbolic", "joint_symbols", "exact"]
