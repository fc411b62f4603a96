"""xacro expansion through the PyPI ``xacro`` package (the ``xacro`` extra), without ROS.

``$(find pkg)`` (and ``find('pkg')`` in expressions) resolve through the
folders of `package_dirs`, then ``ROS_PACKAGE_PATH`` (``_packages.find_package``);
xacro's own lookup (ament, ROS 2) is tried last when it is installed.
"""

from __future__ import annotations

import os

from ._errors import URDFError
from ._packages import find_package, search_dirs

__all__ = ["expand_xacro"]


def expand_xacro(path, xacro_args=None, package_dirs=None) -> str:
    """The URDF text a ``.xacro`` file expands to.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.xacro`` file (includes are relative to it).
    xacro_args : mapping of str to str, optional
        Values of the file's ``<xacro:arg>``s (``name:=value`` on xacro's command line).
    package_dirs : path or sequence of paths, optional
        Where ``$(find pkg)`` looks for ROS packages (then ``ROS_PACKAGE_PATH``).

    Returns
    -------
    str
        The expanded URDF.

    Raises
    ------
    ImportError
        Without the ``xacro`` package: ``pip install "kinchain[xacro]"``.
    URDFError
        A package that is not found, or any xacro error, naming the file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "one.urdf.xacro"
    >>> _ = path.write_text('''<robot name="one" xmlns:xacro="http://www.ros.org/wiki/xacro">
    ...   <xacro:property name="h" value="0.5"/>
    ...   <link name="a"/> <link name="b"/>
    ...   <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
    ...     <origin xyz="0 0 ${2 * h}"/></joint>
    ... </robot>''')
    >>> 'xyz="0 0 1.0"' in expand_xacro(path)
    True
    """
    try:
        import xacro
        from xacro import substitution_args as subst
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.split(".")[0] != "xacro":
            raise
        raise ImportError(f"{os.path.basename(os.fspath(path))}: expanding xacro files needs the xacro package; "
                          'install it with `pip install "kinchain[xacro]"`.') from None
    path = os.fspath(path)
    src = os.path.basename(path)
    dirs = search_dirs(package_dirs)
    missing: list[str] = []
    ros_find = subst._eval_find

    def find(pkg):
        found = find_package(pkg, dirs)
        if found is None:
            try:
                return ros_find(pkg)
            except Exception:   # noqa: BLE001 - ament missing or the package unknown to it
                missing.append(pkg)
                raise URDFError(f"package {pkg!r} not found") from None
        return found

    mappings = {str(k): str(v) for k, v in (xacro_args or {}).items()}
    saved = subst._eval_find, subst._eval_dict.get("find")
    subst._eval_find = find
    subst._eval_dict["find"] = find
    try:
        doc = xacro.process_file(path, mappings=mappings, verbosity=0)
    except Exception as exc:   # noqa: BLE001 - xacro raises many types; report one clear error
        if missing:
            where = ", ".join(dirs) if dirs else "none given"
            raise URDFError(f"{src}: $(find {missing[0]}): package {missing[0]!r} not found in `package_dirs` "
                            f"or ROS_PACKAGE_PATH (searched: {where}).") from None
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise URDFError(f"{src}: xacro failed: {msg}") from None
    finally:
        subst._eval_find = saved[0]
        subst._eval_dict["find"] = saved[1]
    return doc.toxml()
