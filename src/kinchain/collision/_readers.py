"""MoveIt PlanningScene YAML (``world.collision_objects``) -> obstacle adders for a `Scene`."""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from .. import se3, so3

__all__ = ["moveit_obstacles", "mbm_obstacles"]

_PRIM = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone", "box": "box", "sphere": "sphere", "cylinder": "cylinder",
         "cone": "cone", "BOX": "box", "SPHERE": "sphere", "CYLINDER": "cylinder", "CONE": "cone"}
_FRAMES = ("", "world", "/world")


def _pose(d, where) -> np.ndarray:
    if d is None:
        return np.eye(4)
    if not isinstance(d, Mapping):
        raise ValueError(f"{where}: a pose must be a mapping with position / orientation.")
    p, o = d.get("position") or {}, d.get("orientation") or {}
    try:
        pos = [float(p.get(k, 0.0)) for k in "xyz"]
        quat = [float(o.get(k, 1.0 if k == "w" else 0.0)) for k in "xyzw"]
    except (TypeError, ValueError, AttributeError):
        raise ValueError(f"{where}: position / orientation must be mappings of numbers (x, y, z[, w]).") from None
    if np.linalg.norm(quat) < 1e-9:
        raise ValueError(f"{where}: the orientation quaternion is zero.")
    return se3.from_rt(so3.from_quat(np.array(quat) / np.linalg.norm(quat), scalar_first=False), pos)


def moveit_obstacles(path_or_dict, base_frames=_FRAMES) -> list:
    """List of callables ``add(scene)``, one per primitive / mesh of every collision object."""
    src = "<dict>"
    data = path_or_dict
    if not isinstance(path_or_dict, Mapping):
        import yaml

        src = os.path.basename(os.fspath(path_or_dict))
        try:
            with open(os.fspath(path_or_dict), encoding="utf-8") as fh:
                data = yaml.safe_load(fh)
        except OSError as exc:
            raise ValueError(f"{src}: cannot read the scene: {exc.strerror}.") from None
        except yaml.YAMLError as exc:
            raise ValueError(f"{src}: malformed YAML: {str(exc).splitlines()[0]}.") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"{src}: a PlanningScene must be a mapping with world.collision_objects.")
    world = data.get("world", data)
    objects = world.get("collision_objects") if isinstance(world, Mapping) else None
    if not isinstance(objects, list):
        raise ValueError(f"{src}: no world.collision_objects list (MoveIt PlanningScene YAML).")
    adders: list = []
    for i, obj in enumerate(objects):
        if not isinstance(obj, Mapping):
            raise ValueError(f"{src}: collision_objects[{i}] must be a mapping.")
        name = str(obj.get("id") or f"object_{i}")
        where = f"{src}: object {name!r}"
        frame = str((obj.get("header") or {}).get("frame_id", "") or "")
        if frame not in base_frames:
            raise ValueError(f"{where}: header.frame_id {frame!r} is not the robot's base frame ("
                             f"use one of {', '.join(repr(f) for f in base_frames if f)}).")
        T_obj = _pose(obj.get("pose"), where)
        prims, poses = obj.get("primitives") or [], obj.get("primitive_poses") or []
        meshes, mposes = obj.get("meshes") or [], obj.get("mesh_poses") or []
        if len(poses) not in (0, len(prims)) or len(mposes) not in (0, len(meshes)):
            raise ValueError(f"{where}: primitive_poses / mesh_poses must match primitives / meshes one to one.")
        count = len(prims) + len(meshes)
        if count == 0:
            raise ValueError(f"{where}: has neither primitives nor meshes.")
        for j, prim in enumerate(prims):
            kind = _PRIM.get(prim.get("type") if isinstance(prim, Mapping) else None)
            if kind is None or kind == "cone":
                raise ValueError(f"{where}: primitive {j} type must be box, sphere or cylinder; "
                                 f"got {prim.get('type') if isinstance(prim, Mapping) else prim!r}.")
            dims = list(prim.get("dimensions") or [])
            T = T_obj @ _pose(poses[j] if poses else None, where)
            label = name if count == 1 else f"{name}/{j}"
            need = {"box": 3, "sphere": 1, "cylinder": 2}[kind]
            if len(dims) != need:
                raise ValueError(f"{where}: a {kind} needs {need} dimensions; got {dims!r}.")
            if kind == "box":
                adders.append(lambda s, n=label, T=T, d=dims: s.add_box(n, T, d))
            elif kind == "sphere":
                adders.append(lambda s, n=label, T=T, d=dims: s.add_sphere(n, T, d[0]))
            else:
                adders.append(lambda s, n=label, T=T, d=dims: s.add_cylinder(n, T, d[0], d[1]))
        for j, mesh in enumerate(meshes):
            T = T_obj @ _pose(mposes[j] if mposes else None, where)
            label = name if count == 1 else f"{name}/mesh{j}"
            if isinstance(mesh, Mapping) and "resource" in mesh:
                res = str(mesh["resource"]).removeprefix("file://")
                scale = mesh.get("scale", 1.0)
                adders.append(lambda s, n=label, T=T, r=res, sc=scale: s.add_mesh(n, T, r, sc))
                continue
            try:
                V = np.array([[float(v[k]) for k in "xyz"] for v in mesh["vertices"]])
                F = np.array([list(t["vertex_indices"]) for t in mesh["triangles"]], dtype=np.int64)
            except (KeyError, TypeError, ValueError):
                raise ValueError(f"{where}: mesh {j} needs vertices [{{x, y, z}}] and triangles "
                                 "[{vertex_indices: [i, j, k]}].") from None
            adders.append(lambda s, n=label, T=T, V=V, F=F: s.add_mesh(n, T, (V, F)))
    return adders


def mbm_obstacles(problem) -> list:
    """Callables ``add(scene)`` for the obstacles of one MotionBenchMaker problem (quaternions x, y, z, w)."""
    if not isinstance(problem, Mapping) or "obstacles" not in problem:
        raise ValueError("`problem` must be a MotionBenchMaker problem with an 'obstacles' list.")
    adders: list = []
    for i, ob in enumerate(problem["obstacles"]):
        try:
            name, kind, dims = str(ob.get("id", f"obstacle_{i}")), ob["type"], list(ob["dimensions"])
            T = se3.from_rt(so3.from_quat(ob.get("orientation_xyzw", [0, 0, 0, 1]), scalar_first=False),
                            ob["position"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"`problem` obstacle {i}: needs id, type, dimensions, position ({exc}).") from None
        if kind == "box":
            adders.append(lambda s, n=name, T=T, d=dims: s.add_box(n, T, d))
        elif kind == "sphere":
            adders.append(lambda s, n=name, T=T, d=dims: s.add_sphere(n, T, d[0]))
        elif kind == "cylinder":
            adders.append(lambda s, n=name, T=T, d=dims: s.add_cylinder(n, T, d[0], d[1]))
        else:
            raise ValueError(f"`problem` obstacle {name!r}: type must be box, sphere or cylinder; got {kind!r}.")
    return adders
