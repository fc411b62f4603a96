"""``kinchain plan``: a collision-free joint-space motion, planned, simplified and timed.

``kinchain plan ROBOT --scene scene.yaml --from Q... (--to Q... | --to-pose X Y Z R P Y)``
reads the obstacles from a MoveIt PlanningScene YAML (``collision.Scene.from_moveit``),
calls ``plan.motion``, prints success, planning time and path length (``--json`` for
machines) and writes the time-optimal trajectory (``-o traj.csv`` / ``.json``;
``--view page.html`` an offline page playing it).
"""

from __future__ import annotations

import sys

import numpy as np

from ._common import add_robot_argument, add_scene_options, joint_limit_option as _limit, parse_joint_values, \
    print_json, robot_from_args, scene_from_args

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="collision-free motion between two configurations or to a pose",
        description="Plan a collision-free joint-space path with RRT-Connect (kinchain.plan.motion) among the "
        "obstacles of a MoveIt PlanningScene YAML, shortcut it and time it within the robot's limits.")
    add_robot_argument(p)
    add_scene_options(p)
    p.add_argument("--from", dest="q_from", nargs="+", metavar="Q", required=True,
                   help="start joint values or a configuration name")
    p.add_argument("--to", dest="q_to", nargs="+", metavar="Q", default=None, help="goal joint values or a name")
    p.add_argument("--to-pose", nargs=6, type=float, metavar=("X", "Y", "Z", "R", "P", "YAW"), default=None,
                   help="goal tool pose: position and roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))")
    p.add_argument("--deg", action="store_true", help="joint values and roll/pitch/yaw in degrees, in and out")
    p.add_argument("--time-limit", type=float, default=1.0, help="planning time limit in s (default 1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (the same seed gives the same path)")
    p.add_argument("--resolution", type=float, default=None, help="edge check resolution in rad (default 1/32)")
    p.add_argument("--vmax", type=float, nargs="+", default=None,
                   help="velocity limit(s) for the timing, 1 or n values (default: the robot's vlim)")
    p.add_argument("--amax", type=float, nargs="+", default=None,
                   help="acceleration limit(s) for the timing, 1 or n values (default: the robot's alim)")
    p.add_argument("--blend", type=float, default=0.0, help="round corners by at most this much (rad; default 0)")
    p.add_argument("--no-simplify", action="store_true", help="keep the raw RRT-Connect path")
    p.add_argument("-o", "--output", default=None, help="write the timed trajectory (.csv or .json)")
    p.add_argument("--view", metavar="PAGE.html", default=None, help="write an offline page playing the plan")
    p.add_argument("--json", action="store_true", help="JSON on stdout")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from kinchain import plan, se3, so3

    if (args.q_to is None) == (args.to_pose is None):
        raise ValueError("give exactly one of `--to Q...` and `--to-pose X Y Z R P Y`.")
    robot = robot_from_args(args, meshes=("collisions",))
    scene = scene_from_args(robot, args)
    start = parse_joint_values(robot, args.q_from, degrees=args.deg, what="`--from`")
    if args.q_to is not None:
        goal = parse_joint_values(robot, args.q_to, degrees=args.deg, what="`--to`")
    else:
        p = np.asarray(args.to_pose, dtype=float)
        goal = se3.from_rt(so3.from_rpy(p[3:], degrees=args.deg), p[:3])
    res = plan.motion(scene, start, goal, time_limit=args.time_limit, seed=args.seed,
                      simplify=not args.no_simplify, resolution=args.resolution)
    mask = np.asarray(robot.revolute, dtype=bool)
    path = np.where(mask, np.rad2deg(res.path), res.path) if args.deg else res.path
    limits = {name: _limit(getattr(args, name), mask, args.deg, f"--{name}") for name in ("vmax", "amax")}
    tr = res.trajectory(blend=args.blend, **{k: v for k, v in limits.items() if v is not None}) \
        if res.success else None
    doc = {"success": bool(res.success), "message": res.message, "planning_time": res.planning_time,
           "iterations": res.iterations, "waypoints": int(res.path.shape[0]), "length": res.length,
           "initial_length": res.initial_length, "simplify_time": res.simplify_time,
           "duration": float(tr.t[-1]) if tr is not None else None, "degrees": bool(args.deg), "path": path}
    if args.json:
        print_json(doc)
    else:
        state = "solved" if res.success else f"FAILED: {res.message}"
        print(f"{robot.name or 'robot'}: {state}")
        print(f"planning time {res.planning_time * 1e3:.2f} ms, {res.iterations} iterations")
        if tr is not None:
            print(f"path: {res.path.shape[0]} waypoints, length {res.length:.4f} rad "
                  f"(before shortcutting {res.initial_length:.4f}), timed: {tr.t[-1]:.3f} s")
    if tr is not None and args.output:
        _write(args.output, tr, mask, args.deg)
    if tr is not None and args.view:
        from kinchain import view

        extra: dict = {"scene": scene}
        try:
            view.save(robot, args.view, trajectory=tr, **extra)
        except TypeError:  # a view without scene support yet: the arm alone
            view.save(robot, args.view, trajectory=tr)
    if not res.success:
        print(f"kinchain: plan failed: {res.message}", file=sys.stderr)
        return 1
    return 0


def _write(path: str, tr, mask, degrees: bool) -> None:
    import json

    def conv(a) -> np.ndarray:
        return np.asarray(np.where(mask, np.rad2deg(a), a) if degrees else a)

    q, qd, qdd = conv(tr.q), conv(tr.qd), conv(tr.qdd)
    if path.lower().endswith(".json"):
        with open(path, "w") as f:
            json.dump({"t": tr.t.tolist(), "q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist(),
                       "degrees": degrees}, f)
        return
    n = q.shape[1]
    head = ["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)] + [
        f"qdd{i + 1}" for i in range(n)]
    np.savetxt(path, np.column_stack([tr.t, q, qd, qdd]), delimiter=",", header=",".join(head), comments="",
               fmt="%.10g")
