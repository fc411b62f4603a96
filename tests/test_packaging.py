"""The release contract: README and .ci/run agree, one version source, package data by glob, lazy submodules."""

from __future__ import annotations

import importlib.metadata
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "sympy", "scipy", "numba", "yaml", "tqdm", "PIL")


def _ci_var(name: str) -> str:
    m = re.search(rf"^{name}='(.*)'$", (ROOT / ".ci" / "run").read_text(), re.MULTILINE)
    assert m, f".ci/run defines no {name}"
    return m.group(1)


def _readme_blocks() -> list[str]:
    return re.findall(r"```sh\n(.*?)\n```", (ROOT / "README.md").read_text(), re.DOTALL)


def test_ci_runs_the_readme_test_command_word_for_word():
    command = f"{_ci_var('README_INSTALL')} && {_ci_var('README_TEST')}"
    assert command in _readme_blocks(), f"README has no ```sh block equal to .ci/run's {command!r}"


def test_ci_clones_into_an_empty_folder_and_fails_on_no_tests():
    text = (ROOT / ".ci" / "run").read_text()
    assert re.search(r"git clone .*\"\$SRC\" \"\$CLONE\"", text) and "mktemp -d" in text
    assert "set -euo pipefail" in text          # any non-zero status, pytest's 5 included, stops the run
    for step in ("python -m build", "ruff check", "mypy src", "mkdocs build --strict", "kinchain\" fk lecture_arm",
                 "kinchain\" robots", ".ci/browser-setup"):
        assert step in text, step


# the folder beside the checkout that a session has and a plain clone does not (spelled in two parts,
# so that this file does not name it itself)
OUTSIDE = "../" + "shared"


def test_no_file_refers_outside_the_repository():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode:
        pytest.skip("not a git checkout")
    bad = []
    for rel in tracked.stdout.split():
        path = ROOT / rel
        if path.suffix in (".py", ".md", ".toml", ".yml", ".yaml", ".json", ".cfg") or rel.startswith(".ci/"):
            if OUTSIDE in path.read_text(errors="replace"):
                bad.append(rel)
    assert not bad, f"files referring to {OUTSIDE}: {bad}"


def test_version_has_one_source():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    import kinchain

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and "version" in meta["project"]["dynamic"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "kinchain.__version__"}
    # the installed metadata was read from the same attribute (a stale install fails here: reinstall)
    assert importlib.metadata.version("kinchain") == kinchain.__version__
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert re.search(rf"^## {re.escape(kinchain.__version__.split('.dev')[0])}\b", changelog, re.MULTILINE)


def test_package_data_is_a_glob():
    tomllib = pytest.importorskip("tomllib")
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = meta["tool"]["setuptools"]["package-data"]
    assert data == {"*": ["*"]}, "package data must be a glob so new non-.py files (view templates) ship"
    assert (ROOT / "src" / "kinchain" / "py.typed").exists()


def test_every_public_submodule_is_a_lazy_attribute():
    """After a bare `import kinchain`, kinchain.<module> works for every public submodule (found by pkgutil)."""
    import pkgutil

    import kinchain

    names = [m.name for m in pkgutil.iter_modules(kinchain.__path__) if not m.name.startswith("_")]
    assert {"plot", "traj", "models", "io", "symbolic", "frames", "robot"} <= set(names)
    code = ("import kinchain, sys\n"
            f"for name in {names!r}:\n"
            "    assert getattr(kinchain, name).__name__ == 'kinchain.' + name, name\n"
            "    assert name in dir(kinchain), name\n"
            "assert callable(kinchain.plot.robot) and callable(kinchain.traj.quintic)\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_lazy_attributes_stay_lazy_and_unknown_names_raise():
    code = ("import kinchain, sys\n"
            "print(','.join(m for m in sys.modules if m.startswith('kinchain.') and m not in "
            "('kinchain.so3', 'kinchain.se3', 'kinchain._checks')))\n"
            "kinchain.plot\n"
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, heavy = (out.stdout.split("\n") + [""])[:2]
    assert before == "", f"`import kinchain` imported {before}"
    assert heavy == "", f"`kinchain.plot` loaded {heavy} at import"
    import kinchain

    with pytest.raises(AttributeError, match="module 'kinchain' has no attribute 'nonexistent'"):
        kinchain.nonexistent
    with pytest.raises(AttributeError, match="has no attribute '_checks_private'"):
        kinchain._checks_private


# design notes that lived beside the repository once; spelled in parts so that this file does not cite them
UNSHIPPED = ("STYLE" + ".md", "API" + ".md")


def test_cited_design_notes_are_in_the_repository():
    """Code, docs and pyproject.toml cite only files a clone has (docs/design.md holds the design rules).

    CHANGELOG.md is history (its entries say what a release changed, in the words of the time) and
    is edited by the maintainer only.
    """
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode:
        pytest.skip("not a git checkout")
    files = set(tracked.stdout.split())
    assert "docs/design.md" in files or (ROOT / "docs" / "design.md").exists()
    bad = []
    for rel in sorted(files - {"CHANGELOG.md"}):
        path = ROOT / rel
        if path.suffix in (".py", ".md", ".toml", ".yml", ".yaml", ".cfg", ".txt", ".js", ".html"):
            text = path.read_text(errors="replace")
            bad += [f"{rel}: {name}" for name in UNSHIPPED if name in text and not (ROOT / name).exists()]
    assert not bad, f"citations of files that are not in the repository: {bad}"
