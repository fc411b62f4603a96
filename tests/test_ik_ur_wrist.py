"""The UR family near its wrist singularity (q5 -> 0): q6 stays determined until rounding level.

q6 is subproblem 1 on two vectors within |sin q5| of axis 6; it used to be declared free below
|sin q5| ~ 3e-5 (and set for the elbow's mid reach), losing the generating configuration (1
pose in 2,000 of bench/ik_analytic.py). References: the generating q itself (it must be among
the solutions, revolute joints modulo 2 pi) and FK of every reported solution.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import models
from kinchain.ik import analytic

pytestmark = pytest.mark.filterwarnings("ignore:`q` is outside the joint limits")


@pytest.mark.parametrize("eps", [3e-5, 1e-5, 1e-6, 1e-7])
def test_ur5_near_singular_wrist_keeps_the_generating_q(eps):
    ur5 = models.ur5()
    rng = np.random.default_rng(4)
    q = ur5.random_q(100, rng=rng)
    q[:, 4] = eps * rng.choice([-1.0, 1.0], len(q))
    T = ur5.fk(q)
    for backend in ("numpy", "numba"):
        sol = analytic.ik_all(ur5.chain, T, qlim=ur5.qlim, backend=backend)
        d = np.abs(np.angle(np.exp(1j * (sol.q - q[:, None, :]))))
        assert np.all(np.any(np.all(d < 1e-6, axis=-1), axis=-1))     # was about half of them
        Tq = ur5.fk(sol.q[sol.valid])
        np.testing.assert_allclose(Tq, np.broadcast_to(T[:, None], sol.q.shape[:2] + (4, 4))[sol.valid], atol=1e-9)


def test_ur5_exactly_singular_wrist_still_solves():
    ur5 = models.ur5()
    q = ur5.random_q(50, rng=np.random.default_rng(6))
    q[:, 4] = 0.0
    T = ur5.fk(q)
    for backend in ("numpy", "numba"):
        sol = analytic.ik_all(ur5.chain, T, qlim=ur5.qlim, backend=backend)
        assert np.all((sol.valid & sol.singular).any(axis=-1))         # the q5 = 0 branch, flagged
        Tq = ur5.fk(sol.q[sol.valid])
        np.testing.assert_allclose(Tq, np.broadcast_to(T[:, None], sol.q.shape[:2] + (4, 4))[sol.valid], atol=1e-9)
