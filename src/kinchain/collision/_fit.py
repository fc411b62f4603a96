"""Link geometry as convex pieces, and sphere sets that provably cover it (the conservative tier).

What has to be covered, per link (in the frame the link moves with):

- a mesh: every triangle (the exact tier treats meshes as triangle soups, as coal's BVH models do:
  a collision is a triangle touching something);
- a box, cylinder or capsule: the whole solid (the exact tier's primitives are solids);
- a sphere: itself (it is its own, exact, sphere).

Every such set is split into convex *pieces* given by their vertices (a triangle of the mesh after
subdivision, a cell of a box, a wedge of a circumscribed prism around a cylinder); a convex piece lies
in a ball exactly when all its vertices do. The fit assigns each piece to one sphere and sets that
sphere's radius to the largest distance from its centre to a vertex of its pieces (rounded up), so
every piece is inside some sphere by construction, whatever the centres are (the last step,
`_polish`, moves pieces only to spheres that contain them and then recomputes every radius the same
way). Centres come from candidate sphere sets (slabs along the link's main axis, farthest-point
seeds) refined by a minimax k-means of the pieces (each piece to the centre whose farthest vertex is
nearest, each centre to its pieces' enclosing ball), searched on a random subset of the pieces; the
candidate whose union has the least volume (plus a small cost per sphere) is then fitted to every
piece.

Fits are cached on disk (``cache_dir()``), keyed by a hash of the fit's version, its settings and the
link's geometry (poses, sizes and the bytes of every mesh file).
"""

from __future__ import annotations

import hashlib
import os

from typing import Any

import numpy as np

__all__ = ["cache_dir", "load_mesh", "link_pieces", "fit_link", "sphere_report", "robot_spheres"]

FIT_VERSION = "kinchain-spheres-5"
H_DIV = 20            # pieces: at most a 20th of the link's extent long (a piece must fit in one sphere)
PENALTY = 0.02        # score = union volume * (1 + PENALTY * spheres): more spheres cost check time
SLABS = ((1, (2, 3, 4, 5, 6, 8, 10)), (2, (2, 3, 4)))   # slabs along the main axis, times 1 or 2 across
POLISH = 3            # rounds of `_polish`
SEEDED = (4, 6, 8, 10)   # farthest-point seeded candidates (sphere counts)
POLISHED = 3          # candidates polished (the best by their unpolished score)
CENTRE_ITERS = 8      # Badoiu-Clarkson steps of the candidates' centres
PROBE_COUNT = 4000    # Monte Carlo points for a candidate's union volume
SEARCH = 1200         # pieces the candidates are searched on (the chosen one is then fitted to all)


