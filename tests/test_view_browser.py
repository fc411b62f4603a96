"""kinchain.view in a real headless browser: Debian's chromium driven by PyPI playwright.

One browser per module (software WebGL through SwiftShader; tests/conftest.py's `browser`). Every page is
saved into an empty folder and opened from file://; every request is routed and
any request other than the page itself fails the test. Where no browser is
found the module skips with one reason (`.ci/browser-setup` installs it).
"""

from __future__ import annotations

import pathlib
import shutil
import types
import warnings

import numpy as np
import pytest

from kinchain import models, se3, so3, traj, view
from kinchain.cli._common import format_matrix

sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright: pip install -e '.[test]'")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    pytest.skip("no Chromium found (Debian package `chromium`; run .ci/browser-setup)", allow_module_level=True)

URDFS = ["double_pendulum.urdf", "kuka_iiwa.urdf", "panda.urdf:panda_hand_tcp", "panda.urdf:panda_rightfinger",
         "ur10_robot.urdf:tool0", "ur5_robot.urdf:tool0", "view_primitives.urdf"]


class Opened:
    """A page opened from its own empty folder, with every request recorded."""

    def __init__(self, browser, folder: pathlib.Path, robot, q=None, **kwargs):
        folder.mkdir(parents=True, exist_ok=True)
        assert not any(folder.iterdir()), "the page must be the only file in its folder"
        self.path = view.save(robot, folder / "page.html", q, **kwargs)
        self.url = self.path.resolve().as_uri()
        self.requests: list[str] = []
        self.errors: list[str] = []
        self.page = browser.new_page()
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.route("**/*", self._route)
        self.page.goto(self.url)
        self.page.wait_for_function("window.kinchain && window.kinchain.ready === true", timeout=30000)

    def _route(self, route):
        url = route.request.url
        self.requests.append(url)
        if url == self.url:
            route.continue_()
        else:
            route.abort()

    def js(self, expr, arg=None):
        return self.page.evaluate(expr, arg)

    def close(self):
        assert self.errors == [], self.errors
        assert self.requests == [self.url], f"requests left the page: {self.requests}"
        self.page.close()


@pytest.fixture
def opened(browser, tmp_path):
    pages = []

    def open_(robot, q=None, **kwargs):
        pages.append(Opened(browser, tmp_path / f"p{len(pages)}", robot, q, **kwargs))
        return pages[-1]
    yield open_
    for p in pages:
        p.close()


def _load(name, urdf_dir):
    if ".urdf" in name:
        from kinchain import load_robot
        path, _, tip = name.partition(":")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_robot(urdf_dir / path, tip=tip or None)
    return getattr(models, name)()


