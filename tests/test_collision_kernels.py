"""The sphere kernels' shortcuts never change a verdict: the world boxes of the obstacles hold the solids,
the broad phase (world boxes, link bounds, lazy frames, tables first, last hit first) never skips a pair
whose spheres touch (against a brute-force NumPy check of every sphere against every obstacle and every
sphere pair, with kinchain's batched FK), and the coupled-joint path agrees with the plain-joint one."""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import collision, se3
from kinchain.collision import _kernels, _model

from _collision_ref import MBM, mbm_robot

SPHERES = MBM / "panda_spherized.urdf"


def _rot(rng):
    return se3.rotz(rng.uniform(-np.pi, np.pi)) @ se3.roty(rng.uniform(-np.pi, np.pi)) @ \
        se3.rotx(rng.uniform(-np.pi, np.pi))


def _random_scene(seed):
    """The MBM Panda on VAMP's spheres (no fit, no tables) with 10 random rotated obstacles of every kind."""
    rng = np.random.default_rng(seed)
    scene = collision.Scene(mbm_robot(), spheres=SPHERES, srdf=MBM / "panda.srdf", tables=False)
    solids = []
    for i in range(10):
        kind = ("box", "sphere", "cylinder", "capsule")[i % 4]
        T = se3.from_rt(_rot(rng)[:3, :3], rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.2]))
        if kind == "box":
            size = rng.uniform(0.02, 0.5, 3)
            scene.add_box(f"o{i}", T, size)
            solids.append((kind, T, size / 2))
        elif kind == "sphere":
            r = rng.uniform(0.02, 0.2)
            scene.add_sphere(f"o{i}", T, r)
            solids.append((kind, T, (r,)))
        else:
            h, r = rng.uniform(0.05, 0.8), rng.uniform(0.01, 0.1)
            getattr(scene, f"add_{kind}")(f"o{i}", T, h, r)
            solids.append((kind, T, (r, h / 2)))
    return scene, solids


def _distance(kind, T, size, P):
    """NumPy distance from the points P (..., 3) to a solid (0 inside)."""
    L = (P - T[:3, 3]) @ T[:3, :3]
    if kind == "box":
        return np.linalg.norm(L - np.clip(L, -size, size), axis=-1)
    if kind == "sphere":
        return np.maximum(np.linalg.norm(L, axis=-1) - size[0], 0.0)
    r, hl = size
    axial = np.abs(L[..., 2]) - hl
    radial = np.linalg.norm(L[..., :2], axis=-1)
    if kind == "cylinder":
        return np.hypot(np.maximum(radial - r, 0.0), np.maximum(axial, 0.0))
    return np.maximum(np.hypot(radial, np.maximum(axial, 0.0)) - r, 0.0)


def _brute_force(scene, solids, Q):
    """(N, P + L * K) margins (distance minus the radii; <= 0: touching) of every checked pair, no broad phase."""
    model = scene._kernel_model()
    sph, lstart, lframe, pairs = model[4], model[5], model[6], model[9]
    F = np.asarray(scene.robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)
    L = len(lframe)
    W = [np.einsum("nij,sj->nsi", F[:, lframe[l], :3, :3], sph[lstart[l]:lstart[l + 1], :3])
         + F[:, lframe[l], None, :3, 3] for l in range(L)]
    R = [sph[lstart[l]:lstart[l + 1], 3] for l in range(L)]
    out = []
    for a, b in pairs:
        d = np.linalg.norm(W[a][:, :, None] - W[b][:, None], axis=-1) - R[a][:, None] - R[b][None]
        out.append(d.min(axis=(1, 2)))
    for l in range(L):
        for kind, T, size in solids:
            out.append((_distance(kind, T, np.asarray(size), W[l]) - R[l]).min(axis=1))
    return np.stack(out, axis=1)


@pytest.mark.parametrize("seed", [0, 1])
def test_broad_phase_never_skips_a_touching_pair(seed):
    k = _kernels.load() or _kernels
    scene, solids = _random_scene(seed)
    model = scene._kernel_model()
    assert model[11].max(initial=-1) < 0            # no distance tables: every pair is spheres
    rng = np.random.default_rng(seed + 10)
    Q = scene.robot.random_q(1500, rng=rng)
    Q[500:] = Q[499:-1] + 0.05 * (Q[500:] - Q[499:-1])   # runs of nearby configurations: the last-hit memo works
    Q = np.ascontiguousarray(Q)
    margin = _brute_force(scene, solids, Q)
    H = np.zeros(margin.shape, dtype=np.uint8)
    k.hits_rows(model, Q, H)
    sure = np.abs(margin) > 1e-9                     # away from exact contact, where rounding may go either way
    assert np.array_equal(H.astype(bool)[sure], (margin <= 0)[sure])
    out = np.zeros(len(Q), dtype=np.bool_)
    k.free_batch(model, Q, out)                      # early exit, tables/memo order
    assert np.array_equal(out, ~H.any(axis=1))
    P = model[9].shape[0]
    assert H[:, :P].any() and H[:, P:].any() and out.any() and (~out).any()


def test_world_boxes_hold_the_solids():
    rng = np.random.default_rng(5)
    scene, solids = _random_scene(3)
    box = scene._kernel_model()[14]
    assert box.shape == (len(solids), 6)
    for (kind, T, size), (lo, hi) in zip(solids, zip(box[:, :3], box[:, 3:])):
        if kind == "box":
            L = rng.choice([-1.0, 1.0], (2000, 3)) * np.asarray(size)      # the corners (and repeats)
        else:
            r, hl = (size[0], 0.0) if kind == "sphere" else size
            u = rng.normal(size=(2000, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            if kind == "cylinder":                                          # rims of both caps
                u[:, 2] = 0.0
                u /= np.linalg.norm(u, axis=1, keepdims=True)
                L = r * u + np.where(rng.random(2000) < 0.5, -hl, hl)[:, None] * [0, 0, 1.0]
            else:                                                           # the caps' (or the ball's) surface
                L = r * u + np.sign(u[:, 2:3]) * hl * np.array([0, 0, 1.0])
        Pw = L @ T[:3, :3].T + T[:3, 3]
        assert np.all(Pw >= lo) and np.all(Pw <= hi)
        assert np.all(hi - lo <= 2 * np.abs(L).max() * np.sqrt(3) + 1e-6)   # and not absurdly loose


def test_coupled_joint_path_agrees_with_plain_joints():
    k = _kernels.load() or _kernels
    scene, _ = _random_scene(4)
    model = scene._kernel_model()
    assert model[15].tolist() == list(range(scene.robot.n))
    coupled = model[:15] + (np.full_like(model[15], -1),) + model[16:]  # v = cpl @ q + qoff, the general path
    Q = np.ascontiguousarray(scene.robot.random_q(800, rng=np.random.default_rng(8)))
    a, b = np.zeros(len(Q), dtype=np.bool_), np.zeros(len(Q), dtype=np.bool_)
    k.free_batch(model, Q, a)
    k.free_batch(coupled, Q, b)
    assert np.array_equal(a, b) and a.any() and (~a).any()
    Q1 = np.ascontiguousarray(np.roll(Q, 1, axis=0))                    # edges (certified checks: dv = cpl dq)
    k.motion_batch(model, Q, Q1, 0.03, a)
    k.motion_batch(coupled, Q, Q1, 0.03, b)
    assert np.array_equal(a, b) and a.any() and (~a).any()
    assert _model._plain_joints(np.array([[0.0, 1.0], [0.5, 0.5]])).tolist() == [1, -1]
