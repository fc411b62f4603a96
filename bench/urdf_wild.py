"""Every URDF of the test data and every wild class: does kinchain load the chain, what does it warn, is FK right?

Run: ``.venv/bin/python bench/urdf_wild.py [--samples 200]``. For each file and chain it prints
whether kinchain loads it with the default tip and with the tip given, the warning it gives
(at most one per load), and the largest difference of ``robot.fk(q)`` over random q from two
independent evaluations: Pinocchio (``pip install pin``, when installed; its own URDF parser)
and a plain walk of the XML with ElementTree and scipy rotations (written here, sharing no
code with kinchain). Not a speed benchmark: the numbers are errors, not times.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _util import print_table  # noqa: E402

from kinchain import load_robot  # noqa: E402
from kinchain.io import expand_xacro  # noqa: E402

DATA = pathlib.Path(__file__).resolve().parents[1] / "tests" / "data" / "urdf"
PKGS = [DATA / "xacro" / "parts"]
CASES = [  # (file, base, tip given) ; the default tip is tried too
    ("panda.urdf", None, "panda_link8"), ("panda.urdf", None, "panda_hand_tcp"),
    ("panda.urdf", None, "panda_rightfinger"), ("ur5_robot.urdf", "base", "tool0"), ("ur5_robot.urdf", None, "ee_link"),
    ("ur10_robot.urdf", "base", "tool0"), ("double_pendulum.urdf", None, None), ("kuka_iiwa.urdf", None, None),
    ("xacro/arm_expanded.urdf", None, None), ("xacro/arm_description/urdf/arm.urdf.xacro", None, None),
    ("wild/clean.urdf", None, None), ("wild/fixed_mimic.urdf", None, "tool0"),
    ("wild/mimic_missing.urdf", None, "tool0"),
    ("wild/gazebo_prefix.urdf", None, None), ("wild/swapped_limits.urdf", None, "tool0"),
    ("wild/xacro_leftover.urdf", None, None), ("wild/namespace_whitespace.urdf", None, None),
    ("wild/industrial.urdf", None, None),
]
DEFAULT_TIP = {"industrial": "tool0"}   # files whose default tip is not their only leaf
CLASSES = {"fixed_mimic": "1 fixed+mimic", "mimic_missing": "2 mimic of missing joint",
           "gazebo_prefix": "3 undeclared prefix", "swapped_limits": "4 lower > upper",
           "xacro_leftover": "5 leftover xacro", "namespace_whitespace": "6 xmlns + whitespace",
           "industrial": "7 ROS-Industrial base leaf"}


def _text(path):
    if path.name.endswith(".xacro"):
        return expand_xacro(path, {"prefix": "left_", "reach": "0.5"}, PKGS)
    return path.read_text()


def _load(path, base, tip):
    """(robot or None, note): kinchain's result and its one warning / error, shortened."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            robot = load_robot(path, base=base, tip=tip, package_dirs=PKGS,
                               xacro_args={"prefix": "left_", "reach": "0.5"} if path.name.endswith(".xacro") else None)
        except Exception as exc:  # noqa: BLE001 - reported in the table
            return None, f"{type(exc).__name__}: {str(exc)[:70]}"
    notes = [str(w.message).split(": ", 1)[-1] for w in caught if issubclass(w.category, UserWarning)]
    return robot, (f"{len(notes)}: " + notes[0][:70]) if notes else "0"


def _plain(text):
    """The XML without element prefixes (<sensor:camera> -> <camera>, undeclared ones ElementTree refuses)."""
    text = re.sub(r'\sxmlns="[^"]*"', "", text)       # and without a default namespace
    return re.sub(r"<(/?)[A-Za-z_][\w.-]*:", r"<\1", text).lstrip()


def _pose(el):
    org = el.find("origin")
    T = np.eye(4)
    if org is not None:
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in org.get("rpy", "0 0 0").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in org.get("xyz", "0 0 0").split()]
    return T


