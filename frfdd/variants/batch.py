"""Variants in bulk: training features of many cases, and remeasured pairs of one assembly, in parallel.

Both run on the catalogue's backends through :func:`frfdd.parallel.map_tasks` (joblib; BLAS
pinned to one thread in every worker) and give the same numbers for any worker count: each case
draws from its own stream (:func:`~frfdd.variants.engine.case_stream`), each block of remeasured
pairs from ``SeedSequence([seed, block], spawn_key=(11,))``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from frfdd.catalogue.scenarios import Case
from frfdd.errors import OptionError
from frfdd.measure.features import log_magnitude_features, scratch_array
from frfdd.parallel import map_tasks
from frfdd.variants.engine import UNDAMAGED_CASE, VariantDraws, VariantEngine, case_stream
from frfdd.variants.variability import NUISANCES, Remeasure

__all__ = ["variant_features", "remeasured_differences", "change_features"]

_PAIR_STREAM = 11
_CHANGE_STREAM = 13
_PAIR_BLOCK = 100  # pairs per block: drawn whole, so pair k is the same for any n_pairs > k


def _counts(n_per_case, cases: Sequence[Case]) -> list[int]:
    counts = [n_per_case] * len(cases) if np.ndim(n_per_case) == 0 else list(n_per_case)
    if len(counts) != len(cases) or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1
                                        for n in counts):
        raise OptionError(f"n_per_case = {n_per_case!r}: an integer >= 1, or one per case ({len(cases)})")
    return [int(n) for n in counts]


def _features_task(engine: VariantEngine, cases: list[Case], counts: list[int], seed: int,
                   pairs: dict[str, list[tuple[int, int]]]) -> dict[str, np.ndarray]:
    """Log-magnitude features (float32) of ``counts[k]`` variants of each case ``cases[k]``."""
    out = {k: scratch_array((sum(counts), len(p) * engine.freqs.size), np.float32) for k, p in pairs.items()}
    for case, count, row in zip(cases, counts, np.cumsum([0, *counts])):  # BLAS pinned to one thread by map_tasks
        engine.variant_features(case, count, seed, list(pairs.values()), [o[row:row + count] for o in out.values()])
    return out


def variant_features(engine: VariantEngine, cases: Sequence[Case], n_per_case, seed: int,
                     pairs: dict[str, list[tuple[int, int]]], n_jobs: int = 1,
                     cases_per_task: int = 8) -> dict[str, np.ndarray]:
    """Features of ``n_per_case`` measured variants of every case, case-major.

    Parameters
    ----------
    engine
        The :class:`~frfdd.variants.VariantEngine` of the analyst's model.
    cases
        The cases (rows come in this order, ``n_per_case`` each).
    n_per_case
        Variants per case: one count for all, or one per case.
    seed
        Base seed (each case's stream depends on it and its label only).
    pairs
        Sensor-set name → ``(output index, input index)`` of its FRFs.
    n_jobs, cases_per_task
        Worker processes (joblib, loky) and cases per task; the result does not depend on either.

    Returns
    -------
    dict
        Sensor-set name → ``(Σ n_per_case, len(pairs) · n_freq)`` float32 ``log10|H|``.
    """
    cases = list(cases)
    counts = _counts(n_per_case, cases)
    step = len(cases) if n_jobs == 1 else max(1, int(cases_per_task))  # one task here: the same rows
    tasks = [(engine, cases[k:k + step], counts[k:k + step], seed, pairs) for k in range(0, len(cases), step)]
    if len(tasks) == 1:
        return next(iter(map_tasks(_features_task, tasks, 1)))
    out, row = {k: scratch_array((sum(counts), len(p) * engine.freqs.size), np.float32) for k, p in pairs.items()}, 0
    for part in map_tasks(_features_task, tasks, n_jobs):  # each part copied as it arrives (its memory reused)
        for name in pairs:
            out[name][row:row + part[name].shape[0]] = part[name]
        row += part[name].shape[0]
    return out


def _pairs_block(engine: VariantEngine, case: Case, seed: int, block: int, count: int, kept: tuple[str, ...],
                 pairs: dict[str, list[tuple[int, int]]], assembly: VariantDraws | None = None) -> dict[str, np.ndarray]:
    """Differences of the first ``count`` pairs of block ``block`` (the whole block is drawn and measured)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), block], spawn_key=(_PAIR_STREAM,)))
    first, second = engine.draw(_PAIR_BLOCK, rng), engine.draw(_PAIR_BLOCK, rng)
    for name in kept:
        second[name] = first[name]
    if assembly is not None:  # a re-test of one assembly's baseline: the first test is the assembly as it is
        for name in ("factors", "modulus", "boundary", "damping"):
            first[name] = np.repeat(assembly[name][:1], _PAIR_BLOCK, axis=0)
            if name not in kept:  # drawn again around the baseline's value
                second[name] = second[name] * first[name] if name in ("modulus", "damping") else first[name]
            else:
                second[name] = first[name]
    keep = None if assembly is None else engine.kept_modes(case)  # each pair its own FRFs (as a fit sees them)
    h1 = engine.measure(engine.noise_free(case, first, keep), rng)[:count]
    h2 = engine.measure(engine.noise_free(case, second, keep), rng)[:count]
    return {name: log_magnitude_features(h1, p) - log_magnitude_features(h2, p) for name, p in pairs.items()}


