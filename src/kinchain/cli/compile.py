"""``kinchain compile``: compile every Numba kernel now and store it in Numba's disk cache.

With the ``fast`` extra, the first batch FK, Jacobian, IK or timing call of a fresh
installation compiles its kernels (a few seconds, announced on stderr); this
command does all of them ahead of time, e.g. right after ``pip install``, so
no later process waits. Without Numba it says so and exits 1.
"""

from __future__ import annotations

import sys
import time

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("compile", help="compile the Numba kernels once (cached for later runs)",
                              description="Compile every Numba kernel now and store it in Numba's disk cache, "
                              "so that no later process waits for the compile (run it once after installing "
                              "the `fast` extra).")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=_compile)


def _steps():
    """(name, callable) pairs that together hit every kernel signature the library uses."""
    from kinchain import models

    from kinchain.robot import fk as _fk
    from kinchain.robot import jacobian as _jac

    arm = models.puma560()
    q = arm.random_q(64, rng=0)
    T = _fk.fk(arm.chain, q, backend="numpy")  # targets without touching the kernels yet
    return [
        ("FK (fk, fk_all)", lambda: _fk_all(arm, q)),
        ("Jacobian, manipulability", lambda: (arm.jacobian(q[0]), arm.jacobian(q), arm.jacobian(q[0], frame="tool"),
                                             _jac.fk_manipulability(arm.chain, q, backend="numba"))),
        ("IK (ik, ik_path)", lambda: (arm.ik(T[0], backend="numba"), arm.ik(T, backend="numba"),
                                      arm.ik_path(T[:3], q[0]))),
        ("closed-form IK (ik_all)", lambda: arm.ik_all(T[:2])),
        ("closed-form IK, 7 joints (ik_all, ik)", lambda: _seven()),
        ("collision (sphere checks)", lambda: _collision()),
        ("planning (plan.motion)", lambda: _planning()),
        ("timing (time_optimal, jerk_limited)", lambda: _timing()),
    ]


def _small_scene(box_x=1.5):
    """A two-sphere planar arm beside a box (the kernels' signatures do not depend on the robot)."""
    import numpy as np

    from kinchain import SerialRobot, collision, models
    from kinchain.robot.collision_geometry import Collision

    cols = [Collision(link=f"l{i}", frame=i, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="sphere",
                      size=(0.1,), mesh=None, mesh_found=False, parent="l0" if i else None) for i in range(3)]
    arm = SerialRobot.from_chain(models.planar(2).chain, qlim=[[-3, 3], [-3, 3]], collisions=cols)
    scene = collision.Scene(arm, tables=False)
    scene.add_box("box", [box_x, 0.0, 0.0], (0.2, 0.2, 0.2))
    return arm, scene


def _collision():
    """Every sphere kernel entry on the small scene."""
    from kinchain import collision

    arm, scene = _small_scene()
    q = arm.random_q(8, rng=0)
    scene.in_collision(q), scene.check_motion(q[:4], q[4:]), scene._sphere_hits(q)
    collision.allowed_collisions(arm, samples=64)


def _planning():
    """The planner's kernels (search, path checks, shortcutting) on the small scene: a plan around a box where
    the straight line's stretched arm would put its tip."""
    from kinchain import plan

    _, scene = _small_scene(2.0)
    res = plan.motion(scene, [-1.0, 0.5], [1.0, -0.5], seed=0, time_limit=120.0)   # compiling counts
    if not res.success:          # the kernels are compiled either way; a failure here is a bug worth saying
        raise RuntimeError(f"kinchain compile: the planning step did not find its plan ({res.message})")


def _timing():
    from kinchain import models, traj

    arm = models.panda()
    P = arm.random_q(3, rng=0)
    traj.time_optimal(P, robot=arm, blend=0.05, jmax=arm.jlim)     # reachability + verification kernels
    traj.jerk_limited(P[0], P[1], vmax=arm.vlim, amax=arm.alim, jmax=arm.jlim)
    traj.jerk_limited_batch(P[:2], P[1:], vmax=arm.vlim, amax=arm.alim, jmax=arm.jlim)


def _seven():
    from kinchain import models

    arm = models.panda()
    T = arm.fk(arm.random_q(2, rng=0))
    arm.ik_all(T, free=0.0)
    arm.ik(T)


def _fk_all(arm, q):
    from kinchain.robot import fk as _fk

    _fk.fk(arm.chain, q, backend="numba")
    _fk.fk_all(arm.chain, q, backend="numba")
    _fk.fk(arm.chain, q[0], backend="numba")


def _compile(args) -> int:
    try:
        import numba  # noqa: F401
    except ImportError:
        print("kinchain compile: Numba is not installed, nothing to compile (pip install 'kinchain[fast]').",
              file=sys.stderr)
        return 1
    from kinchain.robot import _jit

    _jit._ANNOUNCED.update({"FK", "IK", "collision", "timing"})  # this command's own lines say it
    t_all = time.perf_counter()
    for name, step in _steps():
        t0 = time.perf_counter()
        if not args.quiet:
            print(f"compiling {name} ...", end=" ", flush=True)
        step()
        if not args.quiet:
            print(f"{time.perf_counter() - t0:.1f} s", flush=True)
    if not args.quiet:
        print(f"done in {time.perf_counter() - t_all:.1f} s; later processes load the kernels from the cache.")
    return 0
