"""Helpers shared by the subcommands: robot lookup, number parsing, output formats."""

from __future__ import annotations

import json
import os
import sys

import numpy as np

__all__ = ["resolve_robot", "robot_from_args", "format_matrix", "print_json", "add_robot_argument",
           "add_file_options", "parse_joint_values", "shell_words",
           "joint_csv", "csv_angle_unit", "angle_comment"]


def add_robot_argument(parser, *, optional: bool = False) -> None:
    """The ROBOT positional (`optional`: may be left out) and the options of robot files."""
    kwargs = {"nargs": "?", "default": None} if optional else {}
    parser.add_argument("robot", metavar="ROBOT", **kwargs,
                        help="a model name (see `kinchain robots`; planarN for an N-link planar arm), "
                             "a .yaml/.json DH table, or a .urdf/.xacro file (FILE.urdf:TIP picks the tip "
                             "link, FILE.urdf:BASE:TIP both ends of the chain)")
    add_file_options(parser)


def add_file_options(parser) -> None:
    """--package-dir DIR (repeatable) and --xacro-arg NAME:=VALUE (repeatable) for URDF/xacro files."""
    parser.add_argument("--package-dir", metavar="DIR", action="append", default=None,
                        help="folder holding ROS packages (or a package itself) for package:// mesh paths "
                             "and xacro's $(find pkg); repeatable; then ROS_PACKAGE_PATH")
    parser.add_argument("--xacro-arg", metavar="NAME:=VALUE", action="append", default=None,
                        help="argument of a .xacro file, as xacro takes it; repeatable")


def robot_from_args(args, *, meshes: tuple = ()):
    """`resolve_robot` with the ROBOT, --package-dir and --xacro-arg of parsed arguments."""
    return resolve_robot(args.robot, getattr(args, "package_dir", None),
                         xacro_args=parse_xacro_args(getattr(args, "xacro_arg", None)), meshes=meshes)


def parse_xacro_args(words) -> dict | None:
    """{name: value} from NAME:=VALUE words (ValueError naming the option)."""
    if not words:
        return None
    out = {}
    for word in words:
        name, sep, value = word.partition(":=")
        if not sep or not name.strip():
            raise ValueError(f"--xacro-arg must be NAME:=VALUE; got {word!r}.")
        out[name.strip()] = value
    return out


def _split_spec(spec: str):
    """(path, base, tip) from FILE.urdf[:TIP] or FILE.urdf:BASE:TIP (also .xacro)."""
    for ext in (".urdf", ".xacro"):
        head, _, ends = spec.partition(ext + ":")
        if ends:
            base, _, tip = ends.rpartition(":")
            return head + ext, base or None, tip or None
    return spec, None, None


# the library names its parameters; the command line names what a shell user types instead
_IN_SHELL_WORDS = (
    ("; pass `tip` to choose one.", "; choose one as {path}:TIP (or {path}:BASE:TIP)."),
    ("; pass `base`.", "; choose one as {path}:BASE:TIP."),
    ("`base` link ", "base link (FILE:BASE:TIP) "),
    ("`tip` link ", "tip link (FILE:TIP) "),
    ("`package_dirs`", "--package-dir"),
    ("`xacro_args` apply", "--xacro-arg applies"),
)


def shell_words(msg: str, path: str) -> str:
    """An io error message with the library's parameter names replaced by the command line's forms."""
    for lib, cli in _IN_SHELL_WORDS:
        msg = msg.replace(lib, cli.format(path=path))
    return msg


_WARNED: set = set()   # warnings already printed by this command (a file loaded twice warns once)


def _warn(text: str) -> None:
    if text not in _WARNED:
        _WARNED.add(text)
        print(f"kinchain: warning: {text}", file=sys.stderr)


_USES = {"visuals": "they are not drawn", "collisions": "collision checks cannot use them"}


def _report_urdf_warning(message, robot, meshes: tuple) -> None:
    """One plain stderr line per URDF warning; missing mesh files only of the kinds the command uses.

    `meshes` names them: "visuals" (the command draws ``robot.visuals``), "collisions" (it checks
    ``robot.collisions``); a command that uses neither mentions no mesh file.
    """
    notes = getattr(message, "notes", None)
    if notes is None or not getattr(message, "source", ""):
        _warn(str(message))
        return
    src = message.source
    if notes:
        _warn(f"{src}: " + "; ".join(notes) + ".")
    fallback = str(getattr(message, "collision_note", None) or "")
    if "collisions" in meshes and fallback:
        _warn(f"{src}: {fallback}.")
    from kinchain.io._errors import missing_meshes_text
    for kind in meshes:
        missing = [g.mesh for g in getattr(robot, kind, ()) if g.geometry == "mesh" and not g.mesh_found]
        if missing:
            _warn(f"{src}: {missing_meshes_text(missing)}; {_USES[kind]} (give the folder holding their ROS "
                  "package with --package-dir DIR)")


