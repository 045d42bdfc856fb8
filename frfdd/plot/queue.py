"""Figures recorded first and drawn together: in this process, or on the study's worker processes.

A study's report writers record each figure as a call (a plotting function of :mod:`frfdd.plot`
and its arguments) in one :class:`FigureQueue`; the study draws them all at the end, when its
workers are idle.  Drawing is the same code either way, so a PNG is the same file.  Workers start
from matplotlib's own settings, so the figures are drawn on them only while this process has not
loaded matplotlib (a user's style settings, made in this process, are then honoured by drawing here).

Examples
--------
>>> queue = FigureQueue()
>>> len(queue), queue.draw()
(0, [])
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from frfdd.errors import OptionError
from frfdd.parallel import map_tasks

__all__ = ["FigureQueue"]


def _draw(function: Callable, args: tuple, kwargs: dict) -> Path:
    return function(*args, **kwargs)


class FigureQueue:
    """Plotting calls recorded now and made by :meth:`draw` (each returns the path it wrote)."""

    def __init__(self) -> None:
        self._calls: list[tuple[Callable, tuple, dict]] = []

    def __len__(self) -> int:
        return len(self._calls)

    def add(self, function: Callable, *args, **kwargs) -> None:
        """Record the call ``function(*args, **kwargs)``: a module-level (picklable) plotting function."""
        self._calls.append((function, args, kwargs))

    def draw(self, n_jobs: int = 1) -> list[Path]:
        """Make every recorded call, in order, on ``n_jobs`` worker processes (1: here); empties the queue.

        Returns
        -------
        list of Path
            What each call returned, in the order they were added.
        """
        if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
            raise OptionError(f"n_jobs = {n_jobs!r}: must be an integer >= 1 (worker processes; 1: here)")
        calls, self._calls = self._calls, []
        if not calls:
            return []
        workers = 1 if "matplotlib" in sys.modules else min(n_jobs, len(calls))
        return list(map_tasks(_draw, calls, workers))
