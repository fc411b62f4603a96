"""URDF import and export: one serial chain of a URDF file as a `SerialRobot`, and back.

`load_urdf` reads the kinematics of a URDF file (links, joints, origins,
axes, limits, mimic joints) with the standard library's XML parser and
compiles the chain from `base` to `tip` into a ``robot.chain.Chain``, so FK,
Jacobians and IK work unchanged. `to_urdf` writes any robot's chain as a
URDF; `chain_to_dh` (in ``kinchain.urdf_dh``) finds a DH table for it.
See docs/urdf.md for the rules (frames, fixed joints, mimic, limits, errors).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from . import se3
from .robot.chain import Chain
from .robot.serial import SerialRobot

__all__ = ["URDFError", "URDFNotSupportedError", "load_urdf", "from_urdf_string", "to_urdf",
           "to_urdf_string", "chain_to_dh"]

_MOVING = ("revolute", "continuous", "prismatic")
_TYPES = _MOVING + ("fixed", "floating", "planar")
_UNIT_TO_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254, "ft": 0.3048}


class URDFError(ValueError):
    """A URDF file kinchain cannot read: the message names the file and the element."""


class URDFNotSupportedError(URDFError, NotImplementedError):
    """A valid URDF feature kinchain's serial chains do not model (floating/planar joints, xacro)."""


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray          # T_parent_jointframe, (4, 4)
    axis: np.ndarray            # unit, (3,)
    lower: float
    upper: float
    mimic: tuple | None         # (master name, multiplier, offset)


# -- reading -----------------------------------------------------------------------------
def load_urdf(path, base: str | None = None, tip: str | None = None) -> SerialRobot:
    """Read the serial chain from link `base` to link `tip` of a URDF file.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.urdf`` file (xacro files must be expanded with ``xacro`` first).
    base : str, optional
        Link whose frame is the robot's base frame; default: the root link.
    tip : str, optional
        Link whose frame is the tool frame; default: the only leaf link below
        `base` (an error lists the leaves when there are several).

    Returns
    -------
    SerialRobot
        Built with `SerialRobot.from_chain`: joint names, limits (continuous
        joints unlimited) and mimic couplings from the file, unit "m",
        ``configs["home"]`` = zero clipped into the limits.

    Raises
    ------
    URDFError
        (a ValueError) for malformed XML or URDF, naming the file and element.
    URDFNotSupportedError
        (also a NotImplementedError) for floating/planar joints in the chain and xacro files.
    OSError
        When the file cannot be read.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> text = '''<robot name="pendulum">
    ...   <link name="base"/> <link name="arm"/>
    ...   <joint name="swing" type="continuous">
    ...     <parent link="base"/> <child link="arm"/>
    ...     <origin xyz="0 0 1"/> <axis xyz="0 1 0"/>
    ...   </joint>
    ... </robot>'''
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "pendulum.urdf"
    >>> _ = path.write_text(text)
    >>> robot = load_urdf(path)
    >>> robot.n, robot.joint_names, robot.name
    (1, ('swing',), 'pendulum')
    >>> robot.fk([0.0])[:3, 3]
    array([0., 0., 1.])
    """
    path = os.fspath(path)
    src = os.path.basename(path)
    if path.lower().endswith(".xacro"):
        raise URDFNotSupportedError(f"{src}: this is a xacro file; run xacro first "
                                    "(`xacro {src} > robot.urdf`) and load the .urdf.")
    with open(path, "rb") as fh:
        data = fh.read()
    return from_urdf_string(data, base=base, tip=tip, source=src)


def from_urdf_string(text: str | bytes, base: str | None = None, tip: str | None = None, *,
                     source: str = "<string>") -> SerialRobot:
    """Like `load_urdf`, for URDF text; `source` names it in error messages."""
    root = _parse_xml(text, source)
    name = root.get("name") or ""
    links, joints = _read_tree(root, source)
    steps = _select_path(links, joints, base, tip, source)
    chain, qlim, names = _compile(steps, joints, source)
    home = np.clip(np.zeros(len(names)), qlim[:, 0], qlim[:, 1])
    return SerialRobot.from_chain(chain, qlim=qlim, joint_names=names, name=name, unit="m",
                                  configs={"home": home})


