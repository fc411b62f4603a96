"""`FrameTree`: named coordinate frames and the transform equation.

Frames form a forest: every frame has at most one parent, and each tree edge
stores ``T_parent_child`` (a single 4x4 or a stack ``(..., 4, 4)``, e.g. a
trajectory of one frame). ``get(a, b)`` finds the lowest common ancestor by
walking up from both frames (cost grows with the path length, not with the
number of frames) and returns ``inv(T_root_a) @ T_root_b``, where each
``T_root_frame`` is cached the first time it is needed. ``add(...,
replace=True)`` drops the cached products of the moved subtree only, so
the next ``get`` reflects it and nothing else is recomputed.

An edge between two frames that are already connected closes a loop. It is
accepted only if it agrees (within ``tol``) with the transform the tree
already implies, and is kept as a *constraint* that ``check_consistency``
re-checks later (after edges were replaced). This is how the lecture's
transform equation ``Z T6 E = B G`` is solved: add the known transforms and
ask for the unknown one (docs/frames.md).
"""

from __future__ import annotations

import difflib
import json
import pathlib

import numpy as np
from numpy.typing import ArrayLike

from . import se3
from ._checks import as_batch, check_positive

__all__ = ["FrameTree", "UnknownFrameError"]


class UnknownFrameError(KeyError, ValueError):
    """A frame name the tree does not know (catchable as KeyError or ValueError)."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


def _rot_angle(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """Angle of R1^T R2, accurate for small angles (atan2 of sine and cosine parts)."""
    D = np.swapaxes(R1, -1, -2) @ R2
    w = np.stack([D[..., 2, 1] - D[..., 1, 2], D[..., 0, 2] - D[..., 2, 0],
                  D[..., 1, 0] - D[..., 0, 1]], axis=-1) / 2.0
    c = (np.trace(D, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arctan2(np.linalg.norm(w, axis=-1), c)


def _is_rigid(T: np.ndarray, tol: float = 1e-9) -> bool:
    """All of T (..., 4, 4) rigid; same test as se3.is_transform, cheaper for one matrix."""
    if T.ndim > 2:
        return bool(np.all(se3.is_transform(T, tol=tol)))
    R = T[:3, :3]
    if not np.isfinite(T).all() or np.abs(R.T @ R - _EYE3).max() > tol:
        return False
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()  # np.cross costs ~50 us on one vector
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return abs(det - 1.0) <= tol and np.abs(T[3] - _LAST_ROW).max() <= tol


_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _inv(T: np.ndarray) -> np.ndarray:
    """Closed-form rigid inverse without validation (inputs are checked on add)."""
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -(Rt @ T[..., :3, 3:4])[..., 0]
    Ti[..., 3, 3] = 1.0
    return Ti


class FrameTree:
    """Named coordinate frames connected by rigid transforms.

    Parameters
    ----------
    tol : float
        Default tolerance for loop edges and :meth:`check_consistency`
        (translation in the transforms' length unit, rotation in rad).

    Examples
    --------
    >>> tree = FrameTree()
    >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
    >>> tree.add("base", "end", se3.transl([0.0, 2.0, 0.0]))
    >>> tree.get("world", "end")[:3, 3]
    array([1., 2., 0.])
    >>> tree.transform([0.0, 0.0, 0.0], "end", "world")
    array([1., 2., 0.])
    """

    def __init__(self, *, tol: float = 1e-9):
        self.tol = check_positive(tol, "tol")
        self._parent: dict[str, str | None] = {}
        self._edge: dict[str, np.ndarray] = {}  # child -> T_parent_child
        self._children: dict[str, list[str]] = {}
        self._constraints: dict[tuple[str, str], np.ndarray] = {}  # (a, b) -> T_a_b
        self._cache: dict[str, np.ndarray] = {}  # frame -> T_root_frame, filled lazily

    # -- queries -------------------------------------------------------------
    @property
    def frames(self) -> tuple[str, ...]:
        """All frame names, in the order they were added."""
        return tuple(self._parent)

    def __contains__(self, frame) -> bool:
        return frame in self._parent

    def __len__(self) -> int:
        return len(self._parent)

    def _check_name(self, frame, name: str) -> str:
        if not isinstance(frame, str) or not frame:
            raise TypeError(f"`{name}` must be a non-empty str; got {frame!r}.")
        return frame

    def _known(self, frame, name: str = "frame") -> str:
        self._check_name(frame, name)
        if frame not in self._parent:
            close = difflib.get_close_matches(frame, self._parent, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            known = ", ".join(repr(f) for f in list(self._parent)[:10]) or "none"
            raise UnknownFrameError(f"unknown frame {frame!r}.{hint} Known frames: {known}.")
        return frame

    def _root_path(self, frame: str) -> list[str]:
        path = [frame]
        while (p := self._parent[path[-1]]) is not None:
            path.append(p)
        return path

    def _path(self, a: str, b: str) -> tuple[list[str], list[str]] | None:
        """Frames from a up to the lowest common ancestor and from b up to it (None if apart)."""
        up_a, up_b = self._root_path(a), self._root_path(b)
        if up_a[-1] != up_b[-1]:
            return None
        while len(up_a) > 1 and len(up_b) > 1 and up_a[-2] == up_b[-2]:
            up_a.pop()
            up_b.pop()
        return up_a, up_b

    def _T_root(self, frame: str) -> np.ndarray:
        """T_root_frame, composed down from the nearest cached ancestor and cached on the way."""
        cache = self._cache
        if frame in cache:
            return cache[frame]
        path = [frame]
        while (p := self._parent[path[-1]]) is not None and p not in cache:
            path.append(p)
        if p is None:  # path ends at the root
            T = cache[path.pop()] = np.eye(4)
        else:
            T = cache[p]
        for f in reversed(path):
            T = cache[f] = T @ self._edge[f]
        return T

    def _invalidate(self, frame: str) -> None:
        """Drop cached products of `frame` and everything below it."""
        stack = [frame]
        while stack:
            f = stack.pop()
            # a cached frame's ancestors are all cached, so an uncached frame ends the walk
            if self._cache.pop(f, None) is not None:
                stack.extend(self._children[f])

    def connected(self, a: str, b: str) -> bool:
        """True if frames `a` and `b` are in one connected component.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.add("table", "cup", np.eye(4))
        >>> tree.connected("world", "base"), tree.connected("world", "cup")
        (True, False)
        """
        return self._path(self._known(a, "a"), self._known(b, "b")) is not None

    def get(self, a: str, b: str) -> np.ndarray:
        """T_a_b, the pose of frame `b` in frame `a` (maps b-coordinates to a-coordinates).

        Composes and inverts along the path through the lowest common ancestor;
        batched edges broadcast, so the result has the broadcast batch shape.

        Raises
        ------
        UnknownFrameError
            For a frame name the tree does not know.
        ValueError
            If `a` and `b` are in different connected components.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.add("world", "camera", se3.transl([0.0, 2.0, 0.0]))
        >>> tree.get("base", "camera")[:3, 3]                            # via world, one edge inverted
        array([-1.,  2.,  0.])
        """
        self._known(a, "a")
        self._known(b, "b")
        path = self._path(a, b)
        if path is None:
            raise ValueError(
                f"frames {a!r} and {b!r} are not connected (trees rooted at "
                f"{self._root_path(a)[-1]!r} and {self._root_path(b)[-1]!r}); add an edge between them.")
        up_a, up_b = path
        if a == b:
            return np.eye(4)
        if self._parent[a] is None:
            return self._T_root(b)
        return _inv(self._T_root(a)) @ self._T_root(b)

    def transform(self, points: ArrayLike, src: str, dst: str) -> np.ndarray:
        """Map points (..., 3) given in frame `src` to frame `dst`: p_dst = T_dst_src p_src.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.transform([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]], "base", "world")
        array([[1., 0., 0.],
               [1., 0., 1.]])
        """
        points = as_batch(points, "points", (3,))
        return se3.apply(self.get(dst, src), points)

    # -- changes ---------------------------------------------------------------
    def _check_T(self, T, parent: str, child: str) -> np.ndarray:
        T = np.array(as_batch(T, "T", (4, 4)), dtype=np.float64)
        if not _is_rigid(T):
            raise ValueError(f"`T` for edge {parent!r} -> {child!r} must be a rigid transform "
                             "(orthonormal R with det +1, last row 0 0 0 1).")
        T.setflags(write=False)
        return T

    def _disagreement(self, T_have: np.ndarray, T_new: np.ndarray) -> tuple[float, float]:
        dp = np.linalg.norm(T_have[..., :3, 3] - T_new[..., :3, 3], axis=-1)
        da = _rot_angle(T_have[..., :3, :3], T_new[..., :3, :3])
        return float(np.max(dp)), float(np.max(da))

    def add(self, parent: str, child: str, T: ArrayLike, *, replace: bool = False,
            tol: float | None = None) -> None:
        """Add the edge T_parent_child (a 4x4 or a stack (..., 4, 4)).

        New frame names are created as needed. If `parent` and `child` are
        already connected, the edge must agree with the implied transform
        within `tol` (it is then kept as a loop constraint); otherwise
        ValueError names the frames and the translation and rotation
        disagreement. With ``replace=True`` an existing direct edge (or loop
        constraint) between the two frames is replaced. A call that raises
        leaves the tree unchanged.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.add("base", "tool", se3.transl([0.0, 0.0, 0.5]))
        >>> tree.add("world", "tool", se3.transl([1.0, 0.0, 0.5]))      # closes a loop: must agree
        >>> tree.add("world", "tool", se3.transl([1.0, 0.0, 0.6]))      # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: ...
        >>> tree.add("base", "tool", se3.transl([0.0, 0.0, 0.6]), replace=True)   # the robot moved
        >>> tree.get("world", "tool")[:3, 3]
        array([1. , 0. , 0.6])
        """
        self._check_name(parent, "parent")
        self._check_name(child, "child")
        if parent == child:
            raise ValueError(f"frame {parent!r} cannot be its own parent.")
        tol = self.tol if tol is None else check_positive(tol, "tol")
        T = self._check_T(T, parent, child)
        if replace:
            return self._replace(parent, child, T, tol)
        have_p, have_c = parent in self._parent, child in self._parent
        if have_p and have_c and self._path(parent, child) is not None:
            T_have = self.get(parent, child)
            dp, da = self._disagreement(T_have, T)
            if dp > tol or da > tol:
                raise ValueError(
                    f"edge {parent!r} -> {child!r} disagrees with the transform the tree already "
                    f"implies by {dp:.3g} in translation and {da:.3g} rad in rotation (tol {tol:g}); "
                    "use replace=True to move a frame.")
            self._constraints[(parent, child)] = T
            return None
        if have_c and self._parent[child] is not None:
            self._reroot(child)
        if not have_p:
            self._parent[parent] = None
            self._children[parent] = []
        if not have_c:
            self._children[child] = []
        self._parent[child] = parent
        self._edge[child] = T
        self._children[parent].append(child)
        return None

    def _reroot(self, frame: str) -> None:
        """Make `frame` the root of its tree by reversing the edges on its root path."""
        path = self._root_path(frame)
        edges = [self._edge[c] for c in path[:-1]]
        for c, p, T in zip(path[:-1], path[1:], edges):
            self._children[p].remove(c)
            self._children[c].append(p)
            self._parent[p] = c
            self._edge[p] = _inv(T)
        self._parent[frame] = None
        del self._edge[frame]
        self._invalidate(frame)

    def _replace(self, parent: str, child: str, T: np.ndarray, tol: float) -> None:
        self._known(parent, "parent")
        self._known(child, "child")
        if self._parent.get(child) == parent:
            self._edge[child] = T
            self._invalidate(child)
        elif self._parent.get(parent) == child:
            self._edge[parent] = _inv(T)
            self._invalidate(parent)
        elif (parent, child) in self._constraints or (child, parent) in self._constraints:
            old = self._constraints.pop((child, parent), None)
            T_have = self.get(parent, child)
            dp, da = self._disagreement(T_have, T)
            if dp > tol or da > tol:
                if old is not None:
                    self._constraints[(child, parent)] = old
                raise ValueError(
                    f"loop edge {parent!r} -> {child!r} disagrees with the tree by {dp:.3g} in "
                    f"translation and {da:.3g} rad in rotation (tol {tol:g}).")
            self._constraints[(parent, child)] = T
        else:
            raise ValueError(f"replace=True needs an existing edge between {parent!r} and {child!r}; "
                             "there is none.")

    def remove(self, frame: str) -> None:
        """Remove a frame that is a leaf (or a root with one child); loop edges at it go too.

        Raises ValueError naming the frames it would split off otherwise.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", np.eye(4))
        >>> tree.add("base", "tool", np.eye(4))
        >>> tree.remove("tool")
        >>> tree.frames
        ('world', 'base')
        """
        self._known(frame)
        kids = self._children[frame]
        parent = self._parent[frame]
        if len(kids) + (parent is not None) > 1:
            raise ValueError(f"removing frame {frame!r} would split the tree: it connects "
                             f"{', '.join(repr(f) for f in ([parent] if parent else []) + kids)}.")
        if kids:  # a root with one child: the child becomes a root
            (kid,) = kids
            self._parent[kid] = None
            del self._edge[kid]
            self._invalidate(kid)
        if parent is not None:
            self._children[parent].remove(frame)
            del self._edge[frame]
        self._cache.pop(frame, None)
        del self._parent[frame], self._children[frame]
        self._constraints = {k: v for k, v in self._constraints.items() if frame not in k}

    def check_consistency(self, tol: float | None = None) -> None:
        """Re-check every loop edge; raise ValueError naming a cycle that disagrees.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "a", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.add("a", "b", se3.transl([1.0, 0.0, 0.0]))
        >>> tree.add("world", "b", se3.transl([2.0, 0.0, 0.0]))
        >>> tree.check_consistency()                                     # no error: the loop agrees
        """
        tol = self.tol if tol is None else check_positive(tol, "tol")
        for (a, b), T in self._constraints.items():
            dp, da = self._disagreement(self.get(a, b), T)
            if dp > tol or da > tol:
                up_a, up_b = self._path(a, b)  # type: ignore[misc]  # a loop edge's ends are connected
                cycle = " -> ".join(up_a + up_b[-2::-1] + [a])
                raise ValueError(f"cycle {cycle} disagrees by {dp:.3g} in translation and "
                                 f"{da:.3g} rad in rotation (tol {tol:g}).")

    # -- text and files --------------------------------------------------------------
    def __str__(self) -> str:
        lines: list[str] = []

        def walk(frame: str, prefix: str, last: bool, top: bool) -> None:
            shape = self._edge[frame].shape[:-2] if frame in self._edge else ()
            tag = f"  [{' x '.join(map(str, shape))} poses]" if shape else ""
            lines.append(frame + tag if top else f"{prefix}{'└── ' if last else '├── '}{frame}{tag}")
            kids = self._children[frame]
            for i, kid in enumerate(kids):
                walk(kid, prefix if top else prefix + ("    " if last else "│   "), i == len(kids) - 1, False)

        for f, p in self._parent.items():
            if p is None:
                walk(f, "", True, True)
        for a, b in self._constraints:
            lines.append(f"loop: {a} -> {b}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"FrameTree({len(self)} frames, {len(self._constraints)} loop edges)"

    def to_dict(self) -> dict:
        """Plain dict (JSON/YAML-ready): frames, tree edges and loop edges with nested-list T.

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> d = tree.to_dict()
        >>> d["frames"]
        ['world', 'base']
        >>> bool(np.allclose(FrameTree.from_dict(d).get("world", "base"), tree.get("world", "base")))
        True
        """
        edges = [{"parent": p, "child": c, "T": self._edge[c].tolist()}
                 for c, p in self._parent.items() if p is not None]
        loops = [{"parent": a, "child": b, "T": T.tolist()} for (a, b), T in self._constraints.items()]
        return {"frames": list(self._parent), "edges": edges, "loops": loops, "tol": self.tol}

    @classmethod
    def from_dict(cls, data: dict) -> "FrameTree":
        """Inverse of :meth:`to_dict` (checks every transform again).

        Examples
        --------
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.rotz(0.5))
        >>> copy = FrameTree.from_dict(tree.to_dict())
        >>> bool(np.allclose(copy.get("base", "world"), se3.rotz(-0.5)))
        True
        """
        if not isinstance(data, dict) or "edges" not in data:
            raise ValueError("`data` must be a dict with keys 'frames', 'edges' (and optional 'loops').")
        tree = cls(tol=data.get("tol", 1e-9))
        for f in data.get("frames", []):
            if f not in tree._parent:
                tree._parent[tree._check_name(f, "frames[]")] = None
                tree._children[f] = []
        for key in ("edges", "loops"):
            for i, e in enumerate(data.get(key, [])):
                try:
                    tree.add(e["parent"], e["child"], e["T"])
                except (KeyError, TypeError) as exc:
                    raise ValueError(f"`{key}[{i}]` must have 'parent', 'child' and 'T'; {exc}") from None
        return tree

    def save(self, path) -> None:
        """Write the tree to a .json or .yaml/.yml file.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> tree = FrameTree()
        >>> tree.add("world", "base", se3.transl([1.0, 0.0, 0.0]))
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "frames.json"
        >>> tree.save(path)
        >>> FrameTree.load(path).get("world", "base")[:3, 3]
        array([1., 0., 0.])
        """
        path = pathlib.Path(path)
        data = self.to_dict()
        suffix = path.suffix.lower()
        if suffix == ".json":
            path.write_text(json.dumps(data, indent=1))
        elif suffix in (".yaml", ".yml"):
            path.write_text(_yaml().safe_dump(data, sort_keys=False))
        else:
            raise ValueError(f"`path` must end in .json, .yaml or .yml; got {path.name!r}.")

    @classmethod
    def load(cls, path) -> "FrameTree":
        """Read a tree written by :meth:`save`.

        Examples
        --------
        >>> import pathlib, tempfile
        >>> tree = FrameTree()
        >>> tree.add("world", "camera", se3.transl([0.0, 0.0, 2.0]))
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "frames.json"
        >>> tree.save(path)
        >>> FrameTree.load(path).frames
        ('world', 'camera')
        """
        path = pathlib.Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".json", ".yaml", ".yml"):
            raise ValueError(f"`path` must end in .json, .yaml or .yml; got {path.name!r}.")
        text = path.read_text()
        if suffix == ".json":
            try:
                data = json.loads(text)
            except ValueError as exc:
                raise ValueError(f"{path.name}: not valid JSON: {exc}") from None
        else:
            yaml = _yaml()
            try:
                data = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                raise ValueError(f"{path.name}: not valid YAML: {exc}") from None
        return cls.from_dict(data)


def _yaml():
    try:
        import yaml
    except ImportError:
        raise ImportError("YAML files need PyYAML: pip install 'kinchain[files]'.") from None
    return yaml
