"""``robot.visuals`` and ``robot.collisions`` of a URDF robot: each ``<visual>`` / ``<collision>`` of the
links on (or hanging off) the chain.

Every link of the chain gets the chain frame it moves with (``fk_all`` index)
and its fixed pose in that frame. Links attached to the chain through joints
that are not on it (fixed ones, and moving ones such as the Panda's fingers
when the chain ends at the hand) are placed with those joints at 0, clipped
into their limits. Mesh files are only looked up, never read. A file without
any ``<collision>`` gets its visuals as collision geometry (one note in the load's warning).
"""

from __future__ import annotations

import os

import numpy as np

from .. import se3
from ..robot.chain import joint_motion
from ..robot.collision_geometry import Collision
from ..robot.visual import Visual
from ._errors import URDFError
from ._packages import resolve_uri, search_dirs
from ._xml import numbers, origin

__all__ = ["chain_visuals", "chain_geometry"]

_MOVING = ("revolute", "continuous", "prismatic")


def _chain_frames(steps, base, chain):
    """link -> (fk_all index, T_frame_link) for the links on the path."""
    placed, k, acc = [(base, 0, np.eye(4))], 0, np.eye(4)
    for j, inv in steps:
        nxt = j.parent if inv else j.child
        if j.type in _MOVING:
            k, acc = k + 1, np.eye(4)
        else:
            acc = acc @ (se3.inv(j.origin) if inv else j.origin)
        placed.append((nxt, k, acc))
    m = chain.n_motions
    first, last = se3.inv(chain.base), se3.inv(chain.tool)
    out = {}
    for link, k, T in placed:   # before motion 1: relative to the base link; after motion m: the tool
        out[link] = (k, first @ T if k == 0 else (last @ T if k == m else T))
    return out


def _off_chain(tree, steps, frames):
    """Add the links hanging off the chain, their joints at 0 clipped into the limits."""
    on_path = {j.name for j, _ in steps}
    children: dict = {}
    for j in tree.up.values():
        children.setdefault(j.parent, []).append(j)
    todo = list(frames)
    while todo:
        link = todo.pop()
        k, T = frames[link]
        moves = [(j, False) for j in children.get(link, ())]
        if link in tree.up:
            moves.append((tree.up[link], True))
        for j, inv in moves:
            other = j.parent if inv else j.child
            # a broken fixed joint with a readable origin still places its child (e.g. a fixed joint that
            # "mimics", MotionBenchMaker's Panda finger): only the origin of a fixed joint matters
            if j.name in on_path or other in frames or j.origin is None or (j.broken is not None
                                                                            and j.type != "fixed"):
                continue
            M = np.eye(4)
            if j.type in _MOVING:
                M = joint_motion(j.axis, j.type == "prismatic", np.clip(0.0, j.lower, j.upper))
            step = j.origin @ M
            frames[other] = (k, T @ (se3.inv(step) if inv else step))
            todo.append(other)


def _materials(root, src):
    out = {}
    for el in root.findall("material"):
        color = el.find("color")
        if el.get("name") and color is not None:
            try:
                out[el.get("name")] = tuple(numbers(color, "rgba", 4, (1, 1, 1, 1), src, "material"))
            except URDFError:
                pass
    return out


def _geometry(vis, src, where):
    """(geometry, size, mesh URI or None) of a <visual> or <collision>; URDFError when unreadable."""
    geo = vis.find("geometry")
    shape = None if geo is None else next((c for c in geo if isinstance(c.tag, str)), None)
    if shape is None:
        raise URDFError(f"{src}: {where}: <{vis.tag}> has no <geometry>.")
    kind = shape.tag
    if kind == "capsule" and vis.tag == "collision":   # Gazebo/Drake/Bullet extension: radius, length (cylinder part)
        return "capsule", (float(numbers(shape, "radius", 1, None, src, where)[0]),
                           float(numbers(shape, "length", 1, None, src, where)[0])), None
    if kind == "box":
        return "box", tuple(numbers(shape, "size", 3, None, src, where)), None
    if kind == "cylinder":
        return "cylinder", (float(numbers(shape, "radius", 1, None, src, where)[0]),
                            float(numbers(shape, "length", 1, None, src, where)[0])), None
    if kind == "sphere":
        return "sphere", (float(numbers(shape, "radius", 1, None, src, where)[0]),), None
    if kind == "mesh":
        uri = shape.get("filename")
        if not uri:
            raise URDFError(f"{src}: {where}: <mesh> has no filename.")
        raw = (shape.get("scale") or "1 1 1").split()
        scale = numbers(shape, "scale", 3, (1.0, 1.0, 1.0), src, where) if len(raw) != 1 else [float(raw[0])] * 3
        return "mesh", tuple(float(v) for v in scale), uri
    extra = ", capsule" if vis.tag == "collision" else ""
    raise URDFError(f"{src}: {where}: geometry <{kind}> is not box, cylinder, sphere{extra} or mesh.")


