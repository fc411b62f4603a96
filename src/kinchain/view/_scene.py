"""The page's collision scene: what `view.html(robot, scene=...)` adds to the JSON blob (read by scene.js).

The sphere model travels as the scene's kernel model (the arrays `kinchain.collision`'s
compiled check reads: spheres per link in the frame it moves with, radii with the padding,
obstacle rows, checked pairs, the distance tables of close link pairs), so the page checks
exactly what ``scene.in_collision`` checks.
Obstacles are drawn from their rows (primitives, point clouds) or their triangles (meshes);
the robot's collision geometry from ``robot.collisions``, like its visuals.
"""

from __future__ import annotations

import base64

import numpy as np

from ._page import mesh_payload, rows16

__all__ = ["scene_data"]


def _same_robot(scene, robot) -> None:
    other = scene.robot
    if other is robot:
        return
    q = np.array(robot.configs.get("home", np.zeros(robot.n)), dtype=float)
    if other.n != robot.n or not np.allclose(other.fk_all(q), robot.fk_all(q), rtol=0, atol=1e-12):
        raise ValueError(f"`scene` was built for {other.name or 'another robot'} ({other.n} joints), "
                         f"not for {robot.name or 'this robot'} ({robot.n} joints).")


def _collisions(robot) -> list:
    out = []
    last = robot.chain.n_motions
    for c in getattr(robot, "collisions", ()):
        mesh = mesh_payload(c)
        if c.geometry == "mesh" and mesh is None:
            continue                 # unresolved or unsupported mesh file: its spheres still show
        out.append({"link": c.link, "frame": last if c.frame == -1 else int(c.frame), "T": rows16(c.T_frame_collision),
                    "geometry": c.geometry, "size": [float(s) for s in c.size], "mesh": mesh})
    return out


def _triangles(scene, name):
    """Flat (3 * 3 * faces) vertex list of a mesh obstacle in its own frame, or None."""
    ob = getattr(scene, "_obstacles", {}).get(name)
    mesh = getattr(ob, "mesh", None)
    if mesh is None:
        return None
    V, F = (np.asarray(a) for a in mesh)
    return [float(x) for x in V[F].reshape(-1)]


def scene_data(scene, robot) -> dict:
    """The ``scene`` entry of the page's JSON blob (see scene.js)."""
    _same_robot(scene, robot)
    model = scene._kernel_model()
    sph, lstart, lframe, obs, pairs, lomask = model[4], model[5], model[6], model[8], model[9], model[10]
    ptab, trec, tval = (model[11], model[12], model[13]) if len(model) > 11 else \
        (np.full(len(pairs), -1), np.zeros((0, 12)), np.zeros(0))
    row_names = scene._obstacle_of_row()
    described = scene.to_dict()
    drawn = []
    for ob in described["obstacles"]:
        name = ob["name"]
        entry = {"name": name, "type": ob["type"], "pose": rows16(ob["pose"]),
                 "rows": [i for i, nm in enumerate(row_names) if nm == name]}
        if ob["type"] == "mesh":
            entry["triangles"] = _triangles(scene, name)
        drawn.append(entry)
    return {
        "links": list(scene.links), "linkFrame": [int(f) for f in lframe], "lstart": [int(s) for s in lstart],
        "spheres": np.asarray(sph, dtype=float).tolist(), "obs": np.asarray(obs, dtype=float).tolist(),
        "obsName": list(row_names), "pairs": np.asarray(pairs, dtype=int).tolist(),
        "lomask": np.asarray(lomask, dtype=int).tolist(), "padding": float(described.get("padding", 0.0)),
        "drawn": drawn, "collisions": _collisions(robot),
        # distance tables of link pairs one or two joints apart (exact values, packed: ~10^5 numbers)
        "ptab": [int(x) for x in ptab], "trec": np.asarray(trec, dtype=float).tolist(),
        "tval": base64.b64encode(np.ascontiguousarray(tval, dtype="<f8").tobytes()).decode("ascii"),
    }
