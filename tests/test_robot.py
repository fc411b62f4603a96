"""SerialRobot: description, limits, random configurations, degrees, errors."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import warnings

import numpy as np
import pytest

from kinchain import Link, SerialRobot, se3
from kinchain.robot.chain import Chain
from kinchain.robot.serial import JointLimitWarning


def rrp():
    return SerialRobot([Link(a=1.0, qlim=(-1.0, 2.0), name="shoulder"), Link(a=0.5, alpha=math.pi / 2),
                        Link(joint="prismatic", qlim=(0.0, 0.3), d=0.1)],
                       name="rrp", unit="m", configs={"home": [0, 0, 0], "up": [0.5, 0.0, 0.2]})


def test_description():
    r = rrp()
    assert r.n == 3 and r.name == "rrp" and r.unit == "m" and r.convention == "standard"
    assert r.joint_names == ("shoulder", "q2", "q3")
    np.testing.assert_array_equal(r.qlim, [[-1, 2], [-np.inf, np.inf], [0, 0.3]])
    np.testing.assert_array_equal(r.revolute, [True, True, False])
    assert r.links[2].joint == "prismatic" and len(r.links) == 3
    assert set(r.configs) == {"home", "up"}
    assert repr(r) == "SerialRobot(name='rrp', n=3, standard DH, unit='m')"


def test_robot_is_frozen_and_read_only():
    r = rrp()
    with pytest.raises(AttributeError, match="SerialRobot is frozen; cannot set 'name'"):
        r.name = "other"
    with pytest.raises(ValueError, match="read-only"):
        r.qlim[0, 0] = 5.0
    with pytest.raises(TypeError, match="does not support item assignment"):
        r.configs["new"] = np.zeros(3)


def test_prismatic_joint_moves_along_z_by_q_plus_offset():
    r = SerialRobot([Link(joint="prismatic", d=0.2, offset=0.05, theta=math.pi / 2)])
    T = r.fk([0.1])
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.35], atol=1e-15)
    np.testing.assert_allclose(T[:3, :3], se3.rotz(math.pi / 2)[:3, :3], atol=1e-15)


def test_revolute_offset_adds_to_theta(rng):
    q = rng.uniform(-1, 1, size=(5, 2))
    with_offset = SerialRobot([Link(a=1.0, offset=0.3), Link(a=1.0)])
    shifted = SerialRobot([Link(a=1.0), Link(a=1.0)])
    np.testing.assert_allclose(with_offset.fk(q), shifted.fk(q + [0.3, 0.0]), atol=1e-14)


def test_degrees_convert_revolute_entries_only(rng):
    r = rrp()
    q = np.array([30.0, -45.0, 0.2])
    np.testing.assert_allclose(r.fk(q, degrees=True), r.fk([math.radians(30), math.radians(-45), 0.2]), atol=1e-15)
    np.testing.assert_allclose(r.fk_all(q, degrees=True)[-1], r.fk(q, degrees=True), atol=1e-15)
    assert r.within_limits(q, degrees=True) and not r.within_limits(q)


def test_within_limits_batch_tol_and_nan():
    r = rrp()
    q = np.array([[[0.0, 9.0, 0.1], [2.0, 0.0, 0.3]], [[2.01, 0.0, 0.1], [0.0, 0.0, np.nan]]])
    np.testing.assert_array_equal(r.within_limits(q), [[True, True], [False, False]])
    np.testing.assert_array_equal(r.within_limits(q, tol=0.02), [[True, True], [True, False]])
    assert r.within_limits([0.0, 0.0, 0.0]) is True


def test_random_q_stays_within_limits_and_is_reproducible():
    r = rrp()
    q = r.random_q(2000, rng=3)
    assert q.shape == (2000, 3) and r.within_limits(q).all()
    # unlimited revolute joint 2 spans [-pi, pi]; limited ones fill their range
    assert q[:, 1].min() < -3.0 and q[:, 1].max() > 3.0
    assert q[:, 0].min() < -0.95 and q[:, 0].max() > 1.95
    np.testing.assert_array_equal(q, r.random_q(2000, rng=np.random.default_rng(3)))
    assert r.random_q((4, 5), rng=0).shape == (4, 5, 3)


def test_random_q_without_count_is_one_configuration(puma):
    """API: count None -> one configuration (n,), the same draw as the first row of count 1."""
    q = puma.random_q(rng=7)
    assert q.shape == (6,) and bool(puma.within_limits(q))
    np.testing.assert_array_equal(q, puma.random_q(1, rng=7)[0])
    assert puma.random_q(None, rng=1).shape == (6,)


def test_random_q_one_sided_revolute_limit_spans_two_pi():
    r = SerialRobot([Link(a=1.0, qlim=(0.5, np.inf))])
    q = r.random_q(5000, rng=0)
    assert q.min() >= 0.5 and q.max() <= 0.5 + 2 * np.pi and q.max() > 0.5 + 2 * np.pi - 0.01


def test_random_q_needs_limits_for_prismatic_joints():
    r = SerialRobot([Link(a=1.0), Link(joint="prismatic", name="slide")])
    with pytest.raises(ValueError, match=r"random_q needs finite `qlim` for prismatic joints; slide unlimited"):
        r.random_q(3)


@pytest.mark.parametrize("count", [-1, 2.5, True, (2, -3)])
def test_random_q_count_is_checked(count):
    with pytest.raises(ValueError, match=r"`count` must be a non-negative int or a tuple of them"):
        rrp().random_q(count)


def test_fk_outside_limits_warns_at_the_caller():
    r = rrp()
    with pytest.warns(JointLimitWarning, match=r"`q` is outside the joint limits `qlim` of rrp") as rec:
        T = r.fk([3.0, 0.0, 0.1])
    assert rec[0].filename == __file__
    free = SerialRobot([dataclasses.replace(lk, qlim=None) for lk in r.links])
    np.testing.assert_allclose(T, free.fk([3.0, 0.0, 0.1]), atol=1e-15)
    with pytest.warns(JointLimitWarning):
        r.fk_all([[0.0, 0.0, 0.1], [0.0, 0.0, 0.5]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.fk([2.0, 100.0, 0.3])  # on the limits (and unlimited joint 2): no warning


@pytest.mark.parametrize("method", ["fk", "fk_all", "within_limits"])
def test_wrong_q_length(method):
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 3\); got \(2,\)"):
        getattr(rrp(), method)([0.0, 0.0])
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 3\); got \(5, 4\)"):
        getattr(rrp(), method)(np.zeros((5, 4)))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_q(bad):
    r = rrp()
    with pytest.raises(ValueError, match=r"`q` must be finite; got 1 NaN or inf value\(s\)"):
        r.fk(np.array([0.0, bad, 0.1]))
    with pytest.raises(ValueError, match=r"`q` must be finite; got 2 NaN or inf value\(s\)"):
        r.fk_all([[0.0, bad, 0.1], [bad, 0.0, 0.1]])


def test_q_type_errors():
    with pytest.raises(TypeError, match=r"`q` must be array_like of numbers; got str"):
        rrp().fk("0 0 0")
    with pytest.raises(TypeError, match=r"`degrees` must be True or False; got str"):
        rrp().fk([0, 0, 0], degrees="yes")
    with pytest.raises(ValueError, match=r"`tol` must be finite and >= 0; got -0.1"):
        rrp().within_limits([0, 0, 0], tol=-0.1)


def test_single_joint_robot_accepts_a_scalar():
    r = SerialRobot([Link(a=2.0)])
    np.testing.assert_allclose(r.fk(math.pi / 2)[:3, 3], [0, 2, 0], atol=1e-15)


def test_from_chain_with_coupling_reports_joint_kinds(rng):
    """Two motions driven by one variable (a mimic joint): q1 turns both, q2 slides."""
    eye = np.tile(np.eye(4), (3, 1, 1))
    post = eye.copy()
    post[:, 0, 3] = 1.0
    chain = Chain(base=np.eye(4), pre=eye, axis=np.tile([0.0, 0.0, 1.0], (3, 1)),
                  prismatic=np.array([False, False, True]), qoffset=np.zeros(3), post=post, tool=np.eye(4),
                  coupling=np.array([[1.0, 0.0], [2.0, 0.0], [0.0, 1.0]]))
    r = SerialRobot.from_chain(chain, joint_names=["turn", "slide"], qlim=[[-1, 1], [0, 1]])
    assert r.n == 2 and r.links is None and r.convention is None
    np.testing.assert_array_equal(r.revolute, [True, False])
    q = np.array([0.3, 0.2])
    # planar: link 1 at angle 0.3, link 2 at 0.3 + 0.6; the slider adds 0.2 along z
    x = math.cos(0.3) + math.cos(0.9) + math.cos(0.9)
    y = math.sin(0.3) + math.sin(0.9) + math.sin(0.9)
    np.testing.assert_allclose(r.fk(q)[:3, 3], [x, y, 0.2], atol=1e-14)
    assert r.fk_all(q).shape == (4, 4, 4)
    with pytest.raises(ValueError, match=r"`qlim` must have shape \(2, 2\); got \(3, 2\)"):
        SerialRobot.from_chain(chain, qlim=np.zeros((3, 2)))


def test_constructor_errors():
    with pytest.raises(ValueError, match=r"`links` must hold at least one Link; got none"):
        SerialRobot([])
    with pytest.raises(TypeError, match=r"`links\[1\]` must be a kinchain.Link; got dict"):
        SerialRobot([Link(), {"a": 1}])
    with pytest.raises(ValueError, match=r"`convention` must be 'standard' or 'modified'; got 'mdh'"):
        SerialRobot([Link()], convention="mdh")
    with pytest.raises(ValueError, match=r"`unit` must be 'm', 'mm', 'cm', 'in' or 'ft'; got 'furlong'"):
        SerialRobot([Link()], unit="furlong")
    with pytest.raises(ValueError, match=r"`tool` must be a rigid transform"):
        SerialRobot([Link()], tool=2 * np.eye(4))
    with pytest.raises(ValueError, match=r"`configs\['home'\]` must have shape \(\.\.\., 1\); got \(2,\)"):
        SerialRobot([Link()], configs={"home": [0, 0]})
    with pytest.raises(ValueError, match=r"`joint_names` must be 2 distinct names"):
        SerialRobot([Link(name="j"), Link(name="j")])


def test_pickle_and_copy_rebuild_an_equal_robot(rng):
    r = rrp()
    q = r.random_q(5, rng=rng)
    for clone in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r), copy.copy(r)):
        assert clone.joint_names == r.joint_names and clone.name == "rrp" and clone.links == r.links
        np.testing.assert_array_equal(clone.qlim, r.qlim)
        np.testing.assert_array_equal(clone.configs["up"], r.configs["up"])
        np.testing.assert_array_equal(clone.fk(q), r.fk(q))
        assert not clone.chain.pre.flags.writeable
