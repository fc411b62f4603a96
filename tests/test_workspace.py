"""kinchain.workspace on this machine: maps against closed forms, a second computation and direct IK."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from kinchain import Link, SerialRobot, models, so3, workspace
from kinchain.workspace import _chunks

L1, L2 = 1.0, 0.6


@pytest.fixture(scope="module")
def arm2r():
    return models.planar(2, lengths=[L1, L2])


def _square_radii(m):
    """Smallest and largest distance from the z axis of each voxel's x-y square, (nx, ny)."""
    c = m.centres()[:, :, 0, :2]
    h = m.voxel / 2
    near = np.maximum(np.abs(c) - h, 0.0)
    far = np.abs(c) + h
    return np.linalg.norm(near, axis=-1), np.linalg.norm(far, axis=-1)


def test_planar_2r_reaches_exactly_the_annulus(arm2r):
    v = 0.1
    m = workspace.reachability(arm2r, 200_000, voxel=v, bounds=[[-1.7, 1.7], [-1.7, 1.7], [-v / 2, v / 2]],
                               manipulability=False, workers=1)
    assert m.shape == (34, 34, 1)
    assert int(m.counts.sum()) == 200_000          # every tool position fell in the box
    r_min, r_max = _square_radii(m)
    inside = (r_min >= abs(L1 - L2)) & (r_max <= L1 + L2)
    outside = (r_max < abs(L1 - L2)) | (r_min > L1 + L2)
    assert inside.sum() > 500 and outside.sum() > 100
    assert np.all(m.counts[:, :, 0][inside] > 0)
    assert np.all(m.counts[:, :, 0][outside] == 0)
    assert m.volume() == pytest.approx(m.reachable.sum() * v**3)


def test_restricted_joint_range_leaves_its_sector_empty():
    arm = SerialRobot([Link(a=1.0, qlim=(0.0, np.pi / 2)), Link(a=0.5)], name="quarter")
    v = 0.1
    m = workspace.reachability(arm, 200_000, voxel=v, bounds=[[-1.6, 1.6], [-1.6, 1.6], [-v / 2, v / 2]],
                               manipulability=False, workers=1)
    c = m.centres()[:, :, 0, :2]
    # distance of each centre to the arc of elbow positions (radius 1, angles 0..pi/2)
    ang = np.arctan2(c[..., 1], c[..., 0])
    on_arc = (ang >= 0) & (ang <= np.pi / 2)
    d_ends = np.minimum(np.linalg.norm(c - [1.0, 0.0], axis=-1), np.linalg.norm(c - [0.0, 1.0], axis=-1))
    d_arc = np.where(on_arc, np.abs(np.linalg.norm(c, axis=-1) - 1.0), d_ends)
    half_diag = v / np.sqrt(2)
    empty = d_arc - half_diag > 0.5         # no point of the voxel within the forearm's reach
    full = (d_arc + half_diag < 0.5) & (d_arc - half_diag > 0.0)
    counts = m.counts[:, :, 0]
    assert np.all(counts[empty] == 0)
    assert np.all(counts[full] > 0)
    third_quadrant = (c[..., 0] < -0.6) & (c[..., 1] < -0.6)
    assert third_quadrant.sum() > 20 and np.all(counts[third_quadrant] == 0)


