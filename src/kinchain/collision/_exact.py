"""The exact tier: the robot's collision geometry and the obstacles as coal objects (extra ``collision``).

Meshes are coal BVH models (triangle soups: a mesh collides when one of its triangles touches
something), primitives are coal's solid shapes. The sphere model is the broad phase: a pair is only
handed to coal when its (conservative) spheres touch, which cannot hide a collision.
"""

from __future__ import annotations

import numpy as np

from . import _fit

__all__ = ["ExactModel"]

CERTAIN = 1e-6   # a mesh vertex this deep (model unit) inside a solid obstacle is a contact, without coal
VERTICES = 16    # per link, that many spread-out mesh vertices go into the certain-contact test
HULL_MARGIN = 1e-5   # convex hulls this far apart (model unit, beyond the padding) rule a pair out without its mesh
SMALL = 8            # up to this many rows the exact check skips the ordering machinery (fixed order)
HULL_DEPTH = 0.3     # hulls first for self pairs whose spheres overlap less than this x the smaller link's bound


def _coal():
    try:
        import coal
    except ImportError:
        raise ImportError("the exact collision tier needs coal: pip install 'kinchain[collision]'") from None
    return coal


def _mesh(coal, V, F, kind="BVHModelOBBRSS"):
    m = getattr(coal, kind)()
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
        self.raw: dict = {}          # id(BVH model) -> (vertices, faces), for the collision-only copies
        self.links = {}
        for link in scene.links:
            items = []
            for c in scene._cols[link]:
                if c.geometry == "mesh":
                    V, F = _fit.load_mesh(c.mesh or "", f"link {link!r}")
                    g = self._bvh(V * np.asarray(c.size), F)
                else:
                    g = _geometry(coal, c.geometry, c.size)
                items.append((g, c.T_frame_collision))
            self.links[link] = items
        self.obstacles = {}
        for ob in scene._obstacles.values():
            if ob.kind == "points":
                self.obstacles[ob.name] = [(coal.Sphere(ob.size[0]), _transl(p)) for p in ob.points]
            elif ob.kind == "mesh":
                self.obstacles[ob.name] = [(self._bvh(*ob.mesh), ob.T)]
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
        self._fast_path = None

    def _bvh(self, V, F):
        g = _mesh(self.coal, V, F)
        self.raw[id(g)] = (V, F)
        return g

    def _fast(self) -> "_Flagged":
        if self._fast_path is None:
            self._fast_path = _Flagged(self)
        return self._fast_path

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

    def for_scene(self, scene) -> "ExactModel":
        """This model (geometry, obstacle transforms, certain-contact data shared) for `scene`, the same
        links and obstacles with the robot elsewhere (`Scene.at_base`)."""
        out = object.__new__(ExactModel)
        out.__dict__.update(self.__dict__)
        out.scene = scene
        return out

    def in_collision(self, Q) -> np.ndarray:
        """Per row of Q: does some checked pair collide? Only the pairs the spheres flag go further."""
        out = np.zeros(len(Q), dtype=bool)
        self._decide(self._fast(), Q, self.scene._sphere_hits(Q), out)
        return out

    def _decide(self, fast, Q, H, out) -> None:
        """out (a view) <- True where rows of Q collide, given their sphere hits H."""
        rows = np.flatnonzero(H.any(1))       # the spheres cover the geometry: the other rows are free
        if len(rows) == 0:
            return
        F = _frames(self.scene, Q[rows])
        S, O = fast.split(H[rows])             # (R, P) flagged self pairs, (R, L, O) flagged link-obstacle pairs
        sure = fast.certain(F, O)              # rows with a mesh vertex inside a solid obstacle: collide
        out[rows[sure]] = True
        todo = np.flatnonzero(~sure)
        if len(todo):
            out[rows[todo]] = fast.check(F[todo], S[todo], O[todo])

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


