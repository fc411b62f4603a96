"""Import direction (docs/architecture.md's layer table, docs/design.md) and a light `import kinchain`."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "kinchain"

# module -> layer; a module may import only kinchain modules of a strictly lower layer
# (or a private `_module` of its own package, e.g. cli/fk.py -> cli/_common.py)
LAYERS = {
    "kinchain._checks": 0,
    "kinchain.so3": 1,
    "kinchain.se3": 2,
    "kinchain.frames": 3,
    "kinchain.robot.link": 3,
    "kinchain.robot.chain": 3,
    "kinchain.robot._jit": 3,
    "kinchain.robot.visual": 3,
    "kinchain.robot.collision_geometry": 4,   # Collision shares Visual's field checks
    "kinchain.robot.fk": 4,
    "kinchain.robot.dh": 4,   # DH tables from a chain (works on Chain, returns Link rows)
    "kinchain.robot._kernels": 4,
    "kinchain.robot._jac_kernels": 4,   # Jacobian kernels; ik/_lm_kernels calls them (cache stamp: _jit depends)
    "kinchain.robot.jacobian": 5,
    # the IK family above the model (robot/: chain, FK, Jacobian) and below the SerialRobot facade, which
    # delegates its ik/ik_all/ik_path downward to it
    "kinchain.ik._subproblems": 5,  # closed forms by concern: NumPy subproblems,
    "kinchain.ik._families": 5,     # family detection from the chain's screw geometry,
    "kinchain.ik._plans": 5,        # plans packed for the kernels / solved on NumPy,
    "kinchain.ik._analytic_kernels": 5,
    "kinchain.ik._sweep_kernels": 5,  # robot.ik's 7-joint sweep kernel, on _analytic_kernels' helpers
    "kinchain.ik.analytic": 5,      # ik_all and IKSolutions,
    "kinchain.ik._pick": 6,         # the nearest-solution pick, the 7-joint sweep and robot.ik's closed-form
    "kinchain.ik._sweep": 6,        # half (all three call ik_all)
    "kinchain.ik._nearest": 6,
    "kinchain.ik._scalar": 6,       # _nearest's NumPy tier: the analytic kernels' source on plain floats
    "kinchain.ik._lm_kernels": 5,
    "kinchain.ik.numerical": 6,     # robot.ik: closed form first (_nearest), then the LM solver
    "kinchain.ik": 6,               # the package (__init__ re-exports its own modules)
    "kinchain.robot.symbolic": 4,
    "kinchain.symbolic": 5,   # re-export of robot.symbolic under its public name
    "kinchain.robot.serial": 7,
    "kinchain.io": 8,         # file formats: io/tables.py (DH tables), io/urdf.py, private _xacro, _xml, ...
    "kinchain.models": 8,
    "kinchain.io._limits": 9,  # MoveIt joint_limits.yaml -> robot.with_limits (errors: io.tables' RobotFileError)
    "kinchain._traj_kernels": 9,
    "kinchain.traj": 9,
    "kinchain._timing": 9,        # time_optimal's paths, time laws and evaluator (traj imports it lazily)
    "kinchain._topp_kernels": 4,  # its compiled reachability kernel (numpy + robot._jit only)
    "kinchain.workspace": 9,
    "kinchain.collision": 9.9,  # the package: Scene, allowed_collisions, SRDF; private sphere fit, kernels, coal
    "kinchain.collision.srdf": 9.1,     # AllowedCollisions, read_srdf
    "kinchain.collision.scene": 9.2,    # Scene (robot + obstacles + allowed pairs)
    "kinchain.collision.allowed": 9.3,  # allowed_collisions samples a Scene
    "kinchain.plan": 10,      # collision-free IK and motion planning on a collision.Scene
    "kinchain.plot": 10,
    "kinchain.view": 10,
    "kinchain.cli": 11,
}
# Deliberate upward imports, each inside a method and named here: SerialRobot's thin
# conveniences that the public API and issues ask for (robot.save / from_dh_table / to_urdf -> io,
# robot.plot -> plot, robot.follow -> traj; robot.ik/ik_all/ik_path -> kinchain.ik and
# from_chain_dh -> robot.dh are downward anyway).
ALLOWED_UPWARD = {
    ("kinchain.robot.serial", "kinchain.io"),
    ("kinchain.robot.serial", "kinchain.plot"),
    ("kinchain.robot.serial", "kinchain.traj"),
}
HEAVY = ("matplotlib", "sympy", "scipy", "numba", "yaml", "tqdm", "PIL", "xacro", "meshcat", "playwright", "IPython",
         "dask", "distributed",
         "trimesh", "coal", "pinocchio")


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _layer(mod: str) -> int | None:
    best = None
    for name, layer in LAYERS.items():
        if mod == name or mod.startswith(name + ".") or mod.startswith(name + "_"):
            if best is None or len(name) > len(best[0]):
                best = (name, layer)
    return None if best is None else best[1]


def _imports(path: pathlib.Path, modname: str):
    tree = ast.parse(path.read_text(), filename=str(path))
    pkg = modname if path.name == "__init__.py" else modname.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join(parts + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                yield (full if _layer(full) is not None else base), node


def _top_level(node, tree_body) -> bool:
    return node in tree_body


def test_imports_point_down():
    bad = []
    for path in SRC.rglob("*.py"):
        mod = _module_name(path)
        own = _layer(mod)
        if own is None:
            continue
        for target, _ in _imports(path, mod):
            if not target.startswith("kinchain") or target in ("kinchain", mod):
                continue
            lay = _layer(target)
            pkg = mod.rsplit(".", 1)[0]
            allowed = target.startswith(pkg + "._") or any(
                mod == a and (target == b or target.startswith(b + ".")) for a, b in ALLOWED_UPWARD)
            if lay is not None and lay >= own and not target.startswith(mod) and not allowed:
                bad.append(f"{mod} (layer {own}) imports {target} (layer {lay})")
    assert not bad, "imports pointing up or sideways:\n" + "\n".join(bad)


def test_heavy_libraries_not_imported_at_module_top():
    bad = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in tree.body:
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            for n in names:
                if n.split(".")[0] in HEAVY:
                    bad.append(f"{path.relative_to(SRC)}: import {n}")
    assert not bad, "heavy imports at module top:\n" + "\n".join(bad)


@pytest.mark.parametrize("stmt", ["import kinchain", "import kinchain, kinchain.se3, kinchain.so3"])
def test_import_kinchain_is_light(stmt):
    code = (f"{stmt}; import sys; "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"`{stmt}` loaded {out.stdout.strip()}"
