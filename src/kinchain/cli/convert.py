"""``kinchain convert IN OUT``: between DH table files (.yaml/.json) and URDF (.urdf; .xacro as input).

Reading a URDF picks the chain with ``--base``/``--tip``; writing a DH table
from a URDF finds the DH parameters (``--convention``) with
`kinchain.io.urdf.chain_to_dh`. The maths lives in `kinchain.io.urdf` and
`kinchain.io`; this module only parses and reports.
"""

from __future__ import annotations

import os

import numpy as np

from ._common import _split_spec, add_file_options, parse_xacro_args, resolve_robot

__all__ = ["register"]

_TABLES = (".yaml", ".yml", ".json")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert", help="convert between DH table files (.yaml/.json) and URDF (.urdf)",
        description="Read IN (a .yaml/.json DH table, a .urdf or .xacro file, or a model name) and write OUT "
                    "(.yaml/.json/.urdf). URDF -> DH finds a DH table plus base and tool transforms "
                    "with the same forward kinematics.")
    p.add_argument("input", metavar="IN",
                   help="a .yaml/.json/.urdf/.xacro file or a model name (see `kinchain robots`); "
                        "FILE.urdf:TIP / FILE.urdf:BASE:TIP choose the chain of a URDF, as for every command")
    p.add_argument("output", metavar="OUT", help="the .yaml/.yml/.json/.urdf file to write")
    p.add_argument("--base", metavar="LINK", help="URDF input: link to use as the base (default: the root)")
    p.add_argument("--tip", metavar="LINK", help="URDF input: link to use as the tool (default: the only leaf)")
    add_file_options(p)
    p.add_argument("--convention", choices=("standard", "modified"), default=None,
                   help="DH output: convention of the table (default: the input's, else standard)")
    p.add_argument("--angles", choices=("deg", "rad"), default=None,
                   help="DH output: angle unit in the file (default: deg when exact, else rad)")
    p.set_defaults(func=_convert)


def _load(args):
    """The input robot, read as every command reads ROBOT (plus --base/--tip)."""
    from kinchain import models

    src = args.input
    path = _split_spec(src)[0]
    if os.path.splitext(path)[1].lower() not in _TABLES + (".urdf", ".xacro") and src not in models.names() \
            and not (src.startswith("planar") and src[6:].isdigit()):
        raise ValueError(f"IN must be a .yaml, .yml, .json, .urdf or .xacro file or a model name "
                         f"({', '.join(models.names())}); got {src!r}.")
    return resolve_robot(src, args.package_dir, xacro_args=parse_xacro_args(args.xacro_arg),
                         base=args.base, tip=args.tip)


def _convert(args) -> int:
    out_ext = os.path.splitext(args.output)[1].lower()
    if out_ext not in _TABLES + (".urdf",):
        raise ValueError(f"OUT must end in .yaml, .yml, .json or .urdf; got {args.output!r}.")
    robot = _load(args)
    note = ""
    if out_ext == ".urdf":
        from kinchain.io.urdf import to_urdf
        to_urdf(robot, args.output)
        kind = "URDF" + (f" (lengths converted from {robot.unit} to m)" if robot.unit != "m" else "")
    else:
        convention = args.convention or robot.convention or "standard"
        if robot.links is None or convention != robot.convention:
            from kinchain.io.urdf import chain_to_dh
            robot = chain_to_dh(robot, convention)
            extra = [k for k in ("base", "tool") if not np.allclose(getattr(robot.chain, k), np.eye(4),
                                                                    rtol=0, atol=1e-12)]
            note = f"; DH parameters found, plus a {' and a '.join(extra)} transform" if extra else \
                "; DH parameters found"
        from kinchain.io import save_robot
        save_robot(robot, args.output, angles=args.angles)
        kind = f"{robot.convention} DH table"
    print(f"wrote {args.output}: {robot.name or 'robot'}, {robot.n} joints, {kind}{note}")
    return 0
