"""`Scene`: a robot, its sphere model, named obstacles and the allowed pairs; every check is a function of q.

See docs/collision.md for the two tiers and what "conservative" guarantees.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from .. import se3
from .._checks import as_batch, writable
from ..robot.collision_geometry import Collision
from . import _fit
from ._model import _Obstacle, _pose, _positive, _row, _spherized_urdf, kernel_model
from .srdf import AllowedCollisions, read_srdf

__all__ = ["Scene", "DEFAULT_RESOLUTION"]

DEFAULT_RESOLUTION = 0.03   # joint-space distance (Euclidean norm, rad / model unit) between checked states
_MIN_ROWS = 2048             # a batch splits over threads from 2 x this many rows


class Scene:
    """A robot's collision model, a world of named obstacles and the pairs it checks.

    Parameters
    ----------
    robot : SerialRobot
        With collision geometry (``robot.collisions``, e.g. from a URDF's ``<collision>`` elements).
    srdf : path or AllowedCollisions, optional
        MoveIt SRDF whose ``<disable_collisions>`` (and sphere approximations) the scene uses.
    allowed : AllowedCollisions or mapping, optional
        More disabled pairs (``{(a, b): reason}``; a pair may name a link and an obstacle).
    spheres : None, path, "srdf" or mapping, optional
        The sphere model: None fits spheres that provably cover the collision geometry (cached on
        disk); a path to a spherized URDF (every ``<collision>`` a ``<sphere>``, VAMP's format); "srdf"
        the SRDF's ``<link_sphere_approximation>``; or ``{link: (k, 4)}`` centres (link frame) and radii.
        Only the fitted model is guaranteed conservative; ``scene.spheres`` reports coverage.
    padding : float
        Inflates the robot by this distance (model unit) in both tiers.
    tables : bool
        Link pairs one or two joints apart (the sphere model's weak spot: e.g. the Panda's
        ``panda_link5`` and ``panda_link7``, 2 cm apart in every configuration) are checked against a
        table of exact distances over those joints with a Lipschitz bound (still conservative; needs coal
        to build, cached on disk). False: spheres for every pair.

    Examples
    --------
    >>> import kinchain
    >>> from kinchain.robot.collision_geometry import Collision
    >>> arm = kinchain.SerialRobot.from_chain(kinchain.models.planar(2).chain, qlim=[[-3, 3], [-3, 3]],
    ...     collisions=[Collision(link=f"l{i}", frame=i + 1, T_frame_collision=kinchain.se3.transl([-0.5, 0, 0]),
    ...                           origin=np.eye(4), geometry="box", size=(1.0, 0.1, 0.1), mesh=None,
    ...                           mesh_found=False, parent="l0" if i else None) for i in range(2)])
    >>> scene = Scene(arm)
    >>> scene.add_sphere("ball", [1.5, 0.5, 0.0], 0.2)
    >>> scene.in_collision([[0.0, 0.0], [0.0, 1.0]]).tolist()
    [False, True]
    """

    def __init__(self, robot, *, srdf=None, allowed=None, spheres=None, padding: float = 0.0, tables: bool = True):
        from ..robot.serial import SerialRobot

        if not isinstance(robot, SerialRobot):
            raise TypeError(f"`robot` must be a kinchain.SerialRobot; got {type(robot).__name__}.")
        if not robot.collisions:
            raise ValueError("`robot` has no collision geometry (robot.collisions is empty): load it from a URDF "
                             "with <collision> or <visual> elements.")
        try:
            padding = float(padding)
        except (TypeError, ValueError):
            raise TypeError(f"`padding` must be a number; got {type(padding).__name__}.") from None
        if not np.isfinite(padding) or padding < 0:
            raise ValueError(f"`padding` must be finite and >= 0; got {padding!r}.")
        self._robot, self._padding = robot, padding
        ac = AllowedCollisions()
        if srdf is not None:
            ac = srdf if isinstance(srdf, AllowedCollisions) else read_srdf(srdf)
        if allowed is not None:
            if not isinstance(allowed, AllowedCollisions):
                if isinstance(allowed, Mapping):
                    allowed = AllowedCollisions(dict(allowed))
                else:
                    allowed = AllowedCollisions({tuple(p): "User" for p in allowed})
            ac = allowed.merged(ac)
        self._allowed = ac
        self._cols: dict[str, list[Collision]] = {}
        for c in robot.collisions:
            self._cols.setdefault(c.link, []).append(c)
        self._links = tuple(sorted(self._cols, key=lambda k: self._cols[k][0].frame))
        self._frame = {k: v[0].frame for k, v in self._cols.items()}
        self._adjacent: set = {tuple(sorted((c.link, str(c.parent)))) for c in robot.collisions
                               if c.parent in self._cols}
        self._sphere_source = spheres
        self._sph: dict | None = None
        self._report: dict = {}
        self._obstacles: dict[str, _Obstacle] = {}
        self._model: tuple | None = None
        self._exact_model = None
        self._tables = tables
        self._pairs: tuple | None = None

    def __getstate__(self):   # pickling (process pools): coal objects are rebuilt on demand
        state = self.__dict__.copy()
        state["_exact_model"] = None
        return state

    # -- description -------------------------------------------------------------------------------
    @property
    def robot(self):
        """The robot (`kinchain.SerialRobot`)."""
        return self._robot

    @property
    def padding(self) -> float:
        """How far the robot is inflated (model unit)."""
        return self._padding

    @property
    def allowed(self) -> AllowedCollisions:
        """The disabled pairs (`AllowedCollisions`, from `srdf` and `allowed`)."""
        return self._allowed

    @property
    def links(self) -> tuple[str, ...]:
        """Robot links with collision geometry, ordered by the frame they move with."""
        return self._links

    @property
    def names(self) -> tuple[str, ...]:
        """Obstacle names, in the order they were added.

        Examples
        --------
        >>> import kinchain
        >>> from kinchain.robot.collision_geometry import Collision
        >>> arm = kinchain.SerialRobot.from_chain(kinchain.models.planar(1).chain, collisions=[Collision(
        ...     link="l", frame=1, T_frame_collision=np.eye(4), origin=np.eye(4), geometry="sphere", size=(0.1,),
        ...     mesh=None, mesh_found=False)])
        >>> s = Scene(arm)
        >>> s.add_box("table", [0.5, 0, -0.05], (1.0, 1.0, 0.1)); s.add_sphere("ball", [0.5, 0, 0.5], 0.1)
        >>> s.names
        ('table', 'ball')
        """
        return tuple(self._obstacles)

    @property
    def self_pairs(self) -> tuple[tuple[str, str], ...]:
        """The robot link pairs that are checked: not adjacent (joined by one joint, or through links
        without geometry) and not disabled by `allowed`."""
        if self._pairs is None:
            self._pairs = self._checked_pairs()
        return self._pairs

    def _checked_pairs(self) -> tuple[tuple[str, str], ...]:
        out = []
        for i, a in enumerate(self._links):
            for b in self._links[i + 1:]:
                if tuple(sorted((a, b))) in self._adjacent or self._allowed.disabled(a, b):
                    continue
                out.append((a, b))
        return tuple(out)

    @property
    def adjacent_pairs(self) -> tuple[tuple[str, str], ...]:
        """Link pairs joined by one joint (or through links without geometry): never checked."""
        return tuple(sorted(self._adjacent))

    # -- the sphere model ----------------------------------------------------------------------------
    def _T_frame_link(self, link):
        c = self._cols[link][0]
        return c.T_frame_collision @ se3.inv(c.origin)

    def _link_spheres(self) -> dict:
        if self._sph is not None:
            return self._sph
        src = self._sphere_source
        if src is None:
            fitted = _fit.robot_spheres(self._robot)
            self._sph = {k: S for k, (S, _r) in fitted.items()}
            self._report = {k: dict(r, source="fitted") for k, (_S, r) in fitted.items()}
            return self._sph
        if isinstance(src, str) and src == "srdf":
            given, what = dict(self._allowed.spheres), "srdf"
            if not given:
                raise ValueError("`spheres='srdf'` needs an SRDF with <link_sphere_approximation> elements.")
        elif isinstance(src, (str, os.PathLike)):
            given, what = _spherized_urdf(src), os.path.basename(os.fspath(src))
        elif isinstance(src, Mapping):
            given, what = {k: np.asarray(v, dtype=float).reshape(-1, 4) for k, v in src.items()}, "given"
        else:
            raise TypeError(f"`spheres` must be None, a path, 'srdf' or a mapping; got {type(src).__name__}.")
        missing = [k for k in self._links if k not in given]
        if missing:
            raise ValueError(f"`spheres` ({what}) has no spheres for link(s) {', '.join(missing)}.")
        sph = {}
        for k in self._links:
            S = np.array(given[k], dtype=float)
            S[:, :3] = se3.apply(self._T_frame_link(k), S[:, :3])
            sph[k] = S
        self._sph = sph
        self._report = {}
        return sph

    @property
    def spheres(self) -> dict:
        """Per link: the sphere model and how well it covers the link's collision geometry.

        ``{link: {"frame", "spheres" (k, 4) centres in that frame and radii (padding not included),
        "count", "coverage" (fraction of surface samples of the geometry inside the spheres: 1.0 for
        the fitted model by construction), "volume_excess" (union volume / the geometry's convex hull
        volume - 1), "protrusion" (largest distance from the spheres' outer surface to the geometry,
        model unit), "source"}}``.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> Scene(arm).spheres["l"]["spheres"].round(3).tolist()
        [[0.0, 0.0, 0.0, 0.1]]
        """
        sph = self._link_spheres()
        for k in self._links:
            if k not in self._report:
                _p, _e, samples = _fit.link_pieces(self._cols[k])
                self._report[k] = dict(_fit.sphere_report(sph[k], samples), source="given")
        return {k: {"frame": self._frame[k], "spheres": sph[k].copy(), **self._report[k]} for k in self._links}

    # -- obstacles -------------------------------------------------------------------------------------
    def _add(self, ob: _Obstacle) -> None:
        if not isinstance(ob.name, str) or not ob.name:
            raise TypeError(f"`name` must be a non-empty str; got {ob.name!r}.")
        if ob.name in self._cols:
            raise ValueError(f"`name` {ob.name!r} is a robot link; choose another obstacle name.")
        self._obstacles[ob.name] = ob
        self._model = None
        self._exact_model = None

    def add_box(self, name: str, pose, size) -> None:
        """Add a solid box; `size` = full edge lengths (x, y, z); `pose` (4, 4) or a position (3,).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_box("table", [0.5, 0, -0.05], (1.0, 1.0, 0.1)); s.names
        ('table',)
        """
        T = _pose(pose)
        sz = np.asarray(size, dtype=float).reshape(-1)
        if sz.shape != (3,):
            raise ValueError(f"`size` must be 3 full edge lengths (x, y, z); got {size!r}.")
        sz = tuple(_positive(v, "size") for v in sz)
        self._add(_Obstacle(name, "box", T, sz, _row("box", T, np.array(sz) / 2)[None]))

    def add_sphere(self, name: str, pose, radius: float) -> None:
        """Add a solid sphere of `radius` centred at `pose` ((4, 4) or a position (3,)).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_sphere("ball", [0.5, 0, 0.5], 0.1); s.names
        ('ball',)
        """
        T, r = _pose(pose), _positive(radius, "radius")
        self._add(_Obstacle(name, "sphere", T, (r,), _row("sphere", T, [r])[None]))

    def add_cylinder(self, name: str, pose, height: float, radius: float) -> None:
        """Add a solid cylinder, axis along the pose's z, centred (MoveIt's convention: height, radius).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_cylinder("post", [0.5, 0, 0.5], 1.0, 0.05); s.names
        ('post',)
        """
        T, h, r = _pose(pose), _positive(height, "height"), _positive(radius, "radius")
        self._add(_Obstacle(name, "cylinder", T, (h, r), _row("cylinder", T, [r, h / 2])[None]))

    def add_capsule(self, name: str, pose, height: float, radius: float) -> None:
        """Add a capsule: a cylinder of `height` (its straight part, along the pose's z) with round caps.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_capsule("bar", np.eye(4), 0.5, 0.05); s.names
        ('bar',)
        """
        T, r = _pose(pose), _positive(radius, "radius")
        h = float(height)
        if not np.isfinite(h) or h < 0:
            raise ValueError(f"`height` must be finite and >= 0; got {height!r}.")
        self._add(_Obstacle(name, "capsule", T, (h, r), _row("capsule", T, [r, h / 2])[None]))

    def add_mesh(self, name: str, pose, filename, scale=1.0) -> None:
        """Add a mesh obstacle (any file trimesh reads: STL, OBJ, DAE, ...), or ``(vertices, faces)``.

        The exact tier checks its triangles; the sphere tier a fitted sphere cover of them.

        Examples
        --------
        >>> import tempfile, os
        >>> path = os.path.join(tempfile.mkdtemp(), "tri.obj")
        >>> _ = open(path, "w").write("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_mesh("plate", np.eye(4), path); s.names
        ('plate',)
        """
        T = _pose(pose)
        sc = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
        if not np.all(np.isfinite(sc)) or np.any(sc == 0):
            raise ValueError(f"`scale` must be finite and non-zero; got {scale!r}.")
        if isinstance(filename, tuple) and len(filename) == 2:
            V, F = np.asarray(filename[0], dtype=float), np.asarray(filename[1], dtype=np.int64)
            if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or F.size == 0 or F.max() >= len(V):
                raise ValueError("`filename` as (vertices (V, 3), faces (F, 3)) must index existing vertices.")
            source = None
        else:
            V, F = _fit.load_mesh(os.fspath(filename), f"obstacle {name!r}")
            source = os.path.abspath(os.fspath(filename))
        V = V * sc
        tris = se3.apply(T, V)[F]
        S = _fit.fit_link(_fit._pad8(tris), np.zeros((0, 4)), tris.reshape(-1, 3)) if len(tris) > 1 else \
            np.concatenate([tris[0].mean(0), [np.sqrt(((tris[0] - tris[0].mean(0)) ** 2).sum(-1)).max() * (1 + 1e-9)
                                               + 1e-12]])[None]
        rows = np.stack([_row("sphere", se3.transl(s[:3]), [s[3]]) for s in S])
        self._add(_Obstacle(name, "mesh", T, tuple(sc), rows, mesh=(V, F), source=source))

    def add_points(self, name: str, points, radius: float) -> None:
        """Add a point cloud (N, 3): each point a sphere of `radius` (e.g. a depth camera's voxel size).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_points("cloud", [[0.5, 0, 0], [0.5, 0.1, 0]], 0.01); s.names
        ('cloud',)
        """
        P = as_batch(points, "points", (3,)).reshape(-1, 3)
        if not np.all(np.isfinite(P)) or len(P) == 0:
            raise ValueError("`points` must be a non-empty finite (N, 3) array.")
        r = _positive(radius, "radius")
        rows = np.stack([_row("sphere", se3.transl(p), [r]) for p in P])
        self._add(_Obstacle(name, "points", np.eye(4), (r,), rows, points=P.copy()))

    def remove(self, name: str) -> None:
        """Remove the obstacle `name` (KeyError naming the known ones when there is none).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> s = Scene(arm)
        >>> s.add_sphere("ball", [0, 0, 1], 0.1); s.remove("ball"); s.names
        ()
        """
        if name not in self._obstacles:
            raise KeyError(f"no obstacle {name!r}; the scene has {', '.join(map(repr, self._obstacles)) or 'none'}.")
        del self._obstacles[name]
        self._model = None
        self._exact_model = None

    def at_base(self, T) -> "Scene":
        """The same scene with the robot's base moved to world pose `T` (the obstacles stay where they are).

        The copy's robot has ``chain.base`` premultiplied by `T`. Everything the scene knows in link
        or joint frames is shared, not rebuilt: the fitted spheres, the distance tables, the coal
        geometry of the links; only the base pose in the compiled model changes. Adding or removing
        obstacles on the copy does not change the original (and the other way round).

        Parameters
        ----------
        T : array_like, shape (4, 4) or (3,)
            The new base pose in the world (a rigid transform), or a position (no rotation).

        Returns
        -------
        Scene

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_sphere("ball", [1.5, 0.0, 0.0], 0.2)
        >>> moved = scene.at_base([0.4, 0.0, 0.0])       # the arm's ball now at x = 1.4: inside the obstacle
        >>> scene.in_collision([0.0]).item(), moved.in_collision([0.0]).item()
        (False, True)
        >>> moved.names, bool(np.allclose(moved.robot.fk([0.0])[:3, 3], [1.4, 0.0, 0.0]))
        (('ball',), True)
        """
        import dataclasses

        T = _pose(T, "T")
        r = self._robot
        robot = type(r).from_chain(dataclasses.replace(r.chain, base=T @ r.chain.base), qlim=r.qlim,
                                   joint_names=r.joint_names, name=r.name, unit=r.unit, configs=r.configs,
                                   visuals=r.visuals, collisions=r.collisions, vlim=r.vlim, alim=r.alim,
                                   jlim=r.jlim)
        model = self._kernel_model()          # fits the spheres and builds the tables once, on the original
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out._robot, out._obstacles = robot, dict(self._obstacles)
        out._model = (np.array(robot.chain.base[:3].reshape(12)),) + model[1:]     # a writeable copy
        out._exact_model = None if self._exact_model is None else self._exact_model.for_scene(out)
        return out

    # -- kernel model ---------------------------------------------------------------------------------
    def _kernel_model(self, tables: bool = True) -> tuple:
        """The one tuple of contiguous arrays the sphere kernels take (layout: collision/_kernels.py)."""
        if self._model is not None and tables:
            return self._model
        model = kernel_model(self, tables)
        if tables:
            self._model = model
        return model

    def _obstacle_of_row(self) -> list[str]:
        return [ob.name for ob in self._obstacles.values() for _ in range(len(ob.rows))]

    # -- checks ----------------------------------------------------------------------------------------
    def _q(self, q, name="q"):
        n = self._robot.n
        Q = as_batch(q, name, (n,))
        if Q.shape[-1:] != (n,):
            raise ValueError(f"`{name}` must have shape (..., {n}); got {Q.shape}.")
        if not np.all(np.isfinite(Q)):
            raise ValueError(f"`{name}` must be finite (no NaN or inf).")
        return writable(np.ascontiguousarray(Q.reshape(-1, n), dtype=float)), Q.shape[:-1]   # frozen: one signature

    def in_collision(self, q, *, exact: bool = False) -> np.ndarray:
        """True where configuration(s) q (..., n) collide: sphere model (conservative) or exact geometry.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_box("wall", [1.0, 0.3, 0.0], (0.1, 0.1, 0.1))
        >>> scene.in_collision([[0.0], [0.3]]).tolist()
        [False, True]
        """
        Q, shape = self._q(q)
        if exact:
            return self._exact().in_collision(Q).reshape(shape)
        return ~self._free(Q).reshape(shape)

    def _free(self, Q: np.ndarray) -> np.ndarray:
        from . import _kernels

        model = self._kernel_model()
        out = np.zeros(len(Q), dtype=np.bool_)
        k = _kernels.load()
        if k is None:
            for i in range(len(Q)):
                out[i] = _kernels.config_free(model, Q[i])
            return out
        from ..robot._jit import run_split

        run_split(lambda a, b: k.free_batch(model, Q[a:b], out[a:b]), len(Q), _MIN_ROWS)
        return out

    def check_motion(self, q0, q1, *, resolution: float | None = None) -> np.ndarray:
        """True where the straight joint-space segment q0 -> q1 is free under the sphere model.

        States at most `resolution` apart (Euclidean joint-space norm; default `DEFAULT_RESOLUTION`)
        are checked, both ends first, then midpoints in bisection order (early exit). q0, q1
        broadcast to (..., n).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_box("wall", [0.0, 1.0, 0.0], (0.1, 0.1, 0.1))
        >>> scene.check_motion([0.0], [[1.0], [3.0]]).tolist()    # the second sweeps through the wall
        [True, False]
        """
        from . import _kernels

        step = DEFAULT_RESOLUTION if resolution is None else _positive(resolution, "resolution")
        A, _ = self._q(q0, "q0")
        B, _ = self._q(q1, "q1")
        n = self._robot.n
        shape = np.broadcast_shapes(np.shape(q0)[:-1], np.shape(q1)[:-1])
        # writable: a broadcast_to view of the same shape stays read-only through ascontiguousarray
        A = writable(np.ascontiguousarray(np.broadcast_to(A.reshape(np.shape(q0)[:-1] + (n,)), shape + (n,))
                                          .reshape(-1, n)))
        B = writable(np.ascontiguousarray(np.broadcast_to(B.reshape(np.shape(q1)[:-1] + (n,)), shape + (n,))
                                          .reshape(-1, n)))
        model = self._kernel_model()
        out = np.zeros(len(A), dtype=np.bool_)
        k = _kernels.load()
        if k is None:
            for i in range(len(A)):
                out[i] = _kernels.motion_free(model, A[i], B[i], step)
            return out.reshape(shape)
        from ..robot._jit import run_split

        run_split(lambda a, b: k.motion_batch(model, A[a:b], B[a:b], step, out[a:b]), len(A), 64)
        return out.reshape(shape)

    def _exact(self):
        if self._exact_model is None:
            from ._exact import ExactModel

            self._exact_model = ExactModel(self)
        return self._exact_model

    def distance(self, q) -> np.ndarray:
        """Exact signed minimum distance over the checked pairs at q (..., n) (< 0: penetration depth).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_sphere("ball", [1.5, 0.0, 0.0], 0.2)
        >>> round(float(scene.distance([0.0])), 6)
        0.2
        """
        Q, shape = self._q(q)
        return self._exact().distance(Q).reshape(shape)

    def colliding_pairs(self, q, *, exact: bool = True) -> list[tuple[str, str]]:
        """The colliding (link, link) and (link, obstacle) pairs of one configuration q (n,).

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_sphere("ball", [1.1, 0.0, 0.0], 0.05)
        >>> scene.colliding_pairs([0.0])
        [('l', 'ball')]
        """
        Q, shape = self._q(q)
        if shape != ():
            raise ValueError(f"`q` must be one configuration ({self._robot.n},); got shape {np.shape(q)}.")
        flagged = self._sphere_pairs(Q[0])
        if not exact:
            return flagged
        return self._exact().colliding_pairs(Q[0], flagged)

    def _sphere_pairs(self, q) -> list[tuple[str, str]]:
        """Pairs the sphere model flags at q (one configuration)."""
        return self._flagged(self._sphere_hits(q[None]))[0]

    def _sphere_hits(self, Q) -> np.ndarray:
        """(N, P + L * K) uint8: the self pairs, then link-obstacle rows, the spheres flag per configuration."""
        from . import _kernels

        model = self._kernel_model()
        P, L, K = model[9].shape[0], model[7].shape[0], model[8].shape[0]
        H = np.zeros((len(Q), P + L * K), dtype=np.uint8)
        k = _kernels.load()
        if k is None:
            for i in range(len(Q)):
                _kernels.hits_one(model, Q[i], H[i])
            return H
        from ..robot._jit import run_split

        run_split(lambda a, b: k.hits_rows(model, Q[a:b], H[a:b]), len(Q), _MIN_ROWS)
        return H

    def _flagged(self, H) -> list[list[tuple[str, str]]]:
        """Per row of a hit matrix, the flagged (link, link) / (link, obstacle) name pairs, self pairs first."""
        names, rows = self.self_pairs, self._obstacle_of_row()
        P, K = len(names), len(rows)
        out = []
        for h in H:
            idx = np.flatnonzero(h)
            got = []
            for j in idx:
                pair = names[j] if j < P else (self._links[(j - P) // K], rows[(j - P) % K])
                if j < P or pair not in got:
                    got.append(pair)
            out.append(got)
        return out

    # -- serialisation -----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """A JSON-ready description: obstacles (type, pose, sizes) and the sphere model per link.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> scene = Scene(arm); scene.add_sphere("ball", [1.5, 0.0, 0.0], 0.2)
        >>> d = scene.to_dict(); d["obstacles"][0]["type"], d["spheres"]["l"]["frame"]
        ('sphere', 1)
        """
        sph = self._link_spheres()
        return {"robot": self._robot.name, "padding": self._padding,
                "obstacles": [ob.to_dict() for ob in self._obstacles.values()],
                "spheres": {k: {"frame": self._frame[k], "spheres": sph[k].tolist()} for k in self._links},
                "pairs": [list(p) for p in self.self_pairs]}

    # -- readers -------------------------------------------------------------------------------------------
    @classmethod
    def from_moveit(cls, robot, path_or_dict, *, srdf=None, **options) -> "Scene":
        """A scene from MoveIt's PlanningScene YAML (``world.collision_objects``: primitives, meshes, poses).

        Poses are taken in the robot's base frame (``header.frame_id`` must be empty, "world" or the
        base); orientations are (x, y, z, w) as in ROS. Primitive types ``box``/1, ``sphere``/2,
        ``cylinder``/3 (dimensions [height, radius]), inline meshes (``vertices``, ``triangles``)
        and mesh ``resource`` paths. `options` go to `Scene`.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> world = {"world": {"collision_objects": [{"id": "box", "primitives": [{"type": "box",
        ...     "dimensions": [0.1, 0.1, 0.1]}], "primitive_poses": [{"position": {"x": 1, "y": 0, "z": 0}}]}]}}
        >>> Scene.from_moveit(arm, world).names
        ('box',)
        """
        from ._readers import moveit_obstacles

        scene = cls(robot, srdf=srdf, **options)
        base = tuple(k for k in scene.links if scene._frame[k] == 0)
        for add in moveit_obstacles(path_or_dict, ("", "world", "/world") + base):
            add(scene)
        return scene

    @classmethod
    def from_mbm(cls, robot, problem, *, srdf=None, **options) -> "Scene":
        """A scene from one MotionBenchMaker problem (``{"obstacles": [...]}`` of the problem JSON files).

        MotionBenchMaker's quaternions are (x, y, z, w) (``orientation_xyzw``); kinchain's are (w, x, y, z).
        Cylinders are ``[height, radius]``, boxes full edge lengths, spheres ``[radius]``.

        Examples
        --------
        >>> from kinchain.collision._demo import ball_arm
        >>> arm = ball_arm()         # a planar 1R arm whose link is a sphere of radius 0.1 (as in Scene's example)
        >>> p = {"obstacles": [{"id": "b", "type": "sphere", "dimensions": [0.1], "position": [1, 0, 0],
        ...                     "orientation_xyzw": [0, 0, 0, 1]}]}
        >>> Scene.from_mbm(arm, p).names
        ('b',)
        """
        from ._readers import mbm_obstacles

        scene = cls(robot, srdf=srdf, **options)
        for add in mbm_obstacles(problem):
            add(scene)
        return scene
