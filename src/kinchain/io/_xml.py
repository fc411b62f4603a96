"""XML reading shared by the URDF reader and its visuals: tolerant parsing, numbers, origins.

Tolerated (as ROS's own parser does): whitespace before ``<?xml``, a default
namespace on ``<robot xmlns="...">`` (stripped), and XML prefixes that are used
but never declared (``<sensor:camera>``, ``<xacro:...>``: declared on the fly).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np

from ._errors import URDFError

__all__ = ["is_xacro", "local", "numbers", "origin", "parse_xml", "rpy_xyz", "xacro_in"]


_PREFIX_USE = re.compile(rb"</?([A-Za-z_][\w.-]*):[A-Za-z_]|\s([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*\s*=")
_PREFIX_DECL = re.compile(rb"xmlns:([A-Za-z_][\w.-]*)\s*=")
_ROOT_TAG = re.compile(rb"<([A-Za-z_][\w.:-]*)")
_UNDECLARED = "urn:kinchain:undeclared:"


def _declare_prefixes(text):
    """`text` with xmlns declarations added on the root for prefixes it uses but never declares there."""
    pos = 0
    while True:   # the root start tag: the first "<name" outside comments, PIs and doctype
        m = _ROOT_TAG.search(text, pos)
        if m is None:
            return text
        before = text[:m.start()]
        if before.count(b"<!--") > before.count(b"-->"):
            pos = m.end()
            continue
        break
    end = text.find(b">", m.end())
    declared = set(_PREFIX_DECL.findall(text[m.start():end]))
    used = {a or b for a, b in _PREFIX_USE.findall(text)} - declared - {b"xml", b"xmlns"}
    if not used:
        return text
    decl = b"".join(b' xmlns:%s="%s%s"' % (p, _UNDECLARED.encode(), p) for p in sorted(used))
    return text[:m.end()] + decl + text[m.end():]


def parse_xml(text, src):
    if isinstance(text, str):
        text = text.encode("utf-8")
    if b"<!ENTITY" in text:
        raise URDFError(f"{src}: XML entity declarations (<!ENTITY>) are not accepted in URDF files.")
    stripped = text.lstrip(b" \t\r\n")     # whitespace before <?xml ...?> (not well-formed, but common)
    if stripped.startswith(b"<?xml"):
        text = stripped
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        if "unbound prefix" not in str(exc):
            raise URDFError(f"{src}: malformed XML: {exc}.") from None
        try:     # <sensor:camera> or <xacro:...> without an xmlns declaration (ROS does not check)
            root = ET.fromstring(_declare_prefixes(text))
        except ET.ParseError as exc2:
            raise URDFError(f"{src}: malformed XML: {exc2}.") from None
    tag = root.tag if isinstance(root.tag, str) else ""
    if tag.startswith("{") and tag.endswith("}robot"):     # <robot xmlns="...">: a default namespace
        ns = tag[: tag.index("}") + 1]
        for el in root.iter():
            if isinstance(el.tag, str) and el.tag.startswith(ns):
                el.tag = el.tag[len(ns):]
    if root.tag != "robot":
        raise URDFError(f"{src}: the root element must be <robot>; got <{local(root.tag)}>.")
    return root


def local(tag) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else "?"


def is_xacro(el) -> bool:
    return isinstance(el.tag, str) and el.tag.startswith("{") and "xacro" in el.tag.split("}")[0]


def xacro_in(el):
    """Description of the first xacro element or ${...}/$(...) expression in el's subtree, else None."""
    for sub in el.iter():
        if is_xacro(sub):
            return f"<xacro:{local(sub.tag)}> element"
        if any("${" in v or "$(" in v for v in sub.attrib.values()):
            return f"xacro expression ('${{...}}' or '$(...)') in <{local(sub.tag)}>"
    return None


def numbers(el, attr, count, default, src, where, allow_inf=False):
    """`count` finite floats from a whitespace-separated attribute (default when absent)."""
    raw = None if el is None else el.get(attr)
    if raw is None:
        if default is None:
            raise URDFError(f"{src}: {where}: {'<' + str(el.tag) + '>' if el is not None else 'an element'} "
                            f"needs a {attr} attribute.")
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


def origin(el, src, where):
    org = el.find("origin")
    xyz = numbers(org, "xyz", 3, (0.0, 0.0, 0.0), src, where)
    rpy = numbers(org, "rpy", 3, (0.0, 0.0, 0.0), src, where)
    return rpy_xyz(rpy, xyz)


def rpy_xyz(rpy, xyz):
    """T with R = Rz(yaw) Ry(pitch) Rx(roll) (URDF rpy: fixed axes x, then y, then z)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0]],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1]],
                     [-sp, cp * sr, cp * cr, xyz[2]],
                     [0.0, 0.0, 0.0, 1.0]])
