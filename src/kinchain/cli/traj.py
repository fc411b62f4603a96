"""``kinchain traj``: joint-space or Cartesian trajectories as CSV or JSON.

Joint space: ``kinchain traj [ROBOT] --from Q... --to Q... [--kind quintic]``.
Cartesian: ``kinchain traj [ROBOT] --cartesian --from-pose X Y Z R P Y --to-pose ...``
(rpy as in ``so3.from_rpy``); with a ROBOT the path is followed through
``kinchain.traj.follow`` and written as joint CSV. Output goes to ``-o FILE``
(.csv or .json by extension) or to stdout (CSV, or JSON with ``--json``).
"""

from __future__ import annotations

import io
import os
import sys

import numpy as np

from ._common import add_file_options, joint_csv, parse_joint_values, print_json, robot_from_args

__all__ = ["register"]

KINDS = ("quintic", "trapezoidal", "cubic", "bspline")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "traj", help="joint or Cartesian trajectory as CSV/JSON",
        description="Sample a trajectory from --from to --to (joint values) or, with --cartesian, "
        "from --from-pose to --to-pose (x y z roll pitch yaw). The CSV starts with a line "
        "'# angles: deg' or '# angles: rad', then the columns t, q1..qn, qd1..qdn, "
        "qdd1..qddn (Cartesian without a robot: t, x, y, z, r11..r33, vx, vy, vz, wx, wy, wz).")
    p.add_argument("robot", metavar="ROBOT", nargs="?", default=None,
                   help="optional model name or .yaml/.json/.urdf file: checks joint count and limits, "
                   "and follows a Cartesian path with IK")
    add_file_options(p)
    p.add_argument("--from", dest="q_from", nargs="+", metavar="Q", help="start joint values or a config name")
    p.add_argument("--to", dest="q_to", nargs="+", metavar="Q", help="goal joint values or a config name")
    p.add_argument("--kind", choices=KINDS, default="quintic",
                   help="joint-space profile (default quintic); bspline: a cubic B-spline through --from, the "
                   "--via points and --to, at rest at both ends (extra `traj`: scipy)")
    p.add_argument("--via", nargs="+", action="append", metavar="Q", default=None,
                   help="--kind bspline: a point to pass through (joint values or a config name); repeatable, "
                   "in order")
    p.add_argument("--steps", type=int, default=50, help="number of samples (default 50)")
    p.add_argument("--duration", type=float, default=None,
                   help="motion time in s (default 1; trapezoidal with limits: the shortest possible)")
    p.add_argument("--vmax", type=float, nargs="+", default=None, help="trapezoidal velocity limit(s) per s")
    p.add_argument("--amax", type=float, nargs="+", default=None, help="trapezoidal acceleration limit(s) per s^2")
    p.add_argument("--deg", action="store_true",
                   help="angles in degrees, in and out (revolute joints only when a ROBOT is given; "
                   "Cartesian output: w in deg/s); the CSV's first line and the JSON say which")
    p.add_argument("--cartesian", action="store_true", help="straight line + slerp between two poses")
    p.add_argument("--from-pose", nargs=6, type=float, metavar=("X", "Y", "Z", "R", "P", "YAW"),
                   help="start pose: position and roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))")
    p.add_argument("--to-pose", nargs=6, type=float, metavar=("X", "Y", "Z", "R", "P", "YAW"), help="goal pose")
    p.add_argument("--scaling", choices=("trapezoidal", "quintic"), default="trapezoidal",
                   help="Cartesian time scaling (default trapezoidal)")
    p.add_argument("--q0", nargs="+", metavar="Q", default=None,
                   help="Cartesian with ROBOT: start configuration for IK (default: the model's home)")
    p.add_argument("-o", "--output", default=None, help="file to write (.csv or .json); stdout when omitted")
    p.add_argument("--json", action="store_true", help="JSON on stdout instead of CSV")
    p.set_defaults(func=_run)


def _angle_mask(robot, n: int) -> np.ndarray:
    return np.ones(n, bool) if robot is None else np.asarray(robot.revolute, dtype=bool)


def _joints(robot, tokens, degrees: bool, what: str) -> np.ndarray:
    """Joint values (rad) from numbers or one configuration name; checks count and limits."""
    q = parse_joint_values(robot, tokens, degrees=degrees, what=f"`{what}`")
    if robot is not None and not bool(robot.within_limits(q)):
        raise ValueError(f"`{what}` is outside the joint limits of {robot.name or 'the robot'}.")
    return q


def _limit(values, mask, degrees: bool, name: str):
    if values is None:
        return None
    v = np.array(values, dtype=float)
    if v.shape[0] not in (1, mask.shape[0]):
        raise ValueError(f"`{name}` takes 1 or {mask.shape[0]} values; got {v.shape[0]}.")
    return np.where(mask, np.deg2rad(v), v) if degrees else v


