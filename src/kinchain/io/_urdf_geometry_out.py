"""`robot.visuals` and `robot.collisions` written back as ``<visual>``/``<collision>`` elements (`to_urdf`).

`to_urdf` writes one URDF link per chain frame: ``base_link`` (frame 0),
``link1`` ... ``linkm`` (the child of each joint motion) and ``tool0`` when the
tool transform is not the identity. Frame f of ``robot.fk_all`` sits at
``T_link_frame`` in its link (``link_f @ post[f - 1]``: the fixed part after a
motion is folded into the next joint's origin), so a geometry posed
``T_frame_x`` in frame f is written with origin ``T_link_frame @ T_frame_x``.
A link of the source file that sits exactly on its frame's link gives that
link its name (so a loaded URDF written out keeps ``panda_link3`` and its
``<origin>`` as written); geometry of links fixed off the chain (a hand,
fingers) is written into the link of the frame it moves with, keeping its
pose, shape, mesh, colour and name (a URDF with those links as extra leaves
would need ``tip`` to load again).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

_ATOL = 1e-12


def frame_links(chain, has_tool: bool) -> list[list[tuple[int, np.ndarray]]]:
    """Per frame f of ``fk_all``: the written links that move with it, as (link index, T_link_frame).

    The first is the default; the tip frame of a chain with a tool has two (``tool0`` and the last
    joint's child, where the source file's last arm link sits).
    """
    m = chain.n_motions
    out = [[(0, np.eye(4))]]
    out += [[(f, chain.post[f - 1])] for f in range(1, m)]
    tip = chain.post[m - 1] @ chain.tool
    out.append([(m + 1, np.eye(4)), (m, tip)] if has_tool else [(m, tip)])
    return out


def _items(robot):
    """(element tag, geometry object, T_frame_geometry) for every visual, then every collision."""
    items = [("visual", v, v.T_frame_visual) for v in robot.visuals]
    items += [("collision", c, c.T_frame_collision) for c in getattr(robot, "collisions", ())]
    return items


def place(robot, names: list[str], frames) -> tuple[list[str], list[tuple[int, np.ndarray]]]:
    """(link names, per item of `_items` its (link index, T_link_frame)).

    A source link that sits exactly on one of its frame's written links renames that link (the first
    such link wins); its geometry and every later geometry of the same source link go there.
    """
    out = list(names)
    owner: dict[int, str] = {}               # written link index -> the source link that named it
    taken = set(names) | {"world"}
    where = []
    for _, g, T in _items(robot):
        spot = frames[g.frame][0]
        for idx, T_link_frame in frames[g.frame]:
            if not np.allclose(T_link_frame @ T, g.origin, rtol=0, atol=_ATOL):
                continue
            if owner.get(idx) == g.link:
                spot = (idx, T_link_frame)
                break
            if idx not in owner and g.link not in taken:
                taken.discard(out[idx])
                out[idx], owner[idx] = g.link, g.link
                taken.add(g.link)
                spot = (idx, T_link_frame)
                break
        where.append(spot)
    return out, where


def _geometry(parent, g, scale: float, fmt) -> None:
    geo = ET.SubElement(parent, "geometry")
    size = np.asarray(g.size, dtype=np.float64) * scale      # mesh: the scale of vertices in the robot's unit
    if g.geometry == "box":
        ET.SubElement(geo, "box", size=fmt(size))
    elif g.geometry in ("cylinder", "capsule"):
        ET.SubElement(geo, g.geometry, radius=fmt(size[:1]), length=fmt(size[1:]))
    elif g.geometry == "sphere":
        ET.SubElement(geo, "sphere", radius=fmt(size[:1]))
    else:
        ET.SubElement(geo, "mesh", filename=g.mesh or "", scale=fmt(size))


def write_geometry(links: dict, robot, names: list[str], where, scale: float, fmt, rpy) -> None:
    """Append each visual and collision to its link element in `links` (name -> Element), as `place` says."""
    for k, ((tag, g, T), (idx, T_link_frame)) in enumerate(zip(_items(robot), where)):
        attrs = {} if g.name is None else {"name": g.name}
        el = ET.SubElement(links[names[idx]], tag, attrs)
        T_link = T_link_frame @ T
        ET.SubElement(el, "origin", xyz=fmt(T_link[:3, 3] * scale), rpy=fmt(rpy(T_link[:3, :3])))
        _geometry(el, g, scale, fmt)
        rgba = getattr(g, "rgba", None)
        if tag == "visual" and rgba is not None:
            mat = ET.SubElement(el, "material", name=f"kinchain_material_{k}")
            ET.SubElement(mat, "color", rgba=fmt(rgba))
