"""`kinchain collide` and `kinchain srdf` from the command line (issue 18 item 6).

Through ``kinchain.cli.main`` in this process (the `kinchain_main` fixture: exit status, stdout, stderr as
the command prints them), and once through a real `kinchain collide` process (`kinchain_cmd`).

Verdicts are compared with the library (`Scene.colliding_pairs`, both tiers) and with geometry
worked out here (the hand's position from FK, inside a box or not); the generated SRDF with the
MoveIt Setup Assistant's own file for the same robot.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from kinchain import load_robot

collision = pytest.importorskip("kinchain.collision")
pytest.importorskip("trimesh")

FREE = ["0", "-0.3", "0", "-2.2", "0", "2.0", "0.78"]        # MBM's ready pose: free of itself
TABLE = """name: table
world:
  collision_objects:
    - id: table
      header: {frame_id: panda_link0}
      primitives:
        - {type: box, dimensions: [0.6, 1.0, 0.05]}
      primitive_poses:
        - position: {x: 0.6, y: 0.0, z: %(z)s}
          orientation: {x: 0, y: 0, z: 0, w: 1}
"""


@pytest.fixture(scope="module")
def mbm(data_dir):
    return data_dir / "mbm" / "panda"


@pytest.fixture(scope="module")
def panda(mbm):
    with pytest.warns(UserWarning):
        return load_robot(mbm / "panda.urdf", tip="panda_link8", package_dirs=[mbm])


def _words(q):
    return [repr(float(x)) for x in q]


def _robot_args(mbm):
    return [f"{mbm / 'panda.urdf'}:panda_link8", "--package-dir", mbm, "--srdf", mbm / "panda.srdf"]


def _down(panda):
    """A configuration reaching down in front of the robot, and where its hand is (from FK)."""
    q = np.array([0.0, 0.8, 0.0, -1.0, 0.0, 2.0, 0.78])
    frames = panda.fk_all(q)
    hand = next(c for c in panda.collisions if c.link == "panda_hand")
    return q, (frames[hand.frame] @ hand.T_frame_collision)[:3, 3]


def test_free_and_colliding_configurations(kinchain_main, kinchain_cmd, mbm, panda, tmp_path):
    q, hand = _down(panda)
    # a table whose top is 5 cm above the hand's origin: the hand is inside it; 30 cm below: free
    inside, below = tmp_path / "inside.yaml", tmp_path / "below.yaml"
    inside.write_text(TABLE % {"z": repr(float(hand[2]) + 0.025)})
    below.write_text(TABLE % {"z": repr(float(hand[2]) - 0.30)})
    assert 0.3 < hand[0] < 0.9 and abs(hand[1]) < 0.5           # above the table's footprint
    res = kinchain_main("collide", *_robot_args(mbm), *_words(q), "--scene", inside)
    assert res.returncode == 1, res.stderr
    lines = res.stdout.splitlines()
    assert re.fullmatch(r"panda: in collision \(sphere model\): \d+ pair\(s\)", lines[0])
    listed = [tuple(line.split()[:2]) for line in lines[1:]]
    assert ("panda_hand", "table") in listed
    scene = collision.Scene.from_moveit(panda, str(inside), srdf=mbm / "panda.srdf")
    assert sorted(listed) == sorted(scene.colliding_pairs(q, exact=False))
    ok = kinchain_main("collide", *_robot_args(mbm), *_words(q), "--scene", below)
    assert ok.returncode == 0 and ok.stdout.splitlines() == ["panda: free (sphere model, 1 obstacle(s))"]
    free = kinchain_cmd("collide", *_robot_args(mbm), *FREE)     # one real `kinchain collide` process
    assert free.returncode == 0 and free.stdout.startswith("panda: free (sphere model, 0 obstacle(s))")
    # no word about the visual meshes the MBM files leave out: collide uses the collision meshes only
    assert "mesh" not in free.stderr


def test_exact_json_in_degrees(kinchain_main, mbm, panda, tmp_path):
    q, hand = _down(panda)
    inside = tmp_path / "inside.yaml"
    inside.write_text(TABLE % {"z": repr(float(hand[2]) + 0.025)})
    res = kinchain_main("collide", *_robot_args(mbm), *_words(np.rad2deg(q)), "--deg", "--scene", inside,
                       "--exact", "--json")
    assert res.returncode == 1, res.stderr
    doc = json.loads(res.stdout)
    assert doc["degrees"] is True and doc["model"] == "exact" and doc["free"] is False
    np.testing.assert_allclose(doc["q"], np.rad2deg(q), atol=1e-9)
    scene = collision.Scene.from_moveit(panda, str(inside), srdf=mbm / "panda.srdf")
    assert sorted(map(tuple, doc["pairs"])) == sorted(scene.colliding_pairs(q, exact=True))
    assert ["panda_hand", "table"] in doc["pairs"]
    # the hand's origin is 2.5 cm inside the slab: the exact geometry penetrates at least... something
    assert doc["distance"] < 0
    np.testing.assert_allclose(doc["distance"], scene.distance(q), rtol=0, atol=1e-12)


def test_srdf_reproduces_the_setup_assistants_adjacent_pairs(kinchain_main, mbm, tmp_path):
    out = tmp_path / "panda.srdf"
    res = kinchain_main("srdf", f"{mbm / 'panda.urdf'}:panda_link8", "--package-dir", mbm, "--samples", "2000",
                       "-o", out)
    assert res.returncode == 0, res.stderr
    first = res.stdout.splitlines()[0]
    m = re.fullmatch(r"wrote .*panda.srdf: (\d+) link pair\(s\) disabled \((.*)\) from 2,000 samples", first)
    assert m, first
    ours = collision.read_srdf(out)
    assert int(m.group(1)) == len(ours.pairs)
    # MoveIt Setup Assistant's own file for this robot (tests/data/mbm/panda/panda.srdf)
    moveit = ET.parse(mbm / "panda.srdf").getroot()
    adjacent = {tuple(sorted((e.get("link1"), e.get("link2")))) for e in moveit.iter("disable_collisions")
                if e.get("reason") == "Adjacent"}
    assert {p for p, r in ours.pairs.items() if r == "Adjacent"} == adjacent
    counts = {reason: int(count) for count, reason in re.findall(r"(\d+) (\w+)", m.group(2))}
    assert counts == {r: list(ours.pairs.values()).count(r) for r in set(ours.pairs.values())}


@pytest.mark.parametrize("extra, message", [
    (["--scene", "nope.yaml"], r"--scene file 'nope.yaml' does not exist\."),
    (["--srdf", "nope.srdf"], r"--srdf file 'nope.srdf' does not exist\."),
    (["--padding", "-1"], r"--padding must be >= 0; got -1\.0\."),
])
def test_collide_bad_input_one_line(kinchain_main, mbm, tmp_path, extra, message):
    res = kinchain_main("collide", f"{mbm / 'panda.urdf'}:panda_link8", "--package-dir", mbm, *FREE, *extra,
                       cwd=tmp_path)
    assert res.returncode == 1 and res.stdout == ""
    errors = [line for line in res.stderr.splitlines() if not line.startswith("kinchain: warning:")]
    assert len(errors) == 1 and re.fullmatch(r"kinchain collide: error: " + message, errors[0]), res.stderr


def test_robot_without_geometry_and_bad_srdf_options(kinchain_main, mbm, tmp_path):
    res = kinchain_main("collide", "puma560", "0", "0", "0", "0", "0", "0")
    assert res.returncode == 1 and res.stderr.splitlines() == [
        "kinchain collide: error: puma560 has no collision geometry (DH models have none: give a URDF file with "
        "<collision> or <visual> elements)."]
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: {collision_objects: [{id: x, primitives: [{type: cone, dimensions: [1]}], "
                   "primitive_poses: [{position: {x: 0, y: 0, z: 0}}]}]}\n")
    res = kinchain_main("collide", f"{mbm / 'panda.urdf'}:panda_link8", "--package-dir", mbm, *FREE, "--scene", bad)
    errors = [line for line in res.stderr.splitlines() if not line.startswith("kinchain: warning:")]
    assert res.returncode == 1 and len(errors) == 1 and "type must be box, sphere or cylinder" in errors[0]
    for extra, message in ((["--samples", "0"], "--samples must be at least 1; got 0."),
                           (["--samples", "10", "-o", "x.txt"], "-o must end in .srdf; got 'x.txt'.")):
        argv = ["srdf", f"{mbm / 'panda.urdf'}:panda_link8", "--package-dir", mbm, *extra]
        res = kinchain_main(*argv, *([] if "-o" in extra else ["-o", tmp_path / "x.srdf"]))
        errors = [line for line in res.stderr.splitlines() if not line.startswith("kinchain: warning:")]
        assert res.returncode == 1 and errors == [f"kinchain srdf: error: {message}"], res.stderr


def test_view_takes_the_scene_options(kinchain_main, mbm, panda, tmp_path):
    q, hand = _down(panda)
    inside = tmp_path / "inside.yaml"
    inside.write_text(TABLE % {"z": repr(float(hand[2]) + 0.025)})
    page = tmp_path / "scene.html"
    robot, *options = _robot_args(mbm)     # Q right after ROBOT: view's Q is optional (nargs="*")
    res = kinchain_main("view", robot, *_words(q), *options, "--scene", inside, "-o", page)
    assert res.returncode == 0 and res.stdout.splitlines() == [f"wrote {page}"], res.stderr
    blob = json.loads(re.search(r'<script type="application/json" id="kc-data">(.*?)</script>', page.read_text(),
                                re.DOTALL).group(1))
    assert [o["name"] for o in blob["scene"]["drawn"]] == ["table"] and blob["scene"]["links"][0] == "panda_link0"
    res = kinchain_main("view", "puma560", "--scene", inside, "-o", tmp_path / "x.html")
    assert res.returncode == 1 and res.stderr.startswith("kinchain view: error: puma560 has no collision geometry")
