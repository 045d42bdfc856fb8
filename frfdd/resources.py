"""Memory estimates before work: a run's counts multiplied out into bytes, refused beyond the machine.

A count that a user states (test sets, realisations, seeds, spectral lines, training variants)
is turned into the bytes the run will hold by the check of that input, before anything is
allocated; :func:`require_memory` refuses an estimate beyond the machine's physical memory, or
beyond the cap ``FRFDD_MEMORY_LIMIT`` (bytes, or a number with ``KB``/``MB``/``GB``/``TB`` or
``KiB``/``MiB``/``GiB``/``TiB``) when it is set, in one line that names the product and a way
down.  The estimates are lower bounds (the largest arrays only), so a refused run could never
have fitted.
"""

from __future__ import annotations

import math
import os
import re

from frfdd.errors import OptionError

__all__ = ["MEMORY_LIMIT_ENV", "machine_memory", "memory_limit", "format_bytes", "format_count", "memory_problem",
           "require_memory"]

#: The environment variable of a memory cap below the machine's (e.g. ``FRFDD_MEMORY_LIMIT=4GiB``).
MEMORY_LIMIT_ENV = "FRFDD_MEMORY_LIMIT"

_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


def machine_memory() -> int | None:
    """The machine's physical memory in bytes (``os.sysconf``), or ``None`` where it cannot be read."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    return int(pages) * int(size) if pages > 0 and size > 0 else None


def _cap() -> int | None:
    text = os.environ.get(MEMORY_LIMIT_ENV, "").strip()
    if not text:
        return None
    match = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([a-zA-Z]*)", text)
    unit = match.group(2).lower() if match else None
    if match is None or unit not in _UNITS or not float(match.group(1)) > 0:
        raise OptionError(f"{MEMORY_LIMIT_ENV}={text!r}: must be a positive number of bytes, optionally with a unit "
                          f"(KB, MB, GB, TB, KiB, MiB, GiB, TiB), e.g. 4GiB")
    return int(float(match.group(1)) * _UNITS[unit])


def memory_limit() -> tuple[int | None, str]:
    """The memory a run may use, bytes, and what sets it (``None``: unknown, nothing is refused).

    Returns
    -------
    limit : int or None
        The smaller of the machine's memory and the cap ``FRFDD_MEMORY_LIMIT``.
    source : str
        ``"this machine has 23 GiB"`` or ``"the cap FRFDD_MEMORY_LIMIT is 4 GiB"``.
    """
    machine, cap = machine_memory(), _cap()
    if cap is not None and (machine is None or cap < machine):
        return cap, f"the cap {MEMORY_LIMIT_ENV} is {format_bytes(cap)}"
    if machine is None:
        return None, "this machine's memory is unknown"
    return machine, f"this machine has {format_bytes(machine)}"


def format_bytes(n: float) -> str:
    """Bytes in binary units: ``format_bytes(8e9)`` gives ``'7.5 GiB'``.

    Examples
    --------
    >>> format_bytes(8e9), format_bytes(512), format_bytes(3 * 2**50)
    ('7.5 GiB', '512 B', '3072 TiB')
    """
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    k = 0
    while k < len(units) - 1 and n >= 1024:
        n /= 1024
        k += 1
    return f"{n:.0f} {units[k]}" if k == 0 or n >= 100 else f"{n:.1f} {units[k]}"


def format_count(n: int) -> str:
    """A count as typed: powers of ten from a million on as ``10**k``, others with thousands separators.

    Examples
    --------
    >>> format_count(10**9), format_count(113), format_count(25_000)
    ('10**9', '113', '25,000')
    """
    n = int(n)
    if n >= 10**6:
        k = round(math.log10(n))
        if 10**k == n:
            return f"10**{k}"
    return f"{n:,}"


def memory_problem(nbytes: float, product: str, way_down: str, *, subject: str = "the run") -> str | None:
    """The refusal of an estimate beyond :func:`memory_limit`, or ``None`` when it fits.

    Parameters
    ----------
    nbytes
        The estimate, bytes.
    product
        What was multiplied out, e.g. ``"10**9 lines × 16 FRFs"``.
    way_down
        What to change, e.g. ``"use fewer lines"``.
    subject
        What needs the memory.

    Returns
    -------
    str or None
        ``"<subject> needs ~7.5 GiB for <product>; this machine has 8 GiB: <way_down>"``.
    """
    limit, source = memory_limit()
    if limit is None or nbytes <= limit:
        return None
    return f"{subject} needs ~{format_bytes(nbytes)} for {product}; {source}: {way_down}"


def require_memory(nbytes: float, product: str, way_down: str, *, subject: str = "the run",
                   error: type[BaseException] = OptionError) -> None:
    """Refuse an estimate beyond :func:`memory_limit` (see :func:`memory_problem`), before any allocation.

    Parameters
    ----------
    nbytes, product, way_down, subject
        As :func:`memory_problem`.
    error
        The exception raised with the message (one taking the message as its one argument).

    Raises
    ------
    OptionError
        (or ``error``) When the estimate does not fit.

    Examples
    --------
    >>> require_memory(1e3, "1,000 bytes", "use fewer")  # fits: nothing happens
    """
    problem = memory_problem(nbytes, product, way_down, subject=subject)
    if problem is not None:
        raise error(problem)
