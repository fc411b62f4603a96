"""DH table files in YAML or JSON: `load_table`, `save_robot`, and the mapping behind them.

The file format is documented in ``docs/robot-files.md``. A DH table file is a
mapping with the keys ``name``, ``convention``, ``unit``, ``angles`` (deg or
rad; applies to ``alpha``, ``theta``, a revolute joint's ``offset``,
revolute limits and the revolute entries of ``configs``), ``links`` (one mapping per joint with
``a, alpha, d, theta, joint`` and optional ``offset, qlim, name`` and ``vlim, alim, jlim``, the joint's
velocity, acceleration and jerk limits per s, s^2, s^3, in `angles` per second for revolute joints) and the
optional ``configs``, ``base`` and ``tool`` (4x4 lists). Every error names
the file and the row, e.g. ``arm.yaml: links[2]: `joint` must be 'revolute'
or 'prismatic'; got 'rev'.``

``load_table(save_robot(robot, path))`` rebuilds an identical robot: same
links, limits, configurations, base, tool, name, unit and convention.
`kinchain.load_robot` dispatches here for .yaml/.yml/.json files.

Examples
--------
>>> import tempfile, pathlib
>>> from kinchain import models
>>> path = pathlib.Path(tempfile.mkdtemp()) / "arm.json"
>>> arm = load_table(save_robot(models.lecture_arm(), path))
>>> arm.name, arm.unit, arm.links == models.lecture_arm().links
('lecture_arm', 'mm', True)
"""

from __future__ import annotations

import json
import math
import numbers
import pathlib
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..robot.link import JOINT_TYPES, Link
from ..robot.serial import UNITS, SerialRobot

__all__ = ["RobotFileError", "load_table", "robot_from_dict", "robot_from_rows", "robot_to_dict", "save_robot"]

ROBOT_KEYS = ("name", "convention", "unit", "angles", "links", "configs", "base", "tool")
RATE_KEYS = ("vlim", "alim", "jlim")
LINK_KEYS = ("a", "alpha", "d", "theta", "joint", "offset", "qlim", "name") + RATE_KEYS
REQUIRED_LINK_KEYS = ("a", "alpha", "d", "theta", "joint")
_PLAIN_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")
_YAML_WORDS = ("y", "n", "yes", "no", "true", "false", "on", "off", "null")
_NUMBER = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$")


class RobotFileError(ValueError):
    """A malformed robot file or DH table; the message names the file (or source) and the row."""

    __module__ = "kinchain.io"   # the public path (tracebacks, pickling)


def _rad(x: float, deg: bool) -> float:
    return x * (math.pi / 180.0) if deg else x


# -- reading ---------------------------------------------------------------------------

TABLE_SUFFIXES = (".yaml", ".yml", ".json")


def load_table(path) -> SerialRobot:
    """Read a robot from a DH table file (.yaml/.yml/.json; see docs/robot-files.md).

    Parameters
    ----------
    path : str or os.PathLike
        The file; its extension selects YAML or JSON.

    Returns
    -------
    SerialRobot

    Raises
    ------
    ValueError
        Unknown extension, or a malformed file (`RobotFileError`, naming the file and row).
    ImportError
        A .yaml file without PyYAML (``pip install 'kinchain[files]'``).
    OSError
        The file cannot be read.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "two.json"
    >>> _ = path.write_text('{"unit": "m", "angles": "deg", "links": ['
    ...                     '{"a": 1, "alpha": 0, "d": 0, "theta": 0, "joint": "revolute"},'
    ...                     '{"a": 1, "alpha": 0, "d": 0, "theta": 0, "joint": "revolute"}]}')
    >>> arm = load_table(path)
    >>> arm.name, arm.fk([0.0, 0.0])[:3, 3]
    ('two', array([2., 0., 0.]))
    """
    path = pathlib.Path(path)
    ext = path.suffix.lower()
    if ext not in TABLE_SUFFIXES:
        raise ValueError(f"`path` must end in .yaml, .yml or .json; got {path.name!r}.")
    text = path.read_text(encoding="utf-8")
    data = _parse_yaml(text, path.name) if ext in (".yaml", ".yml") else _parse_json(text, path.name)
    return robot_from_dict(data, source=path.name, default_name=path.stem)


