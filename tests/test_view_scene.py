"""The collision scene in the browser view (view.html(robot, scene=...)), in a real headless Chromium.

The page checks the sphere model itself (scene.js); here its verdicts are compared with
`scene.in_collision` on random configurations of the MotionBenchMaker Panda among obstacles of
every kind, the links it draws red with `scene.colliding_pairs(q, exact=False)`, and its toggles.
"""

from __future__ import annotations

import numpy as np
import pytest

from kinchain import load_robot, se3, so3, traj

collision = pytest.importorskip("kinchain.collision")
pytest.importorskip("trimesh")
import test_view_browser as _vb  # noqa: E402  (skips there skip here)

Opened = _vb.Opened


@pytest.fixture(scope="module")
def panda(data_dir):
    folder = data_dir / "mbm" / "panda"
    with pytest.warns(UserWarning):    # its visual meshes are not shipped (README): one URDF warning
        return load_robot(folder / "panda.urdf", tip="panda_link8", package_dirs=[folder])


@pytest.fixture(scope="module")
def scene(panda, data_dir):
    """Every obstacle kind the sphere check knows (box, sphere, cylinder, capsule, mesh, points), around the arm."""
    s = collision.Scene(panda, srdf=data_dir / "mbm" / "panda" / "panda.srdf", padding=0.003)
    s.add_box("table", se3.from_rt(so3.rotz(0.3), [0.6, 0.0, 0.1]), (0.3, 0.6, 0.05))
    s.add_sphere("ball", [0.0, 0.5, 0.5], 0.15)
    s.add_cylinder("post", se3.from_rt(so3.rotx(0.4), [-0.4, -0.3, 0.4]), 0.8, 0.06)
    s.add_capsule("bar", se3.from_rt(so3.roty(1.2), [0.3, -0.45, 0.6]), 0.5, 0.05)
    V = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0.3, 0], [0, 0, 0.3]], dtype=float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    s.add_mesh("wedge", se3.transl([-0.5, 0.3, 0.3]), (V, F))
    s.add_points("cloud", np.random.default_rng(5).uniform([0.2, 0.3, 0.8], [0.5, 0.6, 1.0], (40, 3)), 0.02)
    return s


@pytest.fixture(scope="module")
def page(browser, tmp_path_factory, panda, scene):
    """One page of the scene (no trajectory) for the tests that only query it, move the sliders or toggle layers
    (each leaves the layers as it found them); opening a page is the costly part (bundle, SwiftShader)."""
    opened = Opened(browser, tmp_path_factory.mktemp("scene-page"), panda, scene=scene)
    yield opened
    opened.close()        # no page errors, no request beyond the page itself, over all the tests that used it


def _q(panda, count, seed):
    return panda.random_q(count, rng=seed)


def test_page_checks_what_the_scene_checks(page, panda, scene):
    info = page.js("window.kinchain.sceneInfo")
    assert info["obstacles"] == list(scene.names) and info["links"] == list(scene.links)
    Q = _q(panda, 600, 1)
    want = scene.in_collision(Q)
    got = np.array(page.js("Q => window.kinchain.inCollisionBatch(Q)", Q.tolist()))
    margin = np.array(page.js("Q => window.kinchain.collisionMarginBatch(Q)", Q.tolist()))
    clear = np.abs(margin) > 1e-9          # away from the touching boundary, where rounding may differ
    assert clear.mean() > 0.99
    np.testing.assert_array_equal(got[clear], want[clear])
    np.testing.assert_array_equal(got, margin <= 0)           # the verdict is the margin's sign
    assert min(want.sum(), (~want).sum()) >= 20, want.mean()  # both verdicts are exercised
    # each obstacle kind is hit somewhere (the pairs of 200 colliding configurations, in one call to the page)
    pairs = page.js("Qs => Qs.map(q => window.kinchain.collidingPairs(q))", Q[want][:200].tolist())
    hit = {b for found in pairs for _, b in found}
    assert set(scene.names) <= hit | set(scene.links), hit
    assert page.errors == []


def test_links_in_collision_turn_red_as_the_sliders_move(page, panda, scene):
    Q = _q(panda, 60, 2)
    states = scene.in_collision(Q)
    for q in (Q[np.flatnonzero(states)[:3]].tolist() + Q[np.flatnonzero(~states)[:2]].tolist()):
        page.js("q => window.kinchain.setQ(q)", q)
        pairs = scene.colliding_pairs(np.array(q), exact=False)
        red = set(page.js("window.kinchain.redLinks()"))
        want = {a for a, _ in pairs} | {b for _, b in pairs if b in scene.links}
        assert set(page.js("window.kinchain.collidingLinks()")) == want
        assert red == want & {c.link for c in panda.collisions}
        status = page.page.inner_text("#kc-collide-status")
        assert status.startswith("free") if not pairs else status.startswith("in collision (sphere model): ")
        assert sorted(map(tuple, page.js("window.kinchain.collidingPairs()"))) == sorted(pairs)
    # a slider drag (a real input event) re-checks too
    slider = page.page.locator('input.kc-joint[data-joint="1"]')
    slider.fill(str(float(np.rad2deg(panda.qlim[1, 1]))))
    q = np.array(page.js("window.kinchain.getQ()"))
    assert page.js("window.kinchain.inCollision()") == bool(scene.in_collision(q))
    assert page.errors == []


def test_toggles_show_the_layers(page, panda, tmp_path):
    initial = {"obstacles": True, "collision": False, "spheres": False}
    assert page.js("window.kinchain.sceneLayers()") == initial
    boxes = ("#kc-show-collision", "#kc-show-spheres", "#kc-show-obstacles")
    for box in boxes:
        page.page.click(box)
    assert page.js("window.kinchain.sceneLayers()") == {"obstacles": False, "collision": True, "spheres": True}
    assert page.js("window.kinchain.sceneInfo.collisionShapes") == len(panda.collisions)
    page.page.screenshot(path=str(tmp_path / "layers.png"))
    for box in boxes:                    # and back: the checkboxes switch both ways
        page.page.click(box)
    assert page.js("window.kinchain.sceneLayers()") == initial
    assert page.errors == []


def test_a_planned_trajectory_plays_in_its_scene(browser, tmp_path, panda, scene):
    """A move from a free configuration through a colliding one to another free one: the frames in collision
    are the ones the scene finds, and playing it ends free at its last row."""
    free = _q(panda, 200, 3)
    free = free[~scene.in_collision(free)]
    hit = _q(panda, 200, 4)
    hit = hit[scene.in_collision(hit)]
    through = traj.via_points([free[0], hit[0], free[1]], durations=1.0, t=31)
    page = Opened(browser, tmp_path / "q", panda, scene=scene, trajectory=through)
    frames = page.js("window.kinchain.trajectoryCollisions()")
    want = np.flatnonzero(scene.in_collision(through.q)).tolist()
    assert frames and frames == want and len(want) < 31          # frames of both kinds
    assert f"{len(frames)} of 31 frames in collision" in page.page.inner_text("#kc-scene-info")
    last = page.page.evaluate("window.kinchain.play()")
    assert last == 30
    np.testing.assert_allclose(page.js("window.kinchain.getQ()"), through.q[-1], atol=1e-12)
    assert page.js("window.kinchain.inCollision()") is False and not scene.in_collision(through.q[-1])
    assert page.page.inner_text("#kc-collide-status").startswith("free")
    page.close()


def test_scene_of_another_robot_is_refused(panda, scene):
    from kinchain import models, view
    with pytest.raises(ValueError, match=r"`scene` was built for panda \(7 joints\), not for puma560"):
        view.html(models.puma560(), scene=scene)
