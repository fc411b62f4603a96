"""Pictures with matplotlib: the arm in 3D with its frames, animations, a live teach panel.

matplotlib is imported inside the functions (install the ``plot`` extra).
Nothing here calls ``plt.show()``: in a notebook the figure appears by
itself, in a script call ``plt.show()`` or ``fig.savefig(...)`` yourself.
Headless (no display) matplotlib falls back to the Agg backend, so every
function also works in CI and over ssh.

Frame triads are drawn x/y/z = red/green/blue. Joint markers follow the
compiled chain (``robot.chain``), so they sit on the true joint axes for
standard DH, modified DH and URDF robots alike: revolute joints are
cylinders along their axis, prismatic joints are boxes.

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> from kinchain import Link, SerialRobot, plot
>>> arm = SerialRobot([Link(a=1.0), Link(a=1.0)], name="two_link")
>>> ax = plot.robot(arm, [0.0, 90.0], degrees=True)
>>> ax.get_xlabel()
'x [m]'
>>> ax.get_title()
'two_link  q = (0°, 90°)'
>>> import matplotlib.pyplot as plt; plt.close(ax.figure)
"""

from __future__ import annotations

import os
import pathlib
import sys

import numpy as np
from numpy.typing import ArrayLike

from ._checks import as_batch, check_finite, check_positive
from . import se3

__all__ = ["robot", "frame", "frames", "animate", "teach", "Teach", "workspace", "trajectory",
           "LINK_COLOR", "REVOLUTE_COLOR", "PRISMATIC_COLOR", "AXIS_COLORS"]

LINK_COLOR = "#7b2d8e"                  # the lecture's purple arm
REVOLUTE_COLOR = "#f0a020"              # cylinders
PRISMATIC_COLOR = "#20a0a0"             # boxes
TRACE_COLOR = "#606060"
AXIS_COLORS = ("#e00000", "#00a000", "#0000e0")   # x, y, z
_SIDES = 16                             # polygon sides of a joint cylinder


# -- geometry (plain NumPy, batched) ------------------------------------------
def _geometry(rob, q: np.ndarray) -> dict:
    """Points and joint placements for q (..., n), all in the base frame."""
    ch = rob.chain
    T_all = rob.fk_all(q)                                    # (..., m + 1, 4, 4)
    T_joint = T_all[..., :-1, :, :] @ ch.pre                 # joint frames before motion
    axes = np.einsum("...ij,...j->...i", T_joint[..., :3, :3], ch.axis)
    T_flange = T_all[..., -1, :, :] @ se3.inv(ch.tool)
    link_origins = np.concatenate([T_all[..., :-1, :3, 3], T_flange[..., None, :3, 3]], axis=-2)
    # polyline: base, then per joint its origin and the next link frame, then the tool
    path = np.stack([T_joint[..., :3, 3], link_origins[..., 1:, :]], axis=-2)
    path = path.reshape(path.shape[:-3] + (-1, 3))
    path = np.concatenate([link_origins[..., :1, :], path, T_all[..., -1:, :3, 3]], axis=-2)
    return {"T_all": T_all, "T_flange": T_flange, "joint_origin": T_joint[..., :3, 3],
            "joint_axis": axes, "path": path}


def _reach(rob) -> float:
    """Upper bound of the base-to-tool distance (for sizes and fixed view limits)."""
    ch = rob.chain
    lengths = (np.linalg.norm(ch.pre[:, :3, 3], axis=-1).sum() + np.linalg.norm(ch.post[:, :3, 3], axis=-1).sum()
               + np.linalg.norm(ch.tool[:3, 3]) + np.abs(ch.qoffset[ch.prismatic]).sum())
    lim = np.abs(rob.qlim[~rob.revolute])
    lengths += lim[np.isfinite(lim)].max(initial=0.0) * lim.shape[0]
    return float(lengths) if lengths > 0 else 1.0


