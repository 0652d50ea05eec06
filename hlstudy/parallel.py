"""Independent computations in worker processes, results in the order of their inputs.

Every parallel piece of hlstudy (the learner's characters, the power analyses, the link
step's features) is seeded per item, so running it in workers gives the same bytes as
running it in turn.  Workers use one BLAS thread: the matrices here are small, and threads
on 2 cores only contend with the other worker.  A worker's warnings are raised again in the
parent, in the items' order, so that whoever collects them (the report's notes) sees them.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


def default_jobs() -> int:
    """Worker processes to use: the CPUs this process may run on.

    >>> default_jobs() >= 1
    True
    """
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _one_blas_thread() -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def _recording_warnings(fn: Callable[[T], R], item: T) -> tuple[R, list[tuple]]:
    """``fn(item)`` in a worker, with the warnings it raised (to be raised again in the parent,
    where the report turns them into notes)."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = fn(item)
    return result, [(str(w.message), w.category, w.filename, w.lineno) for w in caught]


def map_in_order(fn: Callable[[T], R], items: Sequence[T], jobs: int = 1, progress: str | None = None) -> list[R]:
    """``[fn(item) for item in items]``, in ``jobs`` processes when more than one (``fn``
    must be a module-level function); ``progress`` names a progress bar shown on a terminal.

    >>> map_in_order(abs, [-2, 3, -1], jobs=2)
    [2, 3, 1]
    """
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(items), desc=progress, unit="item")
    results: dict[int, R] = {}
    if jobs > 1 and len(items) > 1:
        import warnings
        from concurrent.futures import ProcessPoolExecutor, as_completed

        raised: dict[int, list[tuple]] = {}
        with ProcessPoolExecutor(max_workers=min(jobs, len(items)), initializer=_one_blas_thread) as pool:
            futures = {pool.submit(_recording_warnings, fn, item): i for i, item in enumerate(items)}
            for future in as_completed(futures):
                results[futures[future]], raised[futures[future]] = future.result()
                if bar is not None:
                    bar.update()
        for i in range(len(items)):  # in the items' order, as the serial path raises them
            for message, category, filename, lineno in raised[i]:
                warnings.warn_explicit(message, category, filename, lineno)
    else:
        for i, item in enumerate(items):
            results[i] = fn(item)
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    return [results[i] for i in range(len(items))]
