"""Accuracy over realisations of the tested structure: mean, extremes and a 95 % interval.

A detector's hit rate (or false-alarm rate) is measured on test sets that come in clusters:
every set of one *realisation* — one draw of the as-built structure (member scatter,
re-assembly) — shares that structure, and the rate changes far more between realisations
than the binomial scatter of a few thousand sets (``shared/specs/fte-study.md`` §3, issue 17:
one re-assembly seed gives 99 %, others 93 %).  The honest unit of replication is therefore
the realisation, not the test set, and the interval here is built on the K per-realisation
rates:

* **t-interval over realisations** — ``mean ± t_{0.975, K−1} · s / √K`` with ``s`` the sample
  standard deviation of the K rates (the usual interval for the mean of cluster means).  Its
  variance estimate holds both the spread between structures and the binomial noise of each
  rate, and the Student quantile (2.776 for K = 5, against 1.96) pays for estimating ``s`` from
  five values.  A bootstrap over five realisations is not used: it has only 126 distinct
  resamples and its percentile interval is about ``1.96 · √(4/5) / 2.776 ≈ 0.63`` times the
  t-interval's width, too narrow exactly where K is small.  A Wilson interval on the pooled
  sets is not used alone either: it treats the ~11,000 sets as independent and would be a
  fraction of a point wide while realisations differ by several points.
* **floored by the pooled Wilson interval** — when the K rates agree exactly (every removal
  found in every realisation: ``s = 0``) the t-interval shrinks to a point, which claims more
  than a finite number of sets can show; the interval reported is the smallest one holding
  both the t-interval and the Wilson score interval of the pooled counts.
* **clipped to [0, 1]** — a rate cannot leave it; with K = 5 and rates near 0 or 1 the
  t-interval's normal shape is only approximate, and the clip is the honest remedy at this K.

With K = 1 there is no spread to estimate and the interval is ``nan`` (not the Wilson interval,
which would describe the sets of one structure, not the method).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from frfdd.errors import OptionError

__all__ = ["INTERVAL_METHOD", "Spread", "spread_over_realisations", "t_interval", "wilson_interval"]

#: How :func:`spread_over_realisations` builds its interval, in words (for tables and JSON).
INTERVAL_METHOD = ("95 % t-interval over the per-realisation rates (Student t, K-1 degrees of freedom), "
                   "widened to hold the Wilson score interval of the pooled sets, clipped to [0, 1]; "
                   "undefined (nan) for K = 1")


def t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Student-t interval for the mean of independent values: ``mean ± t_{(1+level)/2, K−1} s/√K``.

    Parameters
    ----------
    values
        K ≥ 2 values (here: one rate per realisation, a fraction).
    level
        Coverage, in (0, 1).

    Returns
    -------
    tuple of float
        ``(low, high)``, same units as ``values``; ``(nan, nan)`` for fewer than two values.

    Examples
    --------
    >>> low, high = t_interval([0.90, 0.92, 0.94, 0.96, 0.98])
    >>> round(low, 4), round(high, 4)
    (0.9007, 0.9793)
    """
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return float("nan"), float("nan")
    half = stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean() - half), float(x.mean() + half)


def wilson_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)`` with ``z`` the normal quantile.

    Parameters
    ----------
    successes, trials
        Counts, ``0 <= successes <= trials``.
    level
        Coverage, in (0, 1).

    Returns
    -------
    tuple of float
        ``(low, high)`` as fractions; ``(nan, nan)`` without trials.

    Raises
    ------
    ValueError
        If ``successes`` is outside ``[0, trials]``.

    Examples
    --------
    >>> [round(v, 4) for v in wilson_interval(5, 10)]
    [0.2366, 0.7634]
    """
    if trials <= 0:
        return float("nan"), float("nan")
    if not 0 <= successes <= trials:
        raise OptionError(f"successes = {successes}: must be in [0, trials = {trials}]")
    z = stats.norm.ppf(0.5 + level / 2)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z / (1 + z * z / trials) * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


@dataclass(frozen=True)
class Spread:
    """One figure (a fraction) over K realisations.

    Attributes
    ----------
    values
        The figure in each realisation (fraction; ``nan`` where the realisation had no trials).
    mean, min, max
        Over the realisations with trials (each realisation weighs the same: it is one structure).
    low, high
        The 95 % interval of :data:`INTERVAL_METHOD` for the mean over realisations.
    successes, trials
        Pooled counts over the realisations.
    """

    values: tuple[float, ...]
    mean: float
    min: float
    max: float
    low: float
    high: float
    successes: int
    trials: int

    def as_dict(self, scale: float = 1.0) -> dict:
        """Plain numbers for JSON, the rates × ``scale`` (100 for per cent); ``None`` where undefined.

        Examples
        --------
        >>> spread_over_realisations([19], [20]).as_dict(100)["high"] is None  # K = 1: no interval
        True
        """
        def number(value: float) -> float | None:
            return None if math.isnan(value) else scale * value

        return {"mean": number(self.mean), "min": number(self.min), "max": number(self.max),
                "low": number(self.low), "high": number(self.high), "values": [number(v) for v in self.values],
                "successes": self.successes, "trials": self.trials}


def spread_over_realisations(successes: Sequence[int], trials: Sequence[int], level: float = 0.95) -> Spread:
    """Mean, extremes and the interval of :data:`INTERVAL_METHOD` of a rate measured in K realisations.

    Parameters
    ----------
    successes, trials
        Per realisation: sets counted (correct, or false alarms, …) and sets of the figure.
    level
        Coverage of the interval.

    Returns
    -------
    Spread

    Examples
    --------
    >>> s = spread_over_realisations([18, 20, 19], [20, 20, 20])
    >>> round(s.mean, 3), s.min, s.max
    (0.95, 0.9, 1.0)
    >>> round(s.low, 3), round(s.high, 3)
    (0.826, 1.0)
    """
    if len(successes) != len(trials):
        raise OptionError(f"{len(successes)} success counts but {len(trials)} trial counts")
    rates = tuple(float(k) / n if n else float("nan") for k, n in zip(successes, trials))
    kept = [r for r in rates if not math.isnan(r)]
    total_k, total_n = int(sum(successes)), int(sum(trials))
    if not kept:
        nan = float("nan")
        return Spread(rates, nan, nan, nan, nan, nan, total_k, total_n)
    low, high = t_interval(kept, level)
    if len(kept) >= 2:
        w_low, w_high = wilson_interval(total_k, total_n, level)
        low, high = max(0.0, min(low, w_low)), min(1.0, max(high, w_high))
    return Spread(rates, float(np.mean(kept)), min(kept), max(kept), low, high, total_k, total_n)
