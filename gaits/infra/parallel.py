"""Independent pieces of work in forked worker processes, results in order.

A library's transitions are independent of one another once its moves are planned; they
are laid out, timed and rounded in ``jobs`` processes (one per core by default). The
workers are forked, so they read the parent's objects as they are (nothing but each item
and its result is pickled), and every result is what one process would compute, to the
bit. Where ``fork`` is not available, or one job is asked for, the work runs here.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["parallel_map", "default_jobs"]

T = TypeVar("T")
R = TypeVar("R")
_TASK: dict[str, Callable[[Any], Any]] = {}
#: Longest wait for a worker's result before pending signals are looked at [s].
WAKE_S = 0.1


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _run(item: Any) -> Any:
    return _TASK["fn"](item)


def _worker_start() -> None:
    """A worker leaves Ctrl-C to its parent, which kills the pool (:func:`_kill`).

    On Linux it also dies with its parent (``PR_SET_PDEATHSIG``), so no worker outlives a
    parent that was interrupted or killed anywhere.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)     # PR_SET_PDEATHSIG
        if os.getppid() == 1:                           # the parent went before this ran
            os._exit(1)
    except (OSError, AttributeError):                   # pragma: no cover - not Linux
        pass


def parallel_map(fn: Callable[[T], R], items: Sequence[T], jobs: int | None = None,
                 weights: Sequence[float] | None = None,
                 tick: Callable[[], None] | None = None) -> list[R]:
    """``[fn(x) for x in items]``, in ``jobs`` forked processes when there is more than one.

    ``fn`` may be a closure: the workers inherit it when they fork. ``weights``: each
    item's expected cost (e.g. its frames); the heaviest are handed out first, so no
    worker is left with a large item at the end. ``tick`` is called here as each result
    arrives (progress). The results are in ``items``' order.
    """
    n = min(jobs or default_jobs(), len(items))
    if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        out_here = []
        for x in items:
            out_here.append(fn(x))
            if tick is not None:
                tick()
        return out_here
    if weights is not None:
        order = sorted(range(len(items)), key=lambda i: -weights[i])
        done = parallel_map(fn, [items[i] for i in order], jobs, tick=tick)
        out: list[R] = [done[0]] * len(items)
        for i, result in zip(order, done, strict=True):
            out[i] = result
        return out
    from threadpoolctl import threadpool_limits

    _TASK["fn"] = fn
    try:
        # One BLAS thread while the workers run (they inherit it): every core already has
        # a worker, and OpenBLAS's threads on top of them contend for the cores (toppra's
        # small matrix products ran 2-3x slower in two workers than in one process).
        with threadpool_limits(limits=1):
            pool = _pool(n)
            try:
                results = []
                for result in _results(pool.imap(_run, items, chunksize=1)):
                    results.append(result)
                    if tick is not None:
                        tick()
            except BaseException:
                _kill(pool)
                raise
            pool.close()
            pool.join()
            return results
    finally:
        _TASK.clear()


def _pool(n: int) -> Any:
    """A fork pool of ``n`` workers whose helper threads never take Ctrl-C.

    The pool's threads (and the workers, which ignore it anyway) start with SIGINT blocked,
    so the kernel delivers Ctrl-C to the main thread, whose wait it interrupts at once;
    a signal taken by a helper thread would wait for the main thread's next result.
    """
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        return multiprocessing.get_context("fork").Pool(n, _worker_start)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _results(it: Any) -> Any:
    """The results of ``it`` (a pool's imap), waited for in short slices.

    A Ctrl-C that a library's own thread took (OpenBLAS starts threads before any pool) is
    acted on within :data:`WAKE_S`, not only at the next result.
    """
    while True:
        try:
            yield it.next(WAKE_S)
        except StopIteration:
            return
        except multiprocessing.TimeoutError:
            continue


def _kill(pool: Any) -> None:
    """End a pool at once (Ctrl-C, or an error here): its workers are killed.

    Not ``terminate``: an idle worker holds the pool's task-queue lock while it waits, and
    ``terminate`` takes that lock, so it would wait forever on a worker that ignores
    Ctrl-C; nor at exit (its finaliser would do the same).
    """
    for worker in list(getattr(pool, "_pool", [])):
        if worker.is_alive():
            worker.kill()
    for worker in list(getattr(pool, "_pool", [])):
        worker.join(5)
    finaliser = getattr(pool, "_terminate", None)
    if finaliser is not None:
        finaliser.cancel()
