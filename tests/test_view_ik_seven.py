"""The page's IK solution list on a 7-joint arm (issue 17.3): ik_all's free-joint rule, duplicates merged.

Before, the Panda's list held no joint and showed points along the self-motion (29 near-duplicates of
8 branches); now the free joint (q7, as `robot.ik_all`) keeps the page's current value and each listed
solution is one of ``robot.ik_all(T, free=that value)``'s in-limit branches, checked by FK.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("playwright.sync_api", reason="needs playwright: pip install -e '.[test]'")
from test_view_browser import opened  # noqa: E402,F401  (its page fixture; the browser is conftest's)

from kinchain import models, se3, so3  # noqa: E402


def test_panda_page_lists_ik_all_branches_with_q7_held(opened):  # noqa: F811
    panda = models.panda()
    rng = np.random.default_rng(4)
    for q_goal in panda.random_q(50, rng=rng):                  # a target with several in-limit branches
        T_goal = panda.fk(q_goal)
        closed = panda.ik_all(T_goal, free=q_goal[6])
        if closed.within_limits.sum() >= 2:
            break
    ref = closed.q[closed.within_limits]
    p = opened(panda, q_goal)
    sols = p.js("T => window.kinchain.solveAll(T)", T_goal.reshape(-1).tolist())
    assert p.js("window.kinchain.held") == {"joint": 6, "value": pytest.approx(q_goal[6])}
    assert 1 <= len(sols) <= len(ref)
    Q = np.array([s["q"] for s in sols])
    np.testing.assert_allclose(Q[:, 6], q_goal[6], atol=1e-12)            # q7 held, as ik_all(T, free=...)
    for q in Q:
        err_p, err_r = se3.distance(panda.fk(q), T_goal)
        assert err_p <= 1e-9 * panda.chain.length_scale and err_r <= 1e-9 and bool(panda.within_limits(q))
        gap = np.abs(np.angle(np.exp(1j * (ref - q)))).max(axis=-1)
        assert gap.min() < 1e-6, "a page solution that is not one of ik_all's branches"
    pairs = np.abs(np.angle(np.exp(1j * (Q[:, None] - Q[None])))).max(axis=-1) + np.eye(len(Q))
    assert pairs.min() > 1e-3                                                # distinct: duplicates merged
    rpy = so3.to_rpy(T_goal[:3, :3], degrees=True)
    p.js("([xyz, rpy]) => window.kinchain.goTo(xyz, rpy)", [T_goal[:3, 3].tolist(), rpy.tolist()])
    count = p.page.locator("#kc-ik-count").text_content()
    assert f"q7 = {np.rad2deg(q_goal[6]):.1f}\u00b0 held" in count                 # the panel says what it holds
