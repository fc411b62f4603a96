"""Fuzz the URDF loader with mutated copies of the test data files (tests/data/urdf).

Every mutated input must either load (and then survive FK and a write/read
round trip) or raise kinchain's own `URDFError` (a ValueError;
`URDFNotSupportedError` is also a NotImplementedError). Nothing else: no
KeyError, IndexError, ParseError, numpy error or bare ValueError.

A second fuzzer mutates only the parts of a file outside a chosen chain
(links and joints not on it, gazebo/transmission/material blocks) without
reusing a name of the chain: the chain must then load exactly as before
(same names, limits and FK) with at most one warning.

CI runs 200 examples; set KINCHAIN_FUZZ_EXAMPLES for a longer run, e.g.
``KINCHAIN_FUZZ_EXAMPLES=20000 pytest tests/test_urdf_fuzz.py -s`` (it prints
how many inputs it tried and how many loaded).
"""

from __future__ import annotations

import copy
import functools
import os
import pathlib
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from kinchain.io._xml import parse_xml
from kinchain.io.urdf import URDFError, from_urdf_string, to_urdf_string

# FK at q = 0 may lie outside a mutated file's limits, the files have no meshes, mutated files are
# reported: those warnings are expected here
pytestmark = [pytest.mark.filterwarnings("ignore:.*outside the joint limits"),
              pytest.mark.filterwarnings("ignore::UserWarning")]

DATA = pathlib.Path(__file__).resolve().parent / "data" / "urdf"
FILES = ("panda.urdf", "ur5_robot.urdf", "ur10_robot.urdf", "double_pendulum.urdf", "kuka_iiwa.urdf",
         "wild/fixed_mimic.urdf", "wild/gazebo_prefix.urdf", "wild/namespace_whitespace.urdf")
EXAMPLES = int(os.environ.get("KINCHAIN_FUZZ_EXAMPLES", "200"))
TALLY = {"tried": 0, "loaded": 0, "urdf_error": 0}

NASTY = st.sampled_from(["", "a b", "1 2", "1 2 3 4", "nan 0 0", "inf 0 0", "1e999 0 0", "0 0 0", "-0 0 1e-300",
                         "1e300 1e300 1e300", "0x1 0 0", "1,2,3", "${x}", "$(find pkg)", "panda_link0", "base_link",
                         "world", "fixed", "floating", "planar", "continuous", "prismatic", "revolute", "screw",
                         "-1", "2", "1e308"])
VALUES = st.one_of(NASTY, st.text(max_size=12),
                   st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4)
                   .map(lambda xs: " ".join(repr(x) for x in xs)))
TAGS = st.sampled_from(["link", "joint", "origin", "axis", "limit", "mimic", "parent", "child", "robot", "foo",
                        "{http://wiki.ros.org/xacro}macro"])


@functools.cache
def _source(name):
    """The text of a test file (a plain function, not a fixture: hypothesis would print the whole dict)."""
    if not DATA.is_dir():
        pytest.fail(f"test URDF folder not found at {DATA}")
    return (DATA / name).read_text()


def _tree(text, name):
    """ElementTree root as kinchain parses it (undeclared prefixes declared, whitespace before <?xml)."""
    return parse_xml(text.encode(), name)


def _mutate(tree, data):
    """Apply one random structural or attribute mutation to an ElementTree root in place."""
    nodes = list(tree.iter())
    kind = data.draw(st.sampled_from(["delete", "duplicate", "rename", "attr", "drop_attr", "move"]))
    target = data.draw(st.sampled_from(nodes))
    parents = {c: p for p in nodes for c in p}
    if kind == "delete" and target in parents:
        parents[target].remove(target)
    elif kind == "duplicate" and target in parents:
        parents[target].append(copy.deepcopy(target))
    elif kind == "rename":
        target.tag = data.draw(TAGS)
    elif kind == "attr":
        key = data.draw(st.sampled_from(sorted(target.attrib) + ["name", "type", "xyz", "rpy", "link", "joint",
                                                                 "lower", "upper", "multiplier", "offset"]))
        target.set(key, data.draw(VALUES))
    elif kind == "drop_attr" and target.attrib:
        del target.attrib[data.draw(st.sampled_from(sorted(target.attrib)))]
    elif kind == "move" and target in parents:
        parents[target].remove(target)
        data.draw(st.sampled_from(nodes)).append(target)


def _candidate_links(text):
    try:
        return sorted({el.get("name") or "" for el in ET.fromstring(text).iter("link")})[:20]
    except ET.ParseError:
        return []


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_files_load_or_raise_urdf_errors(data):
    name = data.draw(st.sampled_from(FILES))
    text = _source(name)
    mode = data.draw(st.sampled_from(["tree", "tree", "tree", "truncate", "splice"]))
    if mode == "tree":
        root = _tree(text, name)
        for _ in range(data.draw(st.integers(1, 4))):
            _mutate(root, data)
        text = ET.tostring(root, encoding="unicode")
    elif mode == "truncate":
        text = text[: data.draw(st.integers(0, len(text)))]
    else:
        at = data.draw(st.integers(0, len(text)))
        text = text[:at] + data.draw(st.text(max_size=8)) + text[at + data.draw(st.integers(0, 8)):]
    links = _candidate_links(text)
    base = data.draw(st.sampled_from([None] + links)) if links else None
    tip = data.draw(st.sampled_from([None] + links)) if links else None
    TALLY["tried"] += 1
    try:
        robot = from_urdf_string(text, base=base, tip=tip, source=name)
    except URDFError:
        TALLY["urdf_error"] += 1
        return
    TALLY["loaded"] += 1
    q = np.zeros(robot.n)
    with np.errstate(all="ignore"):
        T = robot.fk(q)
        back = from_urdf_string(to_urdf_string(robot))
        if np.all(np.isfinite(T)) and np.max(np.abs(T)) < 1e12:
            np.testing.assert_allclose(back.fk(q), T, atol=1e-9 * max(1.0, np.max(np.abs(T))))


