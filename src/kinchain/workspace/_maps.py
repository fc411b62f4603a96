"""`WorkspaceMap` and `CapabilityMap`: frozen results with their own .npz files."""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .._checks import as_batch

FORMAT = 1


def chain_hash(robot) -> str:
    """SHA-256 (hex, 16 digits) of the robot's chain arrays and joint limits."""
    ch = robot.chain
    h = hashlib.sha256()
    for arr in (ch.base, ch.pre, ch.axis, ch.prismatic, ch.qoffset, ch.post, ch.tool,
                ch.coupling if ch.coupling is not None else np.zeros(0), robot.qlim):
        a = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True, eq=False)
class _Map:
    origin: np.ndarray
    voxel: float
    robot_name: str
    chain_hash: str
    params: dict
    seed: int
    version: str
    done: np.ndarray = field(repr=False)   # (nchunks,) bool: chunks already reduced into the arrays

    def _grid_array(self) -> np.ndarray:
        raise NotImplementedError

    def _arrays(self) -> dict:
        raise NotImplementedError

    @classmethod
    def _from_arrays(cls, meta: dict, data: dict):
        raise NotImplementedError

    @property
    def reachable(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def shape(self) -> tuple:
        return tuple(self._grid_array().shape[:3])

    @property
    def complete(self) -> bool:
        """True when every chunk is in (False only for a partial file written during a run)."""
        return bool(np.all(self.done))

    def index_of(self, points: ArrayLike) -> np.ndarray:
        """Voxel indices (..., 3) int of points (..., 3) in the map's frame (may lie outside the grid)."""
        p = as_batch(points, "points", (3,))
        return np.floor((p - self.origin) / self.voxel).astype(np.int64)

    def centres(self) -> np.ndarray:
        """Voxel centres, shape (nx, ny, nz, 3)."""
        axes = [self.origin[d] + (np.arange(n) + 0.5) * self.voxel for d, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def volume(self) -> float:
        """Reachable voxels times voxel^3 (model unit cubed)."""
        return float(np.count_nonzero(self.reachable) * self.voxel ** 3)

    def _check_robot(self, robot) -> None:
        if robot is not None and chain_hash(robot) != self.chain_hash:
            raise ValueError(f"this map was made for robot {self.robot_name!r} (chain hash {self.chain_hash}), "
                             f"not for {robot.name or 'this robot'!r} (chain hash {chain_hash(robot)}).")

    # -- files ---------------------------------------------------------------
    def save(self, path) -> str:
        """Write the map to a compressed .npz file; returns the path."""
        meta = {"format": FORMAT, "kind": type(self).__name__, "robot_name": self.robot_name,
                "chain_hash": self.chain_hash, "params": self.params, "seed": self.seed,
                "version": self.version, "voxel": self.voxel}
        arrays = {k: v for k, v in self._arrays().items() if v is not None}
        path = str(path)
        tmp = path + ".tmp.npz"
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), origin=self.origin, done=self.done, **arrays)
        import os
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path, *, robot=None, partial: bool = False):
        """Read a map written by `save`.

        Parameters
        ----------
        path : str or path-like
        robot : SerialRobot, optional
            When given, the file must have been made for this chain (same hash).
        partial : bool, default False
            Accept a file of an interrupted run (see ``complete``).

        Raises
        ------
        ValueError
            The file is not a kinchain map of this kind, is corrupted, was made
            for another robot, or is partial (without ``partial=True``).
        """
        try:
            with open(path, "rb") as f, np.load(f, allow_pickle=False) as z:   # our handle: closed on any error
                data = {k: z[k] for k in z.files}
            meta = json.loads(str(data.pop("meta")))
            kind, fmt = meta["kind"], meta["format"]
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ValueError(f"{path}: not a readable kinchain workspace map (corrupted or another file?): "
                             f"{exc}") from None
        if kind != cls.__name__ or fmt != FORMAT:
            raise ValueError(f"{path}: holds a {kind} (format {fmt}), not a {cls.__name__} (format {FORMAT}).")
        try:
            obj = cls._from_arrays(meta, data)
        except (KeyError, ValueError, TypeError) as exc:
            raise ValueError(f"{path}: inconsistent kinchain workspace map (corrupted?): {exc}") from None
        obj._check_robot(robot)
        if not partial and not obj.complete:
            raise ValueError(f"{path}: partial map ({int(obj.done.sum())} of {obj.done.size} chunks); finish it "
                             "with resume=True or pass partial=True.")
        return obj


