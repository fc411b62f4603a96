"""DH table files: the documented format, exact round trips, and one clear error per malformation."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

import kinchain
from kinchain import io, models, se3
from kinchain.robot.chain import chain_from_dh
from kinchain.robot.link import Link
from kinchain.robot.serial import SerialRobot

LECTURE_YAML = """\
name: lecture_arm
convention: standard      # or modified
unit: mm
angles: deg               # or rad; applies to alpha, theta, offset and revolute limits
links:
  - {a: 20,  alpha: -90, d: 100, theta: 0, joint: revolute, qlim: [-180, 180]}
  - {a: 160, alpha: 0,   d: 0,   theta: 0, joint: revolute}
  - {a: 0,   alpha: 90,  d: 28,  theta: 0, joint: revolute}
  - {a: 0,   alpha: 0,   d: 250, theta: 0, joint: revolute}
configs: {home: [0, 0, 0, 0], shown: [0, -90, 0, 0]}
"""


def _zoo():
    return [models.planar(3) if n == "planar" else getattr(models, n)() for n in models.names()]


def assert_identical(a: SerialRobot, b: SerialRobot):
    assert a.links == b.links
    assert (a.name, a.unit, a.convention, a.joint_names) == (b.name, b.unit, b.convention, b.joint_names)
    np.testing.assert_array_equal(a.qlim, b.qlim)
    assert a.configs.keys() == b.configs.keys()
    for k in a.configs:
        np.testing.assert_array_equal(a.configs[k], b.configs[k])
    np.testing.assert_array_equal(a.chain.base, b.chain.base)
    np.testing.assert_array_equal(a.chain.tool, b.chain.tool)


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_api_example_file_reproduces_lecture(tmp_path, lecture):
    arm = kinchain.load_robot(_write(tmp_path, "lecture.yaml", LECTURE_YAML))
    assert (arm.name, arm.unit, arm.convention, arm.n) == ("lecture_arm", "mm", "standard", 4)
    np.testing.assert_allclose(arm.qlim[0], np.deg2rad([-180, 180]))
    assert np.isinf(arm.qlim[1]).all()
    np.testing.assert_allclose(arm.configs["shown"], np.deg2rad([0, -90, 0, 0]))
    for case in lecture["toy_arm"]["cases"]:
        np.testing.assert_allclose(arm.fk(case["q"], degrees=True), case["T"], atol=5.01e-5)   # 4 decimals


def test_json_file_same_as_yaml(tmp_path):
    import yaml

    data = yaml.safe_load(LECTURE_YAML)
    a = io.load_robot(_write(tmp_path, "a.json", json.dumps(data)))
    b = io.load_robot(_write(tmp_path, "b.yml", LECTURE_YAML))
    assert_identical(a, b)


@pytest.mark.parametrize("ext", [".yaml", ".json"])
@pytest.mark.parametrize("robot", _zoo(), ids=lambda r: r.name)
def test_zoo_round_trip_is_identical(tmp_path, robot, ext):
    path = robot.save(tmp_path / f"{robot.name}{ext}")
    back = io.load_robot(path)
    assert_identical(robot, back)
    q = robot.configs["home"]
    np.testing.assert_array_equal(back.fk(q), robot.fk(q))


def _odd_robot():
    links = [Link(a=0.1, alpha=0.3, d=0.2, theta=0.1, offset=0.05, qlim=(-1.0, np.inf), name="waist"),
             Link(a=-0.2, alpha=-0.7, theta=0.4, d=0.02, joint="prismatic", offset=0.01, qlim=(0.0, 0.5)),
             Link(a=1e-5, alpha=1.0, d=2.5e20, qlim=None, name="tip")]
    base = se3.from_rt(se3.rotz(0.3)[:3, :3], [1.0, 2.0, 3.0])
    tool = se3.transl([0.0, 0.0, 0.107]) @ se3.rotx(0.2)
    return SerialRobot(links, convention="modified", base=base, tool=tool, name="odd arm: #1",
                       unit="cm", configs={"a b": [0.1, 0.2, 0.3], "yes": [0, 0, 0]})


@pytest.mark.parametrize("ext", [".yaml", ".json"])
@pytest.mark.parametrize("angles", [None, "rad", "deg"])
def test_odd_robot_round_trip(tmp_path, ext, angles):
    robot = _odd_robot()
    back = io.load_robot(io.save_robot(robot, tmp_path / f"odd{ext}", angles=angles))
    if angles == "deg":   # forced degrees for angles that are not exact in deg: equal to 1 ulp-ish
        np.testing.assert_allclose(back.fk([0.2, 0.1, 0.3]), robot.fk([0.2, 0.1, 0.3]), atol=1e-12)
        assert back.links[0].qlim[1] == np.inf
    else:
        assert_identical(robot, back)
    assert io.robot_to_dict(robot)["angles"] == "rad"


def test_yaml_output_looks_like_the_docs(tmp_path):
    text = models.lecture_arm().save(tmp_path / "arm.yaml").read_text()
    assert "angles: deg" in text
    assert "  - {a: 20, alpha: -90, d: 100, theta: 0, joint: revolute, qlim: [-180, 180]}" in text
    assert "  shown: [0, -90, 0, 0]" in text


def test_numeric_text_accepted(tmp_path):
    # YAML 1.1 reads 1e-3 (no dot) as text; the reader takes it as the number it spells
    text = LECTURE_YAML.replace("a: 20,", "a: 2e1,")
    arm = io.load_robot(_write(tmp_path, "arm.yaml", text))
    assert arm.links[0].a == 20.0


def test_from_dh_table(lecture):
    rows = [dict(a=r["a"], alpha=r["alpha"], d=r["d"], theta=0, joint="revolute") for r in lecture["toy_arm"]["dh"]]
    arm = SerialRobot.from_dh_table(rows, angles="deg", unit="mm")
    np.testing.assert_allclose(arm.fk([0, -90, 0, 0], degrees=True), lecture["toy_arm"]["cases"][1]["T"], atol=1e-9)
    with pytest.raises(ValueError, match=r"^rows\[1\]: `d` must be a number; got 'x'\.$"):
        SerialRobot.from_dh_table([rows[0], dict(rows[1], d="x")])


def test_prismatic_offset_is_a_length_not_an_angle(tmp_path):
    text = ("name: p\nunit: m\nangles: deg\nlinks:\n"
            "  - {a: 0, alpha: 90, d: 0, theta: 0, joint: prismatic, offset: 0.5, qlim: [0, 1]}\n")
    robot = io.load_robot(_write(tmp_path, "p.yaml", text))
    assert robot.links[0].offset == 0.5 and robot.links[0].qlim == (0.0, 1.0)
    np.testing.assert_allclose(robot.fk([0.25])[:3, 3], [0, 0, 0.75], atol=1e-12)


def test_name_defaults_to_file_stem(tmp_path):
    text = LECTURE_YAML.replace("name: lecture_arm\n", "")
    assert io.load_robot(_write(tmp_path, "my_arm.yaml", text)).name == "my_arm"


BAD = [
    ("links:\n  - {a: 1, alpha: 0, d: 0, joint: revolute}\n",
     r"^arm\.yaml: links\[0\]: missing `theta` \(every row needs a, alpha, d, theta, joint\)\.$"),
    ("links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute}\n"
     "  - {a: 1, alpha: 0, d: 0, theta: 0, joint: rev}\n",
     r"^arm\.yaml: links\[1\]: `joint` must be 'revolute' or 'prismatic'; got 'rev'\.$"),
    ("links:\n  - {a: one, alpha: 0, d: 0, theta: 0, joint: revolute}\n",
     r"^arm\.yaml: links\[0\]: `a` must be a number; got 'one'\.$"),
    ("links:\n  - {a: 1, alpha: 0, d: .nan, theta: 0, joint: revolute}\n",
     r"^arm\.yaml: links\[0\]: `d` must be finite; got nan\.$"),
    ("links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute, qlim: [1]}\n",
     r"^arm\.yaml: links\[0\]: `qlim` must be \[lower, upper\]; got \[1\]\.$"),
    ("links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute, qlim: [1, 0]}\n",
     r"^arm\.yaml: links\[0\]: `qlim` must have lower <= upper; got \[1, 0\]\.$"),
    ("links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute, lenght: 2}\n",
     r"^arm\.yaml: links\[0\]: unknown key 'lenght'; allowed: a, alpha, d, theta, joint, offset, qlim, name, "
     r"vlim, alim, jlim\.$"),
    ("links:\n  - [1, 0, 0, 0]\n", r"^arm\.yaml: links\[0\]: must be a mapping with keys a, alpha, d, theta, joint"),
    ("links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute, name: 3}\n",
     r"^arm\.yaml: links\[0\]: `name` must be a string; got 3\.$"),
    ("links: []\n", r"^arm\.yaml: `links` must be a non-empty list of rows; got \[\]\.$"),
]
HEADER = "name: arm\nconvention: standard\nunit: m\nangles: rad\n"


@pytest.mark.parametrize("body, match", BAD)
def test_malformed_rows(tmp_path, body, match):
    with pytest.raises(ValueError, match=match):
        io.load_robot(_write(tmp_path, "arm.yaml", HEADER + body))


ROW = "links:\n  - {a: 1, alpha: 0, d: 0, theta: 0, joint: revolute}\n"
BAD_TOP = [
    (HEADER.replace("unit: m", "unit: meters") + ROW,
     r"^arm\.yaml: `unit` must be 'm', 'mm', 'cm', 'in' or 'ft'; got 'meters'\.$"),
    (HEADER.replace("angles: rad", "angles: degrees") + ROW,
     r"^arm\.yaml: `angles` must be 'deg' or 'rad'; got 'degrees'\.$"),
    (HEADER.replace("angles: rad\n", "") + ROW, r"^arm\.yaml: missing key `angles`\.$"),
    (HEADER.replace("unit: m\n", "") + ROW, r"^arm\.yaml: missing key `unit`\.$"),
    (HEADER, r"^arm\.yaml: missing key `links`\.$"),
    (HEADER.replace("convention: standard", "convention: mdh") + ROW,
     r"^arm\.yaml: `convention` must be 'standard' or 'modified'; got 'mdh'\.$"),
    (HEADER + ROW + "joints: 1\n", r"^arm\.yaml: unknown key 'joints'; allowed: name, convention, unit"),
    (HEADER + ROW + "configs: {home: [0, 0]}\n",
     r"^arm\.yaml: configs\['home'\]: must be a list of 1 joint values; got \[0, 0\]\.$"),
    (HEADER + ROW + "configs: {home: [x]}\n", r"^arm\.yaml: configs\['home'\]: `q` must be a number; got 'x'\.$"),
    (HEADER + ROW + "configs: [0]\n", r"^arm\.yaml: `configs` must map names to joint lists; got \[0\]\.$"),
    (HEADER + ROW + "base: [[1, 0, 0], [0, 1, 0]]\n", r"^arm\.yaml: `base` must be a 4x4 list of numbers"),
    (HEADER + ROW + "tool: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
     r"^arm\.yaml: `tool` must be a rigid transform"),
    (HEADER.replace("name: arm", "name: [1]") + ROW, r"^arm\.yaml: `name` must be a string; got \[1\]\.$"),
    ("- 1\n- 2\n", r"^arm\.yaml: must hold a mapping with keys name, convention, .*; got list\.$"),
    ("links: [\n", r"^arm\.yaml: not valid YAML: "),
]


@pytest.mark.parametrize("text, match", BAD_TOP)
def test_malformed_files(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        io.load_robot(_write(tmp_path, "arm.yaml", text))


def test_malformed_json(tmp_path):
    with pytest.raises(ValueError, match=r"^arm\.json: not valid JSON: Expecting .* \(line 1, column \d+\)\.$"):
        io.load_robot(_write(tmp_path, "arm.json", '{"links": [}'))


def test_bad_paths_and_arguments(tmp_path):
    with pytest.raises(ValueError, match=r"`path` must end in \.yaml, \.yml, \.json, \.urdf or \.xacro; "
                                         r"got 'arm\.txt'"):
        io.load_robot(tmp_path / "arm.txt")
    with pytest.raises(FileNotFoundError, match=r"missing\.yaml"):
        io.load_robot(tmp_path / "missing.yaml")
    with pytest.raises(TypeError, match=r"load_robot: tip apply to \.urdf and \.xacro files only"):
        io.load_robot(_write(tmp_path, "arm.yaml", LECTURE_YAML), tip="x")
    with pytest.raises(ValueError, match=r"`path` must end in \.yaml, \.yml or \.json; got 'arm\.urdf'"):
        io.save_robot(models.lecture_arm(), tmp_path / "arm.urdf")
    with pytest.raises(ValueError, match=r"`angles` must be 'deg' or 'rad'; got 'grad'"):
        io.save_robot(models.lecture_arm(), tmp_path / "arm.yaml", angles="grad")
    with pytest.raises(TypeError, match=r"`robot` must be a kinchain.SerialRobot; got str"):
        io.save_robot("arm", tmp_path / "arm.yaml")


def test_chain_robot_cannot_be_saved_as_dh(tmp_path):
    chain = chain_from_dh(models.planar(2).links, "standard")
    robot = SerialRobot.from_chain(chain, name="c")
    with pytest.raises(ValueError, match=r"`robot` 'c' was not built from DH rows"):
        robot.save(tmp_path / "c.yaml")


def test_missing_pyyaml_names_the_extra(tmp_path, monkeypatch):
    path = _write(tmp_path, "arm.yaml", LECTURE_YAML)
    monkeypatch.setitem(sys.modules, "yaml", None)
    with pytest.raises(ImportError, match=r"arm\.yaml: reading YAML needs PyYAML; .*kinchain\[files\]"):
        io.load_robot(path)


def test_urdf_dispatch_passes_keywords(tmp_path, monkeypatch):
    seen = {}
    from kinchain.io import urdf as urdf_module
    monkeypatch.setattr(urdf_module, "load_urdf", lambda path, **kw: seen.update(path=path, **kw) or "robot")
    assert io.load_robot(tmp_path / "r.urdf", base="base_link", tip="tool0", package_dirs=["x"]) == "robot"
    assert seen == {"path": tmp_path / "r.urdf", "base": "base_link", "tip": "tool0", "package_dirs": ["x"],
                    "xacro_args": None, "_stacklevel": 3}


def test_urdf_options_on_a_dh_table_are_an_error(tmp_path):
    path = _write(tmp_path, "arm.yaml", LECTURE_YAML)
    with pytest.raises(TypeError, match=r"load_robot: tip, xacro_args apply to \.urdf and \.xacro files only"):
        io.load_robot(path, tip="tool0", xacro_args={"a": "1"})


def test_unknown_extension_lists_the_formats(tmp_path):
    with pytest.raises(ValueError, match=r"must end in \.yaml, \.yml, \.json, \.urdf or \.xacro; got 'r\.sdf'"):
        io.load_robot(tmp_path / "r.sdf")
