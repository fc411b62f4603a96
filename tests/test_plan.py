"""plan.motion and plan.ik on MotionBenchMaker scenes and on the UR5 among primitives.

Every path is audited with the exact geometry (coal, the scene's exact tier; independent of the
sphere model the planner searched on) at four times the planner's resolution: a single colliding
state fails. Problems: the first two of each shared scenario (never tuned to them).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

pytest.importorskip("numba")
pytest.importorskip("coal")

from kinchain import collision, load_robot, plan, se3  # noqa: E402

DATA = pathlib.Path(__file__).parent / "data" / "mbm" / "panda"
SCENARIOS = ("bookshelf_small", "box", "table_pick")


def mbm_problem(scenario, i):
    return json.loads((DATA / f"{scenario}.json").read_text())["problems"][i]


@pytest.fixture(scope="module")
def panda():
    return load_robot(str(DATA / "panda.urdf"), package_dirs=[str(DATA)], tip="panda_hand")


def mbm_scene(robot, prob):
    # the default sphere model (fitted to cover every mesh triangle: conservative, so the exact tier's sphere
    # broad phase misses nothing); it flags the start or goal of most MBM problems (the arm folded close to
    # itself or to a shelf), which the planner then leaves or enters by an exactly checked bridge segment.
    # (MBM's own 59-sphere model is not conservative: bench/plan.py shows its paths failing the exact audit.)
    return collision.Scene.from_mbm(robot, prob, srdf=str(DATA / "panda.srdf"))


def exact_colliding_states(scene, path, step):
    """Colliding states (exact geometry) along the polygon, states at most `step` apart."""
    states = []
    for a, b in zip(path[:-1], path[1:]):
        k = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        states.append(a + np.linspace(0.0, 1.0, k)[:, None] * (b - a))
    return int(np.count_nonzero(scene.in_collision(np.concatenate(states), exact=True)))


def assert_good_path(scene, res, start, goal):
    assert res.success, res.message
    np.testing.assert_array_equal(res.path[0], start)
    np.testing.assert_array_equal(res.path[-1], goal)
    assert exact_colliding_states(scene, res.path, res.resolution / 4) == 0
    assert bool(scene.robot.within_limits(res.path).all())
    assert res.length <= res.initial_length + 1e-9


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("i", [0, 1])
def test_mbm_paths_are_exactly_free(panda, scenario, i):
    prob = mbm_problem(scenario, i)
    scene = mbm_scene(panda, prob)
    res = plan.motion(scene, prob["start"], prob["goal"], time_limit=60.0, seed=i)
    assert_good_path(scene, res, np.array(prob["start"]), np.array(prob["goal"]))
    assert exact_colliding_states(scene, res.raw_path, res.resolution / 4) == 0


def test_exact_bridge_tree_leaves_a_goal_the_spheres_flag(panda):
    """The exact-geometry bridge tree (the fallback where no straight bridge leaves a start/goal that only
    the spheres flag) ends sphere-free and every state along it is exactly free at the audit's resolution.
    table_pick #59's goal is one the fitted spheres flag and the exact geometry calls free (6 of the 600
    MBM starts/goals are; with this fit each of them also has a straight bridge, so the tree is grown
    directly here); its tree needs more than one extension."""
    from kinchain.plan import _motion

    prob = next(p for p in json.loads((DATA / "table_pick.json").read_text())["problems"] if p["index"] == 59)
    scene = mbm_scene(panda, prob)
    goal, start = np.array(prob["goal"]), np.array(prob["start"])
    assert bool(scene.in_collision(goal)) and not bool(scene.in_collision(goal, exact=True)), \
        "the premise (a goal only the spheres flag) no longer holds for this fit: pick another MBM goal"
    lo, hi = _motion.sample_box(panda)
    step = _motion.DEFAULT_RESOLUTION
    bridge = _motion._exact_tree(scene, goal, start, lo, hi, step / _motion.EXACT_FACTOR, np.random.default_rng(0),
                                 deadline=float("inf"))
    assert bridge is not None and len(bridge) >= 2
    np.testing.assert_array_equal(bridge[0], goal)
    assert not bool(scene.in_collision(bridge[-1]))
    assert all(bool(scene.in_collision(b)) for b in bridge[:-1])   # it stops at the first sphere-free node
    assert exact_colliding_states(scene, bridge, step / 4) == 0


def test_same_seed_same_path(panda):
    prob = mbm_problem("bookshelf_small", 2)
    scene = mbm_scene(panda, prob)
    a = plan.motion(scene, prob["start"], prob["goal"], time_limit=60.0, seed=7)
    b = plan.motion(scene, prob["start"], prob["goal"], time_limit=60.0, seed=7)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.raw_path, b.raw_path)
    assert a.iterations == b.iterations


def test_goal_inside_an_obstacle_fails_cleanly(panda):
    prob = mbm_problem("box", 0)
    scene = mbm_scene(panda, prob)
    p = panda.fk(prob["goal"])[:3, 3]
    scene.add_box("trap", p, [0.1, 0.1, 0.1])
    res = plan.motion(scene, prob["start"], prob["goal"])
    assert not res.success and res.message.startswith("goal in collision")
    assert res.path.shape == (0, 7)
    res = plan.motion(scene, prob["goal"], prob["start"])
    assert not res.success and res.message.startswith("start in collision")


def test_no_path_in_time_is_a_message(panda):
    prob = mbm_problem("bookshelf_small", 0)
    scene = mbm_scene(panda, prob)
    res = plan.motion(scene, prob["start"], prob["goal"], time_limit=1e-6)
    assert not res.success and "time limit" in res.message


def test_pose_goal_reaches_the_pose(panda):
    prob = mbm_problem("table_pick", 0)
    scene = mbm_scene(panda, prob)
    T = panda.fk(prob["goal"])
    res = plan.motion(scene, prob["start"], T, time_limit=60.0)
    assert res.success, res.message
    p_err, r_err = se3.distance(panda.fk(res.path[-1]), T)
    assert p_err <= 1e-9 and r_err <= 1e-9
    assert exact_colliding_states(scene, res.path, res.resolution / 4) == 0


def test_goal_set_ends_on_one_of_them(panda):
    prob = mbm_problem("box", 1)
    scene = mbm_scene(panda, prob)
    goals = np.stack([prob["goal"], prob["start"]])[:1]
    goals = np.vstack([np.full(7, 10.0), goals])  # the first is outside the limits: skipped
    res = plan.motion(scene, prob["start"], goals, time_limit=60.0)
    assert res.success and res.goal_index == 1
    np.testing.assert_array_equal(res.path[-1], goals[1])


UR5 = pathlib.Path(__file__).parent / "data" / "plan" / "ur5_primitives.urdf"


@pytest.fixture(scope="module")
def ur5_scene():
    ur5 = load_robot(str(UR5))
    scene = collision.Scene(ur5)
    scene.add_box("table", [0.0, 0.0, -0.1], [1.6, 1.6, 0.1])
    scene.add_box("post", [0.45, 0.0, 0.4], [0.1, 0.1, 0.8])
    scene.add_sphere("ball", [0.0, 0.5, 0.5], 0.1)
    return scene


def test_ur5_among_primitives(ur5_scene):
    a = np.array([-0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    b = np.array([0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    assert not bool(ur5_scene.check_motion(a, b))  # the post is in the way
    res = plan.motion(ur5_scene, a, b, time_limit=60.0, seed=1)
    assert_good_path(ur5_scene, res, a, b)


def test_plan_ik_answers_are_free_in_limits_and_on_target(ur5_scene):
    robot = ur5_scene.robot
    q = robot.random_q(300, rng=0)
    q = q[~np.asarray(ur5_scene.in_collision(q, exact=True))]
    T = robot.fk(q)
    res = plan.ik(ur5_scene, T)
    ok = np.asarray(res.success)
    assert ok.mean() >= 0.99  # each target has a free solution (the sampled q): nearly all found
    assert not np.asarray(ur5_scene.in_collision(res.q[ok], exact=True)).any()
    assert bool(robot.within_limits(res.q).all())
    p_err, r_err = se3.distance(robot.fk(res.q[ok]), T[ok])
    assert p_err.max() <= 1e-9 and r_err.max() <= 1e-9


def test_plan_ik_on_the_panda_sweeps_the_free_joint(panda):
    prob = mbm_problem("bookshelf_small", 3)
    scene = mbm_scene(panda, prob)
    T = panda.fk(np.array([prob["goal"], prob["start"]]))
    res = plan.ik(scene, T)
    assert bool(np.asarray(res.success).all())
    assert not np.asarray(scene.in_collision(res.q, exact=True)).any()
    p_err, r_err = se3.distance(panda.fk(res.q), T)
    assert p_err.max() <= 1e-9 and r_err.max() <= 1e-9


def test_ik_all_collision_free_agrees_with_exact_checks(ur5_scene):
    robot = ur5_scene.robot
    T = robot.fk(robot.random_q(5, rng=1))
    sols = plan.ik_all(ur5_scene, T)
    assert sols.collision_free.shape == sols.valid.shape
    for i in range(5):
        for k in range(sols.q.shape[1]):
            want = bool(sols.valid[i, k]) and not bool(ur5_scene.in_collision(sols.q[i, k], exact=True))
            assert bool(sols.collision_free[i, k]) == want
    assert sols.collision_free.any() and not sols.collision_free.all()


def test_ompl_adapter_plans_the_same_problems(panda):
    pytest.importorskip("ompl")
    for scenario in SCENARIOS:
        prob = mbm_problem(scenario, 0)
        scene = mbm_scene(panda, prob)
        res = plan.ompl_space(scene).solve(prob["start"], prob["goal"], time_limit=20.0)
        assert_good_path(scene, res, np.array(prob["start"]), np.array(prob["goal"]))


def test_errors(ur5_scene):
    with pytest.raises(ValueError, match="`start` must be"):
        plan.motion(ur5_scene, [0.0, 1.0], np.zeros(6))
    with pytest.raises(ValueError, match="`goal` must be"):
        plan.motion(ur5_scene, np.zeros(6), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="`resolution` must be positive"):
        plan.motion(ur5_scene, np.zeros(6), np.zeros(6), resolution=0.0)
    with pytest.raises(TypeError, match="`scene` must be"):
        plan.motion(ur5_scene.robot, np.zeros(6), np.zeros(6))
    res = plan.motion(ur5_scene, np.full(6, 9.0), np.zeros(6))
    assert not res.success and "limits" in res.message


def test_follow_and_ik_path_report_the_first_colliding_pose(ur5_scene):
    from kinchain import traj

    robot = ur5_scene.robot
    a = np.array([-0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    b = np.array([0.8, -1.2, 1.2, -1.5, -1.5, 0.0])
    path = traj.cartesian(robot.fk(a), robot.fk(b), 40)   # the tool's straight line crosses the post
    res = traj.follow(robot, path, a, scene=ur5_scene)
    want = np.asarray(ur5_scene.in_collision(res.traj.q, exact=True))
    assert want.any() and not res.ok
    np.testing.assert_array_equal(res.collides, want & res.success)
    assert res.first_collision == int(np.flatnonzero(want)[0])
    assert any(line.startswith("in collision") for line in res.problems())
    ik = robot.ik_path(path.T, a, scene=ur5_scene)
    np.testing.assert_array_equal(np.asarray(ik.code) == 6, want & np.asarray(ik.success))
    assert traj.follow(robot, path, a).collides is None      # no scene, no check
