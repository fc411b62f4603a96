"""Compiling the planner kernels (`plan/_kernels.py`) against the collision kernels, or against any checks.

``kernels()`` binds ``scratch`` / ``config_free_ws`` / ``motion_free_ws`` / ``interior_free_ws`` of
``collision/_kernels.py`` into the planner module's globals (``scratch``; ``interior``, ``onward``; ``config_free``,
``state_free`` = config_free_ws;
``motion_free`` = motion_free_ws; ``edge_free`` = interior_free, ``segment_free`` = full_free), then
compiles everything with Numba's disk cache.
Numba keys a cached function on its own file only, so kernels compiled against an older
``collision/_kernels.py`` would otherwise be loaded after that file changed: the loader
folds a hash of that file (and ``robot/_kernels.py``) into the cache stamp of every
planner kernel (``_cache_file._source_stamp``, a private attribute checked defensively:
when it is missing the kernels compile without the disk cache instead, never stale).

``generic(cf, mf)`` compiles copies of the search kernels whose check names are bound to
other Numba functions (the tests' joint-space boxes); those copies are never disk-cached.
"""

from __future__ import annotations

import hashlib
import pathlib
import types

_STATE: dict = {}


def _callee_hash() -> str:
    """Hash of the sources the planner kernels link in (collision kernels, FK kernels)."""
    root = pathlib.Path(__file__).resolve().parents[1]
    h = hashlib.sha1()
    for rel in ("collision/_kernels.py", "robot/_kernels.py"):
        p = root / rel
        h.update(p.read_bytes() if p.exists() else b"-")
    return h.hexdigest()


def _helpers():
    """The planner module with its check-free helpers compiled (cached, they call nothing else)."""
    if "helpers" not in _STATE:
        from ..robot._jit import jit_into
        from . import _kernels as k

        jit_into(vars(k), internal=k.HELPERS, plain=k.PLAIN, error_model="numpy")
        _STATE["helpers"] = k
    return _STATE["helpers"]


def kernels():
    """The planner module, its kernels compiled on the collision kernels (Numba required)."""
    if "bound" in _STATE:
        return _STATE["bound"]
    import numba

    from ..collision import _kernels as ck

    k = _helpers()
    if ck.load() is None:
        raise ImportError("the planner needs numba (pip install kinchain[fast]).")
    g = vars(k)
    g["config_free"], g["motion_free"], g["scratch"] = ck.config_free_ws, ck.motion_free_ws, ck.scratch
    g["interior"], g["onward"] = ck.interior_free_ws, ck.onward_free_ws
    stamp = _callee_hash()
    for name in k.BOUND[:2] + k.SEARCH + k.BOUND[2:]:  # interior_free, full_free first: the search calls them
        d = numba.njit(cache=True, nogil=True, error_model="numpy")(g[name])
        try:
            f = d._cache._cache_file
            f._source_stamp = tuple(f._source_stamp) + (stamp,)
        except AttributeError:  # a Numba without this layout: no disk cache rather than a stale one
            d = numba.njit(nogil=True, error_model="numpy")(d.py_func)
        g[name] = d
        if name == "interior_free":
            g["state_free"], g["edge_free"] = ck.config_free_ws, d
        if name == "full_free":
            g["segment_free"] = d
    _STATE["bound"] = k
    return k


def generic(cf, mf) -> dict:
    """``{"rrt", "reduce", "shortcut"}`` compiled with ``state_free = cf`` and ``edge_free = segment_free = mf``
    (their ``ws`` argument dropped: ``scratch`` is a dummy here)."""
    key = (id(cf), id(mf))
    if key in _STATE:
        return _STATE[key][0]
    import numba
    import numpy as np

    k = _helpers()
    ns = dict(vars(k))

    def state(model, ws, q):
        return cf(model, q)

    def motion(model, ws, q0, q1, step):
        return mf(model, q0, q1, step)

    def scratch(model):
        return np.zeros(1)

    jit = numba.njit(nogil=True, error_model="numpy")
    ns.update(state_free=jit(state), edge_free=jit(motion), segment_free=jit(motion), scratch=jit(scratch))
    out = {}
    for name in k.SEARCH:
        src = getattr(vars(k)[name], "py_func", vars(k)[name])
        fn = types.FunctionType(src.__code__, ns, name, src.__defaults__)
        ns[name] = out[name] = numba.njit(nogil=True, error_model="numpy")(fn)
    _STATE[key] = (out, cf, mf)  # keeps cf and mf alive, so their ids stay theirs
    return out