def test_map_equals_a_histogram_of_the_documented_samples():
    """The seed contract (chunk i <- SeedSequence(seed).spawn(n)[i], blocks of 2**13 with directions) by hand."""
    puma = models.puma560()
    samples, chunk, seed, v = 50_000, 20_000, 7, 0.2
    m = workspace.reachability(puma, samples, voxel=v, seed=seed, chunk=chunk, directions=12, workers=1)
    nchunks = -(-samples // chunk)
    children = np.random.SeedSequence(seed).spawn(nchunks)
    lo, hi = puma.qlim[:, 0], puma.qlim[:, 1]
    qs = []
    for i, ss in enumerate(children):
        g = np.random.default_rng(ss)
        n_i = min(chunk, samples - i * chunk)
        for start in range(0, n_i, 1 << 13):    # direction bins use blocks of 2**13
            qs.append(g.uniform(lo, hi, size=(min(1 << 13, n_i - start), puma.n)))
    q = np.concatenate(qs)
    T = puma.fk(q)
    edges = [m.origin[d] + v * np.arange(m.shape[d] + 1) for d in range(3)]
    hist, _ = np.histogramdd(T[:, :3, 3], bins=edges)
    np.testing.assert_array_equal(m.counts, hist.astype(np.int64))
    ijk = m.index_of(T[:, :3, 3])
    w = np.prod(np.linalg.svd(puma.jacobian(q), compute_uv=False), axis=-1)   # the SVD, not the map's QR pass
    flat = np.ravel_multi_index(ijk.T, m.shape)
    order = np.lexsort((w, flat))                      # by voxel, then value: the last of each run is the max
    last = np.r_[np.flatnonzero(np.diff(flat[order])), len(order) - 1]
    best = np.full(m.shape, -np.inf).reshape(-1)
    best[flat[order][last]] = w[order][last]
    np.testing.assert_allclose(m.manipulability_max.reshape(-1), best, rtol=1e-12, atol=1e-15)
    # direction bins: the tool z axis nearest to each Fibonacci direction
    dirs = workspace.fibonacci_sphere(12)
    k = np.argmax(T[:, :3, 2] @ dirs.T, axis=-1)
    dc = np.zeros(m.shape + (12,), np.int64)
    np.add.at(dc, (ijk[:, 0], ijk[:, 1], ijk[:, 2], k), 1)
    np.testing.assert_array_equal(m.direction_counts, dc)
    np.testing.assert_array_equal(m.direction_counts.sum(axis=-1), m.counts)


def test_spawn_key_is_the_spawned_child():
    for i in (0, 3, 99):
        a = np.random.default_rng(np.random.SeedSequence(5).spawn(100)[i]).random(4)
        np.testing.assert_array_equal(_chunks.chunk_rng(5, i).random(4), a)


def test_fibonacci_sphere_is_unit_and_balanced():
    d = workspace.fibonacci_sphere(200)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-12)
    assert abs(d[:, 2].sum()) < 1e-9                # z levels symmetric about the equator
    assert np.linalg.norm(d.mean(axis=0)) < 0.01
    # near-uniform: every direction's nearest neighbour is about the spacing sqrt(4 pi / K)
    g = d @ d.T
    np.fill_diagonal(g, -2)
    nn = np.arccos(np.clip(g.max(axis=1), -1, 1))
    spacing = np.sqrt(4 * np.pi / 200)
    assert 0.6 * spacing < nn.min() and nn.max() < 1.3 * spacing


def _documented_poses(centre, directions, rolls):
    """docs/workspace.md: z = d, x0 = normalize(e x d) (e = ez, or ex when |d_z| > 0.9), y = z x x, roll about z."""
    T = []
    for d in directions:
        e = np.array([1.0, 0, 0]) if abs(d[2]) > 0.9 else np.array([0, 0, 1.0])
        x = np.cross(e, d)
        x /= np.linalg.norm(x)
        R0 = np.column_stack([x, np.cross(d, x), d])
        for j in range(rolls):
            R = R0 @ so3.from_axis_angle([0, 0, 1], 2 * np.pi * j / rolls)
            M = np.eye(4)
            M[:3, :3], M[:3, 3] = R, centre
            T.append(M)
    return np.array(T).reshape(len(directions), rolls, 4, 4)


@pytest.fixture(scope="module")
def puma_cmap():
    return workspace.capability(models.puma560(), voxel=0.25, directions=10, rolls=3, envelope=100_000, workers=1)


