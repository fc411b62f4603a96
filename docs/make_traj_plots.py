"""Regenerate the pictures in docs/img/traj_*.png used by docs/trajectories.md.

The timing pictures (``traj_time_optimal*.png``, ``traj_jerk_limited.png``) are drawn by
``kinchain.plot.trajectory``: q, qd, qdd (and qddd) of a Panda motion, its limits dashed.

Run: ``.venv/bin/python docs/make_traj_plots.py``. Uses matplotlib's Agg canvas
(no window, no pyplot). One figure per generator: position, velocity and
acceleration over time, one line per joint (for the Cartesian path: position,
linear and angular velocity components).
"""

from __future__ import annotations

import pathlib

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from kinchain import models, plot, se3, so3, traj

OUT = pathlib.Path(__file__).resolve().parent / "img"


def _figure(title, t, rows, labels, ylabels):
    fig = Figure(figsize=(6.4, 6.0), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(rows), 1, sharex=True)
    for ax, data, ylabel in zip(axes, rows, ylabels):
        for j in range(data.shape[1]):
            ax.plot(t, data[:, j], label=labels[j])
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def joint_examples():
    q0, q1 = np.array([0.0, 1.0]), np.array([1.5, -0.5])
    P = np.array([[0.0, 1.0], [1.0, -0.5], [2.5, 0.5], [2.0, 2.0]])
    return {
        "cubic": ("cubic(q0, q1, 200, duration=2)", traj.cubic(q0, q1, 200, duration=2.0)),
        "quintic": ("quintic(q0, q1, 200, duration=2)", traj.quintic(q0, q1, 200, duration=2.0)),
        "trapezoidal": ("trapezoidal(q0, q1, 200, vmax=1, amax=2)",
                        traj.trapezoidal(q0, q1, 200, vmax=1.0, amax=2.0)),
        "via_points": ("via_points(P, vmax=[1, 2], amax=2, t=400)",
                       traj.via_points(P, vmax=[1.0, 2.0], amax=2.0, t=400)),
        "bspline": ("bspline(P, 200, duration=3)", traj.bspline(P, 200, duration=3.0)),
    }


def main() -> None:
    OUT.mkdir(exist_ok=True)
    for name, (title, tr) in joint_examples().items():
        labels = [f"q{j + 1}" for j in range(tr.n)]
        fig = _figure(title, tr.t, [tr.q, tr.qd, tr.qdd], labels, ["q [rad]", "qd [rad/s]", "qdd [rad/s²]"])
        fig.savefig(OUT / f"traj_{name}.png")
    T0 = se3.from_rt(so3.from_rpy([0.0, 0.0, 0.0]), [0.4, -0.2, 0.3])
    T1 = se3.from_rt(so3.from_rpy([0.5, -0.3, 1.2]), [0.1, 0.3, 0.5])
    path = traj.cartesian(T0, T1, 200, scaling="trapezoidal", duration=2.0)
    fig = _figure("cartesian(T0, T1, 200, duration=2)", path.t, [path.T[:, :3, 3], path.v, path.w],
                  ["x", "y", "z"], ["p [m]", "v [m/s]", "w [rad/s]"])
    fig.savefig(OUT / "traj_cartesian.png")
    timing_pictures()


def timing_pictures() -> None:
    panda = models.panda()
    P = np.array([panda.configs["home"], [0.6, -0.2, -0.4, -1.8, 0.3, 1.9, 0.2], [-0.4, 0.3, 0.5, -2.4, -0.5, 2.4, 1.0],
                  panda.configs["ready"]])
    joints = [0, 1, 3, 5]
    cases = {
        "traj_time_optimal.png": ("time_optimal(P, robot=panda, blend=0.1)",
                                  traj.time_optimal(P, robot=panda, blend=0.1)),
        "traj_time_optimal_jerk.png": ("time_optimal(P, robot=panda, blend=0.1, jmax=panda.jlim)",
                                       traj.time_optimal(P, robot=panda, blend=0.1, jmax=panda.jlim)),
        "traj_jerk_limited.png": ("jerk_limited(P[0], P[1], vmax, amax, jmax of the Panda)",
                                  traj.jerk_limited(P[0], P[1], vmax=panda.vlim, amax=panda.alim, jmax=panda.jlim)),
    }
    for name, (title, tr) in cases.items():
        fig = Figure(figsize=(7.0, 7.2), dpi=90, layout="constrained")
        FigureCanvasAgg(fig)
        plot.trajectory(tr, robot=panda, joints=joints, fig=fig)
        fig.suptitle(title, fontsize="medium")
        fig.savefig(OUT / name)


if __name__ == "__main__":
    main()
