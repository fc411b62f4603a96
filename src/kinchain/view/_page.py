"""What the page is made of: the JSON blob (compiled chain, names, limits, trajectory, visuals) and the assets.

Nothing here imports a renderer: the meshcat bundle is located with
`importlib.util.find_spec` (importing meshcat would pull zmq, tornado and
IPython) and read as text into the page.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import math
import os
import pathlib
import re

import numpy as np

__all__ = ["mesh_payload", "page_data", "render", "renderer_files", "rows16"]

HERE = pathlib.Path(__file__).resolve().parent
MESH_FORMATS = {".stl": "stl", ".obj": "obj", ".dae": "dae"}
IK_TOL_POS = 1e-9      # relative to chain.length_scale, as robot.ik's default tol_pos
IK_TOL_ROT = 1e-9      # rad, as robot.ik's default tol_rot


def renderer_files() -> tuple[pathlib.Path, pathlib.Path]:
    """The meshcat viewer bundle and its licence file, located without importing meshcat."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("kinchain.view needs the meshcat viewer bundle, which is not installed: "
                                  "pip install 'kinchain[view]'.", name="meshcat")
    dist = pathlib.Path(next(iter(spec.submodule_search_locations))) / "viewer" / "dist"
    bundle, licence = dist / "main.min.js", dist / "main.min.js.LICENSE.txt"
    if not bundle.is_file():
        raise ModuleNotFoundError(f"the meshcat package has no viewer bundle at {bundle}; reinstall it: "
                                  "pip install --force-reinstall 'kinchain[view]'.", name="meshcat")
    return bundle, licence


def rows16(M) -> list:
    """A (4, 4) matrix as 16 row-major floats (json writes repr: 17 significant digits)."""
    return [float(x) for x in np.asarray(M, dtype=float).reshape(-1)]


def _finite_or_none(x: float):
    return float(x) if math.isfinite(x) else None


def reach(robot) -> float:
    """Upper bound of the base-to-tool distance (as plot's), the page's length scale."""
    ch = robot.chain
    lengths = (np.linalg.norm(ch.pre[:, :3, 3], axis=-1).sum() + np.linalg.norm(ch.post[:, :3, 3], axis=-1).sum()
               + np.linalg.norm(ch.tool[:3, 3]) + np.abs(ch.qoffset[ch.prismatic]).sum())
    lim = np.abs(robot.qlim[~robot.revolute])
    lengths += lim[np.isfinite(lim)].max(initial=0.0) * lim.shape[0]
    return float(lengths) if lengths > 0 else 1.0


def slider_ranges(robot, size: float) -> np.ndarray:
    """qlim rows; unlimited revolute -> [-pi, pi], unlimited prismatic -> [-size, size] (as plot.teach)."""
    lim = np.array(robot.qlim, dtype=float)
    default = np.where(robot.revolute[:, None], [[-np.pi, np.pi]], [[-size, size]])
    return np.where(np.isfinite(lim), lim, default)


def _chain(ch) -> dict:
    return {"base": rows16(ch.base), "tool": rows16(ch.tool), "pre": [rows16(M) for M in ch.pre],
            "post": [rows16(M) for M in ch.post], "axis": ch.axis.tolist(), "prismatic": ch.prismatic.tolist(),
            "qoffset": ch.qoffset.tolist(), "coupling": None if ch.coupling is None else ch.coupling.tolist()}


def _num(x: float) -> str:
    return f"{x:.6g}" if x != 0 else "0"


def _dh_table(robot) -> dict | None:
    links = robot.links
    if not links:
        return None
    unit = robot.unit
    rows = []
    for i, lk in enumerate(links):
        rows.append([str(i + 1), robot.joint_names[i], lk.joint, _num(lk.a), _num(math.degrees(lk.alpha)),
                     _num(lk.d), _num(math.degrees(lk.theta)),
                     _num(math.degrees(lk.offset) if lk.joint == "revolute" else lk.offset)])
    return {"convention": robot.convention,
            "header": ["i", "name", "joint", f"a [{unit}]", "alpha [deg]", f"d [{unit}]", "theta [deg]", "offset"],
            "rows": rows}


