"""Robot files from the shell (issue 17 item 5, issue 21 item 4), through the command line's ``main``
(`kinchain_main`; one real `kinchain fk` process).

The missing-mesh warning at most once, only where meshes are used, naming --package-dir; the
chain's ends in the CLI's FILE.urdf:TIP words; `kinchain convert` reads ROBOT like every command
and takes --xacro-arg.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import load_robot

pytest.importorskip("xacro")   # the `xacro` extra (part of `test`)
pytestmark = pytest.mark.filterwarnings("ignore:.*mesh file\\(s\\) not found")


@pytest.fixture(scope="module")
def arm(data_dir):
    """A URDF whose meshes live in a ROS package (tests/data/urdf/xacro/parts), and that package folder."""
    return data_dir / "urdf" / "xacro" / "arm_expanded.urdf", data_dir / "urdf" / "xacro" / "parts"


def test_missing_meshes_are_not_mentioned_where_no_mesh_is_used(kinchain_cmd, kinchain_main, arm):
    urdf, _ = arm
    res = kinchain_cmd("fk", urdf, "0", "0", "0")      # a real process: nothing else on stderr either
    assert res.returncode == 0 and res.stderr == ""
    assert kinchain_main("show", urdf).stderr == ""


def test_missing_meshes_once_naming_package_dir(kinchain_main, arm, tmp_path):
    urdf, parts = arm
    res = kinchain_main("view", urdf, "-o", tmp_path / "a.html")
    assert res.returncode == 0
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("kinchain: warning: arm_expanded.urdf: 1 mesh file(s) not found "
                               "(package://parts_description/meshes/segment.stl)")
    assert "--package-dir DIR" in lines[0] and "package_dirs" not in lines[0]
    # with the package folder the mesh is found: no warning, and the page carries it
    res = kinchain_main("view", urdf, "--package-dir", parts, "-o", tmp_path / "b.html")
    assert res.returncode == 0 and res.stderr == ""
    assert (tmp_path / "b.html").stat().st_size > (tmp_path / "a.html").stat().st_size


def test_package_dir_on_every_command_that_loads_robots(kinchain_main):
    from kinchain.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    takes_robot = [name for name, p in sub.choices.items() if any(a.dest == "robot" for a in p._actions)]
    assert {"fk", "show", "ik", "traj", "plot", "animate", "view", "workspace"} <= set(takes_robot)
    for name in takes_robot + ["convert"]:
        dests = {a.dest for a in sub.choices[name]._actions}
        assert {"package_dir", "xacro_arg"} <= dests, name


def test_chain_errors_in_the_command_lines_words(kinchain_main, urdf_dir):
    panda = urdf_dir / "panda.urdf"
    res = kinchain_main("fk", panda, "0")
    assert res.returncode == 1 and len(res.stderr.splitlines()) == 1
    err = res.stderr
    assert "`tip`" not in err and "pass" not in err
    assert err.rstrip().endswith(f"; choose one as {panda}:TIP (or {panda}:BASE:TIP).")
    res = kinchain_main("fk", f"{panda}:nope", "0")
    assert res.returncode == 1 and "tip link (FILE:TIP) 'nope' does not exist" in res.stderr
    res = kinchain_main("fk", f"{panda}:nope:panda_hand", "0")
    assert "base link (FILE:BASE:TIP) 'nope' does not exist" in res.stderr
    res = kinchain_main("fk", f"{panda}:panda_hand", "0", "--xacro-arg", "a:=1")
    assert res.returncode == 1
    assert res.stderr.splitlines() == ["kinchain fk: error: panda.urdf: --xacro-arg applies to .xacro files only."]


def test_convert_reads_file_tip_like_every_command(kinchain_main, urdf_dir, tmp_path, rng):
    panda = urdf_dir / "panda.urdf"
    out = tmp_path / "panda.yaml"
    res = kinchain_main("convert", f"{panda}:panda_hand", out)
    assert res.returncode == 0, res.stderr
    # the same warnings as the other commands: none about meshes (convert draws none)
    assert res.stderr == "" and res.stdout.startswith(f"wrote {out}: panda, 7 joints")
    direct = load_robot(panda, tip="panda_hand")
    q = direct.random_q(5, rng=rng)
    np.testing.assert_allclose(load_robot(out).fk(q), direct.fk(q), atol=1e-9)
    both = kinchain_main("convert", f"{panda}:panda_hand", out, "--tip", "panda_link8")
    assert both.returncode == 1 and "give the chain's ends once" in both.stderr


def test_convert_warnings_look_like_the_other_commands(kinchain_main, data_dir, tmp_path):
    wild = sorted((data_dir / "urdf" / "wild").glob("*.urdf"))
    for path in wild:
        fk = kinchain_main("show", path)
        if fk.returncode == 0 and fk.stderr:
            conv = kinchain_main("convert", path, tmp_path / "x.urdf")
            assert conv.returncode == 0
            assert conv.stderr == fk.stderr and conv.stderr.startswith("kinchain: warning: ")
            break
    else:
        pytest.skip("no wild URDF that loads with a warning")


def test_convert_xacro_args(kinchain_main, urdf_dir, tmp_path, rng):
    xacro = urdf_dir / "xacro" / "arm_description" / "urdf" / "arm.urdf.xacro"
    parts = urdf_dir / "xacro" / "parts"
    out = tmp_path / "arm.urdf"
    res = kinchain_main("convert", xacro, out, "--xacro-arg", "prefix:=left_", "--xacro-arg", "reach:=0.5",
                       "--package-dir", parts)
    assert res.returncode == 0, res.stderr
    want = load_robot(xacro, xacro_args={"prefix": "left_", "reach": 0.5}, package_dirs=[parts])
    got = load_robot(out)
    assert got.joint_names == want.joint_names == ("left_turret_joint", "left_upper_joint", "left_fore_joint")
    q = want.random_q(5, rng=rng)
    np.testing.assert_allclose(got.fk(q), want.fk(q), atol=1e-12)
    bad = kinchain_main("convert", xacro, out, "--xacro-arg", "reach=0.5", "--package-dir", parts)
    assert bad.returncode == 1
    assert bad.stderr.splitlines() == ["kinchain convert: error: --xacro-arg must be NAME:=VALUE; got 'reach=0.5'."]
    nopkg = kinchain_main("convert", xacro, out)
    assert nopkg.returncode == 1 and "not found in --package-dir or ROS_PACKAGE_PATH" in nopkg.stderr


def test_collision_fallback_is_mentioned_only_where_collisions_are_checked(kinchain_main, urdf_dir):
    """A URDF without <collision>: its visuals are the collision geometry; `fk` does not care, `collide` says so."""
    pytest.importorskip("kinchain.collision")
    pytest.importorskip("trimesh")
    urdf = urdf_dir / "view_primitives.urdf"              # boxes, cylinders, spheres as visuals only
    assert kinchain_main("fk", urdf, "0", "0", "0").stderr == ""
    res = kinchain_main("collide", urdf, "0", "0", "0")
    assert res.returncode in (0, 1), res.stderr
    lines = [ln for ln in res.stderr.splitlines() if not ln.startswith("kinchain: compiling the Numba")]
    assert lines == ["kinchain: warning: view_primitives.urdf: no <collision> elements: "    # (a cold cache adds
                     "robot.collisions are the <visual> geometry."]                           # the compile notice)
