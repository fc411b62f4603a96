"""`to_urdf` writes robot.visuals and robot.collisions back: loading the file again gives the same geometry."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from kinchain import Collision, Visual, load_robot, models
from kinchain.io.urdf import from_urdf_string, to_urdf, to_urdf_string

CASES = [("urdf/view_primitives.urdf", None), ("mbm/panda/panda.urdf", "panda_grasptarget"),
         ("mbm/panda/panda.urdf", "panda_link8"), ("urdf/ur5_robot.urdf", "tool0")]


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # missing package:// meshes: the URIs stay as written
        return fn(*args, **kwargs)


def _pose(g):
    return g.T_frame_visual if isinstance(g, Visual) else g.T_frame_collision


def _world(robot, items, q):
    """Every geometry's pose in the base frame at q, (N, k, 4, 4), from the robot's own fk_all."""
    F = robot.fk_all(q)
    return np.stack([F[:, g.frame] @ _pose(g) for g in items], axis=1)


def _same_shapes(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert (type(x), x.geometry, x.mesh, x.mesh_found, x.name) == (type(y), y.geometry, y.mesh, y.mesh_found,
                                                                        y.name)
        np.testing.assert_allclose(x.size, y.size, rtol=1e-15)
        if isinstance(x, Visual):
            assert x.rgba == y.rgba


@pytest.mark.parametrize("path, tip", CASES)
def test_a_loaded_urdf_written_out_loads_with_the_same_geometry(data_dir, rng, path, tip):
    robot = _quiet(load_robot, data_dir / path, tip=tip)
    assert robot.visuals and robot.collisions
    back = _quiet(from_urdf_string, to_urdf_string(robot))
    q = robot.random_q(8, rng=rng)
    np.testing.assert_allclose(back.fk(q), robot.fk(q), atol=1e-12)
    for a, b in ((robot.visuals, back.visuals), (robot.collisions, back.collisions)):
        _same_shapes(a, b)
        np.testing.assert_allclose(_world(back, b, q), _world(robot, a, q), atol=1e-12)
        for x, y in zip(a, b):
            assert x.frame == y.frame
            np.testing.assert_allclose(_pose(y), _pose(x), atol=1e-12)
    on_chain = {v.link for v in back.visuals} & {v.link for v in robot.visuals}
    assert len(on_chain) >= robot.n        # the links of the arm keep their names (and origins) ...
    for x, y in zip(robot.visuals + robot.collisions, back.visuals + back.collisions):
        if x.link == y.link:
            np.testing.assert_allclose(y.origin, x.origin, atol=1e-12)
    again = to_urdf_string(back)           # ... and a second round trip changes nothing at all
    assert again == to_urdf_string(_quiet(from_urdf_string, again))


def test_lengths_are_converted_to_metres_and_capsules_survive(tmp_path):
    arm = models.lecture_arm()                                         # mm
    T = np.eye(4)
    T[:3, 3] = [10.0, 20.0, 30.0]
    vis = [Visual(link="hand", frame=-1, T_frame_visual=T, origin=T, geometry="box", size=(40.0, 50.0, 60.0),
                  mesh=None, mesh_found=False, rgba=(0.1, 0.2, 0.3, 1.0), name="palm"),
           Visual(link="l2", frame=2, T_frame_visual=np.eye(4), origin=np.eye(4), geometry="mesh",
                  size=(1.0, 1.0, 1.0), mesh="/nowhere/l2.stl", mesh_found=False, rgba=None)]
    col = [Collision(link="hand", frame=-1, T_frame_collision=T, origin=T, geometry="capsule", size=(15.0, 80.0),
                     mesh=None, mesh_found=False, name="palm"),
           Collision(link="l1", frame=1, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="cylinder",
                     size=(25.0, 100.0), mesh=None, mesh_found=False)]
    robot = arm.__class__.from_chain(arm.chain, qlim=arm.qlim, unit="mm", visuals=vis, collisions=col)
    to_urdf(robot, tmp_path / "arm.urdf")
    back = _quiet(load_robot, tmp_path / "arm.urdf")
    assert back.unit == "m"
    vb, cb = sorted(back.visuals, key=lambda v: v.geometry), sorted(back.collisions, key=lambda c: c.geometry)
    assert [(v.geometry, v.name, v.rgba, v.frame) for v in vb] == [("box", "palm", (0.1, 0.2, 0.3, 1.0), arm.n),
                                                                   ("mesh", None, None, 2)]
    np.testing.assert_allclose(vb[0].size, [0.04, 0.05, 0.06], rtol=1e-15)
    np.testing.assert_allclose(vb[1].size, [0.001] * 3, rtol=1e-15)     # mm vertices, in m
    assert vb[1].mesh == "/nowhere/l2.stl"
    assert [(c.geometry, c.name, c.frame) for c in cb] == [("capsule", "palm", arm.n), ("cylinder", None, 1)]
    np.testing.assert_allclose(cb[0].size, [0.015, 0.08], rtol=1e-15)
    np.testing.assert_allclose(cb[1].size, [0.025, 0.1], rtol=1e-15)
    q = arm.random_q(5, rng=1)
    for mine, theirs in ((vb, sorted(robot.visuals, key=lambda v: v.geometry)),
                         (cb, sorted(robot.collisions, key=lambda c: c.geometry))):
        W, V = _world(back, mine, q), _world(robot, theirs, q)
        np.testing.assert_allclose(W[..., :3, 3] * 1000, V[..., :3, 3], atol=1e-9)
        np.testing.assert_allclose(W[..., :3, :3], V[..., :3, :3], atol=1e-12)
