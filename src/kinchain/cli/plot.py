"""``kinchain plot`` (a picture of the arm) and ``kinchain animate`` (a GIF/MP4 of a move).

Both draw with `kinchain.plot` on a figure built without pyplot (Agg canvas),
so they work headless and never open a window.
"""

from __future__ import annotations

import numpy as np

from ._common import add_robot_argument, parse_joint_values, robot_from_args

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("plot", help="draw the robot at a configuration into an image file",
                              description="Draw ROBOT at joint values Q (or a named configuration such "
                              "as `home`) and save the picture (.png, .svg, .pdf, ...).")
    add_robot_argument(p)
    p.add_argument("q", nargs="+", metavar="Q", help="joint values (rad, or deg with --deg), "
                   "or one configuration name of the model")
    p.add_argument("--deg", action="store_true", help="revolute joint values are in degrees")
    p.add_argument("-o", "--output", required=True, help="image file to write, e.g. arm.png")
    p.add_argument("--link-frames", action="store_true", help="also draw every link frame")
    p.add_argument("--no-frames", action="store_true", help="do not draw the base and tool frames")
    _figure_options(p, size=5.0, dpi=100.0)
    p.set_defaults(func=_plot)

    a = subparsers.add_parser("animate", help="animate a joint move into a GIF or MP4",
                              description="Move ROBOT from one configuration to another (quintic "
                              "time scaling when kinchain.traj is available, else linear) and "
                              "write the animation (.gif with Pillow, .mp4 with ffmpeg).")
    add_robot_argument(a)
    a.add_argument("--from", dest="q_from", nargs="+", required=True, metavar="Q",
                   help="start joint values or configuration name")
    a.add_argument("--to", dest="q_to", nargs="+", required=True, metavar="Q",
                   help="goal joint values or configuration name")
    a.add_argument("--deg", action="store_true", help="revolute joint values are in degrees")
    a.add_argument("--steps", type=int, default=40, help="number of frames (default 40)")
    a.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    a.add_argument("--no-trace", action="store_true", help="do not draw the tool's path")
    a.add_argument("-o", "--output", required=True, help="animation file to write (.gif or .mp4)")
    _figure_options(a, size=5.0, dpi=80.0)
    a.set_defaults(func=_animate)


def _figure_options(p, *, size: float, dpi: float) -> None:
    p.add_argument("--size", type=float, default=size, help=f"figure width and height in inches (default {size:g})")
    p.add_argument("--dpi", type=float, default=dpi, help=f"resolution (default {dpi:g})")


def _figure(size: float, dpi: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    if not size > 0 or not dpi > 0:
        raise ValueError(f"--size and --dpi must be > 0; got {size} and {dpi}.")
    fig = Figure(figsize=(size, size), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False
    return fig, ax


def _plot(args) -> int:
    from kinchain import plot
    robot = robot_from_args(args)
    q = parse_joint_values(robot, args.q, degrees=args.deg)
    fig, ax = _figure(args.size, args.dpi)
    plot.robot(robot, q, ax=ax, frames=not args.no_frames, link_frames=args.link_frames)
    fig.savefig(args.output, dpi=args.dpi)
    print(f"wrote {args.output}")
    return 0


def _move(q0: np.ndarray, q1: np.ndarray, steps: int) -> np.ndarray:
    try:
        from kinchain import traj
        return traj.quintic(q0, q1, steps).q
    except (ImportError, AttributeError):
        s = np.linspace(0.0, 1.0, steps)[:, None]
        return q0 + s * (q1 - q0)


def _animate(args) -> int:
    from kinchain import plot
    robot = robot_from_args(args)
    q0 = parse_joint_values(robot, args.q_from, degrees=args.deg, what="--from")
    q1 = parse_joint_values(robot, args.q_to, degrees=args.deg, what="--to")
    if args.steps < 2:
        raise ValueError(f"--steps must be at least 2; got {args.steps}.")
    q = _move(q0, q1, args.steps)
    plot.animate(robot, q, args.output, fps=args.fps, trace=not args.no_trace,
                 dpi=args.dpi, figsize=(args.size, args.size))
    print(f"wrote {args.output} ({args.steps} frames)")
    return 0