def _walk_fk(text, base, tip, values):
    """T_base_tip by walking the XML (own evaluator): joint name -> value (mimic applied here)."""
    root = ET.fromstring(_plain(text))
    strip = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    joints = [j for j in root.iter(strip + "joint") if j.find(strip + "child") is not None]
    up = {j.find(strip + "child").get("link"): j for j in joints if j.get("type")}
    by_name = {j.get("name"): j for j in joints}

    def value(j):
        mim = j.find(strip + "mimic")
        if mim is not None and mim.get("joint") in by_name and j.get("type") != "fixed":
            return float(mim.get("multiplier", 1)) * value(by_name[mim.get("joint")]) + float(mim.get("offset", 0))
        return values.get(j.get("name"), 0.0)

    def pose(link):
        T = np.eye(4)
        while link in up:
            j = up[link]
            M = np.eye(4)
            ax = j.find(strip + "axis")
            axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
            axis /= np.linalg.norm(axis)
            if j.get("type") in ("revolute", "continuous"):
                M[:3, :3] = Rotation.from_rotvec(value(j) * axis).as_matrix()
            elif j.get("type") == "prismatic":
                M[:3, 3] = value(j) * axis
            T = _pose(j) @ M @ T
            link = j.find(strip + "parent").get("link")
        return T

    return np.linalg.inv(pose(base)) @ pose(tip)


def _pin_fk(text, base, tip, values, mimic):
    import pinocchio as pin

    model = pin.buildModelFromXML(text)
    data = model.createData()
    q = pin.neutral(model)
    for i in range(1, model.njoints):
        name, jm = model.names[i], model.joints[i]
        v = values.get(name, 0.0)
        if name in mimic and mimic[name][0] in values:
            v = mimic[name][1] * values[mimic[name][0]] + mimic[name][2]
        if jm.nq == 2:              # continuous joints: (cos, sin)
            q[jm.idx_q:jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        elif jm.nq == 1:
            q[jm.idx_q] = v
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    T = [data.oMf[model.getFrameId(link)].homogeneous for link in (base, tip)]
    return np.linalg.inv(T[0]) @ T[1]


def _ends(text, base, tip):
    """Base and tip links (the only leaf when `tip` is None) and the mimic table, read from the XML."""
    root = ET.fromstring(_plain(text))
    strip = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    joints = [j for j in root.iter(strip + "joint") if j.find(strip + "child") is not None]
    children = {j.find(strip + "child").get("link") for j in joints}
    parents = {j.find(strip + "parent").get("link") for j in joints}
    links = [lk.get("name") for lk in root.findall(strip + "link")]
    base = base or next(lk for lk in links if lk not in children)
    tip = tip or next(lk for lk in links if lk not in parents)
    mimic = {}
    for j in joints:
        m = j.find(strip + "mimic")
        if m is not None:
            mimic[j.get("name")] = (m.get("joint"), float(m.get("multiplier", 1)), float(m.get("offset", 0)))
    return base, tip, mimic


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    args = ap.parse_args()
    try:
        import pinocchio as pin
        pin_version = pin.__version__
    except ImportError:
        pin_version = None
    print(f"Pinocchio: {pin_version or 'not installed (pip install pin)'}; {args.samples} random q per chain")
    rows = []
    rng = np.random.default_rng(0)
    for fname, base, tip in CASES:
        path = DATA / fname
        default, _ = _load(path, base, None)
        robot, note = _load(path, base, tip)
        stem = pathlib.Path(fname).name.split(".")[0]
        label = f"{fname} ({CLASSES[stem]})" if stem in CLASSES else fname
        chain = f"{base or 'root'} -> {tip or 'default'}"
        if robot is None:
            rows.append([label, chain, "no", "no", note, "-", "-"])
            continue
        text = _text(path)
        b, t, mimic = _ends(text, base, tip or DEFAULT_TIP.get(stem))
        q = robot.random_q(args.samples, rng=rng) if np.all(np.isfinite(robot.qlim)) else \
            rng.uniform(-2.0, 2.0, size=(args.samples, robot.n))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            T = robot.fk(q)
        own = max(float(np.max(np.abs(_walk_fk(text, b, t, dict(zip(robot.joint_names, row))) - Ti)))
                  for row, Ti in zip(q, T))
        if pin_version is None:
            pin_err = "-"
        else:
            try:
                err = max(float(np.max(np.abs(_pin_fk(text, b, t, dict(zip(robot.joint_names, row)), mimic) - Ti)))
                          for row, Ti in zip(q, T))
                pin_err = f"{err:.1e}"
            except Exception as exc:  # noqa: BLE001 - Pinocchio refusing a file is a result
                pin_err = f"pin refuses: {str(exc).splitlines()[0][:50]}"
        rows.append([label, chain, "yes" if default is not None else "no (several leaves)", "yes", note,
                     pin_err, f"{own:.1e}"])
    print_table("URDF files of tests/data/urdf: kinchain loads, warns, and FK against independent evaluations",
                ["file (wild class)", "chain", "default tip", "tip given", "warnings", "max |dT| vs Pinocchio",
                 "max |dT| vs XML walk"], rows)


if __name__ == "__main__":
    main()
