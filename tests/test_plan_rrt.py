"""The planner's machinery (RRT-Connect, shortcutting, time limit, determinism) on a joint-space toy.

Obstacles are boxes in q-space (tests/_plan_toy.py). The kernels see boxes inflated by the
check resolution (like the conservative sphere model); paths are re-checked with NumPy
against the true boxes at four times finer resolution, so a corner cut between two checked
states would fail the test.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from _plan_toy import box_free, box_motion_free, dense_free

from kinchain.plan import _search

STEP = 0.02
LO, HI = np.array([-1.0, -1.0, -1.0]), np.array([1.5, 1.0, 1.0])
# a wall at x in [0.4, 0.6] with a window at y, z in [0.5, 0.8] x [-0.2, 0.2]
WALL = (np.array([[0.4, -1.0, -1.0], [0.4, 0.8, -1.0], [0.4, 0.5, -1.0], [0.4, 0.5, 0.2]]),
        np.array([[0.6, 0.5, 1.0], [0.6, 1.0, 1.0], [0.6, 0.8, -0.2], [0.6, 0.8, 1.0]]))


def inflated(model, by):
    return model[0] - by, model[1] + by


def checker(model=WALL):
    return _search.Checker(inflated(model, STEP), box_free, box_motion_free)


def plan(start, goals, seed=0, time_limit=30.0, chk=None):
    chk = chk or checker()
    return _search.search(chk, np.asarray(start, float), np.atleast_2d(np.asarray(goals, float)), LO, HI,
                          reach=0.3, step=STEP, time_limit=time_limit, seed=seed, t0=time.perf_counter())


A, B = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]


@pytest.mark.parametrize("seed", range(6))
def test_paths_start_and_end_where_asked_and_are_free(seed):
    path, iterations, nodes = plan(A, B, seed=seed)
    assert path is not None and iterations > 0
    np.testing.assert_array_equal(path[0], A)
    np.testing.assert_array_equal(path[-1], B)
    assert dense_free(WALL, path, STEP / 4)
    assert not dense_free(WALL, path[[0, -1]], STEP / 4)  # the direct line is blocked: a detour was needed
    short = _search.simplify(checker(), path, step=STEP, seed=seed)
    np.testing.assert_array_equal(short[[0, -1]], path[[0, -1]])
    assert dense_free(WALL, short, STEP / 4)
    assert _search.length(short) <= _search.length(path) + 1e-12
    assert len(short) <= len(path)


def test_simplified_length_near_the_window_detour():
    # shortest way through the window: via its nearest corner region, compare with a dense polygon bound
    lens = []
    for seed in range(4):
        path, _, _ = plan(A, B, seed=seed)
        lens.append(_search.length(_search.simplify(checker(), path, step=STEP, seed=seed)))
    # lower bound: the straight segments to the inflated window's nearest point and on
    w = np.array([0.5, 0.5 - STEP, -0.0])
    bound = np.linalg.norm(w - A) + np.linalg.norm(np.array(B) - w)
    assert min(lens) >= bound - 1e-9
    assert min(lens) <= 1.3 * bound


def test_same_seed_same_path_other_seed_other_path():
    p1, _, _ = plan(A, B, seed=3)
    p2, _, _ = plan(A, B, seed=3)
    p3, _, _ = plan(A, B, seed=4)
    np.testing.assert_array_equal(p1, p2)
    assert p1.shape != p3.shape or not np.array_equal(p1, p3)
    s1 = _search.simplify(checker(), p1, step=STEP, seed=3)
    s2 = _search.simplify(checker(), p2, step=STEP, seed=3)
    np.testing.assert_array_equal(s1, s2)


def test_goal_set_reaches_one_of_them():
    goals = np.array([[1.2, 0.0, 0.5], [1.0, -0.5, 0.0]])
    path, _, _ = plan(A, goals)
    assert any(np.array_equal(path[-1], g) for g in goals)
    assert dense_free(WALL, path, STEP / 4)


def test_direct_segment_when_free():
    path, iterations, _ = plan([0.0, 0.0, 0.0], [0.2, 0.3, 0.0])
    assert iterations == 0 and path.shape == (2, 3)


def test_enclosed_goal_runs_out_of_time_cleanly():
    # a closed shell of boxes around the goal: no path exists
    c, r, t = np.array([1.0, 0.0, 0.0]), 0.3, 0.05
    lo = [c - r, c - r, c - r, c + [r - t, -r, -r], c + [-r, r - t, -r], c + [-r, -r, r - t]]
    hi = [c + [-r + t, r, r], c + [r, -r + t, r], c + [r, r, -r + t], c + r, c + r, c + r]
    shell = (np.array(lo), np.array(hi))
    path, iterations, nodes = plan(A, c, chk=checker(shell), time_limit=0.3)
    assert path is None and nodes > 2
    assert iterations > 64  # more than the first chunk ran: the clock, checked between chunks, stopped it


def test_tree_buffers_grow():
    # tiny reach in a big box: thousands of nodes before the trees meet
    chk = checker()
    path, _, nodes = _search.search(chk, np.array(A), np.array([B]), LO, HI, reach=0.02, step=STEP,
                                    time_limit=60.0, seed=1, t0=time.perf_counter())
    assert path is not None and dense_free(WALL, path, STEP / 4)
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.02 + 1e-12


def test_nearest_node_scan_matches_numpy():
    """The kernel's transposed nearest-node scan picks NumPy's argmin of the squared distances."""
    numba = pytest.importorskip("numba")
    from kinchain.plan import _kernels

    scan = numba.njit(getattr(_kernels.nearest_soa, "py_func", _kernels.nearest_soa))  # the loader's copy
    rng = np.random.default_rng(5)
    X = rng.uniform(-3, 3, (7, 300))
    D = np.empty(300)
    for count in (1, 2, 17, 300):
        for q in rng.uniform(-3, 3, (20, 7)):
            want = int(np.argmin(((X[:, :count].T - q) ** 2).sum(axis=1)))
            assert scan(X, count, q, D) == want


def test_repair_replaces_an_edge_blocked_between_coarse_states():
    """A path whose middle edge crosses a thin slab (missed at a coarse spacing) gets a free detour there."""
    slab = (np.array([[0.49, -0.3, -0.3]]), np.array([[0.51, 0.3, 0.3]]))  # thinner than the coarse spacing
    chk = checker(slab)
    path = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.7, 0.0, 0.0], [1.0, 0.0, 0.0]])
    assert _search.Checker(inflated(slab, STEP), box_free, box_motion_free).first_blocked(path, STEP) == 1
    fixed, iterations, _ = _search._repair(chk, path, LO, HI, reach=0.3, step=STEP, time_limit=30.0, seed=0,
                                           t0=time.perf_counter())
    assert fixed is not None and iterations > 0
    np.testing.assert_array_equal(fixed[:2], path[:2])    # the free edges stay
    np.testing.assert_array_equal(fixed[-2:], path[-2:])
    assert dense_free(slab, fixed, STEP / 4) and not dense_free(slab, path, STEP / 4)