def _assert_pose(T_page, T_ref, scale):
    T_page = np.asarray(T_page, dtype=float).reshape(T_ref.shape)
    np.testing.assert_allclose(T_page[..., :3, :3], T_ref[..., :3, :3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(T_page[..., :3, 3], T_ref[..., :3, 3], rtol=0, atol=1e-12 * max(1.0, scale))


@pytest.mark.parametrize("name", [*models.names(), *URDFS])
def test_tool_pose_equals_fk(opened, name, urdf_dir):
    robot = _load(name, urdf_dir)
    q = robot.random_q(12, rng=np.random.default_rng(7))
    p = opened(robot)
    poses = p.js("qs => qs.map(q => { window.kinchain.setQ(q); return window.kinchain.toolPose(); })", q.tolist())
    _assert_pose(poses, robot.fk(q), float(np.abs(robot.fk(q)[..., :3, 3]).max()))
    assert p.js("window.kinchain.n") == robot.n
    assert p.js("window.kinchain.jointNames") == list(robot.joint_names)
    np.testing.assert_array_equal(p.js("window.kinchain.getQ()"), q[-1])


def test_mimic_chain_and_modified_dh(opened, rng):
    """A coupled (mimic) chain: the page applies v = coupling q + qoffset as robot.fk does."""
    from kinchain import SerialRobot
    from kinchain.robot.chain import Chain

    base = models.panda().chain
    m = base.n_motions
    coupling = np.zeros((m, m - 1))
    coupling[:m - 1, :] = np.eye(m - 1)
    coupling[m - 1, 1] = -0.5                                   # the last joint follows joint 2
    ch = Chain(base=base.base, pre=base.pre, axis=base.axis, prismatic=base.prismatic,
               qoffset=base.qoffset + 0.1, post=base.post, tool=base.tool, coupling=coupling)
    robot = SerialRobot.from_chain(ch, name="mimic")
    q = rng.uniform(-2, 2, size=(8, robot.n))
    p = opened(robot)
    poses = p.js("qs => qs.map(q => { window.kinchain.setQ(q); return window.kinchain.toolPose(); })", q.tolist())
    _assert_pose(poses, robot.fk(q), 1.0)
    frames = p.js("q => window.kinchain.fkAll(q)", q[0].tolist())
    _assert_pose(frames, robot.fk_all(q[0]), 1.0)


def test_slider_moves_arm_pose_and_drawing(opened, lecture_arm):
    p = opened(lecture_arm, [0.0, -90.0, 0.0, 0.0], degrees=True)
    canvas = p.page.locator("#kc-scene canvas")
    before = _pixels(canvas.screenshot())
    tool_before = p.js("window.kinchain.toolScreen()")
    slider = p.page.locator('input.kc-joint[data-joint="1"]')
    box = slider.bounding_box()
    p.page.mouse.click(box["x"] + 0.2 * box["width"], box["y"] + box["height"] / 2)   # a real click on the track
    value = float(slider.input_value())
    q = np.array(p.js("window.kinchain.getQ()"))
    assert -125.0 < value < -95.0                        # 20 % along [-180, 180] deg (the thumb was at -90)
    np.testing.assert_allclose(q, [0.0, np.deg2rad(value), 0.0, 0.0], atol=1e-12)
    assert p.page.locator("#kc-pose").inner_text() == format_matrix(lecture_arm.fk(q))
    p.page.wait_for_timeout(100)
    after = _pixels(canvas.screenshot())
    changed = np.any(np.abs(after.astype(int) - before.astype(int)) > 30, axis=-1)
    assert changed.mean() > 0.002, "the drawing did not change"
    assert changed.mean() < 0.5, "more than the arm changed (the camera must stay)"
    origin = canvas.bounding_box()
    for x, y in (tool_before, p.js("window.kinchain.toolScreen()")):        # where the tool was and is now
        r, c = int(y - origin["y"]), int(x - origin["x"])
        assert 0 <= r < changed.shape[0] and 0 <= c < changed.shape[1], "the tool left the picture"
        assert changed[max(r - 6, 0):r + 7, max(c - 6, 0):c + 7].any(), "the drawing did not change at the tool"
    assert np.isfinite(p.js("window.kinchain.lastUpdateMs")), "the slider handler records its time (bench/view.py)"


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def test_readout_position_rpy_and_config_buttons(opened, puma):
    p = opened(puma)
    p.page.locator('button.kc-config[data-config="ready"]').click() if "ready" in puma.configs else None
    name = next(iter(puma.configs))
    p.page.locator(f'button.kc-config[data-config="{name}"]').click()
    q = np.array(p.js("window.kinchain.getQ()"))
    np.testing.assert_allclose(q, puma.configs[name], atol=0)
    T = puma.fk(q)
    assert p.page.locator("#kc-pose").inner_text() == format_matrix(T)
    text = p.page.locator("#kc-xyzrpy").inner_text()
    rpy = [float(x) for x in text.split("rpy [deg]:")[1].split()]
    np.testing.assert_allclose(rpy, so3.to_rpy(T[:3, :3], degrees=True), atol=0.006)
    xyz = [float(x) for x in text.split("xyz [m]:")[1].split("\n")[0].split()]
    np.testing.assert_allclose(xyz, T[:3, 3], atol=6e-5)
    assert p.page.locator("#kc-dh tr").count() == puma.n + 1


def test_play_reaches_last_frame_at_fk_of_last_row(opened, lecture_arm):
    move = traj.quintic(lecture_arm.configs["home"], lecture_arm.configs["shown"], 25, duration=0.4)
    p = opened(lecture_arm, trajectory=move)
    last = p.js("window.kinchain.play()")
    assert last == 24 and p.js("window.kinchain.frame") == 24
    _assert_pose(p.js("window.kinchain.toolPose()"), lecture_arm.fk(move.q[-1]), 300.0)
    assert p.page.locator("#kc-pose").inner_text() == format_matrix(lecture_arm.fk(move.q[-1]))
    p.page.locator("#kc-scrub").fill("3")
    np.testing.assert_array_equal(p.js("window.kinchain.getQ()"), move.q[3])


def test_ik_in_page_rechecked_by_fk(opened, puma, rng):
    q_goal = puma.random_q(1, rng=rng)[0]
    T_goal = puma.fk(q_goal)
    p = opened(puma)
    res = p.js("T => window.kinchain.solveIK(T)", T_goal.reshape(-1).tolist())
    assert res["success"] is True
    q = np.array(res["q"])
    assert bool(puma.within_limits(q))
    err_p, err_r = se3.distance(puma.fk(q), T_goal)
    assert err_p <= 1e-9 * puma.chain.length_scale and err_r <= 1e-9
    # through the panel: typed xyz + rpy (deg), the status says solved, the arm is there
    rpy = so3.to_rpy(T_goal[:3, :3], degrees=True)
    for name, v in zip(["x", "y", "z", "roll", "pitch", "yaw"], [*T_goal[:3, 3], *rpy]):
        p.page.locator(f"#kc-ik-{name}").fill(repr(float(v)))
    p.page.locator("#kc-ik-solve").click()
    assert p.page.locator("#kc-ik-status").inner_text().startswith("solved")
    err_p, err_r = se3.distance(puma.fk(np.array(p.js("window.kinchain.getQ()"))), T_goal)
    assert err_p <= 1e-9 * puma.chain.length_scale and err_r <= 1e-9


def test_ik_in_page_reports_failure_honestly(opened, puma):
    far = se3.transl([5.0, 0.0, 0.0])                        # 5 m: beyond the Puma's reach
    p = opened(puma)
    res = p.js("T => window.kinchain.solveIK(T, {restarts: 2})", far.reshape(-1).tolist())
    assert res["success"] is False
    err_p, _ = se3.distance(puma.fk(np.array(res["q"])), far)
    assert res["positionError"] == pytest.approx(err_p, rel=1e-9) and err_p > 1.0


# -- visuals (robot.visuals, visual-spec.md): drawn at fk_all[frame] @ T_frame_visual ------------------
def _stand_in_visual(**kw):
    base = {"link": "l", "frame": 0, "T_frame_visual": np.eye(4), "origin": np.eye(4), "geometry": "box",
            "size": (0.1, 0.1, 0.1), "mesh": None, "mesh_found": False, "rgba": None, "name": None}
    base.update(kw)
    return types.SimpleNamespace(**base)


def _tetra_stl(path: pathlib.Path) -> pathlib.Path:
    import struct
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], dtype=np.float32)
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    out = bytearray(b"kinchain test tetrahedron".ljust(80, b" ")) + struct.pack("<I", len(faces))
    for f in faces:
        out += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v[i]) for i in f) + b"\0\0"
    path.write_bytes(bytes(out))
    return path


