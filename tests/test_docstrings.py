"""Every public function and method has a numpydoc ``Examples`` section (run by pytest's doctest pass).

The modules are found from the package itself (pkgutil): a new public module (kinchain.view,
kinchain.workspace, kinchain.io.*) is checked without an edit here. Public names are a module's
``__all__`` (or, without one, the functions and classes it defines); for classes, the methods,
classmethods and staticmethods defined on them. Properties, dataclass fields, constants and
exception/warning classes are data, not functions, and are not checked.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import kinchain

# (prefix of the function's home module, its name): deliberate gaps, each with its reason. Keep this short.
ALLOW = {
    # argparse plumbing behind `kinchain COMMAND`; documented by --help, tested in tests/test_cli_*.py
    ("kinchain.cli.", "register"),
}
_EXAMPLES = re.compile(r"^\s*Examples\s*\n\s*-{3,}\s*\n(?:.*\n)*?\s*>>> ", re.MULTILINE)


def public_modules() -> list[str]:
    names = ["kinchain"]
    for info in pkgutil.walk_packages(kinchain.__path__, prefix="kinchain."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def _public_names(mod) -> list[str]:
    if hasattr(mod, "__all__"):
        return list(mod.__all__)
    return [n for n, v in vars(mod).items() if not n.startswith("_")
            and (inspect.isfunction(v) or inspect.isclass(v)) and v.__module__ == mod.__name__]


def _functions(modname: str):
    """(qualified name, function) for every public function and method reachable from `modname`."""
    mod = importlib.import_module(modname)
    for name in _public_names(mod):
        obj = getattr(mod, name)
        if inspect.isfunction(obj):
            yield f"{modname}.{name}", obj
        elif inspect.isclass(obj) and not issubclass(obj, BaseException) and obj.__module__.startswith("kinchain"):
            for attr, raw in vars(obj).items():
                if attr.startswith("_"):
                    continue
                func = raw.__func__ if isinstance(raw, (classmethod, staticmethod)) else raw
                if inspect.isfunction(func):
                    yield f"{modname}.{name}.{attr}", func


def missing_examples(modules) -> list[str]:
    seen, missing = set(), []
    for modname in modules:
        for qualname, func in _functions(modname):
            home = f"{func.__module__}.{func.__qualname__}"
            if id(func) in seen or any(home.startswith(p) and home.endswith("." + n) for p, n in ALLOW):
                continue
            seen.add(id(func))
            if not _EXAMPLES.search(inspect.getdoc(func) or ""):
                missing.append(qualname)
    return missing


def test_modules_found_from_the_package():
    mods = public_modules()
    # the walk must reach subpackages and skip private modules
    assert {"kinchain.so3", "kinchain.robot.serial", "kinchain.traj", "kinchain.plot"} <= set(mods)
    assert not [m for m in mods if "._" in m]


def test_every_public_function_has_an_examples_section():
    missing = missing_examples(public_modules())
    assert not missing, (f"{len(missing)} public functions/methods without an 'Examples' section "
                         "(numpydoc, with a >>> line):\n" + "\n".join(missing))


def _documented(x):
    """Twice x.

    Examples
    --------
    >>> _documented(2)
    4
    """
    return 2 * x


def _undocumented(x):
    """Twice x (no example)."""
    return 2 * x


def test_the_check_can_fail(monkeypatch):
    import types

    fake = types.ModuleType("kinchain_fake")
    fake.__all__ = ["good", "bad", "Thing", "CONSTANT"]
    fake.good, fake.bad, fake.CONSTANT = _documented, _undocumented, 3

    class Thing:
        def method(self):
            """No example."""

        @classmethod
        def build(cls):
            """No example either."""

        @property
        def value(self):
            """A property: data, not checked."""
            return 1

    Thing.__module__ = "kinchain_fake"
    fake.Thing = Thing
    monkeypatch.setitem(__import__("sys").modules, "kinchain_fake", fake)
    assert missing_examples(["kinchain_fake"]) == ["kinchain_fake.bad", "kinchain_fake.Thing.method",
                                                   "kinchain_fake.Thing.build"]


@pytest.mark.parametrize("doc, ok", [
    ("Text.\n\nExamples\n--------\n>>> 1\n1\n", True),
    ("Text.\n\n>>> 1\n1\n", False),                      # a bare doctest is not a numpydoc section
    ("Text.\n\nExamples\n--------\nSee the README.\n", False),
])
def test_examples_pattern(doc, ok):
    assert bool(_EXAMPLES.search(doc)) is ok
