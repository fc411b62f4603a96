"""``kinchain ik``: joint values for a tool pose (numerical `SerialRobot.ik`, or every closed-form
solution with ``--all``), for one pose from the command line or many from a CSV file.

Poses are given as a position (``--xyz``, the model's length unit) and roll-pitch-yaw angles
(``--rpy``, rad or deg with ``--deg``) about fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll),
`so3.from_rpy` (docs/conventions.md). The pose file is CSV with a header line naming the
columns ``x,y,z,roll,pitch,yaw`` (any order, extra columns ignored); the output CSV starts
with a ``# angles: deg|rad`` line and has one row per pose: the joint names, then
``success,position_error,rotation_error``.
This module parses and formats only; the maths is `SerialRobot.ik` / `ik_all`.
"""

from __future__ import annotations

import csv
import sys

import numpy as np

from .. import se3, so3
from ._common import add_robot_argument, angle_comment, print_json, robot_from_args

__all__ = ["register"]

POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")


def register(subparsers) -> None:
    p = subparsers.add_parser("ik", help="inverse kinematics: joint values for a tool pose",
                              description="Solve ROBOT's inverse kinematics for the pose --xyz/--rpy "
                              "(R = Rz(yaw) Ry(pitch) Rx(roll)), or for every row of --pose-file "
                              "(CSV columns x,y,z,roll,pitch,yaw). Joint limits are respected; a pose "
                              "that is not reached to 1e-9 is reported as failed (exit status 1 for a single pose).")
    add_robot_argument(p)
    p.add_argument("--xyz", nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="tool position in the base frame (model length unit)")
    p.add_argument("--rpy", nargs=3, type=float, metavar=("ROLL", "PITCH", "YAW"), default=None,
                   help="tool orientation, fixed-axis roll pitch yaw (default 0 0 0)")
    p.add_argument("--deg", action="store_true", help="angles (rpy, q0, printed q) in degrees")
    p.add_argument("--all", action="store_true", help="every closed-form solution (robot.ik_all)")
    p.add_argument("--free", type=float, metavar="VALUE", default=None,
                   help="--all on a 7-joint arm: the value held by the free joint (rad, deg with --deg; "
                   "default: its value in --q0, else the middle of its limits)")
    p.add_argument("--free-joint", metavar="J", default=None,
                   help="--all on a 7-joint arm: the joint held fixed, a name or number 1..7 "
                   "(default: the arm's own, q7 on the Panda, q3 on SRS arms like the iiwa)")
    p.add_argument("--q0", nargs="+", type=float, metavar="Q", help="start configuration")
    p.add_argument("--position-only", action="store_true",
                   help="solve the position only (e.g. the 4-joint lecture arm)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random restarts (default 0)")
    p.add_argument("--pose-file", metavar="CSV", help="solve every pose of this CSV file")
    p.add_argument("-o", "--output", metavar="CSV", help="write the --pose-file results here (default stdout)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_ik)


def _angles_out(robot, q, degrees):
    return np.where(robot.revolute, np.rad2deg(q), q) if degrees else q


SMALL = 16  # at most this many poses: solved on NumPy, so the command never imports Numba (~0.5 s)


def _backend(count: int):
    """NumPy for a few poses (no Numba import, no compile wait), the default (compiled) for pose files."""
    return "numpy" if count <= SMALL and "numba" not in sys.modules else None


def _options(robot, args):
    opts = {"rng": args.seed}
    if args.position_only:
        opts["mask"] = [1, 1, 1, 0, 0, 0]
    if args.q0 is not None:
        if len(args.q0) != robot.n:
            raise ValueError(f"--q0 needs {robot.n} values; got {len(args.q0)}.")
        q0 = np.array(args.q0)
        opts["q0"] = np.where(robot.revolute, np.deg2rad(q0), q0) if args.deg else q0
    return opts


def _ik(args) -> int:
    robot = robot_from_args(args)
    if args.pose_file:
        if args.xyz is not None or args.all:
            raise ValueError("--pose-file cannot be combined with --xyz or --all.")
        return _pose_file(robot, args)
    if args.xyz is None:
        raise ValueError("give a pose with --xyz X Y Z [--rpy R P Y], or --pose-file CSV.")
    if args.output:
        raise ValueError("-o/--output applies to --pose-file only.")
    rpy = np.zeros(3) if args.rpy is None else np.array(args.rpy)
    T = se3.from_rt(so3.from_rpy(rpy, degrees=args.deg), np.array(args.xyz))
    if args.all:
        return _all(robot, T, args)
    opts = _options(robot, args)
    q0 = opts.pop("q0", None)
    res = robot.ik(T, q0, backend=_backend(1), **opts)
    if not res.success:
        _hint_position_only(robot, T, q0, args, opts)
    q = _angles_out(robot, res.q, args.deg)
    if args.json:
        print_json({"robot": robot.name, "unit": robot.unit, "degrees": args.deg, "q": q,
                    "success": res.success, "position_error": res.position_error,
                    "rotation_error": res.rotation_error, "iterations": res.iterations,
                    "status": str(res.status)})
        return 0 if res.success else 1
    unit = "deg" if args.deg else "rad"
    print(f"{robot.name or 'robot'}: {'solved' if res.success else 'NOT solved (best effort shown)'}")
    for name, value, rev in zip(robot.joint_names, q, robot.revolute):
        print(f"  {name:>8} = {value: .6f} {unit if rev else robot.unit}")
    print(f"position error {float(res.position_error):.3g} {robot.unit}, "
          f"rotation error {float(res.rotation_error):.3g} rad, {int(res.iterations)} iterations")
    return 0 if res.success else 1


def _free_joint(robot, token) -> int:
    """The --free-joint J as an index: a joint name, or a number 1..n."""
    if token in robot.joint_names:
        return robot.joint_names.index(token)
    if token.isdigit() and 1 <= int(token) <= robot.n:
        return int(token) - 1
    raise ValueError(f"--free-joint must be a joint name ({', '.join(robot.joint_names)}) or a number "
                     f"1..{robot.n}; got {token!r}.")


def _hint_position_only(robot, T, q0, args, opts) -> None:
    """After a failed full-pose solve of an arm with < 6 joints: suggest --position-only when that solves."""
    if robot.n >= 6 or args.position_only:
        return
    if robot.ik(T, q0, backend=_backend(1), **opts, mask=[1, 1, 1, 0, 0, 0]).success:
        print(f"kinchain ik: hint: {robot.name or 'the robot'} has {robot.n} joints, too few for an arbitrary "
              "orientation; the position alone is reachable: add --position-only", file=sys.stderr)


def _all(robot, T, args) -> int:
    if not hasattr(robot, "ik_all"):
        raise NotImplementedError("--all needs the closed-form solver (robot.ik_all), not available here.")
    from ..ik import analytic

    options: dict = {}
    j = None
    value = 0.0
    if robot.n == 7:
        j = _free_joint(robot, args.free_joint) if args.free_joint is not None else \
            analytic.default_free_joint(robot.chain)
        opts = _options(robot, args)
        q0 = opts.get("q0")
        if args.free is not None:
            value = float(np.deg2rad(args.free) if args.deg and robot.revolute[j] else args.free)
        else:   # the start the single-pose command uses: --q0, else the middle of the limits
            from ..ik.numerical import default_q0

            value = float((default_q0(robot) if q0 is None else q0)[j])
        options = {"free": value, "free_joint": j}
    elif args.free is not None or args.free_joint is not None:
        raise ValueError(f"--free and --free-joint are for 7-joint arms; {robot.name or 'this robot'} has "
                         f"{robot.n} joints.")
    sol = robot.ik_all(T, **options)
    q = _angles_out(robot, sol.q, args.deg)
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    with np.errstate(invalid="ignore"):
        outside = [[robot.joint_names[i] for i in np.flatnonzero((sol.q[k] < lo) | (sol.q[k] > hi))]
                   for k in range(len(sol.branch))]
    rows = [{"branch": b, "q": q[k], "valid": sol.valid[k], "within_limits": sol.within_limits[k],
             "outside_limits": outside[k] if sol.valid[k] else [],
             "position_error": sol.position_error[k], "rotation_error": sol.rotation_error[k]}
            for k, b in enumerate(sol.branch)]
    unit = "deg" if args.deg else "rad"
    held = None
    if j is not None:
        shown_value = float(np.rad2deg(value)) if args.deg and robot.revolute[j] else value
        held = f"{robot.joint_names[j]} = {shown_value:.6g} {unit if robot.revolute[j] else robot.unit} held"
    if args.json:
        doc = {"robot": robot.name, "unit": robot.unit, "degrees": args.deg, "solutions": rows}
        if j is not None:
            doc.update(free_joint=robot.joint_names[j], free=shown_value)
        print_json(doc)
        return 0 if np.any(sol.valid) else 1
    shown = [r for r in rows if r["valid"]]
    inside = sum(bool(r["within_limits"]) for r in shown)
    print(f"{robot.name or 'robot'}: {len(shown)} closed-form solution(s), {inside} within the joint limits "
          f"(q in {unit}{'' if held is None else '; ' + held})")
    if not shown:
        if held is not None:
            print(f"  none with {held.removesuffix(' held')}: another --free VALUE may reach the pose")
        return 1
    names = list(robot.joint_names)
    cells = [[f"{v:.5f}" for v in r["q"]] for r in shown]
    width = [max(len(names[i]), *(len(c[i]) for c in cells)) for i in range(robot.n)]
    bw = max(len("branch"), *(len(r["branch"]) for r in shown))
    head = [f"pos err [{robot.unit}]", "rot err [rad]"]
    print("  " + "  ".join([f"{'branch':<{bw}}"] + [f"{nm:>{w}}" for nm, w in zip(names, width)]
                           + [f"{h:>{len(h)}}" for h in head] + ["limits"]))
    for r, c in zip(shown, cells):
        lim = "ok" if r["within_limits"] else "outside: " + ", ".join(r["outside_limits"])
        print("  " + "  ".join([f"{r['branch']:<{bw}}"] + [f"{v:>{w}}" for v, w in zip(c, width)]
                               + [f"{r['position_error']:>{len(head[0])}.2g}",
                                  f"{r['rotation_error']:>{len(head[1])}.2g}", lim]))
    return 0


def _read_poses(path) -> tuple[np.ndarray, list[int]]:
    """Poses (N, 6) and the file line of each; errors in the user's terms ("poses.csv line 3: ...")."""
    import os
    if not os.path.isfile(path):
        raise ValueError(f"pose file {path!r} does not exist.")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip().lower() for h in (reader.fieldnames or [])]
        missing = [c for c in POSE_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path} line 1: the header must name the columns {','.join(POSE_COLUMNS)}; "
                             f"missing {','.join(missing)}.")
        rows, lines = [], []
        for row in reader:
            line = reader.line_num
            row = {k.strip().lower(): v for k, v in row.items() if k is not None}
            if not any((v or "").strip() for v in row.values()):
                continue                     # a blank line
            values = []
            for c in POSE_COLUMNS:
                text = (row.get(c) or "").strip()
                if not text:
                    raise ValueError(f"{path} line {line}: no value for {c} (the header names "
                                     f"{len(header)} columns).")
                try:
                    v = float(text)
                except ValueError:
                    raise ValueError(f"{path} line {line}: {c} = {text!r} is not a number.") from None
                if not np.isfinite(v):
                    raise ValueError(f"{path} line {line}: {c} = {text}; poses must be finite numbers.")
                values.append(v)
            rows.append(values)
            lines.append(line)
    if not rows:
        raise ValueError(f"{path}: no poses after the header.")
    return np.array(rows), lines