def mesh_payload(v) -> dict | None:
    """A mesh file of a `Visual` or `Collision`, inlined for the page (None: a primitive, or not drawable)."""
    if v.geometry != "mesh" or not v.mesh_found or not v.mesh:
        return None
    fmt = MESH_FORMATS.get(os.path.splitext(v.mesh)[1].lower())
    if fmt is None:
        return None
    raw = pathlib.Path(v.mesh).read_bytes()
    if fmt == "stl":
        return {"format": fmt, "base64": base64.b64encode(raw).decode("ascii")}
    return {"format": fmt, "text": raw.decode("utf-8", errors="replace")}


def _visuals(robot) -> list:
    out = []
    last = robot.chain.n_motions
    for v in getattr(robot, "visuals", ()):
        frame = last if v.frame == -1 else int(v.frame)
        mesh = mesh_payload(v)
        if v.geometry == "mesh" and mesh is None:
            continue   # unresolved or unsupported mesh: the stick figure stays visible (see page_data)
        out.append({"link": v.link, "name": v.name, "frame": frame, "T": rows16(v.T_frame_visual),
                    "geometry": v.geometry, "size": [float(s) for s in v.size],
                    "rgba": None if v.rgba is None else [float(c) for c in v.rgba], "mesh": mesh})
    return out


def page_data(robot, q: np.ndarray, trajectory: dict | None, scene=None) -> dict:
    """The JSON blob the page's scripts read (`kinchain.js`; `scene.js` its ``scene`` entry)."""
    size = reach(robot)
    visuals = _visuals(robot)
    n_declared = len(getattr(robot, "visuals", ()))
    return {
        "name": robot.name, "unit": robot.unit, "n": robot.n, "jointNames": list(robot.joint_names),
        "revolute": [bool(r) for r in robot.revolute],
        "qlim": [[_finite_or_none(lo), _finite_or_none(hi)] for lo, hi in robot.qlim],
        "range": slider_ranges(robot, size).tolist(),
        "q": [float(x) for x in q],
        "configs": {k: [float(x) for x in v] for k, v in robot.configs.items()},
        "chain": _chain(robot.chain), "reach": size, "lengthScale": robot.chain.length_scale,
        "dh": _dh_table(robot), "visuals": visuals,
        "stick": not visuals or len(visuals) < n_declared,
        "trajectory": trajectory,
        "ik": {"tolPos": IK_TOL_POS, "tolRot": IK_TOL_ROT, "freeJoint": _free_joint(robot)},
        "scene": None if scene is None else _scene_data(scene, robot),
    }


def _free_joint(robot):
    """The joint the page's solution list holds at its current value on a 7-joint arm: `ik_all`'s
    (q7 on the Panda, q3 on SRS arms), the last joint where there is no closed form; None otherwise."""
    if robot.n != 7:
        return None
    from ..ik import analytic

    try:
        return analytic.default_free_joint(robot.chain)
    except NotImplementedError:
        return robot.n - 1


def _scene_data(scene, robot) -> dict:
    from ._scene import scene_data
    return scene_data(scene, robot)


def _script_safe(text: str) -> str:
    """Text that cannot end the <script> element it is inlined into."""
    return re.sub(r"</(script)", r"<\\/\1", text, flags=re.IGNORECASE)


def render(data: dict, title: str) -> str:
    """Fill page.html with the CSS, the renderer bundle, the data and kinchain.js."""
    import html as _html

    bundle, licence = renderer_files()
    licence_text = licence.read_text(encoding="utf-8") if licence.is_file() else ""
    blob = json.dumps(data, allow_nan=False, separators=(",", ":"))
    parts = {
        "TITLE": _html.escape(title),
        "CSS": (HERE / "kinchain.css").read_text(encoding="utf-8"),
        "RENDERER": "/* meshcat viewer bundle (MIT), inlined from the installed meshcat package.\n"
                    + licence_text.replace("*/", "* /") + "*/\n" + _script_safe(bundle.read_text(encoding="utf-8")),
        "DATA": blob.replace("<", "\\u003c"),    # JSON has "<" only inside strings: no "</script", no "<!--"
        "JS": _script_safe((HERE / "kinchain.js").read_text(encoding="utf-8")),
        # the collision scene's script only where there is a scene (pages without one stay as small)
        "SCENE": "<script>\n" + _script_safe((HERE / "scene.js").read_text(encoding="utf-8")) + "\n</script>"
                 if data.get("scene") else "",
    }
    template = (HERE / "page.html").read_text(encoding="utf-8")
    return re.sub(r"\{\{KC_([A-Z]+)\}\}", lambda m: parts[m.group(1)], template)
