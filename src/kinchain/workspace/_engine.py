"""Who calls the chunk functions: this process, a local process pool, or Dask.

The engines differ only in who calls ``fn(i, task, robot)``; each result is
handed to ``collect(i, result)`` as it arrives (in any order: the reductions
are exact and order-independent). The robot and the task travel once per
worker: as the pool initializer's arguments, or scattered to every Dask worker.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

_DASK_EXTRA = "this needs dask.distributed, which is not installed: pip install 'kinchain[dask]'."

_BROKEN = ("a local worker process died. Scripts that run maps on several processes (workers > 1, the "
           "default) must guard their top level with `if __name__ == \"__main__\":` (Python's spawn start "
           "method runs the main module again in every worker); or pass workers=1.")

# per pool worker: the robot and the task, unpickled once by the initializer
_WORKER: dict = {}


def _init_worker(payload: bytes) -> None:
    os.environ["NUMBA_NUM_THREADS"] = "1"      # before anything imports numba: one core per process
    _WORKER["fn"], _WORKER["task"], _WORKER["robot"] = pickle.loads(payload)


def _call_worker(i: int):
    return i, _WORKER["fn"](i, _WORKER["task"], _WORKER["robot"], True)


def _bar(progress, total: int, unit: str, desc: str):
    if progress is None:
        progress = total >= 10**6 and hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ModuleNotFoundError:
        if progress is True:
            raise ImportError('`progress=True` needs tqdm: pip install "kinchain[progress]".') from None
        return None
    return tqdm(total=total, unit=unit, desc=desc, unit_scale=True)


def run(fn, task, robot, todo, collect, *, client=None, workers=None, progress=None, unit="sample",
        desc="workspace", connect_timeout: float = 10.0) -> None:
    """Call ``fn(i, task, robot)`` for every chunk index in `todo`; `collect(i, result)` each result."""
    todo = list(todo)
    bar = _bar(progress, sum(task.size(i) for i in todo), unit, desc)
    try:
        if client is not None:
            _run_dask(fn, task, robot, todo, collect, client, bar, connect_timeout)
        else:
            _run_local(fn, task, robot, todo, collect, workers, bar)
    finally:
        if bar is not None:
            bar.close()


def _done(collect, bar, task, i, result) -> None:
    collect(i, result)
    if bar is not None:
        bar.update(task.size(i))


def _run_local(fn, task, robot, todo, collect, workers, bar) -> None:
    workers = os.cpu_count() or 1 if workers is None else workers
    if workers <= 1 or len(todo) <= 1:
        for i in todo:               # in this process: Numba's own threads, no start-up cost
            _done(collect, bar, task, i, fn(i, task, robot))
        return
    payload = pickle.dumps((fn, task, robot))
    # spawn, not fork: forking a process that has run Numba's OpenMP threads aborts the child
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx,
                             initializer=_init_worker, initargs=(payload,)) as pool:
        futures = [pool.submit(_call_worker, i) for i in todo]
        try:
            for fut in as_completed(futures):
                i, result = fut.result()
                _done(collect, bar, task, i, result)
        except BrokenProcessPool:
            raise RuntimeError(_BROKEN) from None
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def connect(client, connect_timeout: float = 10.0):
    """A `distributed.Client` from a Client or a scheduler address; (client, whether we own it)."""
    try:
        import distributed
    except ModuleNotFoundError:
        raise ImportError(_DASK_EXTRA) from None
    if isinstance(client, distributed.Client):
        return client, False
    if not isinstance(client, str):
        raise TypeError(f"`client` must be a dask.distributed.Client, a scheduler address or None; "
                        f"got {type(client).__name__}.")
    t0 = time.monotonic()
    try:
        return distributed.Client(client, timeout=connect_timeout), True
    except (OSError, TimeoutError) as exc:
        raise ConnectionError(f"no Dask scheduler answered at {client!r} within {connect_timeout:g} s "
                              f"({time.monotonic() - t0:.1f} s): {exc}") from None


def _run_dask(fn, task, robot, todo, collect, client, bar, connect_timeout) -> None:
    client, own = connect(client, connect_timeout)   # first: it names the extra when dask is missing
    from distributed import as_completed as dask_completed
    try:
        robot_f = client.scatter(robot, broadcast=True, hash=False)
        task_f = client.scatter(task, broadcast=True, hash=False)
        futures = client.map(fn, todo, task=task_f, robot=robot_f, single_thread=True, pure=False)
        index = {f.key: i for f, i in zip(futures, todo)}
        for fut in dask_completed(futures):
            _done(collect, bar, task, index[fut.key], fut.result())
            fut.release()
    finally:
        if own:
            client.close()
