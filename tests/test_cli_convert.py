"""``kinchain convert``: DH tables <-> URDF round trips through files, one-line errors."""

from __future__ import annotations

import re

import numpy as np
import pytest

from kinchain import load_robot, models
from kinchain.cli import main
from kinchain.io.urdf import load_urdf

from test_urdf import MIMIC

# random configurations may leave the joint limits on purpose: FK must still be right
pytestmark = pytest.mark.filterwarnings("ignore:.*outside the joint limits")


def _q(robot, rng, count=25):
    return rng.uniform(-2.5, 2.5, size=(count, robot.n))


@pytest.mark.parametrize("ext", [".yaml", ".json"])
@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_urdf_to_dh_table_keeps_fk(urdf_dir, tmp_path, rng, capsys, ext, convention):
    out = tmp_path / f"ur5{ext}"
    status = main(["convert", str(urdf_dir / "ur5_robot.urdf"), str(out), "--tip", "tool0",
                   "--convention", convention])
    assert status == 0
    assert f"{convention} DH table; DH parameters found" in capsys.readouterr().out
    table, urdf = load_robot(out), load_urdf(urdf_dir / "ur5_robot.urdf", tip="tool0")
    assert table.convention == convention and table.joint_names == urdf.joint_names
    q = _q(urdf, rng)
    np.testing.assert_allclose(table.fk(q), urdf.fk(q), atol=1e-12)


def test_dh_table_to_urdf_and_back(tmp_path, rng, capsys):
    yaml_in = models.lecture_arm().save(tmp_path / "arm.yaml")
    assert main(["convert", str(yaml_in), str(tmp_path / "arm.urdf")]) == 0
    assert "lengths converted from mm to m" in capsys.readouterr().out
    assert main(["convert", str(tmp_path / "arm.urdf"), str(tmp_path / "back.json")]) == 0
    arm, back = models.lecture_arm(), load_robot(tmp_path / "back.json")
    q = _q(arm, rng)
    T = arm.fk(q)
    T[..., :3, 3] /= 1000.0
    np.testing.assert_allclose(back.fk(q), T, atol=1e-12)
    assert back.unit == "m" and back.convention == "standard"


def test_model_names_are_accepted_as_input(tmp_path, rng):
    assert main(["convert", "panda", str(tmp_path / "panda.urdf")]) == 0
    q = _q(models.panda(), rng)
    np.testing.assert_allclose(load_urdf(tmp_path / "panda.urdf").fk(q), models.panda().fk(q), atol=1e-12)


def test_table_convention_change(tmp_path, rng):
    models.puma560().save(tmp_path / "puma.yaml")
    assert main(["convert", str(tmp_path / "puma.yaml"), str(tmp_path / "mdh.yaml"),
                 "--convention", "modified", "--angles", "rad"]) == 0
    back = load_robot(tmp_path / "mdh.yaml")
    q = _q(back, rng)
    assert back.convention == "modified"
    np.testing.assert_allclose(back.fk(q), models.puma560().fk(q), atol=1e-12)


@pytest.mark.parametrize("args, match", [
    (["missing.urdf", "x.yaml"], r"robot file 'missing.urdf' does not exist"),
    (["ur5", "x.txt"], r"OUT must end in .yaml, .yml, .json or .urdf; got 'x.txt'"),
    (["robot.stl", "x.urdf"], r"IN must be a .yaml, .yml, .json, .urdf or .xacro file or a model name"),
    (["{d}/panda.urdf", "x.yaml"], r"panda.urdf: link 'panda_link0' has 3 leaf links .*; choose one as "
                                    r".*panda.urdf:TIP \(or .*panda.urdf:BASE:TIP\)\.$"),
    (["{t}/mimic.urdf", "x.yaml"], r"joint 'j1' drives 2 joint motions \(mimic coupling\)"),
    (["{d}/panda.urdf", "x.yaml", "--tip", "nope"], r"panda.urdf: tip link \(FILE:TIP\) 'nope' does not exist"),
    (["{t}/arm.yaml", "x.urdf", "--tip", "a"], r"arm.yaml' is a DH table: base/tip, --package-dir and "
                                                r"--xacro-arg apply to URDF files"),
    (["{t}/bad.urdf", "x.yaml"], r"bad.urdf: joint 'j': origin xyz must be 3 numbers; got '1 2'"),
    (["{t}/arm.urdf.xacro", "x.yaml"], r"arm.urdf.xacro: \$\(find nopkg\): package 'nopkg' not found"),
])
def test_errors_are_one_line_without_traceback(urdf_dir, tmp_path, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    models.lecture_arm().save(tmp_path / "arm.yaml")
    (tmp_path / "arm.urdf.xacro").write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
                                             '<xacro:include filename="$(find nopkg)/arm.xacro"/></robot>')
    (tmp_path / "bad.urdf").write_text('<robot><link name="a"/><link name="b"/><joint name="j" type="fixed">'
                                       '<parent link="a"/><child link="b"/><origin xyz="1 2"/></joint></robot>')
    (tmp_path / "mimic.urdf").write_text(MIMIC)
    argv = ["convert"] + [a.format(d=urdf_dir, t=tmp_path) for a in args]
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("kinchain convert: error: ")
    assert re.search(match, err), err


def test_argument_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["convert", "only_one_argument"])
    assert info.value.code == 2
    assert "error:" in capsys.readouterr().err
