"""Joint speed limits on the robot: vlim/alim/jlim, with_limits, URDF, DH tables, MoveIt's joint_limits.yaml."""

from __future__ import annotations

import math
import pickle
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from kinchain import Link, SerialRobot, load_limits, load_robot, models
from kinchain.io import RobotFileError
from kinchain.io.urdf import from_urdf_string, to_urdf_string

PANDA_URDF = "tests/data/mbm/panda/panda.urdf"


def _urdf_velocities(text):
    """joint name -> <limit velocity>, read with ElementTree (independent of kinchain's reader)."""
    root = ET.fromstring(text)
    return {j.get("name"): float(j.find("limit").get("velocity")) for j in root.iter("joint")
            if j.find("limit") is not None and j.find("limit").get("velocity") is not None}


def test_default_limits_are_inf_and_read_only():
    arm = models.planar(3)
    for key in ("vlim", "alim", "jlim"):
        v = getattr(arm, key)
        assert v.shape == (3,) and np.all(np.isinf(v))
        with pytest.raises(ValueError):
            v[0] = 1.0


def test_with_limits_copies_broadcasts_and_keeps_the_rest():
    arm = models.puma560()
    new = arm.with_limits(vlim=2.0, alim=[1, 2, 3, 4, 5, 6], qlim=arm.qlim * 0.5)
    assert np.array_equal(new.vlim, np.full(6, 2.0)) and np.array_equal(new.alim, np.arange(1.0, 7.0))
    assert np.all(np.isinf(new.jlim)) and np.all(np.isinf(arm.vlim))          # the original is untouched
    assert np.array_equal(new.qlim, arm.qlim * 0.5)
    assert [lk.qlim for lk in new.links] == [tuple(q) for q in (arm.qlim * 0.5).tolist()]   # save() sees them
    q = arm.random_q(4, rng=1) * 0.3
    assert np.allclose(new.fk(q), arm.fk(q)) and new.joint_names == arm.joint_names
    again = new.with_limits(jlim=100.0)                                        # None keeps what is there
    assert np.array_equal(again.vlim, new.vlim) and np.array_equal(again.jlim, np.full(6, 100.0))
    back = pickle.loads(pickle.dumps(again))
    for key in ("vlim", "alim", "jlim", "qlim"):
        assert np.array_equal(getattr(back, key), getattr(again, key))


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, [1.0, 2.0], [[1.0] * 6]])
@pytest.mark.parametrize("key", ["vlim", "alim", "jlim"])
def test_bad_limits_are_clear_errors(key, bad):
    with pytest.raises(ValueError, match=f"`{key}`"):
        models.puma560().with_limits(**{key: bad})
    with pytest.raises(ValueError, match=f"`{key}`"):
        SerialRobot([Link(a=1.0)], **{key: bad if np.ndim(bad) == 0 else [0.0]})


def test_zoo_limits_are_the_published_figures():
    panda = models.panda()
    assert np.array_equal(panda.vlim, [2.175] * 4 + [2.61] * 3)
    assert np.array_equal(panda.alim, [15, 7.5, 10, 12.5, 15, 20, 20])
    assert np.array_equal(panda.jlim, [7500, 3750, 5000, 6250, 7500, 10000, 10000])
    assert np.allclose(np.rad2deg(models.ur5().vlim), 180.0)
    assert np.allclose(np.rad2deg(models.ur10().vlim), [120, 120, 180, 180, 180, 180])
    assert np.allclose(np.rad2deg(models.iiwa14().vlim), [85, 85, 100, 75, 130, 135, 135])
    for name in models.names():
        r = getattr(models, name)()
        for key in ("vlim", "alim", "jlim"):
            v = getattr(r, key)
            assert v.shape == (r.n,) and np.all(v > 0), (name, key)


def test_urdf_velocity_read_and_written_back():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        panda = load_robot(PANDA_URDF, tip="panda_link8")
    text = open(PANDA_URDF).read()
    file_v = _urdf_velocities(text)
    assert np.array_equal(panda.vlim, [file_v[n] for n in panda.joint_names])    # read from the file itself
    out = to_urdf_string(panda.with_limits(vlim=[1, 2, 3, 4, 5, 6, 7.5]))
    written = _urdf_velocities(out)
    assert [written[n] for n in panda.joint_names] == [1, 2, 3, 4, 5, 6, 7.5]
    assert np.array_equal(from_urdf_string(out).vlim, [1, 2, 3, 4, 5, 6, 7.5])
    # unknown (inf) is written as 0, and 0 reads back as unknown
    arm = models.planar(2)
    out = to_urdf_string(arm)
    assert set(_urdf_velocities(out).values()) == {0.0}
    assert np.all(np.isinf(from_urdf_string(out).vlim))