def _rgba(vis, materials, src, where):
    mat = vis.find("material")
    if mat is None:
        return None
    color = mat.find("color")
    if color is not None:
        return tuple(float(v) for v in numbers(color, "rgba", 4, None, src, where))
    return materials.get(mat.get("name"))


def chain_visuals(root, tree, steps, base, chain, src, base_dir, package_dirs):
    """(visuals, missing mesh URIs); unreadable <visual>s go into ``tree.notes``."""
    visuals, _, missing = chain_geometry(root, tree, steps, base, chain, src, base_dir, package_dirs)
    return visuals, missing


def chain_geometry(root, tree, steps, base, chain, src, base_dir, package_dirs):
    """(visuals, collisions, missing mesh URIs); unreadable elements go into ``tree.notes``.

    Without any ``<collision>`` element on the placed links, the collisions are the visuals
    (and ``tree.notes`` says so once).
    """
    frames = _chain_frames(steps, base, chain)
    _off_chain(tree, steps, frames)
    materials = _materials(root, src)
    dirs = search_dirs(package_dirs)
    out: dict = {"visual": [], "collision": []}
    missing: list = []
    placed = [(link, el) for link, el in tree.links.items() if link in frames]
    has_collision = any(el.find("collision") is not None for _, el in placed)
    for tag in ("visual", "collision") if has_collision else ("visual",):
        for link, el in placed:
            k, T_frame_link = frames[link]
            for i, vis in enumerate(el.findall(tag)):
                where = f"link {link!r}"
                try:
                    T_link_el = origin(vis, src, where)
                    geometry, size, uri = _geometry(vis, src, where)
                    rgba = _rgba(vis, materials, src, where) if tag == "visual" else None
                except URDFError as exc:
                    msg = str(exc)[len(src) + 2:].split(": ", 1)[-1].rstrip(".")
                    tree.notes[f"link {link!r} <{tag}> {i + 1}"] = f"link {link!r} <{tag}> {i + 1}: {msg}, ignored"
                    continue
                mesh, found = None, False
                if uri is not None:
                    path = resolve_uri(uri, base_dir, dirs)
                    found = path is not None and os.path.isfile(path)
                    mesh = path if found else uri
                    if not found and uri not in missing:
                        missing.append(uri)
                common = dict(link=link, frame=k, origin=T_link_el, geometry=geometry, size=size, mesh=mesh,
                              mesh_found=found, name=vis.get("name"))
                out[tag].append(Visual(T_frame_visual=T_frame_link @ T_link_el, rgba=rgba, **common)
                                if tag == "visual" else Collision(T_frame_collision=T_frame_link @ T_link_el,
                                                                  **common))
    collisions = out["collision"]
    if not has_collision and out["visual"]:
        collisions = [Collision(link=v.link, frame=v.frame, T_frame_collision=v.T_frame_visual, origin=v.origin,
                                geometry=v.geometry, size=v.size, mesh=v.mesh, mesh_found=v.mesh_found, name=v.name)
                      for v in out["visual"]]
        tree.notes["<collision>"] = "no <collision> elements: robot.collisions are the <visual> geometry"
    return out["visual"], _with_parents(tree, collisions), missing


def _with_parents(tree, collisions):
    """Each Collision with ``parent`` = its nearest URDF ancestor that has collision geometry too."""
    import dataclasses

    having = {c.link for c in collisions}
    out = []
    for c in collisions:
        link, seen = c.link, {c.link}
        parent = None
        while link in tree.up:
            link = tree.up[link].parent
            if link in seen:
                break
            seen.add(link)
            if link in having:
                parent = link
                break
        out.append(dataclasses.replace(c, parent=parent))
    return out
