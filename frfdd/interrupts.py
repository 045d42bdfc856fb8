"""Ctrl-C that is never lost: SIGINT kept in a flag and raised again at safe points.

Python's own SIGINT handler raises :class:`KeyboardInterrupt` in whatever bytecode the main
thread runs next.  When that is a finalizer (a weakref callback, a ``__del__``), Python prints
"Exception ignored in ..." and goes on: the interrupt is lost and the run ends as if nothing
had happened.  Within ``sigint_guard`` a SIGINT instead

* sets a flag and raises :class:`KeyboardInterrupt` at once (so a run blocked in a wait or a
  long computation stops), unless the main thread is in a ``deferred`` section (a write
  that must not be cut in two), where it is raised at the section's end;
* if that raise lands in a finalizer, the report is dropped (the flag keeps it) and
  :func:`raise_if_interrupted`, which the loops call between tasks, raises it again; the guard
  raises it when its block ends, whatever happened in between.

A catalogue build (:func:`frfdd.catalogue.build_catalogue`) and the ``frfdd`` command run under
the guard; the worker pools (:func:`frfdd.parallel.map_tasks`) check the flag between tasks.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["BuildInterrupted", "sigint_guard", "deferred", "raise_if_interrupted", "interrupted",
           "interrupted_message"]


class BuildInterrupted(KeyboardInterrupt):
    """A catalogue build stopped by Ctrl-C; ``partial`` is the unfinished file that resumes it.

    Parameters
    ----------
    partial
        The ``NAME.partial`` file (every case stored in it is kept by the next build of the
        same specification).
    """

    def __init__(self, partial: str | Path) -> None:
        super().__init__(str(partial))
        self.partial = Path(partial)


class _State:
    """The guard's state (one per process: signals go to the main thread)."""

    active = False       # a guard holds SIGINT
    flag = False         # a SIGINT came since the guard began
    deferring = 0        # depth of deferred sections


_STATE = _State()


def _on_sigint(signum, frame) -> None:
    _STATE.flag = True
    if not _STATE.deferring:
        raise KeyboardInterrupt


def _unraisable(previous):
    def hook(report) -> None:
        if _STATE.flag and report.exc_type is not None and issubclass(report.exc_type, KeyboardInterrupt):
            return  # raised in a finalizer and dropped there: the flag raises it again at the next safe point
        previous(report)

    return hook


def interrupted_message(stop: KeyboardInterrupt) -> str:
    """The ``frfdd`` command's line for a Ctrl-C (without the ``frfdd:`` prefix).

    Examples
    --------
    >>> interrupted_message(KeyboardInterrupt())
    'interrupted'
    """
    partial = getattr(stop, "partial", None)
    if isinstance(partial, Path) and partial.exists():
        return f"interrupted; the partial catalogue at {partial} resumes with the same command"
    return "interrupted"


def interrupted() -> bool:
    """Whether a SIGINT came within the current (or last) ``sigint_guard`` that
    :func:`raise_if_interrupted` has not raised yet."""
    return _STATE.flag


def raise_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` if a SIGINT came within the guard (a safe point between tasks).

    Call it where stopping leaves everything consistent, never in cleanup code (``finally``).  The
    interrupt raised here is delivered (the flag is cleared); one that the handler raised stays
    flagged, since a finalizer may have dropped it.
    """
    if _STATE.active and _STATE.flag:
        _STATE.flag = False
        raise KeyboardInterrupt


@contextmanager
def sigint_guard() -> Iterator[None]:
    """Hold SIGINT for the block: kept in a flag, raised at once or at the next safe point, never lost.

    A no-op outside the main thread, inside another guard, or when SIGINT has a handler other
    than Python's default (the caller's own handling is kept).  When the block ends normally
    after a SIGINT whose :class:`KeyboardInterrupt` was lost, it is raised then.

    Examples
    --------
    >>> with sigint_guard():
    ...     raise_if_interrupted()  # no SIGINT: nothing happens
    """
    if (_STATE.active or threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    _STATE.flag, _STATE.deferring = False, 0
    previous_hook = sys.unraisablehook
    signal.signal(signal.SIGINT, _on_sigint)
    sys.unraisablehook = _unraisable(previous_hook)
    _STATE.active = True
    try:
        yield
        raise_if_interrupted()
    finally:
        _STATE.active = False
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.unraisablehook = previous_hook


@contextmanager
def deferred(*, raise_at_end: bool = True) -> Iterator[None]:
    """A section that a SIGINT does not cut: it is raised when the section ends (``raise_at_end``),
    or left to the next safe point (cleanup code: ``raise_at_end=False``)."""
    _STATE.deferring += 1
    try:
        yield
    finally:
        _STATE.deferring -= 1
    if raise_at_end and not _STATE.deferring:
        raise_if_interrupted()
