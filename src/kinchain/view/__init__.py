"""The arm in the browser and in notebooks: one self-contained HTML page.

`html` builds the page, `save` writes it, `show` wraps it for Jupyter
(an ``<iframe srcdoc=...>``, so no extension is needed). The page works from
``file://`` with no server and makes no network request: the renderer
(meshcat's bundled three.js viewer, from the ``view`` extra) and the
robot's data are inlined. It shows the arm (solid links, joint axes,
red/green/blue triads at base and tool, a floor grid, z up), URDF visual
geometry from ``robot.visuals`` where there is some, one slider per joint,
the live T6 as ``kinchain fk`` prints it, position and roll-pitch-yaw
(docs/conventions.md#rpy), the DH table of DH robots, buttons
for ``robot.configs``, trajectory playback with the tool's path, and a
target pose solved by IK in the page. See docs/view.md.

The page computes FK itself from the compiled chain (``robot.chain``), so
``window.kinchain.toolPose()`` equals ``robot.fk(q)`` for standard DH,
modified DH, URDF and mimic chains alike. Its script API::

    window.kinchain.ready, .n, .jointNames, .setQ(q), .getQ(), .toolPose(),
    .play() (a Promise of the last frame index), .pause(), .frame, .solveIK(target)

Examples
--------
>>> from kinchain import models, view
>>> page = view.html(models.lecture_arm(), [0.0, -90.0, 0.0, 0.0], degrees=True)
>>> page.startswith("<!DOCTYPE html>") and 'class="kc-joint"' not in page   # sliders are made by the script
True
>>> len(page) < 1_500_000
True
"""

from __future__ import annotations

import html as _html
import os
import pathlib

import numpy as np
from numpy.typing import ArrayLike

from ._page import page_data, render

__all__ = ["Page", "html", "save", "show"]


def _joint_rows(robot, values, name: str, degrees: bool, tail_only: bool) -> np.ndarray:
    try:
        arr = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be numbers; got {type(values).__name__}.") from None
    want = f"(N, {robot.n})" if tail_only else f"({robot.n},)"
    if (arr.ndim != 2 if tail_only else arr.shape != (robot.n,)) or arr.shape[-1] != robot.n or arr.shape[0] == 0:
        raise ValueError(f"`{name}` must have shape {want} for {robot.name or 'the robot'} "
                         f"({', '.join(robot.joint_names)}); got {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite numbers.")
    if degrees:
        arr = np.where(np.asarray(robot.revolute, dtype=bool), np.deg2rad(arr), arr)
    return arr


def _trajectory(robot, trajectory, degrees: bool) -> dict | None:
    if trajectory is None:
        return None
    if hasattr(trajectory, "q") and hasattr(trajectory, "t"):        # kinchain.traj.Trajectory
        qs = _joint_rows(robot, trajectory.q, "trajectory.q", degrees, True)
        t = np.array(trajectory.t, dtype=np.float64).reshape(-1)
        if t.shape[0] != qs.shape[0] or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise ValueError(f"`trajectory.t` must hold {qs.shape[0]} finite, non-decreasing times; "
                             f"got shape {t.shape}.")
    else:
        qs = _joint_rows(robot, trajectory, "trajectory", degrees, True)
        t = np.arange(qs.shape[0]) / 30.0                             # plain rows: 30 frames per second
    return {"t": t.tolist(), "q": qs.tolist()}