def _parse_yaml(text: str, source: str):
    try:
        import yaml
    except ModuleNotFoundError:
        raise ImportError(f"{_pre(source)}reading YAML needs PyYAML; install it with "
                          "`pip install 'kinchain[files]'` (or use a .json file).") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()
        raise RobotFileError(f"{_pre(source)}not valid YAML: {' '.join(first[:3])}") from None


def _parse_json(text: str, source: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RobotFileError(f"{_pre(source)}not valid JSON: {exc.msg} (line {exc.lineno}, "
                             f"column {exc.colno}).") from None


def robot_from_dict(data: Any, *, source: str = "robot", default_name: str = "") -> SerialRobot:
    """Build a robot from the mapping a DH table file holds (see docs/robot-files.md).

    Parameters
    ----------
    data : mapping
        Keys as in the file format; ``links``, ``unit`` and ``angles`` are required.
    source : str
        Names the origin in error messages (the file name).
    default_name : str
        Used when `data` has no ``name``.

    Returns
    -------
    SerialRobot

    Examples
    --------
    >>> data = {"name": "two_link", "unit": "m", "angles": "deg",
    ...         "links": [{"a": 1, "alpha": 0, "d": 0, "theta": 0, "joint": "revolute", "qlim": [-90, 90]},
    ...                   {"a": 1, "alpha": 0, "d": 0, "theta": 0, "joint": "revolute"}]}
    >>> arm = robot_from_dict(data)
    >>> arm.name, arm.qlim[0].round(4), arm.fk([0.0, np.pi / 2])[:3, 3].round(12)
    ('two_link', array([-1.5708,  1.5708]), array([1., 1., 0.]))
    """
    if not isinstance(data, Mapping):
        raise RobotFileError(f"{_pre(source)}must hold a mapping with keys {', '.join(ROBOT_KEYS)}; "
                             f"got {type(data).__name__}.")
    unknown = [k for k in data if k not in ROBOT_KEYS]
    if unknown:
        raise RobotFileError(f"{_pre(source)}unknown key {unknown[0]!r}; allowed: {', '.join(ROBOT_KEYS)}.")
    for key in ("links", "unit", "angles"):
        if key not in data:
            raise RobotFileError(f"{_pre(source)}missing key `{key}`.")
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise RobotFileError(f"{_pre(source)}`name` must be a string; got {name!r}.")
    return robot_from_rows(data["links"], convention=data.get("convention", "standard"),
                           angles=data["angles"], unit=data["unit"], base=data.get("base"),
                           tool=data.get("tool"), name=name, configs=data.get("configs"),
                           source=source, rows_key="links")


def robot_from_rows(rows: Sequence, *, convention: str = "standard", angles: str = "rad",
                    unit: str = "m", base=None, tool=None, name: str = "",
                    configs: Mapping | None = None, source: str = "",
                    rows_key: str = "rows") -> SerialRobot:
    """Build a robot from DH rows (mappings with a, alpha, d, theta, joint[, offset, qlim, name]).

    This is what ``SerialRobot.from_dh_table`` and the file readers call.
    Angles (alpha, theta, a revolute joint's offset, revolute limits and
    revolute config entries) are in `angles` ("deg" or "rad"); lengths in `unit`. Errors name
    `source` and the row, e.g. ``rows[1]: `a` must be a number; got 'x'.``

    Examples
    --------
    >>> rows = [{"a": 0.5, "alpha": 90, "d": 0.2, "theta": 0, "joint": "revolute"},
    ...         {"a": 0, "alpha": 0, "d": 0, "theta": 0, "joint": "prismatic", "qlim": [0, 0.3]}]
    >>> arm = robot_from_rows(rows, angles="deg", name="rp")
    >>> arm.n, arm.revolute.tolist(), arm.qlim[1].tolist()            # the prismatic limit stays in m
    (2, [True, False], [0.0, 0.3])
    """
    _choice(convention, "convention", ("standard", "modified"), source)
    _choice(angles, "angles", ("deg", "rad"), source)
    _choice(unit, "unit", UNITS, source)
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence) or not rows:
        raise RobotFileError(f"{_pre(source)}`{rows_key}` must be a non-empty list of rows; got {rows!r}.")
    deg = angles == "deg"
    links = [_link(row, deg, f"{_pre(source)}{rows_key}[{i}]") for i, row in enumerate(rows)]
    rates = {k: [_rate(row.get(k), k, deg and lk.is_revolute, f"{_pre(source)}{rows_key}[{i}]")
                 for i, (row, lk) in enumerate(zip(rows, links))] for k in RATE_KEYS}
    revolute = np.array([lk.is_revolute for lk in links])
    cfg = _configs(configs, revolute, deg, source)
    poses = {k: _pose(v, k, source) for k, v in (("base", base), ("tool", tool))}
    try:
        return SerialRobot(links, convention=convention, base=poses["base"], tool=poses["tool"],
                           name=name, unit=unit, configs=cfg, **rates)
    except (ValueError, TypeError) as exc:
        raise RobotFileError(f"{_pre(source)}{exc}") from None


