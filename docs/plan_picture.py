"""Draw docs/img/plan_bookshelf.png: a kinchain plan among MotionBenchMaker's bookshelf (run from the repository root).

    python docs/plan_picture.py

The Panda at every waypoint of the simplified path (lighter = earlier) and the tool's path along the timed
trajectory; obstacles as their box / cylinder outlines. Problem 1 of tests/data/mbm/panda/bookshelf_small.json.
"""

from __future__ import annotations

import json
import pathlib
import warnings

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "mbm" / "panda"


def box_edges(T, size):
    h = np.asarray(size) / 2
    c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    w = c @ T[:3, :3].T + T[:3, 3]
    return [(w[i], w[j]) for i in range(8) for j in range(i + 1, 8) if np.count_nonzero(c[i] != c[j]) == 1]


def cylinder_edges(T, height, radius, k=16):
    a = np.linspace(0, 2 * np.pi, k + 1)
    out = []
    for z in (-height / 2, height / 2):
        ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], 1) @ T[:3, :3].T + T[:3, 3]
        out += list(zip(ring[:-1], ring[1:]))
    return out


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from kinchain import collision, load_robot, plan, se3, so3

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(str(DATA / "panda.urdf"), package_dirs=[str(DATA)], tip="panda_hand")
    prob = json.loads((DATA / "bookshelf_small.json").read_text())["problems"][0]
    scene = collision.Scene.from_mbm(robot, prob, srdf=str(DATA / "panda.srdf"))
    res = plan.motion(scene, prob["start"], prob["goal"], time_limit=30.0)
    tr = res.trajectory(amax=np.full(robot.n, 5.0))
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    pts = []
    for o in prob["obstacles"]:
        x, y, z, w = o["orientation_xyzw"]
        T = se3.from_rt(so3.from_quat([w, x, y, z]), o["position"])
        d = o["dimensions"]
        edges = box_edges(T, d) if o["type"] == "box" else cylinder_edges(T, d[0], d[1])
        for a, b in edges:
            ax.plot(*np.stack([a, b]).T, color="0.55", lw=0.8)
            pts += [a, b]
    m = len(res.path)
    for i, q in enumerate(res.path):
        P = robot.fk_all(q)[:, :3, 3]
        ax.plot(*P.T, "-o", color=plt.cm.viridis(0.15 + 0.75 * i / max(m - 1, 1)), lw=2.5, ms=3)
        pts += list(P)
    tool = robot.fk(tr.q)[:, :3, 3]
    ax.plot(*tool.T, color="crimson", lw=1.5, label="tool path (timed trajectory)")
    pts = np.array(pts)
    centre, half = (pts.max(0) + pts.min(0)) / 2, (pts.max(0) - pts.min(0)).max() / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(0.0, centre[2] - half), centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=25, azim=-60)
    ax.set_title(f"bookshelf_small #1: {m} waypoints, {res.length:.2f} rad "
                 f"(raw {res.initial_length:.2f}), {tr.t[-1]:.2f} s timed", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "img" / "plan_bookshelf.png", dpi=110)


if __name__ == "__main__":
    main()
