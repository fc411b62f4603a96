"""``kinchain workspace``: a reachability map (FK sampling) or a capability map (IK), locally or on Dask.

The maths is `kinchain.workspace.reachability` / `capability`; this module only
parses, runs and prints a one-line summary (or JSON).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from ._common import add_robot_argument, print_json, robot_from_args

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("workspace", help="reachability / capability map of a robot (local or Dask)",
                              description="Count where ROBOT's tool can reach: --samples joint "
                              "configurations, uniform within the limits, binned in voxels of edge --voxel "
                              "(model unit); with --capability, Zacharias' capability map: at every voxel "
                              "centre --directions tool z axes x --rolls rotations solved by IK. Runs on "
                              "this machine (--workers) or on a Dask scheduler (--scheduler ADDR). The map "
                              "depends only on the parameters and --seed.")
    add_robot_argument(p)
    p.add_argument("--samples", type=int, default=10**6, help="FK samples (capability: of the envelope); "
                   "default 1e6")
    p.add_argument("--voxel", type=float, default=0.05, help="voxel edge in the model's unit (default 0.05)")
    p.add_argument("--capability", action="store_true", help="capability map (IK) instead of FK sampling")
    p.add_argument("--directions", type=int, default=None,
                   help="direction bins (FK mode, default 0) / tool z axes per voxel (capability, default 200)")
    p.add_argument("--rolls", type=int, default=12, help="rotations about each direction (capability)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--chunk", type=int, default=None, help="samples (or IK problems) per task")
    p.add_argument("--no-manipulability", action="store_true", help="FK mode: skip the per-voxel "
                   "manipulability maximum (its SVD per sample costs 30 to 50 times the FK)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", default=None,
                       help="Dask scheduler address, e.g. tcp://10.0.0.1:8786 (extra `dask`)")
    where.add_argument("--workers", type=int, default=None, help="local processes (default every core)")
    p.add_argument("-o", "--output", metavar="MAP.npz", default=None,
                   help="write the map (also partial results during the run)")
    p.add_argument("--resume", action="store_true", help="continue the partial -o file of an interrupted run")
    p.add_argument("--plot", metavar="MAP.png", default=None, help="picture: a slice and the 3D view")
    p.add_argument("--json", action="store_true", help="machine-readable summary")
    p.set_defaults(func=_workspace)


def _summary(robot, wmap, seconds: float, capability: bool) -> dict:
    out = {"robot": robot.name, "kind": "capability" if capability else "reachability", "voxel": wmap.voxel,
           "unit": robot.unit, "shape": list(wmap.shape), "reachable_voxels": int(wmap.reachable.sum()),
           "volume": wmap.volume(), "seconds": seconds, "seed": wmap.seed}
    if capability:
        out.update(ik_tried=wmap.ik_tried, ik_solved=wmap.ik_solved, method=wmap.method,
                   voxels_tried=int(wmap.tried.sum()), directions=len(wmap.directions), rolls=wmap.rolls,
                   throughput=wmap.ik_tried / seconds if seconds > 0 else None)
    else:
        out.update(samples=wmap.samples, throughput=wmap.samples / seconds if seconds > 0 else None)
    return out


def _line(s: dict) -> str:
    head = (f"{s['robot'] or 'robot'}: reachable volume {s['volume']:.4g} {s['unit']}^3 "
            f"({s['reachable_voxels']} of {s['shape'][0] * s['shape'][1] * s['shape'][2]} voxels of "
            f"{s['voxel']:g} {s['unit']})")
    rate = s["throughput"] or 0.0
    if s["kind"] == "capability":
        return (head + f"; IK ({s['method']}) solved {s['ik_solved']:,} of {s['ik_tried']:,} problems "
                f"in {s['voxels_tried']} voxels; {s['seconds']:.1f} s, {rate:,.0f} problems/s")
    return head + f"; {s['samples']:,} samples in {s['seconds']:.1f} s, {rate:,.0f} samples/s"


def _picture(wmap, path: str) -> None:
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import plot

    fig = plt.figure(figsize=(11.0, 4.8))
    plot.workspace(wmap, ax=fig.add_subplot(1, 2, 1))
    plot.workspace(wmap, ax=fig.add_subplot(1, 2, 2, projection="3d"), kind="3d")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _workspace(args) -> int:
    from .. import workspace

    robot = robot_from_args(args)
    common = {"seed": args.seed, "chunk": args.chunk, "client": args.scheduler, "workers": args.workers,
                  "path": args.output, "resume": args.resume, "progress": sys.stderr.isatty()}
    if args.resume and args.output is None:
        raise ValueError("--resume needs -o MAP.npz (the partial file to continue).")
    t0 = time.perf_counter()
    wmap: Any
    if args.capability:
        wmap = workspace.capability(robot, args.voxel, directions=200 if args.directions is None else args.directions,
                                    rolls=args.rolls, envelope=args.samples, **common)
    else:
        wmap = workspace.reachability(robot, args.samples, args.voxel, directions=args.directions or 0,
                                      manipulability=not args.no_manipulability, **common)
    summary = _summary(robot, wmap, time.perf_counter() - t0, args.capability)
    if args.plot:
        _picture(wmap, args.plot)
        summary["plot"] = args.plot
    if args.output:
        summary["output"] = args.output
    if args.json:
        print_json(summary)
    else:
        print(_line(summary))
        for path in (args.output, args.plot):
            if path:
                print(f"wrote {path}")
    return 0
