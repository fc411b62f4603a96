"""Speed and scale of `kinchain.workspace` (issue 13): FK mode, Dask scaling, Zacharias-size maps.

Run: ``.venv/bin/python bench/workspace.py [fk] [dask] [puma] [panda] [paper]`` (no argument: all but
puma, which takes minutes). Prints Markdown tables of medians over repeats, with the load average.

- fk: `reachability` (counts only, and with manipulability) against plain batched `robot.fk` on
  the same number of configurations: the default (threads of this process), one chunk after the
  other (workers=1) and the process pool (workers=2). Goals (issue 21): the default call (with
  manipulability) >= 0.3x, counts only >= 0.7x the FK throughput.
- dask: the same map on a `LocalCluster` of 1 and of 2 worker processes (cluster start and the
  workers' first, compiling run excluded).
- puma: the Zacharias-size capability map of the Puma 560 (5 cm voxels, 200 directions x 12 rolls),
  closed-form `ik_all`, on both cores; the map is written to ``--out`` (default /tmp).
- panda: a smaller Panda map with the default method (the 7R closed form, q7 swept over `free_samples`
  = 32 values per pose), its poses per second per core, and the time the full 5 cm / 200 x 12 map
  would take here, extrapolated from the measured rate and voxel count (the numerical-IK rate is in
  the rates section).
- paper: the 2.5 cm Kinova-size map on 20 cores from the measured per-core rates.
- scene: a Panda capability map counting only collision-free solutions (a table and a shelf) against the
  same map without the scene (not in the default set: it needs the collision extra).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import print_table

from kinchain import models, workspace

RATES: dict = {}   # measured IK problems / s / core, for the paper section


def _load() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_fk(repeat: int) -> None:
    puma = models.puma560()
    n, block = 2**24, 2**22
    q = puma.random_q(block, rng=0)
    puma.fk(q[:1000])

    def plain():                       # the same number of configurations, in batches of 2**22
        for _ in range(n // block):
            puma.fk(q)

    t_fk = _median(plain, repeat)
    run: dict[str, Any] = {"voxel": 0.05, "chunk": block, "progress": False}
    workspace.reachability(puma, 2**16, voxel=0.05, manipulability=False, workers=1, progress=False)  # warm-up
    workspace.reachability(puma, 2**16, voxel=0.05, workers=1, progress=False)
    t_in = _median(lambda: workspace.reachability(puma, n, manipulability=False, **run), repeat)
    t_one = _median(lambda: workspace.reachability(puma, n, manipulability=False, workers=1, **run), repeat)
    t_pool = _median(lambda: workspace.reachability(puma, n, manipulability=False, workers=2, **run), repeat)
    nd = n // 4
    t_dir = _median(lambda: workspace.reachability(puma, nd, manipulability=False, directions=200, **run), repeat)
    m = n // 4
    t_man = _median(lambda: workspace.reachability(puma, m, voxel=0.05, progress=False), repeat)
    t_man_pool = _median(lambda: workspace.reachability(puma, m, voxel=0.05, workers=2, progress=False), repeat)
    per = t_fk / n
    rows = [["plain batched robot.fk (4 calls of 2**22)", n, t_fk, n / t_fk / 1e6, 1.0],
            ["reachability, counts (default: threads of this process)", n, t_in, n / t_in / 1e6, per * n / t_in],
            ["reachability, counts, workers=1 (chunks in turn, FK threads)", n, t_one, n / t_one / 1e6,
             per * n / t_one],
            ["reachability, counts, pool of 2 processes (start-up included)", n, t_pool, n / t_pool / 1e6,
             per * n / t_pool],
            ["reachability, counts + 200 direction bins (default)", nd, t_dir, nd / t_dir / 1e6, per * nd / t_dir],
            ["reachability + manipulability_max (the default call)", m, t_man, m / t_man / 1e6, per * m / t_man],
            ["reachability + manipulability_max, pool of 2", m, t_man_pool, m / t_man_pool / 1e6,
             per * m / t_man_pool]]
    print_table(f"FK mode vs plain robot.fk, Puma 560, 5 cm voxels (median of {repeat}; load {_load()})",
                ["what", "configurations", "time s", "M configs/s", "x robot.fk throughput"], rows)
    # the same ratios in CPU time of this process (all its threads), interleaved: on a machine shared with
    # other jobs the wall-clock ratios above move with the load, the CPU work per configuration does not
    cases = {"plain batched robot.fk": (plain, n),
             "reachability, counts (default)": (lambda: workspace.reachability(
                 puma, n, manipulability=False, **run), n),
             "reachability + manipulability_max (default call)": (lambda: workspace.reachability(
                 puma, m, voxel=0.05, progress=False), m)}
    cpu: dict = {k: [] for k in cases}
    for _ in range(repeat):
        for k, (fn, _size) in cases.items():
            t0 = time.process_time()
            fn()
            cpu[k].append(time.process_time() - t0)
    base = statistics.median(cpu["plain batched robot.fk"]) / n
    crows = [[k, size, statistics.median(cpu[k]), size / statistics.median(cpu[k]) / 1e6,
              base * size / statistics.median(cpu[k])] for k, (_fn, size) in cases.items()]
    print_table(f"The same in CPU seconds of this process, interleaved (median of {repeat}; load {_load()})",
                ["what", "configurations", "CPU s", "M configs / CPU s", "x robot.fk"], crows)


def _dask_map(client, puma):
    return workspace.capability(puma, voxel=0.1, directions=40, rolls=6, envelope=2 * 10**5, chunk=24_000,
                                client=client, progress=False)


def bench_dask(repeat: int) -> None:
    from distributed import Client, LocalCluster

    puma = models.puma560()
    local = _dask_map(None, puma)
    rows, times = [], {}
    for nw in (1, 2):
        with LocalCluster(n_workers=nw, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            _dask_map(client, puma)          # workers import kinchain and load the Numba kernels
            t = _median(lambda: _dask_map(client, puma), repeat)
            same = np.array_equal(_dask_map(client, puma).solved, local.solved)
            times[nw] = t
            rows.append([f"LocalCluster, {nw} worker process(es)", local.ik_tried, t, local.ik_tried / t / 1e3,
                         times[1] / t, same])
    print_table(f"Dask scaling: Puma capability map 10 cm, 40 x 6 poses per voxel (median of {repeat}; "
                f"load {_load()})", ["engine", "IK problems", "time s", "k problems/s", "speed-up vs 1",
                                     "map identical to local"], rows)


def bench_puma(out: str) -> None:
    puma = models.puma560()
    t0 = time.perf_counter()
    c = workspace.capability(puma, voxel=0.05, directions=200, rolls=12, envelope=4 * 10**6, path=out,
                             progress=sys.stderr.isatty())
    t = time.perf_counter() - t0
    RATES["puma"] = c.ik_tried / t / (os.cpu_count() or 1)
    full = int(np.prod(c.shape)) * 2400
    print_table(f"Zacharias-size capability map, Puma 560 (5 cm, 200 x 12, ik_all, both cores; load {_load()})",
                ["voxels in grid", "voxels tried (envelope)", "IK problems tried", "solved", "of the full grid",
                 "time s", "k problems/s", "per core k/s"],
                [[int(np.prod(c.shape)), int(c.tried.sum()), c.ik_tried, c.ik_solved, c.ik_tried / full, t,
                  c.ik_tried / t / 1e3, RATES["puma"] / 1e3]])
    print(f"\nmap written to {out}; reachable volume {c.volume():.3f} m^3")


def bench_panda(voxel: float, directions: int, rolls: int) -> None:
    panda = models.panda()
    t0 = time.perf_counter()
    c = workspace.capability(panda, voxel=voxel, directions=directions, rolls=rolls, envelope=10**6, progress=False)
    t = time.perf_counter() - t0
    cores = os.cpu_count() or 1
    RATES["panda"] = c.ik_tried / t / cores
    env = workspace.reachability(panda, 4 * 10**6, voxel=0.05, manipulability=False, progress=False)
    tried_5cm = int(workspace._dilate(env.reachable).sum())
    full = tried_5cm * 2400
    print_table(f"Panda capability map (default: 7R closed form, q7 swept over {c.params.get('free_samples')} values; "
                f"{voxel:g} m, {directions} x {rolls}; "
                f"both cores; load {_load()})",
                ["voxels tried", "IK problems", "solved", "time s", "problems/s", "per core problems/s"],
                [[int(c.tried.sum()), c.ik_tried, c.ik_solved, t, c.ik_tried / t, RATES["panda"]]])
    print_table("Panda, full Zacharias size (5 cm, 200 x 12), extrapolated from the rate above",
                ["voxels tried at 5 cm (envelope)", "IK problems", "hours on this machine (2 cores)",
                 "hours on 20 cores"],
                [[tried_5cm, full, full / (RATES["panda"] * cores) / 3600, full / (RATES["panda"] * 20) / 3600]])


def _cpu_rate(robot, method: str, voxels: int, options: tuple = (), directions: int = 200,
              rolls: int = 12, free: tuple | None = None) -> tuple[float, int]:
    """IK problems per CPU second on one core (process time, one Numba thread): insensitive to the load."""
    from kinchain.workspace import _chunks

    env = workspace.reachability(robot, 10**6, voxel=0.05, manipulability=False, workers=1, progress=False)
    tried = np.flatnonzero(workspace._dilate(env.reachable))
    pick = tried[np.linspace(0, len(tried) - 1, voxels).astype(int)]      # spread over the envelope
    grid = _chunks.Grid(env.origin, 0.05, env.shape)
    task = _chunks.CapabilityTask(grid, pick, voxels, 0, _chunks.fibonacci_sphere(directions), rolls, method,
                                  options, free)
    _chunks.capability_chunk(0, task, robot, True)                        # warm-up (JIT)
    t0 = time.process_time()
    res = _chunks.capability_chunk(0, task, robot, True)
    return task.size(0) / (time.process_time() - t0), int(res["solved"].sum())


def bench_rates() -> None:
    rows = []
    panda = models.panda()
    sweep = tuple(np.linspace(*panda.qlim[6], 32).tolist())       # capability()'s default for the Panda
    cases = (("puma", models.puma560(), "ik_all", 60, (), None), ("panda", panda, "ik", 3, (), None),
             ("panda_restarts20", panda, "ik", 3, (("restarts", 20),), None),
             ("panda_q7_sweep32 (poses)", panda, "ik_all", 12, (), sweep))
    for name, robot, method, vox, options, free in cases:
        rate, solved = _cpu_rate(robot, method, vox, options, free=free)
        RATES[f"{name}_cpu"] = rate
        rows.append([name, method, dict(options) or "defaults", vox * 2400, solved, rate, 1e6 / rate])
    print_table(f"IK problems per CPU second on one core (process time; voxels spread over the 5 cm envelope, "
                f"200 x 12 poses each; load {_load()})",
                ["robot", "method", "ik options", "IK problems", "solved", "problems / CPU s", "us / problem"], rows)


def bench_scene(repeat: int) -> None:
    """Capability maps that count only collision-free solutions: the MotionBenchMaker Panda (7R sweep) with
    and without its table scene (sphere tier of kinchain.collision)."""
    import warnings

    from kinchain import collision, load_robot

    data = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "data", "mbm",
                        "panda")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        panda = load_robot(os.path.join(data, "panda.urdf"), tip="panda_grasptarget", package_dirs=[data])
    scene = collision.Scene(panda, srdf=os.path.join(data, "panda.srdf"))
    scene.add_box("table", [0.5, 0.0, -0.02], (0.8, 1.2, 0.04))
    scene.add_box("shelf", [0.0, 0.6, 0.5], (1.0, 0.1, 1.0))
    kw: dict[str, Any] = {"voxel": 0.2, "directions": 20, "rolls": 4, "envelope": 200_000, "progress": False,
                          "free_samples": 8}
    scene.in_collision(panda.random_q(10, rng=0))                      # fit, tables, kernels: excluded
    workspace.capability(panda, **{**kw, "voxel": 0.5})
    rows = []
    for name, extra in (("no scene", {}), ("table + shelf scene", {"scene": scene})):
        maps: list = []
        t = _median(lambda: maps.append(workspace.capability(panda, **kw, **extra)), repeat)
        c = maps[-1]
        rows.append([name, c.ik_tried, c.ik_solved, t, c.ik_tried / t])
    print_table(f"Panda capability map with a scene ({kw['voxel']} m, {kw['directions']} x {kw['rolls']}, q7 swept "
                f"over {kw['free_samples']} values; default threads; median of {repeat}; load {_load()})",
                ["map", "poses tried", "poses solved", "time s", "poses/s"], rows)


def bench_paper() -> None:
    # Kinova Gen3: 7 joints, reach 0.902 m; its 2.5 cm map: the voxels of a 0.902 m ball, 200 x 12 each
    vox = 4 / 3 * np.pi * 0.902**3 / 0.025**3
    problems = vox * 2400
    rows = []
    for name, rate in RATES.items():
        rows.append([name, rate, problems, problems / (rate * 20) / 3600])
    print_table("On paper: 2.5 cm Kinova-size map (0.902 m ball, 200 x 12 poses) on 20 cores "
                "(MoveIt-based fork: 14 h on 20 cores)",
                ["per-core rate measured on", "problems/s/core", "IK problems", "hours on 20 cores"], rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sections", nargs="*", default=["fk", "dask", "rates", "panda", "paper"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="/tmp/kinchain_puma560_capability.npz")
    ap.add_argument("--panda", default="0.2,50,4", help="voxel,directions,rolls of the Panda map")
    ap.add_argument("--rates", default=None, help="JSON file to read/write measured per-core rates")
    a = ap.parse_args()
    if a.rates and os.path.exists(a.rates):
        with open(a.rates) as f:
            RATES.update(json.load(f))
    for s in a.sections:
        if s == "fk":
            bench_fk(a.repeat)
        elif s == "dask":
            bench_dask(a.repeat)
        elif s == "puma":
            bench_puma(a.out)
        elif s == "panda":
            v, d, r = a.panda.split(",")
            bench_panda(float(v), int(d), int(r))
        elif s == "rates":
            bench_rates()
        elif s == "paper":
            bench_paper()
        elif s == "scene":
            bench_scene(a.repeat)
        else:
            raise SystemExit(f"unknown section {s!r}")
        sys.stdout.flush()
    if a.rates:
        with open(a.rates, "w") as f:
            json.dump(RATES, f)


if __name__ == "__main__":
    main()
