"""``kinchain euler`` and ``kinchain quat``: a rotation matrix from Euler angles
or a quaternion, printed like the lecture's MATLAB session.

The maths is `kinchain.so3`; this module only parses and formats. Conventions:
docs/conventions.md#euler-angles and #quaternions.
"""

from __future__ import annotations

import numpy as np

from .. import so3
from ._common import format_matrix, print_json

__all__ = ["register"]


def register(subparsers) -> None:
    e = subparsers.add_parser(
        "euler", help="rotation matrix from three Euler angles",
        description="Print R for Euler angles A B C in sequence SEQ: upper case (or the lecture's "
        "primed form, e.g. \"ZX'Z''\") = moving axes, R = R_1(A) R_2(B) R_3(C); lower case = "
        "fixed axes, e.g. 'xyz' = Rz(C) Ry(B) Rx(A). Also prints the quaternion (w, x, y, z).")
    e.add_argument("seq", metavar="SEQ", help="axis sequence, e.g. ZYX, \"ZX'Z''\", xyz")
    e.add_argument("angles", nargs=3, type=float, metavar="ANGLE", help="three angles (rad, or deg with --deg)")
    e.add_argument("--deg", action="store_true", help="angles are in degrees (also in the --json output)")
    e.add_argument("--json", action="store_true", help="machine-readable output")
    e.set_defaults(func=_euler)

    q = subparsers.add_parser(
        "quat", help="rotation matrix from a quaternion",
        description="Print R for the quaternion W X Y Z (normalised first), or X Y Z W with "
        "--scalar-last, and its RPY angles (roll about x, pitch about y, yaw about z, fixed axes).")
    q.add_argument("quat", nargs=4, type=float, metavar="Q", help="four components, scalar first")
    q.add_argument("--scalar-last", action="store_true", help="components are (x, y, z, w)")
    q.add_argument("--deg", action="store_true", help="print the RPY angles in degrees (also with --json)")
    q.add_argument("--json", action="store_true", help="machine-readable output")
    q.set_defaults(func=_quat)


def _vector(v, decimals: int = 4) -> str:
    return "[" + " ".join(f"{0.0 if abs(x) < 0.5 * 10 ** -decimals else x:.{decimals}f}" for x in v) + "]"


def _euler(args) -> int:
    R = so3.from_euler(args.seq, args.angles, degrees=args.deg)
    quat = so3.to_quat(R)
    if args.json:
        print_json({"seq": args.seq, "angles": np.asarray(args.angles), "degrees": args.deg, "R": R, "quat": quat})
        return 0
    unit = "deg" if args.deg else "rad"
    print(f"{args.seq}: angles = {' '.join(f'{a:g}' for a in args.angles)} ({unit})")
    print(f"R =\n{format_matrix(R)}")
    print(f"quaternion (w, x, y, z): {_vector(quat)}")
    return 0


def _quat(args) -> int:
    R = so3.from_quat(args.quat, scalar_first=not args.scalar_last)
    rpy, singular = so3.to_rpy(R, degrees=args.deg, return_singular=True)
    if args.json:
        print_json({"quat": so3.to_quat(R), "R": R, "rpy": rpy, "degrees": args.deg, "singular": singular})
        return 0
    order = "(x, y, z, w)" if args.scalar_last else "(w, x, y, z)"
    print(f"quaternion {order} = {' '.join(f'{a:g}' for a in args.quat)}")
    print(f"R =\n{format_matrix(R)}")
    note = " (gimbal lock: yaw set to 0)" if singular else ""
    print(f"rpy ({'deg' if args.deg else 'rad'}): {_vector(rpy)}{note}")
    return 0
