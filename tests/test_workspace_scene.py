"""Workspace maps that see a scene: capability counts only collision-free solutions; base placement
rejects placements whose solutions collide (checked with an independently built scene, exact tier)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kinchain import Collision, SerialRobot, models, se3, workspace
from kinchain.workspace import _chunks

collision = pytest.importorskip("kinchain.collision")
pytest.importorskip("coal")


def _puma_with_spheres(base=np.eye(4)):
    """The Puma 560 with spheres of 0.08 m on its base, elbow and wrist centre (frames 1, 3, 6)."""
    puma = models.puma560()
    ch = puma.chain
    frames = (1, 3, 6)
    cols = [Collision(link=f"l{f}", frame=f, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="sphere",
                      size=(0.08,), mesh=None, mesh_found=False, parent=f"l{frames[i - 1]}" if i else None)
            for i, f in enumerate(frames)]
    return SerialRobot.from_chain(replace(ch, base=base @ ch.base), qlim=puma.qlim, joint_names=puma.joint_names,
                                  name="puma560", collisions=cols)


@pytest.fixture(scope="module")
def robot():
    return _puma_with_spheres()


WALL = ([0.45, 0.0, 0.0], (0.1, 2.0, 2.0))       # a wall in front of the arm, in the base frame


def _scene(robot, box=WALL):
    s = collision.Scene(robot, tables=False)
    s.add_box("wall", *box)
    return s


def test_capability_with_a_scene_counts_only_collision_free_solutions(robot):
    scene = _scene(robot)
    kw = {"voxel": 0.3, "directions": 6, "rolls": 2, "envelope": 20_000, "chunk": 1200}
    free, plain = workspace.capability(robot, scene=scene, **kw), workspace.capability(robot, **kw)  # threads
    assert free.params["scene"] and "scene" not in plain.params
    assert np.all(free.solved <= plain.solved) and 0 < free.ik_solved < plain.ik_solved
    # the same count by hand: poses of every tried voxel, ik_all, a solution counts if the sphere tier calls
    # it free; and every counted pose has a solution that the exact geometry (coal) calls free
    flat = np.flatnonzero(free.tried)
    R = _chunks.frames_along(free.directions, free.rolls)
    T = np.zeros((len(flat),) + R.shape[:2] + (4, 4))
    T[..., :3, :3], T[..., 3, 3] = R, 1.0
    T[..., :3, 3] = free.centres().reshape(-1, 3)[flat][:, None, None]
    sol = robot.ik_all(T.reshape(-1, 4, 4))
    ok = sol.within_limits
    q = sol.q[ok]
    sphere_free, exact_free = ok.copy(), ok.copy()
    sphere_free[ok] = ~scene.in_collision(q)
    exact_free[ok] = ~scene.in_collision(q, exact=True)
    counted = sphere_free.any(axis=-1)
    np.testing.assert_array_equal(counted.reshape(len(flat), -1).reshape(len(flat), len(free.directions),
                                                                         free.rolls).sum(-1),
                                  free.solved.reshape(-1, len(free.directions))[flat])
    assert np.all(exact_free.any(axis=-1)[counted])          # conservative: never a colliding solution counted


def test_a_map_resumed_with_another_scene_is_refused(robot, tmp_path):
    kw = {"voxel": 0.4, "directions": 4, "rolls": 1, "envelope": 10_000, "workers": 1, "path": tmp_path / "c.npz"}
    workspace.capability(robot, scene=_scene(robot), **kw)
    with pytest.raises(ValueError, match="other parameters"):
        workspace.capability(robot, scene=_scene(robot, ([0.6, 0.0, 0.0], (0.1, 2.0, 2.0))), resume=True, **kw)


def test_base_placement_with_a_scene_rejects_placements_whose_solutions_collide(robot):
    cmap = workspace.capability(models.puma560(), voxel=0.15, directions=20, rolls=4, envelope=50_000, workers=1)
    target = se3.from_rt(se3.rotx(np.pi)[:3, :3], [2.0, 1.0, 0.3])       # world frame, tool pointing down
    grid = {"x": np.linspace(1.0, 3.0, 9), "y": np.linspace(0.0, 2.0, 9), "top": 4}
    plain = workspace.base_placement(cmap, target, robot=robot, **grid)
    assert plain.reached[0, 0]
    bx, by = plain.candidates[0, :2]                                      # a pillar where the best base stands
    world = collision.Scene(robot, tables=False)
    world.add_box("pillar", [bx, by, 0.0], (0.3, 0.3, 3.0))
    res = workspace.base_placement(cmap, target, scene=world, **grid)
    assert not np.allclose(res.candidates[0, :2], [bx, by])               # the pillar's spot is not first
    assert res.reached[0, 0]
    for c in range(len(res.reached)):                                     # every reached solution is free
        if res.reached[c, 0]:
            moved = _puma_with_spheres(res.T_world_base[c])               # built here, not by base_placement
            check = collision.Scene(moved, tables=False)
            check.add_box("pillar", [bx, by, 0.0], (0.3, 0.3, 3.0))
            assert not check.in_collision(res.q[c, 0], exact=True)
            np.testing.assert_allclose(res.T_world_base[c] @ robot.fk(res.q[c, 0]), target, atol=1e-9)
        if np.allclose(res.candidates[c, :2], [bx, by]):
            assert not res.reached[c, 0]                                  # standing in the pillar: nothing free


def test_scene_must_be_built_on_the_maps_robot(robot):
    other = _scene(_puma_with_spheres(se3.transl([0.0, 0.0, 0.5])))
    with pytest.raises(ValueError, match=r"`scene` is built for robot 'puma560', whose chain differs"):
        workspace.capability(robot, voxel=0.5, directions=2, rolls=1, envelope=5_000, scene=other, workers=1)
    with pytest.raises(TypeError, match=r"`scene` must be a kinchain.collision.Scene"):
        workspace.capability(robot, voxel=0.5, directions=2, rolls=1, envelope=5_000, scene=object(), workers=1)