def test_capability_index_agrees_with_direct_ik(puma_cmap, rng):
    puma, c = models.puma560(), puma_cmap
    assert c.method == "ik_all" and c.ik_tried == int(c.tried.sum()) * 30
    tried = np.argwhere(c.tried)
    picks = tried[rng.choice(len(tried), size=6, replace=False)]
    untried = np.argwhere(~c.tried)
    picks = np.concatenate([picks, untried[rng.choice(len(untried), size=4, replace=False)]])
    for ijk in picks:
        centre = c.origin + (ijk + 0.5) * c.voxel
        T = _documented_poses(centre, c.directions, c.rolls)
        sol = puma.ik_all(T.reshape(-1, 4, 4))
        ok = sol.within_limits.any(axis=-1)
        # FK of every accepted solution reproduces its pose
        first = np.argmax(sol.within_limits, axis=-1)
        q = sol.q[np.arange(len(ok)), first][ok]
        np.testing.assert_allclose(puma.fk(q), T.reshape(-1, 4, 4)[ok], atol=1e-8)
        direct = ok.reshape(len(c.directions), c.rolls).sum(axis=-1)
        np.testing.assert_array_equal(c.solved[tuple(ijk)], direct)
        assert c.index[tuple(ijk)] == pytest.approx(direct.sum() / 30)
    assert c.ik_solved == int(c.solved.sum()) and 0 < c.ik_solved < c.ik_tried


def test_numerical_ik_map_is_bounded_by_the_closed_form(puma_cmap):
    puma = models.puma560()
    num = workspace.capability(puma, voxel=0.25, directions=10, rolls=3, envelope=100_000, method="ik",
                               ik_options={"restarts": 10, "method": "numeric"}, workers=1)
    assert num.method == "ik"
    np.testing.assert_array_equal(num.tried, puma_cmap.tried)
    assert np.all(num.solved <= puma_cmap.solved)            # ik_all finds every solution there is
    assert num.ik_solved > 0.8 * puma_cmap.ik_solved          # and numerical IK finds most of them


def test_base_placement_finds_a_verified_base(puma_cmap):
    puma = models.puma560()
    T_down = se3_pose(np.pi, [1.0, 1.0, 0.2])
    targets = np.stack([T_down, se3_pose(np.pi, [1.2, 1.0, 0.2])])
    plan = workspace.base_placement(puma_cmap, targets, x=np.linspace(-1.0, 3.0, 9), y=np.linspace(-1.0, 3.0, 9),
                                    robot=puma, top=3)
    assert plan.candidates.shape == (81 * 8, 3) and np.all(np.diff(plan.score) <= 0)
    assert plan.score[0] > 0 and plan.reached.shape == (3, 2) and plan.reached[0].any()
    for c in range(3):   # verification is exact: FK of the reported q, and ik_all from that base
        T_base = np.linalg.inv(plan.T_world_base[c]) @ targets
        direct = puma.ik_all(T_base).within_limits.any(axis=-1)
        np.testing.assert_array_equal(plan.reached[c], direct)
        for j in np.flatnonzero(plan.reached[c]):
            np.testing.assert_allclose(plan.T_world_base[c] @ puma.fk(plan.q[c, j]), targets[j], atol=1e-8)
        assert np.all(np.isnan(plan.q[c][~plan.reached[c]]))
    # bases more than 1.6 m from both targets: scored 0 (outside the map cube of half-width 1.125 m)
    far = np.flatnonzero(np.hypot(plan.candidates[:, 0] - 1.1, plan.candidates[:, 1] - 1.0) > 1.7)
    assert far.size and np.all(plan.score[far] == 0)


def se3_pose(rx, p):
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = so3.rotx(rx), p
    return M


