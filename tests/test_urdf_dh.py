"""URDF export and DH extraction: round trips preserve FK; DH tables of the shared URDFs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinchain import Link, SerialRobot, models, se3, so3
from kinchain.robot.chain import Chain
from kinchain.io.urdf import chain_to_dh, from_urdf_string, load_urdf, to_urdf, to_urdf_string

from test_urdf import MIMIC

# random configurations may leave the joint limits on purpose: FK must still be right
pytestmark = pytest.mark.filterwarnings("ignore:.*outside the joint limits")

ZOO = [n for n in models.names() if n != "planar"] + ["planar"]
SCALE = {"m": 1.0, "mm": 1e-3}


def _zoo(name):
    return models.planar(3) if name == "planar" else getattr(models, name)()


def _in_m(robot, q):
    """The URDF copy is in m: prismatic joint values scale with the unit."""
    return np.where(robot.revolute, q, q * SCALE[robot.unit])


def _random_q(robot, rng, count=30):
    lim = np.where(np.isfinite(robot.qlim), robot.qlim, [[-np.pi, np.pi]])
    return rng.uniform(lim[:, 0], lim[:, 1], size=(count, robot.n))


@pytest.mark.parametrize("name", ZOO)
def test_zoo_dh_to_urdf_and_back_preserves_fk(name, rng):
    robot = _zoo(name)
    back = from_urdf_string(to_urdf_string(robot))
    assert back.joint_names == robot.joint_names and back.unit == "m"
    q = _random_q(robot, rng)
    T, T_back = robot.fk(q), back.fk(_in_m(robot, q))
    T[..., :3, 3] *= SCALE[robot.unit]
    np.testing.assert_allclose(T_back, T, atol=1e-12)
    lim = robot.qlim.copy()
    lim[~robot.revolute] *= SCALE[robot.unit]
    np.testing.assert_allclose(back.qlim, lim, atol=1e-12)


def test_to_urdf_writes_a_file_and_the_method_delegates(tmp_path, rng):
    robot = models.stanford()
    to_urdf(robot, tmp_path / "a.urdf")
    robot.to_urdf(tmp_path / "b.urdf")
    assert (tmp_path / "a.urdf").read_text() == (tmp_path / "b.urdf").read_text()
    back = load_urdf(tmp_path / "a.urdf")
    q = _random_q(robot, rng)
    np.testing.assert_allclose(back.fk(q), robot.fk(q), atol=1e-12)
    assert 'type="prismatic"' in (tmp_path / "a.urdf").read_text()


def test_base_and_tool_become_fixed_joints_and_unlimited_joints_continuous(rng):
    base = se3.from_rt(so3.from_rpy([0.3, -0.2, 1.1]), [0.1, 0.2, 0.3])
    tool = se3.from_rt(so3.from_rpy([1.0, 0.5, -0.4]), [0.0, 0.0, 0.05])
    robot = SerialRobot([Link(a=0.3, alpha=0.4, d=0.1), Link(d=0.2, joint="prismatic", qlim=(0, 1))],
                        base=base, tool=tool, unit="mm")
    text = to_urdf_string(robot)
    assert '<link name="world"' in text and '<link name="tool0"' in text and 'type="continuous"' in text
    back = from_urdf_string(text)
    q = np.array([0.7, 0.4])
    T = robot.fk(q)
    T[:3, 3] /= 1000
    np.testing.assert_allclose(back.fk([0.7, 0.4e-3]), T, atol=1e-12)


def test_one_sided_and_missing_limits_round_trip():
    robot = SerialRobot([Link(qlim=(-np.inf, 2.0)), Link(joint="prismatic", qlim=(0.5, np.inf)),
                         Link(joint="prismatic"), Link()])
    text = to_urdf_string(robot)
    assert 'lower="-inf" upper="2"' in text and text.count('type="continuous"') == 1
    np.testing.assert_array_equal(from_urdf_string(text).qlim, robot.qlim)


@pytest.mark.parametrize("k", range(0, 14, 2))
def test_origins_near_gimbal_lock_are_written_exactly(k):
    for pitch in (np.pi / 2 - 10.0 ** -k, -np.pi / 2 + 10.0 ** -k, np.pi / 2):
        base = se3.from_rt(so3.from_rpy([0.7, pitch, -2.0]), [1, 2, 3])
        robot = SerialRobot([Link(a=1.0)], base=base)
        back = from_urdf_string(to_urdf_string(robot))
        np.testing.assert_allclose(back.fk([0.3]), robot.fk([0.3]), atol=1e-14)


def test_mimic_joints_are_written_as_mimic(rng):
    robot = from_urdf_string(MIMIC)
    text = to_urdf_string(robot)
    assert '<mimic joint="j1" multiplier="2"' in text
    back = from_urdf_string(text)
    assert back.joint_names == robot.joint_names
    q = _random_q(robot, rng)
    np.testing.assert_allclose(back.fk(q), robot.fk(q), atol=1e-12)


def test_reversed_chains_are_written_with_flipped_axes(urdf_dir, rng):
    up = load_urdf(urdf_dir / "ur5_robot.urdf", base="tool0", tip="base_link")
    back = from_urdf_string(to_urdf_string(up))
    q = _random_q(up, rng)
    np.testing.assert_allclose(back.fk(q), up.fk(q), atol=1e-12)


def _chain(coupling, m=2):
    eye = np.tile(np.eye(4), (m, 1, 1))
    return Chain(base=np.eye(4), pre=eye, axis=np.tile([0.0, 0, 1], (m, 1)), prismatic=np.zeros(m, bool),
                 qoffset=np.zeros(m), post=eye, tool=np.eye(4), coupling=np.array(coupling, dtype=float))


def test_export_errors():
    with pytest.raises(ValueError, match=r"joint motion 1 depends on several variables \(q1, q2\)"):
        to_urdf_string(SerialRobot.from_chain(_chain([[1, 1], [0, 1]])))
    with pytest.raises(ValueError, match=r"joint 'q1' drives no joint motion with multiplier 1"):
        to_urdf_string(SerialRobot.from_chain(_chain([[2.0], [0.0]])))
    with pytest.raises(TypeError, match=r"`robot` must be a kinchain.SerialRobot; got str"):
        to_urdf_string("panda")


# -- URDF -> DH -----------------------------------------------------------------------
URDFS = [("panda.urdf", None, "panda_link8"), ("panda.urdf", None, "panda_hand_tcp"),
         ("panda.urdf", None, "panda_rightfinger"), ("ur5_robot.urdf", None, "tool0"),
         ("ur10_robot.urdf", "base", "ee_link"), ("ur10_robot.urdf", "tool0", "world"),
         ("double_pendulum.urdf", None, None)]


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("fname, base, tip", URDFS)
def test_urdf_to_dh_preserves_fk(urdf_dir, rng, fname, base, tip, convention):
    robot = load_urdf(urdf_dir / fname, base=base, tip=tip)
    dh = SerialRobot.from_chain_dh(robot, convention)
    assert dh.convention == convention and dh.links is not None
    assert dh.joint_names == robot.joint_names
    # values within 1e-9 of a whole degree / round length are snapped to it (docs/urdf.md#dh): the UR files
    # round pi/2 to 1.57079632679 and 2 pi to 6.28318530718 (5e-12 rad), so their tables agree to 1e-10 only
    ur = fname.startswith("ur")
    np.testing.assert_allclose(dh.qlim, robot.qlim, rtol=0, atol=1e-11 if ur else 0.0)
    q = _random_q(robot, rng, 50)
    np.testing.assert_allclose(dh.fk(q), robot.fk(q), atol=1e-10 if ur else 1e-12)


def _table(robot):
    return np.array([[lk.a, lk.alpha, lk.d, lk.theta + lk.offset] for lk in robot.links])


def test_ur5_urdf_gives_the_published_standard_dh_table(urdf_dir):
    robot = load_urdf(urdf_dir / "ur5_robot.urdf", base="base", tip="tool0")
    dh = chain_to_dh(robot, "standard")
    np.testing.assert_allclose(_table(dh), _table(models.ur5()), atol=1e-10)
    np.testing.assert_allclose(dh.chain.base, np.eye(4), atol=1e-10)
    np.testing.assert_allclose(dh.chain.tool, np.eye(4), atol=1e-10)


def test_panda_urdf_gives_the_published_modified_dh_table(urdf_dir):
    dh = chain_to_dh(load_urdf(urdf_dir / "panda.urdf", tip="panda_link8"), "modified")
    np.testing.assert_allclose(_table(dh), _table(models.panda()), atol=1e-12)
    np.testing.assert_allclose(dh.chain.tool, models.panda().chain.tool, atol=1e-12)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("name", ZOO)
def test_zoo_dh_to_dh_preserves_fk(name, convention, rng):
    robot = _zoo(name)
    dh = chain_to_dh(robot, convention)
    q = _random_q(robot, rng)
    scale = SCALE[robot.unit]
    np.testing.assert_allclose(dh.fk(q)[..., :3, 3] * scale, robot.fk(q)[..., :3, 3] * scale, atol=1e-12)
    np.testing.assert_allclose(dh.fk(q)[..., :3, :3], robot.fk(q)[..., :3, :3], atol=1e-12)


def _random_pose(rng):
    return se3.from_rt(so3.from_rotvec(rng.normal(size=3)), rng.normal(size=3))


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_random_chains_have_exact_dh_descriptions(seed, convention):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 8))
    axis = rng.normal(size=(m, 3))
    pre = np.stack([_random_pose(rng) for _ in range(m)])
    post = np.stack([_random_pose(rng) for _ in range(m)])
    if seed % 3 == 1:    # degenerate geometry: parallel, coincident and intersecting axes
        axis[:] = [0, 0, 1]
        pre[:, :3, :3] = np.eye(3)
        post[:, :3, :3] = np.eye(3)
        pre[::2, :3, 3] = 0.0
        post[:, :3, 3] = 0.0
    chain = Chain(base=_random_pose(rng), pre=pre, axis=axis / np.linalg.norm(axis, axis=1, keepdims=True),
                  prismatic=rng.random(m) < 0.3, qoffset=rng.normal(size=m), post=post, tool=_random_pose(rng))
    robot = SerialRobot.from_chain(chain)
    dh = chain_to_dh(chain, convention)
    q = rng.uniform(-3, 3, size=(20, m))
    np.testing.assert_allclose(dh.fk(q), robot.fk(q), atol=1e-11)


def test_constant_joint_motions_stay_in_the_links(rng):
    chain = _chain([[1.0], [0.0]])
    chain = Chain(base=chain.base, pre=np.stack([se3.transl([0.3, 0, 0]), se3.rotx(0.5)]), axis=[[0, 0, 1], [0, 1, 0]],
                  prismatic=[False, False], qoffset=[0.0, 0.7], post=chain.post, tool=se3.transl([0, 0, 0.2]),
                  coupling=chain.coupling)
    q = rng.uniform(-3, 3, size=(10, 1))
    np.testing.assert_allclose(chain_to_dh(chain).fk(q), SerialRobot.from_chain(chain).fk(q), atol=1e-12)


def test_a_too_coarse_tol_is_caught_by_the_fk_check():
    with pytest.raises(ValueError, match=r"no exact standard DH description found \(FK differs by"):
        chain_to_dh(models.puma560(), tol=0.5)


def test_dh_errors_name_the_joints():
    with pytest.raises(ValueError, match=r"joint 'j1' drives 2 joint motions \(mimic coupling\)"):
        chain_to_dh(from_urdf_string(MIMIC))
    with pytest.raises(ValueError, match=r"joint pair 'q1'/'q2': one joint motion follows both"):
        chain_to_dh(_chain([[1, 1], [0, 0]]))
    with pytest.raises(ValueError, match=r"joint 'q1' moves with multiplier 2"):
        chain_to_dh(_chain([[2, 0], [0, 1]]))
    with pytest.raises(ValueError, match=r"joint pair 'q1'/'q2': variables are not in chain order"):
        chain_to_dh(_chain([[0, 1], [1, 0]]))
    with pytest.raises(ValueError, match=r"`convention` must be 'standard' or 'modified'; got 'mdh'"):
        chain_to_dh(models.ur5(), "mdh")
    with pytest.raises(TypeError, match=r"`robot_or_chain` must be a SerialRobot or a Chain; got list"):
        chain_to_dh([1, 2])
    with pytest.raises(ValueError, match=r"`tol` must be finite and > 0"):
        chain_to_dh(models.ur5(), tol=-1.0)


def test_iiwa_dh_table_has_no_rounding_noise(urdf_dir, rng, tmp_path):
    """The file rounds pi/2 to 11 digits; extraction noise (2e-13 offsets, 1e-12 d) must not reach the table."""
    from kinchain import load_robot
    from kinchain.cli import main

    robot = load_robot(urdf_dir / "kuka_iiwa.urdf")
    for convention in ("standard", "modified"):
        dh = chain_to_dh(robot, convention)
        for lk in dh.links:
            assert lk.a == 0.0 and lk.theta == 0.0 and lk.offset == 0.0
            assert lk.alpha in (0.0, math.pi / 2, -math.pi / 2)
            assert lk.d in (0.0, 0.36, 0.42, 0.4, 0.081)
        np.testing.assert_array_equal(np.rad2deg(dh.qlim).round(9), [[-170, 170], [-120, 120]] * 3 + [[-175, 175]])
    out = tmp_path / "iiwa.yaml"
    assert main(["convert", str(urdf_dir / "kuka_iiwa.urdf"), str(out)]) == 0
    text = out.read_text()
    assert "angles: deg" in text and "e-" not in text and "1.5707" not in text, text
    assert "{a: 0, alpha: -90, d: 0.36, theta: 0, joint: revolute, qlim: [-170, 170], name: lbr_iiwa_joint_1}" in text
    back = load_robot(out)
    q = _random_q(robot, rng, 50)
    np.testing.assert_allclose(back.fk(q), robot.fk(q), atol=1e-10)   # the file's own pi/2 rounding: 5e-12 rad
