"""Train a detector from a catalogue's FRFs alone: the catalogue-FRF augmentation (no model needed).

:func:`train_detector` trains a :class:`~frfdd.detect.healthy_first.HealthyFirstClassifier` on
variants of a catalogue's FRFs (:func:`~frfdd.detect.augment.augment_log_magnitudes`: a common
modulus stretch and the test's H1 noise) and returns it as a
:class:`~frfdd.detect.detector.TrainedDetector` (healthy-first only: no change test, no
severity reading).  Physics-based training of the analyst's model
(:func:`frfdd.detect.recipe.train_physics_detector`, ``frfdd catalogue train-detector SPEC.toml``)
makes the stronger detector; this route is for a catalogue whose model is not at hand.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from frfdd.detect.augment import augment_log_magnitudes
from frfdd.detect.detector import TrainedDetector
from frfdd.detect.healthy_first import HealthyFirstClassifier
from frfdd.errors import OptionError
from frfdd.measure.features import pair_indices

__all__ = ["train_detector", "novelty_threshold", "frf_pairs", "check_training_memory"]


def frf_pairs(outputs: Sequence[str], inputs: Sequence[str], frfs: str | Sequence[tuple[str, str]]
              ) -> list[tuple[str, str]]:
    """The FRF pairs ``frfs`` names: ``"all"`` (every output × input), ``"driving"`` (outputs equal to
    inputs) or explicit ``(output, input)`` pairs."""
    if isinstance(frfs, str):
        if frfs == "all":
            pairs = [(o, i) for o in outputs for i in inputs]
        elif frfs == "driving":
            pairs = [(o, o) for o in outputs if o in inputs]
        else:
            raise OptionError(f"frfs = {frfs!r}: 'all', 'driving' or a list of (output, input) pairs")
    else:
        pairs = [(str(o), str(i)) for o, i in frfs]
    if not pairs:
        raise OptionError("frfs: no FRF pair selected (no driving point among the outputs?)")
    pair_indices(list(outputs), list(inputs), pairs)  # every pair among the sensors
    return pairs


def check_training_memory(n_rows: int, n_held: int, n_pairs: int, n_features: int, n_cases: int) -> None:
    """Refuse training rows beyond the memory before any is made (``frfdd.resources``).

    Parameters
    ----------
    n_rows, n_held, n_pairs
        Training rows (all cases), held-out rows and remeasured pairs.
    n_features
        Features per row (FRFs × lines).
    n_cases
        The cases (for the message).

    Raises
    ------
    OptionError
        When the training and held-out features (float64) with their labels, or the pairs'
        differences, do not fit; the message names the product and the counts to lower.
    """
    from frfdd.resources import format_count, require_memory

    rows = max(n_rows + n_held, n_pairs)
    require_memory(8.0 * (rows * n_features + n_rows),
                   f"{format_count(rows)} rows ({n_cases} cases: n_per_case, n_healthy, n_held_out; or n_pairs) × "
                   f"{n_features:,} features × 8 B", "use a smaller n_per_case (--per-case), n_healthy (--healthy), "
                   "n_pairs (--pairs) or fewer FRFs (--frfs)", subject="training")


def train_detector(catalogue, *, frfs: str | Sequence[tuple[str, str]] = "all", n_per_case: int = 30,
                   n_healthy: int = 400, modulus_std: float = 0.002, noise: float = 0.01, n_avg: int = 20,
                   n_components: int = 40, shrinkage: float = 0.1, false_alarm: float = 0.01,
                   seed: int = 0) -> TrainedDetector:
    """Train a healthy-first detector on variants of a catalogue's FRFs.

    Parameters
    ----------
    catalogue
        An open :class:`frfdd.catalogue.Catalogue` (failed cases are left out); its case of category
        ``undamaged`` is the healthy class (without one: no healthy test).
    frfs
        ``"all"`` (every output × input), ``"driving"`` (outputs equal to inputs) or
        ``(output, input)`` pairs.
    n_per_case, n_healthy
        Training variants of each case, and of the healthy case.
    modulus_std, noise, n_avg
        The variants' common modulus scatter (relative std), the test's noise ratio and its H1
        averages (:func:`~frfdd.detect.augment.augment_log_magnitudes`).
    n_components, shrinkage, false_alarm
        Of the classifier (``false_alarm``: α of the healthy test and of the novelty threshold).
    seed
        The variants' seed.

    Returns
    -------
    TrainedDetector
        Healthy-first only (no change test, no severity reading).

    Raises
    ------
    OptionError
        For FRFs not among the catalogue's, counts that are not integers >= 2, or training rows
        beyond the memory (``check_training_memory``, before any is made).
    """

    outputs, inputs = list(catalogue.outputs), list(catalogue.inputs)
    pairs = frf_pairs(outputs, inputs, frfs)
    for n, name in ((n_per_case, "n_per_case"), (n_healthy, "n_healthy")):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise OptionError(f"{name} = {n!r}: must be an integer >= 2")
    index = pair_indices(outputs, inputs, pairs)
    ok = ~np.asarray(catalogue.failed)
    labels = [label for label, good in zip(catalogue.labels, ok) if good]
    categories = {c.label: c.category for c in catalogue.cases if c.label in labels}
    healthy = [k for k, label in enumerate(labels) if categories[label] == "undamaged"]
    n_rows = n_per_case * len(labels) + (max(n_healthy - n_per_case, 0) if healthy else 0)
    check_training_memory(n_rows, 0, 0, len(pairs) * len(catalogue.freqs), len(labels))
    data = np.asarray(catalogue.load())[ok]
    rng = np.random.default_rng(seed)
    rows, y = [], []
    reference = healthy[0] if healthy else 0
    for k in range(n_per_case):  # one variant of every case per draw (the same stream as all at once)
        variant = augment_log_magnitudes(data, catalogue.freqs, 1, rng, modulus_std=modulus_std, noise=noise,
                                         n_avg=n_avg, undamaged_index=reference)[:, 0]
        rows.append(_from_logs(variant, index))
        y += labels
    if healthy:
        extra = augment_log_magnitudes(data[reference:reference + 1], catalogue.freqs, n_healthy - n_per_case, rng,
                                       modulus_std=modulus_std, noise=noise, n_avg=n_avg, undamaged_index=0)[0]
        rows.append(_from_logs(extra, index))
        y += [labels[reference]] * extra.shape[0]
    X, y = np.vstack(rows), np.array(y)
    classifier = HealthyFirstClassifier(n_components=n_components, shrinkage=shrinkage,
                                        healthy_class=labels[reference] if healthy else None,
                                        false_alarm=false_alarm).fit(X, y)
    novelty = novelty_threshold(classifier, X, y, false_alarm)
    settings = {"training": "frf", "frfs": frfs if isinstance(frfs, str) else [list(p) for p in pairs],
                "n_per_case": n_per_case, "n_healthy": n_healthy, "modulus_std": modulus_std, "noise": noise,
                "n_avg": n_avg, "seed": seed}
    return TrainedDetector(classifier, np.asarray(catalogue.freqs, float), tuple(outputs), tuple(inputs),
                           tuple(pairs), str(catalogue.attrs.get("quantity", "accelerance")), categories, novelty,
                           training=settings)


def novelty_threshold(classifier, X, y, false_alarm: float) -> float:
    """The ``⌈(n + 1)(1 − α)⌉``-th smallest squared distance of training rows ``X`` to their own class ``y``.

    A set whose nearest class is farther than this is unlike the training data of every class
    ("not in the catalogue"); for rows like the training ones the rate of that verdict is at most α.
    """
    own = classifier.distances(X)[np.arange(len(y)), np.searchsorted(classifier.classes_, np.asarray(y))]
    rank = math.ceil((own.size + 1) * (1.0 - float(false_alarm)))
    return float(np.sort(own)[min(rank, own.size) - 1])


def _from_logs(logs: np.ndarray, index: list[tuple[int, int]]) -> np.ndarray:
    """Features (FRF-major, as :func:`~frfdd.measure.features.log_magnitude_features`) of log-magnitudes
    ``(n, n_freq, n_out, n_in)``."""
    o, i = np.array([q[0] for q in index]), np.array([q[1] for q in index])
    return logs[:, :, o, i].transpose(0, 2, 1).reshape(logs.shape[0], -1)