def test_visuals_posed_by_fk_all(opened, tmp_path, rng):
    """Primitives and an inlined STL, through a stand-in for robot.visuals (tests only)."""
    from kinchain import SerialRobot

    arm = models.ur5()
    stl = _tetra_stl(tmp_path / "tetra.stl")
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    T1 = se3.from_rt(so3.from_rpy([0.1, 0.2, 0.3]), [0.0, 0.05, 0.1])
    vis = (_stand_in_visual(frame=0, geometry="cylinder", size=(0.06, 0.1), rgba=(0.2, 0.2, 0.8, 1.0)),
           _stand_in_visual(frame=2, geometry="box", size=(0.4, 0.08, 0.08), T_frame_visual=T1),
           _stand_in_visual(frame=4, geometry="sphere", size=(0.05,), rgba=(1, 0, 0, 0.5)),
           _stand_in_visual(frame=-1, geometry="mesh", size=(2.0, 2.0, 2.0), mesh=str(stl), mesh_found=True),
           _stand_in_visual(frame=1, geometry="mesh", size=(1.0, 1.0, 1.0), mesh=str(obj), mesh_found=True),
           _stand_in_visual(frame=3, geometry="mesh", size=(1.0, 1.0, 1.0), mesh="package://missing/x.stl"))
    with_visuals = type("WithVisuals", (SerialRobot,), {"visuals": property(lambda self: vis)})
    robot = with_visuals.from_chain(arm.chain, qlim=arm.qlim, name="ur5_visuals")
    q = robot.random_q(1, rng=rng)[0]
    p = opened(robot, q)
    assert p.js("window.kinchain.visualCount") == 5                        # the missing mesh is left out
    assert p.js("window.kinchain.visualVertexCounts()")[3:] == [12, 3]     # STL: 4 triangles, OBJ: 1
    T_all = robot.fk_all(q)
    frames = [0, 2, 4, robot.chain.n_motions, 1]
    want = np.stack([T_all[f] @ v.T_frame_visual for f, v in zip(frames, vis)])
    _assert_pose(p.js("window.kinchain.visualPoses()"), want, 1.0)
    assert p.page.locator("#kc-stick").is_checked() is True                # a visual is missing: stick figure stays
    p.page.locator("#kc-stick").uncheck()
    assert p.js("window.kinchain.viewer.scene_tree.find(['kinchain']).object.children[0].visible") is False


