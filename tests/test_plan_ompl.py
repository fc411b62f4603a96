"""The OMPL adapter: OMPL's planners on kinchain's checks (toy joint-space boxes here, scenes below)."""

from __future__ import annotations

import numpy as np
import pytest

from _plan_toy import dense_free
from test_plan_rrt import HI, LO, STEP, WALL, A, B, checker

pytest.importorskip("ompl")

from kinchain.plan import _ompl  # noqa: E402


def warm(chk):
    """Compile the toy checks before OMPL's clock runs (they are compiled on first use)."""
    chk.state_free(np.array(A, float))
    chk.segment_free(np.array(A, float), np.array(B, float), STEP)
    return chk


@pytest.mark.parametrize("motion", ["batched", "per_state"])
def test_rrt_connect_on_the_toy(motion):
    sp = _ompl.build(3, LO, HI, warm(checker()), STEP, motion)
    res = sp.solve(A, B, time_limit=10.0)
    assert res.success
    np.testing.assert_allclose(res.path[[0, -1]], [A, B], atol=0)
    assert dense_free(WALL, res.path, STEP / 4)
    assert res.length <= res.initial_length + 1e-9


def test_an_asymptotically_optimal_planner_on_the_toy():
    sp = _ompl.build(3, LO, HI, warm(checker()), STEP, "batched")
    res = sp.solve(A, B, planner="RRTstar", time_limit=1.0)
    assert res.success and dense_free(WALL, res.path, STEP / 4)


def test_bad_motion_name():
    with pytest.raises(ValueError, match="`motion` must be"):
        _ompl.ompl_space(object(), motion="fast")


def test_zone_intervals_match_a_dense_scan():
    """The endpoint zones' parameter intervals on a segment agree with point tests along it."""
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 2001)
    for _ in range(50):
        a, b = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        E = rng.uniform(-1, 1, (2, 3))
        pts = a + t[:, None] * (b - a)
        inside = (np.linalg.norm(pts[:, None] - E, axis=2) <= _ompl.ENDPOINT_ZONE).any(axis=1)
        got = np.zeros_like(inside)
        for t0, t1 in _ompl._zone_intervals(a, b, E):
            got |= (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
        assert (got == inside).all()


def test_same_seed_same_search_with_either_validator():
    """With a seed OMPL's search repeats, and the batched validator grows the same tree as the per-state one."""
    chk = warm(checker())
    paths = [_ompl.build(3, LO, HI, chk, STEP, m).solve(A, B, time_limit=10.0, simplify=False, seed=3).raw_path
             for m in ("batched", "per_state", "batched")]
    np.testing.assert_array_equal(paths[0], paths[2])
    np.testing.assert_allclose(paths[0], paths[1], rtol=0, atol=1e-12)


def test_states_read_without_indexing_match_indexing():
    """The reader copies an OMPL state's values through OMPL's serialize; they equal state[i], joint by joint."""
    sp = _ompl.build(3, LO, HI, warm(checker()), STEP, "batched")
    rd = _ompl._reader(sp.space, 3)
    (view, cap), _, _ = rd.views
    rng = np.random.default_rng(5)
    for q in rng.uniform(LO, HI, (20, 3)):
        s = sp.state(q)
        rd.read(cap, s)
        np.testing.assert_array_equal(view, q)
        np.testing.assert_array_equal(view, [s[i] for i in range(3)])


class _NoSerialize:
    """A state space whose serialize refuses the capsule (other bindings): the reader must index instead."""

    def serialize(self, cap, s):
        raise TypeError("incompatible function arguments")

    def allocState(self):
        return [0.0, 0.0, 0.0]


def test_reader_falls_back_to_indexing():
    rd = _ompl._reader(_NoSerialize(), 3)
    (view, cap), _, _ = rd.views
    rd.read(cap, [0.25, -0.5, 0.75])
    np.testing.assert_array_equal(view, [0.25, -0.5, 0.75])


@pytest.mark.parametrize("motion", ["batched", "per_state"])
def test_checks_from_another_thread_agree_with_the_checker(motion):
    """The buffers belong to the thread that built the space; a planner thread of OMPL gets its own arrays."""
    import threading

    chk = warm(checker())
    sp = _ompl.build(3, LO, HI, chk, STEP, motion)
    rng = np.random.default_rng(7)
    Q = rng.uniform(LO, HI, (40, 3))
    want_s = [chk.state_free(q) for q in Q]
    want_m = [chk.state_free(Q[i + 1]) and chk.segment_free(Q[i], Q[i + 1], STEP) for i in range(len(Q) - 1)]
    assert any(want_s) and not all(want_s) and any(want_m) and not all(want_m)

    def ask(out):
        S = [sp.state(q) for q in Q]
        mv = sp.si.getMotionValidator()
        out.append(([sp.si.isValid(s) for s in S],
                    [want_s[i] and mv.checkMotion(S[i], S[i + 1]) for i in range(len(Q) - 1)]))

    here: list = []
    ask(here)
    there: list = []
    t = threading.Thread(target=ask, args=(there,))
    t.start()
    t.join()
    for got_s, got_m in (here[0], there[0]):
        assert got_s == want_s
        assert got_m == want_m


def test_compiled_zone_intervals_equal_the_numpy_ones():
    """`_zone_cut` (plain and compiled) gives `_zone_intervals`' merged intervals (which a dense scan checks)."""
    rng = np.random.default_rng(11)
    fns = [_ompl._zone_cut] + ([_ompl._compiled_zone_cut()] if _ompl._compiled_zone_cut() else [])
    counts = set()
    for _ in range(3000):
        n, k = int(rng.integers(1, 8)), int(rng.integers(1, 4))
        a = rng.uniform(-1, 1, n)
        b = a + rng.uniform(-1, 1, n) * rng.choice([0.0, 1e-9, 0.3, 1.0, 3.0])
        E = rng.uniform(-1.2, 1.2, (k, n))
        want = np.array(_ompl._zone_intervals(a, b, E)).reshape(-1, 2)
        counts.add(len(want))
        for f in fns:
            out = np.full((k, 2), np.nan)
            m = f(a, b, E, _ompl.ENDPOINT_ZONE ** 2, out)
            np.testing.assert_allclose(out[:m], want, rtol=0, atol=1e-12)
    assert {0, 1, 2} <= counts  # no zone, one, two merged or apart all occur
