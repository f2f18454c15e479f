"""Process pools for the parallel phases (collecting, learning, playing): forked workers that
share the parent's memory and each use one BLAS thread."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

from threadpoolctl import threadpool_limits


def _one_blas_thread() -> None:
    # OpenBLAS starts a thread per core in every process. The learner's LP loop multiplies a
    # pattern matrix by a vector (a BLAS gemv) round after round, and two workers on two cores
    # then ran four busy threads: a RandomNegative colour took 64-71 s beside the positive
    # reward's 46 s, against 45-60 s and 28-36 s with one thread each; the whole 200k-frame
    # RandomNegative learn 195-206 s against 253-267 s, the same model (2026-12-22, alternated).
    threadpool_limits(1)


def fork_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` forked processes (they inherit module state such as a learner),
    each limited to one BLAS thread."""
    context = multiprocessing.get_context("fork")
    return ProcessPoolExecutor(workers, mp_context=context, initializer=_one_blas_thread)
