"""ROS package lookup without ROS: ``$(find pkg)`` and ``package://pkg/...`` through folders.

A folder in `package_dirs` (then ``ROS_PACKAGE_PATH``, split on ``os.pathsep``)
is either the package itself (its name, or the ``<name>`` in its
``package.xml``, is `pkg`) or holds packages as subfolders.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable

__all__ = ["find_package", "resolve_uri", "search_dirs"]

_NAME = re.compile(rb"<name>\s*([^<\s]+)\s*</name>")


def search_dirs(package_dirs: Iterable | str | os.PathLike | None) -> list[str]:
    """`package_dirs` (one path or several) followed by the ``ROS_PACKAGE_PATH`` entries."""
    if package_dirs is None:
        dirs = []
    elif isinstance(package_dirs, (str, os.PathLike)):
        dirs = [os.fspath(package_dirs)]
    else:
        dirs = [os.fspath(d) for d in package_dirs]
    env = os.environ.get("ROS_PACKAGE_PATH", "")
    return dirs + [d for d in env.split(os.pathsep) if d]


def _package_name(folder: str) -> str | None:
    try:
        with open(os.path.join(folder, "package.xml"), "rb") as fh:
            m = _NAME.search(fh.read(65536))
    except OSError:
        return None
    return m.group(1).decode("utf-8", "replace") if m else None


def find_package(pkg: str, dirs: list[str]) -> str | None:
    """Absolute folder of ROS package `pkg` among `dirs` (see module docstring), or None."""
    for d in dirs:
        if not os.path.isdir(d):
            continue
        if os.path.basename(os.path.normpath(d)) == pkg or _package_name(d) == pkg:
            return os.path.abspath(d)
        sub = os.path.join(d, pkg)
        if os.path.isdir(sub):
            return os.path.abspath(sub)
    return None


def resolve_uri(uri: str, base_dir: str | None, dirs: list[str]) -> str | None:
    """Absolute path of a mesh URI (``package://``, ``file://``, relative to `base_dir`), or None."""
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://"):].partition("/")
        root = find_package(pkg, dirs) if pkg else None
        return None if root is None else os.path.join(root, *rest.split("/"))
    if uri.startswith("file://"):
        return os.path.abspath(uri[len("file://"):])
    if "://" in uri:
        return None
    if os.path.isabs(uri):
        return uri
    return None if base_dir is None else os.path.abspath(os.path.join(base_dir, uri))