def test_urdf_prismatic_velocity_is_converted_with_the_length_unit():
    arm = SerialRobot([Link(a=100.0), Link(joint="prismatic", qlim=(0.0, 300.0))], unit="mm", vlim=[1.0, 250.0])
    out = to_urdf_string(arm)
    assert list(_urdf_velocities(out).values()) == [1.0, 0.25]                     # mm/s -> m/s


def test_urdf_negative_velocity_is_an_error():
    text = '''<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="-2" effort="1"/></joint></robot>'''
    with pytest.raises(ValueError, match="velocity"):
        from_urdf_string(text)


@pytest.mark.parametrize("ext", ["yaml", "json"])
@pytest.mark.parametrize("angles", ["deg", "rad"])
def test_dh_table_round_trip(tmp_path, ext, angles):
    arm = models.ur10().with_limits(alim=np.deg2rad([90, 90, 180, 180, 360, 360]), jlim=np.deg2rad(5000.0))
    back = load_robot(arm.save(tmp_path / f"ur10.{ext}", angles=angles))
    for key in ("vlim", "alim", "jlim"):
        assert np.allclose(getattr(back, key), getattr(arm, key), rtol=1e-15, atol=0), key


def test_dh_table_rates_in_degrees_and_bad_values(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text("name: a\nunit: m\nangles: deg\nlinks:\n"
                    "  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute, vlim: 90}\n"
                    "  - {a: 0, alpha: 0, d: 0, theta: 0, joint: prismatic, qlim: [0, 1], vlim: 0.5, alim: 2}\n")
    arm = load_robot(path)
    assert np.allclose(arm.vlim, [math.pi / 2, 0.5]) and np.allclose(arm.alim, [np.inf, 2.0])
    path.write_text(path.read_text().replace("vlim: 90", "vlim: 0"))
    with pytest.raises(RobotFileError, match=r"links\[0\]: `vlim` must be > 0"):
        load_robot(path)


def test_moveit_joint_limits_yaml(tmp_path):
    panda = models.panda()
    names = panda.joint_names
    rows = [f"  {n}:\n    has_velocity_limits: true\n    max_velocity: {1 + i}\n"
            f"    has_acceleration_limits: {'true' if i % 2 else 'false'}\n    max_acceleration: {10 + i}\n"
            for i, n in enumerate(names)]
    rows.append("  panda_finger_joint1:\n    has_velocity_limits: true\n    max_velocity: 0.1\n")   # not ours
    rows.append(f"  {names[2]}_x:\n    has_velocity_limits: true\n    max_velocity: 0.1\n")
    path = tmp_path / "joint_limits.yaml"
    path.write_text("default_velocity_scaling_factor: 0.1\njoint_limits:\n" + "".join(rows))
    base = panda.with_limits(alim=99.0, jlim=500.0)
    got = load_limits(base, path)
    assert np.array_equal(got.vlim, np.arange(1.0, 8.0))
    assert np.array_equal(got.alim, [np.inf if i % 2 == 0 else 10 + i for i in range(7)])    # false removes
    assert np.array_equal(got.jlim, np.full(7, 500.0))                                       # absent keeps
    path.write_text(f"joint_limits:\n  {names[0]}:\n    has_position_limits: true\n"
                    "    min_position: -1\n    max_position: 0.5\n")
    assert np.array_equal(load_limits(base, path).qlim[0], [-1.0, 0.5])


@pytest.mark.parametrize("body, match", [
    ("joint_limits:\n  q1: {has_velocity_limits: true, max_velocity: 0}\n", "max_velocity` must be > 0"),
    ("joint_limits:\n  q1: {has_velocity_limits: true, max_velocity: .nan}\n", "max_velocity` must be a number"),
    ("joint_limits:\n  q1: {has_velocity_limits: true}\n", "max_velocity` must be a number"),
    ("joint_limits:\n  q1: {has_jerk_limits: 3}\n", "has_jerk_limits"),
    ("joint_limits:\n  other: {has_velocity_limits: true, max_velocity: 1}\n", "names none"),
    ("velocity: 3\n", "joint_limits"),
])
def test_moveit_joint_limits_bad_files(tmp_path, body, match):
    path = tmp_path / "joint_limits.yaml"
    path.write_text(body)
    with pytest.raises(RobotFileError, match=match):
        load_limits(models.planar(2), path)
