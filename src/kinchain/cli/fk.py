"""``kinchain fk`` (the pose, like the lecture's MATLAB session), ``kinchain show`` (a robot's
DH table) and ``kinchain robots`` (the model zoo).

The maths is `SerialRobot.fk` / `fk_all`; this module only parses and formats.
A single configuration runs on the NumPy path, so the command never waits for
Numba to import.
"""

from __future__ import annotations

import inspect
import math
import sys
import warnings

import numpy as np

from ..robot.serial import JointLimitWarning
from ._common import add_robot_argument, format_matrix, parse_joint_values, print_json, robot_from_args

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("fk", help="forward kinematics: the tool pose T6 for joint values",
                              description="Print the pose of ROBOT's last frame in its base frame for "
                              "joint values Q (rad, or deg with --deg; prismatic joints in the model's "
                              "length unit) or one configuration name, like the lecture's T6 printout.")
    add_robot_argument(p)
    p.add_argument("q", nargs="+", metavar="Q", help="joint values, or one configuration name of the model "
                   "(write `--` before them if one looks like -1e-3)")
    p.add_argument("--deg", action="store_true", help="revolute joint values are in degrees (also in the "
                   "--json output)")
    p.add_argument("--all", action="store_true", help="print every link frame T0 (base) ... Tn")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_fk)

    s = subparsers.add_parser("show", help="a robot's DH table, joint limits and named configurations",
                              description="Print ROBOT's DH table (lengths in its unit, angles in deg), "
                              "joint types, offsets, limits, base/tool and named configurations.")
    add_robot_argument(s)
    s.add_argument("--json", action="store_true", help="machine-readable output (angles in rad)")
    s.set_defaults(func=_show)

    r = subparsers.add_parser("robots", help="list the model zoo",
                              description="One line per model of kinchain.models: name, number of "
                              "joints, DH convention, length unit, description.")
    r.add_argument("--json", action="store_true", help="machine-readable output")
    r.set_defaults(func=_robots)


# -- helpers ------------------------------------------------------------------
def _num(x: float, decimals: int = 4) -> str:
    """Short fixed-point text: 4 decimals, trailing zeros dropped, no "-0"."""
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf"
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _vector(v) -> str:
    return "[" + " ".join(_num(float(x)) for x in v) + "]"


def _joint_values(robot, tokens, degrees: bool) -> tuple[np.ndarray, str]:
    """q (n,) in rad / length unit, from numbers or one configuration name, plus a caption."""
    q = parse_joint_values(robot, tokens, degrees=degrees)
    if len(tokens) == 1 and tokens[0] in robot.configs:
        return q, f"configuration {tokens[0]!r}"
    caption = ", ".join(f"{nm} = {t}" for nm, t in zip(robot.joint_names, tokens))
    return q, caption + (" (deg)" if degrees else "")


def _is_identity(T) -> bool:
    return bool(np.allclose(T, np.eye(4), rtol=0, atol=1e-12))


