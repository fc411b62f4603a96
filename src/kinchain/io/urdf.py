"""URDF import and export: one serial chain of a URDF file as a `SerialRobot`, and back.

`load_urdf` reads the kinematics of a URDF file (links, joints, origins,
axes, limits, mimic joints) and its visual geometry with the standard
library's XML parser and compiles the chain from `base` to `tip` into a
``robot.chain.Chain``, so FK, Jacobians and IK work unchanged. Only that chain
has to be well-formed: problems elsewhere in the file are reported in one
`URDFWarning`. `.xacro` files are expanded first (``_xacro.py``, the
``xacro`` extra). `to_urdf` writes any robot's chain as a URDF; `chain_to_dh`
finds a DH table for it (``kinchain.robot.dh``). See docs/urdf.md for the
rules (frames, fixed joints, mimic, limits, files as found in the wild, errors).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .. import se3
from ..robot.chain import Chain
from ..robot.serial import SerialRobot
from ._errors import URDFError, URDFNotSupportedError, URDFWarning, strip_source, warn_once, with_context
from ._urdf_tree import Tree, default_tip
from ._xml import is_xacro as _is_xacro
from ._xml import local as _local
from ._xml import numbers as _numbers
from ._xml import origin as _origin
from ._xml import parse_xml as _parse_xml
from ._xml import xacro_in as _xacro_in

__all__ = [
    "URDFError",
    "URDFNotSupportedError",
    "URDFWarning",
    "chain_to_dh",
    "from_urdf_string",
    "load_urdf",
    "to_urdf",
    "to_urdf_string",
]

_PREFIXED = re.compile(rb"<[A-Za-z_][\w.-]*:[A-Za-z_]")   # an element with an XML prefix (<xacro:..>, <sensor:..>)
_MOVING = ("revolute", "continuous", "prismatic")
_TYPES = _MOVING + ("fixed", "floating", "planar")
_UNIT_TO_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254, "ft": 0.3048}


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray | None   # T_parent_jointframe, (4, 4); None when unreadable
    axis: np.ndarray            # unit, (3,)
    lower: float
    upper: float
    mimic: tuple | None         # (master name, multiplier, offset)
    broken: URDFError | None = None   # why a chain may not use this joint (raised only when one does)
    velocity: float = math.inf        # <limit velocity>; 0 or missing: unknown (inf)


# -- reading -----------------------------------------------------------------------------
def load_urdf(path, base: str | None = None, tip: str | None = None, *, package_dirs=None,
              xacro_args=None, _stacklevel: int = 2) -> SerialRobot:
    """Read the serial chain from link `base` to link `tip` of a URDF (or xacro) file.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.urdf`` file, or a ``.xacro`` file (expanded first with the
        ``xacro`` extra: ``pip install "kinchain[xacro]"``).
    base : str, optional
        Link whose frame is the robot's base frame; default: the root link.
    tip : str, optional
        Link whose frame is the tool frame; default: the only leaf link below
        `base` reached through a moving joint (an error lists the leaves when
        there are several).
    package_dirs : path or sequence of paths, optional
        Folders holding ROS packages (or a package itself), for
        ``package://pkg/...`` mesh paths and xacro's ``$(find pkg)``; then
        ``ROS_PACKAGE_PATH``.
    xacro_args : mapping of str to str, optional
        xacro arguments (``name:=value``); xacro files only.

    Returns
    -------
    SerialRobot
        Built with `SerialRobot.from_chain`: joint names, limits (continuous
        joints unlimited) and mimic couplings from the file, unit "m",
        ``configs["home"]`` = zero clipped into the limits, ``visuals`` (see
        docs/urdf.md#visual-geometry) and ``collisions`` (docs/collision.md).

    Raises
    ------
    URDFError
        (a ValueError) for malformed XML, or a chain that uses a broken
        element, naming the file and element.
    URDFNotSupportedError
        (also a NotImplementedError) for floating/planar joints in the chain and unexpanded xacro.
    OSError
        When the file cannot be read.

    Warns
    -----
    URDFWarning
        At most one per load, naming the elements outside the chain that were
        ignored (see docs/urdf.md#urdf-files-as-found-in-the-wild), a swapped limit on the chain, or mesh
        files that were not found.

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
        from ._xacro import expand_xacro
        data: str | bytes = expand_xacro(path, xacro_args, package_dirs)
    else:
        if xacro_args:
            raise TypeError(f"{src}: `xacro_args` apply to .xacro files only.")
        with open(path, "rb") as fh:
            data = fh.read()
    return from_urdf_string(data, base=base, tip=tip, source=src, package_dirs=package_dirs,
                            base_dir=os.path.dirname(os.path.abspath(path)), _stacklevel=_stacklevel + 1)


def from_urdf_string(text: str | bytes, base: str | None = None, tip: str | None = None, *,
                     source: str = "<string>", package_dirs=None, base_dir: str | None = None,
                     _stacklevel: int = 2) -> SerialRobot:
    """Like `load_urdf`, for URDF text; `source` names it in messages, `base_dir` anchors relative mesh paths.

    Examples
    --------
    >>> robot = from_urdf_string('''<robot name="r"><link name="a"/><link name="b"/>
    ...   <joint name="j" type="prismatic"><parent link="a"/><child link="b"/>
    ...     <axis xyz="0 0 1"/><limit lower="0" upper="0.5"/></joint></robot>''')
    >>> robot.qlim
    array([[0. , 0.5]])
    """
    src = source
    root = _parse_xml(text, src)
    raw = text.encode("utf-8") if isinstance(text, str) else text
    tree = _read_tree(root, src, b"${" in raw or b"$(" in raw or _PREFIXED.search(raw) is not None)
    try:
        steps, base, tip = _select_path(tree, base, tip, src)
        chain, qlim, names = _compile(steps, tree.joints, src)
        vlim = np.array([tree.joints[nm].velocity for nm in names])
    except URDFError as exc:
        raise with_context(exc, tree.notes, tree.xacro) from None
    from ._urdf_visuals import chain_geometry

    visuals, collisions, missing = chain_geometry(root, tree, steps, base, chain, src, base_dir, package_dirs)
    warn_once(tree.notes, tree.xacro, missing, src, _stacklevel + 1)
    home = np.clip(np.zeros(len(names)), qlim[:, 0], qlim[:, 1])
    return SerialRobot.from_chain(chain, qlim=qlim, joint_names=names, name=root.get("name") or "", unit="m",
                                  configs={"home": home}, visuals=visuals, collisions=collisions, vlim=vlim)


def _read_joint(el, link_names, src, maybe_xacro=True):
    """(_Joint or None, why it has no place in the tree). Detail errors go into ``_Joint.broken``."""
    name = el.get("name")
    if not name:
        return None, "a <joint> has no name attribute"
    where = f"joint {name!r}"
    ends = []
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = None if sub is None else sub.get("link")
        if not link:
            return None, f"{where}: missing <{tag} link=...>"
        if link not in link_names:
            return None, f"{where}: {tag} link {link!r} is not defined by a <link>"
        ends.append(link)
    if ends[0] == ends[1]:
        return None, f"{where}: parent and child are the same link {ends[0]!r} (a cycle)"
    jtype = el.get("type") or ""
    try:
        if jtype not in _TYPES:
            raise URDFError(f"{src}: {where}: type must be one of {', '.join(_TYPES)}; got {jtype!r}.")
        hint = _xacro_in(el) if maybe_xacro else None
        if hint is not None:
            raise URDFNotSupportedError(f"{src}: {where}: {hint}; run xacro first.")
        origin = _origin(el, src, where)
        axis = _numbers(el.find("axis"), "xyz", 3, (1.0, 0.0, 0.0), src, where)
        big = float(np.max(np.abs(axis)))
        if big == 0.0:
            if jtype in _MOVING:
                raise URDFError(f"{src}: {where}: axis xyz must not be the zero vector.")
            axis, big = np.array([1.0, 0.0, 0.0]), 1.0
        axis = axis / big               # scale first: no overflow or underflow in the norm
        lower, upper, note = _limits(el, jtype, src, where)
        velocity = _velocity(el, jtype, src, where)
        mimic = _mimic(el, jtype, src, where)
    except URDFError as exc:
        good = None
        try:
            good = _origin(el, src, where)
        except URDFError:
            pass
        return _Joint(name, jtype, ends[0], ends[1], good, np.array([1.0, 0.0, 0.0]), -math.inf, math.inf,
                      None, broken=exc), None
    return _Joint(name, jtype, ends[0], ends[1], origin, axis / np.linalg.norm(axis), lower, upper, mimic,
                  broken=None, velocity=velocity), note


def _limits(el, jtype, src, where):
    """(lower, upper, note): a missing <limit>, lower == upper and lower > upper are unlimited."""
    lim = el.find("limit")
    if jtype not in ("revolute", "prismatic") or lim is None:
        return -math.inf, math.inf, None
    lower = float(_numbers(lim, "lower", 1, (0.0,), src, where, allow_inf=True)[0])   # "-inf": no bound
    upper = float(_numbers(lim, "upper", 1, (0.0,), src, where, allow_inf=True)[0])
    if lower > upper:      # a swapped sign, or PyBullet's way of writing "no limit"
        return -math.inf, math.inf, f"limit lower {lower:g} > upper {upper:g}, read as unlimited"
    if lower == upper:    # e.g. "0 0" in double_pendulum.urdf: no usable range, read as unlimited
        return -math.inf, math.inf, None
    return lower, upper, None


def _velocity(el, jtype, src, where):
    """<limit velocity> of a moving joint: 0 or missing means unknown (inf); negative or NaN is an error."""
    lim = el.find("limit")
    if jtype not in _MOVING or lim is None or lim.get("velocity") is None:
        return math.inf
    v = float(_numbers(lim, "velocity", 1, (0.0,), src, where, allow_inf=True)[0])
    if math.isnan(v) or v < 0:
        raise URDFError(f"{src}: {where}: <limit velocity> must be >= 0 (0: unknown); got {lim.get('velocity')!r}.")
    return math.inf if v == 0 else v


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


def _read_tree(root, src, maybe_xacro=True) -> Tree:
    """Links and joints; a problem is raised only if the chain needs the element (see `_select_path`)."""
    notes: dict = {}
    links: dict = {}
    twice_links: set = set()
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            notes.setdefault("<link>", "a <link> has no name attribute, ignored")
        elif name in links:
            notes[f"link {name!r}"] = f"link {name!r} is defined twice, its first definition is used"
            twice_links.add(name)
        else:
            links[name] = el
    xacro = [f"<xacro:{_local(el.tag)}>" for el in root if _is_xacro(el)]
    for el in root if maybe_xacro else ():    # maybe_xacro: "${", "$(" or a prefixed element in the text
        if el.tag not in ("link", "joint") and not _is_xacro(el):
            hint = _xacro_in(el)
            if hint is not None:
                xacro.append(f"{hint.replace(' element', '')} in <{_local(el.tag)}>")
    for name, el in links.items() if maybe_xacro else ():
        hint = _xacro_in(el)
        if hint is not None:
            xacro.append(f"{hint.replace(' element', '')} in link {name!r}")
    if not links:
        what = "a <link> has no name attribute" if notes else "no <link> elements"
        if xacro:
            raise URDFNotSupportedError(f"{src}: {what}; {xacro[0]} element found; this looks like a xacro file: "
                                        "load it as a .xacro file (xacro extra) or run xacro first.")
        raise URDFError(f"{src}: {what}.")
    joints: dict = {}
    up: dict = {}
    link_problems: dict = {}
    twice: set = set()
    for el in root.findall("joint"):
        j, why = _read_joint(el, links, src, maybe_xacro)
        if j is None:
            notes[why.split(":")[0] if why.startswith("joint") else "<joint>"] = f"{why}, ignored"
            child = el.find("child")
            if child is not None and child.get("link") in links and "same link" not in why:
                link_problems.setdefault(child.get("link"), f"{src}: {why}.")
            continue
        if why is not None:
            notes[f"joint {j.name!r}"] = f"joint {j.name!r}: {why}"
        if j.name in joints or j.name in twice:
            twice.add(j.name)
            continue
        joints[j.name] = j
    for name in twice:     # ambiguous: no chain may use any joint of that name
        joints.pop(name)
        notes[f"joint {name!r}"] = f"joint {name!r} is defined twice, ignored"
    for el in root.findall("joint"):
        name = el.get("name")
        if name in twice:
            child = el.find("child")
            if child is not None and child.get("link") in links:
                link_problems[child.get("link")] = f"{src}: joint {name!r} is defined twice."
    for name, j in list(joints.items()):
        if j.mimic is not None and j.broken is None and (j.mimic[0] not in joints
                                                         or joints[j.mimic[0]].type not in _MOVING):
            joints[name] = dataclasses.replace(j, broken=URDFError(
                f"{src}: joint {name!r}: mimic joint {j.mimic[0]!r} is not a revolute, continuous or prismatic "
                "joint of this file."))
    for j in joints.values():
        if j.child in link_problems:
            continue
        if j.child in up:
            first = up.pop(j.child)
            link_problems[j.child] = (f"{src}: link {j.child!r} has two parents: joints {first.name!r} "
                                      f"and {j.name!r}.")
            notes[f"link {j.child!r}"] = (f"link {j.child!r} has two parents: joints {first.name!r} and "
                                          f"{j.name!r}, both ignored")
            continue
        up[j.child] = j
    for name, j in joints.items():
        if j.broken is not None and f"joint {name!r}" not in notes:
            notes[f"joint {name!r}"] = strip_source(str(j.broken), src) + \
                ", ignored (not on the chain)"
    return Tree(links, joints, up, link_problems, notes, xacro, twice_links)


def _select_path(tree, base, tip, src):
    """Joint steps [(joint, inverted)] from link `base` to link `tip`, and the two link names."""
    links, up = tree.links, tree.up
    children: dict = {}
    for j in up.values():
        children.setdefault(j.parent, []).append(j)
    roots = [lk for lk in links if lk not in up and lk not in tree.link_problems]
    if not roots:
        if tree.link_problems:
            raise URDFError(next(iter(tree.link_problems.values())))
        raise URDFError(f"{src}: every link has a parent: the joints form a cycle.")
    reached, todo = set(roots) | set(tree.link_problems), list(roots) + list(tree.link_problems)
    while todo:
        for j in children.get(todo.pop(), ()):
            if j.child not in reached:
                reached.add(j.child)
                todo.append(j.child)
    cycle = sorted(set(links) - reached)
    for which, link in (("base", base), ("tip", tip)):
        if link is not None and link not in links:
            raise URDFError(f"{src}: `{which}` link {link!r} does not exist; links: {', '.join(links)}.")
        if link in cycle:
            raise URDFError(f"{src}: joints form a cycle through link(s) {', '.join(map(repr, cycle))}.")
    if cycle:
        names = ", ".join(map(repr, cycle))
        tree.notes["links " + names] = f"links {names} form a cycle, ignored"
    if base is None:
        if len(roots) > 1:
            raise URDFError(f"{src}: several root links ({', '.join(roots)}); pass `base`.")
        base = roots[0]
    if tip is None:
        tip = default_tip(base, children, src)
    chain_b, chain_t = _ancestors(base, up), _ancestors(tip, up)
    common = next((lk for lk in chain_t if lk in set(chain_b)), None)
    used = chain_b + chain_t if common is None else (chain_b[:chain_b.index(common)]
                                                      + chain_t[:chain_t.index(common)])
    for lk in used:
        if lk in tree.link_problems:
            raise URDFError(tree.link_problems[lk])
    for lk in (chain_b + chain_t if common is None else used + [common]):
        if lk in tree.twice_links:
            raise URDFError(f"{src}: link {lk!r} is defined twice.")
    if common is None:
        raise URDFError(f"{src}: links {base!r} and {tip!r} are not connected by joints.")
    ups = [(up[lk], True) for lk in chain_b[:chain_b.index(common)]]
    downs = [(up[lk], False) for lk in reversed(chain_t[:chain_t.index(common)])]
    return ups + downs, base, tip


def _ancestors(link, up):
    out = [link]
    while link in up:
        link = up[link].parent
        out.append(link)
    return out


def _compile(steps, joints, src):
    """Chain, qlim (n, 2) and variable names from the joint steps."""
    for j, _ in steps:
        if j.broken is not None:
            raise type(j.broken)(str(j.broken))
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
        if joint.broken is not None:
            raise type(joint.broken)(str(joint.broken))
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
    for i, (jname, jtype, axis, origin_motion, mimic, lim, vel) in enumerate(roles):
        child = f"link{i + 1}"
        ET.SubElement(root, "link", name=child)
        origin = carry @ ch.pre[i] @ origin_motion
        if jtype == "fixed":
            _fixed(root, jname, parent, child, origin, scale)
        else:
            el = _fixed(root, jname, parent, child, origin, scale, jtype=jtype)
            ET.SubElement(el, "axis", xyz=_fmt(axis))
            vel = vel * (scale if jtype == "prismatic" else 1.0)
            lim_attrs: dict = {"effort": "0", "velocity": "0" if math.isinf(vel) else _fmt([vel])}
            if jtype != "continuous":
                s = scale if jtype == "prismatic" else 1.0
                lim_attrs.update(lower=_fmt([lim[0] * s]), upper=_fmt([lim[1] * s]))
            ET.SubElement(el, "limit", lim_attrs)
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
            roles.append((f"fixed{i + 1}", "fixed", axis, fold, None, None, math.inf))
            continue
        lim = robot.qlim[k]
        jtype = "prismatic" if prism else ("continuous" if np.all(np.isinf(lim)) else "revolute")
        if primary[k] == i:
            roles.append((names[k], jtype, axis, fold, None, lim, float(robot.vlim[k])))
        else:
            mlim = np.sort(c * lim)
            jt = jtype if prism or not np.all(np.isinf(mlim)) else "continuous"
            roles.append((f"{names[k]}_mimic{i + 1}", jt, axis, fold, (names[k], c), mlim,
                          abs(c) * float(robot.vlim[k])))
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
    """DH table (plus base and tool) with the same FK; see `kinchain.robot.dh.dh_from_chain`.

    `robot_or_chain` is a SerialRobot or a Chain; names, limits, unit and configs carry over
    (``SerialRobot.from_chain_dh``). ValueError names the joints when a joint is coupled (mimic).

    Examples
    --------
    >>> from kinchain import Link
    >>> arm = SerialRobot([Link(a=1.0, alpha=np.pi / 2), Link(a=0.5, d=0.2)])
    >>> dh = chain_to_dh(from_urdf_string(to_urdf_string(arm)))
    >>> bool(np.allclose(dh.fk([0.3, -0.7]), arm.fk([0.3, -0.7]), atol=1e-12)), dh.convention
    (True, 'standard')
    """
    if isinstance(robot_or_chain, Chain):
        robot_or_chain = SerialRobot.from_chain(robot_or_chain)
    if not isinstance(robot_or_chain, SerialRobot):
        raise TypeError(f"`robot_or_chain` must be a SerialRobot or a Chain; got {type(robot_or_chain).__name__}.")
    return SerialRobot.from_chain_dh(robot_or_chain, convention, tol=tol)
