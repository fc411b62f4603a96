"""Helpers shared by the subcommands: robot lookup, number parsing, output formats."""

from __future__ import annotations

import json
import os
import sys

import numpy as np

__all__ = ["resolve_robot", "format_matrix", "print_json", "add_robot_argument", "parse_joint_values",
           "joint_csv", "csv_angle_unit", "angle_comment"]


def add_robot_argument(parser) -> None:
    parser.add_argument("robot", metavar="ROBOT",
                        help="a model name (see `kinchain robots`; planarN for an N-link planar arm), "
                             "a .yaml/.json DH table, or a .urdf/.xacro file (FILE.urdf:TIP picks the tip "
                             "link, FILE.urdf:BASE:TIP both ends of the chain; $(find pkg) and package:// "
                             "resolve through ROS_PACKAGE_PATH)")


def resolve_robot(spec: str):
    """A zoo model by name, or a robot file by path (ValueError naming both options).

    ``planarN`` builds ``models.planar(N)``; ``FILE.urdf:TIP`` and
    ``FILE.urdf:BASE:TIP`` choose the chain of a URDF with several leaves.
    """
    from kinchain import models
    if spec in models.names():
        return getattr(models, spec)()
    if spec.startswith("planar") and spec[6:].isdigit():
        return models.planar(int(spec[6:]))
    path, kwargs = spec, {}
    for ext in (".urdf", ".xacro"):
        head, _, ends = spec.partition(ext + ":")
        if ends:
            base, _, tip = ends.rpartition(":")
            path, kwargs = head + ext, {"tip": tip or None, "base": base or None}
            break
    if os.path.splitext(path)[1].lower() in (".yaml", ".yml", ".json", ".urdf", ".xacro"):
        if not os.path.exists(path):
            raise ValueError(f"robot file {path!r} does not exist.")
        import warnings

        from kinchain import load_robot
        from kinchain.io.urdf import URDFWarning

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", URDFWarning)
            robot = load_robot(path, **kwargs)
        for w in caught:   # one plain line on stderr instead of Python's warning format
            if issubclass(w.category, URDFWarning):
                print(f"kinchain: warning: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return robot
    raise ValueError(f"unknown robot {spec!r}: give a model name ({', '.join(models.names())}) "
                     "or a path to a .yaml, .json, .urdf or .xacro file.")


def parse_joint_values(robot, tokens, *, degrees: bool = False, what: str = "Q") -> np.ndarray:
    """Joint values (n,) in rad / the model's length unit from command-line words.

    `tokens` are numbers, or one name of ``robot.configs`` (stored in rad, so
    `degrees` does not apply to it). With `degrees`, revolute joints are
    converted from degrees. `robot` None (``kinchain traj`` without a ROBOT):
    any count, no configuration names, every value an angle. `what` names the
    argument in error messages (ValueError: not numbers, wrong count, not finite).
    """
    configs = robot.configs if robot is not None else {}
    if len(tokens) == 1 and tokens[0] in configs:
        return np.array(configs[tokens[0]], dtype=float)
    try:
        q = np.array([float(t) for t in tokens])
    except ValueError:
        names = ", ".join(configs) or ("none" if robot is not None else "none without a ROBOT")
        count = "" if robot is None else f"{robot.n} "
        raise ValueError(f"{what} must be {count}numbers or a configuration name ({names}); "
                         f"got {' '.join(tokens)!r}.") from None
    if robot is not None and q.shape[0] != robot.n:
        raise ValueError(f"{what} must be {robot.n} joint values for {robot.name or 'the robot'} "
                         f"({', '.join(robot.joint_names)}); got {q.shape[0]}.")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{what} must be finite numbers; got {' '.join(tokens)!r}.")
    if degrees:
        revolute = np.ones(q.shape[0], bool) if robot is None else np.asarray(robot.revolute, dtype=bool)
        q = np.where(revolute, np.deg2rad(q), q)
    return q


def format_matrix(M, decimals: int = 4) -> str:
    """Rows of a matrix in the MATLAB session's fixed-width style."""
    M = np.asarray(M, dtype=float)
    cells = [[f"{0.0 if abs(x) < 0.5 * 10 ** -decimals else x:.{decimals}f}" for x in row] for row in M]
    width = max(len(c) for row in cells for c in row) + 2
    return "\n".join("".join(c.rjust(width) for c in row) for row in cells)


def print_json(obj, stream=None) -> None:
    """JSON with arrays as nested lists; NaN written as null."""
    def conv(x):
        if isinstance(x, np.ndarray):
            return conv(x.tolist())
        if isinstance(x, (list, tuple)):
            return [conv(v) for v in x]
        if isinstance(x, dict):
            return {k: conv(v) for k, v in x.items()}
        if isinstance(x, (float, np.floating)):
            return None if not np.isfinite(x) else float(x)
        if isinstance(x, np.integer):
            return int(x)
        if isinstance(x, np.bool_):
            return bool(x)
        return x
    json.dump(conv(obj), stream or sys.stdout, indent=2)
    (stream or sys.stdout).write("\n")


# the first line of a joint trajectory CSV the commands write: the angle unit travels with the numbers
_ANGLES = ("# angles: {unit} (revolute joints: q in {unit}, qd in {unit}/s, qdd in {unit}/s^2; prismatic "
           "joints in the model's length unit)")


def joint_csv(tr, degrees: bool) -> str:
    """A joint trajectory as CSV text: a ``# angles: deg|rad`` comment line, then `Trajectory.to_csv`'s table.

    `tr` already holds its revolute values in the unit `degrees` names.
    """
    import io
    buf = io.StringIO()
    tr.to_csv(buf)
    return angle_comment(degrees) + "\n" + buf.getvalue()


def angle_comment(degrees: bool) -> str:
    """The ``# angles: deg|rad (...)`` first line of the CSV files the commands write."""
    return _ANGLES.format(unit="deg" if degrees else "rad")


def csv_angle_unit(lines) -> str | None:
    """"deg" or "rad" from the leading ``#`` comment lines of a CSV (`joint_csv`), None when none says."""
    import re
    for line in lines:
        if not line.startswith("#"):
            break
        m = re.match(r"#\s*angles:\s*(deg|rad)\b", line)
        if m:
            return m.group(1)
    return None