def _perpendiculars(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors u, v (k, 3) completing each unit axis (k, 3) to a right-handed basis."""
    helper = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    return u, np.cross(axis, u)


def _cylinders(center, axis, radius, length) -> list:
    """Side quads and end caps of k cylinders: a list of (4 or _SIDES, 3) polygons."""
    if len(center) == 0:
        return []
    u, v = _perpendiculars(axis)
    t = np.linspace(0.0, 2.0 * np.pi, _SIDES, endpoint=False)
    ring = radius * (np.cos(t)[None, :, None] * u[:, None, :] + np.sin(t)[None, :, None] * v[:, None, :])
    lo = center[:, None, :] - 0.5 * length * axis[:, None, :] + ring          # (k, S, 3)
    hi = lo + length * axis[:, None, :]
    nxt = np.roll(np.arange(_SIDES), -1)
    quads = np.stack([lo, lo[:, nxt], hi[:, nxt], hi], axis=-2)              # (k, S, 4, 3)
    polys = []
    for i in range(len(center)):
        polys.extend(quads[i])
        polys.extend([lo[i], hi[i]])
    return polys


def _boxes(center, axis, size) -> list:
    """Six faces of k boxes elongated along their axes."""
    if len(center) == 0:
        return []
    u, v = _perpendiculars(axis)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    half = np.array([0.5 * size, 0.5 * size, 0.8 * size])
    corners = center[:, None, :] + (signs * half) @ np.stack([u, v, axis], axis=-2)   # (k, 8, 3)
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [corners[i, list(f)] for i in range(len(center)) for f in faces]


def _shade(polys: list, color) -> np.ndarray:
    """Face colours (k, 4): `color` darkened by the angle to a fixed light direction."""
    from matplotlib.colors import to_rgba
    rgba = np.array(to_rgba(color))
    if not polys:
        return np.zeros((0, 4))
    normals = np.array([np.cross(p[1] - p[0], p[2] - p[0]) for p in polys])
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-300)
    light = np.array([-0.4, -0.5, 0.77])
    k = 0.55 + 0.45 * np.abs(normals @ light)
    out = np.tile(rgba, (len(polys), 1))
    out[:, :3] *= k[:, None]
    return out


def _triad_segments(T: np.ndarray, length: float) -> np.ndarray:
    """Segments (3k, 2, 3) for frames T (k, 4, 4): origin to origin + length * axis."""
    origin = T[:, None, :3, 3]                                   # (k, 1, 3)
    tips = origin + length * np.swapaxes(T[:, :3, :3], -1, -2)   # rows = x, y, z axes
    seg = np.stack([np.broadcast_to(origin, tips.shape), tips], axis=-2)   # (k, 3, 2, 3)
    return seg.reshape(-1, 2, 3)


# -- matplotlib plumbing ----------------------------------------------------------
def _axes3d(ax, figsize=(6.0, 6.0)):
    """The given 3D Axes, or a new pyplot figure with one (so notebooks display it)."""
    if ax is None:
        import matplotlib.pyplot as plt
        fig = plt.figure(figsize=figsize)
        ax = fig.add_subplot(projection="3d")
        ax.computed_zorder = False   # joints over links, frames over both
        return ax
    if not hasattr(ax, "get_proj") or not hasattr(ax, "set_zlim"):
        raise TypeError(f"`ax` must be a 3D Axes (add_subplot(projection='3d')); got {type(ax).__name__}.")
    return ax


def _set_cube(ax, points: np.ndarray, unit: str | None, *, keep: bool = False, center=None, half=None) -> None:
    """Equal aspect: a cube around `points` (or center +- half), axis labels with the unit.

    With `keep` the cube also holds the current limits (drawing into axes that
    already show something); labels are set only when `unit` is given.
    """
    from matplotlib.ticker import MaxNLocator
    pts = points.reshape(-1, 3)
    if keep:
        pts = np.concatenate([pts, np.array([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()]).T])
    if center is None:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        center = 0.5 * (lo + hi)
        half = (0.5 if keep else 0.55) * max(float(np.max(hi - lo)), 1e-9)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), center):
        setter(c - half, c + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=5))
    if unit is not None:
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
        ax.set_zlabel(f"z [{unit}]")


def _q_title(rob, q: np.ndarray) -> str:
    """'name  q = (0°, -90°, 12.5 mm)' for one configuration q (n,) in rad / unit."""
    parts = [f"{np.rad2deg(v) + 0.0:.4g}°" if rev else f"{v + 0.0:.4g} {rob.unit}"
             for v, rev in zip(q, rob.revolute)]
    return f"{rob.name + '  ' if rob.name else ''}q = ({', '.join(parts)})"


class _Arm:
    """The artists of one drawn pose; `update(geom)` moves them in place (teach, animate)."""

    def __init__(self, ax, rob, geom: dict, *, size: float, color, frames: bool, link_frames: bool,
                 joints: bool = True):
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
        self.rob, self.size = rob, size
        self.frames, self.link_frames, self.joints = frames, link_frames, joints
        path = geom["path"]
        (self.links,) = ax.plot(path[:, 0], path[:, 1], path[:, 2], color=color, lw=5.0,
                                solid_capstyle="round", zorder=2, gid="kinchain-links")
        self.revolute = Poly3DCollection([], edgecolor="none", zorder=3, gid="kinchain-revolute")
        self.prismatic = Poly3DCollection([], edgecolor="none", zorder=3, gid="kinchain-prismatic")
        self.triads = Line3DCollection([], linewidths=2.5, zorder=4, gid="kinchain-frames")
        for art in (self.revolute, self.prismatic, self.triads):
            ax.add_collection(art, autolim=False)
        self.update(geom)

    def update(self, geom: dict) -> None:
        path = geom["path"]
        self.links.set_data_3d(path[:, 0], path[:, 1], path[:, 2])
        prism = self.rob.chain.prismatic
        origin, axis = geom["joint_origin"], geom["joint_axis"]
        s = self.size if self.joints else 0.0
        cyl = _cylinders(origin[~prism], axis[~prism], 0.03 * s, 0.1 * s) if s else []
        box = _boxes(origin[prism], axis[prism], 0.07 * s) if s else []
        self.revolute.set_verts(cyl)
        self.revolute.set_facecolor(_shade(cyl, REVOLUTE_COLOR))
        self.prismatic.set_verts(box)
        self.prismatic.set_facecolor(_shade(box, PRISMATIC_COLOR))
        T_all = geom["T_all"]
        big = [T_all[0], T_all[-1]] if self.frames else []          # base and tool
        small = list(T_all[1:-1]) if self.link_frames else []
        if self.link_frames and not np.allclose(self.rob.chain.tool, np.eye(4)):
            small.append(geom["T_flange"])
        self.segments = segs = np.concatenate([np.zeros((0, 2, 3))] + [
            _triad_segments(np.array(Ts), k * self.size) for Ts, k in ((big, 0.18), (small, 0.1)) if Ts])
        self.triads.set_segments(segs)
        self.triads.set_color([AXIS_COLORS[i % 3] for i in range(len(segs))])


def _robot_q(rob, q, degrees: bool) -> np.ndarray:
    if not hasattr(rob, "chain") or not hasattr(rob, "fk_all"):
        raise TypeError(f"`robot` must be a kinchain.SerialRobot; got {type(rob).__name__}.")
    return rob._q(q, degrees)


# -- public drawing functions --------------------------------------------------------
def robot(robot, q: ArrayLike, *, ax=None, frames: bool = True, link_frames: bool = False,
          degrees: bool = False, color=LINK_COLOR, joints: bool = True, title: bool = True,
          size: float | None = None):
    """Draw a serial robot in 3D: links, joints and frames.

    Links are lines through the joint origins and link-frame origins
    (``robot.fk_all``); revolute joints are cylinders along their axes,
    prismatic joints boxes (placed from ``robot.chain``, so correct for every
    convention and for URDF chains); the base and tool frames are red/green/blue
    x/y/z triads. The view is an equal-aspect cube with axis labels in the
    robot's unit and a title with the joint values (revolute in degrees).

    Parameters
    ----------
    robot : SerialRobot
    q : array_like, shape (..., n)
        Joint values (rad, or deg with ``degrees=True``; prismatic in the robot's
        unit). A batch draws every configuration into the same axes.
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Axes to draw into; a new pyplot figure is created only when None (its
        ``computed_zorder`` is switched off so joints draw over links and frames
        over both).
    frames : bool
        Draw the base and tool frames (default True).
    link_frames : bool
        Also draw every intermediate link frame, smaller (default False).
    degrees : bool
        Revolute entries of `q` are in degrees (default False).
    color : matplotlib colour
        Link colour (default `LINK_COLOR`, purple).
    joints : bool
        Draw the joint cylinders and boxes (default True).
    title : bool
        Set the title to the robot's name and the joint values (default True).
    size : float, optional
        Length scale for joints and triads (default: the robot's reach bound,
        the sum of its link lengths); triads are 0.18 * size long.

    Returns
    -------
    ax : Axes3D
        The axes drawn on.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from kinchain import models
    >>> ax = robot(models.lecture_arm(), [0, -90, 0, 0], degrees=True)
    >>> ax.name, ax.get_title().split()[0]
    ('3d', 'lecture_arm')
    >>> plt.close("all")
    """
    q = _robot_q(robot, q, degrees)
    size = _reach(robot) if size is None else check_positive(size, "size")
    ax = _axes3d(ax)
    keep = ax.has_data()
    geom = _geometry(robot, q)
    flat = q.reshape(-1, robot.n)
    pts = []
    for k in range(flat.shape[0]):
        g = {key: val.reshape((-1,) + val.shape[q.ndim - 1:])[k] for key, val in geom.items()}
        arm = _Arm(ax, robot, g, size=size, color=color, frames=frames, link_frames=link_frames,
                   joints=joints)
        pts.extend([g["path"], arm.segments.reshape(-1, 3)])
    _set_cube(ax, np.concatenate(pts), robot.unit, keep=keep)
    if title:
        ax.set_title(_q_title(robot, flat[0]) if flat.shape[0] == 1 else
                     f"{robot.name + '  ' if robot.name else ''}{flat.shape[0]} configurations")
    return ax


def frame(T: ArrayLike, *, ax=None, label=None, length: float = 1.0, linewidth: float = 2.5):
    """Draw coordinate frames as x/y/z triads in red/green/blue.

    Parameters
    ----------
    T : array_like, shape (..., 4, 4)
        Poses of the frames in the axes' coordinates; a batch draws them all.
    ax : Axes3D, optional
        Created (pyplot figure) only when None.
    label : str or sequence of str, optional
        Text written beside each origin (one string per frame of the batch).
    length : float
        Length of each axis arrow, in the transforms' unit (default 1.0).
    linewidth : float

    Returns
    -------
    ax : Axes3D

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from kinchain import se3
    >>> ax = frame(se3.transl([1.0, 0.0, 0.0]), label="tool", length=0.5)
    >>> [t.get_text() for t in ax.texts]
    ['tool']
    >>> plt.close("all")
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    T = as_batch(T, "T", (4, 4))
    check_finite(T, "T")
    length = check_positive(length, "length")
    flat = T.reshape(-1, 4, 4)
    labels = _labels(label, flat.shape[0])
    ax = _axes3d(ax)
    keep = ax.has_data()
    segs = _triad_segments(flat, length)
    ax.add_collection3d(Line3DCollection(segs, colors=list(AXIS_COLORS) * flat.shape[0],
                                         linewidths=linewidth, gid="kinchain-frames"))
    for text, Tk in zip(labels, flat):
        if text:
            o = Tk[:3, 3] - 0.15 * length * (Tk[:3, 0] + Tk[:3, 1])
            ax.text(o[0], o[1], o[2], text, ha="center", va="center")
    _set_cube(ax, segs, None, keep=keep)
    return ax


def _labels(label, k: int) -> list:
    if label is None:
        return [None] * k
    if isinstance(label, str):
        return [label] * k if k == 1 else [f"{label}[{i}]" for i in range(k)]
    labels = [str(x) for x in label]
    if len(labels) != k:
        raise ValueError(f"`label` must be one str or {k} strings (one per frame); got {len(labels)}.")
    return labels


def frames(tree, *, root: str | None = None, ax=None, length: float | None = None, edges: bool = True):
    """Draw every frame of a `kinchain.FrameTree` connected to `root`, labelled.

    Parameters
    ----------
    tree : FrameTree
    root : str, optional
        Frame whose coordinates the picture uses (default: the first frame added).
    ax : Axes3D, optional
    length : float, optional
        Triad length (default: 0.2 times the largest distance between origins, or 1).
    edges : bool
        Join each parent-child pair of the tree by a dashed grey line (default True).

    Returns
    -------
    ax : Axes3D

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from kinchain import FrameTree, se3
    >>> tree = FrameTree()
    >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
    >>> tree.add("base", "tool", se3.transl([0.0, 0.0, 0.5]))
    >>> sorted(t.get_text() for t in frames(tree, root="world").texts)
    ['base', 'tool', 'world']
    >>> plt.close("all")
    """
    if not hasattr(tree, "frames") or not hasattr(tree, "get"):
        raise TypeError(f"`tree` must be a kinchain.FrameTree; got {type(tree).__name__}.")
    names = list(tree.frames)
    if not names:
        raise ValueError("`tree` has no frames to draw.")
    root = names[0] if root is None else root
    drawn = [f for f in names if tree.connected(root, f)]
    T = [np.asarray(tree.get(root, f)) for f in drawn]
    batched = [f for f, Tf in zip(drawn, T) if Tf.shape != (4, 4)]
    if batched:
        raise ValueError(f"`tree` must hold one pose per frame to be drawn; {batched[0]!r} has "
                         f"shape {T[drawn.index(batched[0])].shape}.")
    T = np.stack(T)
    origins = T[:, :3, 3]
    spread = float(np.max(np.linalg.norm(origins[:, None] - origins[None], axis=-1)))
    length = (0.2 * spread if spread > 0 else 1.0) if length is None else length
    ax = frame(T, ax=ax, label=drawn, length=length)
    if edges:
        index = {f: i for i, f in enumerate(drawn)}
        for e in tree.to_dict()["edges"]:
            if e["parent"] in index and e["child"] in index:
                a, b = origins[index[e["parent"]]], origins[index[e["child"]]]
                ax.plot(*np.stack([a, b]).T, ls="--", color="0.55", lw=1.0, zorder=1)
    return ax


# -- animation ---------------------------------------------------------------------------
def _writer(path: pathlib.Path, fps: float):
    from matplotlib import animation
    ext = path.suffix.lower()
    if ext == ".gif":
        return animation.PillowWriter(fps=fps)  # type: ignore[arg-type]  # float fps works; stubs say int
    if ext == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise FileNotFoundError("MP4 export needs the `ffmpeg` program, which was not found on PATH; "
                                    "install ffmpeg or write a .gif instead.")
        return animation.FFMpegWriter(fps=fps)  # type: ignore[arg-type]
    raise ValueError(f"`path` must end in '.gif' or '.mp4'; got {path.name!r}.")


def _progress(total: int, progress):
    if progress is None:
        progress = total >= 60 and sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit="frame", desc="kinchain animate", leave=False)