def remeasured_differences(engine: VariantEngine, n_pairs: int, seed: int, pairs: dict[str, list[tuple[int, int]]],
                           *, remeasure: Remeasure | None = None, case: Case = UNDAMAGED_CASE,
                           assembly: VariantDraws | None = None, n_jobs: int = 1) -> dict[str, np.ndarray]:
    """Feature differences of ``n_pairs`` variants each measured twice: the calibration of a change test.

    Each pair draws one assembly (every nuisance of the engine's variability) and measures it
    twice; the second test draws again the nuisances ``remeasure.redrawn`` (default: temperature,
    damping and noise — a monitored structure that was not re-assembled) and keeps the others.

    Parameters
    ----------
    engine
        The variant engine of the analyst's model.
    n_pairs
        How many assemblies, each measured twice.
    seed
        Base seed of the pairs' stream.
    pairs
        Sensor-set name → ``(output index, input index)`` of its FRFs.
    remeasure
        :class:`~frfdd.variants.Remeasure` (default ``Remeasure()``).
    case
        The case measured twice (default: undamaged).
    assembly
        One assembly's draw (e.g. :meth:`frfdd.monitor.BaselineFit.draws`): every pair is a
        re-test of its baseline.  The first test is the assembly as it is; the second redraws
        the modulus and damping of ``remeasure.redrawn`` around the assembly's (its factors
        and boundary stay).
    n_jobs
        Worker processes (blocks of 100 pairs are the tasks; the values do not depend on it).

    Returns
    -------
    dict
        Sensor-set name → ``log10|H₁| − log10|H₂|`` per pair, ``(n_pairs, n_features)``.
    """
    remeasure = Remeasure() if remeasure is None else remeasure
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, (int, np.integer)) or n_pairs < 1:
        raise OptionError(f"n_pairs = {n_pairs!r}: must be an integer >= 1")
    kept = tuple(n for n in NUISANCES if n in remeasure.kept)
    n_pairs = int(n_pairs)
    tasks = [(engine, case, int(seed), b, min(_PAIR_BLOCK, n_pairs - b * _PAIR_BLOCK), kept, pairs, assembly)
             for b in range((n_pairs + _PAIR_BLOCK - 1) // _PAIR_BLOCK)]
    parts = list(map_tasks(_pairs_block, tasks, n_jobs))
    return {name: np.concatenate([part[name] for part in parts]) for name in pairs}


def _change_task(engine: VariantEngine, cases: list[Case], counts: list[int], seed: int,
                 pairs: dict[str, list[tuple[int, int]]], kept: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Change features (float32) of ``counts[k]`` assemblies of each case ``cases[k]``."""
    out = {k: scratch_array((sum(counts), len(p) * engine.freqs.size), np.float32) for k, p in pairs.items()}
    for case, count, row in zip(cases, counts, np.cumsum([0, *counts])):
        rng = case_stream(seed, case.label, _CHANGE_STREAM)
        first, second = engine.draw(count, rng), engine.draw(count, rng)
        for name in kept:
            second[name] = first[name]
        baseline = engine.measure(engine.noise_free(UNDAMAGED_CASE, first), rng)
        later = engine.measure(engine.noise_free(case, second), rng)
        for name, p in pairs.items():
            out[name][row:row + count] = log_magnitude_features(later, p) - log_magnitude_features(baseline, p)
    return out


def change_features(engine: VariantEngine, cases: Sequence[Case], n_per_case, seed: int,
                    pairs: dict[str, list[tuple[int, int]]], *, remeasure: Remeasure | None = None,
                    n_jobs: int = 1, cases_per_task: int = 8) -> dict[str, np.ndarray]:
    """Features of the change since a baseline: each row one assembly measured healthy, then in the case.

    Row ``i`` of case ``c``: an assembly drawn with every nuisance, its healthy baseline measured,
    then the structure with the case's damage measured again with the nuisances ``remeasure``
    redraws (temperature, damping, noise by default) — ``log10|H_later| − log10|H_baseline|``.  The
    assembly's own scatter (members, support) cancels to first order, so the classes of a monitored
    structure are far tighter than those of absolute features; for the undamaged case the rows are
    remeasured pairs.

    Parameters
    ----------
    engine, cases, n_per_case, seed, pairs, n_jobs, cases_per_task
        As :func:`variant_features` (the rows of case ``label`` come from their own stream).
    remeasure
        :class:`~frfdd.variants.Remeasure` (default ``Remeasure()``).

    Returns
    -------
    dict
        Sensor-set name → ``(Σ n_per_case, len(pairs) · n_freq)`` float32 differences, case-major.
    """
    remeasure = Remeasure() if remeasure is None else remeasure
    kept = tuple(n for n in NUISANCES if n in remeasure.kept)
    cases = list(cases)
    counts = _counts(n_per_case, cases)
    step = len(cases) if n_jobs == 1 else max(1, int(cases_per_task))
    tasks = [(engine, cases[k:k + step], counts[k:k + step], seed, pairs, kept) for k in range(0, len(cases), step)]
    parts = list(map_tasks(_change_task, tasks, n_jobs))
    return {name: np.concatenate([part[name] for part in parts]) for name in pairs}
