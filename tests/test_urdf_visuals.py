"""`robot.visuals`: every <visual> of the links on (or hanging off) the chain, posed like the file says.

The reference walks the XML with ElementTree and composes link poses with
scipy rotations (joints off the chain at 0 clipped into their limits, as
docs/urdf.md#visuals says), independently of kinchain's reader.
"""

from __future__ import annotations

import os
import pickle
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinchain import SerialRobot, Visual, load_robot, models
from kinchain.io.urdf import URDFWarning, from_urdf_string

pytestmark = [pytest.mark.filterwarnings("ignore:.*outside the joint limits"),
              pytest.mark.filterwarnings("ignore:.*mesh file\\(s\\) not found")]


def _pose(el):
    org = el.find("origin")
    get = (lambda k: [float(v) for v in org.get(k, "0 0 0").split()]) if org is not None else (lambda k: [0, 0, 0])
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", get("rpy")).as_matrix()
    T[:3, 3] = get("xyz")
    return T


def _reference(path, q_by_joint, chain_joints, base):
    """(link, T_base_visual, geometry tag) for every <visual> of the links connected to `base`."""
    root = ET.parse(path).getroot()
    joints = {}
    for j in root.findall("joint"):
        lim = j.find("limit")
        lo = float(lim.get("lower", "-inf")) if lim is not None and j.get("type") != "continuous" else -np.inf
        hi = float(lim.get("upper", "inf")) if lim is not None and j.get("type") != "continuous" else np.inf
        ax = j.find("axis")
        axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
        mim = j.find("mimic")
        joints[j.get("name")] = {
            "type": j.get("type"), "parent": j.find("parent").get("link"), "child": j.find("child").get("link"),
            "T": _pose(j), "axis": axis / np.linalg.norm(axis), "lim": (lo, hi) if lo < hi else (-np.inf, np.inf),
            "mimic": None if mim is None else (mim.get("joint"), float(mim.get("multiplier", 1)),
                                               float(mim.get("offset", 0)))}

    def value(name):
        j = joints[name]
        if name not in chain_joints:
            return float(np.clip(0.0, *j["lim"]))
        if j["mimic"] is not None:
            master, mult, off = j["mimic"]
            return mult * q_by_joint[master] + off
        return q_by_joint[name]

    def motion(name):
        j, M = joints[name], np.eye(4)
        if j["type"] in ("revolute", "continuous"):
            M[:3, :3] = Rotation.from_rotvec(value(name) * j["axis"]).as_matrix()
        elif j["type"] == "prismatic":
            M[:3, 3] = value(name) * j["axis"]
        return j["T"] @ M

    pose, todo = {base: np.eye(4)}, [base]
    while todo:
        link = todo.pop()
        for name, j in joints.items():
            if j["parent"] == link and j["child"] not in pose:
                pose[j["child"]] = pose[link] @ motion(name)
                todo.append(j["child"])
            elif j["child"] == link and j["parent"] not in pose:
                pose[j["parent"]] = pose[link] @ np.linalg.inv(motion(name))
                todo.append(j["parent"])
    out = []
    for lk in root.findall("link"):
        for vis in lk.findall("visual"):
            if lk.get("name") in pose:
                shape = next(iter(vis.find("geometry")))
                out.append((lk.get("name"), pose[lk.get("name")] @ _pose(vis), shape.tag))
    return out


def _chain_joint_names(path, base, tip):
    root = ET.parse(path).getroot()
    up = {j.find("child").get("link"): (j.get("name"), j.find("parent").get("link")) for j in root.findall("joint")}

    def ancestors(link):
        out = [link]
        while link in up:
            link = up[link][1]
            out.append(link)
        return out

    a, b = ancestors(base), ancestors(tip)
    common = next(lk for lk in b if lk in a)
    return {up[lk][0] for lk in a[:a.index(common)] + b[:b.index(common)]}


CASES = [("panda.urdf", None, "panda_link8"), ("panda.urdf", None, "panda_hand_tcp"),
         ("panda.urdf", None, "panda_rightfinger"), ("panda.urdf", "panda_link4", "panda_link2"),
         ("kuka_iiwa.urdf", None, None), ("ur5_robot.urdf", None, "tool0"), ("double_pendulum.urdf", None, None),
         ("xacro/arm_expanded.urdf", None, None)]


@pytest.mark.parametrize("fname, base, tip", CASES)
def test_visual_world_poses_match_an_independent_walk_of_the_file(urdf_dir, rng, fname, base, tip):
    path = urdf_dir / fname
    robot = load_robot(path, base=base, tip=tip, package_dirs=[urdf_dir / "xacro" / "parts"])
    root = ET.parse(path).getroot()
    base = base or next(lk.get("name") for lk in root.findall("link")
                        if lk.get("name") not in {j.find("child").get("link") for j in root.findall("joint")})
    tip = tip or _only_leaf(root)
    chain_joints = _chain_joint_names(path, base, tip)
    for q in robot.random_q(4, rng=rng):
        ref = _reference(path, dict(zip(robot.joint_names, q)), chain_joints, base)
        frames = robot.fk_all(q)
        got = [(v.link, frames[v.frame] @ v.T_frame_visual, v.geometry) for v in robot.visuals]
        assert [(lk, g) for lk, _, g in got] == [(lk, g) for lk, _, g in ref]
        np.testing.assert_allclose(np.array([T for _, T, _ in got]), np.array([T for _, T, _ in ref]), atol=1e-12)


def _only_leaf(root):
    parents = {j.find("parent").get("link") for j in root.findall("joint")}
    return next(lk.get("name") for lk in root.findall("link") if lk.get("name") not in parents)