def _trajectory_q(rob, trajectory, degrees: bool) -> np.ndarray:
    q = getattr(trajectory, "q", trajectory)
    q = _robot_q(rob, q, degrees)
    if q.ndim != 2 or q.shape[0] < 1:
        raise ValueError(f"`trajectory` must have shape (N, {rob.n}) or a `.q` of that shape; got {q.shape}.")
    return q


def animate(robot, trajectory, path, *, fps: float = 20.0, trace: bool = True, progress: bool | None = None,
            degrees: bool = False, frames: bool = True, dpi: float = 80.0, figsize=(5.0, 5.0)) -> pathlib.Path:
    """Write an animation of the robot following a joint trajectory to GIF or MP4.

    The figure is built without pyplot, so nothing is shown and nothing is
    left open afterwards.

    Parameters
    ----------
    robot : SerialRobot
    trajectory : array_like, shape (N, n), or kinchain.traj.Trajectory
        One configuration per frame (an object's ``.q`` is used when present).
    path : str or os.PathLike
        Output file; ``.gif`` is written with Pillow, ``.mp4`` with ffmpeg
        (FileNotFoundError naming ffmpeg when it is missing).
    fps : float
        Frames per second (default 20).
    trace : bool
        Draw the path the tool origin has travelled so far (default True).
    progress : bool, optional
        Show a tqdm progress bar; default: for 60 or more frames on a terminal.
    degrees : bool
        Revolute entries of the trajectory are in degrees (default False).
    frames : bool
        Draw the base and tool frames (default True).
    dpi : float
        Resolution (default 80); with `figsize` (default (5, 5) inches) 400x400 pixels.

    Returns
    -------
    pathlib.Path
        The written file.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import pathlib, tempfile
    >>> from kinchain import models, traj
    >>> arm = models.planar(2)
    >>> gif = animate(arm, traj.quintic([0, 0], [1, 1], 3), pathlib.Path(tempfile.mkdtemp()) / "move.gif",
    ...               fps=5, dpi=30, progress=False)
    >>> gif.suffix, gif.stat().st_size > 0
    ('.gif', True)
    """
    from matplotlib.figure import Figure
    q = _trajectory_q(robot, trajectory, degrees)
    fps = check_positive(fps, "fps")
    path = pathlib.Path(os.fspath(path))
    writer = _writer(path, fps)
    geom = _geometry(robot, q)
    size = _reach(robot)
    fig = Figure(figsize=figsize)
    ax = fig.add_subplot(projection="3d")
    ax.computed_zorder = False
    tool = geom["T_all"][:, -1, :3, 3]
    allpts = np.concatenate([geom["path"].reshape(-1, 3), geom["T_all"][:, [0, -1], :3, 3].reshape(-1, 3)])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    _set_cube(ax, allpts, robot.unit, center=0.5 * (lo + hi),
              half=0.5 * float(np.max(hi - lo)) + 0.2 * size)
    first = {key: val[0] for key, val in geom.items()}
    arm = _Arm(ax, robot, first, size=size, color=LINK_COLOR, frames=frames, link_frames=False)
    (trail,) = ax.plot(tool[:1, 0], tool[:1, 1], tool[:1, 2], color=TRACE_COLOR, lw=1.5, zorder=1,
                       gid="kinchain-trace", visible=trace)
    bar = _progress(q.shape[0], progress)
    try:
        with writer.saving(fig, str(path), dpi):
            for k in range(q.shape[0]):
                arm.update({key: val[k] for key, val in geom.items()})
                trail.set_data_3d(tool[:k + 1, 0], tool[:k + 1, 1], tool[:k + 1, 2])
                ax.set_title(_q_title(robot, q[k]), fontsize=9)
                writer.grab_frame()
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return path


