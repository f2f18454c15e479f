"""The worker pools of the parallel phases."""

import numpy as np
from threadpoolctl import threadpool_info

from schemalang.workers import fork_pool

_INHERITED = None  # set before the fork: a worker sees it without pickling


def _blas_threads(_: int) -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def _inherited(_: int) -> int:
    return int(_INHERITED.sum())


def test_every_worker_runs_one_blas_thread():
    assert any(pool["user_api"] == "blas" for pool in threadpool_info())  # numpy's is loaded
    with fork_pool(2) as pool:
        counts = list(pool.map(_blas_threads, range(4)))
    assert counts == [[1]] * 4


def test_workers_inherit_the_parents_module_state():
    global _INHERITED
    _INHERITED = np.arange(10)
    try:
        with fork_pool(2) as pool:
            assert list(pool.map(_inherited, range(3))) == [45] * 3
    finally:
        _INHERITED = None