def _pre(source: str) -> str:
    return f"{source}: " if source else ""


def _choice(value, key, choices, source):
    if not isinstance(value, str) or value not in choices:
        listed = " or ".join(", ".join(repr(c) for c in choices).rsplit(", ", 1))
        raise RobotFileError(f"{_pre(source)}`{key}` must be {listed}; got {value!r}.")


def _number(value, key: str, where: str) -> float:
    if isinstance(value, str) and _NUMBER.match(value):
        value = float(value)   # e.g. YAML 1.1 reads 1e-3 (no dot) as text
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise RobotFileError(f"{_pre(where)}`{key}` must be a number; got {value!r}.")
    v = float(value)
    if not math.isfinite(v):
        raise RobotFileError(f"{_pre(where)}`{key}` must be finite; got {value!r}.")
    return v


def _link(row, deg: bool, where: str) -> Link:
    if not isinstance(row, Mapping):
        raise RobotFileError(f"{_pre(where)}must be a mapping with keys {', '.join(REQUIRED_LINK_KEYS)}; "
                             f"got {row!r}.")
    unknown = [k for k in row if k not in LINK_KEYS]
    if unknown:
        raise RobotFileError(f"{_pre(where)}unknown key {unknown[0]!r}; allowed: {', '.join(LINK_KEYS)}.")
    missing = [k for k in REQUIRED_LINK_KEYS if k not in row]
    if missing:
        raise RobotFileError(f"{_pre(where)}missing `{missing[0]}` (every row needs "
                             f"{', '.join(REQUIRED_LINK_KEYS)}).")
    joint = row["joint"]
    if joint not in JOINT_TYPES:
        raise RobotFileError(f"{_pre(where)}`joint` must be 'revolute' or 'prismatic'; got {joint!r}.")
    vals = {k: _number(row[k], k, where) for k in ("a", "alpha", "d", "theta")}
    vals["offset"] = _number(row.get("offset", 0.0), "offset", where)
    for k in _angle_keys(joint):
        vals[k] = _rad(vals[k], deg)
    qlim = _qlim(row.get("qlim"), deg and joint == "revolute", where)
    name = row.get("name")
    if name is not None and not isinstance(name, str):
        raise RobotFileError(f"{_pre(where)}`name` must be a string; got {name!r}.")
    return Link(joint=joint, qlim=qlim, name=name, **vals)


def _angle_keys(joint: str) -> tuple[str, ...]:
    """Row entries that are angles: a prismatic joint's offset is a length (it adds to d)."""
    return ("alpha", "theta", "offset") if joint == "revolute" else ("alpha", "theta")


def _qlim(value, deg: bool, where: str):
    if value is None:
        return None
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence) or len(value) != 2:
        raise RobotFileError(f"{_pre(where)}`qlim` must be [lower, upper]; got {value!r}.")
    bounds = [sign * math.inf if v is None else _rad(_number(v, "qlim", where), deg)
              for v, sign in zip(value, (-1, 1))]
    if not bounds[0] <= bounds[1]:
        raise RobotFileError(f"{_pre(where)}`qlim` must have lower <= upper; got {list(value)!r}.")
    return tuple(bounds)