# -- teach -----------------------------------------------------------------------------------
class Teach:
    """The live teach panel built by `teach`: figure, axes, sliders, T6 text.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    ax : Axes3D
    sliders : tuple of matplotlib.widgets.Slider
        One per joint, in rad (revolute) or the robot's unit (prismatic).
    text : matplotlib.text.Text
        The readout "T6 =" with the tool pose, 4 decimals.
    """

    def __init__(self, rob, q0: np.ndarray, figsize=(9.0, 6.0)):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import Slider
        self.robot = rob
        n = rob.n
        self.figure = fig = plt.figure(figsize=figsize)
        bottom = 0.06 + 0.045 * n
        self.ax = ax = fig.add_axes((0.0, bottom, 0.6, 0.92 - bottom), projection="3d")
        ax.computed_zorder = False  # type: ignore[attr-defined]  # an Axes3D attribute
        size = _reach(rob)
        base = rob.chain.base[:3, 3]
        _set_cube(ax, base[None], rob.unit, center=base, half=0.85 * size)
        self._arm = _Arm(ax, rob, _geometry(rob, q0), size=size, color=LINK_COLOR, frames=True,
                         link_frames=False)
        self.text = fig.text(0.6, 0.5 + 0.02 * n, "", family="monospace", fontsize=8.5, va="center")
        sliders = []
        for i, (lo, hi) in enumerate(_slider_ranges(rob, size)):
            sax = fig.add_axes((0.12, 0.02 + 0.045 * (n - 1 - i), 0.62, 0.03))
            unit = "rad" if rob.revolute[i] else rob.unit
            s = Slider(sax, f"{rob.joint_names[i]} [{unit}]", lo, hi, valinit=float(np.clip(q0[i], lo, hi)))
            s.on_changed(self._changed)
            sliders.append(s)
        self.sliders = tuple(sliders)
        fig._kinchain_teach = self   # type: ignore[attr-defined]  # keep the sliders alive even if the caller drops the result
        self._changed(None)

    @property
    def q(self) -> np.ndarray:
        """Current joint values (n,) read from the sliders."""
        return np.array([s.val for s in self.sliders], dtype=float)

    def set_q(self, q: ArrayLike, *, degrees: bool = False) -> None:
        """Move every slider (and so the drawing) to `q`.

        Examples
        --------
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt
        >>> from kinchain import models
        >>> panel = teach(models.planar(2))
        >>> panel.set_q([0.5, -0.25])
        >>> panel.q
        array([ 0.5 , -0.25])
        >>> plt.close("all")
        """
        q = self.robot._q(q, degrees)
        if q.shape != (self.robot.n,):
            raise ValueError(f"`q` must have shape ({self.robot.n},); got {q.shape}.")
        for s, v in zip(self.sliders, q):   # one redraw at the end, not one per slider
            s.eventson, s.drawon = False, False
            s.set_val(float(v))
            s.eventson, s.drawon = True, True
        self._changed(None)

    def _changed(self, _value) -> None:
        q = self.q
        self._arm.update(_geometry(self.robot, q))
        self.text.set_text(_t6_text(self.robot.fk(q)))
        self.ax.set_title(_q_title(self.robot, q), fontsize=9)
        self.figure.canvas.draw_idle()