class _Flagged:
    """The batched exact check of the flagged pairs (built once per scene, with its `ExactModel`).

    1. A certain-contact test for every flagged (link, solid obstacle) pair at once (NumPy): a vertex of
       the link's mesh deeper than `CERTAIN` (less the padding) inside a box, sphere, cylinder or
       capsule lies on a triangle that meets the solid, so coal reports that pair colliding too.
    2. The rows it does not decide: coal per flagged pair through pre-made collision functors and
       transforms, the likeliest contacts first: self pairs whose spheres overlap deeply (deepest first),
       then link-obstacle pairs (fewest triangles first), then the other self pairs; the row stops at
       its first colliding pair.
       A self pair whose spheres overlap little (most of those miss) is first tested on the meshes'
       convex hulls (coal ``Convex``, GJK: ~5 us where a near miss of two meshes costs ~20 us): a mesh
       lies in its hull, so hulls apart by more than `HULL_MARGIN` beyond the padding rule the pair out;
       otherwise the meshes decide.
    """

    def __init__(self, ex: ExactModel):
        coal, scene = ex.coal, ex.scene
        self.ex, self.coal = ex, coal
        links, names = scene.links, scene.names
        self.P, self.L = len(scene.self_pairs), len(links)
        index = {k: i for i, k in enumerate(links)}
        self.lframe = np.array([scene._frame[k] for k in links], dtype=np.int64)
        # link items: every geometry of every link, its frame and its pose in that frame
        self.items: list = []
        self.link_items: list[list[int]] = []
        poses, frames = [], []
        for k in links:
            ids = []
            for g, T in ex.links[k]:
                ids.append(len(self.items))
                self.items.append(self._obb(g))
                poses.append(T)
                frames.append(scene._frame[k])
            self.link_items.append(ids)
        self.item_T = np.array(poses).reshape(-1, 4, 4)
        self.item_frame = np.array(frames, dtype=np.int64)
        self.tf = [coal.Transform3s() for _ in self.items]
        cost = [sum(_tris(g) for g in (self.items[i] for i in ids)) for ids in self.link_items]
        # obstacle rows of the kernel model -> obstacle index (rows are contiguous per obstacle)
        counts = [len(ob.rows) for ob in scene._obstacles.values()]
        self.ostart = np.cumsum([0] + counts[:-1]).astype(np.int64)
        self.K = int(sum(counts))
        # coal's functors keep raw pointers to their geometries: this object holds every one of them
        self.ob_items = ob_items = [[(self._obb(g), t) for g, t in ex._placed(None, o)] for o in names]
        p = scene.padding
        self.req_obs, self.req_self = coal.CollisionRequest(), coal.CollisionRequest()
        self.req_obs.security_margin, self.req_self.security_margin = p, 2 * p
        for req in (self.req_obs, self.req_self):    # verdicts only: no refining of BVs closer than 1 mm
            req.break_distance = 0.0                 # (coal's default, for contact information), ~20 % faster
        self.res = coal.CollisionResult()
        self.req_hull = coal.CollisionRequest()
        self.req_hull.security_margin, self.req_hull.break_distance = 2 * p + HULL_MARGIN, 0.0
        hulls = [self._hull(g) for g in self.items]
        # jobs: per pair [(functor, its request, hull functor or None, item a, item b or -1, obstacle
        # transform or None)]; self pairs twice: with the hull test first, and without
        self.self_jobs, self.hull_jobs = [], []
        for a, b in scene.self_pairs:
            ij = [(i, j) for i in self.link_items[index[a]] for j in self.link_items[index[b]]]
            self.self_jobs.append([(coal.ComputeCollision(self.items[i], self.items[j]), self.req_self, None, i, j,
                                    None) for i, j in ij])
            self.hull_jobs.append([(fn, req, None if hulls[i] is None or hulls[j] is None else
                                    coal.ComputeCollision(hulls[i][0], hulls[j][0]), i, j, None)
                                   for (fn, req, _h, i, j, _t), (i, j) in zip(self.self_jobs[-1], ij)])
        self.hulls = hulls
        lbs = scene._kernel_model()[7][:, 3]
        self.hull_depth = np.array([HULL_DEPTH * min(lbs[index[a]], lbs[index[b]]) for a, b in scene.self_pairs])
        self.obs_jobs = [[[(coal.ComputeCollision(self.items[i], g), self.req_obs, None, i, -1, t)
                           for i in self.link_items[l] for g, t in ob_items[o]]
                          for o in range(len(names))] for l in range(self.L)]
        self.obs_cost = np.array([[cost[l] * sum(_tris(g) for g, _t in ob_items[o]) for o in range(len(names))]
                                  for l in range(self.L)], dtype=float).reshape(self.L, len(names))
        # certain contact: per link its mesh vertices (frame coordinates); per obstacle its solid, if any
        self.verts = []
        for ids in self.link_items:
            V = [_vertices(self.items[i], self.item_T[i]) for i in ids]
            V = [v for v in V if v is not None]
            self.verts.append(_spread(np.concatenate(V), VERTICES) if V else np.zeros((0, 3)))
        self.solids = [_solid(ob) for ob in scene._obstacles.values()]
        self.padding = p
        model = scene._kernel_model()
        self.sph, self.lstart = model[4], model[5]
        self.pair_ab = np.array([(index[a], index[b]) for a, b in scene.self_pairs], dtype=np.int64).reshape(-1, 2)

    def _hull(self, g):
        """(convex hull of a mesh as a coal Convex, the BVH it was built from) or None for a primitive or a
        flat mesh (no hull)."""
        if not hasattr(g, "num_vertices"):
            return None
        import trimesh

        try:
            h = trimesh.convex.convex_hull(np.array(g.vertices(), dtype=float))
        except Exception:            # qhull refuses flat or degenerate point sets: no hull test for this mesh
            return None
        if len(h.faces) < 4:
            return None
        m = _mesh(self.coal, np.asarray(h.vertices), np.asarray(h.faces))
        m.buildConvexRepresentation(False)
        return m.convex, m

    def _obb(self, g):
        """coal's OBB tree of a mesh (collision only: faster than OBBRSS, the same triangles), else g."""
        raw = self.ex.raw.get(id(g))
        return g if raw is None else _mesh(self.coal, *raw, kind="BVHModelOBB")

    def split(self, H):
        """Hit rows (R, P + L * K) -> flagged self pairs (R, P) and flagged (link, obstacle) (R, L, O), bool."""
        S = H[:, :self.P] != 0
        if self.K == 0:
            return S, np.zeros((len(H), self.L, 0), dtype=bool)
        rows = H[:, self.P:].reshape(len(H), self.L, self.K)
        return S, np.maximum.reduceat(rows, self.ostart, axis=2) != 0

    def certain(self, F, O):
        """(R,) True where some flagged (link, solid obstacle) pair has a mesh vertex surely inside the solid."""
        sure = np.zeros(len(F), dtype=bool)
        for l, o in np.argwhere(O.any(0)).tolist():      # only the (link, obstacle) pairs flagged somewhere
            solid, V = self.solids[o], self.verts[l]
            if solid is not None and len(V):
                r = np.flatnonzero(O[:, l, o] & ~sure)
                if len(r) == 0:
                    continue
                Fl = F[r, self.lframe[l]]
                W = V @ Fl[:, :3, :3].transpose(0, 2, 1) + Fl[:, None, :3, 3]
                sure[r[(_signed_distance(solid, W) < self.padding - CERTAIN).any(1)]] = True
        return sure

    def overlap(self, F, S):
        """(R, P): how deep the two links' spheres overlap where a self pair is flagged (-inf elsewhere).

        Deeper overlaps collide more often (the order coal is asked in; the verdict does not depend on it)."""
        D = np.full(S.shape, -np.inf)
        W: dict = {}
        for p in np.flatnonzero(S.any(0)).tolist():        # only the pairs flagged somewhere
            a, b = self.pair_ab[p].tolist()
            r = np.flatnonzero(S[:, p])
            for k in (a, b):
                if k not in W:
                    Fk = F[:, self.lframe[k]]
                    W[k] = self.sph[self.lstart[k]:self.lstart[k + 1], :3] @ Fk[:, :3, :3].transpose(0, 2, 1) \
                        + Fk[:, None, :3, 3]
            ra = self.sph[self.lstart[a]:self.lstart[a + 1], 3]
            rb = self.sph[self.lstart[b]:self.lstart[b + 1], 3]
            d = np.sqrt(((W[a][r][:, :, None] - W[b][r][:, None]) ** 2).sum(-1))
            D[r, p] = (ra[:, None] + rb[None] - d).reshape(len(r), -1).max(1)
        return D

    def _order(self, F, S, O) -> list[list]:
        """Per row its jobs in the order coal is asked: self pairs whose spheres overlap deeply (deepest
        first: they mostly collide), then link-obstacle pairs (fewest triangles first; the vertex test
        took the clear contacts), then the shallow self pairs (mostly misses: hull test first)."""
        rs, p = np.nonzero(S)
        depth = self.overlap(F, S)[rs, p]
        shallow = depth < self.hull_depth[p]
        ro, l, o = np.nonzero(O)
        jobs = [self.hull_jobs[pi] if sh else self.self_jobs[pi] for pi, sh in zip(p.tolist(), shallow.tolist())]
        jobs += [self.obs_jobs[li][oi] for li, oi in zip(l.tolist(), o.tolist())]
        rows = np.concatenate([rs, ro])
        group = np.concatenate([np.where(shallow, 2, 0), np.ones(len(ro), dtype=np.int64)])
        order = np.lexsort((np.concatenate([-depth, self.obs_cost[l, o]]), group, rows))
        todo: list[list] = [[] for _ in range(len(F))]
        for ri, k in zip(rows[order].tolist(), order.tolist()):
            todo[ri].append(jobs[k])
        return todo

    def check(self, F, S, O) -> np.ndarray:
        """(R,) coal on the flagged pairs of each row, likeliest contacts first; early exit."""
        W = F[:, self.item_frame] @ self.item_T          # (R, items, 4, 4) world poses of every link item
        R = len(F)
        if R <= SMALL:                                   # a few rows: no sorting machinery, a fixed order
            todo = [[self.obs_jobs[li][oi] for li, oi in np.argwhere(O[r]).tolist()] +
                    [self.self_jobs[pi] for pi in np.flatnonzero(S[r]).tolist()] for r in range(R)]
        else:
            todo = self._order(F, S, O)
        out = np.zeros(R, dtype=bool)
        res, tf, hreq = self.res, self.tf, self.req_hull
        for r, jobs in enumerate(todo):
            done = set()
            for job in jobs:
                for fn, req, hull, i, j, t in job:
                    for k in (i, j):
                        if k >= 0 and k not in done:
                            tf[k].setRotation(W[r, k, :3, :3])
                            tf[k].setTranslation(W[r, k, :3, 3])
                            done.add(k)
                    tb = tf[j] if t is None else t
                    if hull is not None:
                        res.clear()
                        if not hull(tf[i], tb, hreq, res):     # the hulls hold the meshes: apart, so are they
                            continue
                    res.clear()
                    if fn(tf[i], tb, req, res):
                        out[r] = True
                        break
                if out[r]:
                    break
        return out


