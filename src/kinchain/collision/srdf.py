"""`AllowedCollisions` (which robot link pairs a scene does not check, and why) and MoveIt's SRDF format.

SRDF elements read and written: ``<disable_collisions link1 link2 reason>``,
``<disable_default_collisions link>`` (the link is checked against nothing unless an
``<enable_collisions>`` names the pair), ``<enable_collisions link1 link2>`` and
``<link_sphere_approximation link><sphere center radius/>``. Everything else in a file
(groups, states, end effectors) is ignored on reading and not written.
"""

from __future__ import annotations

import os
import types
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["AllowedCollisions", "read_srdf", "REASONS"]

REASONS = ("Adjacent", "Default", "Always", "Never", "User")


def _key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


@dataclass(frozen=True, eq=False)
class AllowedCollisions:
    """Disabled link pairs with MoveIt Setup Assistant's reasons, plus SRDF sphere approximations.

    Parameters
    ----------
    pairs : mapping of (str, str) to str
        ``{(link_a, link_b): reason}``; keys are stored sorted (``a <= b``), reasons are free text
        (MoveIt's: "Adjacent", "Default", "Always", "Never"; "User" for pairs given by hand). A pair
        may name an obstacle instead of a link: the scene then skips that link-obstacle check.
    default_disabled : iterable of str
        Links whose collisions are all disabled (``<disable_default_collisions>``).
    enabled : iterable of (str, str)
        Pairs checked even so (``<enable_collisions>``): overrides both of the above.
    spheres : mapping of str to array_like (k, 4), optional
        ``<link_sphere_approximation>``: per link, sphere centres (link frame) and radii.
    samples : int
        How many random configurations decided "Never" / "Always" (0: not sampled, e.g. read from a file).
    robot : str
        The robot's name (the SRDF's ``<robot name>``).

    Examples
    --------
    >>> ac = AllowedCollisions({("b", "a"): "Adjacent"}, default_disabled=["c"], enabled=[("c", "a")])
    >>> ac.pairs
    mappingproxy({('a', 'b'): 'Adjacent'})
    >>> ac.disabled("a", "b"), ac.disabled("c", "b"), ac.disabled("a", "c")
    (True, True, False)
    """

    pairs: Mapping[tuple[str, str], str] = field(default_factory=dict)
    default_disabled: Iterable = frozenset()
    enabled: Iterable = frozenset()
    spheres: Mapping[str, np.ndarray] = field(default_factory=dict)
    samples: int = 0
    robot: str = ""

    def __post_init__(self):
        set_ = object.__setattr__
        if not isinstance(self.pairs, Mapping):
            raise TypeError(f"`pairs` must be a mapping {{(link_a, link_b): reason}}; got {type(self.pairs).__name__}.")
        pairs = {}
        for k, reason in self.pairs.items():
            if not (isinstance(k, tuple) and len(k) == 2 and all(isinstance(x, str) for x in k)):
                raise TypeError(f"`pairs` keys must be (str, str) tuples; got {k!r}.")
            pairs[_key(*k)] = str(reason)
        set_(self, "pairs", types.MappingProxyType(dict(sorted(pairs.items()))))
        set_(self, "default_disabled", frozenset(str(x) for x in self.default_disabled))
        set_(self, "enabled", frozenset(_key(*p) for p in self.enabled))
        sph = {}
        for link, S in dict(self.spheres).items():
            arr = np.array(S, dtype=float).reshape(-1, 4)
            if not np.all(np.isfinite(arr)) or np.any(arr[:, 3] < 0):
                raise ValueError(f"`spheres[{link!r}]` must be finite (x, y, z, radius) rows with radius >= 0.")
            arr.setflags(write=False)
            sph[str(link)] = arr
        set_(self, "spheres", types.MappingProxyType(sph))
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < 0:
            raise ValueError(f"`samples` must be an int >= 0; got {self.samples!r}.")

    def __reduce__(self):   # the read-only mappings do not pickle themselves
        return (AllowedCollisions, (dict(self.pairs), self.default_disabled, self.enabled,
                                    {k: np.array(v) for k, v in self.spheres.items()}, self.samples, self.robot))

    def disabled(self, a: str, b: str) -> bool:
        """True when the pair (a, b) is not checked.

        Examples
        --------
        >>> AllowedCollisions({("a", "b"): "Never"}).disabled("b", "a")
        True
        """
        k = _key(a, b)
        if k in self.enabled:
            return False
        return k in self.pairs or a in self.default_disabled or b in self.default_disabled

    @property
    def never_bound(self) -> float:
        """Upper bound (95 % confidence) on the collision probability of a "Never" pair: 3 / samples.

        Examples
        --------
        >>> AllowedCollisions(samples=1_000_000).never_bound
        3e-06
        """
        return 3.0 / self.samples if self.samples else float("inf")

    def merged(self, other: "AllowedCollisions") -> "AllowedCollisions":
        """Both sets of disabled pairs (this one's reason wins on a pair both name); spheres from both.

        Examples
        --------
        >>> a = AllowedCollisions({("a", "b"): "Adjacent"})
        >>> sorted(a.merged(AllowedCollisions({("b", "c"): "User"})).pairs)
        [('a', 'b'), ('b', 'c')]
        """
        return AllowedCollisions({**other.pairs, **self.pairs},
                                 frozenset(self.default_disabled) | frozenset(other.default_disabled),
                                 frozenset(self.enabled) | frozenset(other.enabled), {**other.spheres, **self.spheres},
                                 max(self.samples, other.samples), self.robot or other.robot)

    def to_srdf(self, path: str | os.PathLike | None = None) -> str:
        """The SRDF text (MoveIt's format); written to `path` when given.

        Examples
        --------
        >>> text = AllowedCollisions({("a", "b"): "Adjacent"}, robot="r").to_srdf()
        >>> print(text.splitlines()[3].strip())
        <disable_collisions link1="a" link2="b" reason="Adjacent" />
        """
        root = ET.Element("robot", name=self.robot or "robot")
        root.append(ET.Comment(f" kinchain.collision: {len(self.pairs)} disabled pairs"
                               + (f", {self.samples} samples (Never: p < {self.never_bound:.2g})"
                                  if self.samples else "") + " "))
        for link in sorted(self.default_disabled):
            ET.SubElement(root, "disable_default_collisions", link=link)
        for (a, b), reason in self.pairs.items():
            ET.SubElement(root, "disable_collisions", link1=a, link2=b, reason=reason)
        for a, b in sorted(self.enabled):
            ET.SubElement(root, "enable_collisions", link1=a, link2=b, reason="User")
        for link, S in self.spheres.items():
            el = ET.SubElement(root, "link_sphere_approximation", link=link)
            for x, y, z, r in S:
                ET.SubElement(el, "sphere", center=" ".join(repr(float(v)) for v in (x, y, z)), radius=repr(float(r)))
        ET.indent(root, "  ")
        text = '<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text


