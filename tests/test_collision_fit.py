"""The conservative sphere tier's construction: fitted spheres contain every triangle / solid they cover
(points sampled straight from the mesh files and the primitives, not through the fit's pieces), and the
distance tables' bounds never exceed the exact coal distance between grid nodes (a direct coal call per
sample), with Lipschitz constants no smaller than the geometry's measured speed."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import Collision, SerialRobot, collision, models, se3

from _collision_ref import MBM, mbm_robot

pytest.importorskip("coal")
trimesh = pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def panda():
    return mbm_robot()


@pytest.fixture(scope="module")
def scene(panda):
    return collision.Scene(panda, srdf=MBM / "panda.srdf")


def _inside(P, S):
    """Per point: inside some sphere of S (k, 4)."""
    d2 = ((P[:, None, :] - S[None, :, :3]) ** 2).sum(-1)
    return (d2 <= S[None, :, 3] ** 2).any(1)


def _on_triangles(V, F, per, rng):
    u, v = rng.random((2, len(F), per))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    P = A[:, None] + u[..., None] * (B - A)[:, None] + v[..., None] * (C - A)[:, None]
    return np.concatenate([P.reshape(-1, 3), V])


def test_fitted_spheres_contain_every_mesh_triangle(panda, scene, rng):
    sph = scene.spheres
    for link in scene.links:
        pts = []
        for c in scene._cols[link]:
            assert c.geometry == "mesh"
            mesh = trimesh.load(c.mesh, force="mesh", process=False)
            V = np.asarray(mesh.vertices) * np.asarray(c.size)
            pts.append(se3.apply(c.T_frame_collision, _on_triangles(V, np.asarray(mesh.faces), 8, rng)))
        P = np.concatenate(pts)
        inside = _inside(P, sph[link]["spheres"])
        assert inside.all(), f"{link}: {np.count_nonzero(~inside)} of {len(P)} surface points outside the spheres"
        assert sph[link]["coverage"] == 1.0


def _primitive_arm(geometry, size, T):
    col = Collision(link="l", frame=1, T_frame_collision=T, origin=np.eye(4), geometry=geometry, size=size,
                    mesh=None, mesh_found=False)
    return SerialRobot.from_chain(models.planar(1).chain, collisions=[col])


@pytest.mark.parametrize("geometry,size", [("box", (0.3, 0.1, 0.05)), ("cylinder", (0.04, 0.3)),
                                           ("capsule", (0.05, 0.2))])
def test_fitted_spheres_contain_primitive_solids(geometry, size, rng):
    T = se3.transl([0.2, -0.1, 0.05]) @ se3.rotx(0.4) @ se3.rotz(0.3)
    S = collision.Scene(_primitive_arm(geometry, size, T)).spheres["l"]["spheres"]
    n = 20000
    if geometry == "box":
        P = (rng.random((n, 3)) - 0.5) * np.asarray(size)
        P[: n // 2, 0] = np.sign(P[: n // 2, 0]) * size[0] / 2                # faces and edges too
    else:
        r, length = size
        a, rad = rng.random(n) * 2 * np.pi, r * np.sqrt(rng.random(n))
        rad[: n // 2] = r
        z = (rng.random(n) - 0.5) * length
        P = np.stack([rad * np.cos(a), rad * np.sin(a), z], axis=-1)
        if geometry == "capsule":                                              # the caps' solid balls
            d = rng.normal(size=(n, 3))
            d *= (r * rng.random(n) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
            P = np.concatenate([P, d + [0, 0, length / 2], d - [0, 0, length / 2]])
    P = se3.apply(T, P)
    inside = _inside(P, S * [1, 1, 1, 1 + 1e-12])
    assert inside.all(), f"{np.count_nonzero(~inside)} of {len(P)} points of the {geometry} outside"


def _table_bound(rec, tval, Q):
    """The kernels' table rule in NumPy: nearest node's value minus the Lipschitz bound."""
    j1, j2, n1, n2 = int(rec[0]), int(rec[1]), int(rec[4]), int(rec[8])
    i1 = np.clip(np.floor((Q[:, j1] - rec[2]) / rec[3] + 0.5).astype(int), 0, n1 - 1) if n1 > 1 else 0 * Q[:, 0]
    d1 = np.abs(Q[:, j1] - (rec[2] + i1 * rec[3])) if n1 > 1 else 0.0
    i2 = np.clip(np.floor((Q[:, j2] - rec[6]) / rec[7] + 0.5).astype(int), 0, n2 - 1)
    d2 = np.abs(Q[:, j2] - (rec[6] + i2 * rec[7]))
    return tval[int(rec[11]) + i1.astype(int) * n2 + i2] - rec[5] * d1 - rec[9] * d2


def test_distance_tables_never_exceed_the_exact_distance(panda, scene, rng):
    model = scene._kernel_model()
    ptab, trec, tval = model[11], model[12], model[13]
    tabled = [(scene.self_pairs[p], trec[r]) for p, r in enumerate(ptab) if r >= 0]
    assert {p for p, _ in tabled} == {("panda_link5", "panda_link7"), ("panda_link5", "panda_hand")}
    import coal

    from _collision_ref import _trimesh_bvh

    geo = {k: [(_trimesh_bvh(coal, c.mesh, np.asarray(c.size)), c.T_frame_collision) for c in scene._cols[k]]
           for k in ("panda_link5", "panda_link7", "panda_hand")}
    Q = panda.random_q(1500, rng=rng)
    for j in (5, 6):                               # a third of the samples right between two nodes
        step = trec[0][3] if j == 5 else trec[0][7]
        lo = trec[0][2] if j == 5 else trec[0][6]
        Q[:500, j] = lo + (np.floor((Q[:500, j] - lo) / step) + 0.5) * step
    Q = np.clip(Q, panda.qlim[:, 0], panda.qlim[:, 1])
    F = np.asarray(panda.fk_all(Q)).reshape(len(Q), -1, 4, 4)
    req = coal.DistanceRequest()

    def dist(ga, Ta, gb, Tb):
        return coal.distance(ga, coal.Transform3s(*_rt(Ta)), gb, coal.Transform3s(*_rt(Tb)), req, coal.DistanceResult())

    for (a, b), rec in tabled:
        bound = _table_bound(rec, tval, Q)
        fa, fb = scene._frame[a], scene._frame[b]
        exact = np.maximum([min(dist(ga, f[fa] @ Ta, gb, f[fb] @ Tb) for ga, Ta in geo[a] for gb, Tb in geo[b])
                            for f in F], 0.0)
        assert np.all(bound <= exact + 1e-9), f"{a}-{b}: bound above the exact distance by {np.max(bound - exact)}"
        free = exact > 0
        assert np.mean(bound[free] <= 0) < 0.03, f"{a}-{b}: the table flags {np.mean(bound[free] <= 0):.1%} of free"


def _rt(T):
    return np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3])


def test_lipschitz_constants_bound_the_geometry_speed(panda, scene, rng):
    """Moving one of the two joints by a small step moves no vertex of the second link, seen from the first,
    by more than L x the step."""
    from kinchain.collision import _tables

    a, b, joints = "panda_link5", "panda_hand", [5, 6]
    L = _tables.lipschitz(panda.chain, joints, panda.qlim[joints], scene._link_spheres()[b])
    V = np.concatenate([se3.apply(c.T_frame_collision, np.asarray(trimesh.load(c.mesh, force="mesh",
                                                                                  process=False).vertices))
                        for c in scene._cols[b]])
    Q = panda.random_q(200, rng=rng)
    h = 1e-4
    for i, j in enumerate(joints):
        Q2 = Q.copy()
        Q2[:, j] += h
        speed = 0.0
        for X in (Q, Q2):
            F = np.asarray(panda.fk_all(X)).reshape(len(X), -1, 4, 4)
            rel = np.einsum("nij,njk->nik", np.linalg.inv(F[:, scene._frame[a]]), F[:, scene._frame[b]])
            W = np.einsum("nij,vj->nvi", rel[:, :3, :3], V) + rel[:, None, :3, 3]
            speed = W - speed if X is Q2 else W
        measured = float(np.linalg.norm(speed, axis=-1).max() / h)
        assert measured <= L[i] * (1 + 1e-3), f"joint {j}: points move {measured:.4f}/rad, bound {L[i]:.4f}"
        assert measured > 0.5 * L[i]            # and the bound is not wildly loose


@pytest.mark.parametrize("name,V,F", [
    ("plate", [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]]),       # flat: 2 triangles
    ("twice", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2], [0, 1, 2]]),                   # the same triangle
    ("strip", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0]], [[0, 1, 2], [1, 3, 2], [2, 3, 4]]),
])
def test_small_flat_mesh_obstacles_are_covered(name, V, F, rng):
    """A few coplanar triangles (a plate, a strip, a repeated triangle): fitted, and every point of them
    inside the obstacle's spheres."""
    from kinchain.collision._demo import ball_arm

    s = collision.Scene(ball_arm())
    V, F = np.asarray(V, dtype=float) + [0.5, -0.5, 0.0], np.asarray(F)
    s.add_mesh(name, np.eye(4), (V, F))
    rows = s._obstacles[name].rows
    S = np.concatenate([rows[:, 1:4], rows[:, 13:14]], axis=1)
    assert _inside(_on_triangles(V, F, 500, rng), S).all()
