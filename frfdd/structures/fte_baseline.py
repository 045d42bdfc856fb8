"""Calibration pairs for the baseline change test: one truss variant measured twice.

:class:`~frfdd.detect.baseline.BaselineChangeTest` needs differences between two measurements
of an *unchanged* structure.  They come from the analyst's model through
:class:`~frfdd.structures.fte_training.TrainingGenerator`: each pair draws one structure (every
member, joint and base factor of the physics variability) and measures it twice with independent
temperature, damping and sensor noise — everything that differs between a baseline test and a
later test of the same assembly.  The rig's truth is never used.

Seeds: block ``b`` of 100 pairs (structures and noise) from ``SeedSequence([seed, b],
spawn_key=(11,))``, a stream neither the training (spawn key 7) nor any test set uses; a block is
always drawn whole, so pair ``k`` is the same for any ``n_pairs > k`` and any worker count.
"""

from __future__ import annotations

import numpy as np

from frfdd.detect.features import log_magnitude_features
from frfdd.parallel import map_tasks
from frfdd.structures import fte
from frfdd.structures.fte_training import TrainingGenerator

__all__ = ["remeasured_differences"]

_STREAM = 11
_BLOCK = 100  # variants per batch of the reduced model (its mode cut-off is chosen per batch)


def _block(generator: TrainingGenerator, seed: int, block: int, count: int,
           pairs: dict[str, list[tuple[int, int]]]) -> dict[str, np.ndarray]:
    """Differences of the first ``count`` pairs of block ``block`` (the whole block is drawn and measured)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), block], spawn_key=(_STREAM,)))
    first, second = generator.draw(_BLOCK, rng), generator.draw(_BLOCK, rng)
    second["factors"], second["base"] = first["factors"], first["base"]  # the same assembly
    h1 = generator.measure(generator.exact_frf(fte.UNDAMAGED, first), rng)[:count]
    h2 = generator.measure(generator.exact_frf(fte.UNDAMAGED, second), rng)[:count]
    return {name: log_magnitude_features(h1, p) - log_magnitude_features(h2, p) for name, p in pairs.items()}


def remeasured_differences(generator: TrainingGenerator, n_pairs: int, seed: int,
                           pairs: dict[str, list[tuple[int, int]]], n_jobs: int = 1) -> dict[str, np.ndarray]:
    """Feature differences of ``n_pairs`` healthy variants measured twice (sensor set → ``(n_pairs, n_features)``).

    Parameters
    ----------
    generator
        The training generator of the analyst's (updated) model.
    n_pairs
        How many structures (each measured twice).
    seed
        Base seed of the pairs' stream.
    pairs
        Sensor-set name → ``(output index, input index)`` of its FRFs.
    n_jobs
        Worker processes (blocks of 100 pairs are the tasks; the values do not depend on it).

    Returns
    -------
    dict
        Sensor-set name → ``log10|H₁| − log10|H₂|`` per pair.
    """
    n_pairs = int(n_pairs)
    tasks = [(generator, int(seed), b, min(_BLOCK, n_pairs - b * _BLOCK), pairs)
             for b in range((n_pairs + _BLOCK - 1) // _BLOCK)]
    parts = list(map_tasks(_block, tasks, n_jobs))
    return {name: np.concatenate([part[name] for part in parts]) for name in pairs}
