"""Compiling the planner kernels (`plan/_kernels.py`) against the collision kernels.

``kernels()`` binds ``config_free`` / ``motion_free`` of ``collision/_kernels.py`` into
the planner module's globals, then compiles: helpers with Numba's disk cache, the
``*_with`` kernels (checker as an argument) without it, the bound ``rrt`` / ``shortcut`` /
``edges_free`` with it. Numba keys a cached function on its own file only, so a bound
kernel compiled against an older ``collision/_kernels.py`` (or the FK kernels it calls)
would otherwise be loaded after that file changed: the loader folds a hash of those
sources into the cache stamp of every bound kernel (``_cache_file._source_stamp``, a
private attribute checked defensively: when it is missing the bound kernels compile
without the disk cache instead, never stale).
"""

from __future__ import annotations

import hashlib
import pathlib

_STATE: dict = {}


def _callee_hash() -> str:
    """Hash of the sources the bound kernels link in (collision kernels and the FK kernels)."""
    root = pathlib.Path(__file__).resolve().parents[1]
    h = hashlib.sha1()
    for rel in ("collision/_kernels.py", "robot/_kernels.py"):
        p = root / rel
        h.update(p.read_bytes() if p.exists() else b"-")
    return h.hexdigest()


def generic():
    """The planner module with helpers and ``*_with`` kernels compiled (Numba required)."""
    if "generic" in _STATE:
        return _STATE["generic"]
    import numba

    from ..robot._jit import jit_into
    from . import _kernels as k

    g = vars(k)
    jit_into(g, internal=k.HELPERS, error_model="numpy")
    for name in k.GENERIC:
        g[name] = numba.njit(nogil=True, error_model="numpy")(g[name])
    _STATE["generic"] = k
    return k


def kernels():
    """The planner module with ``rrt`` / ``shortcut`` / ``edges_free`` bound to the collision kernels."""
    if "bound" in _STATE:
        return _STATE["bound"]
    import numba

    from ..collision import _kernels as ck

    k = generic()
    ck.load()
    g = vars(k)
    g["config_free"], g["motion_free"] = ck.config_free, ck.motion_free
    stamp = _callee_hash()
    for name in k.BOUND_HELPERS + k.BOUND:
        d = numba.njit(cache=True, nogil=True, error_model="numpy")(g[name])
        try:
            f = d._cache._cache_file
            f._source_stamp = tuple(f._source_stamp) + (stamp,)
        except AttributeError:  # a Numba without this layout: no disk cache rather than a stale one
            d = numba.njit(nogil=True, error_model="numpy")(d.py_func)
        g[name] = d
    _STATE["bound"] = k
    return k