def test_urdf_primitive_visuals_drawn(opened, urdf_dir, rng):
    from kinchain import load_robot
    robot = load_robot(urdf_dir / "view_primitives.urdf")
    assert [v.geometry for v in robot.visuals].count("mesh") == 0 and len(robot.visuals) == 7
    q = robot.random_q(1, rng=rng)[0]
    p = opened(robot, q)
    assert p.js("window.kinchain.visualCount") == 7
    T_all = robot.fk_all(q)
    want = np.stack([T_all[v.frame] @ v.T_frame_visual for v in robot.visuals])
    _assert_pose(p.js("window.kinchain.visualPoses()"), want, 1.0)
    assert p.page.locator("#kc-stick").is_checked() is False


def test_panda_urdf_without_meshes_keeps_the_stick_figure(opened, urdf_dir):
    """The Panda's visuals are meshes that are not shipped: nothing to inline, the stick figure stays."""
    from kinchain import load_robot
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(urdf_dir / "panda.urdf", tip="panda_hand_tcp")
    drawn = [v for v in robot.visuals if v.geometry != "mesh" or v.mesh_found]
    p = opened(robot)
    assert p.js("window.kinchain.visualCount") == len(drawn)
    assert p.page.locator("#kc-stick").is_checked() is (len(drawn) < len(robot.visuals))