def _run(args) -> int:
    from kinchain import traj

    robot = robot_from_args(args) if args.robot is not None else None
    t = args.steps
    if args.cartesian:
        return _run_cartesian(args, robot, traj)
    if args.q_from is None or args.q_to is None:
        raise ValueError("`--from` and `--to` are required (or use --cartesian with --from-pose/--to-pose).")
    q0 = _joints(robot, args.q_from, args.deg, "--from")
    q1 = _joints(robot, args.q_to, args.deg, "--to")
    if q0.shape != q1.shape:
        raise ValueError(f"`--to` must have {q0.shape[0]} values like `--from`; got {q1.shape[0]}.")
    mask = _angle_mask(robot, q0.shape[0])
    if args.via is not None and args.kind != "bspline":
        raise ValueError("`--via` applies to --kind bspline only.")
    if args.kind == "bspline":
        via = [_joints(robot, v, args.deg, "--via") for v in args.via or []]
        if any(v.shape != q0.shape for v in via):
            raise ValueError(f"every `--via` must have {q0.shape[0]} values like `--from`.")
        if args.vmax is not None or args.amax is not None:
            raise ValueError("`--vmax`/`--amax` apply to --kind trapezoidal only.")
        tr = traj.bspline(np.stack([q0, *via, q1]), t, duration=args.duration)
    elif args.kind == "trapezoidal":
        tr = traj.trapezoidal(q0, q1, t, vmax=_limit(args.vmax, mask, args.deg, "--vmax"),
                              amax=_limit(args.amax, mask, args.deg, "--amax"), duration=args.duration)
    else:
        if args.vmax is not None or args.amax is not None:
            raise ValueError("`--vmax`/`--amax` apply to --kind trapezoidal only.")
        tr = getattr(traj, args.kind)(q0, q1, t, duration=args.duration)
    _emit_joint(args, tr, mask, robot)
    return 0


def _run_cartesian(args, robot, traj) -> int:
    from kinchain import se3, so3

    if args.from_pose is None or args.to_pose is None:
        raise ValueError("`--cartesian` needs `--from-pose X Y Z R P Y` and `--to-pose X Y Z R P Y`.")
    T0, T1 = (se3.from_rt(so3.from_rpy(p[3:], degrees=args.deg), p[:3]) for p in (args.from_pose, args.to_pose))
    path = traj.cartesian(T0, T1, args.steps, scaling=args.scaling, duration=args.duration)
    if robot is None:
        if args.deg:   # angles in degrees exactly when --deg is given: the angular velocity too
            path = type(path)(path.t, path.T, path.v, np.rad2deg(path.w))
        unit = "deg" if args.deg else "rad"
        _emit(args, lambda: f"# angles: {unit} (w in {unit}/s)\n" + _csv_text(path.to_csv),
              {"t": path.t, "T": path.T, "v": path.v, "w": path.w, "degrees": args.deg})
        return 0
    if args.q0 is not None:
        q0 = _joints(robot, args.q0, args.deg, "--q0")
    elif "home" in robot.configs:
        q0 = np.array(robot.configs["home"], dtype=float)
    else:
        raise ValueError("`--q0` is required: the robot has no `home` configuration.")
    if not hasattr(robot, "ik_path"):
        raise NotImplementedError("following a Cartesian path needs robot.ik_path, which this build lacks.")
    res = traj.follow(robot, path, q0)
    _emit_joint(args, res.traj, _angle_mask(robot, robot.n), robot, problems=res.problems())
    for line in res.problems():
        print(f"kinchain traj: warning: {line}", file=sys.stderr)
    return 0 if res.ok else 1


def _emit_joint(args, tr, mask, robot, problems=None) -> None:
    scale = np.where(mask, np.rad2deg(1.0), 1.0) if args.deg else np.ones(mask.shape[0])
    out = type(tr)(tr.t, tr.q * scale, tr.qd * scale, tr.qdd * scale)
    doc = {"t": out.t, "q": out.q, "qd": out.qd, "qdd": out.qdd, "degrees": args.deg,
           "units": "deg" if args.deg else "rad",
           "joint_names": list(robot.joint_names) if robot is not None else
           [f"q{i + 1}" for i in range(mask.shape[0])]}
    if problems is not None:
        doc["problems"] = problems
    _emit(args, lambda: joint_csv(out, args.deg), doc)


def _csv_text(to_csv) -> str:
    buf = io.StringIO()
    to_csv(buf)
    return buf.getvalue()


def _emit(args, csv_text, doc) -> None:
    """`csv_text()` (the CSV) or `doc` (JSON) to stdout or to the -o file."""
    if args.output is None:
        if args.json:
            print_json(doc)
        else:
            sys.stdout.write(csv_text())
        return
    ext = os.path.splitext(args.output)[1].lower()
    if ext == ".csv":
        with open(args.output, "w", newline="") as fh:
            fh.write(csv_text())
    elif ext == ".json":
        with open(args.output, "w") as fh:
            print_json(doc, fh)
    else:
        raise ValueError(f"`-o` must end in .csv or .json; got {args.output!r}.")