def html(robot, q: ArrayLike | None = None, *, trajectory=None, degrees: bool = False, scene=None) -> str:
    """One self-contained HTML page showing `robot`, with sliders, live T6 and playback.

    Parameters
    ----------
    robot : SerialRobot
        Any robot (DH, modified DH, URDF; ``robot.visuals`` is drawn when present).
    q : array_like, shape (n,), optional
        Start configuration: rad for revolute joints, ``robot.unit`` for
        prismatic ones (revolute in degrees with `degrees`). Default: the
        first row of `trajectory`, else ``robot.configs["home"]``, else zeros.
    trajectory : Trajectory or array_like, shape (N, n), optional
        Joint values to play back (a `kinchain.traj.Trajectory` plays in its
        own time ``t``; plain rows at 30 per second). The tool's path is drawn.
    degrees : bool
        Revolute entries of `q` and `trajectory` are in degrees (default False).
    scene : kinchain.collision.Scene, optional
        A collision scene of `robot`: its obstacles are drawn, check boxes show
        the robot's collision geometry and its sphere model, and the page checks
        the sphere model itself as the sliders move (or a trajectory plays),
        drawing the links in collision red and naming the colliding pairs. It
        checks what ``scene.in_collision`` checks (same spheres, padding,
        obstacles and pairs); the page stays one offline file.

    Returns
    -------
    str
        The page (about 0.9 MB without meshes; meshes are inlined).

    Raises
    ------
    ValueError
        `q` or `trajectory` of the wrong shape or not finite; a `scene` built for another robot.
    ModuleNotFoundError
        The renderer is not installed: ``pip install "kinchain[view]"``.

    Examples
    --------
    >>> from kinchain import models, traj, view
    >>> arm = models.lecture_arm()
    >>> move = traj.quintic(arm.configs["home"], arm.configs["shown"], 20)
    >>> page = view.html(arm, trajectory=move)
    >>> "kc-data" in page
    True
    """
    tr = _trajectory(robot, trajectory, degrees)
    if q is not None:
        q0 = _joint_rows(robot, q, "q", degrees, False)
    elif tr is not None:
        q0 = np.array(tr["q"][0])
    else:
        q0 = np.array(robot.configs.get("home", np.zeros(robot.n)), dtype=float)
    return render(page_data(robot, q0, tr, scene), title=f"kinchain view: {robot.name or 'robot'}")


def save(robot, path, q: ArrayLike | None = None, *, trajectory=None, degrees: bool = False,
         scene=None) -> pathlib.Path:
    """Write `html` (same parameters) to `path`; returns the path.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from kinchain import models, view
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = view.save(models.planar(2), pathlib.Path(tmp) / "arm.html")
    ...     out.stat().st_size > 100_000
    True
    """
    path = pathlib.Path(os.fspath(path))
    path.write_text(html(robot, q, trajectory=trajectory, degrees=degrees, scene=scene), encoding="utf-8")
    return path


class Page:
    """A built page; Jupyter displays it inline (``_repr_html_``: an iframe with ``srcdoc``).

    Attributes
    ----------
    html : str
        The self-contained page.
    height : int
        Height of the notebook iframe in pixels.
    """

    def __init__(self, page: str, height: int = 560):
        self.html = page
        self.height = int(height)

    def _repr_html_(self) -> str:
        return (f'<iframe class="kinchain-view" srcdoc="{_html.escape(self.html, quote=True)}" '
                f'style="width: 100%; height: {self.height}px; border: 0;" '
                'sandbox="allow-scripts allow-downloads"></iframe>')

    def save(self, path) -> pathlib.Path:
        """Write the page to `path`; returns the path.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> from kinchain import models, view
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     out = view.show(models.planar(2)).save(pathlib.Path(tmp) / "arm.html")
        ...     out.read_text().startswith("<!DOCTYPE html>")
        True
        """
        path = pathlib.Path(os.fspath(path))
        path.write_text(self.html, encoding="utf-8")
        return path

    def __repr__(self) -> str:
        return f"<kinchain.view.Page: {len(self.html)} characters>"


def show(robot, q: ArrayLike | None = None, *, trajectory=None, degrees: bool = False, height: int = 560,
         scene=None) -> Page:
    """The page for a notebook: as the last expression of a cell it displays inline.

    Works in JupyterLab, classic Notebook, VS Code and Colab without any
    extension (the page sits in an ``<iframe srcdoc=...>``). Elsewhere use
    ``IPython.display.display(view.show(robot))``, or `save` and open the file.

    Parameters
    ----------
    robot, q, trajectory, degrees, scene
        As for `html`.
    height : int
        Height of the inline frame in pixels (default 560).

    Examples
    --------
    >>> from kinchain import models, view
    >>> shown = view.show(models.planar(2))
    >>> shown._repr_html_().startswith('<iframe class="kinchain-view" srcdoc="&lt;!DOCTYPE html&gt;')
    True
    """
    return Page(html(robot, q, trajectory=trajectory, degrees=degrees, scene=scene), height=height)