def _slider_ranges(rob, size: float) -> np.ndarray:
    """qlim rows; unlimited revolute -> [-pi, pi], unlimited prismatic -> [-size, size]."""
    lim = np.array(rob.qlim, dtype=float)
    default = np.where(rob.revolute[:, None], [[-np.pi, np.pi]], [[-size, size]])
    return np.where(np.isfinite(lim), lim, default)


def _t6_text(T: np.ndarray) -> str:
    rows = ["".join(f"{0.0 if abs(x) < 5e-5 else x:11.4f}" for x in row) for row in T]
    return "T6 =\n" + "\n".join(rows)


def teach(robot, q0: ArrayLike | None = None, *, degrees: bool = False) -> Teach:
    """Interactive teach panel: one slider per joint and a live readout of T6.

    For interactive work the browser view is the tool of choice: ``kinchain
    view ROBOT`` or `kinchain.view.show` (docs/view.md) redraws in about a
    millisecond per slider move, runs in any browser or notebook without a
    Python process behind it, and also shows the DH table, playback and IK.
    This matplotlib panel remains for desktop windows and ``%matplotlib widget``.

    Works with any interactive backend and in notebooks with the widget
    backend (``%matplotlib widget``, ipympl); under Agg it still builds, and
    sliders can be moved programmatically (``panel.sliders[0].set_val(0.5)``).
    Keep the returned object (or the figure) to keep the sliders responsive.

    Parameters
    ----------
    robot : SerialRobot
    q0 : array_like, shape (n,), optional
        Start configuration (default ``robot.configs["home"]`` if present, else
        zeros), clipped to the slider ranges.
    degrees : bool
        Revolute entries of `q0` are in degrees (default False). The sliders
        are in rad (revolute) and the robot's unit (prismatic).

    Returns
    -------
    Teach
        ``.figure``, ``.ax``, ``.sliders`` (ranges = ``robot.qlim``; unlimited
        revolute joints get [-pi, pi], unlimited prismatic ones +- the reach
        bound), ``.text`` (T6, 4 decimals), ``.q``, ``.set_q(q)``.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from kinchain import models
    >>> panel = teach(models.lecture_arm(), [0, -90, 0, 0], degrees=True)
    >>> len(panel.sliders), bool(np.allclose(panel.q, np.radians([0, -90, 0, 0])))
    (4, True)
    >>> plt.close("all")
    """
    if q0 is None:
        q0, degrees = robot.configs.get("home", np.zeros(robot.n)), False
    q0 = _robot_q(robot, q0, degrees)
    if q0.shape != (robot.n,):
        raise ValueError(f"`q0` must have shape ({robot.n},); got {q0.shape}.")
    return Teach(robot, q0)


