"""The exact tier: the robot's collision geometry and the obstacles as coal objects (extra ``collision``).

Meshes are coal BVH models (triangle soups: a mesh collides when one of its triangles touches
something), primitives are coal's solid shapes. The sphere model is the broad phase: a pair is only
handed to coal when its (conservative) spheres touch, which cannot hide a collision.
"""

from __future__ import annotations

import numpy as np

from . import _fit

__all__ = ["ExactModel"]


def _coal():
    try:
        import coal
    except ImportError:
        raise ImportError("the exact collision tier needs coal: pip install 'kinchain[collision]'") from None
    return coal


def _mesh(coal, V, F):
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(F), len(V))
    m.addVertices(np.ascontiguousarray(V, dtype=float))
    m.addTriangles(np.ascontiguousarray(F, dtype=np.int64))
    m.endModel()
    return m


def _geometry(coal, kind, size, mesh=None):
    if kind == "box":
        return coal.Box(*size)
    if kind == "sphere":
        return coal.Sphere(size[0])
    if kind == "cylinder":            # Collision: (radius, length); obstacles pass the same order
        return coal.Cylinder(size[0], size[1])
    if kind == "capsule":
        return coal.Capsule(size[0], size[1])
    return _mesh(coal, *mesh)


class ExactModel:
    """coal geometry of a scene: per link a list of (geometry, T_frame_geometry), per obstacle row group."""

    def __init__(self, scene):
        coal = self.coal = _coal()
        self.scene = scene
        self.links = {}
        for link in scene.links:
            items = []
            for c in scene._cols[link]:
                if c.geometry == "mesh":
                    V, F = _fit.load_mesh(c.mesh or "", f"link {link!r}")
                    g = _mesh(coal, V * np.asarray(c.size), F)
                else:
                    g = _geometry(coal, c.geometry, c.size)
                items.append((g, c.T_frame_collision))
            self.links[link] = items
        self.obstacles = {}
        for ob in scene._obstacles.values():
            if ob.kind == "points":
                self.obstacles[ob.name] = [(coal.Sphere(ob.size[0]), _transl(p)) for p in ob.points]
            elif ob.kind == "mesh":
                self.obstacles[ob.name] = [(_mesh(coal, *ob.mesh), ob.T)]
            elif ob.kind == "cylinder":
                self.obstacles[ob.name] = [(coal.Cylinder(ob.size[1], ob.size[0]), ob.T)]
            elif ob.kind == "capsule":
                self.obstacles[ob.name] = [(coal.Capsule(ob.size[1], ob.size[0]), ob.T)]
            else:
                self.obstacles[ob.name] = [(_geometry(coal, ob.kind, ob.size), ob.T)]
        self._tf = {}
        self.req = coal.CollisionRequest()
        self.res = coal.CollisionResult()
        self.dreq = coal.DistanceRequest()
        self.dres = coal.DistanceResult()

    def _placed(self, F, name):
        """[(geometry, coal.Transform3s)] of a link at frames F, or of an obstacle."""
        coal = self.coal
        if name in self.links:
            f = self.scene._frame[name]
            return [(g, _tf(coal, F[f] @ T)) for g, T in self.links[name]]
        if name not in self._tf:
            self._tf[name] = [(g, _tf(coal, T)) for g, T in self.obstacles[name]]
        return self._tf[name]

    def _margin(self, a, b):
        p = self.scene.padding
        return p * (2.0 if b in self.links else 1.0)

    def pair_collides(self, F, a, b, cache) -> bool:
        coal, req, res = self.coal, self.req, self.res
        req.security_margin = self._margin(a, b)
        A = cache[a] if a in cache else cache.setdefault(a, self._placed(F, a))
        B = cache[b] if b in cache else cache.setdefault(b, self._placed(F, b))
        for ga, ta in A:
            for gb, tb in B:
                res.clear()
                if coal.collide(ga, ta, gb, tb, req, res):
                    return True
        return False

    def pair_distance(self, F, a, b, cache) -> float:
        coal = self.coal
        A = cache[a] if a in cache else cache.setdefault(a, self._placed(F, a))
        B = cache[b] if b in cache else cache.setdefault(b, self._placed(F, b))
        best = np.inf
        for ga, ta in A:
            for gb, tb in B:
                self.res.clear()
                self.req.security_margin = 0.0
                self.req.enable_contact = True
                if coal.collide(ga, ta, gb, tb, self.req, self.res):
                    depth = max((self.res.getContact(i).penetration_depth for i in range(self.res.numContacts())),
                                default=0.0)
                    d = -abs(depth)
                else:
                    self.dres.clear()
                    d = coal.distance(ga, ta, gb, tb, self.dreq, self.dres)
                best = min(best, d)
        self.req.enable_contact = False
        return best - self._margin(a, b)

    def table_distance(self, F, a, b) -> float:
        """Exact distance of links a and b at frames F, without padding; 0 when they touch."""
        coal = self.coal
        best = np.inf
        for ga, ta in self._placed(F, a):
            for gb, tb in self._placed(F, b):
                self.dres.clear()
                best = min(best, coal.distance(ga, ta, gb, tb, self.dreq, self.dres))
        return max(best, 0.0)

    def in_collision(self, Q) -> np.ndarray:
        out = np.zeros(len(Q), dtype=bool)
        scene = self.scene
        H = scene._sphere_hits(Q)
        rows = np.flatnonzero(H.any(1))       # the spheres cover the geometry: the other rows are free
        if len(rows) == 0:
            return out
        F_all = _frames(scene, Q[rows])
        for i, flagged in zip(range(len(rows)), scene._flagged(H[rows])):
            cache: dict = {}
            out[rows[i]] = any(self.pair_collides(F_all[i], a, b, cache) for a, b in flagged)
        return out

    def colliding_pairs(self, q, flagged) -> list:
        F = _frames(self.scene, q[None])[0]
        cache: dict = {}
        return [(a, b) for a, b in flagged if self.pair_collides(F, a, b, cache)]

    def distance(self, Q) -> np.ndarray:
        """Branch and bound over the checked pairs: the sphere sets' distance is a lower bound."""
        scene = self.scene
        F_all = _frames(scene, Q)
        pairs = list(scene.self_pairs) + [(k, o) for o in scene.names for k in scene.links
                                          if not scene.allowed.disabled(k, o)]
        out = np.full(len(Q), np.inf)
        for i in range(len(Q)):
            lb = _lower_bounds(scene, F_all[i], pairs)
            cache: dict = {}
            best = np.inf
            for p in np.argsort(lb):
                if lb[p] >= best and lb[p] >= 0:   # below 0 the bound says nothing about the depth
                    break
                a, b = pairs[p]
                best = min(best, self.pair_distance(F_all[i], a, b, cache))
            out[i] = best
        return out


def _transl(p):
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _tf(coal, T):
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def _frames(scene, Q):
    return np.asarray(scene.robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)


def _world_spheres(scene, F, link):
    S = scene._link_spheres()[link]
    f = scene._frame[link]
    return np.concatenate([S[:, :3] @ F[f][:3, :3].T + F[f][:3, 3], S[:, 3:] + scene.padding], axis=1)


def _lower_bounds(scene, F, pairs):
    """Per pair a lower bound on the exact (padded) distance: the distance between the sphere covers."""
    from ._kernels import obstacle_distance_py as obstacle_distance

    W = {k: _world_spheres(scene, F, k) for k in scene.links}
    rows = {ob.name: ob.rows for ob in scene._obstacles.values()}
    out = np.empty(len(pairs))
    for p, (a, b) in enumerate(pairs):
        A = W[a]
        if b in W:
            B = W[b]
            d = np.sqrt(((A[:, None, :3] - B[None, :, :3]) ** 2).sum(-1)) - A[:, None, 3] - B[None, :, 3]
            out[p] = d.min()
        else:
            out[p] = min(obstacle_distance(r, *s[:3]) - s[3] for r in rows[b] for s in A)
    return out
