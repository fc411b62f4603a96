"""Robot files in one place: DH tables (YAML/JSON), URDF (import and export) and xacro.

`load_robot` reads any of them; the extension picks the format:

- ``.yaml``/``.yml``/``.json``: a DH table file (``kinchain.io.tables``, docs/robot-files.md);
- ``.urdf``: one chain of a URDF file (``kinchain.io.urdf``, docs/urdf.md);
- ``.xacro`` (e.g. ``robot.urdf.xacro``): expanded with the ``xacro`` extra, then read as URDF.

Writing: `save_robot` (DH tables; also ``robot.save``) and `to_urdf` (also ``robot.to_urdf``).

Examples
--------
>>> import tempfile, pathlib
>>> from kinchain import models
>>> path = pathlib.Path(tempfile.mkdtemp()) / "arm.json"
>>> arm = load_robot(save_robot(models.lecture_arm(), path))
>>> arm.name, arm.unit, arm.links == models.lecture_arm().links
('lecture_arm', 'mm', True)
"""

from __future__ import annotations

import pathlib

from ..robot.serial import SerialRobot
from ._errors import URDFError, URDFNotSupportedError, URDFWarning
from .tables import (
    TABLE_SUFFIXES,
    RobotFileError,
    load_table,
    robot_from_dict,
    robot_from_rows,
    robot_to_dict,
    save_robot,
)

__all__ = ["RobotFileError", "URDFError", "URDFNotSupportedError", "URDFWarning", "expand_xacro", "load_robot",
           "load_limits", "load_table", "load_urdf", "robot_from_dict", "robot_from_rows", "robot_to_dict",
           "save_robot",
           "to_urdf"]


def load_robot(path, base: str | None = None, tip: str | None = None, package_dirs=None,
               xacro_args=None) -> SerialRobot:
    """Read a robot from a DH table file (.yaml/.yml/.json), a URDF file (.urdf) or a xacro file (.xacro).

    Parameters
    ----------
    path : str or os.PathLike
        The file; its extension selects the format.
    base, tip : str, optional
        URDF/xacro: the links at the two ends of the chain (default: the root,
        and the only leaf reached through a moving joint); see `kinchain.io.urdf.load_urdf`.
    package_dirs : path or sequence of paths, optional
        URDF/xacro: folders holding ROS packages, for ``package://`` mesh paths and
        ``$(find pkg)`` (then ``ROS_PACKAGE_PATH``).
    xacro_args : mapping of str to str, optional
        xacro only: the file's arguments (``name:=value``).

    Returns
    -------
    SerialRobot

    Raises
    ------
    ValueError
        Unknown extension, or a malformed file (the message names the file and row or element;
        `RobotFileError` and `URDFError` are ValueErrors).
    TypeError
        URDF options given for a DH table file.
    ImportError
        A .yaml file without PyYAML (``pip install "kinchain[files]"``), or a .xacro file
        without xacro (``pip install "kinchain[xacro]"``).
    OSError
        The file cannot be read.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "slider.urdf"
    >>> _ = path.write_text('''<robot name="slider"><link name="rail"/><link name="cart"/>
    ...   <joint name="s" type="prismatic"><parent link="rail"/><child link="cart"/>
    ...     <limit lower="0" upper="2"/></joint></robot>''')
    >>> load_robot(path).fk([1.5])[:3, 3]
    array([1.5, 0. , 0. ])
    """
    path = pathlib.Path(path)
    name = path.name.lower()
    if name.endswith((".urdf", ".xacro")):
        from .urdf import load_urdf as _load_urdf

        return _load_urdf(path, base=base, tip=tip, package_dirs=package_dirs, xacro_args=xacro_args,
                          _stacklevel=3)
    if path.suffix.lower() not in TABLE_SUFFIXES:
        raise ValueError(f"`path` must end in .yaml, .yml, .json, .urdf or .xacro; got {path.name!r}.")
    given = [k for k, v in (("base", base), ("tip", tip), ("package_dirs", package_dirs),
                            ("xacro_args", xacro_args)) if v is not None]
    if given:
        raise TypeError(f"load_robot: {', '.join(given)} apply to .urdf and .xacro files only; "
                        f"{path.name!r} is a DH table file.")
    return load_table(path)


def __getattr__(name: str):
    # the URDF and xacro readers load on first use (``kinchain.io.load_urdf`` etc.)
    if name in ("load_urdf", "to_urdf"):
        from . import urdf

        return getattr(urdf, name)
    if name == "load_limits":
        from ._limits import load_limits

        return load_limits
    if name == "expand_xacro":
        from ._xacro import expand_xacro

        return expand_xacro
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