def _parse_xml(text, src):
    if isinstance(text, str):
        text = text.encode("utf-8")
    if b"<!ENTITY" in text:
        raise URDFError(f"{src}: XML entity declarations (<!ENTITY>) are not accepted in URDF files.")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        if b"<xacro:" in text or b"${" in text:
            raise URDFNotSupportedError(f"{src}: looks like a xacro file; run xacro first.") from None
        raise URDFError(f"{src}: malformed XML: {exc}.") from None
    if root.tag != "robot":
        raise URDFError(f"{src}: the root element must be <robot>; got <{root.tag}>.")
    for el in root.iter():
        if isinstance(el.tag, str) and "xacro" in el.tag:
            local = el.tag.rsplit("}", 1)[-1]
            raise URDFNotSupportedError(f"{src}: <xacro:{local}> element found; this is a xacro file, "
                                        "run xacro first.")
        if any("${" in v or "$(" in v for v in el.attrib.values()):
            raise URDFNotSupportedError(f"{src}: xacro expression ('${{...}}' or '$(...)') in <{el.tag}>; "
                                        "run xacro first.")
    return root


def _numbers(el, attr, count, default, src, where, allow_inf=False):
    """`count` finite floats from a whitespace-separated attribute (default when absent)."""
    raw = None if el is None else el.get(attr)
    if raw is None:
        return np.array(default, dtype=float)
    parts = raw.split()
    try:
        vals = [float(s) for s in parts]
    except ValueError:
        vals = None
    if vals is None or len(vals) != count:
        what = "a number" if count == 1 else f"{count} numbers"
        raise URDFError(f"{src}: {where}: {el.tag} {attr} must be {what}; got {raw!r}.")
    if not all(math.isfinite(v) or (allow_inf and not math.isnan(v)) for v in vals):
        what = "a number, not NaN" if allow_inf else "finite"
        raise URDFError(f"{src}: {where}: {el.tag} {attr} must be {what}; got {raw!r}.")
    return np.array(vals)


def _origin(el, src, where):
    org = el.find("origin")
    xyz = _numbers(org, "xyz", 3, (0.0, 0.0, 0.0), src, where)
    rpy = _numbers(org, "rpy", 3, (0.0, 0.0, 0.0), src, where)
    return _rpy_xyz(rpy, xyz)


