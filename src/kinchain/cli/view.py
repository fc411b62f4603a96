"""``kinchain view``: the arm as one self-contained HTML page (sliders, live T6, playback).

``kinchain view ROBOT [Q...] [--deg] [--traj FILE.csv] [-o page.html] [--open]``;
the CSV is what ``kinchain traj`` writes (a ``# angles: deg|rad`` line, then columns
t, q1..qn, qd.., qdd..); a CSV without that line is read in degrees with ``--deg``, like Q.
"""

from __future__ import annotations

import os
import pathlib
import tempfile
import types

import numpy as np

from ._common import add_robot_argument, add_scene_options, csv_angle_unit, parse_joint_values, robot_from_args, \
    scene_from_args, wants_scene

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("view", help="the arm in the browser: one offline HTML page",
                              description="Write one self-contained HTML page showing ROBOT with a slider "
                              "per joint, the live T6, the DH table and, with --traj, trajectory playback. "
                              "It opens from file:// with no server and no network.")
    add_robot_argument(p)
    p.add_argument("q", nargs="*", metavar="Q", help="start joint values (rad, or deg with --deg) or one "
                   "configuration name (default: the trajectory's first row, else home)")
    p.add_argument("--deg", action="store_true", help="revolute joint values Q are in degrees (and those of a "
                   "--traj CSV that does not say its unit in a '# angles:' line)")
    p.add_argument("--traj", metavar="FILE.csv", default=None,
                   help="joint trajectory to play, as `kinchain traj ... -o FILE.csv` writes it")
    p.add_argument("-o", "--output", default=None, help="page to write (default: ROBOT.html here; "
                   "a temporary file with --open)")
    p.add_argument("--open", action="store_true", help="open the page in the default web browser")
    add_scene_options(p)      # a collision scene: obstacles drawn, the sphere model checked in the page
    p.set_defaults(func=_run)


def read_traj_csv(path: str, robot, degrees: bool):
    """Times t (N,) and joint rows q (N, n) (rad) from a `kinchain traj` CSV (header t, q1..qn, ...).

    The file's ``# angles: deg|rad`` line (`_common.joint_csv`) gives the unit of its revolute
    columns; a file without one is read in degrees exactly when `degrees` (``--deg``). Values far
    outside the joint limits are refused (ValueError naming the line): such a file is in the other
    unit, or for another robot.
    """
    if not os.path.exists(path):
        raise ValueError(f"--traj file {path!r} does not exist.")
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    skip = next((i for i, line in enumerate(lines) if not line.startswith("#")), len(lines))
    recorded = csv_angle_unit(lines)
    header = lines[skip].strip().split(",") if skip < len(lines) else []
    n = robot.n
    want = ["t"] + [f"q{i + 1}" for i in range(n)]
    if header[:n + 1] != want or (len(header) > n + 1 and header[n + 1] != "qd1"):
        raise ValueError(f"--traj {path!r} must be a `kinchain traj` CSV for {n} joints "
                         f"(header {','.join(want)},qd1..); got {','.join(header[:n + 2])!r}.")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=skip + 1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"--traj {path!r}: not a table of numbers ({exc}).") from None
    if data.shape[0] == 0 or data.shape[1] != len(header):
        raise ValueError(f"--traj {path!r} must hold at least one row of {len(header)} numbers.")
    q = data[:, 1:n + 1]
    revolute = np.asarray(robot.revolute, dtype=bool)
    if (recorded or ("deg" if degrees else "rad")) == "deg":
        q = np.where(revolute, np.deg2rad(q), q)
    _check_far_outside(path, robot, q, skip + 2, recorded)
    return types.SimpleNamespace(t=data[:, 0], q=q)   # what view.html reads of a Trajectory


def _check_far_outside(path, robot, q, first_line: int, recorded) -> None:
    """ValueError for the first value beyond a joint limit by more than 10 % of the range (a wrong unit)."""
    lo, hi = robot.qlim[:, 0], robot.qlim[:, 1]
    revolute = np.asarray(robot.revolute, dtype=bool)
    span = np.where(np.isfinite(hi - lo), hi - lo, 2 * np.pi)
    # unlimited revolute joints: several turns (4 pi) count as far
    lo_far = np.where(np.isfinite(lo), lo - 0.1 * span, np.where(revolute, -4 * np.pi, -np.inf))
    hi_far = np.where(np.isfinite(hi), hi + 0.1 * span, np.where(revolute, 4 * np.pi, np.inf))
    bad = (q < lo_far) | (q > hi_far)
    if not bad.any():
        return
    row, j = map(int, np.argwhere(bad)[0])
    conv = np.rad2deg if revolute[j] else float
    unit = "deg" if revolute[j] else robot.unit
    limits = f"[{conv(lo[j]):.4g}, {conv(hi[j]):.4g}] {unit}" if np.isfinite(lo[j]) or np.isfinite(hi[j]) \
        else "(unlimited)"
    said = f"the file says angles in {recorded}" if recorded else \
        "the file does not say its angle unit: pass --deg if it is in degrees, leave it out if in rad"
    raise ValueError(f"--traj {path!r} line {first_line + row}: {robot.joint_names[j]} = "
                     f"{float(conv(q[row, j])):.4g} {unit} is far outside its limits {limits} ({said}; "
                     f"{int(bad.any(axis=1).sum())} of {q.shape[0]} rows are).")


def _run(args) -> int:
    from kinchain import view
    robot = robot_from_args(args, meshes=("visuals", "collisions") if wants_scene(args) else ("visuals",))
    q = parse_joint_values(robot, args.q, degrees=args.deg) if args.q else None
    trajectory = read_traj_csv(args.traj, robot, args.deg) if args.traj else None
    if args.output is not None:
        out = pathlib.Path(args.output)
    elif args.open:
        out = pathlib.Path(tempfile.mkdtemp(prefix="kinchain-view-")) / "view.html"
    else:
        out = pathlib.Path(f"{robot.name or 'robot'}.html")
    scene = scene_from_args(robot, args) if wants_scene(args) else None
    view.save(robot, out, q, trajectory=trajectory, scene=scene)
    print(f"wrote {out}")
    if args.open:
        _open(out)
    return 0


def _open(page: pathlib.Path) -> None:
    """Open `page` in a web browser, or say on stderr that none could be opened (the page is written)."""
    import sys
    import webbrowser
    uri = page.resolve().as_uri()
    try:
        opened = webbrowser.open(uri)
    except webbrowser.Error:
        opened = False
    if not opened:
        print(f"kinchain view: no web browser could be opened; open {uri} yourself", file=sys.stderr)
