"""kinchain.workspace on a real dask.distributed LocalCluster of worker processes.

The map must be identical to the one made in this process: with 1 or 2 workers, and after a
worker process is killed in the middle of a run (Dask recomputes its tasks elsewhere).
"""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from kinchain import models, workspace  # noqa: E402

# 32 tasks, with manipulability
MAP = {"samples": 32 * 2**13, "voxel": 0.1, "chunk": 2**13, "directions": 6, "seed": 3}
CAP = {"voxel": 0.25, "directions": 10, "rolls": 3, "envelope": 50_000, "chunk": 600, "seed": 1}


def _cluster(n):
    return distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                    silence_logs=40)


@pytest.fixture(scope="module")
def puma():
    return models.puma560()


@pytest.fixture(scope="module")
def reference(puma):
    return workspace.reachability(puma, workers=1, **MAP), workspace.capability(puma, workers=1, **CAP)


@pytest.fixture(scope="module")
def client2():
    with _cluster(2) as cluster, distributed.Client(cluster) as client:
        yield client


def _same(a, b):
    np.testing.assert_array_equal(a.counts, b.counts)
    np.testing.assert_array_equal(a.manipulability_max, b.manipulability_max)
    np.testing.assert_array_equal(a.direction_counts, b.direction_counts)


def test_two_workers_and_one_worker_give_the_local_map(puma, reference, client2):
    ref, cref = reference
    _same(workspace.reachability(puma, client=client2, **MAP), ref)
    np.testing.assert_array_equal(workspace.capability(puma, client=client2, **CAP).solved, cref.solved)
    with _cluster(1) as cluster:
        _same(workspace.reachability(puma, client=cluster.scheduler_address, **MAP), ref)   # by address


def test_a_killed_worker_leaves_the_map_unchanged(puma, reference, client2, monkeypatch):
    from kinchain.workspace import _engine

    ref, _ = reference
    before = client2.run(os.getpid)                 # {worker address: pid}
    real_done, seen = _engine._done, []

    def done_then_kill(collect, bar, task, i, result):
        seen.append(i)
        if len(seen) == 1:                          # the first result is in: kill a worker mid-run
            os.kill(next(iter(before.values())), signal.SIGKILL)
        real_done(collect, bar, task, i, result)

    monkeypatch.setattr(_engine, "_done", done_then_kill)
    m = workspace.reachability(puma, client=client2, **MAP)
    assert sorted(seen) == list(range(32))          # every chunk reduced exactly once
    _same(m, ref)
    client2.wait_for_workers(2, timeout=60)          # the nanny restarts the killed worker
    assert set(client2.run(os.getpid).values()) != set(before.values())


def test_unreachable_scheduler_fails_within_its_timeout(puma):
    outcome = {}

    def attempt():
        try:
            workspace.reachability(puma, 1000, voxel=0.1, client="tcp://127.0.0.1:9", connect_timeout=2.0)
        except Exception as exc:   # noqa: BLE001 - checked below
            outcome["exc"] = exc

    t = threading.Thread(target=attempt, daemon=True)
    t.start()
    t.join(timeout=60)
    assert not t.is_alive(), "reachability hung on a scheduler nobody listens on"
    with pytest.raises(ConnectionError, match="no Dask scheduler answered at 'tcp://127.0.0.1:9' within 2 s"):
        raise outcome["exc"]


def test_client_of_the_wrong_type(puma):
    with pytest.raises(TypeError, match="`client` must be a dask.distributed.Client, a scheduler address or None"):
        workspace.reachability(puma, 1000, voxel=0.1, client=8786)