# -- workspace maps (kinchain.workspace) ------------------------------------------
def _map_values(wmap, value):
    """(values (nx, ny, nz), reached mask, label) of a WorkspaceMap or CapabilityMap."""
    if hasattr(wmap, "index"):
        if value not in (None, "index"):
            raise ValueError(f"`value` must be 'index' for a CapabilityMap; got {value!r}.")
        return wmap.index, wmap.reachable, "reachability index"
    if value in (None, "counts"):
        return wmap.counts.astype(float), wmap.reachable, "samples per voxel"
    if value == "manipulability":
        return np.where(wmap.reachable, wmap.manipulability_max, np.nan), wmap.reachable, "max manipulability"
    raise ValueError(f"`value` must be 'counts' or 'manipulability' for a WorkspaceMap; got {value!r}.")


def workspace(wmap, z: float | None = None, *, ax=None, kind: str = "slice", value: str | None = None,
              max_points: int = 20_000):
    """A reachability or capability map: a horizontal slice as a heat map, or its reachable voxels in 3D.

    Parameters
    ----------
    wmap : kinchain.workspace.WorkspaceMap or CapabilityMap
    z : float, optional
        Height of the slice (model unit); the layer of voxels containing it is
        drawn. Default: the layer with the most reachable voxels.
    ax : matplotlib Axes, optional
        2D Axes for ``kind="slice"``, 3D Axes for ``kind="3d"``; new when None.
    kind : {"slice", "3d"}
        "3d" draws the reachable voxel centres coloured by the value (at most
        `max_points`, every k-th in index order beyond that).
    value : str, optional
        WorkspaceMap: "counts" (default) or "manipulability"; CapabilityMap: "index".

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from kinchain import models, plot, workspace
    >>> m = workspace.reachability(models.planar(2), 20_000, 0.25, manipulability=False, workers=1)
    >>> ax = plot.workspace(m, z=0.0)
    >>> ax.get_title()
    'planar2: samples per voxel at z = 0 m'
    >>> import matplotlib.pyplot as plt; plt.close(ax.figure)
    """
    if kind not in ("slice", "3d"):
        raise ValueError(f"`kind` must be 'slice' or '3d'; got {kind!r}.")
    vals, reached, label = _map_values(wmap, value)
    unit = wmap.params.get("unit", "m")
    name = wmap.robot_name or "map"
    if kind == "3d":
        ax = _axes3d(ax)
        idx = np.flatnonzero(reached)
        if idx.size > max_points:
            idx = idx[:: -(-idx.size // max_points)]
        ijk = np.stack(np.unravel_index(idx, reached.shape), axis=-1)
        pts = wmap.origin + (ijk + 0.5) * wmap.voxel
        sc = ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=vals.reshape(-1)[idx], cmap="viridis", s=4,
                        depthshade=False)
        ax.figure.colorbar(sc, ax=ax, shrink=0.6, label=label)
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
        ax.set_zlabel(f"z [{unit}]")
        ax.set_title(f"{name}: reachable voxels ({idx.size} shown)")
        return ax
    if z is None:
        k = int(np.argmax(reached.sum(axis=(0, 1))))
    else:
        k = int(np.floor((float(z) - wmap.origin[2]) / wmap.voxel))
        if not 0 <= k < reached.shape[2]:
            raise ValueError(f"`z` = {z} is outside the map (z from {wmap.origin[2]:g} to "
                             f"{wmap.origin[2] + reached.shape[2] * wmap.voxel:g}).")
    if ax is None:
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(6.0, 5.0))
    layer = np.where(reached[:, :, k], vals[:, :, k], np.nan)
    x0, y0 = wmap.origin[0], wmap.origin[1]
    nx, ny = layer.shape
    im = ax.imshow(layer.T, origin="lower", cmap="viridis", interpolation="nearest",
                   extent=(x0, x0 + nx * wmap.voxel, y0, y0 + ny * wmap.voxel))
    ax.figure.colorbar(im, ax=ax, label=label)
    zc = wmap.origin[2] + (k + 0.5) * wmap.voxel
    ax.set_xlabel(f"x [{unit}]")
    ax.set_ylabel(f"y [{unit}]")
    ax.set_title(f"{name}: {label} at z = {zc:.3g} {unit}".replace("-0 ", "0 "))
    return ax


