"""Independent references for the collision tests and bench: Pinocchio + coal on the same URDF meshes and
obstacles (no kinchain code on the geometry path), and a brute-force coal loop over every checked pair
for robots Pinocchio cannot load (the primitive stand-ins).

Pinocchio reads meshes through assimp, which misreads MotionBenchMaker's ``link6.obj`` (a multi-material
OBJ: only 182 of its 1,308 triangles come out as in the file, the surface area 0.37 m^2 instead of
0.099 m^2). The reference therefore replaces every mesh geometry by the same file read with trimesh
(vertices and faces straight from the file); placements, pairs and the collision loop stay Pinocchio's.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

MBM = pathlib.Path(__file__).resolve().parent / "data" / "mbm" / "panda"
SCENARIOS = ("box", "table_pick", "bookshelf_small")


def mbm_robot():
    import warnings

    from kinchain import load_robot

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # the MBM files ship no visual meshes
        return load_robot(MBM / "panda.urdf", tip="panda_hand", package_dirs=[MBM])


def mbm_problem(scenario: str, index: int = 0) -> dict:
    return json.loads((MBM / f"{scenario}.json").read_text())["problems"][index]


def _coal_shape(coal, ob):
    if ob["type"] == "box":
        return coal.Box(*ob["dimensions"])
    if ob["type"] == "sphere":
        return coal.Sphere(ob["dimensions"][0])
    return coal.Cylinder(ob["dimensions"][1], ob["dimensions"][0])   # MBM: [height, radius]


def _trimesh_bvh(coal, path, scale):
    import trimesh

    mesh = trimesh.load(path, force="mesh", process=False)
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(mesh.faces), len(mesh.vertices))
    m.addVertices(np.asarray(mesh.vertices, dtype=float) * scale)
    m.addTriangles(np.asarray(mesh.faces, dtype=np.int64))
    m.endModel()
    return m


class PinocchioScene:
    """Pinocchio model + geometry of the MBM Panda with a problem's obstacles and `pairs` as collision pairs."""

    def __init__(self, problem, pairs):
        import coal
        import pinocchio as pin

        path = str(MBM / "panda.urdf")
        self.model = pin.buildModelFromUrdf(path)
        self.geom = pin.buildGeomFromUrdf(self.model, path, pin.GeometryType.COLLISION, package_dirs=[str(MBM)])
        for go in self.geom.geometryObjects:
            if go.meshPath:
                go.geometry = _trimesh_bvh(coal, go.meshPath, np.asarray(go.meshScale))
        link_of = {}
        for i, go in enumerate(self.geom.geometryObjects):
            link_of.setdefault(self.model.frames[go.parentFrame].name, []).append(i)
        for ob in problem["obstacles"]:
            x, y, z, w = ob["orientation_xyzw"]
            M = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(ob["position"], dtype=float))
            link_of[ob["id"]] = [self.geom.addGeometryObject(pin.GeometryObject(ob["id"], 0, 0, M,
                                                                                 _coal_shape(coal, ob)))]
        for a, b in pairs:
            for i in link_of[a]:
                for j in link_of[b]:
                    self.geom.addCollisionPair(pin.CollisionPair(i, j))
        self.data, self.gdata = self.model.createData(), pin.GeometryData(self.geom)
        self.pin = pin

    def collides(self, q) -> bool:
        return bool(self.pin.computeCollisions(self.model, self.data, self.geom, self.gdata, np.asarray(q), True))

    def many(self, Q) -> np.ndarray:
        return np.array([self.collides(q) for q in Q])


def scene_pairs(scene):
    """Every pair a scene checks: its self pairs and each link against each obstacle."""
    return list(scene.self_pairs) + [(k, o) for o in scene.names for k in scene.links
                                     if not scene.allowed.disabled(k, o)]


def brute_force(scene, Q) -> np.ndarray:
    """coal on every checked pair (no sphere broad phase): True where something collides."""
    import coal

    from kinchain.collision._exact import ExactModel

    ex = ExactModel(scene)
    req = coal.CollisionRequest()
    pairs = scene_pairs(scene)
    F = np.asarray(scene.robot.fk_all(Q)).reshape(len(Q), -1, 4, 4)
    out = np.zeros(len(Q), dtype=bool)
    for i in range(len(Q)):
        placed = {}
        for a, b in pairs:
            A = placed.setdefault(a, ex._placed(F[i], a))
            B = placed.setdefault(b, ex._placed(F[i], b))
            if any(coal.collide(ga, ta, gb, tb, req, coal.CollisionResult()) for ga, ta in A for gb, tb in B):
                out[i] = True
                break
    return out
