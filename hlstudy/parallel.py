"""Independent computations in worker processes, results in the order of their inputs.

Every parallel piece of hlstudy (the learner's characters, the power analyses, the link
step's features) is seeded per item, so running it in workers gives the same bytes as
running it in turn.  Workers use one BLAS thread: the matrices here are small, and threads
on 2 cores only contend with the other worker.  A worker's warnings are raised again in the
parent, in the items' order, so that whoever collects them (the report's notes) sees them.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


class WorkerInterrupted(KeyboardInterrupt):
    """A worker process ended by a signal (a Ctrl-C that reached it, a kill, the kernel's
    out-of-memory killer): its results are lost, so the command stops as if interrupted
    (exit 130, every file as it was) instead of carrying on without them."""


def default_jobs() -> int:
    """Worker processes to use: the CPUs this process may run on.

    >>> default_jobs() >= 1
    True
    """
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@functools.cache
def _controller():
    # threadpoolctl finds the loaded BLAS libraries by scanning the process (2-16 ms a call):
    # once per process is enough, numpy's and scipy's are loaded before any model runs
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextmanager
def blas_threads(limit: int | None) -> Iterator[None]:
    """A context in which the BLAS uses at most ``limit`` threads (None: as many as it has).

    >>> with blas_threads(1):
    ...     pass
    """
    if limit is None:
        yield
        return
    with _controller().limit(limits=limit):
        yield


def _one_blas_thread() -> None:
    _controller().limit(limits=1)


def _end_at_interrupt(signum, frame) -> None:
    os._exit(130)


def _worker_setup() -> None:
    """A worker: it ends with its parent (a killed command leaves none behind), one BLAS thread,
    and Ctrl-C (which reaches the whole process group) ends it
    at once and quietly: the parent, interrupted too, drops what is left and says so.  Its
    half-written file, if any, is what a killed run leaves, which every writer handles."""
    import signal

    _die_with_parent()
    _one_blas_thread()
    signal.signal(signal.SIGINT, _end_at_interrupt)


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
        from concurrent.futures.process import BrokenProcessPool

        raised: dict[int, list[tuple]] = {}
        with ProcessPoolExecutor(max_workers=min(jobs, len(items)), initializer=_worker_setup) as pool:
            futures = {pool.submit(_recording_warnings, fn, item): i for i, item in enumerate(items)}
            try:
                for future in as_completed(futures):
                    try:
                        results[futures[future]], raised[futures[future]] = future.result()
                    except BrokenProcessPool:
                        raise WorkerInterrupted("a worker process was ended by a signal") from None
                    if bar is not None:
                        bar.update()
            except BaseException:
                # Ctrl-C or an item that failed: the items not started are dropped, not run to
                # the end before the error reaches the user.
                pool.shutdown(wait=True, cancel_futures=True)
                raise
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


def can_run_beside() -> bool:
    """True where :class:`Beside` starts a second process: several CPUs, on Linux, whose
    ``fork`` hands the child what the parent has loaded without pickling it (macOS has
    ``fork`` too, but its system libraries do not survive it in a process with threads).

    >>> isinstance(can_run_beside(), bool)
    True
    """
    import sys

    return default_jobs() > 1 and sys.platform.startswith("linux")


def _die_with_parent() -> None:
    """Ask the kernel to kill this (forked) process when its parent dies (Linux): a killed
    command must not leave a child writing into its staging folder."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _beside_main(target: Callable, send, args: tuple) -> None:
    import traceback

    _die_with_parent()
    _one_blas_thread()  # the parent's side keeps the other core busy
    try:
        target(send, *args)
    except KeyboardInterrupt:
        send(("interrupted",))  # Ctrl-C reached the process group, or a worker of this side was killed
    except BaseException:  # noqa: BLE001 - whatever ended the child, the parent must hear of it
        send(("crashed", traceback.format_exc()))
    send(("end",))


class Beside:
    """A forked process running ``target(send, *args)`` beside the caller; whatever it passes
    to ``send`` reaches ``on_message`` in the caller (in a thread), in order.  ``wait()``
    returns once the child has ended; a child that raised is reported as ``("crashed",
    traceback text)``, one interrupted as ``("interrupted",)``, one that died without ending its
    messages as ``("died", exitcode)`` (negative: the signal that ended it).

    >>> def child(send, x):
    ...     send(("value", x * 2))
    >>> got = []
    >>> with Beside(child, (21,), got.append) as side:
    ...     side.wait()
    >>> got
    [('value', 42)]
    """

    def __init__(self, target: Callable, args: tuple, on_message: Callable[[tuple], None]) -> None:
        import multiprocessing
        import sys
        import threading

        context = multiprocessing.get_context("fork")
        receive, send = context.Pipe(duplex=False)
        for stream in (sys.stdout, sys.stderr):  # nothing buffered may be written twice
            stream.flush()
        self._process = context.Process(target=_beside_main, args=(target, send.send, args), daemon=False)
        self._process.start()
        send.close()
        self._stopping = False

        def listen() -> None:
            while True:
                try:
                    message = receive.recv()
                except EOFError:
                    self._process.join()
                    if not self._stopping:  # unless __exit__ ended it
                        on_message(("died", self._process.exitcode))
                    return
                if message[0] == "end":
                    return
                on_message(message)

        self._listener = threading.Thread(target=listen, daemon=True)
        self._listener.start()

    def wait(self) -> None:
        """Until the child has sent its last message and ended."""
        self._listener.join()
        self._process.join()

    def __enter__(self) -> Beside:
        return self

    def __exit__(self, *exc) -> None:
        if self._process.is_alive():  # an error or Ctrl-C on the caller's side: the child goes too
            self._stopping = True
            self._process.terminate()
        self._process.join()
        self._listener.join(timeout=5)
