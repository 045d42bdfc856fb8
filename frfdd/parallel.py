"""frfdd's worker pools: joblib's loky processes, each with one BLAS thread, ending with their parent.

Catalogue builds, the detection study's test sets and the training variants all run their tasks
through :func:`map_tasks`; a task's numbers do not depend on whether it runs here or on a worker,
because both pin BLAS to one thread (:func:`one_blas_thread`).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable

__all__ = ["map_tasks", "one_blas_thread", "pinned_call", "single_blas_thread", "watch_parent"]

_CONTROLLER: list = []


def one_blas_thread():
    """A context pinning the BLAS and OpenMP pools to one thread (threadpoolctl; the loaded
    libraries are scanned once per process)."""
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0].limit(limits=1)


def single_blas_thread(function: Callable) -> Callable:
    """Decorator: run ``function`` with one BLAS thread, so that its result does not depend on the
    caller's thread count (LAPACK least squares and products round differently with more threads)."""
    import functools

    @functools.wraps(function)
    def pinned(*args, **kwargs):
        with one_blas_thread():
            return function(*args, **kwargs)

    return pinned


def pinned_call(function: Callable, task: tuple):
    """``function(*task)`` with one BLAS thread: what a worker of :func:`map_tasks` runs (picklable)."""
    with one_blas_thread():
        return function(*task)


def map_tasks(function: Callable, tasks: Iterable[tuple], n_jobs: int, *, unordered: bool = False) -> Iterable:
    """``function(*task)`` for every task, with one BLAS thread: in this process when ``n_jobs`` is 1,
    else on ``n_jobs`` loky workers that end soon after this process does (:func:`watch_parent`).

    Parameters
    ----------
    function
        A picklable function.
    tasks
        Argument tuples.
    n_jobs
        Worker processes (1: in this process).
    unordered
        Yield results as they finish instead of in task order (workers only).

    Returns
    -------
    Iterable
        The results (a generator).

    Examples
    --------
    >>> list(map_tasks(pow, [(2, 3), (3, 2)], 1))
    [8, 9]
    """
    if n_jobs == 1:
        for task in tasks:
            yield pinned_call(function, task)
        return
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered" if unordered else "generator",
                        initializer=watch_parent, initargs=(os.getpid(),))(delayed(pinned_call)(function, task)
                                                                            for task in tasks)


_WATCHDOG_PERIOD_S = 0.2


def watch_parent(parent: int, period: float = _WATCHDOG_PERIOD_S) -> None:
    """Initializer of frfdd's workers: end this process soon after the process ``parent`` that started it dies.

    Loky workers do not watch their parent: one whose parent was killed waits for its next task
    until its idle timeout (300 s by default) and keeps computing meanwhile.  This starts a daemon
    thread that polls, every ``period`` seconds, whether this process was re-parented (on POSIX a
    dead parent's children are adopted by init or a subreaper, so ``os.getppid()`` changes) and,
    if the worker was not started by ``parent`` directly, whether ``parent`` still exists; when
    the parent is gone it ends the process at once with ``os._exit`` (workers hold no files of
    the catalogue: the parent alone writes).  No-op on Windows, where ``os.getppid`` does not change.

    Parameters
    ----------
    parent
        PID of the building process.
    period
        Polling period, seconds.
    """
    if os.name == "nt":
        return
    first = os.getppid()

    def parent_gone() -> bool:
        if os.getppid() != first:
            return True
        if first == parent:
            return False
        try:
            os.kill(parent, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False

    def watch() -> None:
        while not parent_gone():
            time.sleep(period)
        os._exit(1)

    threading.Thread(target=watch, name="frfdd-parent-watchdog", daemon=True).start()