# -- kinchain fk ----------------------------------------------------------------
def _fk(args) -> int:
    robot = robot_from_args(args)
    q, caption = _joint_values(robot, args.q, args.deg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", JointLimitWarning)
        frames = robot.fk_all(q) if args.all else None
        T = frames[-1] if args.all else robot.fk(q)  # type: ignore[index]
    for w in caught:
        print(f"kinchain fk: warning: {w.message}", file=sys.stderr)
    point = T[:, 3]
    if args.json:
        # angles in degrees exactly when --deg is given, and the JSON says so (the rule of every command)
        shown = np.where(robot.revolute, np.rad2deg(q), q) if args.deg else q
        out = {"robot": robot.name or args.robot, "q": shown, "degrees": args.deg, "unit": robot.unit, "T": T,
               "point": point[:3]}
        if args.all:
            out["frames"] = frames
        print_json(out)
        return 0
    print(f"{robot.name or args.robot}: {caption}")
    if args.all:
        last = " (T6" + ("" if _is_identity(robot.chain.tool) else ", with the tool") + ")"
        for i, F in enumerate(frames):  # type: ignore[arg-type]
            label = " (base)" if i == 0 else (last if i == len(frames) - 1 else "")  # type: ignore[arg-type]
            print(f"T{i}{label} =\n{format_matrix(F)}")
    else:
        print(f"T6 =\n{format_matrix(T)}")
    print(f"end point in the base frame ({robot.unit}): {_vector(point)}")
    return 0


# -- kinchain show ------------------------------------------------------------------
def _limits(lo: float, hi: float, revolute: bool, unit: str) -> str:
    if not (math.isfinite(lo) or math.isfinite(hi)):
        return "none"
    conv = math.degrees if revolute else float
    return f"{_num(conv(lo), 2)} .. {_num(conv(hi), 2)} {'deg' if revolute else unit}"


def _table(header, rows) -> list[str]:
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]
    return ["  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip() for row in [header, *rows]]


def _dh_lines(robot) -> list[str]:
    u = robot.unit
    header = ("joint", "name", "type", f"a [{u}]", "alpha [deg]", f"d [{u}]", "theta [deg]", "offset", "limits")
    rows = []
    for i, (lk, nm, (lo, hi)) in enumerate(zip(robot.links, robot.joint_names, robot.qlim)):
        rev = lk.joint == "revolute"
        offset = f"{_num(math.degrees(lk.offset), 2)} deg" if rev else f"{_num(lk.offset)} {u}"
        rows.append((i + 1, nm, lk.joint, _num(lk.a), _num(math.degrees(lk.alpha), 2), _num(lk.d),
                     _num(math.degrees(lk.theta), 2), offset, _limits(lo, hi, rev, u)))
    formula = ("A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)" if robot.convention == "standard"
               else "A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d)")
    return [f"{robot.name}: {robot.n} joints, {robot.convention} DH ({formula}), lengths in {u}",
            *_table(header, rows),
            "joint value q_i (+ offset) is added to theta (revolute) or to d (prismatic)"]


def _chain_lines(robot) -> list[str]:
    ch, u = robot.chain, robot.unit
    rows = [(i + 1, nm, "revolute" if r else "prismatic", _vector(ax), _limits(lo, hi, r, u))
            for i, (nm, r, ax, (lo, hi)) in enumerate(zip(robot.joint_names, robot.revolute, ch.axis,
                                                          robot.qlim))]
    extra = "" if ch.coupling is None else f" ({ch.n_motions} motions, coupled)"
    return [f"{robot.name}: {robot.n} joints{extra}, general chain (no DH table), lengths in {u}",
            *_table(("joint", "name", "type", "axis", "limits"), rows)]


def _show_json(robot) -> None:
    """The description as JSON: angles and revolute values in rad, lengths in the robot's unit."""
    links = None
    if robot.links is not None and robot.n == len(robot.links):
        links = [{"a": lk.a, "alpha": lk.alpha, "d": lk.d, "theta": lk.theta, "joint": lk.joint,
                  "offset": lk.offset} for lk in robot.links]
    print_json({"name": robot.name, "n": robot.n, "degrees": False, "convention": robot.convention, "unit": robot.unit,
                "joint_names": list(robot.joint_names), "revolute": robot.revolute.tolist(),
                "qlim": robot.qlim, "links": links, "base": robot.chain.base, "tool": robot.chain.tool,
                "configs": dict(robot.configs)})


def _show(args) -> int:
    robot = robot_from_args(args)
    if args.json:
        _show_json(robot)
        return 0
    lines = _dh_lines(robot) if robot.links is not None and robot.n == len(robot.links) else _chain_lines(robot)
    for label, T in (("base", robot.chain.base), ("tool", robot.chain.tool)):
        lines.append(f"{label}: identity" if _is_identity(T) else f"{label} =\n{format_matrix(T)}")
    if robot.configs:
        lines.append("configurations (revolute in deg, prismatic in " + robot.unit + "):")
        width = max(len(k) for k in robot.configs)
        for key, q in robot.configs.items():
            shown = np.where(robot.revolute, np.rad2deg(q), q)
            lines.append(f"  {key.ljust(width)}  {_vector(shown)}")
    print("\n".join(lines))
    return 0


# -- kinchain robots ------------------------------------------------------------
def _robots(args) -> int:
    from kinchain import models

    rows = []
    for name in models.names():
        fn = getattr(models, name)
        # a model taking its joint count (planar(n)) is listed as the ROBOT word that builds it: planarN
        sized = next(iter(inspect.signature(fn).parameters), None) == "n"
        robot = fn()
        doc = (inspect.getdoc(fn) or "").split("\n")[0].rstrip(".").replace("`n`", "N")
        if sized:
            name, doc = name + "N", doc + f" ({name}3: 3 joints; {name} alone: {robot.n})"
        rows.append((name, "N" if sized else str(robot.n), robot.convention or "chain", robot.unit, doc))
    if args.json:
        keys = ("name", "joints", "convention", "unit", "description")
        print_json([dict(zip(keys, (nm, None if n == "N" else int(n), *rest))) for nm, n, *rest in rows])
        return 0
    print("\n".join(_table(("name", "joints", "convention", "unit", "description"), rows)))
    return 0