def trajectory(traj, *, robot=None, vmax: ArrayLike | None = None, amax: ArrayLike | None = None,
               jmax: ArrayLike | None = None, joints=None, fig=None, count: int = 1000):
    """Plot q, qd, qdd (and qddd where defined) of a joint trajectory over time, limits dashed.

    Parameters
    ----------
    traj : kinchain.traj.Trajectory
        Resampled at `count` even times (exactly, through ``traj(t)``).
    robot : SerialRobot, optional
        Draws its ``qlim``, ``vlim``, ``alim``, ``jlim`` (finite ones) as dashed lines.
    vmax, amax, jmax : float or array_like (n,), optional
        Limits to draw instead of the robot's.
    joints : sequence of int, optional
        Which joints to draw (default all).
    fig : matplotlib Figure, optional
        Drawn into (a new one without pyplot when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        One row per quantity; each joint one colour, its limits dashed in the same colour at +-limit.

    Examples
    --------
    >>> from kinchain import models, traj as T
    >>> panda = models.panda()
    >>> tr = T.time_optimal(panda.random_q(3, rng=0), robot=panda, jmax=panda.jlim)
    >>> fig = trajectory(tr, robot=panda)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['q', 'qd [1/s]', 'qdd [1/s^2]', 'qddd [1/s^3]']
    """
    from matplotlib.figure import Figure

    t = np.linspace(traj.t[0], traj.t[-1], int(check_positive(count, "count")))
    d = traj(t)
    n = d.q.shape[1]
    sel = list(range(n)) if joints is None else [int(j) for j in joints]
    rows = [("q", d.q, None), ("qd [1/s]", d.qd, vmax), ("qdd [1/s^2]", d.qdd, amax)]
    if d.qddd is not None:
        rows.append(("qddd [1/s^3]", d.qddd, jmax))
    defaults = {"qd [1/s]": "vlim", "qdd [1/s^2]": "alim", "qddd [1/s^3]": "jlim"}
    if fig is None:
        fig = Figure(figsize=(7.0, 1.9 * len(rows)), layout="constrained")
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    colors = [f"C{i % 10}" for i in range(n)]
    for ax, (label, arr, lim) in zip(axes, rows):
        if lim is None and robot is not None and label in defaults:
            lim = getattr(robot, defaults[label])
        for j in sel:
            ax.plot(t, arr[:, j], color=colors[j], lw=1.2, label=f"q{j + 1}" if ax is axes[0] else None)
            if label == "q" and robot is not None:
                for b in robot.qlim[j]:
                    if np.isfinite(b):
                        ax.axhline(b, color=colors[j], ls="--", lw=0.8)
            elif lim is not None:
                v = np.broadcast_to(np.asarray(lim, dtype=float), (n,))[j]
                if np.isfinite(v):
                    ax.axhline(v, color=colors[j], ls="--", lw=0.8)
                    ax.axhline(-v, color=colors[j], ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    axes[0].legend(ncol=min(len(sel), 7), fontsize="small", loc="upper right")
    axes[-1].set_xlabel("t [s]")
    return fig