def cache_dir() -> str:
    """Where fitted sphere models are cached: ``$KINCHAIN_CACHE_DIR`` or ``~/.cache/kinchain`` (+ ``/spheres``)."""
    root = os.environ.get("KINCHAIN_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "kinchain")
    return os.path.join(root, "spheres")


def load_mesh(path: str, what: str):
    """(vertices (V, 3), faces (F, 3)) of a mesh file through trimesh; ValueError naming `what` and the file."""
    try:
        import trimesh
    except ImportError:
        raise ImportError("reading collision meshes needs trimesh: pip install 'kinchain[collision]'") from None
    if not os.path.isfile(path):
        raise ValueError(f"{what}: mesh file {path!r} not found (pass `package_dirs` to load_robot).")
    try:
        mesh: Any = trimesh.load(path, force="mesh", process=False)
        V, Fc = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad file for the user
        raise ValueError(f"{what}: cannot read mesh {path!r}: {exc}") from None
    if Fc.ndim != 2 or Fc.shape[0] == 0 or not np.all(np.isfinite(V)):
        raise ValueError(f"{what}: mesh {path!r} has no triangles (or non-finite vertices).")
    return V, Fc


def _apply(T, P):
    return P @ T[:3, :3].T + T[:3, 3]


def _pad8(P):
    """Pieces (N, v, 3) -> (N, 8, 3) by repeating the last vertex (a repeated vertex changes no hull)."""
    if P.shape[1] == 8:
        return P
    return np.concatenate([P, np.repeat(P[:, -1:], 8 - P.shape[1], axis=1)], axis=1)


def _cylinder_pieces(r, length, h):
    """Wedges of a prism circumscribing the solid cylinder (axis z, centred): (N, 6, 3)."""
    na = max(8, int(np.ceil(2 * np.pi * r / h)))
    nz = max(1, int(np.ceil(length / h)))
    R = r / np.cos(np.pi / na)                     # the polygon's edges touch the circle: the prism contains it
    ang = 2 * np.pi * np.arange(na + 1) / na
    rim = np.stack([R * np.cos(ang), R * np.sin(ang)], axis=-1)
    z = np.linspace(-length / 2, length / 2, nz + 1)
    out = []
    for a in range(na):
        for b in range(nz):
            pts = []
            for zz in (z[b], z[b + 1]):
                pts += [(0.0, 0.0, zz), (*rim[a], zz), (*rim[a + 1], zz)]
            out.append(pts)
    return np.array(out)


def _box_pieces(size, h):
    n = [max(1, int(np.ceil(s / h))) for s in size]
    edges = [np.linspace(-s / 2, s / 2, k + 1) for s, k in zip(size, n)]
    corners = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    out = []
    for i in range(n[0]):
        for j in range(n[1]):
            for k in range(n[2]):
                out.append([(edges[0][i + a], edges[1][j + b], edges[2][k + c]) for a, b, c in corners])
    return np.array(out)


def link_pieces(collisions, h=None):
    """(pieces (N, 8, 3), exact spheres (E, 4), surface samples (M, 3)) of one link's collisions, frame coords.

    `h`: the longest piece edge (default: a 25th of the geometry's extent).
    """
    import trimesh

    raw, exact, samples = [], [], []
    meshes = []
    for c in collisions:
        if c.geometry == "mesh":
            V, Fc = load_mesh(c.mesh or "", f"link {c.link!r}")
            V = _apply(c.T_frame_collision, V * np.asarray(c.size))
            meshes.append((V, Fc))
        elif c.geometry == "sphere":
            exact.append((*c.T_frame_collision[:3, 3], c.size[0]))
        elif c.geometry == "capsule":
            r, length = c.size
            for s in (-0.5, 0.5):
                exact.append((*_apply(c.T_frame_collision, np.array([[0, 0, s * length]]))[0], r))
            if length > 0:
                raw.append(("cyl", c, (r, length)))
        else:
            raw.append((c.geometry, c, c.size))
    pts = [V for V, _ in meshes] + [_apply(c.T_frame_collision, _box_pieces(
        (2 * s[0], 2 * s[0], s[1]) if g != "box" else s, 1e9).reshape(-1, 3)) for g, c, s in raw]
    pts += [np.array(exact)[:, :3]] if exact else []
    if not pts:
        return np.zeros((0, 8, 3)), np.array(exact).reshape(-1, 4), np.zeros((0, 3))
    allp = np.concatenate(pts)
    extent = float(np.linalg.norm(allp.max(0) - allp.min(0)))
    h = extent / H_DIV if h is None else h
    pieces = []
    for V, Fc in meshes:
        Vs, Fs = trimesh.remesh.subdivide_to_size(V, Fc, max_edge=h, max_iter=12)
        tris = Vs[Fs]
        pieces.append(_pad8(tris))
        area = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1) / 2
        samples.append(_sample_triangles(tris, area, 3000 // len(meshes)))
    for g, c, s in raw:
        P = _box_pieces(s, h) if g == "box" else _cylinder_pieces(s[0], s[1], h)
        pieces.append(_pad8(_apply(c.T_frame_collision, P.reshape(-1, 3)).reshape(P.shape)))
        samples.append(_apply(c.T_frame_collision, _solid_surface(g, s, 1500)))
    for e in exact:
        samples.append(np.array(e[:3]) + e[3] * _fibonacci(200))
    return (np.concatenate(pieces) if pieces else np.zeros((0, 8, 3)), np.array(exact).reshape(-1, 4),
            np.concatenate(samples))


def _fibonacci(n):
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = np.pi * (1 + 5 ** 0.5) * i
    return np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=-1)


def _sample_triangles(tris, area, n):
    rng = np.random.default_rng(0)
    idx = rng.choice(len(tris), size=max(n, 1), p=area / area.sum())
    u, v = rng.random((2, len(idx)))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tris[idx]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def _solid_surface(g, s, n):
    """Points on the surface of a centred box (x, y, z) / cylinder (r, length)."""
    rng = np.random.default_rng(0)
    if g == "box":
        P = (rng.random((n, 3)) - 0.5) * np.asarray(s)
        ax = rng.integers(0, 3, n)
        P[np.arange(n), ax] = np.sign(rng.random(n) - 0.5) * np.asarray(s)[ax] / 2
        return P
    r, length = s
    a = rng.random(n) * 2 * np.pi
    z = (rng.random(n) - 0.5) * length
    rad = np.where(rng.random(n) < 0.7, r, r * np.sqrt(rng.random(n)))
    z = np.where(rad < r, np.sign(z) * length / 2, z)
    return np.stack([rad * np.cos(a), rad * np.sin(a), z], axis=-1)


def _cover(pieces, centres, p2=None):
    """Assign each piece to the centre whose farthest vertex is nearest; radii that contain them exactly.

    The assignment uses |p|^2 - 2 p.c + |c|^2 (fast, rounding does not matter there); the radii are
    computed from the differences themselves, so they contain every vertex of every assigned piece.
    """
    p2 = (pieces ** 2).sum(-1) if p2 is None else p2
    far2 = _far2(pieces, p2, centres)
    own = far2.argmin(1)
    return own, _radii(pieces, own, centres)


def _radii(P, own, centres):
    """Per centre the largest distance to a vertex of its pieces (0 for a centre without pieces), computed
    from the differences themselves (no cancellation): every vertex of a piece is inside its sphere."""
    D = P - centres[own][:, None, :]
    exact = np.sqrt(_vmax(np.einsum("nvk,nvk->nv", D, D)))
    radii = np.zeros(len(centres))
    order = np.argsort(own, kind="stable")
    o = own[order]
    starts = np.flatnonzero(np.r_[True, o[1:] != o[:-1]])
    radii[o[starts]] = np.maximum.reduceat(exact[order], starts)
    return radii


def _enclose(P, own, centres, iters=12):
    """Centres moved towards the minimum enclosing ball of each group's vertices (Badoiu-Clarkson steps
    from the given centres); groups without pieces keep theirs."""
    V = P.reshape(-1, 3)
    lab = np.repeat(own, P.shape[1])
    order = np.argsort(lab, kind="stable")
    V, lab = V[order], lab[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    used = lab[starts]
    idx = np.arange(len(V))
    c = centres.copy()
    for t in range(iters):
        D = V - c[lab]
        d2 = np.einsum("nk,nk->n", D, D)
        top = np.maximum.reduceat(d2, starts)
        hit = idx[d2 == top[np.searchsorted(used, lab)]]
        first = hit[np.r_[True, lab[hit][1:] != lab[hit][:-1]]]
        c[used] += (V[first] - c[used]) / (t + 4)
    return c


def _polish(P, p2, centres, own, rounds=POLISH):
    """Shrink a cover without losing it: recentre each sphere on its pieces (kept only where the radius
    drops), then give every piece to the sphere that contains it most deeply (its own contains it, so no
    radius grows); repeat. Returns (centres, radii)."""
    radii = _radii(P, own, centres)
    for _ in range(rounds):
        c2 = _enclose(P, own, centres)
        r2 = _radii(P, own, c2)
        better = r2 < radii
        centres = np.where(better[:, None], c2, centres)
        far = np.sqrt(np.maximum(_far2(P, p2, centres), 0.0))
        own = (far / np.maximum(radii, 1e-300)).argmin(1)
        radii = _radii(P, own, centres)
    return centres, radii


def _far2(P, p2, centres):
    """(N, k) squared distance from each centre to the farthest vertex of each piece (rounding: assignment only)."""
    return _vmax(p2[:, :, None] - 2.0 * P @ centres.T + np.einsum("kj,kj->k", centres, centres)[None, None, :])


def _vmax(X):
    """X (N, v, ...) -> its maximum over axis 1 (v is small: a loop beats the reduction)."""
    out = X[:, 0].copy()
    for i in range(1, X.shape[1]):
        np.maximum(out, X[:, i], out=out)
    return out


def _inside_any(P, S, grow=1.0):
    """Per point of P (M, 3): inside some sphere of S (k, 4) (radius times `grow`)."""
    d2 = np.einsum("mj,mj->m", P, P)[:, None] - 2.0 * P @ S[:, :3].T + np.einsum("kj,kj->k", S[:, :3], S[:, :3])
    return (d2 <= (S[:, 3] * grow) ** 2).any(1)


def _balls(pieces):
    """Per piece its vertex mean and the largest vertex distance from it (a ball containing it)."""
    pc = pieces.mean(1)
    return pc, np.sqrt(((pieces - pc[:, None]) ** 2).sum(-1)).max(1)


def _centres(pieces, labels, iters=16, balls=None):
    """Approximate enclosing-ball centres (Badoiu-Clarkson) of the groups of pieces by `labels` (0..k-1, all used).

    Each piece counts as its ball (`_balls`); the centres need not be optimal: the radii come from `_cover`.
    """
    pc, pr = _balls(pieces) if balls is None else balls
    order = np.argsort(labels, kind="stable")
    pc, pr, lab = pc[order], pr[order], labels[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    c = 0.5 * (np.minimum.reduceat(pc, starts) + np.maximum.reduceat(pc, starts))
    idx = np.arange(len(pc))
    for t in range(1, iters + 1):
        diff = pc - c[lab]
        dist = np.sqrt(np.einsum("nk,nk->n", diff, diff))
        far = dist + pr
        top = np.maximum.reduceat(far, starts)
        hit = idx[far == top[lab]]
        first = hit[np.r_[True, lab[hit][1:] != lab[hit][:-1]]]
        d = np.maximum(dist[first], 1e-300)[:, None]
        target = pc[first] + diff[first] / d * pr[first, None]     # the far side of the farthest piece's ball
        c = c + (target - c) / (t + 1)
    return c


def _group_centres(pieces, cell, balls=None):
    _, lab = np.unique(cell, return_inverse=True)
    return _centres(pieces, lab, iters=CENTRE_ITERS, balls=balls)


def _farthest_seeds(X, k):
    """k rows of X spread out: the farthest from the mean, then each time the farthest from those chosen."""
    d = np.einsum("nj,nj->n", X - X.mean(0), X - X.mean(0))
    pick = [int(np.argmax(d))]
    d = np.full(len(X), np.inf)
    for _ in range(1, min(k, len(X))):
        D = X - X[pick[-1]]
        d = np.minimum(d, np.einsum("nj,nj->n", D, D))
        pick.append(int(np.argmax(d)))
    return X[pick].copy()


def _slab_centres(pieces, axes, k1, k2, balls=None):
    """Centres of a k1 x k2 grid of slabs along the two main axes of the pieces."""
    cent = pieces.mean(1) if balls is None else balls[0]
    u, v = cent @ axes[0], cent @ axes[1]
    cu = np.minimum((k1 * (u - u.min()) / max(np.ptp(u), 1e-300)).astype(int), k1 - 1)
    cv = np.minimum((k2 * (v - v.min()) / max(np.ptp(v), 1e-300)).astype(int), k2 - 1)
    return _group_centres(pieces, cu * k2 + cv, balls)


def fit_link(pieces, exact, samples, *, seed=0):
    """Spheres (k, 4) that cover every piece (and the exact spheres, kept as they are).

    Candidates: 2 to 10 slabs along the main axis of the pieces, or 2 to 4 times 2 across it, or 4 to 10
    farthest-point seeds (`_farthest_seeds`: links bent like an L are not slabs); each is
    refined on a random subset of SEARCH pieces (assign, move every centre to its pieces'
    enclosing-ball centre, twice) and scored by the union's volume (Monte Carlo) times (1 + PENALTY per
    sphere); the POLISHED best are polished (`_polish`) and scored again. The best centres are then
    fitted to every piece (`_cover`, `_polish`), so every piece lies in the sphere it is assigned to:
    the radii come from its vertices.
    """
    if len(pieces) == 0:
        return exact.copy()
    if np.all(pieces[:, 3:] == pieces[:, 2:3]):     # triangles padded to 8 vertices: 3 are enough
        pieces = np.ascontiguousarray(pieces[:, :3])
    rng = np.random.default_rng(seed)
    V = pieces.reshape(-1, 3)
    lo, hi = V.min(0), V.max(0)
    pad = 0.5 * float(np.linalg.norm(hi - lo))
    probe = lo - pad + rng.random((PROBE_COUNT, 3)) * (hi - lo + 2 * pad)
    full, p2full = pieces, (pieces ** 2).sum(-1)
    if len(pieces) > SEARCH:
        pieces = pieces[np.sort(rng.choice(len(pieces), SEARCH, replace=False))]
    V = pieces.reshape(-1, 3)
    if len(V[::3]) >= 3:
        axes = np.linalg.svd(V[::3] - V.mean(0), full_matrices=False)[2]
    else:                                          # a few triangles: still 3 main axes (largest spread first)
        X = V - V.mean(0)
        axes = np.linalg.eigh(X.T @ X)[1][:, ::-1].T
    balls, p2 = _balls(pieces), (pieces ** 2).sum(-1)

    def spheres(centres, radii):
        used = radii > 0
        S = np.concatenate([centres[used], radii[used, None] * (1 + 1e-9) + 1e-12], axis=1)
        return np.concatenate([S, exact]) if len(exact) else S

    def score(S):
        return _inside_any(probe, S).mean() * (1 + PENALTY * len(S))

    cands = []
    for k2, k1s in SLABS:
        for k1 in k1s:
            centres = _slab_centres(pieces, axes, k1, k2, balls)
            for _ in range(2):
                own, _r = _cover(pieces, centres, p2)
                centres = _group_centres(pieces, own, balls)
            own, radii = _cover(pieces, centres, p2)
            cands.append((score(spheres(centres, radii)), len(cands), centres, own))
    for k in SEEDED:                          # farthest-point seeds: bent links (an elbow housing on a tube)
        centres = _farthest_seeds(balls[0], k)
        for _ in range(3):
            own, _r = _cover(pieces, centres, p2)
            centres = _group_centres(pieces, own, balls)
        own, radii = _cover(pieces, centres, p2)
        cands.append((score(spheres(centres, radii)), len(cands), centres, own))
    best = None
    for _s, _i, centres, own in sorted(cands, key=lambda c: c[:2])[:POLISHED]:
        centres, radii = _polish(pieces, p2, centres, own)
        sc = score(spheres(centres, radii))
        if best is None or sc < best[0]:
            best = (sc, centres[radii > 0])
    own, _r = _cover(full, best[1], p2full)
    return spheres(*_polish(full, p2full, best[1], own, rounds=1))


def protrusion(S, samples, n=96):
    """Largest distance from a point of the spheres' union boundary to the nearest geometry sample.

    Points of a sphere's surface inside another sphere are not on the boundary and are skipped; points
    enclosed by the geometry are not told apart (a closed mesh's inside counts as protrusion too, so
    this is an upper estimate), to one sample spacing.
    """
    from scipy.spatial import cKDTree

    if len(samples) == 0 or len(S) == 0:
        return 0.0
    P = (S[:, None, :3] + S[:, None, 3:] * _fibonacci(n)[None]).reshape(-1, 3)
    own = np.repeat(np.arange(len(S)), n)
    d2 = ((P[:, None, :] - S[None, :, :3]) ** 2).sum(-1)
    inside = (d2 < (S[None, :, 3] * (1 - 1e-6)) ** 2)
    inside[np.arange(len(P)), own] = False
    P = P[~inside.any(1)]
    if len(P) == 0:
        return 0.0
    return float(cKDTree(samples).query(P)[0].max())


def coverage(S, samples):
    """Fraction of the geometry's surface samples inside the union of the spheres S."""
    if len(samples) == 0:
        return 1.0
    if len(S) == 0:
        return 0.0
    return float(_inside_any(samples, S, 1 + 1e-9).mean())   # samples on a sphere: rounding


def volume_excess(S, samples, n=20000):
    """Union volume of the spheres / volume of the geometry's convex hull - 1 (Monte Carlo for the union)."""
    from scipy.spatial import ConvexHull

    if len(S) == 0 or len(samples) < 4:
        return 0.0
    rng = np.random.default_rng(0)
    lo, hi = (S[:, :3] - S[:, 3:]).min(0), (S[:, :3] + S[:, 3:]).max(0)
    P = lo + rng.random((n, 3)) * (hi - lo)
    inside = _inside_any(P, S)
    union = float(np.prod(hi - lo)) * float(inside.mean())
    try:
        geo = ConvexHull(samples).volume
    except Exception:  # noqa: BLE001 - flat geometry: no volume to compare with
        return float("inf")
    return float(union / geo - 1.0) if geo > 0 else float("inf")


def sphere_report(S, samples):
    """{count, coverage, volume_excess, protrusion} of one link's spheres against its geometry samples."""
    return {"count": int(len(S)), "coverage": coverage(S, samples), "volume_excess": volume_excess(S, samples),
            "protrusion": protrusion(S, samples)}


def _link_key(collisions):
    settings = (FIT_VERSION, H_DIV, PENALTY, SLABS, SEEDED, POLISH, POLISHED, CENTRE_ITERS, SEARCH, PROBE_COUNT)
    h = hashlib.sha256(repr(settings).encode())
    for c in collisions:
        h.update(repr((c.link, c.frame, c.geometry, c.size, np.round(c.T_frame_collision, 12).tolist())).encode())
        if c.geometry == "mesh" and c.mesh_found:
            with open(c.mesh, "rb") as fh:
                h.update(hashlib.sha256(fh.read()).digest())
    return h.hexdigest()[:32]


def robot_spheres(robot, *, cache=True):
    """{link: (spheres (k, 4), report dict)} fitted to every link with collision geometry (cached on disk)."""
    by_link: dict = {}
    for c in robot.collisions:
        by_link.setdefault(c.link, []).append(c)
    for link, cols in by_link.items():
        for c in cols:
            if c.geometry == "mesh" and not c.mesh_found:
                raise ValueError(f"link {link!r}: mesh file {c.mesh!r} not found; the collision model needs it "
                                 "(pass `package_dirs` to load_robot).")
    out = {}
    folder = cache_dir()
    for link, cols in by_link.items():
        path = os.path.join(folder, _link_key(cols) + ".npz")
        if cache and os.path.isfile(path):
            try:
                with np.load(path) as z:
                    rep = {k: float(z["report"][i]) for i, k in enumerate(("count", "coverage", "volume_excess",
                                                                            "protrusion"))}
                    rep["count"] = int(rep["count"])
                    out[link] = (z["spheres"].copy(), rep)
                    continue
            except Exception:  # noqa: BLE001 - a damaged cache entry is refitted
                pass
        pieces, exact, samples = link_pieces(cols)
        S = fit_link(pieces, exact, samples)
        rep = sphere_report(S, samples)
        out[link] = (S, rep)
        if cache:
            try:
                os.makedirs(folder, exist_ok=True)
                tmp = path + f".{os.getpid()}.tmp.npz"
                np.savez(tmp, spheres=S, report=np.array([rep[k] for k in ("count", "coverage", "volume_excess",
                                                                            "protrusion")]))
                os.replace(tmp, path)
            except OSError:
                pass
    return out
