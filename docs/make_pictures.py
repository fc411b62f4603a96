"""Regenerate every committed picture under docs/img/ (run from anywhere).

    python docs/make_pictures.py          # everything
    python docs/make_pictures.py view     # only the browser view's screenshots
    python docs/make_pictures.py workspace   # only the workspace maps

- ``docs/img/lecture_arm.png``: the README picture, the lecture's toy arm at
  (0, -90 deg, 0, 0), made by the ``kinchain plot`` command itself.
- ``docs/img/gallery_<model>.png``: one picture per robot of ``kinchain.models``
  at a named configuration (see GALLERY_CONFIG), shown in docs/gallery.md.
- ``docs/img/lecture_arm_move.gif``: a short ``kinchain animate`` move.
- ``docs/img/workspace_*.png``: the Puma 560's reachability and capability maps
  (docs/workspace.md); ``python docs/make_pictures.py workspace`` makes only these.
- ``docs/img/collision_panda_spheres.png``: the MotionBenchMaker Panda's collision meshes next to
  the fitted sphere model and VAMP's 59 reference spheres (docs/collision.md);
  ``python docs/make_pictures.py collision`` makes only this one.
- ``docs/img/view_*.png``: the browser view (``kinchain.view``) screenshotted by
  headless Chromium through playwright (``view`` and ``test`` extras, Debian's
  ``chromium``; skipped with a note when either is missing), see docs/view.md.

Pictures are drawn headless (Agg) and stored as palette PNGs to stay small.
"""

from __future__ import annotations

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")

IMG = pathlib.Path(__file__).resolve().parent / "img"

# model -> configuration name (or joint values in rad) drawn in the gallery
GALLERY_CONFIG = {
    "lecture_arm": "shown",
    "puma560": "ready",
    "stanford": "mid",
    "ur5": "upright",
    "ur10": "upright",
    "panda": "ready",
    "planar": [0.6, -0.9, 1.1],
    "scara": "home",
}
MODEL_ARGS = {"planar": (3,)}   # models whose function needs arguments


def _shrink(path: pathlib.Path) -> None:
    """Re-save a PNG with a 256-colour palette (about a third of the size)."""
    from PIL import Image
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def lecture_picture() -> pathlib.Path:
    from kinchain.cli import main
    out = IMG / "lecture_arm.png"
    status = main(["plot", "lecture_arm", "0", "-90", "0", "0", "--deg", "--link-frames",
                   "--size", "5", "--dpi", "90", "-o", str(out)])
    if status:
        raise SystemExit(status)
    _shrink(out)
    return out


def lecture_move() -> pathlib.Path:
    from kinchain.cli import main
    out = IMG / "lecture_arm_move.gif"
    status = main(["animate", "lecture_arm", "--from", "0", "-90", "0", "0", "--to", "90", "-45", "45", "90",
                   "--deg", "--steps", "24", "--fps", "12", "--size", "4", "--dpi", "50", "-o", str(out)])
    if status:
        raise SystemExit(status)
    return out


