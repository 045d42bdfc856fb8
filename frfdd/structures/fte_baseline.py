"""Calibration pairs for the baseline change test: one truss variant measured twice.

:class:`~frfdd.detect.baseline.BaselineChangeTest` needs differences between two measurements
of an *unchanged* structure.  They come from the analyst's model through
:class:`~frfdd.structures.fte_training.TrainingGenerator`: each pair draws one structure (every
member, joint and base factor of the physics variability) and measures it twice with independent
temperature, damping and sensor noise — everything that differs between a baseline test and a
later test of the same assembly.  The rig's truth is never used.

Seeds: block ``b`` of 100 structures from ``SeedSequence([seed, b], spawn_key=(11,))`` and pair
``k``'s noise from ``SeedSequence([seed, k], spawn_key=(11, 1))``, streams neither the training
(spawn key 7) nor any test set uses; pair ``k`` is the same for any ``n_pairs > k``.
"""

from __future__ import annotations

import numpy as np

from frfdd.detect.features import log_magnitude_features
from frfdd.structures import fte
from frfdd.structures.fte_training import TrainingGenerator

__all__ = ["remeasured_differences"]

_STREAM = 11
_BLOCK = 100  # variants per batch of the reduced model (its mode cut-off is chosen per batch)


def remeasured_differences(generator: TrainingGenerator, n_pairs: int, seed: int,
                           pairs: dict[str, list[tuple[int, int]]]) -> dict[str, np.ndarray]:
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

    Returns
    -------
    dict
        Sensor-set name → ``log10|H₁| − log10|H₂|`` per pair.
    """
    out: dict[str, list[np.ndarray]] = {name: [] for name in pairs}
    for start in range(0, int(n_pairs), _BLOCK):  # fixed blocks: pair k's values do not depend on n_pairs
        count = min(_BLOCK, int(n_pairs) - start)
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), start // _BLOCK], spawn_key=(_STREAM,)))
        first, second = generator.draw(_BLOCK, rng), generator.draw(_BLOCK, rng)
        second["factors"], second["base"] = first["factors"], first["base"]  # the same assembly
        exact1 = generator.exact_frf(fte.UNDAMAGED, first)[:count]
        exact2 = generator.exact_frf(fte.UNDAMAGED, second)[:count]
        h1, h2 = np.empty_like(exact1), np.empty_like(exact2)
        for i in range(count):  # each pair's noise from its own stream
            noise = np.random.default_rng(np.random.SeedSequence([int(seed), start + i], spawn_key=(_STREAM, 1)))
            h1[i] = generator.measure(exact1[i:i + 1], noise)[0]
            h2[i] = generator.measure(exact2[i:i + 1], noise)[0]
        for name, p in pairs.items():
            out[name].append(log_magnitude_features(h1, p) - log_magnitude_features(h2, p))
    return {name: np.concatenate(parts) for name, parts in out.items()}