def _rate(value, key: str, deg: bool, where: str) -> float:
    """A row's vlim/alim/jlim: missing or null is unknown (inf); else a number > 0 (in deg per s^k with `deg`)."""
    if value is None:
        return math.inf
    if isinstance(value, str) and value.strip().lower() in (".inf", "inf"):
        return math.inf
    v = _number(value, key, where) if not (isinstance(value, float) and math.isinf(value)) else value
    if not v > 0:
        raise RobotFileError(f"{_pre(where)}`{key}` must be > 0 (omit it when unknown); got {value!r}.")
    return _rad(v, deg) if math.isfinite(v) else math.inf


def _configs(configs, revolute: np.ndarray, deg: bool, source: str) -> dict:
    if configs is None:
        return {}
    if not isinstance(configs, Mapping):
        raise RobotFileError(f"{_pre(source)}`configs` must map names to joint lists; got {configs!r}.")
    n, out = len(revolute), {}
    for key, q in configs.items():
        where = f"{_pre(source)}configs[{key!r}]"
        if isinstance(q, (str, bytes, Mapping)) or not isinstance(q, Sequence) or len(q) != n:
            raise RobotFileError(f"{_pre(where)}must be a list of {n} joint values; got {q!r}.")
        vals = [_number(v, "q", where) for v in q]
        out[str(key)] = np.array([_rad(v, deg and r) for v, r in zip(vals, revolute)])
    return out


def _pose(T, key: str, source: str):
    if T is None:
        return None
    ok = (isinstance(T, Sequence) and not isinstance(T, str) and len(T) == 4
          and all(isinstance(r, Sequence) and not isinstance(r, str) and len(r) == 4 for r in T))
    if not ok:
        raise RobotFileError(f"{_pre(source)}`{key}` must be a 4x4 list of numbers; got {T!r}.")
    return np.array([[_number(v, key, source) for v in r] for r in T])


# -- writing ---------------------------------------------------------------------------

def save_robot(robot: SerialRobot, path, *, angles: str | None = None) -> pathlib.Path:
    """Write a DH-built robot to a .yaml/.yml or .json DH table file.

    Parameters
    ----------
    robot : SerialRobot
        Must have been built from DH rows (``robot.links`` is not None).
    path : str or os.PathLike
        Target file; the extension selects the format.
    angles : {"deg", "rad"}, optional
        Angle unit written to the file. By default "deg" when every angle
        survives the round trip rad -> deg -> rad exactly, else "rad", so that
        `load_robot` rebuilds an identical robot.

    Returns
    -------
    pathlib.Path
        `path`.

    Examples
    --------
    >>> import tempfile
    >>> from kinchain import models
    >>> arm = models.lecture_arm()
    >>> path = save_robot(arm, pathlib.Path(tempfile.mkdtemp()) / "arm.json")
    >>> again = load_table(path)
    >>> again.name, bool(np.allclose(again.fk([0.1, 0.2, 0.3, 0.4]), arm.fk([0.1, 0.2, 0.3, 0.4])))
    ('lecture_arm', True)
    """
    path = pathlib.Path(path)
    ext = path.suffix.lower()
    if ext not in (".yaml", ".yml", ".json"):
        raise ValueError(f"`path` must end in .yaml, .yml or .json; got {path.name!r}.")
    data = robot_to_dict(robot, angles=angles)
    text = _yaml_text(data) if ext in (".yaml", ".yml") else json.dumps(data, indent=2) + "\n"
    path.write_text(text, encoding="utf-8")
    return path


def robot_to_dict(robot: SerialRobot, *, angles: str | None = None) -> dict:
    """The file mapping of a DH-built robot (the inverse of `robot_from_dict`).

    See `save_robot` for `angles`.

    Examples
    --------
    >>> from kinchain import models
    >>> d = robot_to_dict(models.lecture_arm())
    >>> d["unit"], d["angles"], d["links"][0]["a"], d["links"][0]["alpha"]
    ('mm', 'deg', 20, -90)
    >>> robot_from_dict(d).name
    'lecture_arm'
    """
    if not isinstance(robot, SerialRobot):
        raise TypeError(f"`robot` must be a kinchain.SerialRobot; got {type(robot).__name__}.")
    if robot.links is None:
        raise ValueError(f"`robot` {robot.name!r} was not built from DH rows, so it has no DH "
                         "table to save; export it as URDF instead.")
    exact = _to_deg_table(robot)
    if angles is None:
        angles = "deg" if exact is not None else "rad"
    if angles not in ("deg", "rad"):
        raise ValueError(f"`angles` must be 'deg' or 'rad'; got {angles!r}.")
    conv = _plain if angles == "rad" else (exact or _deg_converter(exact=False))
    rows = [_row_dict(lk, conv) for lk in robot.links]
    for k in RATE_KEYS:
        for row, lk, v in zip(rows, robot.links, getattr(robot, k).tolist()):
            if math.isfinite(v):
                row[k] = (conv if lk.is_revolute else _plain)(v)
    data: dict[str, Any] = {"name": robot.name, "convention": robot.convention, "unit": robot.unit,
            "angles": angles, "links": rows}
    if robot.configs:
        data["configs"] = {k: [conv(v) if r else _plain(v) for v, r in zip(q.tolist(), robot.revolute)]
                           for k, q in robot.configs.items()}
    for key, T in (("base", robot.chain.base), ("tool", robot.chain.tool)):
        if not np.array_equal(T, np.eye(4)):
            data[key] = [[_plain(v) for v in r] for r in T.tolist()]
    return data