def test_save_load_round_trip_and_wrong_robot(tmp_path, arm2r):
    m = workspace.reachability(arm2r, 20_000, voxel=0.2, directions=4, workers=1)
    path = m.save(tmp_path / "m.npz")
    back = workspace.WorkspaceMap.load(path, robot=arm2r)
    for name in ("origin", "counts", "manipulability_max", "direction_counts", "directions"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    assert back.params == m.params and back.seed == 0 and back.robot_name == "planar2" and back.version
    with pytest.raises(ValueError, match="made for robot 'planar2'"):
        workspace.WorkspaceMap.load(path, robot=models.planar(2, lengths=[1.0, 0.7]))
    with pytest.raises(ValueError, match="not a CapabilityMap"):
        workspace.CapabilityMap.load(path)
    raw = bytearray(pathlib.Path(path).read_bytes())
    (tmp_path / "cut.npz").write_bytes(bytes(raw[: len(raw) // 2]))
    with pytest.raises(ValueError, match="corrupted"):
        workspace.WorkspaceMap.load(tmp_path / "cut.npz")
    flipped = raw.copy()
    mid = len(raw) // 3
    flipped[mid:mid + 64] = bytes(b ^ 0xFF for b in raw[mid:mid + 64])
    (tmp_path / "flip.npz").write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match="corrupted"):
        workspace.WorkspaceMap.load(tmp_path / "flip.npz")


def test_capability_save_load(tmp_path, puma_cmap):
    back = workspace.CapabilityMap.load(puma_cmap.save(tmp_path / "c.npz"), robot=models.puma560())
    np.testing.assert_array_equal(back.solved, puma_cmap.solved)
    np.testing.assert_array_equal(back.index, puma_cmap.index)
    assert (back.ik_tried, back.ik_solved, back.method) == (puma_cmap.ik_tried, puma_cmap.ik_solved, "ik_all")


def test_interrupted_run_resumes_to_the_same_map(tmp_path, monkeypatch, arm2r):
    kw = {"samples": 60_000, "voxel": 0.2, "chunk": 10_000, "workers": 1}
    fresh = workspace.reachability(arm2r, **kw)
    real, calls = _chunks.reach_chunk, []

    def dying(i, task, robot, single_thread=False):
        calls.append(i)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(i, task, robot, single_thread)

    path = tmp_path / "part.npz"
    monkeypatch.setattr(_chunks, "reach_chunk", dying)
    with pytest.raises(KeyboardInterrupt):
        workspace.reachability(arm2r, path=path, **kw)
    with pytest.raises(ValueError, match="partial map \\(3 of 6 chunks\\)"):
        workspace.WorkspaceMap.load(path)
    calls.clear()
    monkeypatch.setattr(_chunks, "reach_chunk", lambda *a: (calls.append(a[0]), real(*a))[1])
    resumed = workspace.reachability(arm2r, path=path, resume=True, **kw)
    assert calls == [3, 4, 5]
    np.testing.assert_array_equal(resumed.counts, fresh.counts)
    np.testing.assert_array_equal(resumed.manipulability_max, fresh.manipulability_max)
    with pytest.raises(ValueError, match="other parameters"):
        workspace.reachability(arm2r, path=path, resume=True, **{**kw, "samples": 70_000})


def test_local_pool_gives_the_same_map(arm2r):
    kw = {"samples": 40_000, "voxel": 0.2, "chunk": 10_000}
    a = workspace.reachability(arm2r, workers=1, **kw)
    b = workspace.reachability(arm2r, workers=2, **kw)
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_array_equal(a.manipulability_max, b.manipulability_max)


@pytest.mark.parametrize("kwargs, match", [
    ({"voxel": 0.0}, "`voxel` must be finite and > 0"),
    ({"voxel": -0.1}, "`voxel` must be finite and > 0"),
    ({"samples": 0}, "`samples` must be an int >= 1"),
    ({"samples": 2.5}, "`samples` must be an int >= 1"),
    ({"bounds": [[1, -1], [-1, 1], [-1, 1]]}, "`bounds` must be .* min < max"),
    ({"bounds": [[-1, 1], [-1, 1]]}, "`bounds` must be"),
    ({"directions": -1}, "`directions` must be an int >= 0"),
    ({"chunk": 0}, "`chunk` must be an int >= 1"),
])
def test_bad_input(arm2r, kwargs, match):
    args = {"samples": 1000, "voxel": 0.1, **kwargs}
    with pytest.raises(ValueError, match=match):
        workspace.reachability(arm2r, args.pop("samples"), voxel=args.pop("voxel"), **args)


def test_unlimited_prismatic_joint_needs_bounds():
    slider = SerialRobot([Link(a=0.0, joint="prismatic", name="slide"), Link(a=0.5)], name="slider")
    with pytest.raises(ValueError, match="prismatic joint\\(s\\) slide of slider have no \\(finite\\) qlim"):
        workspace.reachability(slider, 1000, voxel=0.1)
    m = workspace.reachability(slider, 20_000, voxel=0.1, bounds=[[-1, 1], [-1, 1], [-1, 1]], manipulability=False,
                               workers=1)
    assert m.counts.sum() > 0
    # the slide moves the arm along z (d): positions inside the box on every z layer
    assert np.all(m.reachable.any(axis=(0, 1)))


def test_capability_bad_input():
    puma = models.puma560()
    with pytest.raises(ValueError, match="`rolls` must be an int >= 1"):
        workspace.capability(puma, voxel=0.2, rolls=0)
    with pytest.raises(ValueError, match="`method` must be 'ik_all' or 'ik'"):
        workspace.capability(puma, voxel=0.2, method="jacobian")
    with pytest.raises(ValueError, match="`ik_options` may not set rng"):
        workspace.capability(puma, voxel=0.2, method="ik", ik_options={"rng": 1})


def test_memory_is_bounded_by_the_chunk_not_the_samples(arm2r):
    import tracemalloc

    def peak(samples):
        tracemalloc.start()
        workspace.reachability(arm2r, samples, voxel=0.1, chunk=2**16, manipulability=False, workers=1)
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top

    small, large = peak(2**16), peak(2**19)        # 8 times the samples
    assert large < 1.5 * small


def test_plot_slice_shows_the_map_layer(arm2r):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from kinchain import plot

    m = workspace.reachability(arm2r, 20_000, voxel=0.2, manipulability=False, workers=1)
    ax = plot.workspace(m, z=0.0)
    k = int(m.index_of([0.0, 0.0, 0.0])[2])
    shown = np.ma.filled(ax.images[0].get_array(), np.nan)
    expected = np.where(m.reachable[:, :, k], m.counts[:, :, k], np.nan).T
    np.testing.assert_array_equal(shown, expected)
    assert ax.images[0].get_extent() == pytest.approx([m.origin[0], m.origin[0] + m.shape[0] * 0.2,
                                                       m.origin[1], m.origin[1] + m.shape[1] * 0.2])
    ax3 = plot.workspace(m, kind="3d")
    assert len(ax3.collections[0].get_offsets()) == int(m.reachable.sum())
    with pytest.raises(ValueError, match="`z` = 5.0 is outside the map"):
        plot.workspace(m, z=5.0)
    with pytest.raises(ValueError, match="`kind` must be 'slice' or '3d'"):
        plot.workspace(m, kind="top")
    plt.close("all")


def test_seven_joint_capability_sweeps_the_free_joint(rng):
    """Panda: method 'ik_all' holds q7 at `free_samples` values; the map equals that sweep done by hand,
    every accepted pose has an FK-verified in-limit solution, and numerical IK agrees on nearly every pose."""
    panda = models.panda()
    c = workspace.capability(panda, voxel=0.3, directions=8, rolls=2, envelope=20_000, free_samples=12, workers=1)
    assert c.method == "ik_all" and c.params["free_samples"] == 12
    free = np.linspace(*panda.qlim[6], 12)
    tried = np.argwhere(c.tried)
    agree = total = 0
    for ijk in tried[rng.choice(len(tried), size=5, replace=False)]:
        T = _documented_poses(c.origin + (ijk + 0.5) * c.voxel, c.directions, c.rolls).reshape(-1, 4, 4)
        sol = panda.ik_all(T[:, None], free=free)                       # (P, 12, k, 7)
        inl = sol.within_limits.reshape(len(T), -1)
        ok = inl.any(axis=-1)
        q = sol.q.reshape(len(T), -1, 7)[np.arange(len(T)), np.argmax(inl, axis=-1)][ok]
        assert panda.within_limits(q).all()
        np.testing.assert_allclose(panda.fk(q), T[ok], atol=1e-8)
        np.testing.assert_array_equal(c.solved[tuple(ijk)], ok.reshape(len(c.directions), c.rolls).sum(axis=-1))
        num = np.asarray(panda.ik(T, method="numerical", restarts=30, rng=0).success)
        agree += int(np.sum(num == ok))
        total += len(T)
    assert total > 0 and agree >= 0.9 * total, (agree, total)     # 78 of 80 when written
    assert 0 < c.ik_solved < c.ik_tried
