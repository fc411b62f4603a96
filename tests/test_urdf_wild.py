"""URDF files as found in the wild (tests/data/urdf/wild): only the chosen chain must be well-formed.

Each file is the same arm plus one defect outside the chain. The chain must
load with the FK of a hand composition of the arm's joints (scipy rotations,
not kinchain), give at most one `URDFWarning` naming the element, and a chain
that does use the broken element must still raise `URDFError`.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinchain import load_robot
from kinchain.io.urdf import URDFError, URDFNotSupportedError, URDFWarning, from_urdf_string

WILD = {  # file -> (tip to pass or None for the default, text the one warning must contain or None)
    "clean.urdf": (None, None),
    "fixed_mimic.urdf": ("tool0", "joint 'finger_left_joint': a fixed joint with <mimic>, read as fixed"),
    "mimic_missing.urdf": ("tool0", "joint 'finger_a_joint': mimic joint 'gripper_joint' does not exist, read as an "
                           "independent joint"),
    "fixed_mimic_on_chain.urdf": (None, "joint 'tool0_joint': a fixed joint with <mimic>, read as fixed (the mimic "
                                  "is ignored)"),
    "mimic_missing_on_chain.urdf": (None, "joint 'joint3': mimic joint 'gripper_joint' does not exist, read as an "
                                    "independent joint"),
    "gazebo_prefix.urdf": (None, None),
    "swapped_limits.urdf": ("tool0", "joint 'pan_joint': limit lower 1 > upper -1, read as unlimited"),
    "xacro_leftover.urdf": (None, "<xacro:insert_block> in <material>"),
    "namespace_whitespace.urdf": (None, None),
    "industrial.urdf": (None, None),
}


def _T(xyz=(0, 0, 0), rpy=(0, 0, 0), rotvec=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix() @ Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = xyz
    return T


def arm_fk(q):
    """T_baselink_tool0 of the arm in every wild file, composed by hand from its XML numbers."""
    q1, q2, q3 = q
    return (_T((0, 0, 0.3)) @ _T(rotvec=(0, 0, q1)) @ _T((0.05, 0, 0.1), (np.pi / 2, 0, 0)) @ _T(rotvec=(0, 0, q2))
            @ _T((0.4, 0, 0), (0, 0, 0.3)) @ _T(rotvec=(0, 0, q3)) @ _T((0.2, 0, 0), (0, np.pi / 2, 0)))


def _load(path, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(path, **kwargs)
    return robot, [w for w in caught if issubclass(w.category, UserWarning)]


@pytest.mark.parametrize("fname", sorted(WILD))
def test_wild_file_loads_with_the_arms_fk_and_at_most_one_warning(urdf_dir, rng, fname):
    tip, warned = WILD[fname]
    robot, caught = _load(urdf_dir / "wild" / fname, tip=tip)
    assert robot.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_allclose(robot.qlim, [[-2.9, 2.9], [-1.5, 1.5], [-np.inf, np.inf]])
    q = rng.uniform(-1.4, 1.4, size=(25, 3))
    np.testing.assert_allclose(robot.fk(q), np.array([arm_fk(row) for row in q]), atol=1e-12)
    if warned is None:
        assert caught == []
    else:
        assert len(caught) == 1 and caught[0].category is URDFWarning
        assert str(caught[0].message).startswith(f"{fname}: ") and warned in str(caught[0].message)
        assert caught[0].filename == __file__      # stacklevel: the warning points at the caller


@pytest.mark.parametrize("fname, tip, match", [
    ("fixed_mimic.urdf", None, r"has 2 leaf links below it \(finger_left, finger_right\) reached through a moving"),
])
def test_a_chain_through_the_broken_part_still_raises(urdf_dir, fname, tip, match):
    with pytest.raises(URDFError, match=match):
        load_robot(urdf_dir / "wild" / fname, tip=tip)


def _pinocchio_fk(path, joint_names, tip, q):
    """T_root_tip by Pinocchio (it reads mimic tags of fixed joints and missing masters as plain joints)."""
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(path))
    data, out = model.createData(), []
    for row in q:
        x = pin.neutral(model)
        for name, v in zip(joint_names, row):
            j = model.joints[model.getJointId(name)]
            x[j.idx_q:j.idx_q + j.nq] = [np.cos(v), np.sin(v)] if j.nq == 2 else [v]
        pin.framesForwardKinematics(model, data, x)
        out.append(data.oMf[model.getFrameId(tip)].homogeneous)
    return np.array(out)


@pytest.mark.parametrize("path, tip, joints, warned", [
    ("wild/fixed_mimic.urdf", "finger_right", 3, "joint 'finger_right_joint': a fixed joint with <mimic>"),
    ("wild/fixed_mimic_on_chain.urdf", "tool0", 3, "joint 'tool0_joint': a fixed joint with <mimic>"),
    ("wild/mimic_missing.urdf", "finger_a", 4, "joint 'finger_b_joint': mimic joint 'gripper_joint' does not exist"),
    ("wild/mimic_missing_on_chain.urdf", "tool0", 3, "joint 'joint3': mimic joint 'gripper_joint' does not exist"),
    ("../mbm/panda/panda.urdf", "panda_rightfinger", 7, "joint 'panda_finger_joint2': a fixed joint with <mimic>"),
    ("../mbm/panda/panda.urdf", "panda_leftfinger", 7, "joint 'panda_finger_joint2': a fixed joint with <mimic>"),
])
def test_mimic_defects_on_the_chain_load_as_pinocchio_reads_them(urdf_dir, rng, path, tip, joints, warned):
    robot, caught = _load(urdf_dir / path, tip=tip)
    assert robot.n == joints and robot.chain.coupling is None      # every joint independent: no mimic coupling
    assert len(caught) == 1 and warned in str(caught[0].message)
    q = robot.random_q(20, rng=rng)
    np.testing.assert_allclose(robot.fk(q), _pinocchio_fk(urdf_dir / path, robot.joint_names, tip, q), atol=1e-12)


def test_a_mimic_of_a_fixed_joint_is_an_independent_joint():
    text = urdf(LINKS + J1 + _joint("k", "b", "c", '<axis xyz="1 0 0"/><mimic joint="f" multiplier="3"/>')
                + '<link name="d"/>' + _joint("f", "a", "d", jtype="fixed"))
    with pytest.warns(URDFWarning, match=r"joint 'k': mimic joint 'f' is a fixed joint, read as an independent"):
        robot = from_urdf_string(text, base="a", tip="c")
    assert robot.joint_names == ("j1", "k") and robot.chain.coupling is None
    np.testing.assert_allclose(robot.fk([0.4, 0.7]), _T(rotvec=(0, 0, 0.4)) @ _T(rotvec=(0.7, 0, 0)), atol=1e-15)


def test_swapped_limit_on_the_chain_warns_and_is_unlimited(urdf_dir):
    text = (urdf_dir / "wild" / "clean.urdf").read_text().replace('lower="-1.5" upper="1.5"',
                                                                   'lower="1.5" upper="-1.5"')
    with pytest.warns(URDFWarning, match=r"<string>: joint 'joint2': limit lower 1.5 > upper -1.5, read as "
                                         r"unlimited"):
        robot = from_urdf_string(text)
    assert np.all(np.isinf(robot.qlim[1]))


def test_industrial_default_tip_is_the_only_leaf_behind_a_moving_joint(urdf_dir):
    robot, _ = _load(urdf_dir / "wild" / "industrial.urdf")
    np.testing.assert_allclose(robot.fk([0.1, 0.2, 0.3]), arm_fk([0.1, 0.2, 0.3]), atol=1e-12)
    with pytest.raises(URDFError, match=r"industrial.urdf: no revolute, continuous or prismatic joint between"):
        load_robot(urdf_dir / "wild" / "industrial.urdf", tip="base")   # the fixed leaf, asked for explicitly


# -- inline files: the same rules on the smallest examples -----------------------------------
def urdf(body, name="t", attrs=""):
    return f'<robot name="{name}"{attrs}>{body}</robot>'


LINKS = '<link name="a"/><link name="b"/><link name="c"/>'
J1 = '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>' \
     '<limit lower="-1" upper="1"/></joint>'


def _joint(name, parent, child, inner="", jtype="revolute"):
    return f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>{inner}</joint>'


OFF_CHAIN = [   # (extra xml outside the chain a -> b, text of the warning)
    (_joint("k", "a", "c", '<origin xyz="1 2"/>'), r"joint 'k': origin xyz must be 3 numbers; got '1 2', ignored"),
    (_joint("k", "a", "c", jtype="screw"), r"joint 'k': type must be one of"),
    (_joint("k", "a", "c", '<mimic joint="nope"/>'), r"joint 'k': mimic joint 'nope' does not exist, read as an"),
    (_joint("k", "a", "zz"), r"joint 'k': child link 'zz' is not defined by a <link>, ignored"),
    (_joint("k", "a", "c") + _joint("k", "b", "c"), r"joint 'k' is defined twice, ignored"),
    ('<link name="c"/>', r"link 'c' is defined twice, its first definition is used"),
    (_joint("k", "a", "c") + '<link name="d"/>' + _joint("m", "d", "c"),
     r"link 'c' has two parents: joints 'k' and 'm', both ignored"),
    ('<link name="d"/><link name="e"/>' + _joint("k", "d", "e") + _joint("m", "e", "d"),
     r"links 'd', 'e' form a cycle, ignored"),
    ('<link><visual/></link>', r"a <link> has no name attribute, ignored"),
]


@pytest.mark.parametrize("extra, match", OFF_CHAIN)
def test_problems_off_the_chain_give_one_warning(extra, match):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = from_urdf_string(urdf(LINKS + J1 + extra), base="a", tip="b")
    assert len(caught) == 1, [str(w.message) for w in caught]
    assert caught[0].category is URDFWarning
    assert re.search(match, str(caught[0].message)), str(caught[0].message)
    np.testing.assert_allclose(robot.fk([0.4]), _T(rotvec=(0, 0, 0.4)), atol=1e-15)


@pytest.mark.parametrize("extra, tip, exc, match", [
    (_joint("k", "b", "c", '<origin xyz="1 2"/>'), "c", URDFError, r"joint 'k': origin xyz must be 3 numbers"),
    ('<link name="b"/>' + _joint("k", "b", "c"), "c", URDFError, r"link 'b' is defined twice"),
    ('<link name="d"/>' + _joint("k", "d", "b"), "b", URDFError,
     r"link 'b' has two parents: joints 'j1' and 'k'"),
    (_joint("j1", "b", "c"), "c", URDFError, r"joint 'j1' is defined twice"),
    ('<link name="d"/><link name="e"/>' + _joint("k", "d", "e") + _joint("m", "e", "d"), "e", URDFError,
     r"joints form a cycle through link\(s\) 'd', 'e'"),
    (_joint("k", "b", "c", '<xacro:if value="1"><origin xyz="0 0 1"/></xacro:if>'), "c", URDFNotSupportedError,
     r"joint 'k': <xacro:if> element; run xacro first"),
    (_joint("k", "b", "c", '<origin xyz="0 0 ${h}"/>'), "c", URDFNotSupportedError,
     r"joint 'k': xacro expression .* in <origin>; run xacro first"),
])
def test_the_same_problems_on_the_chain_raise(extra, tip, exc, match):
    with pytest.raises(exc, match=match):
        from_urdf_string(urdf(LINKS + J1 + extra, attrs=' xmlns:xacro="http://www.ros.org/wiki/xacro"'),
                         base="a", tip=tip)


@pytest.mark.parametrize("text", [
    "\n  " + '<?xml version="1.0"?>' + urdf(LINKS + J1, attrs=' xmlns="http://www.ros.org"'),
    urdf(LINKS + J1 + '<gazebo><sensor:ray><sensor:range min="0"/></sensor:ray></gazebo>'),
    urdf(LINKS + J1.replace("<axis", '<sensor:camera name="x"/><axis') + '<controller:p xmlns:q="urn:x"/>'),
])
def test_xml_quirks_are_tolerated_silently(text):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = from_urdf_string(text, base="a", tip="b")
    np.testing.assert_allclose(robot.fk([0.4]), _T(rotvec=(0, 0, 0.4)), atol=1e-15)


def test_real_xml_errors_still_raise():
    with pytest.raises(URDFError, match=r"<string>: malformed XML: mismatched tag"):
        from_urdf_string(urdf(LINKS + J1 + "<gazebo></sensor>"))
    with pytest.raises(URDFError, match=r"<string>: malformed XML"):
        from_urdf_string("\n  <?xml version='1.0'?>\n<?xml version='1.0'?><robot/>")


def test_cli_prints_the_one_warning_as_one_line(urdf_dir, capsys):
    from kinchain.cli import main

    assert main(["show", f"{urdf_dir / 'wild' / 'swapped_limits.urdf'}:tool0"]) == 0
    err = capsys.readouterr().err
    assert err == ("kinchain: warning: swapped_limits.urdf: joint 'pan_joint': limit lower 1 > upper -1, "
                   "read as unlimited.\n")
