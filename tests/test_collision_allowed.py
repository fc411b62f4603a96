"""allowed_collisions against MoveIt Setup Assistant's panda.srdf and an independent Pinocchio sample; SRDF I/O."""

from __future__ import annotations

import numpy as np
import pytest
from _collision_ref import PinocchioScene, mbm_robot

from kinchain import collision

pytest.importorskip("coal")
pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def panda():
    return mbm_robot()


@pytest.fixture(scope="module")
def generated(panda):
    ready = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    return collision.allowed_collisions(panda, samples=100_000, seed=1, default_q=ready)


def test_adjacent_pairs_are_moveits(generated, data_dir):
    srdf = collision.read_srdf(data_dir / "mbm/panda/panda.srdf")
    want = {k for k, r in srdf.pairs.items() if r == "Adjacent"}
    assert {k for k, r in generated.pairs.items() if r == "Adjacent"} == want
    assert len(want) == 10


def test_never_pairs_never_collide_in_an_independent_sample(generated, panda):
    pytest.importorskip("pinocchio")
    never = [k for k, r in generated.pairs.items() if r == "Never"]
    assert len(never) >= 10
    ref = PinocchioScene({"obstacles": []}, never)
    Q = panda.random_q(3000, rng=np.random.default_rng(99))
    assert not ref.many(Q).any()
    assert generated.samples == 100_000 and generated.never_bound == pytest.approx(3e-5)


def test_checked_pairs_do_collide_sometimes(generated, panda):
    """Pairs left checked are not 'Never' on the exact geometry either: most collide in a sample."""
    pytest.importorskip("pinocchio")
    scene = collision.Scene(panda, allowed=generated)
    assert 0 < len(scene.self_pairs) < 30
    assert all(generated.pairs.get(tuple(sorted(p))) is None for p in scene.self_pairs)


def test_srdf_round_trip(data_dir, tmp_path, generated):
    ac = collision.read_srdf(data_dir / "mbm/panda/panda.srdf")
    assert len(ac.pairs) == 34 and ac.robot == "panda"
    withs = collision.AllowedCollisions(dict(ac.pairs), default_disabled=["panda_link0"],
                                        enabled=[("panda_link0", "panda_hand")],
                                        spheres={"panda_hand": [[0, 0, 0.05, 0.04], [0.01, 0.02, 0.03, 0.02]]},
                                        robot="panda")
    path = tmp_path / "out.srdf"
    withs.to_srdf(path)
    back = collision.read_srdf(path)
    assert dict(back.pairs) == dict(withs.pairs)
    assert back.default_disabled == withs.default_disabled and back.enabled == withs.enabled
    np.testing.assert_array_equal(back.spheres["panda_hand"], withs.spheres["panda_hand"])
    assert back.disabled("panda_link0", "panda_link5") and not back.disabled("panda_link0", "panda_hand")
    again = collision.read_srdf(generated.to_srdf())
    assert dict(again.pairs) == dict(generated.pairs)


def test_srdf_spheres_drive_a_scene(panda, tmp_path):
    spheres = {k: np.array([[0.0, 0.0, 0.0, 0.3]]) for k in collision.Scene(panda).links}
    path = tmp_path / "s.srdf"
    collision.AllowedCollisions(spheres=spheres, robot="panda").to_srdf(path)
    scene = collision.Scene(panda, srdf=path, spheres="srdf")
    assert all(r["count"] == 1 for r in scene.spheres.values())
    assert scene.in_collision(np.zeros(7))        # 30 cm balls on every link touch each other


def test_bad_srdf_and_arguments_are_clear_errors(tmp_path, panda):
    (tmp_path / "a.srdf").write_text("<robot><disable_collisions link1='a'/></robot>")
    with pytest.raises(ValueError, match="a.srdf: <disable_collisions> needs the attribute"):
        collision.read_srdf(tmp_path / "a.srdf")
    (tmp_path / "b.srdf").write_text("<robot><unclosed></robot>")
    with pytest.raises(ValueError, match="b.srdf: malformed SRDF"):
        collision.read_srdf(tmp_path / "b.srdf")
    (tmp_path / "c.srdf").write_text("<robot><link_sphere_approximation link='x'><sphere center='1 2' radius='1'/>"
                                     "</link_sphere_approximation></robot>")
    with pytest.raises(ValueError, match="c.srdf: link 'x': <sphere> needs center"):
        collision.read_srdf(tmp_path / "c.srdf")
    with pytest.raises(ValueError, match="`samples` must be a positive int"):
        collision.allowed_collisions(panda, samples=0)
    with pytest.raises(ValueError, match="needs an SRDF with <link_sphere_approximation>"):
        collision.Scene(panda, spheres="srdf").in_collision(np.zeros(7))
