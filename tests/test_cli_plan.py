"""`kinchain plan`: a scene from a MoveIt PlanningScene YAML, joint or pose goal, trajectory files, errors."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

pytest.importorskip("numba")
pytest.importorskip("coal")
pytest.importorskip("yaml")

from kinchain import collision, load_robot, se3, so3  # noqa: E402
from kinchain.cli import main  # noqa: E402

UR5 = str(pathlib.Path(__file__).parent / "data" / "plan" / "ur5_primitives.urdf")
A = ["-0.8", "-1.2", "1.2", "-1.5", "-1.5", "0.0"]
B = ["0.8", "-1.2", "1.2", "-1.5", "-1.5", "0.0"]
SCENE = """world:
  collision_objects:
    - id: post
      primitives: [{type: box, dimensions: [0.1, 0.1, 0.8]}]
      primitive_poses: [{position: {x: 0.45, y: 0.0, z: 0.4}}]
    - id: table
      primitives: [{type: box, dimensions: [1.6, 1.6, 0.1]}]
      primitive_poses: [{position: {x: 0.0, y: 0.0, z: -0.1}}]
"""


@pytest.fixture()
def scene_file(tmp_path):
    p = tmp_path / "scene.yaml"
    p.write_text(SCENE)
    return p


def _scene(path):
    return collision.Scene.from_moveit(load_robot(UR5), str(path))


def test_plan_writes_a_free_timed_trajectory(scene_file, tmp_path, capsys):
    out = tmp_path / "traj.csv"
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", *A, "--to", *B, "--amax", "5", "-o", str(out),
                 "--time-limit", "30"]) == 0
    text = capsys.readouterr().out
    assert "solved" in text and "waypoints" in text
    rows = [ln for ln in pathlib.Path(out).read_text().splitlines() if not ln.startswith("#")]
    data = np.loadtxt(rows[1:], delimiter=",")
    q = data[:, 1:7]
    np.testing.assert_allclose(q[0], np.array(A, float), atol=1e-9)
    np.testing.assert_allclose(q[-1], np.array(B, float), atol=1e-9)
    scene = _scene(scene_file)
    assert not np.asarray(scene.in_collision(q, exact=True)).any()  # every sample of the timed motion
    assert bool(np.all(scene.check_motion(q[:-1], q[1:])))


def test_plan_json_and_degrees(scene_file, capsys):
    deg = [str(np.rad2deg(float(x))) for x in A]
    goal = [str(np.rad2deg(float(x))) for x in B]
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", *deg, "--to", *goal, "--deg", "--json",
                 "--amax", "300", "--time-limit", "30"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["success"] and doc["degrees"] is True
    np.testing.assert_allclose(doc["path"][0], np.array(deg, float), atol=1e-9)
    np.testing.assert_allclose(doc["path"][-1], np.array(goal, float), atol=1e-9)


def test_plan_to_a_pose(scene_file, capsys):
    robot = load_robot(UR5)
    T = robot.fk(np.array(B, float))
    rpy = so3.to_rpy(T[:3, :3])
    args = [str(v) for v in [*T[:3, 3], *rpy]]
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", *A, "--to-pose", *args, "--json", "--amax", "5",
                 "--time-limit", "30"]) == 0
    doc = json.loads(capsys.readouterr().out)
    p_err, r_err = se3.distance(robot.fk(doc["path"][-1]), T)
    assert doc["success"] and p_err <= 1e-9 and r_err <= 1e-9


def test_goal_in_collision_is_one_line_and_nonzero(scene_file, capsys):
    robot = load_robot(UR5)
    p = robot.fk(np.array(B, float))[:3, 3]
    trap = SCENE + f"""    - id: trap
      primitives: [{{type: box, dimensions: [0.2, 0.2, 0.2]}}]
      primitive_poses: [{{position: {{x: {p[0]}, y: {p[1]}, z: {p[2]}}}}}]
"""
    scene_file.write_text(trap)
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", *A, "--to", *B]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "goal in collision" in err[0]


def test_bad_arguments(scene_file, capsys):
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", *A]) != 0
    assert "exactly one of" in capsys.readouterr().err
    assert main(["plan", UR5, "--scene", str(scene_file), "--from", "1", "2", "--to", *B]) != 0
    assert "6 joint values" in capsys.readouterr().err