@dataclass(frozen=True, eq=False)
class WorkspaceMap(_Map):
    """Reachability by FK sampling (`kinchain.workspace.reachability`).

    Attributes
    ----------
    origin : ndarray, shape (3,)
        Corner of voxel [0, 0, 0] in the robot's base frame (the frame `robot.fk` returns).
    voxel : float
        Edge length (model unit).
    counts : ndarray of int64, shape (nx, ny, nz)
        Samples whose tool position fell in each voxel.
    manipulability_max : ndarray, shape (nx, ny, nz)
        Largest `robot.manipulability(q)` seen per voxel; -inf where not reached,
        NaN everywhere when the run had ``manipulability=False``.
    direction_counts : ndarray of int64, shape (nx, ny, nz, K), or None
        Samples per voxel whose tool z axis is nearest to ``directions[k]``.
    directions : ndarray, shape (K, 3), or None
        The Fibonacci sphere (`docs/workspace.md`).
    robot_name, chain_hash, params, seed, version
        What made the map.
    """

    counts: np.ndarray = field(default=None, repr=False)  # type: ignore[arg-type]
    manipulability_max: np.ndarray = field(default=None, repr=False)  # type: ignore[arg-type]
    direction_counts: np.ndarray | None = field(default=None, repr=False)
    directions: np.ndarray | None = field(default=None, repr=False)

    def _grid_array(self):
        return self.counts

    @property
    def reachable(self) -> np.ndarray:
        """counts > 0, shape (nx, ny, nz)."""
        return self.counts > 0

    @property
    def samples(self) -> int:
        return int(self.params["samples"])

    def _arrays(self) -> dict:
        return {"counts": self.counts, "manipulability_max": self.manipulability_max,
                "direction_counts": self.direction_counts, "directions": self.directions}

    @classmethod
    def _from_arrays(cls, meta, data):
        counts = data["counts"].astype(np.int64)
        if counts.ndim != 3 or data["manipulability_max"].shape != counts.shape:
            raise ValueError("counts / manipulability_max shapes differ")
        dc = data.get("direction_counts")
        return cls(origin=data["origin"], voxel=float(meta["voxel"]), robot_name=meta["robot_name"],
                   chain_hash=meta["chain_hash"], params=meta["params"], seed=int(meta["seed"]),
                   version=meta["version"], done=data["done"].astype(bool), counts=counts,
                   manipulability_max=data["manipulability_max"], direction_counts=dc,
                   directions=data.get("directions"))

    def __repr__(self) -> str:
        return (f"WorkspaceMap({self.robot_name!r}, shape={self.shape}, voxel={self.voxel:g}, "
                f"reachable={int(self.reachable.sum())}, samples={self.samples})")


@dataclass(frozen=True, eq=False)
class CapabilityMap(_Map):
    """Zacharias' capability map (`kinchain.workspace.capability`).

    Attributes
    ----------
    solved : ndarray of int32, shape (nx, ny, nz, K)
        Solved rolls of direction k at each voxel centre (0 .. rolls).
    tried : ndarray of bool, shape (nx, ny, nz)
        Voxels whose poses were given to IK (the dilated FK envelope); the others are 0.
    directions : ndarray, shape (K, 3)
        Tool z axes (Fibonacci sphere); ``rolls`` rotations about each.
    rolls : int
    ik_solved, ik_tried : int
        IK problems solved / tried in all.
    method : str
        "ik_all" (closed form) or "ik" (numerical).
    """

    solved: np.ndarray = field(default=None, repr=False)  # type: ignore[arg-type]
    tried: np.ndarray = field(default=None, repr=False)  # type: ignore[arg-type]
    directions: np.ndarray = field(default=None, repr=False)  # type: ignore[arg-type]
    rolls: int = 1

    def _grid_array(self):
        return self.tried

    @property
    def index(self) -> np.ndarray:
        """Reachability index: solved / tried poses per voxel, in [0, 1], shape (nx, ny, nz)."""
        return self.solved.sum(axis=-1) / float(len(self.directions) * self.rolls)

    @property
    def reachable(self) -> np.ndarray:
        """index > 0."""
        return np.any(self.solved > 0, axis=-1)

    @property
    def ik_tried(self) -> int:
        return int(self.tried.sum()) * len(self.directions) * self.rolls

    @property
    def ik_solved(self) -> int:
        return int(self.solved.sum(dtype=np.int64))

    @property
    def method(self) -> str:
        return str(self.params["method"])

    def _arrays(self) -> dict:
        return {"solved": self.solved, "tried": self.tried, "directions": self.directions,
                "rolls": np.array(self.rolls)}

    @classmethod
    def _from_arrays(cls, meta, data):
        solved, tried = data["solved"].astype(np.int32), data["tried"].astype(bool)
        dirs = data["directions"]
        if solved.shape != tried.shape + (len(dirs),):
            raise ValueError("solved / tried / directions shapes differ")
        return cls(origin=data["origin"], voxel=float(meta["voxel"]), robot_name=meta["robot_name"],
                   chain_hash=meta["chain_hash"], params=meta["params"], seed=int(meta["seed"]),
                   version=meta["version"], done=data["done"].astype(bool), solved=solved, tried=tried,
                   directions=dirs, rolls=int(data["rolls"]))

    def __repr__(self) -> str:
        return (f"CapabilityMap({self.robot_name!r}, shape={self.shape}, voxel={self.voxel:g}, "
                f"directions={len(self.directions)}, rolls={self.rolls}, ik={self.ik_solved}/{self.ik_tried})")