def _spread(V, k):
    """At most k of the points V (n, 3), spread out (farthest-point order from the one farthest from the mean)."""
    V = np.unique(V, axis=0)
    if len(V) <= k:
        return V
    pick = [int(np.argmax(((V - V.mean(0)) ** 2).sum(-1)))]
    d = ((V - V[pick[0]]) ** 2).sum(-1)
    for _ in range(k - 1):
        pick.append(int(np.argmax(d)))
        d = np.minimum(d, ((V - V[pick[-1]]) ** 2).sum(-1))
    return V[pick]


def _tris(g) -> int:
    return int(getattr(g, "num_tris", 0) or 1)


def _vertices(g, T):
    """A BVH model's vertices in its link frame (T: the geometry's pose in that frame); None for a primitive."""
    if not hasattr(g, "num_vertices"):
        return None
    V = np.array(g.vertices(), dtype=float).reshape(-1, 3)
    return V @ T[:3, :3].T + T[:3, 3]


def _solid(ob):
    """(kind, T_world_obstacle inverse, sizes) of a solid obstacle, None for meshes and point clouds."""
    if ob.kind not in ("box", "sphere", "cylinder", "capsule"):
        return None
    Ti = np.linalg.inv(ob.T)
    if ob.kind == "box":
        return "box", Ti, np.asarray(ob.size, dtype=float) / 2
    if ob.kind == "sphere":
        return "sphere", Ti, np.asarray(ob.size, dtype=float)
    return ob.kind, Ti, np.array([ob.size[1], ob.size[0] / 2])      # (radius, half height)


def _signed_distance(solid, W):
    """Signed distance (< 0 inside) of world points W (..., 3) to a solid obstacle."""
    kind, Ti, s = solid
    P = W @ Ti[:3, :3].T + Ti[:3, 3]
    if kind == "box":
        d = np.abs(P) - s
        outside = np.sqrt((np.maximum(d, 0.0) ** 2).sum(-1))
        return outside + np.minimum(d.max(-1), 0.0)
    if kind == "sphere":
        return np.sqrt((P ** 2).sum(-1)) - s[0]
    rho = np.sqrt(P[..., 0] ** 2 + P[..., 1] ** 2)
    if kind == "capsule":
        z = np.maximum(np.abs(P[..., 2]) - s[1], 0.0)
        return np.sqrt(rho ** 2 + z ** 2) - s[0]
    dr, dz = rho - s[0], np.abs(P[..., 2]) - s[1]                     # cylinder
    return np.sqrt(np.maximum(dr, 0.0) ** 2 + np.maximum(dz, 0.0) ** 2) + np.minimum(np.maximum(dr, dz), 0.0)