def gallery_picture(name: str) -> pathlib.Path:
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from kinchain import models, plot
    robot = getattr(models, name)(*MODEL_ARGS.get(name, ()))
    config = GALLERY_CONFIG.get(name, "home")
    q = robot.configs[config] if isinstance(config, str) else np.asarray(config, float)
    fig = Figure(figsize=(4.0, 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False
    plot.robot(robot, q, ax=ax)
    label = config if isinstance(config, str) else "q = " + ", ".join(f"{v:g}" for v in config)
    ax.set_title(f"{robot.name} ({label})", fontsize=10)
    out = IMG / f"gallery_{name}.png"
    fig.savefig(out, dpi=80)
    _shrink(out)
    return out


def workspace_pictures() -> list[pathlib.Path]:
    """docs/workspace.md: the Puma 560's FK-sampled map (manipulability) and its capability map."""
    import matplotlib.pyplot as plt

    from kinchain import models, plot, workspace
    puma = models.puma560()
    maps = {
        "workspace_puma560_reach.png": (workspace.reachability(puma, 2 * 10**6, 0.05), "manipulability"),
        "workspace_puma560_capability.png": (workspace.capability(puma, 0.1, directions=50, rolls=6), None),
    }
    out = []
    for name, (wmap, value) in maps.items():
        fig = plt.figure(figsize=(11.0, 4.8))
        plot.workspace(wmap, 0.0, ax=fig.add_subplot(1, 2, 1), value=value)
        plot.workspace(wmap, ax=fig.add_subplot(1, 2, 2, projection="3d"), kind="3d", value=value)
        fig.tight_layout()
        fig.savefig(IMG / name, dpi=80)
        plt.close(fig)
        _shrink(IMG / name)
        out.append(IMG / name)
    return out
VIEW_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
             "--disable-component-update", "--no-first-run", "--disable-sync"]


def _scene_shot() -> list:
    """view_scene.png: the MotionBenchMaker Panda in its table_pick problem 1, sphere model shown, in collision."""
    import json
    try:
        from kinchain import collision, load_robot
        import trimesh  # noqa: F401  (the collision extra)
    except ImportError:
        print("view_scene.png skipped: needs the collision extra")
        return []
    mbm = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "mbm" / "panda"
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # the MBM files leave out the visual meshes
        panda = load_robot(mbm / "panda.urdf", tip="panda_link8", package_dirs=[mbm])
    problem = json.loads((mbm / "table_pick.json").read_text())["problems"][0]
    scene = collision.Scene.from_mbm(panda, problem, srdf=mbm / "panda.srdf")
    q = [0.0, 1.2, 0.0, -0.8, 0.0, 2.6, 0.785]           # the hand reaching into the table top
    return [("view_scene.png", panda, {"q": q, "scene": scene},
             "document.getElementById('kc-show-spheres').click()")]


def view_pictures() -> list[pathlib.Path]:
    """Screenshots of kinchain.view pages: the lecture arm, a Puma trajectory, a URDF's visual geometry.

    The visuals picture uses tests/data/urdf/view_primitives.urdf (boxes, cylinders, spheres: the
    Panda's meshes are not shipped) and needs ``robot.visuals``; without it the picture is skipped.
    """
    import shutil
    import tempfile

    import numpy as np

    from kinchain import models, traj, view
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        chromium = None
    if chromium is None:
        print("view pictures skipped: needs playwright and Debian's chromium (.ci/browser-setup)")
        return []
    arm, puma = models.lecture_arm(), models.puma560()
    shots = [("view_lecture_arm.png", arm, {"q": arm.configs["shown"]}, None),
             ("view_trajectory.png", puma, {"trajectory": traj.quintic(puma.configs["ready"],
                                                                       np.array([1.2, -0.4, 0.3, 0.8, 1.0, 0.5]), 60)},
              ("document.getElementById('kc-scrub').value = 40; "
               "document.getElementById('kc-scrub').dispatchEvent(new Event('input'))"))]
    from kinchain import load_robot
    prims = load_robot(pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "urdf" / "view_primitives.urdf")
    if getattr(prims, "visuals", ()):
        shots.append(("view_visuals.png", prims, {"q": np.array([0.6, 0.5, -1.1])}, None))
    else:
        print("view_visuals.png skipped: robot.visuals is not available in this build")
    shots += _scene_shot()
    written = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as tmp:
        browser = pw.chromium.launch(executable_path=chromium, args=VIEW_ARGS)
        for name, robot, kwargs, script in shots:
            page_file = view.save(robot, pathlib.Path(tmp) / "page.html", kwargs.pop("q", None), **kwargs)
            page = browser.new_page(viewport={"width": 1100, "height": 620})
            page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:") else r.abort())
            page.goto(page_file.resolve().as_uri())
            page.wait_for_function("window.kinchain && window.kinchain.ready === true", timeout=30000)
            if script:
                page.evaluate(script)
            page.wait_for_timeout(300)
            out = IMG / name
            page.screenshot(path=str(out))
            page.close()
            _shrink(out)
            written.append(out)
        browser.close()
    return written


def collision_pictures() -> list[pathlib.Path]:
    """docs/collision.md: the MBM Panda's meshes, its fitted spheres and VAMP's spheres at "ready"."""
    import warnings

    import matplotlib.pyplot as plt
    import numpy as np
    import trimesh
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from kinchain import collision, load_robot

    mbm = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "mbm" / "panda"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        panda = load_robot(mbm / "panda.urdf", tip="panda_hand", package_dirs=[mbm])
    q = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    F = panda.fk_all(q)
    fig = plt.figure(figsize=(12.0, 4.6))
    u, v = np.mgrid[0:2 * np.pi:14j, 0:np.pi:8j]
    ball = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    panels = [("collision meshes", None), ("fitted spheres (cover every triangle)", None),
              ("VAMP's 59 spheres (reference, not covering)", mbm / "panda_spherized.urdf")]
    for k, (title, src) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        for c in panda.collisions:
            mesh = trimesh.load(c.mesh, force="mesh")
            V = mesh.vertices @ (F[c.frame] @ c.T_frame_collision)[:3, :3].T + (F[c.frame] @ c.T_frame_collision)[:3, 3]
            ax.add_collection3d(Poly3DCollection(V[mesh.faces], facecolor=(0.8, 0.8, 0.85, 0.35 if k else 0.9),
                                                 edgecolor="none"))
        if k:
            scene = collision.Scene(panda, spheres=src)
            for link, info in scene.spheres.items():
                T = F[info["frame"]]
                for x, y, z, r in info["spheres"]:
                    c = T[:3, :3] @ [x, y, z] + T[:3, 3]
                    P = c + r * ball
                    ax.plot_wireframe(P[..., 0], P[..., 1], P[..., 2], color="tab:red" if k == 1 else "tab:blue",
                                      linewidth=0.3)
        ax.set_title(title, fontsize=9)
        ax.set_xlim(-0.3, 0.6), ax.set_ylim(-0.45, 0.45), ax.set_zlim(0.0, 0.9)
        ax.set_box_aspect((0.9, 0.9, 0.9))
        ax.view_init(elev=15, azim=-60)
        ax.set_axis_off()
    fig.tight_layout()
    out = IMG / "collision_panda_spheres.png"
    fig.savefig(out, dpi=80)
    plt.close(fig)
    _shrink(out)
    return [out]


def main() -> int:
    from kinchain import models
    IMG.mkdir(exist_ok=True)
    if sys.argv[1:] == ["view"]:          # only the browser screenshots
        written = view_pictures()
    elif sys.argv[1:] == ["workspace"]:   # only the workspace pictures (they take a minute)
        written = workspace_pictures()
    elif sys.argv[1:] == ["collision"]:
        written = collision_pictures()
    else:
        written = [lecture_picture(), lecture_move()]
        written += [gallery_picture(name) for name in models.names()]
        written += view_pictures()
        written += workspace_pictures()
        written += collision_pictures()
    for path in written:
        print(f"{path.relative_to(IMG.parent.parent)}  {path.stat().st_size // 1024} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
