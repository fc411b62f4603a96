"""The compile-on-demand step shared by the Numba kernel modules, and the thread split of batches.

Each kernel module (``robot/_kernels``, ``robot/_jac_kernels``,
``ik/_lm_kernels``, ``ik/_analytic_kernels``) is plain Python at import; its loader calls :func:`jit_into` with its own
``globals()`` and the names to compile, which replaces each function in that
module's namespace by a ``numba.njit(cache=True, nogil=True)`` dispatcher.
Kernels then call each other by global name as compiled code, and the
machine code is cached on disk next to the module (keyed by that module's
source). A kernel module that calls compiled kernels of *another* file passes
that file in ``depends``: Numba's cache checks only the caller's own file, so
a hash of each dependency is folded into the caller's cache stamp and an edit
of the callee recompiles the caller instead of loading a stale copy.

Batches run on all cores without ``parallel=True``: the serial kernels
release the GIL (``nogil``), and :func:`run_split` calls one on contiguous
row blocks from a small thread pool. That keeps one compiled variant per
kernel (a ``parallel=True`` twin cost about as much compile time again as the
serial kernel, and Numba's disk cache cannot hold both flavours of one
function). ``NUMBA_NUM_THREADS`` (if set) caps the threads, as it would for
Numba's own pool.
"""

from __future__ import annotations

import os
import threading

__all__ = ["jit_into", "run_split", "threads"]

_POOL: list = [None]
_LOCK = threading.Lock()


def jit_into(g: dict, *, inline=(), plain=(), internal=(), depends=(), **options) -> bool:
    """Compile the named functions of module globals `g` in place; False without Numba.

    `inline` names are compiled with ``inline="always"`` (Numba IR inlining: only for
    tiny helpers, it costs compile time in every caller); `internal` names are only ever
    called from other kernels, so they get no CPython wrapper (``no_cpython_wrapper``:
    less to build on a first compile); `options` go to every ``numba.njit`` call (e.g.
    ``error_model="numpy"``). Every kernel is ``nogil``. `depends`: source files whose
    compiled kernels these call (their content hash joins each cache entry's freshness stamp).
    """
    try:
        import numba
    except ImportError:
        return False
    variants: tuple[tuple[tuple, dict], ...] = ((tuple(inline), {"inline": "always"}), (tuple(plain), {}),
                                                (tuple(internal), {"no_cpython_wrapper": True}))
    with _LOCK:       # two threads may reach a loader at once (workspace maps run chunks on threads)
        for names, flags in variants:
            for name in names:
                if hasattr(g[name], "py_func"):     # already compiled-on-demand by the other thread
                    continue
                g[name] = numba.njit(cache=True, nogil=True, **flags, **options)(g[name])
                if depends:
                    _fold_stamp(g[name], depends)
    return True


def _fold_stamp(dispatcher, depends) -> None:
    """Make `dispatcher`'s disk-cache entries fresh only for the current content of `depends` too.

    Numba compares the stamp stored in the cache index with the caller's own file stamp; the
    stamp becomes (that stamp, hashes of the dependencies). Private API, checked defensively:
    if it is not there, the dispatcher is compiled without the disk cache (slow, never stale).
    """
    import hashlib

    digest = []
    for path in depends:
        with open(path, "rb") as f:
            digest.append(hashlib.sha256(f.read()).hexdigest()[:16])
    try:
        cache_file = dispatcher._cache._cache_file
        cache_file._source_stamp = (cache_file._source_stamp, tuple(digest))
    except AttributeError:  # pragma: no cover - another Numba layout
        from numba.core.caching import NullCache

        dispatcher._cache = NullCache()


def threads() -> int:
    """Threads a batch is split over: ``NUMBA_NUM_THREADS`` if set, else the CPU count."""
    env = os.environ.get("NUMBA_NUM_THREADS", "")
    return max(1, int(env) if env.isdigit() else (os.cpu_count() or 1))


def run_split(call, rows: int, min_rows: int, blocks_per_thread: int = 1) -> list:
    """``[call(a, b), ...]`` over contiguous blocks of ``range(rows)``, in order, on the thread pool.

    One block (a direct call, no thread) when there is one thread or fewer than
    ``2 * min_rows`` rows; otherwise ``threads() * blocks_per_thread`` blocks (more
    blocks than threads balance work that varies per row, such as IK restarts).
    """
    t = threads()
    if t == 1 or rows < 2 * min_rows:
        return [call(0, rows)]
    k = max(2, min(t * blocks_per_thread, rows // min_rows))
    edges = [rows * i // k for i in range(k + 1)]
    pool = _POOL[0]
    if pool is None:
        from concurrent.futures import ThreadPoolExecutor

        pool = _POOL[0] = ThreadPoolExecutor(max_workers=t, thread_name_prefix="kinchain")
    futures = [pool.submit(call, edges[i], edges[i + 1]) for i in range(k)]
    return [f.result() for f in futures]


_ANNOUNCED: set = set()


def is_cached(dispatcher) -> bool:
    """True when Numba's disk cache holds compiled code for `dispatcher` (its index matches the source).

    Uses Numba's cache object (private API, checked defensively): any surprise counts as cached,
    so the worst case is a missing notice, never an error.
    """
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a notice only
        return True


def announce_compile(group: str, dispatcher, seconds: str) -> None:
    """One stderr line, once per process and group, before a first (uncached) compile of `group`."""
    if group in _ANNOUNCED:
        return
    _ANNOUNCED.add(group)
    if not is_cached(dispatcher):
        import sys

        print(f"kinchain: compiling the Numba {group} kernels once ({seconds}; cached on disk for later "
              "runs; `kinchain compile` does this ahead of time)", file=sys.stderr, flush=True)
