"""frfdd's worker pools: joblib's loky processes, each with one BLAS thread, ending with their parent.

Catalogue builds, the detection study's test sets and the training variants all run their tasks
through :func:`map_tasks`; a task's numbers do not depend on whether it runs here or on a worker,
because both pin BLAS to one thread (:func:`one_blas_thread`).  A build's dask backend connects
through :func:`dask_client`.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterable

from frfdd.interrupts import raise_if_interrupted

__all__ = ["map_tasks", "one_blas_thread", "pinned_call", "single_blas_thread", "stopping_quietly", "watch_parent",
           "dask_client", "SCHEDULER_TIMEOUT_S"]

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
            raise_if_interrupted()
            yield pinned_call(function, task)
        return
    from joblib import Parallel, delayed

    yield from stopping_quietly(Parallel(n_jobs=n_jobs, backend="loky",
                                         return_as="generator_unordered" if unordered else "generator",
                                         initializer=exec, initargs=(_worker_setup(),))(
        delayed(pinned_call)(function, task) for task in tasks))


def _worker_setup() -> str:
    """What a worker runs first (loky's initializer is ``exec`` of this text): ignore SIGINT, then
    :func:`watch_parent`.  A builtin initializer is unpickled without importing frfdd (a second of
    imports during which a Ctrl-C sent to the process group would print a worker's traceback)."""
    return ("import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
            f"from frfdd.parallel import watch_parent\nwatch_parent({os.getpid()})\n")


class _Stop(Exception):
    """Thrown into a joblib result stream to end it: joblib aborts its tasks for any exception."""


def stopping_quietly(results: Iterable) -> Iterable:
    """The results of a joblib generator; if the caller stops early (an error, Ctrl-C: a SIGINT
    between two results is raised here, ``frfdd.interrupts.raise_if_interrupted``), the
    remaining tasks are aborted and the workers stopped at once.

    Closing a joblib generator early aborts its tasks too, but warns that results were not used;
    an exception thrown into it aborts them without a word.
    """
    try:
        for result in results:
            raise_if_interrupted()
            yield result
    finally:
        try:
            results.throw(_Stop())
        except (_Stop, StopIteration):
            pass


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

    A worker ignores SIGINT: Ctrl-C in a terminal reaches every process of the group, and the
    parent alone handles it (it stops its workers, :func:`stopping_quietly`), so no worker
    prints a traceback of its own.

    Parameters
    ----------
    parent
        PID of the building process.
    period
        Polling period, seconds.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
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


#: Seconds to wait for a dask scheduler to answer before the build is refused.
SCHEDULER_TIMEOUT_S = 5.0


def _probe_scheduler(scheduler: str) -> str | None:
    """Why a ``tcp://HOST:PORT`` (or ``HOST:PORT``) scheduler cannot be reached, or ``None`` (other schemes:
    left to dask).  A refused connection is known at once; dask itself would retry until its timeout."""
    import socket

    scheme, sep, rest = scheduler.partition("://")
    if not sep:
        scheme, rest = "tcp", scheduler
    host, colon, port = rest.rstrip("/").rpartition(":")
    if scheme != "tcp" or not colon or not port.isdigit():
        return None
    try:
        socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)), timeout=SCHEDULER_TIMEOUT_S).close()
    except OSError as error:
        return error.strerror or str(error) or type(error).__name__
    return None


def dask_client(scheduler: str | None, n_jobs: int):
    """A ``dask.distributed`` client of ``scheduler`` (``None``: of a local cluster of ``n_jobs`` workers), and
    the cluster (``None`` for a scheduler's).

    Raises
    ------
    CatalogueError
        Without the dask extra, or for a scheduler that cannot be reached or does not answer as one
        (within :data:`SCHEDULER_TIMEOUT_S`; a refused connection at once), naming the address.
    """
    from frfdd.errors import CatalogueError

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CatalogueError("the dask backend needs the optional extra: pip install 'frfdd[dask]'") from None
    if scheduler is None:
        cluster = LocalCluster(n_workers=max(n_jobs, 1), threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster
    why, what = _probe_scheduler(scheduler), "cannot be reached"
    if why is None:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S), None
        except Exception as error:  # noqa: BLE001  (anything answering there that is not a scheduler, too)
            first = str(error).strip().splitlines()[0] if str(error).strip() else ""
            why = f"{type(error).__name__}: {first}" if not isinstance(error, (OSError, ValueError)) else first
            what = what if isinstance(error, (OSError, ValueError)) else "did not answer as a dask scheduler"
    raise CatalogueError(f"the dask scheduler {scheduler!r} {what} ({why}; waited at most {SCHEDULER_TIMEOUT_S:g} s); "
                         f"start it (`dask scheduler`) and check the address, or leave --scheduler out for a local "
                         f"cluster")
