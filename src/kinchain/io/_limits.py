"""MoveIt's ``joint_limits.yaml``: velocity, acceleration, jerk (and position) limits by joint name.

`load_limits` returns a copy of a robot with the file's limits
(``robot.with_limits``). The file's layout, as MoveIt Setup Assistant writes it::

    joint_limits:
      panda_joint1:
        has_velocity_limits: true
        max_velocity: 2.175
        has_acceleration_limits: true
        max_acceleration: 3.75
        has_jerk_limits: false

``has_X_limits: true`` with ``max_X`` sets that limit, ``has_X_limits: false``
removes it (inf, as MoveIt reads it), a missing entry keeps the robot's value.
``has_position_limits`` with ``min_position``/``max_position`` sets ``qlim``.
Joints of the file the robot does not have (grippers, other groups) are
skipped; ``default_velocity_scaling_factor`` and the other top-level scaling
keys are MoveIt's planning-time options and are not applied.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping

from ..robot.serial import SerialRobot
from .tables import RobotFileError

__all__ = ["load_limits", "limits_from_dict"]

_KINDS = (("velocity", "vlim"), ("acceleration", "alim"), ("jerk", "jlim"))


def load_limits(robot: SerialRobot, path) -> SerialRobot:
    """A copy of `robot` with the limits of MoveIt's ``joint_limits.yaml`` (by joint name).

    Parameters
    ----------
    robot : SerialRobot
    path : str or os.PathLike
        The YAML file (needs PyYAML, the ``files`` extra).

    Returns
    -------
    SerialRobot
        ``robot.with_limits(...)`` with the file's values; see the module docstring for the rules.

    Raises
    ------
    RobotFileError
        (a ValueError) naming the file and joint for a limit <= 0, NaN or not a number, a file that is
        not such a mapping, or a file that names none of the robot's joints.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from kinchain import models
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "joint_limits.yaml"
    >>> _ = path.write_text('''joint_limits:
    ...   q2: {has_velocity_limits: true, max_velocity: 1.5, has_acceleration_limits: true, max_acceleration: 4}
    ... ''')
    >>> arm = load_limits(models.planar(3), path)
    >>> arm.vlim, arm.alim
    (array([inf, 1.5, inf]), array([inf,  4., inf]))
    """
    import yaml

    src = os.path.basename(os.fspath(path))
    with open(path, encoding="utf-8") as fh:
        try:
            data = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise RobotFileError(f"{src}: not valid YAML ({str(exc).splitlines()[0]}).") from None
    return limits_from_dict(robot, data, source=src)


def limits_from_dict(robot: SerialRobot, data, *, source: str = "joint_limits") -> SerialRobot:
    """`load_limits` for the mapping such a file holds (``{"joint_limits": {name: {...}}}``).

    Examples
    --------
    >>> from kinchain import models
    >>> ur5 = models.ur5()
    >>> slow = limits_from_dict(ur5, {"joint_limits": {"q1": {"has_velocity_limits": True, "max_velocity": 0.5}}})
    >>> slow.vlim.round(4)
    array([0.5   , 3.1416, 3.1416, 3.1416, 3.1416, 3.1416])
    """
    if not isinstance(robot, SerialRobot):
        raise TypeError(f"`robot` must be a kinchain.SerialRobot; got {type(robot).__name__}.")
    table = data.get("joint_limits") if isinstance(data, Mapping) else None
    if not isinstance(table, Mapping):
        raise RobotFileError(f"{source}: must hold a mapping `joint_limits: {{joint name: {{...}}}}`.")
    index = {name: i for i, name in enumerate(robot.joint_names)}
    out = {key: getattr(robot, key).copy() for _, key in _KINDS}
    qlim = robot.qlim.copy()
    used = 0
    for jname, entry in table.items():
        if jname not in index:
            continue
        where = f"{source}: joint {jname!r}"
        if not isinstance(entry, Mapping):
            raise RobotFileError(f"{where}: must be a mapping (has_velocity_limits, max_velocity, ...).")
        i, used = index[jname], used + 1
        for word, key in _KINDS:
            flag = entry.get(f"has_{word}_limits")
            if flag is None:
                continue
            if not isinstance(flag, bool):
                raise RobotFileError(f"{where}: `has_{word}_limits` must be true or false; got {flag!r}.")
            out[key][i] = _positive(entry.get(f"max_{word}"), f"max_{word}", where) if flag else math.inf
        if entry.get("has_position_limits") is True:
            lo, hi = (_number(entry.get(k), k, where) for k in ("min_position", "max_position"))
            if not lo <= hi:
                raise RobotFileError(f"{where}: `min_position` must be <= `max_position`; got {lo!r} > {hi!r}.")
            qlim[i] = (lo, hi)
    if not used:
        raise RobotFileError(f"{source}: names none of the robot's joints ({', '.join(robot.joint_names)}).")
    return robot.with_limits(qlim=qlim, **out)


def _number(value, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(float(value)):
        raise RobotFileError(f"{where}: `{key}` must be a number; got {value!r}.")
    return float(value)


def _positive(value, key: str, where: str) -> float:
    v = _number(value, key, where)
    if not v > 0:
        raise RobotFileError(f"{where}: `{key}` must be > 0; got {value!r}.")
    return v