def _not_solved(path, lines, success) -> None:
    """One stderr line naming the pose-file lines that were not solved (nothing when all were)."""
    failed = [line for line, ok in zip(lines, success) if not ok]
    if failed:
        shown = ", ".join(map(str, failed[:10])) + (", ..." if len(failed) > 10 else "")
        print(f"kinchain ik: {len(failed)} of {len(lines)} poses not solved ({path} line"
              f"{'s' if len(failed) > 1 else ''} {shown})", file=sys.stderr)


def _pose_file(robot, args) -> int:
    poses, lines = _read_poses(args.pose_file)
    T = se3.from_rt(so3.from_rpy(poses[:, 3:], degrees=args.deg), poses[:, :3])
    opts = _options(robot, args)
    q0 = opts.pop("q0", None)
    res = robot.ik(T, q0, backend=_backend(len(T)), **opts)
    q = _angles_out(robot, res.q, args.deg)
    if args.json:
        print_json({"robot": robot.name, "unit": robot.unit, "degrees": args.deg, "q": q, "success": res.success,
                    "position_error": res.position_error, "rotation_error": res.rotation_error})
        _not_solved(args.pose_file, lines, res.success)
        return 0
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        out.write(angle_comment(args.deg) + "\n")
        w = csv.writer(out)
        w.writerow(list(robot.joint_names) + ["success", "position_error", "rotation_error"])
        for k in range(len(q)):
            w.writerow([repr(float(v)) for v in q[k]] + [int(res.success[k]), f"{res.position_error[k]:.3e}",
                                                         f"{res.rotation_error[k]:.3e}"])
    finally:
        if args.output:
            out.close()
    _not_solved(args.pose_file, lines, res.success)
    if args.output:
        print(f"wrote {args.output}: {int(res.success.sum())} of {len(q)} poses solved", file=sys.stderr)
    return 0
