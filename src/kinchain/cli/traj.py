"""``kinchain traj``: joint-space or Cartesian trajectories as CSV or JSON.

Joint space: ``kinchain traj [ROBOT] --from Q... --to Q... [--kind quintic]``; with
``--time-optimal`` (and any number of ``--via Q...``) the fastest motion along the straight
segments within the robot's limits or ``--vmax/--amax/--jmax`` (``kinchain.traj.time_optimal``).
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

from ._common import add_file_options, joint_csv, joint_limit_option as _limit, parse_joint_values, print_json, \
    robot_from_args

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
    p.add_argument("--steps", type=int, default=50, help="number of samples (default 50)")
    p.add_argument("--duration", type=float, default=None,
                   help="motion time in s (default 1; trapezoidal with limits: the shortest possible)")
    p.add_argument("--vmax", type=float, nargs="+", default=None,
                   help="velocity limit(s) per s (trapezoidal, --time-optimal; default: the robot's)")
    p.add_argument("--amax", type=float, nargs="+", default=None,
                   help="acceleration limit(s) per s^2 (trapezoidal, --time-optimal; default: the robot's)")
    p.add_argument("--jmax", type=float, nargs="+", default=None,
                   help="--time-optimal: jerk limit(s) per s^3 (default: the robot's when it has finite ones)")
    p.add_argument("--time-optimal", action="store_true",
                   help="fastest motion along the straight segments --from, --via..., --to within the limits")
    p.add_argument("--via", nargs="+", action="append", metavar="Q", default=None,
                   help="--time-optimal or --kind bspline: an intermediate waypoint, joint values or a config "
                   "name (repeat for more, in order)")
    p.add_argument("--blend", type=float, default=0.0,
                   help="--time-optimal: round corners within this joint-space distance (default 0: stop)")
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
    p.add_argument("--force", action="store_true",
                   help="Cartesian with ROBOT: write the trajectory even where IK failed (exit status stays 1)")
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
    if args.time_optimal:
        _emit_joint(args, _time_optimal(args, robot, traj, q0, q1, mask), mask, robot)
        return 0
    if args.jmax is not None:
        raise ValueError("`--jmax` applies to --time-optimal only.")
    if args.via is not None and args.kind != "bspline":
        raise ValueError("`--via` applies to --time-optimal and --kind bspline only.")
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


def _time_optimal(args, robot, traj, q0, q1, mask):
    vias = [_joints(robot, v, args.deg, "--via") for v in (args.via or [])]
    for v in vias:
        if v.shape != q0.shape:
            raise ValueError(f"`--via` must have {q0.shape[0]} values like `--from`; got {v.shape[0]}.")
    if args.duration is not None:
        raise ValueError("`--duration` does not apply to --time-optimal (the limits set the duration).")
    vmax, amax, jmax = (_limit(v, mask, args.deg, name) for v, name in
                        ((args.vmax, "--vmax"), (args.amax, "--amax"), (args.jmax, "--jmax")))
    vmax, amax, jmax = (np.broadcast_to(v, mask.shape).copy() if v is not None else None for v in (vmax, amax, jmax))
    if robot is None and (vmax is None or amax is None):
        raise ValueError("--time-optimal needs a ROBOT (its limits) or both `--vmax` and `--amax`.")
    if jmax is None and robot is not None and np.all(np.isfinite(robot.jlim)):
        jmax = robot.jlim
    amax_ = amax if amax is not None or robot is None else robot.alim
    if amax_ is not None and not np.all(np.isfinite(amax_)):
        raise ValueError(f"{robot.name or 'the robot'} has no acceleration limit for every joint; give `--amax`.")
    return traj.time_optimal(np.stack([q0, *vias, q1]), vmax=vmax, amax=amax, jmax=jmax, robot=robot,
                             blend=args.blend, t=args.steps)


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
    failed = not (np.all(res.success) and np.all(res.within_limits) and not np.any(res.jump))   # IK lost the path
    if not failed or args.force:
        _emit_joint(args, res.traj, _angle_mask(robot, robot.n), robot, problems=res.problems())
    if failed:
        wrote = "; written anyway (--force)" if args.force else "; nothing written (--force writes it anyway)"
        print(f"kinchain traj: error: the Cartesian path failed: {'; '.join(res.problems())}{wrote}",
              file=sys.stderr)
        return 1
    for line in res.problems():      # followed, but at a singularity or faster than robot.vlim
        print(f"kinchain traj: warning: {line}", file=sys.stderr)
    return 0 if res.ok else 1


def _emit_joint(args, tr, mask, robot, problems=None) -> None:
    scale = np.where(mask, np.rad2deg(1.0), 1.0) if args.deg else np.ones(mask.shape[0])
    out = type(tr)(tr.t, tr.q * scale, tr.qd * scale, tr.qdd * scale,
                   None if tr.qddd is None else tr.qddd * scale, tr.s)
    doc = {"t": out.t, "q": out.q, "qd": out.qd, "qdd": out.qdd, "degrees": bool(args.deg),
           "units": "deg" if args.deg else "rad",
           "joint_names": list(robot.joint_names) if robot is not None else
           [f"q{i + 1}" for i in range(mask.shape[0])]}
    if out.qddd is not None:
        doc["qddd"] = out.qddd
    if out.s is not None:
        doc["s"] = out.s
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