def _rpy_xyz(rpy, xyz):
    """T with R = Rz(yaw) Ry(pitch) Rx(roll) (URDF rpy: fixed axes x, then y, then z)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0]],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1]],
                     [-sp, cp * sr, cp * cr, xyz[2]],
                     [0.0, 0.0, 0.0, 1.0]])


def _read_joint(el, link_names, src):
    name = el.get("name")
    if not name:
        raise URDFError(f"{src}: a <joint> has no name attribute.")
    where = f"joint {name!r}"
    jtype = el.get("type")
    if jtype not in _TYPES:
        raise URDFError(f"{src}: {where}: type must be one of {', '.join(_TYPES)}; got {jtype!r}.")
    ends = []
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = None if sub is None else sub.get("link")
        if not link:
            raise URDFError(f"{src}: {where}: missing <{tag} link=...>.")
        if link not in link_names:
            raise URDFError(f"{src}: {where}: {tag} link {link!r} is not defined by a <link>.")
        ends.append(link)
    if ends[0] == ends[1]:
        raise URDFError(f"{src}: {where}: parent and child are the same link {ends[0]!r} (a cycle).")
    axis = _numbers(el.find("axis"), "xyz", 3, (1.0, 0.0, 0.0), src, where)
    big = float(np.max(np.abs(axis)))
    if big == 0.0:
        if jtype in _MOVING:
            raise URDFError(f"{src}: {where}: axis xyz must not be the zero vector.")
        axis, big = np.array([1.0, 0.0, 0.0]), 1.0
    axis = axis / big               # scale first: no overflow or underflow in the norm
    lower, upper = _limits(el, jtype, src, where)
    return _Joint(name, jtype, ends[0], ends[1], _origin(el, src, where), axis / np.linalg.norm(axis),
                  lower, upper, _mimic(el, jtype, src, where))


def _limits(el, jtype, src, where):
    lim = el.find("limit")
    if jtype not in ("revolute", "prismatic") or lim is None:
        return -math.inf, math.inf
    lower = float(_numbers(lim, "lower", 1, (0.0,), src, where, allow_inf=True)[0])   # "-inf": no bound
    upper = float(_numbers(lim, "upper", 1, (0.0,), src, where, allow_inf=True)[0])
    if lower > upper:
        raise URDFError(f"{src}: {where}: limit lower must be <= upper; got {lower} > {upper}.")
    if lower == upper:    # e.g. "0 0" in double_pendulum.urdf: no usable range, read as unlimited
        return -math.inf, math.inf
    return lower, upper


def _mimic(el, jtype, src, where):
    mim = el.find("mimic")
    if mim is None:
        return None
    master = mim.get("joint")
    if not master:
        raise URDFError(f"{src}: {where}: <mimic> needs a joint attribute.")
    if jtype not in _MOVING:
        raise URDFError(f"{src}: {where}: only revolute, continuous and prismatic joints can mimic; "
                        f"got type {jtype!r}.")
    mult = float(_numbers(mim, "multiplier", 1, (1.0,), src, where)[0])
    offset = float(_numbers(mim, "offset", 1, (0.0,), src, where)[0])
    return master, mult, offset


def _read_tree(root, src):
    links = []
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise URDFError(f"{src}: a <link> has no name attribute.")
        if name in links:
            raise URDFError(f"{src}: link {name!r} is defined twice.")
        links.append(name)
    if not links:
        raise URDFError(f"{src}: no <link> elements.")
    link_set = set(links)
    joints = {}
    parent_of = {}
    for el in root.findall("joint"):
        j = _read_joint(el, link_set, src)
        if j.name in joints:
            raise URDFError(f"{src}: joint {j.name!r} is defined twice.")
        if j.child in parent_of:
            raise URDFError(f"{src}: link {j.child!r} has two parents: joints "
                            f"{parent_of[j.child]!r} and {j.name!r}.")
        joints[j.name] = j
        parent_of[j.child] = j.name
    for j in joints.values():
        if j.mimic is not None and (j.mimic[0] not in joints or joints[j.mimic[0]].type not in _MOVING):
            raise URDFError(f"{src}: joint {j.name!r}: mimic joint {j.mimic[0]!r} is not a "
                            "revolute, continuous or prismatic joint of this file.")
    return links, joints


def _select_path(links, joints, base, tip, src):
    """Joint steps [(joint, inverted)] from link `base` to link `tip`."""
    up = {j.child: j for j in joints.values()}           # link -> joint to its parent
    children = {}
    for j in joints.values():
        children.setdefault(j.parent, []).append(j.child)
    roots = [lk for lk in links if lk not in up]
    if not roots:
        raise URDFError(f"{src}: every link has a parent: the joints form a cycle.")
    reached, todo = set(roots), list(roots)
    while todo:
        for c in children.get(todo.pop(), ()):
            reached.add(c)
            todo.append(c)
    if len(reached) < len(links):
        cyc = sorted(set(links) - reached)
        raise URDFError(f"{src}: joints form a cycle through link(s) {', '.join(map(repr, cyc))}.")
    for which, link in (("base", base), ("tip", tip)):
        if link is not None and link not in up and link not in roots:  # i.e. not in links
            raise URDFError(f"{src}: `{which}` link {link!r} does not exist; links: {', '.join(links)}.")
    if base is None:
        if len(roots) > 1:
            raise URDFError(f"{src}: several root links ({', '.join(roots)}); pass `base`.")
        base = roots[0]
    if tip is None:
        leaves = _leaves(base, children)
        if len(leaves) != 1:
            raise URDFError(f"{src}: link {base!r} has {len(leaves)} leaf links below it "
                            f"({', '.join(leaves)}); pass `tip` to choose one.")
        tip = leaves[0]
    chain_b, chain_t = _ancestors(base, up), _ancestors(tip, up)
    common = next((lk for lk in chain_t if lk in set(chain_b)), None)
    if common is None:
        raise URDFError(f"{src}: links {base!r} and {tip!r} are not connected by joints.")
    ups = [(up[lk], True) for lk in chain_b[:chain_b.index(common)]]
    downs = [(up[lk], False) for lk in reversed(chain_t[:chain_t.index(common)])]
    return ups + downs


def _ancestors(link, up):
    out = [link]
    while link in up:
        link = up[link].parent
        out.append(link)
    return out


def _leaves(base, children):
    out, todo = [], [base]
    while todo:
        lk = todo.pop()
        kids = children.get(lk, ())
        if not kids:
            out.append(lk)
        todo.extend(reversed(kids))
    return out


def _compile(steps, joints, src):
    """Chain, qlim (n, 2) and variable names from the joint steps."""
    for j, _ in steps:
        if j.type in ("floating", "planar"):
            raise URDFNotSupportedError(f"{src}: joint {j.name!r}: type {j.type!r} is not supported "
                                        "(kinchain chains have revolute, continuous, prismatic and fixed joints).")
    moving = [(j, inv) for j, inv in steps if j.type in _MOVING]
    if not moving:
        raise URDFError(f"{src}: no revolute, continuous or prismatic joint between the chosen base and tip.")
    masters = [_resolve_mimic(j, joints, src) for j, _ in moving]
    names = list(dict.fromkeys(m[0] for m in masters))
    m, n = len(moving), len(names)
    coupling, qoffset = np.zeros((m, n)), np.zeros(m)
    pre, post = np.tile(np.eye(4), (m, 1, 1)), np.tile(np.eye(4), (m, 1, 1))
    base, acc, k = None, np.eye(4), 0
    for j, inv in steps:
        if j.type not in _MOVING:
            acc = acc @ (se3.inv(j.origin) if inv else j.origin)
            continue
        if base is None:
            base, acc = acc, np.eye(4)
        sign = -1.0 if inv else 1.0   # going up a joint: inv(origin @ M(v)) = M(-v) @ inv(origin)
        pre[k], post[k] = (acc, se3.inv(j.origin)) if inv else (acc @ j.origin, np.eye(4))
        master, mult, off = masters[k]
        coupling[k, names.index(master)] = sign * mult
        qoffset[k] = sign * off
        acc, k = np.eye(4), k + 1
    chain = Chain(base=base, pre=pre, axis=np.array([j.axis for j, _ in moving]),
                  prismatic=np.array([j.type == "prismatic" for j, _ in moving]), qoffset=qoffset,
                  post=post, tool=acc, coupling=None if np.array_equal(coupling, np.eye(m)) else coupling)
    qlim = np.array([[joints[nm].lower, joints[nm].upper] for nm in names])
    return chain, qlim, names


def _resolve_mimic(joint, joints, src):
    """(independent joint name, multiplier, offset) with value = multiplier * q + offset."""
    mult, off, seen = 1.0, 0.0, [joint.name]
    while joint.mimic is not None:
        master, m_, o_ = joint.mimic
        mult, off = mult * m_, off + mult * o_
        if master in seen:
            raise URDFError(f"{src}: mimic joints form a cycle: {' -> '.join(seen + [master])}.")
        seen.append(master)
        joint = joints[master]
    return joint.name, mult, off


# -- writing -----------------------------------------------------------------------------
def to_urdf(robot: SerialRobot, path) -> None:
    """Write `robot`'s chain as a URDF file (lengths converted to m).

    A DH robot becomes links ``base_link``, ``link1``... and one joint per DH
    row with the row's fixed transforms as its origin; a non-identity base adds
    a root link ``world``, a non-identity tool a leaf link ``tool0``. Coupled
    joints become ``<mimic>`` joints. See `to_urdf_string` and docs/urdf.md.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from kinchain import models
    >>> arm = models.lecture_arm()                                    # mm: the URDF is in m
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "arm.urdf"
    >>> to_urdf(arm, path)
    >>> again = load_urdf(path)
    >>> again.unit, bool(np.allclose(again.fk([0.1, 0.2, 0.3, 0.4])[:3, 3] * 1000, arm.fk([0.1, 0.2, 0.3, 0.4])[:3, 3]))
    ('m', True)
    """
    text = to_urdf_string(robot)
    with open(os.fspath(path), "w", encoding="utf-8") as fh:
        fh.write(text)


def to_urdf_string(robot: SerialRobot) -> str:
    """The URDF text `to_urdf` writes.

    Examples
    --------
    >>> from kinchain import Link
    >>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)], name="planar2")
    >>> back = from_urdf_string(to_urdf_string(arm))
    >>> np.allclose(back.fk([0.3, 0.4]), arm.fk([0.3, 0.4]), atol=1e-12)
    True
    """
    if not isinstance(robot, SerialRobot):
        raise TypeError(f"`robot` must be a kinchain.SerialRobot; got {type(robot).__name__}.")
    ch, scale = robot.chain, _UNIT_TO_M[robot.unit]
    roles = _export_roles(robot)
    root = ET.Element("robot", name=robot.name or "robot")
    parent = "base_link"
    if not np.allclose(ch.base, np.eye(4), rtol=0, atol=1e-15):
        ET.SubElement(root, "link", name="world")
        _fixed(root, "base_joint", "world", parent, ch.base, scale)
    ET.SubElement(root, "link", name=parent)
    carry = np.eye(4)
    for i, (jname, jtype, axis, origin_motion, mimic, lim) in enumerate(roles):
        child = f"link{i + 1}"
        ET.SubElement(root, "link", name=child)
        origin = carry @ ch.pre[i] @ origin_motion
        if jtype == "fixed":
            _fixed(root, jname, parent, child, origin, scale)
        else:
            el = _fixed(root, jname, parent, child, origin, scale, jtype=jtype)
            ET.SubElement(el, "axis", xyz=_fmt(axis))
            lim_attrs: dict = {"effort": "0", "velocity": "0"}
            if jtype != "continuous":
                s = scale if jtype == "prismatic" else 1.0
                lim_attrs.update(lower=_fmt([lim[0] * s]), upper=_fmt([lim[1] * s]))
            ET.SubElement(el, "limit", **lim_attrs)
            if mimic is not None:
                ET.SubElement(el, "mimic", joint=mimic[0], multiplier=_fmt([mimic[1]]), offset="0")
        carry, parent = ch.post[i], child
    tool = carry @ ch.tool
    if not np.allclose(tool, np.eye(4), rtol=0, atol=1e-15):
        ET.SubElement(root, "link", name="tool0")
        _fixed(root, "tool_joint", parent, "tool0", tool, scale)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _export_roles(robot):
    """Per motion: (name, type, axis, fixed motion to fold into the origin, mimic, limits)."""
    ch = robot.chain
    m, n = ch.n_motions, ch.n
    C = np.eye(m) if ch.coupling is None else ch.coupling
    names = robot.joint_names
    primary = [None] * n
    rows = []
    for i in range(m):
        nz = np.flatnonzero(C[i])
        if len(nz) > 1:
            raise ValueError(f"`robot` joint motion {i + 1} depends on several variables "
                             f"({', '.join(names[k] for k in nz)}); URDF mimic cannot express that.")
        axis, c, off = ch.axis[i], (C[i, nz[0]] if len(nz) else 0.0), ch.qoffset[i]
        if c < 0:     # M(u, c q + o) = M(-u, -c q - o)
            axis, c, off = -axis, -c, -off
        k = int(nz[0]) if len(nz) else None
        if k is not None and c == 1.0 and primary[k] is None:
            primary[k] = i
        rows.append((axis, c, off, k))
    for k in range(n):
        if primary[k] is None:
            raise ValueError(f"`robot` joint {names[k]!r} drives no joint motion with multiplier 1; "
                             "URDF needs such a master joint for its mimic joints.")
    roles = []
    for i, (axis, c, off, k) in enumerate(rows):
        prism = bool(ch.prismatic[i])
        fold = _motion(axis, prism, off)
        if k is None:
            roles.append((f"fixed{i + 1}", "fixed", axis, fold, None, None))
            continue
        lim = robot.qlim[k]
        jtype = "prismatic" if prism else ("continuous" if np.all(np.isinf(lim)) else "revolute")
        if primary[k] == i:
            roles.append((names[k], jtype, axis, fold, None, lim))
        else:
            mlim = np.sort(c * lim)
            jt = jtype if prism or not np.all(np.isinf(mlim)) else "continuous"
            roles.append((f"{names[k]}_mimic{i + 1}", jt, axis, fold, (names[k], c), mlim))
    return roles


def _motion(axis, prismatic, v):
    T = np.eye(4)
    if prismatic:
        T[:3, 3] = v * axis
        return T
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    T[:3, :3] = np.eye(3) + math.sin(v) * K + (1.0 - math.cos(v)) * (K @ K)
    return T


def _fixed(root, name, parent, child, T, scale, jtype="fixed"):
    el = ET.SubElement(root, "joint", name=name, type=jtype)
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=child)
    ET.SubElement(el, "origin", xyz=_fmt(T[:3, 3] * scale), rpy=_fmt(_rpy(T[:3, :3])))
    return el


def _rpy(R):
    """URDF rpy (R = Rz(y) Ry(p) Rx(r)), reconstructing R to rounding error even near pitch = +-90 deg."""
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    M = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R    # Rz(yaw)^T R = Ry(p) Rx(r)
    return [math.atan2(-M[1, 2], M[1, 1]), math.atan2(-M[2, 0], M[0, 0]), yaw]


def _fmt(values):
    """Shortest round-trip text per number; integers without ".0"; |x| < 1e-15 as 0."""
    out = []
    for v in map(float, values):
        v = 0.0 if abs(v) < 1e-15 else v
        out.append(str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v))
    return " ".join(out)


def chain_to_dh(robot_or_chain, convention: str = "standard", *, tol: float = 1e-9) -> SerialRobot:
    """DH table (plus base and tool) with the same FK; see `kinchain.urdf_dh.chain_to_dh`."""
    from .urdf_dh import chain_to_dh as _impl
    return _impl(robot_or_chain, convention, tol=tol)
