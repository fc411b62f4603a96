"""The certified edge checks (conservative advancement) where they are hardest: the link speed bounds
against finite differences of kinchain's FK, every certified stretch re-checked 64 times finer than the
resolution with the sphere model and with the exact geometry (coal), and the edge verdicts against a
scan of every state at the resolution (MBM Panda scenes with distance tables, the UR5 among primitives,
a SCARA with its prismatic joint)."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from kinchain import collision, load_robot, models
from kinchain.collision import _kernels
from kinchain.robot.collision_geometry import Collision
from kinchain.robot.serial import SerialRobot

from _collision_ref import MBM, mbm_problem, mbm_robot

UR5 = pathlib.Path(__file__).parent / "data" / "plan" / "ur5_primitives.urdf"
STEP = 0.03


def _ur5_scene(tables=True):
    scene = collision.Scene(load_robot(str(UR5)), tables=tables)
    scene.add_box("table", [0.0, 0.0, -0.1], [1.6, 1.6, 0.1])
    scene.add_box("post", [0.45, 0.0, 0.4], [0.1, 0.1, 0.8])
    scene.add_sphere("ball", [0.0, 0.5, 0.5], 0.1)
    return scene


def _scara_scene():
    """The SCARA (revolute, revolute, prismatic, revolute) with a sphere off every link frame, two boxes."""
    robot = models.scara()
    cols = [Collision(link=f"l{i}", frame=i, T_frame_collision=np.eye(4),
                      origin=np.array([[1, 0, 0, 0.05], [0, 1, 0, 0.02], [0, 0, 1, -0.03], [0, 0, 0, 1.0]]),
                      geometry="sphere", size=(0.04,), mesh=None, mesh_found=False) for i in range(1, robot.n + 1)]
    same = {("l2", "l3"): "adjacent", ("l2", "l4"): "adjacent", ("l3", "l4"): "adjacent"}  # one place
    scene = collision.Scene(SerialRobot.from_chain(robot.chain, qlim=robot.qlim, collisions=cols), allowed=same)
    scene.add_box("a", [0.4, 0.2, 0.1], [0.1, 0.1, 0.6])
    scene.add_box("b", [-0.2, -0.45, 0.0], [0.2, 0.1, 0.6])
    return scene


def _scenes():
    panda = mbm_robot()
    out = [(f"mbm-{sc}", collision.Scene.from_mbm(panda, mbm_problem(sc, 2), srdf=MBM / "panda.srdf"))
           for sc in ("bookshelf_small", "box", "table_pick")]
    return out + [("ur5", _ur5_scene()), ("scara", _scara_scene())]


@pytest.fixture(scope="module")
def scenes():
    return _scenes()


def _edge_speeds(model, D):
    """(N, L, m + 1) the kernels' per-edge link speeds for the joint-space directions D (N, n)."""
    dv = np.abs(D @ model[2].T)                                  # (N, m): the motions' values move by cpl dq
    T = dv[:, None, :] * model[16][None]
    lam = np.zeros((len(D), model[16].shape[0], model[16].shape[1] + 1))
    lam[:, :, :-1] = np.cumsum(T[:, :, ::-1], axis=2)[:, :, ::-1]
    return np.ascontiguousarray(lam)


def _free_states(scene, k, rng):
    Q = np.ascontiguousarray(np.nan_to_num(scene.robot.random_q(k, rng=rng)))
    return Q[~np.asarray(scene.in_collision(Q), dtype=bool)]


@pytest.mark.parametrize("which", [0, 3, 4])
def test_link_speed_bounds_hold(scenes, which):
    """No sphere centre (nor bound centre) moves faster than `link_speeds` says, per motion, anywhere."""
    scene = scenes[which][1]
    model = scene._kernel_model()
    robot = scene.robot
    sph, lstart, lframe, lbs, lv = model[4], model[5], model[6], model[7], model[16]
    Q = np.nan_to_num(robot.random_q(1500, rng=np.random.default_rng(3)))
    h = 1e-6
    F0 = robot.fk_all(Q).reshape(len(Q), -1, 4, 4)
    tight = 0.0
    for j in range(robot.n):
        Q2 = Q.copy()
        Q2[:, j] += h
        F1 = robot.fk_all(Q2).reshape(len(Q), -1, 4, 4)
        for link in range(len(lframe)):
            P = np.vstack([sph[lstart[link]:lstart[link + 1], :3], lbs[link:link + 1, :3]])
            f = lframe[link]
            W0, W1 = (np.einsum("nij,sj->nsi", F[:, f, :3, :3], P) + F[:, f, None, :3, 3] for F in (F0, F1))
            speed = np.linalg.norm(W1 - W0, axis=-1).max() / h
            bound = lv[link] @ np.abs(model[2][:, j])              # per unit q_j
            assert speed <= bound * (1 + 1e-5) + 1e-9, (link, j, speed, bound)
            if bound > 0:
                tight = max(tight, speed / bound)
    assert tight > 0.9                                             # and some bound is (nearly) reached


