"""URDF import: FK against an independent composition of the file's origins, the zoo, errors."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinchain import models, se3
from kinchain.io.urdf import URDFError, URDFNotSupportedError, from_urdf_string, load_urdf

# random configurations may leave the joint limits on purpose: FK must still be right; the test
# files come without their meshes (tests/data/urdf/README.md), which the loader reports once per load
pytestmark = [pytest.mark.filterwarnings("ignore:.*outside the joint limits"),
              pytest.mark.filterwarnings("ignore:.*mesh file\\(s\\) not found")]

CHAINS = [("panda.urdf", None, "panda_link8"), ("panda.urdf", None, "panda_hand_tcp"),
          ("panda.urdf", None, "panda_rightfinger"), ("panda.urdf", "panda_link3", "panda_leftfinger"),
          ("ur5_robot.urdf", None, "tool0"), ("ur10_robot.urdf", None, "ee_link"),
          ("double_pendulum.urdf", None, None), ("kuka_iiwa.urdf", None, None),
          ("kuka_iiwa.urdf", "lbr_iiwa_link_2", "lbr_iiwa_link_6")]


# -- an independent reference: walk the XML by hand and multiply 4x4 matrices --------
def _ref_joints(path, tip):
    """Joints from the root to `tip` as (name, type, T_origin, axis, mimic) via ElementTree."""
    root = ET.parse(path).getroot()
    by_child = {}
    for j in root.findall("joint"):
        org = j.find("origin")
        xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
        rpy = [float(v) for v in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()]
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()   # scipy lower case: fixed axes
        T[:3, 3] = xyz
        ax = j.find("axis")
        axis = np.array([float(v) for v in ax.get("xyz").split()]) if ax is not None else np.array([1.0, 0, 0])
        mim = j.find("mimic")
        by_child[j.find("child").get("link")] = (j.get("name"), j.get("type"), T, axis / np.linalg.norm(axis),
                                                 None if mim is None else mim.get("joint"),
                                                 j.find("parent").get("link"))
    out, link = [], tip
    while link in by_child:
        out.append(by_child[link])
        link = by_child[link][5]
    return out[::-1]


def _ref_fk(joints, values):
    """T_root_tip for one configuration: dict joint name -> value."""
    T = np.eye(4)
    for name, jtype, T_origin, axis, mimic, _ in joints:
        M = np.eye(4)
        v = values.get(mimic or name, 0.0)
        if jtype in ("revolute", "continuous"):
            M[:3, :3] = Rotation.from_rotvec(v * axis).as_matrix()
        elif jtype == "prismatic":
            M[:3, 3] = v * axis
        T = T @ T_origin @ M
    return T


def _tip(path, tip):
    if tip is not None:
        return tip
    root = ET.parse(path).getroot()
    parents = {j.find("parent").get("link") for j in root.findall("joint")}
    return next(lk.get("name") for lk in root.findall("link") if lk.get("name") not in parents)


@pytest.mark.parametrize("fname, base, tip", CHAINS)
def test_fk_matches_hand_composition(urdf_dir, rng, fname, base, tip):
    path = urdf_dir / fname
    robot = load_urdf(path, base=base, tip=tip)
    joints = _ref_joints(path, _tip(path, tip))
    q = rng.uniform(-2.0, 2.0, size=(40, robot.n))
    ref = []
    for row in q:
        T = _ref_fk(joints, dict(zip(robot.joint_names, row)))
        if base is not None:
            T = np.linalg.inv(_ref_fk(_ref_joints(path, base), dict(zip(robot.joint_names, row)))) @ T
        ref.append(T)
    np.testing.assert_allclose(robot.fk(q), np.array(ref), atol=1e-12)
    np.testing.assert_allclose(robot.fk_all(q)[:, -1], robot.fk(q), atol=1e-15)


def test_fk_all_frames_are_the_moving_joints_child_links(urdf_dir, rng):
    path = urdf_dir / "panda.urdf"
    robot = load_urdf(path, tip="panda_hand_tcp")
    q = rng.uniform(-1, 1, size=7)
    frames = robot.fk_all(q)
    values = dict(zip(robot.joint_names, q))
    np.testing.assert_allclose(frames[0], np.eye(4), atol=1e-15)           # panda_link0
    for i in range(1, 7):
        ref = _ref_fk(_ref_joints(path, f"panda_link{i}"), values)
        np.testing.assert_allclose(frames[i], ref, atol=1e-12)


def test_names_limits_and_home(urdf_dir):
    robot = load_urdf(urdf_dir / "panda.urdf", tip="panda_link8")
    assert robot.name == "panda" and robot.unit == "m"
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_allclose(robot.qlim[3], [-3.0718, -0.0698])
    np.testing.assert_allclose(robot.qlim[5], [-0.0175, 3.7525])
    assert robot.configs["home"][3] == -0.0698   # zero clipped into the limits
    pend = load_urdf(urdf_dir / "double_pendulum.urdf")   # writes lower = upper = 0
    assert np.all(np.isinf(pend.qlim))


def test_ur5_urdf_equals_zoo_dh_up_to_documented_base_and_tool(urdf_dir, rng):
    path = urdf_dir / "ur5_robot.urdf"
    dh = models.ur5()
    q = rng.uniform(-np.pi, np.pi, size=(50, 6))
    # the URDF rounds pi/2 to 1.57079632679 (5e-12 rad): agreement is 1e-10, not 1e-15
    np.testing.assert_allclose(load_urdf(path, base="base", tip="tool0").fk(q), dh.fk(q), atol=1e-10)
    # ROS-Industrial base_link is the DH base turned by pi about z: T_baselink_base = Rz(-pi)
    from_root = load_urdf(path, tip="tool0")
    np.testing.assert_allclose(from_root.fk(q), se3.rotz(-np.pi) @ dh.fk(q), atol=1e-10)
    # ee_link (x forward, ROS convention) vs tool0 (= DH flange): T_tool0_ee = Rx(pi/2) Rz(pi/2)
    ee = load_urdf(path, base="base", tip="ee_link")
    np.testing.assert_allclose(ee.fk(q), dh.fk(q) @ se3.rotx(np.pi / 2) @ se3.rotz(np.pi / 2), atol=1e-10)


def test_walking_up_the_tree_inverts_the_chain(urdf_dir, rng):
    path = urdf_dir / "ur10_robot.urdf"
    down = load_urdf(path, base="base", tip="tool0")
    up = load_urdf(path, base="tool0", tip="base")
    assert up.joint_names == down.joint_names[::-1]
    q = rng.uniform(-3, 3, size=(20, 6))
    np.testing.assert_allclose(up.fk(q[:, ::-1]), se3.inv(down.fk(q)), atol=1e-12)


# -- synthetic files -------------------------------------------------------------------
def urdf(*joints, links=None, name="t"):
    """A URDF string: joints are (name, type, parent, child, inner xml)."""
    names = links or sorted({x for j in joints for x in j[2:4]})
    body = "".join(f'<link name="{lk}"/>' for lk in names)
    for jn, jt, parent, child, inner in joints:
        body += (f'<joint name="{jn}" type="{jt}"><parent link="{parent}"/><child link="{child}"/>'
                 f"{inner}</joint>")
    return f'<robot name="{name}">{body}</robot>'


MIMIC = urdf(("j1", "revolute", "a", "b", '<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/>'),
             ("j2", "revolute", "b", "c", '<origin xyz="0.4 0 0" rpy="0.3 0 0"/><axis xyz="0 1 1"/>'
              '<mimic joint="j1" multiplier="2" offset="0.1"/>'),
             ("j3", "prismatic", "c", "d", '<origin xyz="0 0.2 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5"/>'),
             ("tcp", "fixed", "d", "e", '<origin xyz="0 0 0.1" rpy="0 1.5707963267948966 0"/>'))


def _rot(axis, angle):
    return se3.from_rt(Rotation.from_rotvec(angle * np.asarray(axis) / np.linalg.norm(axis)).as_matrix())


def test_mimic_joint_follows_its_master(rng):
    robot = from_urdf_string(MIMIC)
    assert robot.n == 2 and robot.joint_names == ("j1", "j3")
    np.testing.assert_allclose(robot.qlim, [[-1, 1], [0, 0.5]])
    for q1, q3 in rng.uniform(-1, 1, size=(10, 2)):
        T = (se3.transl([0, 0, 0.3]) @ _rot([0, 0, 1], q1) @ se3.transl([0.4, 0, 0]) @ se3.rotx(0.3)
             @ _rot([0, 1, 1], 2 * q1 + 0.1) @ se3.transl([0, 0.2, 0]) @ se3.transl([q3, 0, 0])
             @ se3.transl([0, 0, 0.1]) @ se3.roty(np.pi / 2))
        np.testing.assert_allclose(robot.fk([q1, q3]), T, atol=1e-12)


def test_mimic_jacobian_is_the_derivative_of_fk(rng):
    robot = from_urdf_string(MIMIC)
    q, h = rng.uniform(-1, 1, size=2), 1e-6
    J = robot.jacobian(q)
    for k in range(2):
        dq = np.eye(2)[k] * h
        dT = (robot.fk(q + dq) - robot.fk(q - dq)) / (2 * h)
        np.testing.assert_allclose(J[:3, k], dT[:3, 3], atol=1e-6)
        W = dT[:3, :3] @ robot.fk(q)[:3, :3].T
        np.testing.assert_allclose(J[3:, k], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-6)


def test_mimic_ik_reaches_poses_of_the_coupled_chain(rng):
    robot = from_urdf_string(MIMIC)
    q = np.array([0.4, 0.2])
    T = robot.fk(q)
    # a reachable full pose: the 2-variable chain can match it (NumPy backend: no JIT wait here)
    res = robot.ik(T, q0=[0.3, 0.25], backend="numpy")
    np.testing.assert_allclose(robot.fk(res.q), T, atol=1e-6)


def test_mimic_of_a_master_outside_the_chain_uses_the_master_as_variable(urdf_dir):
    robot = load_urdf(urdf_dir / "panda.urdf", tip="panda_rightfinger")
    assert robot.joint_names[-1] == "panda_finger_joint1"
    np.testing.assert_allclose(robot.qlim[-1], [0.0, 0.04])


def test_mimic_chains_resolve_transitively():
    text = urdf(("j1", "continuous", "a", "b", '<axis xyz="0 0 1"/>'),
                ("j2", "continuous", "b", "c", '<axis xyz="0 0 1"/><mimic joint="j1" multiplier="2" offset="0.5"/>'),
                ("j3", "continuous", "c", "d", '<axis xyz="0 0 1"/><mimic joint="j2" multiplier="3" offset="0.1"/>'))
    robot = from_urdf_string(text)
    assert robot.n == 1
    q = 0.2   # total rotation about z: q + (2q + 0.5) + (3(2q + 0.5) + 0.1)
    np.testing.assert_allclose(robot.fk([q]), se3.rotz(q + 2 * q + 0.5 + 6 * q + 1.6), atol=1e-12)


def test_missing_axis_defaults_to_x_and_axes_are_normalised():
    robot = from_urdf_string(urdf(("j", "continuous", "a", "b", ""), ("k", "continuous", "b", "c",
                                                                      '<axis xyz="0 0 5"/>')))
    assert np.all(np.isinf(robot.qlim))
    np.testing.assert_allclose(robot.fk([0.4, 0.3]), se3.rotx(0.4) @ se3.rotz(0.3), atol=1e-15)


def test_transmission_joint_elements_are_not_joints(urdf_dir):
    robot = load_urdf(urdf_dir / "ur5_robot.urdf", tip="tool0")   # has <transmission><joint name=...>
    assert robot.n == 6


# -- errors: each names the file and the element ---------------------------------------
J = ("j", "revolute", "a", "b", "")
BAD = [
    ("<robot", URDFError, r"<string>: malformed XML"),
    ("<link/>", URDFError, r"root element must be <robot>; got <link>"),
    (urdf(("j", "revolute", "a", "b", '<origin xyz="a b"/>')), URDFError,
     r"<string>: joint 'j': origin xyz must be 3 numbers; got 'a b'"),
    (urdf(("j", "revolute", "a", "b", '<origin rpy="0 nan 0"/>')), URDFError, r"joint 'j': origin rpy must be finite"),
    (urdf(("j", "revolute", "a", "b", '<limit lower="x" upper="1"/>')), URDFError,
     r"joint 'j': limit lower must be a number; got 'x'"),
    (urdf(("j", "revolute", "a", "b", '<limit lower="nan" upper="0"/>')), URDFError,
     r"joint 'j': limit lower must be a number, not NaN; got 'nan'"),
    (urdf(("j", "revolute", "a", "b", '<axis xyz="0 0 0"/>')), URDFError, r"joint 'j': axis xyz must not be the zero"),
    (urdf(("j", "screw", "a", "b", "")), URDFError, r"joint 'j': type must be one of revolute, .*; got 'screw'"),
    (urdf(("j", "floating", "a", "b", "")), URDFNotSupportedError, r"joint 'j': type 'floating' is not supported"),
    (urdf(("j", "planar", "a", "b", "")), NotImplementedError, r"type 'planar' is not supported"),
    (urdf(J, links=["a"]), URDFError, r"joint 'j': child link 'b' is not defined by a <link>"),
    ('<robot><link name="a"/><joint name="j" type="fixed"><child link="a"/></joint></robot>', URDFError,
     r"joint 'j': missing <parent link=...>"),
    (urdf(J, ("k", "revolute", "b", "a", "")), URDFError, r"cycle"),
    (urdf(("j", "fixed", "a", "a", ""), links=["a"]), URDFError, r"parent and child are the same link 'a'"),
    (urdf(J, ("k", "revolute", "c", "b", "")), URDFError, r"link 'b' has two parents: joints 'j' and 'k'"),
    (urdf(J, ("k", "revolute", "a", "c", "")), URDFError,
     r"link 'a' has 2 leaf links below it \(b, c\) reached through a moving joint; pass `tip`"),
    (urdf(J, ("k", "revolute", "c", "d", "")), URDFError, r"several root links \(a, c\); pass `base`"),
    (urdf(("j", "fixed", "a", "b", "")), URDFError, r"no revolute, continuous or prismatic joint"),
    (urdf(("j", "revolute", "a", "b", '<mimic joint="k"/>'), ("k", "revolute", "b", "c", '<mimic joint="j"/>')),
     URDFError, r"mimic joints form a cycle: j -> k -> j"),
    (urdf(J) .replace('<link name="b"/>', '<link name="b"/><link name="b"/>'), URDFError, r"link 'b' is defined twice"),
    (urdf(J, ("j", "revolute", "b", "c", "")), URDFError, r"joint 'j' is defined twice"),
    ('<robot><link/></robot>', URDFError, r"a <link> has no name"),
    ('<robot></robot>', URDFError, r"no <link> elements"),
    ('<robot><link name="a"/><joint type="fixed"/></robot>', URDFError, r"a <joint> has no name"),
    (urdf(("j", "revolute", "a", "b", '<mimic/>')), URDFError, r"<mimic> needs a joint attribute"),
    ('<robot xmlns:xacro="http://wiki.ros.org/xacro"><xacro:property name="x" value="1"/></robot>',
     URDFNotSupportedError, r"<xacro:property> element found; .*run xacro first"),
    ('<robot><link name="${prefix}base"/></robot>', URDFNotSupportedError, r"xacro expression"),
    ('<robot><xacro:macro name="m"/></robot>', URDFNotSupportedError, r"looks like a xacro file"),
    ('<!DOCTYPE r [<!ENTITY a "aaaa">]><robot/>', URDFError, r"entity declarations"),
]


@pytest.mark.parametrize("text, exc, match", BAD)
def test_bad_files_raise_clear_errors(text, exc, match):
    with pytest.raises(exc, match=match):
        from_urdf_string(text)


def test_errors_name_the_file_and_bad_base_or_tip(urdf_dir, tmp_path):
    with pytest.raises(URDFError, match=r"panda.urdf: link 'panda_link0' has 3 leaf links below it "
                                        r"\(panda_hand_tcp, panda_leftfinger, panda_rightfinger\)"):
        load_urdf(urdf_dir / "panda.urdf")
    with pytest.raises(URDFError, match=r"panda.urdf: `tip` link 'nope' does not exist; links: panda_link0"):
        load_urdf(urdf_dir / "panda.urdf", tip="nope")
    with pytest.raises(URDFError, match=r"`base` link 'x' does not exist"):
        load_urdf(urdf_dir / "panda.urdf", base="x", tip="panda_link8")
    with pytest.raises(URDFError, match=r"links 'a' and 'd' are not connected"):
        from_urdf_string(urdf(J, ("k", "revolute", "c", "d", "")), base="a", tip="d")
    with pytest.raises(FileNotFoundError, match=r"missing\.urdf"):
        load_urdf(tmp_path / "missing.urdf")


def test_error_types_are_value_errors():
    assert issubclass(URDFError, ValueError)
    assert issubclass(URDFNotSupportedError, NotImplementedError) and issubclass(URDFNotSupportedError, URDFError)


def test_load_robot_dispatches_urdf(urdf_dir):
    from kinchain import load_robot
    robot = load_robot(urdf_dir / "ur5_robot.urdf", base="base", tip="tool0")
    np.testing.assert_allclose(robot.fk(np.zeros(6)), models.ur5().fk(np.zeros(6)), atol=1e-10)
