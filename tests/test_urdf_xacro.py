"""xacro files through the PyPI xacro package: compared with the same robot expanded by hand.

tests/data/urdf/xacro/arm_description/urdf/arm.urdf.xacro uses properties,
math (``${2 * base_height + 0.05}``, ``radians()``, ``pi``), xacro args, a
macro with parameters, a default and a block parameter, and includes that
macro from a second package through ``$(find parts_description)``;
arm_expanded.urdf is its expansion written by hand.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from kinchain import load_robot
from kinchain.io import expand_xacro
from kinchain.io.urdf import URDFError

pytest.importorskip("xacro")   # the `xacro` extra (part of `test`)


@pytest.fixture
def xdir(urdf_dir):
    return urdf_dir / "xacro"


def _xacro(xdir):
    return xdir / "arm_description" / "urdf" / "arm.urdf.xacro"


def test_expansion_equals_the_hand_expanded_urdf(xdir, rng):
    pkgs = [xdir / "parts"]
    robot = load_robot(_xacro(xdir), xacro_args={"prefix": "left_", "reach": 0.5}, package_dirs=pkgs)
    hand = load_robot(xdir / "arm_expanded.urdf", package_dirs=pkgs)
    assert robot.name == hand.name == "xarm"
    assert robot.joint_names == hand.joint_names == ("left_turret_joint", "left_upper_joint", "left_fore_joint")
    np.testing.assert_array_equal(robot.qlim, hand.qlim)
    np.testing.assert_allclose(robot.qlim[1:], np.deg2rad([[-90, 90], [-135, 135]]), rtol=0, atol=1e-15)
    q = robot.random_q(30, rng=rng)
    np.testing.assert_allclose(robot.fk_all(q), hand.fk_all(q), atol=1e-15)
    assert robot.visuals == hand.visuals                     # geometry, sizes, colours, resolved meshes


def test_xacro_defaults_apply_without_args(xdir, rng):
    robot = load_robot(_xacro(xdir), package_dirs=[xdir / "parts"])
    assert robot.joint_names == ("turret_joint", "upper_joint", "fore_joint")
    # reach defaults to 0.4: the tool sits 0.25 + 0.05 + 0.55 + 0.4 above the base when stretched
    np.testing.assert_allclose(robot.fk(np.zeros(3))[:3, 3], [0, 0, 1.25], atol=1e-15)


def test_find_through_ros_package_path(xdir, monkeypatch):
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(xdir / "parts"))
    text = expand_xacro(_xacro(xdir), {"prefix": "r_"})
    assert 'name="r_upper_joint"' in text and "${" not in text


def test_missing_package_is_one_clear_error(xdir, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    with pytest.raises(URDFError, match=r"arm.urdf.xacro: \$\(find parts_description\): package "
                                        r"'parts_description' not found in `package_dirs` or ROS_PACKAGE_PATH "
                                        r"\(searched: .*arm_description\)"):
        load_robot(_xacro(xdir), package_dirs=[xdir / "arm_description"])


def test_xacro_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.xacro"
    bad.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="${undefined_name}"/></robot>')
    with pytest.raises(URDFError, match=r"bad.xacro: xacro failed: .*undefined_name"):
        load_robot(bad)


def test_without_the_xacro_package_the_error_names_the_extra(xdir, monkeypatch):
    monkeypatch.setitem(sys.modules, "xacro", None)
    with pytest.raises(ImportError, match=r'arm.urdf.xacro: expanding xacro files needs the xacro package; '
                                          r'install it with `pip install "kinchain\[xacro\]"`'):
        load_robot(_xacro(xdir))


def test_xacro_args_are_for_xacro_files_only(urdf_dir):
    with pytest.raises(TypeError, match=r"panda.urdf: `xacro_args` apply to .xacro files only"):
        load_robot(urdf_dir / "panda.urdf", tip="panda_link8", xacro_args={"a": "1"})