def test_drag_tool_handle_follows_with_position_ik(opened, lecture_arm):
    """Dragging the tool's ball with the mouse moves the arm; each step's result is re-checked by robot.fk."""
    p = opened(lecture_arm, [20.0, -45.0, 60.0, 10.0], degrees=True)      # mid-workspace, elbow bent
    q_start = np.array(p.js("window.kinchain.getQ()"))
    x, y = p.js("window.kinchain.toolScreen()")
    p.page.mouse.move(x, y)
    p.page.mouse.down()
    p.page.mouse.move(x + 12, y + 10, steps=3)
    p.page.mouse.up()
    res = p.js("window.kinchain.lastIK")
    assert res is not None and res["positionOnly"] is True
    q = np.array(p.js("window.kinchain.getQ()"))
    assert np.abs(q - q_start).max() > 1e-3, "the arm did not follow the drag"
    np.testing.assert_allclose(q, res["q"], atol=0)
    target = np.array(res["target"]).reshape(4, 4)[:3, 3]
    err = np.linalg.norm(lecture_arm.fk(q)[:3, 3] - target)
    assert err == pytest.approx(res["positionError"], rel=1e-6, abs=1e-12)
    assert res["success"] == bool(err <= 1e-9 * lecture_arm.chain.length_scale and lecture_arm.within_limits(q))
    assert res["success"], "a small drag inside the workspace must be solved"
    # the camera did not orbit: the tool is now drawn where the mouse left it
    x2, y2 = p.js("window.kinchain.toolScreen()")
    assert abs(x2 - (x + 12)) < 2 and abs(y2 - (y + 10)) < 2


def test_page_solutions_are_ik_all_branches(opened, puma, rng):
    """The page's distinct IK solutions of one target: each re-checked by fk, each one of robot.ik_all's."""
    for q_goal in puma.random_q(50, rng=rng):                            # a target with >= 4 branches within limits
        T_goal = puma.fk(q_goal)
        closed = puma.ik_all(T_goal)
        if closed.within_limits.sum() >= 4:
            break
    ref = closed.q[closed.within_limits]
    p = opened(puma)
    sols = p.js("T => window.kinchain.solveAll(T)", T_goal.reshape(-1).tolist())
    assert 2 <= len(sols) <= len(ref)
    for s in sols:
        q = np.array(s["q"])
        err_p, err_r = se3.distance(puma.fk(q), T_goal)
        assert err_p <= 1e-9 * puma.chain.length_scale and err_r <= 1e-9 and bool(puma.within_limits(q))
        gap = np.abs(np.angle(np.exp(1j * (ref - q)))).max(axis=-1)       # joint differences modulo 2 pi
        assert gap.min() < 1e-6, "a page solution that is not one of ik_all's"
    # the panel lists them; choosing one puts the arm there
    rpy = so3.to_rpy(T_goal[:3, :3], degrees=True)
    p.js("([xyz, rpy]) => window.kinchain.goTo(xyz, rpy)", [T_goal[:3, 3].tolist(), rpy.tolist()])
    options = p.page.locator("#kc-ik-branch option")
    assert options.count() == len(p.js("window.kinchain.solutions")) >= 2
    p.page.locator("#kc-ik-branch").select_option("1")
    np.testing.assert_array_equal(p.js("window.kinchain.getQ()"), p.js("window.kinchain.solutions[1].q"))


def test_all_visuals_drawn_hides_the_stick_figure(opened):
    from kinchain import SerialRobot

    arm = models.planar(2)
    vis = (_stand_in_visual(frame=1, geometry="box", size=(1.0, 0.1, 0.1), T_frame_visual=se3.transl([-0.5, 0, 0])),)
    robot = type("WithVisuals", (SerialRobot,), {"visuals": property(lambda self: vis)}).from_chain(arm.chain)
    p = opened(robot, [0.3, 0.2])
    assert p.js("window.kinchain.visualCount") == 1
    assert p.page.locator("#kc-stick").is_checked() is False
    want = robot.fk_all([0.3, 0.2])[1] @ vis[0].T_frame_visual
    _assert_pose(p.js("window.kinchain.visualPoses()"), want[None], 1.0)