def _row_dict(lk: Link, conv) -> dict:
    angle_keys = _angle_keys(lk.joint)
    row = {k: (conv if k in angle_keys else _plain)(getattr(lk, k)) for k in ("a", "alpha", "d", "theta")}
    row["joint"] = lk.joint
    if lk.offset != 0.0:
        row["offset"] = (conv if "offset" in angle_keys else _plain)(lk.offset)
    if lk.qlim is not None:
        c = conv if lk.is_revolute else _plain
        row["qlim"] = [None if math.isinf(v) else c(v) for v in lk.qlim]
    if lk.name is not None:
        row["name"] = lk.name
    return row


def _plain(v: float):
    """A float as written: integral values as int (prettier, and reads back equal)."""
    v = float(v)
    return int(v) if v.is_integer() and abs(v) < 1e15 else v


def _deg_converter(exact: bool):
    def conv(v: float):
        d = math.degrees(v)
        for k in range(13):
            c = round(d, k)
            if _rad(c, True) == v:
                return _plain(c)
        if exact and _rad(d, True) != v:
            raise ArithmeticError
        return _plain(d)
    return conv


def _to_deg_table(robot: SerialRobot):
    """A rad -> deg converter if every angle of `robot` round-trips exactly, else None."""
    conv = _deg_converter(exact=True)
    values = []
    for lk in robot.links or ():
        values += [getattr(lk, k) for k in _angle_keys(lk.joint)]
        if lk.is_revolute and lk.qlim is not None:
            values += [v for v in lk.qlim if not math.isinf(v)]
    for k in RATE_KEYS:
        values += [v for v in getattr(robot, k)[robot.revolute].tolist() if math.isfinite(v)]
    for q in robot.configs.values():
        values += q[robot.revolute].tolist()
    try:
        for v in values:
            conv(v)
    except ArithmeticError:
        return None
    return conv


def _yaml_scalar(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, str):
        plain = _PLAIN_WORD.match(v) and v.lower() not in _YAML_WORDS
        return v if plain else json.dumps(v)   # else a double-quoted YAML scalar
    if isinstance(v, int):
        return str(v)
    text = repr(float(v))
    if "e" in text and "." not in text.split("e")[0]:
        text = text.replace("e", ".0e")   # YAML 1.1 floats need a dot
    if "e" in text and text.split("e")[1][0] not in "+-":
        text = text.replace("e", "e+")
    return text


def _yaml_flow(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_yaml_flow(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_yaml_flow(x) for x in v) + "]"
    return _yaml_scalar(v)


def _yaml_text(data: dict) -> str:
    """The file as YAML, one flow mapping per link row (as in docs/robot-files.md)."""
    lines = [f"{k}: {_yaml_scalar(data[k])}" for k in ("name", "convention", "unit", "angles")]
    lines.append("links:")
    lines += [f"  - {_yaml_flow(row)}" for row in data["links"]]
    if "configs" in data:
        lines.append("configs:")
        lines += [f"  {_yaml_scalar(k)}: {_yaml_flow(q)}" for k, q in data["configs"].items()]
    for key in ("base", "tool"):
        if key in data:
            lines.append(f"{key}:")
            lines += [f"  - {_yaml_flow(r)}" for r in data[key]]
    return "\n".join(lines) + "\n"