# -- mutations outside the chain ----------------------------------------------------------
CHAINS = {"panda.urdf": ("panda_link0", "panda_hand_tcp"), "ur5_robot.urdf": ("base_link", "tool0"),
          "ur10_robot.urdf": ("base", "ee_link"), "kuka_iiwa.urdf": ("lbr_iiwa_link_0", "lbr_iiwa_link_7"),
          "wild/fixed_mimic.urdf": ("base_link", "tool0"), "wild/mimic_missing.urdf": ("base_link", "tool0"),
          "wild/swapped_limits.urdf": ("base_link", "tool0"), "wild/gazebo_prefix.urdf": ("base_link", "tool0")}


def _chain_parts(root, base, tip):
    """Names of the chain's links and joints (with the masters of its mimic joints), found from the XML."""
    joints = {j.get("name"): j for j in root.findall("joint")}
    up = {j.find("child").get("link"): j for j in joints.values()}

    def ancestors(link):
        out = [link]
        while link in up:
            link = up[link].find("parent").get("link")
            out.append(link)
        return out

    a, b = ancestors(base), ancestors(tip)
    common = next(lk for lk in b if lk in a)
    links = a[:a.index(common) + 1] + b[:b.index(common)]
    names = {up[lk].get("name") for lk in links if lk != common}
    todo = list(names)
    while todo:
        mim = joints[todo.pop()].find("mimic")
        if mim is not None and mim.get("joint") not in names:
            names.add(mim.get("joint"))
            todo.append(mim.get("joint"))
    return set(links), names


def _xml_ok(value):
    """Characters XML 1.0 can hold (a control character would make the mutated file unreadable XML)."""
    return all(c >= " " or c in "\t\n\r" for c in value) and "\ufffe" not in value and "\uffff" not in value


def _name_clash(root, links, joints):
    """True when the mutation reused a chain name or hung something below a chain link."""
    tops = [(el.tag, el.get("name")) for el in root]
    if any(tops.count(("link", lk)) != 1 for lk in links) or any(tops.count(("joint", j)) != 1 for j in joints):
        return True
    for el in root.findall("joint"):
        child = el.find("child")
        if el.get("name") not in joints and child is not None and child.get("link") in links:
            return True
    return False


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutations_outside_the_chain_leave_it_unchanged(data):
    name = data.draw(st.sampled_from(sorted(CHAINS)))
    base, tip = CHAINS[name]
    text = _source(name)
    ref = from_urdf_string(text, base=base, tip=tip, source=name)
    root = _tree(text, name)
    links, joints = _chain_parts(root, base, tip)
    chain_names = links | joints
    off = [el for el in root if not ((el.tag == "link" and el.get("name") in links)
                                     or (el.tag == "joint" and el.get("name") in joints))]
    assume(off)
    nodes = [n for el in off for n in el.iter()]
    parents = {c: p for p in root.iter() for c in p}
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["delete", "duplicate", "rename", "attr", "drop_attr", "move"]))
        target = data.draw(st.sampled_from(nodes))
        if kind == "delete" and target in parents and target in parents[target]:
            parents[target].remove(target)
        elif kind == "duplicate" and target in parents:
            twin = copy.deepcopy(target)
            parents[target].append(twin)
            nodes += list(twin.iter())
            parents.update({c: p for p in twin.iter() for c in p})
            parents[twin] = parents[target]
        elif kind == "rename":
            target.tag = data.draw(TAGS.filter(lambda t: t != "robot"))
        elif kind == "attr":
            key = data.draw(st.sampled_from(sorted(target.attrib) + ["name", "type", "xyz", "link", "joint", "lower"]))
            target.set(key, data.draw(VALUES.filter(lambda v: v not in chain_names and _xml_ok(v))))
        elif kind == "drop_attr" and target.attrib:
            del target.attrib[data.draw(st.sampled_from(sorted(target.attrib)))]
        elif kind == "move" and target in parents and target in parents[target]:
            dest = data.draw(st.sampled_from([root] + nodes))
            if dest is not target and target not in dest.iter() and dest not in target.iter():
                parents[target].remove(target)
                dest.append(target)
                parents[target] = dest
    assume(not _name_clash(root, links, joints))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = from_urdf_string(ET.tostring(root, encoding="unicode"), base=base, tip=tip, source=name)
    assert len([w for w in caught if issubclass(w.category, UserWarning)]) <= 1
    assert robot.joint_names == ref.joint_names
    np.testing.assert_array_equal(robot.qlim, ref.qlim)
    q = np.linspace(-1.0, 1.0, 3 * ref.n).reshape(3, ref.n)
    np.testing.assert_array_equal(robot.fk_all(q), ref.fk_all(q))


def test_report_tally():
    """Prints the fuzz counts (run with -s); runs after the fuzz test in file order."""
    print(f"\nURDF fuzz: {TALLY['tried']} inputs tried, {TALLY['loaded']} loaded, "
          f"{TALLY['urdf_error']} URDFError, 0 other exceptions")
    assert TALLY["tried"] == 0 or TALLY["tried"] == TALLY["loaded"] + TALLY["urdf_error"]
