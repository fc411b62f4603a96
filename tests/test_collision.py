"""kinchain.collision's sphere tier: conservative against the exact geometry (Pinocchio + coal on the MBM
meshes, a brute-force coal loop on primitive stand-ins), batched == per configuration, motions == dense
states, the compiled seam callable from another kernel, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import Collision, SerialRobot, collision, models, se3

from _collision_ref import SCENARIOS, PinocchioScene, brute_force, mbm_problem, mbm_robot

pytest.importorskip("coal")
pytest.importorskip("trimesh")
SRDF = "tests/data/mbm/panda/panda.srdf"


@pytest.fixture(scope="module")
def panda():
    return mbm_robot()


@pytest.fixture(scope="module")
def scenes(panda, data_dir):
    return {s: collision.Scene.from_mbm(panda, mbm_problem(s), srdf=data_dir / "mbm/panda/panda.srdf")
            for s in SCENARIOS}


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_sphere_tier_never_calls_free_where_pinocchio_collides(scenes, panda, scenario):
    pytest.importorskip("pinocchio")
    scene = scenes[scenario]
    ref = PinocchioScene(mbm_problem(scenario), _pairs(scene))
    Q = panda.random_q(1500, rng=np.random.default_rng(hash(scenario) % 1000))
    spheres = scene.in_collision(Q)
    exact = ref.many(Q)
    assert not np.any(exact & ~spheres)                         # zero false "free"
    assert exact.any() and (~exact).any()
    assert np.mean(spheres & ~exact) < 0.08                     # a few percent of false collisions


def _pairs(scene):
    from _collision_ref import scene_pairs

    return scene_pairs(scene)


def test_exact_tier_agrees_with_pinocchio_away_from_contact(scenes, panda):
    pytest.importorskip("pinocchio")
    scene = scenes["table_pick"]
    ref = PinocchioScene(mbm_problem("table_pick"), _pairs(scene))
    Q = panda.random_q(400, rng=np.random.default_rng(5))
    mine, theirs = scene.in_collision(Q, exact=True), ref.many(Q)
    differ = np.flatnonzero(mine != theirs)
    if len(differ):                                             # only inside a thin contact band
        assert np.all(np.abs(scene.distance(Q[differ])) < 1e-3)
    assert theirs.any() and (~theirs).any()


def test_batched_equals_per_configuration_and_shapes(scenes, panda):
    scene = scenes["box"]
    Q = panda.random_q(60, rng=np.random.default_rng(1))
    batch = scene.in_collision(Q)
    assert batch.tolist() == [bool(scene.in_collision(q)) for q in Q]
    assert scene.in_collision(Q.reshape(3, 20, 7)).shape == (3, 20)
    assert scene.in_collision(Q[0]).shape == ()
    assert scene.in_collision(Q[:20], exact=True).tolist() == [bool(scene.in_collision(q, exact=True)) for q in Q[:20]]
    import pickle

    copy = pickle.loads(pickle.dumps(scene))                    # process pools get a working copy
    assert copy.in_collision(Q).tolist() == batch.tolist()
    assert copy.in_collision(Q[:5], exact=True).tolist() == scene.in_collision(Q[:5], exact=True).tolist()


def test_check_motion_equals_its_dense_states(scenes, panda):
    scene = scenes["bookshelf_small"]
    rng = np.random.default_rng(2)
    A, B = panda.random_q(40, rng=rng), panda.random_q(40, rng=rng)
    B = A + 0.3 * (B - A)
    res = 0.05
    got = scene.check_motion(A, B, resolution=res)
    for a, b, g in zip(A, B, got):
        N = max(1, int(np.ceil(np.linalg.norm(b - a) / res)))
        states = a + np.linspace(0, 1, N + 1)[:, None] * (b - a)
        assert g == (not scene.in_collision(states).any())
    assert got.any() and (~got).any()
    assert scene.check_motion(A[0], B[:5]).shape == (5,)


def test_kernels_are_callable_from_another_compiled_kernel(scenes, panda):
    numba = pytest.importorskip("numba")
    from kinchain.collision import _kernels

    k = _kernels.load()
    scene = scenes["box"]
    model = scene._kernel_model()

    @numba.njit
    def caller(model, Q, step):
        out = np.zeros(Q.shape[0] - 1, dtype=np.bool_)
        for i in range(Q.shape[0] - 1):
            out[i] = k.config_free(model, Q[i]) and k.motion_free(model, Q[i], Q[i + 1], step)
        return out

    Q = panda.random_q(30, rng=np.random.default_rng(3))
    Q[1:] = Q[:-1] + 0.1 * (Q[1:] - Q[:-1])
    got = caller(model, Q, 0.05)
    want = ~scene.in_collision(Q[:-1]) & scene.check_motion(Q[:-1], Q[1:], resolution=0.05)
    assert got.tolist() == want.tolist()
    assert len(_kernels.cache_token()) == 16


def _stand_in(robot, radius):
    """Capsules along each link (frame origin to frame origin), a box on the base: primitive stand-ins."""
    F = robot.fk_all(np.zeros(robot.n))
    cols = [Collision(link="base", frame=0, T_frame_collision=se3.transl([0, 0, -radius]), origin=np.eye(4),
                      geometry="box", size=(4 * radius, 4 * radius, 2 * radius), mesh=None, mesh_found=False)]
    for i in range(1, robot.n + 1):
        p0, p1 = se3.inv(F[i]) @ F[i - 1][:, 3], np.array([0, 0, 0, 1.0])
        d = p1[:3] - p0[:3]
        length = float(np.linalg.norm(d))
        z = d / length if length > 1e-9 else np.array([0, 0, 1.0])
        x = np.cross(z, [1, 0, 0] if abs(z[0]) < 0.9 else [0, 1, 0])
        R = np.stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z], axis=1)
        T = se3.from_rt(R, (p0[:3] + p1[:3]) / 2)
        geo, size = ("capsule", (radius, length)) if i % 2 else ("cylinder", (radius, max(length, radius)))
        cols.append(Collision(link=f"link{i}", frame=i, T_frame_collision=T, origin=T, geometry=geo, size=size,
                              mesh=None, mesh_found=False, parent="base" if i == 1 else f"link{i - 1}"))
    return SerialRobot.from_chain(robot.chain, qlim=robot.qlim, joint_names=robot.joint_names, collisions=cols)


@pytest.mark.parametrize("make, radius", [(models.ur5, 0.05), (models.panda, 0.045)])
def test_primitive_stand_ins_are_conservative_against_brute_force_coal(make, radius):
    robot = _stand_in(make(), radius)
    allowed = collision.allowed_collisions(robot, samples=4000, default_q=np.zeros(robot.n))
    scene = collision.Scene(robot, allowed=allowed, tables=False)
    scene.add_box("table", [0.0, 0.0, -0.65], (2.0, 2.0, 0.1))
    scene.add_sphere("ball", [0.6, 0.0, 0.3], 0.1)
    scene.add_cylinder("post", [-0.6, 0.0, 0.0], 0.8, 0.05)
    scene.add_capsule("bar", se3.from_rt(se3.rotx(1.0)[:3, :3], [0.0, 0.6, 0.5]), 0.5, 0.04)
    Q = robot.random_q(600, rng=np.random.default_rng(4))
    spheres, exact = scene.in_collision(Q), brute_force(scene, Q)
    assert not np.any(exact & ~spheres)
    assert exact.any() and (~exact).any()
    assert scene.spheres["link1"]["coverage"] == 1.0


def test_padding_only_adds_collisions(panda, scenes, data_dir):
    padded = collision.Scene.from_mbm(panda, mbm_problem("box"), srdf=data_dir / "mbm/panda/panda.srdf",
                                      padding=0.02)
    Q = panda.random_q(500, rng=np.random.default_rng(6))
    a, b = scenes["box"].in_collision(Q), padded.in_collision(Q)
    assert np.all(b >= a) and b.sum() > a.sum()
    q = Q[np.flatnonzero(~a)[0]]
    assert padded.distance(q) == pytest.approx(scenes["box"].distance(q) - 0.02, abs=1e-9) or \
        padded.distance(q) <= scenes["box"].distance(q) - 0.02 + 1e-9


def test_reference_spheres_are_reported_not_guaranteed(panda, data_dir):
    vamp = collision.Scene(panda, spheres=data_dir / "mbm/panda/panda_spherized.urdf")
    report = vamp.spheres
    assert sum(r["count"] for r in report.values()) == 59
    assert min(r["coverage"] for r in report.values()) < 0.9     # VAMP's spheres leave parts of the meshes out
    fitted = collision.Scene(panda).spheres
    assert all(r["coverage"] == 1.0 and r["source"] == "fitted" for r in fitted.values())


def test_moveit_yaml_loads_like_the_mbm_problem(panda, scenes, tmp_path):
    yaml = pytest.importorskip("yaml")
    prob = mbm_problem("box")
    objs = []
    for ob in prob["obstacles"]:
        kind = ob["type"]
        x, y, z, w = ob["orientation_xyzw"]
        objs.append({"id": ob["id"], "header": {"frame_id": "panda_link0"},
                     "primitives": [{"type": kind, "dimensions": ob["dimensions"]}],
                     "primitive_poses": [{"position": dict(zip("xyz", ob["position"])),
                                          "orientation": {"x": x, "y": y, "z": z, "w": w}}]})
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump({"name": "box", "world": {"collision_objects": objs}}))
    scene = collision.Scene.from_moveit(panda, path, srdf=SRDF)
    assert scene.names == scenes["box"].names
    Q = panda.random_q(300, rng=np.random.default_rng(7))
    assert scene.in_collision(Q).tolist() == scenes["box"].in_collision(Q).tolist()
    assert scene.to_dict()["obstacles"][0]["name"] == prob["obstacles"][0]["id"]


def test_obstacles_add_remove_and_points(panda):
    scene = collision.Scene(panda, srdf=SRDF)
    q = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])     # panda.srdf's "ready"
    assert not scene.in_collision(q)
    hand = panda.fk(q)[:3, 3]
    scene.add_points("cloud", hand + np.array([[0.0, 0.0, 0.05], [1.0, 1.0, 1.0]]), 0.01)
    assert scene.in_collision(q) and scene.in_collision(q, exact=True)
    pairs = scene.colliding_pairs(q)
    assert pairs and all(b == "cloud" and a in scene.links for a, b in pairs)
    scene.remove("cloud")
    assert scene.names == () and not scene.in_collision(q)


def test_bad_input_is_a_clear_error(panda, scenes, tmp_path):
    scene = scenes["box"]
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 7\)"):
        scene.in_collision(np.zeros(6))
    with pytest.raises(ValueError, match="`q` must be finite"):
        scene.in_collision([np.nan] * 7)
    with pytest.raises(KeyError, match="no obstacle 'nope'"):
        scene.remove("nope")
    s = collision.Scene(panda)
    with pytest.raises(ValueError, match="`size` must be positive"):
        s.add_box("b", np.eye(4), (1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="`radius` must be positive"):
        s.add_sphere("b", [0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="`pose` must be a rigid transform"):
        s.add_sphere("b", 2 * np.eye(4), 0.1)
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"not a mesh at all")
    with pytest.raises(ValueError, match="obstacle 'm': cannot read mesh|obstacle 'm': mesh .* has no triangles"):
        s.add_mesh("m", np.eye(4), bad)
    with pytest.raises(ValueError, match="mesh file .*nowhere.obj' not found"):
        s.add_mesh("m", np.eye(4), tmp_path / "nowhere.obj")
    (tmp_path / "s.yaml").write_text("world: {collision_objects: [{id: x, primitives: [{type: cone}]}]}")
    with pytest.raises(ValueError, match="s.yaml: object 'x': primitive 0 type must be box, sphere or cylinder"):
        collision.Scene.from_moveit(panda, tmp_path / "s.yaml")
    (tmp_path / "t.yaml").write_text("world: [unclosed")
    with pytest.raises(ValueError, match="t.yaml: malformed YAML"):
        collision.Scene.from_moveit(panda, tmp_path / "t.yaml")
    with pytest.raises(ValueError, match="has no collision geometry"):
        collision.Scene(models.ur5())
    with pytest.raises(ValueError, match="`padding` must be finite and >= 0"):
        collision.Scene(panda, padding=-1.0)
    with pytest.raises(ValueError, match="`resolution` must be positive"):
        scene.check_motion(np.zeros(7), np.ones(7), resolution=0.0)


def test_missing_mesh_is_an_error_when_the_model_is_built(panda):
    import dataclasses

    cols = [dataclasses.replace(c, mesh="package://meshes/gone.obj", mesh_found=False) if c.link == "panda_hand"
            else c for c in panda.collisions]
    robot = SerialRobot.from_chain(panda.chain, qlim=panda.qlim, collisions=cols)
    with pytest.raises(ValueError, match="link 'panda_hand': mesh file 'package://meshes/gone.obj' not found"):
        collision.Scene(robot).in_collision(np.zeros(7))
