"""kinchain.collision's exact tier: the flagged-pairs path (sphere broad phase, certain-contact vertices,
coal functors, early exit) == coal on every checked pair (no broad phase), also right at contact; the
certain-contact test's signed distances == coal's; `Scene.at_base` == a scene built on the moved robot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kinchain import SerialRobot, collision, se3

from _collision_ref import brute_force, mbm_problem, mbm_robot

coal = pytest.importorskip("coal")
pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def panda():
    return mbm_robot()


@pytest.fixture(scope="module")
def scene(panda, data_dir):
    """The MBM box scene plus one obstacle of every other solid kind, a point cloud and a mesh, near the arm."""
    s = collision.Scene.from_mbm(panda, mbm_problem("box"), srdf=data_dir / "mbm/panda/panda.srdf")
    s.add_sphere("ball", [0.3, -0.4, 0.5], 0.12)
    s.add_capsule("bar", se3.from_rt(se3.rotx(0.7)[:3, :3], [-0.3, 0.3, 0.6]), 0.4, 0.05)
    s.add_cylinder("post", [-0.4, -0.3, 0.4], 0.8, 0.06)
    s.add_points("cloud", [[0.0, 0.5, 0.9], [0.05, 0.5, 0.9], [0.1, 0.5, 0.9]], 0.03)
    s.add_mesh("tetra", se3.transl([0.0, -0.6, 0.8]), ([[0, 0, 0], [0.4, 0, 0], [0, 0.4, 0], [0.1, 0.1, 0.3]],
                                                          [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]))
    return s


def _contact_configs(scene, Q, exact, count=24, steps=24):
    """Configurations within ~1e-7 rad of the contact boundary: bisect segments from free to colliding rows."""
    free, hit = Q[~exact][:count], Q[exact][:count]
    k = min(len(free), len(hit))
    lo, hi = free[:k].copy(), hit[:k].copy()
    for _ in range(steps):
        mid = (lo + hi) / 2
        c = scene.in_collision(mid, exact=True)
        hi[c], lo[~c] = mid[c], mid[~c]
    return np.concatenate([lo, hi])


def test_flagged_pairs_path_equals_every_pair_with_coal(scene, panda):
    Q = panda.random_q(600, rng=np.random.default_rng(11))
    mine, ref = scene.in_collision(Q, exact=True), brute_force(scene, Q)
    np.testing.assert_array_equal(mine, ref)
    assert ref.any() and (~ref).any()
    ex = scene._exact()
    flagged = scene.in_collision(Q)                  # the rows the spheres hand on
    S, O = ex._fast().split(scene._sphere_hits(Q[flagged]))
    sure = ex._fast().certain(ex_frames(scene, Q[flagged]), O)
    assert 0 < sure.sum() < ref.sum()               # both halves of the path (certain vertices, coal) are used
    assert np.all(ref[flagged][sure])               # a certain contact is a coal contact
    near = _contact_configs(scene, Q, ref)
    at_contact = brute_force(scene, near)
    np.testing.assert_array_equal(scene.in_collision(near, exact=True), at_contact)
    one_by_one = [bool(scene.in_collision(q, exact=True)) for q in near[::3]]      # the few-rows path
    assert one_by_one == at_contact[::3].tolist()


def ex_frames(scene, Q):
    return np.asarray(scene.robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)


def test_colliding_pairs_are_every_pair_coal_finds(scene, panda):
    ex = scene._exact()
    from _collision_ref import scene_pairs

    pairs = scene_pairs(scene)
    for q in panda.random_q(12, rng=np.random.default_rng(3)):
        F = ex_frames(scene, q[None])[0]
        ref = [(a, b) for a, b in pairs if any(coal.collide(ga, ta, gb, tb, coal.CollisionRequest(),
                                                            coal.CollisionResult())
                                               for ga, ta in ex._placed(F, a) for gb, tb in ex._placed(F, b))]
        assert sorted(scene.colliding_pairs(q)) == sorted(ref)


@pytest.mark.parametrize("kind", ["box", "sphere", "cylinder", "capsule"])
def test_certain_contact_signed_distance_matches_coal(kind):
    from kinchain.collision._exact import _signed_distance, _solid
    from kinchain.collision._model import _Obstacle

    T = se3.from_rt(se3.rotz(0.4)[:3, :3] @ se3.rotx(0.3)[:3, :3], [0.1, -0.2, 0.3])
    size = {"box": (0.3, 0.2, 0.5), "sphere": (0.2,), "cylinder": (0.5, 0.15), "capsule": (0.4, 0.1)}[kind]
    shape = {"box": lambda: coal.Box(*size), "sphere": lambda: coal.Sphere(size[0]),
             "cylinder": lambda: coal.Cylinder(size[1], size[0]), "capsule": lambda: coal.Capsule(size[1], size[0])}
    P = np.random.default_rng(0).uniform(-0.5, 0.5, (400, 3)) + T[:3, 3]
    sd = _signed_distance(_solid(_Obstacle("o", kind, T, size, None)), P)
    g, tf = shape[kind](), coal.Transform3s(T[:3, :3], T[:3, 3])
    point = coal.Sphere(1e-9)
    for p, d in zip(P, sd):
        res = coal.DistanceResult()
        ref = coal.distance(g, tf, point, coal.Transform3s(np.eye(3), p), coal.DistanceRequest(), res)
        if d > 1e-6:
            assert ref == pytest.approx(d, abs=1e-6)
        elif d < -1e-6:
            assert ref < 0 or coal.collide(g, tf, point, coal.Transform3s(np.eye(3), p), coal.CollisionRequest(),
                                           coal.CollisionResult())
    assert (sd < 0).any() and (sd > 0).any()


def test_at_base_equals_a_scene_built_on_the_moved_robot(scene, panda):
    T = se3.from_rt(se3.rotz(0.5)[:3, :3], [0.15, -0.1, 0.05])
    moved = scene.at_base(T)
    ch = panda.chain
    robot = SerialRobot.from_chain(replace(ch, base=T @ ch.base), qlim=panda.qlim, joint_names=panda.joint_names,
                                   name=panda.name, collisions=panda.collisions)
    fresh = collision.Scene(robot, srdf=scene.allowed)
    for name, ob in scene._obstacles.items():       # the same obstacles through the public adders
        d = ob.to_dict()
        if ob.kind == "box":
            fresh.add_box(name, ob.T, ob.size)
        elif ob.kind == "sphere":
            fresh.add_sphere(name, ob.T, ob.size[0])
        elif ob.kind == "cylinder":
            fresh.add_cylinder(name, ob.T, *ob.size)
        elif ob.kind == "capsule":
            fresh.add_capsule(name, ob.T, *ob.size)
        elif ob.kind == "points":
            fresh.add_points(name, d["points"], ob.size[0])
        else:
            fresh.add_mesh(name, ob.T, ob.mesh)
    Q = panda.random_q(400, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(moved.in_collision(Q), fresh.in_collision(Q))
    np.testing.assert_array_equal(moved.in_collision(Q[:150], exact=True), fresh.in_collision(Q[:150], exact=True))
    assert moved.in_collision(Q).tolist() != scene.in_collision(Q).tolist()
    np.testing.assert_allclose(moved.robot.fk(Q[:5]), T @ panda.fk(Q[:5]), atol=1e-12)
    assert moved._link_spheres() is scene._link_spheres()                   # shared, not refitted
    moved.add_sphere("extra", [0, 0, 0], 0.1)
    assert "extra" not in scene.names and "extra" in moved.names
    with pytest.raises(ValueError, match="`T`"):
        scene.at_base(np.ones((4, 4)))


def test_convex_hulls_apart_means_meshes_apart(scene, panda):
    """The hull pre-test rules a self pair out only where coal on the meshes finds it free too."""
    fast = scene._exact()._fast()
    Q = panda.random_q(300, rng=np.random.default_rng(4))
    F = ex_frames(scene, Q)
    W = F[:, fast.item_frame] @ fast.item_T
    apart = touching = 0
    for r in range(len(Q)):
        for job in fast.hull_jobs:
            for fn, req, hull, i, j, _t in job:
                ta, tb = (coal.Transform3s(W[r, k, :3, :3], W[r, k, :3, 3]) for k in (i, j))
                if not hull(ta, tb, fast.req_hull, coal.CollisionResult()):
                    apart += 1
                    assert not fn(ta, tb, req, coal.CollisionResult())
                elif fn(ta, tb, req, coal.CollisionResult()):
                    touching += 1
    assert apart > 0 and touching > 0


def test_padded_exact_tier_equals_coal_with_security_margins(panda, data_dir):
    """padding p: coal's security margin p for a link and an obstacle, 2p for two links, on every pair."""
    from _collision_ref import scene_pairs

    p = 0.004
    padded = collision.Scene.from_mbm(panda, mbm_problem("table_pick"), srdf=data_dir / "mbm/panda/panda.srdf",
                                      padding=p)
    Q = panda.random_q(150, rng=np.random.default_rng(21))
    ex = padded._exact()
    F = ex_frames(padded, Q)
    ref = np.zeros(len(Q), dtype=bool)
    for r in range(len(Q)):
        for a, b in scene_pairs(padded):
            req = coal.CollisionRequest()
            req.security_margin = 2 * p if b in padded.links else p
            if any(coal.collide(ga, ta, gb, tb, req, coal.CollisionResult())
                   for ga, ta in ex._placed(F[r], a) for gb, tb in ex._placed(F[r], b)):
                ref[r] = True
                break
    np.testing.assert_array_equal(padded.in_collision(Q, exact=True), ref)
    assert ref.any() and (~ref).any()
