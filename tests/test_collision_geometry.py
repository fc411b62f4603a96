"""`robot.collisions`: every <collision> of the links on (or hanging off) the chain, posed as Pinocchio poses it.

The reference is Pinocchio's own URDF reader (`buildModelFromUrdf` + `buildGeomFromUrdf` on the MotionBenchMaker
Panda with its meshes): the world pose of every collision object at random q is compared with
``robot.fk_all(q)[frame] @ T_frame_collision``.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

from kinchain import Collision, load_robot, models
from kinchain.io.urdf import URDFWarning, from_urdf_string

MBM = "mbm/panda"
pytestmark = pytest.mark.filterwarnings("ignore:.*mesh file\\(s\\) not found")   # MBM ships no visual meshes


@pytest.fixture(scope="module")
def panda(data_dir):
    return load_robot(data_dir / MBM / "panda.urdf", tip="panda_hand", package_dirs=[data_dir / MBM])


def test_mbm_panda_has_every_collision_element_with_its_mesh(panda):
    links = [c.link for c in panda.collisions]
    assert links == [f"panda_link{i}" for i in range(8)] + ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
    assert all(c.geometry == "mesh" and c.mesh_found and c.mesh.endswith(".obj") for c in panda.collisions)
    assert panda.collisions[0].frame == 0                       # the base link, before the first joint
    assert {c.frame for c in panda.collisions[-3:]} == {panda.n}  # hand and fingers, fixed beyond the tip


def test_collision_poses_match_pinocchio(panda, data_dir, rng):
    pin = pytest.importorskip("pinocchio")
    path = str(data_dir / MBM / "panda.urdf")
    model = pin.buildModelFromUrdf(path)
    geom = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, package_dirs=[str(data_dir / MBM)])
    data, gdata = model.createData(), pin.GeometryData(geom)
    for q in panda.random_q(5, rng=rng):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        F = panda.fk_all(q)
        by_link: dict = {}
        for go, M in zip(geom.geometryObjects, gdata.oMg):
            by_link.setdefault(model.frames[go.parentFrame].name, []).append(M.homogeneous)
        for c in panda.collisions:
            assert min(np.abs(F[c.frame] @ c.T_frame_collision - T).max() for T in by_link[c.link]) < 1e-9


_PRIMS = """<robot name="r">
  <link name="a"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision></link>
  <link name="b">
    <collision name="cap"><geometry><capsule radius="0.05" length="0.4"/></geometry></collision>
    <collision><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
    <visual><geometry><sphere radius="0.3"/></geometry></visual>
  </link>
  <link name="c"><collision><geometry><mesh filename="nowhere.stl" scale="2"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
  <joint name="fix" type="fixed"><parent link="b"/><child link="c"/><origin xyz="0.5 0 0"/></joint>
</robot>"""


def test_primitives_capsule_and_a_missing_mesh():
    with pytest.warns(URDFWarning, match=r"1 mesh file\(s\) not found \(nowhere.stl\)"):
        r = from_urdf_string(_PRIMS, tip="b")
    got = [(c.link, c.geometry, c.size, c.name) for c in r.collisions]
    assert got == [("a", "box", (0.1, 0.2, 0.3), None), ("b", "capsule", (0.05, 0.4), "cap"),
                   ("b", "cylinder", (0.02, 0.1), None), ("c", "mesh", (2.0, 2.0, 2.0), None)]
    assert r.collisions[-1].mesh == "nowhere.stl" and not r.collisions[-1].mesh_found
    np.testing.assert_allclose(r.collisions[-1].T_frame_collision[:3, 3], [0.5, 0, 0])
    np.testing.assert_allclose(r.collisions[0].T_frame_collision[:3, 3], [0, 0, 0.1])
    assert [v.geometry for v in r.visuals] == ["sphere"]         # visuals stay visuals
    assert pickle.loads(pickle.dumps(r)).collisions == r.collisions


def test_no_collision_elements_fall_back_to_visuals_with_one_warning():
    text = _PRIMS.replace("collision", "visual").replace("<capsule", "<sphere").replace("nowhere.stl", "")
    text = text.replace('<visual><geometry><mesh filename="" scale="2"/></geometry></visual>', "")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = from_urdf_string(text, tip="b")
    assert len(caught) == 1 and "no <collision> elements" in str(caught[0].message)
    assert [(c.link, c.geometry) for c in r.collisions] == [(v.link, v.geometry) for v in r.visuals]
    assert len(r.collisions) == 4


def test_dh_robots_have_none_and_bad_fields_are_errors():
    assert models.ur5().collisions == ()
    kw = dict(link="l", frame=0, T_frame_collision=np.eye(4), origin=np.eye(4), mesh=None, mesh_found=False)
    with pytest.raises(ValueError, match="`geometry` must be one of"):
        Collision(geometry="cone", size=(1.0,), **kw)
    with pytest.raises(ValueError, match="`size` of a box must be positive"):
        Collision(geometry="box", size=(1.0, -1.0, 1.0), **kw)
    with pytest.raises(ValueError, match="`size` of a capsule must have 2 numbers"):
        Collision(geometry="capsule", size=(1.0,), **kw)
    assert Collision(geometry="capsule", size=(0.1, 0.0), **kw).size == (0.1, 0.0)
    with pytest.raises(ValueError, match="`T_frame_collision` must have shape"):
        Collision(geometry="sphere", size=(1.0,), **{**kw, "T_frame_collision": np.eye(3)})