def test_visual_fields_follow_the_spec(urdf_dir):
    robot = load_robot(urdf_dir / "xacro" / "arm_expanded.urdf", package_dirs=[urdf_dir / "xacro" / "parts"])
    by_link = {v.link: v for v in robot.visuals}
    base, turret, upper, tool = (by_link[k] for k in ("left_base_link", "left_turret", "left_upper_link",
                                                     "left_tool0"))
    assert (base.geometry, base.size, base.frame) == ("cylinder", (0.08, 0.25), 0)
    assert base.rgba == (0.6, 0.6, 0.65, 1.0)                 # through the named top-level <material>
    assert (turret.geometry, turret.size, turret.rgba, turret.frame) == ("box", (0.1, 0.12, 0.04), (0, 0, 1, 1), 1)
    np.testing.assert_allclose(turret.origin, _pose(ET.fromstring(
        '<visual><origin xyz="0 0 0.02" rpy="0 1.5707963267948966 0"/></visual>')), atol=1e-15)
    seg = urdf_dir / "xacro" / "parts" / "parts_description" / "meshes" / "segment.stl"
    assert (upper.geometry, upper.size, upper.mesh, upper.mesh_found) == ("mesh", (1, 1, 0.55), str(seg), True)
    assert os.path.isabs(upper.mesh)
    assert (tool.geometry, tool.size, tool.rgba, tool.mesh, tool.mesh_found) == ("sphere", (0.02,), None, None, False)
    assert tool.frame == robot.chain.n_motions        # after the last joint: the tool frame (fk_all[-1] == fk)
    assert base.T_frame_visual.flags.writeable is False and base.name is None


def test_package_dirs_can_come_from_ros_package_path(urdf_dir, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", os.pathsep.join(["/nonexistent", str(urdf_dir / "xacro" / "parts")]))
    robot = load_robot(urdf_dir / "xacro" / "arm_expanded.urdf")
    assert all(v.mesh_found for v in robot.visuals if v.geometry == "mesh")


def test_missing_meshes_give_one_warning_and_keep_the_uri(urdf_dir, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(urdf_dir / "kuka_iiwa.urdf")
    assert len(caught) == 1 and caught[0].category is URDFWarning
    assert str(caught[0].message).startswith("kuka_iiwa.urdf: 16 mesh file(s) not found (meshes/link_0.obj, ")
    meshes = [v for v in robot.visuals if v.geometry == "mesh"]
    assert len(meshes) == 8 and not any(v.mesh_found for v in meshes)
    assert meshes[0].mesh == "meshes/link_0.obj"             # as written; relative to the file, which has none


def test_relative_mesh_paths_resolve_next_to_the_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    (tmp_path / "r.urdf").write_text(
        '<robot name="r"><link name="a"><visual><geometry><mesh filename="meshes/a.stl" scale="2"/></geometry>'
        '</visual></link><link name="b"/><joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
        '</joint></robot>')
    v, = load_robot(tmp_path / "r.urdf").visuals
    assert v.mesh == str(tmp_path / "meshes" / "a.stl") and v.mesh_found and v.size == (2.0, 2.0, 2.0)


def test_unreadable_visuals_are_skipped_with_the_one_warning():
    text = ('<robot name="r"><link name="a"><visual><geometry><box/></geometry></visual>'
            '<visual name="ok"><geometry><sphere radius="0.1"/></geometry></visual></link><link name="b"/>'
            '<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>')
    with pytest.warns(URDFWarning, match=r"<string>: link 'a' <visual> 1: <box> needs a size attribute, ignored"):
        robot = from_urdf_string(text)
    assert [(v.name, v.geometry) for v in robot.visuals] == [("ok", "sphere")]


def test_dh_robots_have_none_and_pickling_keeps_them(urdf_dir):
    assert models.puma560().visuals == ()
    robot = load_robot(urdf_dir / "panda.urdf", tip="panda_hand")
    back = pickle.loads(pickle.dumps(robot))
    assert back.visuals == robot.visuals and len(back.visuals) == 11


def _visual(**kw):
    args = {"link": "l", "frame": 0, "T_frame_visual": np.eye(4), "origin": np.eye(4), "geometry": "box",
            "size": (1, 2, 3), "mesh": None, "mesh_found": False, "rgba": None}
    args.update(kw)
    return Visual(**args)


def test_from_chain_normalises_frames_and_checks_them():
    arm = models.planar(2)
    robot = SerialRobot.from_chain(arm.chain, visuals=[_visual(frame=-1), _visual(frame=1)])
    assert [v.frame for v in robot.visuals] == [2, 1]
    with pytest.raises(ValueError, match=r"`visuals\[0\]` \(link 'l'\) has frame 3; the robot has frames 0..2"):
        SerialRobot.from_chain(arm.chain, visuals=[_visual(frame=3)])
    with pytest.raises(TypeError, match=r"`visuals\[0\]` must be a kinchain.Visual; got dict"):
        SerialRobot.from_chain(arm.chain, visuals=[{}])


@pytest.mark.parametrize("kw, exc, match", [
    ({"geometry": "capsule"}, ValueError, r"`geometry` must be one of 'box', 'cylinder', 'sphere', 'mesh'"),
    ({"size": (1, 2)}, ValueError, r"`size` of a box must have 3 numbers"),
    ({"T_frame_visual": np.eye(3)}, ValueError, r"`T_frame_visual` must have shape \(4, 4\)"),
    ({"rgba": (1, 0, 0)}, ValueError, r"`rgba` must have 4 numbers"),
    ({"mesh": "a.stl"}, ValueError, r"a box has no `mesh`"),
    ({"frame": 1.0}, TypeError, r"`frame` must be an int"),
])
def test_visual_checks_its_fields(kw, exc, match):
    with pytest.raises(exc, match=match):
        _visual(**kw)
