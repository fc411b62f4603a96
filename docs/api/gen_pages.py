"""Generate the documentation site's virtual pages at `mkdocs build` time (mkdocs-gen-files).

- ``index.md``: the README, with its ``docs/`` links made relative to the site; ``changelog.md``.
- ``api/<module>.md``: one API reference page per public module of kinchain, rendered by
  mkdocstrings from the numpydoc docstrings. The module list comes from the package itself
  (pkgutil), so a new public module (``kinchain.view``, ``kinchain.workspace``, ...) gets its
  page without an edit here or in mkdocs.yml.

Nothing is written to disk: mkdocs-gen-files keeps the pages in the build.
"""

from __future__ import annotations

import pathlib
import pkgutil
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
# kinchain.cli.<command> modules are argparse plumbing (documented by `kinchain --help`)
SKIP_PREFIXES = ("kinchain.cli.", "kinchain.urdf")   # cli: no API; urdf: the deprecated shim of io.urdf


def public_modules() -> list[str]:
    """Dotted names of kinchain's public modules (no part starting with an underscore), sorted."""
    names = ["kinchain"]
    for info in pkgutil.walk_packages([str(SRC / "kinchain")], prefix="kinchain."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts) or info.name.startswith(SKIP_PREFIXES):
            continue
        names.append(info.name)
    return sorted(names)


def readme_as_index(text: str) -> str:
    """The README with links into docs/ made relative to the site root (and CHANGELOG.md a page)."""
    return re.sub(r"\]\(docs/", "](", text).replace("](CHANGELOG.md)", "](changelog.md)")


def main() -> None:
    import mkdocs_gen_files

    with mkdocs_gen_files.open("index.md", "w") as f:
        f.write(readme_as_index((ROOT / "README.md").read_text()))
    with mkdocs_gen_files.open("changelog.md", "w") as f:
        f.write((ROOT / "CHANGELOG.md").read_text())

    modules = public_modules()
    with mkdocs_gen_files.open("api/index.md", "w") as f:
        f.write("# API reference\n\nGenerated from the docstrings (numpydoc). Conventions: "
                "[conventions](../conventions.md).\n\n")
        f.writelines(f"- [`{m}`]({m}.md)\n" for m in modules)
    for mod in modules:
        with mkdocs_gen_files.open(f"api/{mod}.md", "w") as f:
            f.write(f"# `{mod}`\n\n::: {mod}\n")


if __name__ == "<run_path>":   # how mkdocs-gen-files runs the script; pytest's doctest import skips this
    main()
