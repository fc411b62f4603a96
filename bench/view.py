"""Speed of the browser view, measured in headless Chromium (software WebGL, SwiftShader).

    python bench/view.py [--repeat 7]

Per robot (and the MotionBenchMaker Panda in a collision scene, whose page checks the sphere
model at every move): the page size, the time until ``window.kinchain.ready`` (wall clock from
``page.goto`` in Python, and the page's own ``performance.now()`` at ready, i.e.
from navigation start), and one slider move: the ``input`` handler's time (FK +
scene update + a synchronous WebGL render, ``performance.now()`` inside the page)
the same plus ``gl.finish()`` (the GPU, here SwiftShader on the CPU, has drawn
the frame: the honest "FK + redraw" figure), and the time until the second
animation frame after the move (bounded below by the display's frame period,
about 17 ms at 60 Hz, so up to ~33 ms by construction). Medians over
repeats. Targets (issue 12): ready < 1.5 s, slider move < 20 ms. Needs the
``view`` and ``test`` extras and Debian's ``chromium``.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import statistics
import sys
import tempfile
import time
import warnings

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _util import machine_note, print_table

ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync"]
ROOT = pathlib.Path(__file__).resolve().parents[1]

# one slider move: set the value, fire `input`, then wait for the next frame to be presented
MOVE = """async (k) => {
  const s = document.querySelector('input.kc-joint[data-joint="0"]');
  const lo = parseFloat(s.min), hi = parseFloat(s.max);
  s.value = String(lo + (hi - lo) * (0.3 + 0.4 * ((k * 0.37) % 1)));
  const gl = window.kinchain.viewer.renderer.getContext();
  const t0 = performance.now();
  s.dispatchEvent(new Event('input'));
  const handler = window.kinchain.lastUpdateMs;
  gl.finish();                       // wait until the GPU (SwiftShader) has drawn the frame
  const finished = performance.now() - t0;
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  return [handler, finished, performance.now() - t0];
}"""


def _only(url: str):
    """A route handler that lets the page itself through and aborts everything else."""
    def handle(route):
        route.continue_() if route.request.url == url else route.abort()
    return handle


def robots():
    """(label, robot, view.save keywords): the zoo, a URDF, and the MBM Panda in a collision scene."""
    import json

    from kinchain import load_robot, models
    out = [(r.name, r, {}) for r in (models.lecture_arm(), models.puma560(), models.panda())]
    mbm = ROOT / "tests" / "data" / "mbm" / "panda"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out.append(("kuka_iiwa.urdf", load_robot(ROOT / "tests" / "data" / "urdf" / "kuka_iiwa.urdf"), {}))
        panda = load_robot(mbm / "panda.urdf", tip="panda_link8", package_dirs=[mbm])
    try:
        from kinchain import collision
        problem = json.loads((mbm / "table_pick.json").read_text())["problems"][0]
        scene = collision.Scene.from_mbm(panda, problem, srdf=mbm / "panda.srdf")
        out.append(("MBM panda + table_pick scene (sphere check per move)", panda, {"scene": scene}))
    except ImportError:
        print("the scene row needs the collision extra", file=sys.stderr)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--moves", type=int, default=30)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    from kinchain import view
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("no chromium: run .ci/browser-setup", file=sys.stderr)
        return 1
    rows = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as tmp:
        browser = pw.chromium.launch(executable_path=chromium, args=ARGS)
        for k_robot, (label, robot, kwargs) in enumerate(robots()):
            path = view.save(robot, pathlib.Path(tmp) / f"page{k_robot}.html", **kwargs)
            url = path.resolve().as_uri()
            wall, page_ready, handler, finished, frame = [], [], [], [], []
            for _ in range(args.repeat):
                page = browser.new_page(viewport={"width": 1100, "height": 650})
                page.route("**/*", _only(url))
                t0 = time.perf_counter()
                page.goto(url)
                page.wait_for_function("window.kinchain && window.kinchain.ready === true", timeout=60000)
                wall.append(time.perf_counter() - t0)
                page_ready.append(page.evaluate("window.kinchain.readyMs") / 1000)
                for k in range(args.moves):
                    h, g, f = page.evaluate(MOVE, k)
                    handler.append(h)
                    finished.append(g)
                    frame.append(f)
                page.close()
            rows.append([label, f"{os.path.getsize(path) / 1e6:.2f} MB", statistics.median(wall),
                         statistics.median(page_ready), statistics.median(handler), statistics.median(finished),
                         statistics.median(frame)])
        browser.close()
    load = pathlib.Path("/proc/loadavg").read_text().split()[0] if os.path.exists("/proc/loadavg") else "?"
    print_table(f"kinchain view in headless Chromium ({machine_note()}, load {load})",
                ["robot", "page size", "ready, wall [s]", "ready, page time [s]",
                 "slider handler [ms]", "handler + gl.finish [ms]", "to 2nd animation frame [ms]"], rows)
    print("\ntargets: ready < 1.5 s, slider move (FK + redraw) < 20 ms; medians over "
          f"{args.repeat} page loads and {args.repeat * args.moves} slider moves")
    return 0


if __name__ == "__main__":
    sys.exit(main())