def read_srdf(path: str | os.PathLike) -> AllowedCollisions:
    """Read the collision part of an SRDF file (or SRDF text) into `AllowedCollisions`.

    Parameters
    ----------
    path : path or str
        An SRDF file; a string starting with ``<`` is read as the text itself.

    Raises
    ------
    ValueError
        Malformed XML or an element without its link attributes, naming the file.

    Examples
    --------
    >>> ac = read_srdf('<robot name="r"><disable_collisions link1="a" link2="b" reason="Never"/></robot>')
    >>> dict(ac.pairs), ac.robot
    ({('a', 'b'): 'Never'}, 'r')
    """
    text_given = isinstance(path, str) and path.lstrip().startswith("<")
    src = "<srdf text>" if text_given else os.path.basename(os.fspath(path))
    try:
        root = ET.fromstring(str(path)) if text_given else ET.parse(os.fspath(path)).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{src}: malformed SRDF: {exc}.") from None
    if root.tag != "robot":
        raise ValueError(f"{src}: an SRDF's root element must be <robot>; got <{root.tag}>.")

    def links(el, *names):
        vals = [el.get(n) for n in names]
        if not all(vals):
            raise ValueError(f"{src}: <{el.tag}> needs the attribute(s) {', '.join(names)}.")
        return vals

    pairs, default, enabled, spheres = {}, [], [], {}
    for el in root.iter("disable_collisions"):
        a, b = links(el, "link1", "link2")
        pairs[(a, b)] = el.get("reason") or "User"
    for el in root.iter("disable_default_collisions"):
        default.append(links(el, "link")[0])
    for el in root.iter("enable_collisions"):
        enabled.append(tuple(links(el, "link1", "link2")))
    for el in root.iter("link_sphere_approximation"):
        link = links(el, "link")[0]
        rows = []
        for sp in el.iter("sphere"):
            try:
                c = [float(v) for v in (sp.get("center") or "").split()]
                r = float(sp.get("radius", "nan"))
            except ValueError:
                c, r = [], float("nan")
            if len(c) != 3 or not np.isfinite(r) or r < 0:
                raise ValueError(f"{src}: link {link!r}: <sphere> needs center=\"x y z\" and radius >= 0.")
            rows.append((*c, r))
        spheres[link] = np.array(rows).reshape(-1, 4)
    return AllowedCollisions(pairs, default, enabled, spheres, 0, root.get("name") or "")