def resolve_robot(spec: str, package_dirs=None, *, xacro_args=None, meshes: tuple = (),
                  base: str | None = None, tip: str | None = None):
    """A zoo model by name, or a robot file by path (ValueError naming both options).

    ``planarN`` builds ``models.planar(N)``; ``FILE.urdf:TIP`` and
    ``FILE.urdf:BASE:TIP`` choose the chain of a URDF with several leaves
    (or `base` / `tip`, ``kinchain convert``'s options). `package_dirs` and
    `xacro_args` go to `load_robot` for URDF/xacro files. Warnings of the
    reader are printed once per command as one plain line each, the
    missing mesh files only of the kinds the command uses (`meshes`: "visuals", "collisions").
    """
    from kinchain import models
    if spec in models.names() or (spec.startswith("planar") and spec[6:].isdigit()):
        if base or tip or package_dirs or xacro_args:
            raise ValueError(f"{spec!r} is a model name: base/tip, --package-dir and --xacro-arg apply to "
                             "URDF files.")
        return getattr(models, spec)() if spec in models.names() else models.planar(int(spec[6:]))
    path, spec_base, spec_tip = _split_spec(spec)
    if (spec_base or spec_tip) and (base or tip):
        raise ValueError(f"give the chain's ends once: {spec!r} or --base/--tip, not both.")
    kwargs = {"base": spec_base or base, "tip": spec_tip or tip}
    ext = os.path.splitext(path)[1].lower()
    if ext in (".yaml", ".yml", ".json", ".urdf", ".xacro"):
        if not os.path.exists(path):
            raise ValueError(f"robot file {path!r} does not exist.")
        if ext not in (".urdf", ".xacro"):
            if kwargs["base"] or kwargs["tip"] or package_dirs or xacro_args:
                raise ValueError(f"{path!r} is a DH table: base/tip, --package-dir and --xacro-arg apply to "
                                 "URDF files.")
            kwargs = {}
        else:
            kwargs.update(package_dirs=package_dirs, xacro_args=xacro_args)
        return _load(path, kwargs, meshes)
    raise ValueError(f"unknown robot {spec!r}: give a model name ({', '.join(models.names())}) "
                     "or a path to a .yaml, .json, .urdf or .xacro file.")


def _load(path: str, kwargs: dict, meshes: tuple):
    import warnings

    from kinchain import load_robot
    from kinchain.io.urdf import URDFError, URDFWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", URDFWarning)
        try:
            robot = load_robot(path, **{k: v for k, v in kwargs.items() if v is not None})
        except (URDFError, TypeError) as exc:
            raise type(exc)(shell_words(str(exc), path)) from None
    for w in caught:   # one plain line on stderr instead of Python's warning format
        if issubclass(w.category, URDFWarning):
            _report_urdf_warning(w.message, robot, meshes)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return robot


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


# -- a collision scene from the command line (kinchain collide, kinchain view) ------------------------
def add_scene_options(p) -> None:
    """--scene, --srdf, --spheres, --padding: what `scene_from_args` builds a `collision.Scene` from."""
    p.add_argument("--scene", metavar="SCENE.yaml", default=None,
                   help="obstacles: a MoveIt PlanningScene YAML file (world.collision_objects)")
    p.add_argument("--srdf", metavar="FILE", default=None,
                   help="the robot's SRDF: its <disable_collisions> pairs are not checked")
    p.add_argument("--spheres", metavar="FILE", default=None,
                   help="sphere model from a spherized URDF (default: fitted to the collision geometry)")
    p.add_argument("--padding", type=float, default=0.0, help="inflate the robot by this much (model unit)")


def wants_scene(args) -> bool:
    """True when any scene option was given."""
    return any(getattr(args, k, None) for k in ("scene", "srdf", "spheres", "padding"))


def _existing(path, option: str):
    if path is not None and not os.path.isfile(path):
        raise ValueError(f"{option} file {path!r} does not exist.")
    return path


def scene_from_args(robot, args):
    """`collision.Scene` of `robot` from the --scene/--srdf/--spheres/--padding options (ValueError naming them)."""
    from kinchain import collision

    if not getattr(robot, "collisions", ()):
        raise ValueError(f"{robot.name or args.robot} has no collision geometry (DH models have none: give a "
                         "URDF file with <collision> or <visual> elements).")
    srdf = _existing(args.srdf, "--srdf")
    options = {"srdf": srdf, "spheres": _existing(args.spheres, "--spheres"), "padding": args.padding}
    if not args.padding >= 0:
        raise ValueError(f"--padding must be >= 0; got {args.padding}.")
    if args.scene is None:
        return collision.Scene(robot, **options)
    path = _existing(args.scene, "--scene")
    return collision.Scene.from_moveit(robot, path, **options)


def joint_limit_option(values, mask, degrees: bool, name: str):
    """A per-joint limit option (`--vmax` ...): None, or 1 or n values as (n,), degrees converted
    where `mask` (revolute joints) says so (`kinchain traj` and `kinchain plan` share it)."""
    if values is None:
        return None
    v = np.array(values, dtype=float)
    if v.shape[0] not in (1, mask.shape[0]):
        raise ValueError(f"`{name}` takes 1 or {mask.shape[0]} values; got {v.shape[0]}.")
    v = np.broadcast_to(v, mask.shape)
    return np.where(mask, np.deg2rad(v), v) if degrees else v.copy()