@pytest.mark.parametrize("which", range(5))
def test_certified_stretches_are_free_64_times_finer(scenes, which):
    """Every state within a scan's certified radius (asked up to 2 rad) is sphere-free, checked at STEP / 64
    along random directions, and exactly free (coal) on a subsample; near obstacles: the states start next
    to a colliding one."""
    name, scene = scenes[which]
    model = scene._kernel_model(tables=False)      # every self pair on spheres: the radius covers them all
    k = _kernels.load() or _kernels
    rng = np.random.default_rng(11 + which)
    Q = np.ascontiguousarray(np.nan_to_num(scene.robot.random_q(4000, rng=rng)))
    ok = np.zeros(len(Q), dtype=np.bool_)
    k.free_batch(model, Q, ok)
    Q = Q[ok]
    D = rng.normal(size=Q.shape)
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    # walk each state towards a collision along D: keep the last free one (close to an obstacle or a link)
    for t in (0.4, 0.2, 0.1, 0.05):
        nxt = np.ascontiguousarray(Q + t * D)
        ok = np.zeros(len(Q), dtype=np.bool_)
        k.free_batch(model, nxt, ok)
        ok &= scene.robot.within_limits(nxt)
        Q = np.where(ok[:, None], nxt, Q)
    Q, D = np.ascontiguousarray(Q[:400]), np.ascontiguousarray(D[:400])
    rho = np.zeros(len(Q))
    k.clearance_batch(model, Q, _edge_speeds(model, D), 2.0, rho)
    assert (rho >= 0).all() and (rho > STEP).mean() > 0.2 and (rho < 2.0).mean() > 0.5
    fine = STEP / 64
    dense = [Q[i] + t * D[i] for i in range(len(Q)) for t in np.arange(-rho[i], rho[i], fine)[1:]]
    dense = np.ascontiguousarray(dense)
    free = np.zeros(len(dense), dtype=np.bool_)
    k.free_batch(model, dense, free)
    assert free.all(), f"{name}: {int((~free).sum())} of {len(dense)} certified states collide (spheres)"
    pick = dense[rng.choice(len(dense), size=min(400, len(dense)), replace=False)]
    assert not np.asarray(scene.in_collision(pick, exact=True)).any()


@pytest.mark.parametrize("which", range(5))
def test_certified_edges_agree_with_every_state(scenes, which):
    """`motion_batch` (certified, distance tables at every state) == all states at the resolution free
    (`free_batch`), on random edges of 0.1-3 rad from free states: no false free, no false hit."""
    name, scene = scenes[which]
    model = scene._kernel_model()
    k = _kernels.load() or _kernels
    rng = np.random.default_rng(5 + which)
    Q0 = _free_states(scene, 3000, rng)
    D = rng.normal(size=Q0.shape)
    D *= rng.uniform(0.1, 3.0, size=(len(Q0), 1)) / np.linalg.norm(D, axis=1, keepdims=True)
    Q0, Q1 = np.ascontiguousarray(Q0), np.ascontiguousarray(Q0 + D)
    got = np.zeros(len(Q0), dtype=np.bool_)
    k.motion_batch(model, Q0, Q1, STEP, got)
    pieces = np.maximum(1, np.ceil(np.linalg.norm(D, axis=1) / STEP).astype(int))
    S = np.ascontiguousarray(np.concatenate([Q0[i] + (np.arange(p + 1) / p)[:, None] * D[i]
                                             for i, p in enumerate(pieces)]))
    ok = np.zeros(len(S), dtype=np.bool_)
    k.free_batch(model, S, ok)
    want = np.logical_and.reduceat(ok, np.concatenate([[0], np.cumsum(pieces + 1)[:-1]]))
    assert np.array_equal(got, want), f"{name}: {int((got & ~want).sum())} false free, {int((~got & want).sum())}"
    assert got.any() and (~got).any()
