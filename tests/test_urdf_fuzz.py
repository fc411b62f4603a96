"""Fuzz the URDF loader with mutated copies of the test data files (tests/data/urdf).

Every mutated input must either load (and then survive FK and a write/read
round trip) or raise kinchain's own `URDFError` (a ValueError;
`URDFNotSupportedError` is also a NotImplementedError). Nothing else: no
KeyError, IndexError, ParseError, numpy error or bare ValueError.

CI runs 200 examples; set KINCHAIN_FUZZ_EXAMPLES for a longer run, e.g.
``KINCHAIN_FUZZ_EXAMPLES=20000 pytest tests/test_urdf_fuzz.py -s`` (it prints
how many inputs it tried and how many loaded).
"""

from __future__ import annotations

import copy
import os
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinchain.io.urdf import URDFError, from_urdf_string, to_urdf_string

# FK at q = 0 may lie outside a mutated file's limits: that warning is expected here
pytestmark = pytest.mark.filterwarnings("ignore:.*outside the joint limits")

DATA = pathlib.Path(__file__).resolve().parent / "data" / "urdf"
FILES = ("panda.urdf", "ur5_robot.urdf", "ur10_robot.urdf", "double_pendulum.urdf")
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


@pytest.fixture(scope="module")
def sources():
    if not DATA.is_dir():
        pytest.fail(f"test URDF folder not found at {DATA}")
    return {f: (DATA / f).read_text() for f in FILES}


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
def test_mutated_files_load_or_raise_urdf_errors(sources, data):
    name = data.draw(st.sampled_from(FILES))
    text = sources[name]
    mode = data.draw(st.sampled_from(["tree", "tree", "tree", "truncate", "splice"]))
    if mode == "tree":
        root = ET.fromstring(text)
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


def test_report_tally():
    """Prints the fuzz counts (run with -s); runs after the fuzz test in file order."""
    print(f"\nURDF fuzz: {TALLY['tried']} inputs tried, {TALLY['loaded']} loaded, "
          f"{TALLY['urdf_error']} URDFError, 0 other exceptions")
    assert TALLY["tried"] == 0 or TALLY["tried"] == TALLY["loaded"] + TALLY["urdf_error"]
